"""read/write by extension and ``airfoilmesh convert``: every format round-trips .gri -> X -> .gri, and every bad
input of issue 14 part 5 exits 2 with one line and writes nothing."""

import subprocess
import sys
import warnings

import numpy as np
import pytest

import airfoilmesh as am
from airfoilmesh import InputError
from airfoilmesh.cli import main
from airfoilmesh.errors import FileInputError
from airfoilmesh.formats.gri import read_gri, write_gri
from airfoilmesh.formats.registry import FORMATS, format_of
from conftest import random_mesh
from formats_cases import assert_same_mesh, high_order, square

# format -> output name, whether faces come back in their order, how periodic pairs come back
TARGETS = {
    "gri": ("out.gri", True, "exact"),
    "msh": ("out.msh", True, "exact"),
    "msh-binary": ("out.msh", True, "exact"),
    "msh22": ("out.msh", True, "exact"),
    "su2": ("out.su2", False, None),
    "vtu": ("out.vtu", True, "exact"),
    "openfoam": ("case/", False, "unordered"),
}


def convert(*args) -> int:
    return main(["convert", *map(str, args)])


@pytest.mark.parametrize("fmt", list(TARGETS))
@pytest.mark.parametrize("case", ["course", "random", "periodic"])
def test_gri_to_format_to_gri(tmp_path, capsys, test_gri, fmt, case):
    m = {"course": lambda: read_gri(test_gri), "random": lambda: random_mesh(300, seed=11),
         "periodic": lambda: square(6)}[case]()
    src = write_gri(m, tmp_path / "in.gri")
    ref = read_gri(src)  # what the .gri holds (faces with the domain on their left)
    name, faces_exact, periodic = TARGETS[fmt]
    out = tmp_path / name
    assert convert(src, out, "--format", fmt) == 0
    assert convert(tmp_path / name.rstrip("/"), tmp_path / "back.gri", "--from", fmt) == 0
    back = read_gri(tmp_path / "back.gri")
    if periodic is None:  # SU2 holds no periodic pairs (a warning says so)
        assert back.periodic == ()
        back = back.replace(periodic=list(ref.periodic))
    assert_same_mesh(ref, back, faces_exact=faces_exact, periodic=periodic)


def test_high_order_through_the_formats_that_hold_it(tmp_path):
    m = high_order(random_mesh(150, seed=2), 3, split=40)
    src = write_gri(m, tmp_path / "q3.gri")
    ref = read_gri(src)
    for fmt in ("msh", "msh-binary", "msh22", "vtu"):
        out = tmp_path / f"q3.{'vtu' if fmt == 'vtu' else 'msh'}"
        am.write(ref, out, fmt)
        assert_same_mesh(ref, am.read(out), faces_exact=False)


def test_python_api_dispatches_on_the_extension(tmp_path):
    m = random_mesh(100, seed=1)
    for suffix in (".gri", ".msh", ".su2", ".vtu"):
        path = am.write(m, tmp_path / f"m{suffix}")
        assert_same_mesh(m, am.read(path), faces_exact=False)
    case = am.write(m, str(tmp_path / "foam") + "/")
    assert case.name == "polyMesh"
    assert format_of(tmp_path / "foam").name == "openfoam"  # an existing folder
    assert_same_mesh(m, am.read(tmp_path / "foam"), faces_exact=False)


def test_extensions_and_names_are_registered_once():
    exts = [e for f in FORMATS.values() for e in f.extensions]
    assert len(exts) == len(set(exts))
    assert set(FORMATS) == {"gri", "msh", "msh-binary", "msh22", "su2", "vtu", "openfoam"}


# ------------------------------------------------------------------------------------------ bad input
def one_line_error(capsys, status: int) -> str:
    err = capsys.readouterr().err
    assert status == 2
    assert err.count("\n") == 1 and err.startswith("airfoilmesh: error: "), err
    return err


def test_unknown_extension_lists_the_known_ones(tmp_path, capsys, test_gri):
    err = one_line_error(capsys, convert(test_gri, tmp_path / "out.stl"))
    for name in ("gri (.gri)", "msh (.msh)", "su2 (.su2)", "vtu (.vtu)", "openfoam (a folder", "msh-binary"):
        assert name in err
    assert not list(tmp_path.iterdir())
    err = one_line_error(capsys, convert(tmp_path / "in.xyz", tmp_path / "out.gri"))
    assert "'.xyz' is not a known mesh format" in err
    err = one_line_error(capsys, convert(test_gri, tmp_path / "o.msh", "--format", "stl"))
    assert "--format 'stl' is not a known format" in err


@pytest.mark.parametrize("wrong", [".msh", ".su2", ".vtu"])
def test_content_not_matching_its_extension(tmp_path, capsys, test_gri, wrong):
    bad = tmp_path / f"really_gri{wrong}"
    bad.write_bytes(test_gri.read_bytes())
    err = one_line_error(capsys, convert(bad, tmp_path / "out.gri"))
    assert "the content is a .gri file" in err and "as its extension says" in err
    assert not (tmp_path / "out.gri").exists()
    # and a .gri whose content is a .msh file
    msh = am.write(read_gri(test_gri), tmp_path / "m.msh")
    fake = tmp_path / "fake.gri"
    fake.write_bytes(msh.read_bytes())
    err = one_line_error(capsys, convert(fake, tmp_path / "out.su2"))
    assert "the content is a Gmsh .msh file, not a .gri file" in err
    assert not (tmp_path / "out.su2").exists()


def test_a_gmsh_quad_mesh_converts_to_paired_triangles_and_back_to_hexahedra(tmp_path, capsys):
    import gmsh

    from airfoilmesh.formats.openfoam import load_polymesh
    from airfoilmesh.formats.sidecar import find_sidecar_quads

    gmsh.initialize(readConfigFiles=False, interruptible=False)
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add("q")
    gmsh.model.occ.addRectangle(0, 0, 0, 1, 1)
    gmsh.model.occ.synchronize()
    gmsh.model.mesh.setRecombine(2, 1)
    gmsh.model.mesh.generate(2)
    n_quads = len(gmsh.model.mesh.getElementsByType(3)[0])
    gmsh.write(str(tmp_path / "quads.msh"))
    gmsh.finalize()
    assert convert(tmp_path / "quads.msh", tmp_path / "out.gri") == 0
    capsys.readouterr()
    tri = read_gri(tmp_path / "out.gri")  # .gri: the triangles; the sidecar: their pairs
    quads = find_sidecar_quads(tmp_path / "out.gri")
    assert n_quads > 4 and tri.n_elements == 2 * n_quads and len(quads) == n_quads
    assert am.verify(tri.replace(quads=quads)).ok
    assert convert(tmp_path / "out.gri", f"{tmp_path}/case/") == 0
    pm = load_polymesh(tmp_path / "case" / "constant" / "polyMesh")
    assert pm.n_cells == n_quads and (pm.sizes[-2 * n_quads:] == 4).all()  # front and back: 4-point faces


def test_su2_with_3d_elements(tmp_path, capsys):
    (tmp_path / "tet.su2").write_text("NDIME= 2\nNELEM= 1\n10 0 1 2 3\nNPOIN= 4\n0 0\n1 0\n0 1\n1 1\nNMARK= 0\n")
    err = one_line_error(capsys, convert(tmp_path / "tet.su2", tmp_path / "out.gri"))
    assert "tet.su2:3: found a tetrahedron (SU2 type 10, a 3D element)" in err
    (tmp_path / "vol.su2").write_text("NDIME= 3\nNELEM= 0\nNPOIN= 0\nNMARK= 0\n")
    err = one_line_error(capsys, convert(tmp_path / "vol.su2", tmp_path / "out.gri"))
    assert "found NDIME= 3; expected 2" in err
    assert not (tmp_path / "out.gri").exists()


def test_unnamed_physical_groups_warn_once(tmp_path, capsys):
    m = random_mesh(100, seed=3)
    text = am.write(m, tmp_path / "m.msh", "msh22").read_text()
    # take the names of two groups out of $PhysicalNames
    head, rest = text.split("$PhysicalNames\n")
    names, tail = rest.split("$EndPhysicalNames\n")
    lines = names.splitlines()
    kept = [ln for ln in lines[1:] if not ln.startswith(("1 1 ", "1 3 "))]
    (tmp_path / "unnamed.msh").write_text(head + "$PhysicalNames\n" + "\n".join([str(len(kept)), *kept]) +
                                          "\n$EndPhysicalNames\n" + tail)
    assert convert(tmp_path / "unnamed.msh", tmp_path / "out.gri") == 0
    err = capsys.readouterr().err
    assert err.count("airfoilmesh: warning:") == 1 and "Group1, Group3" in err
    assert list(read_gri(tmp_path / "out.gri").boundaries) == ["Group1", "Right", "Group3", "Left"]


def test_strict_refuses_and_writes_nothing(tmp_path, capsys):
    src = write_gri(high_order(random_mesh(60), 2), tmp_path / "q2.gri")
    for out in (tmp_path / "o.su2", f"{tmp_path}/case/"):
        err = one_line_error(capsys, convert(src, out, "--strict"))
        assert "curved elements" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["q2.gri"]
    assert convert(src, tmp_path / "o.su2") == 0
    err = capsys.readouterr().err
    assert err.count("airfoilmesh: warning:") == 1 and "written with their corners" in err


def test_output_checked_before_reading(tmp_path, capsys, test_gri):
    err = one_line_error(capsys, convert(test_gri, tmp_path / "missing" / "o.su2"))
    assert "does not exist" in err
    (tmp_path / "afile").write_text("x")
    err = one_line_error(capsys, convert(test_gri, tmp_path / "afile", "--format", "openfoam"))
    assert "is a file" in err


def test_convert_subprocess(tmp_path, test_gri):
    r = subprocess.run([sys.executable, "-m", "airfoilmesh", "convert", str(test_gri), str(tmp_path / "t.vtu")],
                       capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.strip() == str(tmp_path / "t.vtu") and r.stderr == ""
    r = subprocess.run([sys.executable, "-m", "airfoilmesh", "convert", str(test_gri), str(tmp_path / "t.obj")],
                       capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr


def test_write_keeps_the_mesh_unchanged(tmp_path):
    m = high_order(square(4), 2)
    before = (m.nodes.copy(), m.elements.copy(), {k: v.copy() for k, v in m.boundaries.items()})
    for fmt, out in (("msh", "a.msh"), ("vtu", "a.vtu"), ("su2", "a.su2"), ("openfoam", "case")):
        with pytest.warns(UserWarning) if fmt in ("su2", "openfoam") else _nothing():
            am.write(m, tmp_path / out, fmt)
    assert np.array_equal(m.nodes, before[0]) and np.array_equal(m.elements, before[1])
    assert all(np.array_equal(m.boundaries[k], v) for k, v in before[2].items())


class _nothing:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def test_api_errors_are_input_errors(tmp_path):
    with pytest.raises(InputError, match="not a known mesh format"):
        am.write(random_mesh(20), tmp_path / "x.dat")



@pytest.mark.parametrize("fmt", list(TARGETS))
def test_every_reader_refuses_a_coordinate_beyond_the_bound(tmp_path, fmt):
    # beyond 1e150 the products of coordinate differences overflow: the areas (and the orientation) are lost
    nodes = square(3).nodes.copy()
    nodes[4] = [0.5, 1.2e164]
    path = tmp_path / TARGETS[fmt][0]
    if fmt == "openfoam":  # its writer checks the extruded mesh: it refuses the coordinates before computing
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            with pytest.raises(InputError, match=r"<= 1e\+150 \(beyond, areas overflow float64\)"):
                am.formats.write(square(3).replace(nodes=nodes), path, format=fmt)
        return  # its reader: test_formats_openfoam.py
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        am.formats.write(square(3).replace(nodes=nodes), path, format=fmt)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # refused before anything is computed with them: no overflow warning
        with pytest.raises(FileInputError, match=r"<= 1e\+150 \(beyond, areas overflow float64\)"):
            am.formats.read(path, format=fmt)


@pytest.mark.parametrize("fmt", list(TARGETS))
def test_every_reader_refuses_a_triangle_of_zero_area_against_its_size(tmp_path, fmt):
    # a sliver whose area is 1e-14 of its longer edge squared: rounding decides its orientation, so every reader
    # refuses it, as the .gri reader does (twice the area at most 1e-13 of that square)
    sliver = am.Mesh([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 1e-14]],
                     [[0, 1, 4], [4, 1, 2], [4, 2, 3], [0, 4, 3]], {"Wall": [[0, 1], [1, 2], [2, 3], [3, 0]]})
    path = tmp_path / TARGETS[fmt][0]
    am.formats.write(sliver, path, format=fmt)
    with pytest.raises(FileInputError, match=r"(triangle 1|element) has zero area \(corners \[1, 2, 5\]"):
        am.formats.read(path, format=fmt)


# ------------------------------------------------------------------------------- one rule for every command
def test_every_strict_refusal_names_the_file(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    write_gri(high_order(random_mesh(40, seed=2), 3), "q3.gri")
    write_gri(square(3), "periodic.gri")
    for src, out, what in (("q3.gri", "q3s.su2", "SU2 holds straight triangles only"),
                           ("periodic.gri", "p.su2", "SU2 meshes hold no periodic pairs"),
                           ("q3.gri", "case/", "OpenFOAM holds straight cells only")):
        err = one_line_error(capsys, convert(src, out, "--strict"))
        assert err.startswith(f"airfoilmesh: error: {out.rstrip('/')}: {what}"), err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["periodic.gri", "q3.gri"]
    with pytest.raises(InputError, match=r"^q3s\.su2: SU2 holds straight triangles only"):
        am.write(read_gri("q3.gri"), "q3s.su2", strict=True)


@pytest.mark.parametrize("fmt", ["gri", "msh", "msh-binary", "msh22", "su2", "vtu"])
@pytest.mark.parametrize("name", ["mesh.dat", "mesh"])
def test_a_file_of_unknown_extension_is_read_by_its_content(tmp_path, fmt, name):
    m = random_mesh(60, seed=4)
    written = am.write(m, tmp_path / {"su2": "m.su2", "vtu": "m.vtu", "gri": "m.gri"}.get(fmt, "m.msh"), fmt)
    (tmp_path / name).write_bytes(written.read_bytes())
    assert_same_mesh(am.read(written), am.read(tmp_path / name))


def test_a_file_of_unknown_extension_and_content_is_refused_listing_the_formats(tmp_path):
    (tmp_path / "notes.txt").write_text("hello\n")
    with pytest.raises(InputError, match=r"notes\.txt: extension '\.txt' is not a known mesh format and its content "
                                         r"is none of them either; expected one of: gri \(\.gri\), msh"):
        am.read(tmp_path / "notes.txt")


def test_write_refuses_an_unknown_extension_before_any_work(tmp_path):
    with pytest.raises(InputError, match=r"x\.dat: extension '\.dat' is not a known mesh format; expected one of"):
        am.formats.write(object(), tmp_path / "x.dat")  # not a mesh: any work would fail otherwise
    assert not list(tmp_path.iterdir())


def test_check_writable_refuses_a_name_before_any_meshing(tmp_path):
    from airfoilmesh.formats.registry import check_writable

    assert check_writable(tmp_path / "a.gri").name == "gri"
    assert check_writable(str(tmp_path / "case") + "/", mesh_order=1, strict=True).name == "openfoam"
    assert check_writable(tmp_path / "q3.vtu", mesh_order=3, strict=True).name == "vtu"  # it holds curved meshes
    assert check_writable(tmp_path / "q3.su2", mesh_order=3).name == "su2"  # without strict: a warning on writing
    assert check_writable(tmp_path / "p.su2", mesh_order=1, strict=True).name == "su2"  # periodic not known
    with pytest.raises(InputError, match=r"out\.stl: extension '\.stl' is not a known mesh format; expected one of: "
                                         r"gri \(\.gri\), msh \(\.msh\), msh-binary \(--format only\)"):
        check_writable(tmp_path / "out.stl")
    with pytest.raises(InputError, match="--format 'stl' is not a known format"):
        check_writable(tmp_path / "out.msh", "stl")
    with pytest.raises(InputError, match=r"q3\.su2: SU2 holds straight triangles only .* \(order 3\)"):
        check_writable(tmp_path / "q3.su2", mesh_order=3, strict=True)
    with pytest.raises(InputError, match=r"p\.su2: SU2 meshes hold no periodic pairs"):
        check_writable(tmp_path / "p.su2", mesh_order=1, strict=True, periodic=True)
    with pytest.raises(InputError, match=r"case: OpenFOAM holds straight cells only"):
        check_writable(tmp_path / "case", "openfoam", mesh_order=2, strict=True)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        check_writable(tmp_path / "missing" / "a.msh")
    assert not list(tmp_path.iterdir())  # nothing written
