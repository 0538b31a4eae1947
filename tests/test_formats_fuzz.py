"""Mutated .msh, .su2 and .vtu files: each reads into a mesh that verifies as conforming and oriented, or gives
one error naming the file (the CLI's exit 2); never another exception, never a hang. The cases found by a longer search
(5 x 14,000 mutated files) are kept as regression tests at the end."""

import re
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from airfoilmesh import verify
from airfoilmesh.errors import FileInputError, InputError
from airfoilmesh.formats.common import FormatError
from airfoilmesh.formats.msh import msh_bytes, read_msh
from airfoilmesh.formats.registry import read
from airfoilmesh.formats.su2 import su2_bytes
from airfoilmesh.formats.vtu import read_vtu, vtu_bytes
from conftest import random_mesh
from formats_cases import high_order, square
from mutations import EDITS, mutated, pick
from test_gri_hardening import assert_one_bounded_line, no_hang

MESHES = [random_mesh(12, seed=1), square(3), high_order(square(3), 2), high_order(random_mesh(10, seed=4), 3, split=4)]


def _base(kind: str) -> list[bytes]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # SU2: curved meshes written with their corners
        if kind == "su2":
            return [su2_bytes(m) for m in MESHES]
        if kind == "vtu":
            return [vtu_bytes(m) for m in MESHES]
        version, binary = {"msh41": ("4.1", False), "msh-binary": ("4.1", True), "msh22": ("2.2", False)}[kind]
        return [msh_bytes(m, version, binary) for m in MESHES]


KINDS = ["msh41", "msh-binary", "msh22", "su2", "vtu"]
BASE = {k: _base(k) for k in KINDS}
SUFFIX = {"su2": ".su2", "vtu": ".vtu"}
JUNK = [b"0", b"-1", b"1", b"2", b"3", b"9", b"15", b"99999999999999999999", b"1e3", b"nan", b"inf", b"-inf",
        b"1e400", b"0.5", b"abc", b"$Nodes", b"$EndElements", b"$Periodic", b"NMARK=", b"NELEM=", b"MARKER_TAG=",
        b"\xff", b"\x00", b"", b"1 2", b'"', b"<", b">", b'offset="0"', b'format="ascii"', b'NumberOfCells="3"']


def mutated_file(kind: str):
    return mutated(BASE[kind], JUNK, [e for e in EDITS if e != "blank line"])


def vtu_with_a_point_on_another() -> bytes:
    """MESHES[0] as .vtu with point 1's coordinates overwritten by point 0's (raw appended float64): the triangles
    of edge (0, 1) have exactly zero area, the topology is untouched (the damage a reader must refuse: read, it
    gives a mesh that verify calls not oriented)."""
    data = BASE["vtu"][0]
    offset = int(re.search(rb'<Points>\s*<DataArray[^>]*offset="(\d+)"', data).group(1))
    at = data.index(b'<AppendedData encoding="raw">\n_') + len(b'<AppendedData encoding="raw">\n_') + offset + 8
    return data[: at + 24] + data[at : at + 24] + data[at + 48 :]


EXAMPLES = {"vtu": [vtu_with_a_point_on_another()]}  # damaged files once found: always tried


@pytest.mark.parametrize("kind", KINDS)
def test_mutated_files_read_or_fail_cleanly(tmp_path, kind):
    path = tmp_path / f"mutated{SUFFIX.get(kind, '.msh')}"

    @settings(max_examples=150, deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
    @given(data=mutated_file(kind))
    def check(data):
        path.write_bytes(data)
        try:
            with no_hang(20), warnings.catch_warnings():
                warnings.simplefilter("ignore")
                mesh = read(path)
        except FileInputError as err:
            assert err.path == str(path)
            assert_one_bounded_line(err)
            return
        except InputError as err:  # the registry's: content that is another format than the extension says
            assert str(err).startswith(f"{path}: ") and "\n" not in str(err)
            return
        rep = verify(mesh)
        assert rep.oriented and np.isfinite(mesh.nodes).all(), rep.format()

    for data in EXAMPLES.get(kind, []):
        check = example(data=data)(check)
    check()


def test_the_zero_area_example_is_a_zero_area_file(tmp_path):
    """The fixed example is what it says: refused for its zero-area triangles, and edge (0, 1) is a mesh edge."""
    (tmp_path / "z.vtu").write_bytes(vtu_with_a_point_on_another())
    with pytest.raises(FormatError, match=r"z\.vtu: triangle \d+ has zero area \(corners \[.*\], 1-based\); "
                                          "expected a proper triangle"):
        read(tmp_path / "z.vtu")
    corners = MESHES[0].elements.tolist()
    assert any({0, 1} <= set(t) for t in corners)


_GENERATE = """
import hashlib, importlib, pkgutil, sys
sys.path.insert(0, {tests!r})
if {import_all}:
    import airfoilmesh
    for info in pkgutil.walk_packages(airfoilmesh.__path__, "airfoilmesh."):
        importlib.import_module(info.name)
from hypothesis import HealthCheck, given, settings
import test_formats_fuzz as t
seen = []
@settings(max_examples=60, deadline=None, derandomize=True, database=None, suppress_health_check=list(HealthCheck))
@given(data=t.mutated_file("vtu"))
def run(data):
    seen.append(hashlib.sha1(data).hexdigest())
run()
print(hashlib.sha1(" ".join(seen).encode()).hexdigest(), len(seen))
"""


def test_the_mutated_files_do_not_depend_on_the_modules_imported():
    """The same examples whether the run imported one module or all (the whole suite), as derandomize promises:
    the strategies draw booleans only, never the constants Hypothesis collects from the imported code."""
    import subprocess
    import sys
    from pathlib import Path

    tests = str(Path(__file__).parent)
    out = [subprocess.run([sys.executable, "-c", _GENERATE.format(tests=tests, import_all=flag)], capture_output=True,
                          text=True, check=True, timeout=300).stdout.split() for flag in (False, True)]
    assert out[0] == out[1] and out[0][1] == "60"


# ------------------------------------------------------------------------------- found by the longer search
def test_entity_counts_and_tags_that_are_not_whole_numbers(tmp_path):
    text = msh_bytes(random_mesh(12, seed=1)).decode()
    head, rest = text.split("$Entities\n")
    lines = rest.splitlines()
    for k, col, junk, what in ((0, 1, "nan", "an entity count"), (1, 8, "nan", "a physical tag"),
                               (1, 9, "inf", "numBounding")):
        bad = lines.copy()
        tokens = bad[k].split()
        tokens[col] = junk
        bad[k] = " ".join(tokens)
        (tmp_path / "e.msh").write_text(head + "$Entities\n" + "\n".join(bad) + "\n")
        with pytest.raises(FormatError, match=rf"e\.msh:{head.count(chr(10)) + 2 + k}: found {junk} for {what}; "
                                              "expected a whole number"):
            read_msh(tmp_path / "e.msh")


def test_msh22_affine_line_that_is_not_numbers(tmp_path):
    text = msh_bytes(square(3), version="2.2").decode()
    k = next(i for i, line in enumerate(text.splitlines()) if line.startswith("Affine"))
    lines = text.splitlines()
    lines[k] = lines[k][:-1] + "x"
    (tmp_path / "a.msh").write_text("\n".join(lines) + "\n")
    with pytest.raises(FormatError, match=rf"a\.msh:{k + 1}: an Affine line of \$Periodic holds 'Affine .*x'; "
                                          "expected 'Affine' and 16 numbers"):
        read_msh(tmp_path / "a.msh")


@pytest.mark.parametrize("attribute", ["offset", "NumberOfPoints", "NumberOfComponents"])
def test_vtu_attribute_that_is_not_a_count(tmp_path, attribute):
    data = vtu_bytes(random_mesh(12, seed=1))
    data = re.sub(rf'{attribute}="(\d+)"'.encode(), rf'{attribute}="\g<1>%"'.encode(), data, count=1)
    (tmp_path / "v.vtu").write_bytes(data)
    with pytest.raises(FormatError, match=rf"has {attribute}='\d+%'; expected a whole number >= 0"):
        read_vtu(tmp_path / "v.vtu")


@pytest.mark.parametrize("version", ["4.1", "2.2"])
def test_msh_node_coordinate_that_is_not_finite(tmp_path, version):
    mesh = random_mesh(12, seed=1)
    text = msh_bytes(mesh, version).decode()
    head, rest = text.split("$Nodes\n")
    x0 = re.search(r"\d\.\d{16}e[+-]\d\d", rest).group()  # the first node's x, as the writer formats it
    assert float(x0) == mesh.nodes[0, 0]
    (tmp_path / "n.msh").write_text(head + "$Nodes\n" + rest.replace(x0, "nan", 1))
    with pytest.raises(FormatError, match=r"n\.msh: node 1 has the coordinates \[nan, .*\]; expected finite numbers"):
        read_msh(tmp_path / "n.msh")


def test_msh_file_type_of_binary_junk_is_quoted_briefly(tmp_path):
    data = msh_bytes(random_mesh(12, seed=1), binary=True)
    (tmp_path / "t.msh").write_bytes(data.replace(b"4.1 1 8", b"4.1 " + bytes(range(128, 255)) * 4 + b" 8", 1))
    with pytest.raises(FormatError) as info:
        read_msh(tmp_path / "t.msh")
    assert "found file-type '" in str(info.value) and "..." in str(info.value)
    assert_one_bounded_line(info.value)


# ------------------------------------------------------------------------------------------------ OpenFOAM
def _polymesh_files(mesh) -> dict[str, bytes]:
    import tempfile

    from airfoilmesh.formats.openfoam import write_openfoam

    with tempfile.TemporaryDirectory() as tmp:
        pm = write_openfoam(mesh, tmp + "/case")  # the polyMesh folder
        return {p.name: p.read_bytes() for p in pm.iterdir()}


FOAM = [_polymesh_files(random_mesh(12, seed=1)), _polymesh_files(square(3))]


def _write_case(folder, files: dict[str, bytes]):
    pm = folder / "constant" / "polyMesh"
    pm.mkdir(parents=True, exist_ok=True)
    for name, data in files.items():
        (pm / name).write_bytes(data)
    return folder


@st.composite
def mutated_case(draw) -> dict[str, bytes]:
    """One of the FOAM cases with one of its files mutated (every choice from booleans: mutations.py)."""
    files = pick(draw, FOAM)
    which = pick(draw, ["points", "faces", "owner", "neighbour", "boundary"])
    return {**files, which: draw(mutated([files[which]], JUNK, [e for e in EDITS if e != "blank line"]))}


def test_mutated_polymesh_folders_read_or_fail_cleanly(tmp_path):
    from airfoilmesh.formats.openfoam import read_openfoam

    @settings(max_examples=150, deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
    @given(case_files=mutated_case())
    def check(case_files):
        case = _write_case(tmp_path / "case", case_files)
        try:
            with no_hang(20), warnings.catch_warnings():
                warnings.simplefilter("ignore")
                mesh = read_openfoam(case)
        except FileInputError as err:
            assert "polyMesh" in err.path
            assert_one_bounded_line(err)
            return
        assert verify(mesh).oriented

    check()


def test_polymesh_cell_labels_beyond_the_faces_and_points_not_finite(tmp_path):
    from airfoilmesh.formats.openfoam import read_openfoam

    files = dict(FOAM[0])
    owner = files["owner"].decode()
    body = owner[owner.index("(") + 1 :]
    first = re.search(r"\d+", body).group()
    files["owner"] = owner.replace(f"({body}", f"({body.replace(first, '9000000000000000000', 1)}", 1).encode()
    with pytest.raises(FormatError, match=r"cell labels up to 9000000000000000000 for \d+ faces; expected at most"):
        read_openfoam(_write_case(tmp_path / "labels", files))
    files = dict(FOAM[0])
    points = files["points"].decode()
    files["points"] = re.sub(r"-?\d\.\d{16}e[+-]\d\d", "1e400", points, count=1).encode()  # overflows to inf
    with pytest.raises(FormatError, match=r"polyMesh: the polyMesh breaks OpenFOAM's rules: point 0 is \[inf, .*\]; "
                                          "expected finite coordinates"):
        read_openfoam(_write_case(tmp_path / "nan", files))


# ------------------------------------------------------------------------------------------ long tokens
HUGE = [b"1" * 10_001, b"0" * 10_000 + b"1", b"9" * 30, b"1" * 100_000 + b"x", b"1." + b"1" * 100_000, b"1e99999",
        b"=" * 100_000, b"{" * 50_000, b"a" * 100_000, b"/*" * 20_000, b"1000000000000000{0}"]


def _text_bases() -> dict[str, list[tuple[str, dict[str, bytes]]]]:
    """Files whose tokens (for .vtu: attribute values) are replaced: (file name, files) per kind."""
    out = {k: [("m" + SUFFIX.get(k, ".msh"), {"m" + SUFFIX.get(k, ".msh"): b}) for b in BASE[k]]
           for k in ("msh41", "msh22", "su2", "vtu")}
    out["openfoam"] = [(name, {f"case/constant/polyMesh/{k}": v for k, v in files.items()}) for files in FOAM
                       for name in ("points", "faces", "owner", "neighbour", "boundary")]
    return out


def _spans(kind: str, data: bytes) -> list[tuple[int, int]]:
    pattern = rb'="(\d+)"' if kind == "vtu" else rb"\S+"
    return [m.span(1 if kind == "vtu" else 0) for m in re.finditer(pattern, data)]


@st.composite
def files_with_a_huge_token(draw) -> tuple[str, dict[str, bytes], str]:
    """(kind, files, the file to read) with one token of one file replaced by a huge one (choices from booleans)."""
    kind = pick(draw, ["msh41", "msh22", "su2", "vtu", "openfoam"])
    name, files = pick(draw, BASES_TEXT[kind])
    key = next(k for k in files if k.endswith(name))
    a, b = pick(draw, _spans(kind, files[key]))
    files = {**files, key: files[key][:a] + pick(draw, HUGE) + files[key][b:]}
    return kind, files, "case" if kind == "openfoam" else name


def _case(kind: str, name: str, file: str, where: bytes, token: bytes) -> tuple[str, dict[str, bytes], str]:
    """An example: in ``file`` of the base ``name`` of ``kind``, the first match of the group of the pattern
    ``where`` replaced by ``token``."""
    base = dict(BASES_TEXT[kind][[n for n, _ in BASES_TEXT[kind]].index(name)][1])
    key = next(k for k in base if k.endswith(file))
    a, b = re.search(where, base[key]).span(1)
    base[key] = base[key][:a] + token + base[key][b:]
    return kind, base, "case" if kind == "openfoam" else name


BASES_TEXT = _text_bases()


@settings(max_examples=80, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(case=files_with_a_huge_token())
@example(case=_case("msh22", "m.msh", "m.msh", rb'\n(1) 1 "', b"1" * 10_001))  # $PhysicalNames: int() raised
@example(case=_case("vtu", "m.vtu", "m.vtu", rb'NumberOfPoints="(\d+)"', b"1" * 10_001))  # an attribute: int() raised
@example(case=_case("openfoam", "owner", "owner", rb"\n(\d+)\n\(", b"0" * 10_000 + b"1"))  # a count: int() raised
@example(case=_case("openfoam", "owner", "owner", rb"\n(\d+\n\([^)]*\))", b"1000000000000000{0}"))  # MemoryError
@example(case=_case("openfoam", "boundary", "boundary", rb"Bottom\s*(\{)", b"a" * 50_000))  # a quadratic search: 138 s
@example(case=_case("openfoam", "boundary", "boundary", rb"Bottom\s*(\{)", b"{" * 50_000))  # was read as patches
@example(case=_case("openfoam", "points", "points", rb"\n\(\n(\()", b"/*_" * 70_000))  # unclosed comments: quadratic
@example(case=_case("su2", "m.su2", "m.su2", rb"(NPOIN=)", b"=" * 1_000_000))  # a search back per '=': quadratic
def test_a_huge_token_in_any_format_is_refused_in_one_line(tmp_path, case):
    kind, files, target = case
    for name, data in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_bytes(data)
    try:
        with no_hang(20), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            read(tmp_path / target, format="openfoam" if kind == "openfoam" else None)
    except (FileInputError, InputError) as err:
        assert str(err).startswith(str(tmp_path)) and "\n" not in str(err) and len(str(err)) < 600, str(err)
