"""The command line, in-process through main() and end to end through a subprocess."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from airfoilmesh import __version__
from airfoilmesh.cli import main
from airfoilmesh.formats.gri import write_gri
from conftest import random_mesh


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "airfoilmesh", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=120)


def test_version_and_help_subprocess():
    r = run("--version")
    assert r.returncode == 0
    assert f"airfoilmesh {__version__}" in r.stdout and "numpy" in r.stdout and "gmsh" in r.stdout
    r = run("--help")
    assert r.returncode == 0 and "connectivity" in r.stdout and "verify" in r.stdout


def test_connectivity_reproduces_seed_tables(test_gri, tmp_path):
    out = tmp_path / "tables"
    r = run("connectivity", test_gri, "-o", out)
    assert r.returncode == 0, r.stderr
    assert sorted(os.listdir(out)) == ["Area.txt", "B2E.txt", "Bn.txt", "I2E.txt", "In.txt"]
    read = lambda name: np.loadtxt(out / name, ndmin=2)  # noqa: E731
    np.testing.assert_array_equal(read("I2E.txt"), [[1, 1, 2, 2]])
    np.testing.assert_array_equal(read("B2E.txt"), [[1, 3, -1], [1, 2, -4], [2, 3, -2], [2, 1, -3]])
    np.testing.assert_allclose(read("In.txt"), [[0.7071, 0.7071]], atol=1e-4)
    np.testing.assert_array_equal(read("Bn.txt"), [[0, -1], [-1, 0], [1, 0], [0, 1]])
    np.testing.assert_array_equal(read("Area.txt"), [[0.5], [0.5]])


def test_verify_and_info_in_process(test_gri, capsys):
    assert main(["verify", str(test_gri)]) == 0
    assert "PASS" in capsys.readouterr().out
    assert main(["verify", str(test_gri), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["ok"] and d["closure_max_relative"] == 0.0
    assert main(["info", str(test_gri)]) == 0
    out = capsys.readouterr().out
    assert "nodes         4" in out and "Bottom" in out and "order 1" in out


def test_verify_exit_1_on_failing_mesh(tmp_path, capsys):
    # a file the reader accepts (every boundary face in a group) but whose periodic group pairs the right side's
    # one face with a left side split in two: a face without its partner, which verify reports and fails
    text = ("5 3 2\n0 0\n1 0\n1 1\n0 1\n0 0.5\n4\n1 2 Bottom\n1 2\n1 2 Right\n2 3\n1 2 Top\n3 4\n"
            "2 2 Left\n4 5\n5 1\n3 1 TriLagrange\n1 2 5\n2 3 5\n3 4 5\n1 PeriodicGroup\n2 Translational\n2 1\n3 4\n")
    p = tmp_path / "bad_periodic.gri"
    p.write_text(text)
    assert main(["verify", str(p)]) == 1
    out = capsys.readouterr().out
    assert "verdict              FAIL" in out and "1 without exactly one partner   FAILED" in out


def test_bad_input_one_line_exit_2_nothing_written(tmp_path):
    bad = tmp_path / "bad.gri"
    bad.write_text("4 2 2\n0 0\n1 zero\n0 1\n1 1\n0\n2 1 TriLagrange\n1 2 3\n2 4 3\n")
    out = tmp_path / "out"
    r = run("connectivity", bad, "-o", out)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr
    assert lines[0].startswith("airfoilmesh: error: ") and f"{bad}:3:" in lines[0] and "'zero'" in lines[0]
    assert not out.exists()
    r = run("--debug", "verify", bad)
    assert r.returncode != 0 and "Traceback" in r.stderr


def test_missing_file_exit_2(tmp_path, capsys):
    assert main(["info", str(tmp_path / "none.gri")]) == 2
    assert "cannot read" in capsys.readouterr().err


def test_warnings_go_to_stderr_once(tmp_path, capsys):
    m = random_mesh(40)
    p = tmp_path / "m.gri"
    write_gri(m, p)
    text = p.read_text().splitlines()
    header = text[0].split()
    # reverse every element (clockwise) to trigger the one reorientation warning
    n_elem = int(header[1])
    start = len(text) - n_elem
    text[start:] = [" ".join(reversed(line.split())) for line in text[start:]]
    p.write_text("\n".join(text) + "\n")
    assert main(["verify", str(p)]) == 0
    err = capsys.readouterr().err
    assert err.count("warning:") == 1 and f"{n_elem} clockwise element(s) reoriented" in err


@pytest.mark.parametrize("argv", [[], ["--verbose"]])
def test_no_command_prints_help(argv, capsys):
    assert main(argv) == 0
    assert "usage" in capsys.readouterr().out


@pytest.mark.parametrize("argv", [["-v", "verify", "{mesh}"], ["verify", "{mesh}", "-v"],
                                  ["verify", "-v", "{mesh}"], ["--verbose", "verify", "{mesh}", "--debug"]])
def test_verbose_before_or_after_the_subcommand(argv, test_gri, capsys):
    assert main([a.format(mesh=test_gri) for a in argv]) == 0
    assert "PASS" in capsys.readouterr().out


def test_verbose_after_the_subcommand_turns_on_progress(tmp_path, capsys):
    mesh = tmp_path / "m.gri"
    write_gri(random_mesh(40), mesh)
    assert main(["connectivity", str(mesh), "-o", str(tmp_path / "t")]) == 0
    assert "interior and" not in capsys.readouterr().err
    for argv in (["-v", "connectivity", str(mesh), "-o", str(tmp_path / "t")],
                 ["connectivity", str(mesh), "-o", str(tmp_path / "t"), "-v"]):
        assert main(argv) == 0
        assert "interior and" in capsys.readouterr().err, argv


@pytest.mark.parametrize("where", ["before", "after", "nested"])
def test_debug_before_or_after_the_subcommand_shows_the_traceback(where, tmp_path):
    bad = tmp_path / "bad.gri"
    bad.write_text("4 2 2\n0 0\n1 zero\n0 1\n1 1\n0\n2 1 TriLagrange\n1 2 3\n2 4 3\n")
    args = {"before": ["--debug", "verify", bad], "after": ["verify", bad, "--debug"],
            "nested": ["refine", "uniform", bad, "-o", tmp_path / "out.gri", "--debug"]}[where]
    r = run(*args)
    assert r.returncode != 0 and "Traceback" in r.stderr and "GriError" in r.stderr
    assert not (tmp_path / "out.gri").exists()


HEAVY = ("scipy", "matplotlib", "gmsh", "rich", "airfoilmesh.generate", "airfoilmesh.study",
         "airfoilmesh.geometry", "airfoilmesh.refine", "airfoilmesh.config")


def _modules_after(argv: list[str]) -> set[str]:
    """The modules imported by running the command line with ``argv`` in a fresh interpreter."""
    code = ("import contextlib, io, sys\n"
            "from airfoilmesh.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    try:\n"
            f"        status = main({argv!r})\n"
            "    except SystemExit as exc:\n"
            "        status = exc.code\n"
            "assert status == 0, status\n"
            "print('\\n'.join(sys.modules))\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return set(r.stdout.split())


def test_version_and_info_import_no_heavy_module(test_gri):
    # the time a user waits for `--version` and `info` is mostly imports: these are the costly ones
    loaded = _modules_after(["--version"])
    assert not {m for m in loaded if m.split(".")[0] in ("numpy", *HEAVY) or m.startswith(HEAVY)}
    loaded = _modules_after(["info", str(test_gri)])
    assert "numpy" in loaded and "airfoilmesh.formats.gri" in loaded  # the check can see an import
    assert not {m for m in loaded if m.split(".")[0] in HEAVY or m.startswith(HEAVY)}


def _listing(folder) -> dict:
    return {p.relative_to(folder): (p.is_dir(), p.stat().st_size, p.stat().st_mtime_ns) for p in folder.rglob("*")}


def _fails_cleanly(argv, folder, capsys) -> str:
    """Run ``argv`` in-process: exit 2, one stderr line, nothing on stdout, nothing written in ``folder``."""
    before = _listing(folder)
    status = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert status == 2, err
    assert len(err.splitlines()) == 1 and err.startswith("airfoilmesh: error: "), err
    assert out == "", out
    assert _listing(folder) == before
    return err


@pytest.mark.parametrize("command", [
    ["refine", "uniform", "{mesh}", "-o", "{mdir}"],
    ["refine", "local", "{mesh}", "-o", "{mdir}", "--at", "0.5", "0.5", "1"],
    ["smooth", "{mesh}", "-o", "{mdir}", "--omega", "0.1"],
    ["quality", "{mesh}", "--plot", "{dir}"],
    ["generate", "-o", "{mdir}"],
    ["bench", "--sizes", "100", "--no-peers", "--json", "{dir}"],
    ["connectivity", "{mesh}", "-o", "{tables}"],
    ["plot", "{mesh}", "-o", "{dir}"],
])
def test_output_path_that_is_a_folder_is_named(command, tmp_path, capsys):
    mesh = tmp_path / "m.gri"
    write_gri(random_mesh(30), mesh)
    folder = tmp_path / "out.png"  # a folder with a file's name: .png satisfies quality's and plot's suffix check
    folder.mkdir()
    mesh_folder = tmp_path / "out.gri"  # and a mesh's name (.gri: a file format, not an OpenFOAM folder)
    mesh_folder.mkdir()
    (tmp_path / "tables" / "Bn.txt").mkdir(parents=True)  # connectivity would write the other four first
    argv = [a.format(mesh=mesh, dir=folder, mdir=mesh_folder, tables=tmp_path / "tables") for a in command]
    err = _fails_cleanly(argv, tmp_path, capsys)
    target = {"connectivity": tmp_path / "tables" / "Bn.txt", "quality": folder, "plot": folder,
              "bench": folder}.get(command[0], mesh_folder)
    assert f"{target}: is a folder" in err and ".tmp" not in err


def test_atomic_write_onto_a_folder_names_it(tmp_path):
    from airfoilmesh.formats.textio import atomic_write

    (tmp_path / "x.txt").mkdir()
    with pytest.raises(IsADirectoryError) as info:
        atomic_write(tmp_path / "x.txt", "data")
    assert info.value.filename == str(tmp_path / "x.txt")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.txt"]  # no temporary file left


def test_run_into_a_file_fails_before_computing(tmp_path):
    target = tmp_path / "study"
    target.write_text("not a folder\n")
    r = run("run", "-o", target, "--no-figures", cwd=tmp_path)  # a subprocess: progress would show on stdout
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.splitlines() == [f"airfoilmesh: error: {target}: is a file; expected a folder to write into"]
    assert target.read_text() == "not a folder\n" and sorted(p.name for p in tmp_path.iterdir()) == ["study"]


@pytest.mark.parametrize("command", [
    ["quality", "{mesh}", "--plot", "{tmp}/BAD/q.png"],
    ["refine", "uniform", "{mesh}", "-o", "{tmp}/BAD/o.gri"],
    ["generate", "-o", "{tmp}/BAD/coarse.gri"],
    ["generate", "-o", "{mesh}/coarse.gri"],  # the "folder" is a file
])
def test_output_in_a_missing_folder_fails_before_printing(command, tmp_path, capsys):
    mesh = tmp_path / "m.gri"
    write_gri(random_mesh(30), mesh)
    err = _fails_cleanly([a.format(mesh=mesh, tmp=tmp_path) for a in command], tmp_path, capsys)
    assert command[-1].format(mesh=mesh, tmp=tmp_path) in err


JUNK = bytes(range(256)) + b"\x1b[31mred\x1b[0m\x1b]0;title\x07" + bytes(range(255, -1, -1)) * 20


@pytest.mark.parametrize("case", ["config", "config key", "coordinates", "marked", "marked text", "sidecar",
                                  "naca", "gri"])
def test_binary_junk_is_never_echoed_raw(case, tmp_path, capsys):
    mesh = tmp_path / "m.gri"
    write_gri(random_mesh(30), mesh)
    junk = tmp_path / "junk.bin"
    junk.write_bytes(JUNK)
    cfg = tmp_path / "c.toml"
    text_junk = JUNK.decode("latin-1").replace("\n", "").replace("\r", "")
    out = tmp_path / "o.gri"
    if case == "config":
        argv = ["generate", "--config", junk, "-o", out]
    elif case == "config key":
        cfg.write_text('[mesh]\n"\\u001b[2J\\u0007' + "k" * 500 + '" = 1\n')
        argv = ["generate", "--config", cfg, "-o", out]
    elif case == "coordinates":
        (tmp_path / "wing.dat").write_text("1 0\n0.5 " + text_junk + "\n0 0\n", encoding="latin-1")
        cfg.write_text('[[element]]\nname = "Wing"\nfile = "wing.dat"\n')
        argv = ["generate", "--config", cfg, "-o", out]
    elif case == "marked":
        argv = ["refine", "local", mesh, "-o", out, "--marked", junk]
    elif case == "marked text":
        (tmp_path / "marks.txt").write_text("1\n\x1b[2J\x07" + "9" * 5000 + "x\n")
        argv = ["refine", "local", mesh, "-o", out, "--marked", tmp_path / "marks.txt"]
    elif case == "sidecar":
        argv = ["refine", "uniform", mesh, "-o", out, "--geometry", junk]
    elif case == "naca":
        cfg.write_text('[[element]]\nname = "Wing"\nnaca = "\\u001b[2J' + "2" * 500 + '"\n')
        argv = ["generate", "--config", cfg, "-o", out]
    else:
        (tmp_path / "junk.gri").write_bytes(b"4 2 2\n0 0\n" + JUNK)
        argv = ["info", tmp_path / "junk.gri"]
    err = _fails_cleanly(argv, tmp_path, capsys).rstrip("\n")
    assert err.isprintable(), repr(err)
    assert len(err) < 300 + len(str(tmp_path)) * 2, err


@pytest.mark.parametrize("argv, expected", [
    (["generate", "--elements", "10"], "ask for more elements"),
    (["generate", "--config", "{cfg}"], "mesh.elements must be a whole number of triangles, got 'many'"),
    (["smooth", "{mesh}", "-o", "{tmp}/o.gri", "--omega", "0.1", "--slide"], "--slide needs the curves"),
    (["bench", "--cap", "0"], "--cap 0: expected a number of seconds > 0"),
])
def test_errors_speak_the_users_language(argv, expected, tmp_path, capsys):
    mesh = tmp_path / "m.gri"
    write_gri(random_mesh(30), mesh)
    cfg = tmp_path / "c.toml"
    cfg.write_text('[mesh]\nelements = "many"\n')
    err = _fails_cleanly([a.format(mesh=mesh, cfg=cfg, tmp=tmp_path) for a in argv], tmp_path, capsys)
    assert expected in err
    assert "None" not in err and "=None" not in err and "Error(" not in err


def test_refine_levels_beyond_any_memory_are_refused(tmp_path):
    import resource

    mesh = tmp_path / "m.gri"
    write_gri(random_mesh(30), mesh)

    def limit_memory():  # should the check go, the test fails with a MemoryError instead of filling the machine
        resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))

    r = subprocess.run([sys.executable, "-m", "airfoilmesh", "refine", "uniform", str(mesh), "-o",
                        str(tmp_path / "o.gri"), "--levels", "20"], capture_output=True, text=True, timeout=120,
                       preexec_fn=limit_memory)
    assert r.returncode == 2 and len(r.stderr.splitlines()) == 1, r.stderr
    assert "--levels 20: would make" in r.stderr and "expected at most 100,000,000" in r.stderr
    assert not (tmp_path / "o.gri").exists()


BLOCK_PEERS = '''
import sys


class _WithoutBenchExtra:
    """Makes scikit-fem and meshio unimportable, as in an installation without the bench extra."""

    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("skfem", "meshio"):
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return None


sys.meta_path.insert(0, _WithoutBenchExtra())
'''


def test_bench_without_the_bench_extra_says_how_to_install_the_peers(tmp_path):
    # a sitecustomize on PYTHONPATH blocks the peers in this process and in the bench's worker processes
    (tmp_path / "sitecustomize.py").write_text(BLOCK_PEERS)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")])}
    probe = subprocess.run([sys.executable, "-c", "import skfem"], env=env, capture_output=True, text=True,
                           timeout=60)
    assert probe.returncode == 1 and "No module named 'skfem'" in probe.stderr  # the block is real
    out = tmp_path / "bench.json"
    r = subprocess.run([sys.executable, "-m", "airfoilmesh", "bench", "--sizes", "300", "--repeat", "1",
                        "--no-memory", "--json", str(out)], env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    install = "pip install 'airfoilmesh[bench]' (from a source checkout: pip install '.[bench]')"
    assert [line for line in r.stderr.splitlines() if not line.startswith("airfoilmesh: bench: ")] == [
        f"airfoilmesh: warning: peers not installed, left out of the comparison: scikit-fem, meshio; install them "
        f"with {install}"]  # and a progress line per operation
    assert f"Note: peers not installed, left out of the comparison: scikit-fem, meshio; install them with " \
           f"{install}." in r.stdout
    assert "| gmsh |" in r.stdout and "scikit-fem |" not in r.stdout and "meshio ." not in r.stdout
    assert "- none: a slope needs two or more sizes >= 50,000" in r.stdout  # the slope section says why it is empty
    data = json.loads(out.read_text())
    assert data["missing_peers"] == ["scikit-fem", "meshio"]
    assert {row["library"] for row in data["rows"]} >= {"gmsh", "airfoilmesh .gri"}


def test_bench_names_exactly_the_peers_this_environment_lacks():
    """Whatever is installed here (the test extra has meshio, not scikit-fem): the peers named missing are exactly
    those that cannot be found, and the table's note appears only when one is missing."""
    import importlib.util

    from airfoilmesh.bench import PEERS, BenchResult, format_table, missing_peers

    expected = [name for name, module in PEERS.items() if importlib.util.find_spec(module) is None]
    assert missing_peers() == expected
    table = format_table(BenchResult(slopes={"connectivity / airfoilmesh": 1.0}, missing_peers=expected))
    assert ("not installed" in table) == bool(expected)


@pytest.mark.parametrize("text, expected", [
    ("[mesh]\nwall_size = true\n", "mesh.wall_size must be a finite number, got true"),
    ("[mesh]\nalgorithm = false\n", "mesh.algorithm = false"),
])
def test_config_booleans_read_as_the_config_writes_them(text, expected, tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text(text)
    err = _fails_cleanly(["generate", "--config", str(cfg), "-o", str(tmp_path / "o.gri")], tmp_path, capsys)
    assert expected in err and "True" not in err and "False" not in err


# ------------------------------------------------------------------------------ connectivity of a clockwise file
def _plain_gri(path):
    """Nodes (N, 2) and 1-based elements (M, 3) of an order-1, one-group .gri, read without airfoilmesh."""
    lines = [ln.split() for ln in path.read_text().splitlines() if ln.strip()]
    n_node, n_elem = int(lines[0][0]), int(lines[0][1])
    nodes = np.array(lines[1:1 + n_node], dtype=float)
    k = 2 + n_node
    for _ in range(int(lines[k - 1][0])):  # boundary groups: a header, then its faces
        k += 1 + int(lines[k][0])
    assert lines[k] == [str(n_elem), "1", "TriLagrange"]
    return nodes, np.array(lines[k + 1:k + 1 + n_elem], dtype=np.int64)


def _closure(nodes, elements, folder) -> np.ndarray:
    """Per element, |sum of n l| over its faces as the tables give them (face f opposite local node f, 1-based),
    the lengths from the file; and every interior face's two sides must be the same edge."""
    table = lambda name: np.loadtxt(folder / name, ndmin=2)  # noqa: E731
    i2e, b2e = table("I2E.txt").astype(np.int64), table("B2E.txt").astype(np.int64)
    normals_in, normals_b = table("In.txt"), table("Bn.txt")

    def face(e, f):  # the two nodes (1-based) of local face f of element e, both 1-based
        row = elements[e - 1]
        return row[[f % 3, (f + 1) % 3]]

    total = np.zeros((len(elements), 2))
    for (el, fl, er, fr), n in zip(i2e, normals_in):
        a, b = face(el, fl)
        assert {a, b} == set(face(er, fr).tolist()), "the two sides of an interior face are different edges"
        length = np.hypot(*(nodes[b - 1] - nodes[a - 1]))
        total[el - 1] += n * length
        total[er - 1] -= n * length
    for (e, f, _), n in zip(b2e, normals_b):
        a, b = face(e, f)
        total[e - 1] += n * np.hypot(*(nodes[b - 1] - nodes[a - 1]))
    return np.hypot(*total.T)


def test_connectivity_of_a_clockwise_file_writes_the_gri_its_tables_describe(tmp_path, capsys):
    from airfoilmesh import Mesh
    from conftest import circle_annulus

    mesh, _ = circle_annulus(n_wall=32)
    e = np.array(mesh.elements)
    e[::3] = e[::3][:, [0, 2, 1]]  # every third element clockwise, as in a real file that came out so
    source = write_gri(Mesh(mesh.nodes, e, {k: np.asarray(v) for k, v in mesh.boundaries.items()}),
                       tmp_path / "cw.gri")
    out = tmp_path / "tables"
    assert main(["connectivity", str(source), "-o", str(out)]) == 0
    stdout, err = capsys.readouterr()
    written = out / "cw.gri"
    warning = [ln for ln in err.splitlines() if "clockwise" in ln]
    assert len(warning) == 1 and "64 clockwise element(s) reoriented" in warning[0], err
    assert f"the tables describe the reoriented elements, written to {written}" in warning[0]
    assert str(written) in stdout.splitlines()
    nodes, elements = _plain_gri(written)
    assert (_closure(nodes, elements, out) < 1e-13).all()  # the tables describe the file written
    with pytest.raises(AssertionError, match="different edges"):  # and not the user's clockwise file
        _closure(*_plain_gri(source), out)


def test_connectivity_writes_no_gri_for_a_counter_clockwise_gri(test_gri, tmp_path, capsys):
    assert main(["connectivity", str(test_gri), "-o", str(tmp_path / "t")]) == 0
    assert "reoriented" not in capsys.readouterr().err
    assert sorted(p.name for p in (tmp_path / "t").iterdir()) == ["Area.txt", "B2E.txt", "Bn.txt", "I2E.txt",
                                                                  "In.txt"]
