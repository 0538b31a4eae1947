"""Smoke test of the benchmark: it runs, compares with the peers it finds, and reports slopes and memory.

Every test that starts a process has a timeout, so a hang fails instead of blocking the suite."""

import json
import multiprocessing
import subprocess
import sys
import time

import numpy as np
import pytest

from airfoilmesh import GriError, verify
from airfoilmesh.bench import bench_mesh, format_table, run_bench
from airfoilmesh.cli import main

TIMEOUT = 300  # seconds; the runs here take a few


def _bench_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "airfoilmesh", "bench", *args], capture_output=True, text=True,
                          timeout=TIMEOUT)


def test_bench_mesh_is_valid_and_shuffled():
    mesh, curves = bench_mesh(3000, seed=2)
    assert abs(mesh.n_elements - 3000) < 0.1 * 3000
    assert verify(mesh).ok
    wall = np.unique(mesh.boundaries["Wall"])
    assert curves["Wall"].project(mesh.nodes[wall])[2].max() < 1e-15
    # numbering is shuffled: neighbouring elements do not have neighbouring indices
    assert np.abs(np.diff(mesh.elements[:, 0])).mean() > mesh.n_nodes / 10


def test_run_bench_small():
    result = run_bench(sizes=(2000, 8000), repeat=1, slope_from=0, timeout=TIMEOUT, meshes=("annulus",),
                       first_calls=False)
    ops = {(r.operation, r.library) for r in result.rows}
    for op in ("uniform refinement", "local refinement 10%", "connectivity", "file write", "file read"):
        assert any(o == op and lib.startswith("airfoilmesh") for o, lib in ops), op
    assert ("uniform refinement", "gmsh") in ops  # gmsh is always installed
    notes = {(r.operation, r.library): r.note for r in result.rows if r.elements == result.rows[-1].elements}
    for op in ("curve walls to q=3", "certify curved elements (walls q=3)", "curve every element to q=3",
               "certify every element (q=3)"):
        assert notes[(op, "airfoilmesh")].startswith("min scaled Jacobian 0.9"), (op, notes)
    # Gmsh's setOrder(3) on a discrete model knows no curve: its elements stay straight, scaled Jacobian 1; with
    # the wall on its circle it places the wall nodes as we do (evenly in angle), so the elements are ours
    op = "curve every element to q=3"
    assert notes[(op, "gmsh setOrder(3), discrete")] == "min scaled Jacobian 1.0000"
    assert notes[(op, "gmsh setOrder(3), wall on its circle")] == notes[(op, "airfoilmesh")]
    assert all(r.seconds is not None and r.seconds > 0 for r in result.rows)
    assert any(r.peak_bytes for r in result.rows if r.library.startswith("airfoilmesh"))
    for op, low, high in (("generate NACA 0012 preset (layers, y+ 1)", 15_000, 22_000),  # issue 20's rows
                          ("generate three-element with layers (y+ 1)", 25_000, 36_000)):
        rows = [r for r in result.rows if r.operation == op]
        assert len(rows) == 2  # at each size (both small): its own mesh, the same each time
        for row in rows:
            assert low <= row.elements <= high and row.note.endswith(" quads"), (op, row)
            assert row.note.startswith(f"{row.elements:,} elements")
    assert len(result.slopes) >= 5 and all(np.isfinite(v) for v in result.slopes.values())
    table = format_table(result)
    assert "| uniform refinement |" in table and "x |" in table and "bytes per output element" in table


def test_bench_cli_json(tmp_path):
    out = tmp_path / "bench.json"
    r = _bench_cli("--sizes", "2000", "--repeat", "1", "--no-memory", "--no-peers", "--json", str(out))
    assert r.returncode == 0, r.stderr
    data = json.loads(out.read_text())
    assert {r["library"] for r in data["rows"]} >= {"airfoilmesh (snapped)", "airfoilmesh .gri"}
    assert "connectivity" in r.stdout


def test_bench_bad_sizes(capsys):
    assert main(["bench", "--sizes", "10"]) == 2
    assert "sizes must be >= 100" in capsys.readouterr().err


def _child_environ() -> dict:
    import os

    return dict(os.environ)


def test_child_processes_get_the_malloc_settings_and_the_parent_keeps_its_own(monkeypatch):
    import multiprocessing
    import os

    from airfoilmesh.bench import KEEP_MEMORY_ENV, _environ

    monkeypatch.setenv("MALLOC_TRIM_THRESHOLD_", "123")
    monkeypatch.delenv("MALLOC_MMAP_MAX_", raising=False)
    with _environ(KEEP_MEMORY_ENV), multiprocessing.get_context("spawn").Pool(1) as pool:
        child = pool.apply_async(_child_environ).get(TIMEOUT)
    assert {k: child[k] for k in KEEP_MEMORY_ENV} == KEEP_MEMORY_ENV
    assert os.environ["MALLOC_TRIM_THRESHOLD_"] == "123" and "MALLOC_MMAP_MAX_" not in os.environ
    r = _bench_cli("--sizes", "1000", "--repeat", "1", "--no-memory", "--no-peers", "--system-malloc")
    assert r.returncode == 0, r.stderr


def _raise_gri_error(path: str):
    raise GriError(path, 3, "found 'x'; expected a number")


class _Unpicklable(Exception):
    def __init__(self, a, b):  # pickle rebuilds from args = ("a and b",): one argument short
        super().__init__(f"{a} and {b}")


def _raise_unpicklable():
    raise _Unpicklable(1, 2)


def _sleep(seconds: float) -> float:
    time.sleep(seconds)
    return seconds


def test_a_worker_that_raises_returns_its_error_instead_of_hanging():
    from airfoilmesh.bench import _in_child

    with multiprocessing.get_context("spawn").Pool(1) as pool:
        with pytest.raises(GriError, match=r"^case\.gri:3: found 'x'; expected a number$") as info:
            _in_child(pool, _raise_gri_error, ("case.gri",), 60)
        assert info.value.line == 3
        with pytest.raises(RuntimeError, match=r"^_Unpicklable: 1 and 2$"):
            _in_child(pool, _raise_unpicklable, (), 60)
        assert _in_child(pool, _sleep, (0.0,), 60) == 0.0  # the worker still answers
        with pytest.raises(TimeoutError, match="within 0.5 s"):
            _in_child(pool, _sleep, (60.0,), 0.5)


def test_grid_meshes_are_valid_and_numbered_as_named():
    from airfoilmesh.bench import grid_mesh

    local, shuffled = grid_mesh(3000, "local", seed=1), grid_mesh(3000, "shuffled", seed=1)
    for mesh in (local, shuffled):
        assert abs(mesh.n_elements - 3000) < 0.1 * 3000 and verify(mesh).ok
        assert np.abs(np.diff(mesh.elements[:, 0])).mean() > mesh.n_nodes / 10  # elements shuffled
    spread = [np.ptp(m.elements, axis=1).max() for m in (local, shuffled)]
    width = int(round(np.sqrt(local.n_nodes)))
    assert spread[0] <= width + 1 < mesh.n_nodes / 4 < spread[1]  # neighbours numbered nearby, or anywhere
    np.testing.assert_array_equal(np.sort(local.nodes, axis=0), np.sort(shuffled.nodes, axis=0))


def test_bench_prints_a_progress_line_per_operation_and_no_blank_lines(tmp_path):
    # piped, as a user who sends the table to a file sees it: stdout is the table alone (the peers' libraries print
    # blank lines, and the table has no leading or doubled ones); stderr a line per operation as it is timed
    out = tmp_path / "bench.json"
    r = _bench_cli("--sizes", "300", "--repeat", "1", "--no-memory", "--no-first-calls", "--json", str(out))
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("Machine: ") and "\n\n\n" not in r.stdout and not r.stdout.endswith("\n\n")
    rows = json.loads(out.read_text())["rows"]
    progress = [line for line in r.stderr.splitlines() if line.startswith("airfoilmesh: bench: ")]
    assert len(progress) == len(rows) and len({line for line in progress}) == len(progress)
    for line, row in zip(progress, rows):
        assert f"{row['elements']:,} elements, {row['mesh']}: {row['operation']}, {row['library']}: " in line
        assert line.endswith(" s")


def test_first_calls_are_timed_in_fresh_processes_and_reported():
    lines = []
    result = run_bench(sizes=(400,), repeat=2, memory=False, peers=False, meshes=("grid-local",), log=lines.append,
                       timeout=TIMEOUT)
    assert {r.mesh for r in result.rows} == {"grid-local"} and len(result.rows) == 5
    assert all(r.first is not None and r.first > 0 for r in result.rows)
    firsts = [line for line in lines if ": first call " in line]
    assert len(firsts) == 5 and len(lines) == 10
    table = format_table(result)
    assert "| connectivity, airfoilmesh | grid-local |" in table and "µs per element" in table
    assert "| operation | elements | library |" not in table  # no annulus table without annulus rows


def test_linearity_lines_compare_the_largest_size_with_1m():
    from airfoilmesh.bench import BenchResult, Row

    rows = [Row("connectivity", "airfoilmesh", n, t, mesh="grid-local", first=2 * t)
            for n, t in ((1_000_000, 0.2), (4_000_000, 1.0), (16_000_000, 4.8))]
    table = format_table(BenchResult(rows=rows))
    assert "- connectivity / airfoilmesh (grid-local): 1.50 warm, 1.50 first call" in table


def test_bench_cli_times_the_meshes_asked_for(tmp_path):
    out = tmp_path / "bench.json"
    r = _bench_cli("--sizes", "300", "--repeat", "1", "--no-memory", "--no-first-calls", "--meshes", "grid-shuffled",
                   "--json", str(out))
    assert r.returncode == 0, r.stderr
    rows = json.loads(out.read_text())["rows"]
    assert {row["mesh"] for row in rows} == {"grid-shuffled"} and len(rows) == 5
    assert "| connectivity, airfoilmesh | grid-shuffled |" in r.stdout
    bad = _bench_cli("--sizes", "300", "--meshes", "torus")
    assert bad.returncode == 2 and "invalid choice: 'torus'" in bad.stderr
