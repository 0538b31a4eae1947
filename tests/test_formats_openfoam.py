"""OpenFOAM polyMesh: our checker of OpenFOAM's rules (and that it fails where it must), the writer's files pass
it, cyclic patches from periodic pairs, read back, atomic folder writes, bad input."""

import dataclasses
import warnings

import numpy as np
import pytest

from airfoilmesh import InputError, Mesh, verify
from airfoilmesh.formats.common import FormatError
from airfoilmesh.formats.gri import read_gri
from airfoilmesh.formats.openfoam import check_polymesh, load_polymesh, polymesh, read_openfoam, write_openfoam
from conftest import random_mesh
from formats_cases import assert_same_mesh, high_order, square


def rules(pm) -> None:
    """The rules checked again here, plainly, face by face (slow; small meshes only): a second opinion on the
    vectorised checker."""
    n_int = len(pm.neighbour)
    pairs = list(zip(pm.owner[:n_int].tolist(), pm.neighbour.tolist()))
    assert all(o < n for o, n in pairs)
    assert pairs == sorted(pairs) and len(set(pairs)) == len(pairs)  # upper-triangular
    cells = {}
    for f in range(len(pm.faces)):
        pts = pm.points[pm.faces[f, : pm.sizes[f]]]
        area = 0.5 * sum(np.cross(pts[i], pts[(i + 1) % len(pts)]) for i in range(len(pts)))
        cells.setdefault(int(pm.owner[f]), []).append((area, pts.mean(axis=0)))
        if f < n_int:
            cells.setdefault(int(pm.neighbour[f]), []).append((-area, pts.mean(axis=0)))
    for faces in cells.values():
        total = sum(a for a, _ in faces)
        assert np.linalg.norm(total) <= 1e-12 * sum(np.linalg.norm(a) for a, _ in faces)
        centre = np.mean([x for _, x in faces], axis=0)
        for a, x in faces:
            assert np.dot(a, x - centre) > 0  # every face's normal points out of the cell it is listed for
    assert set(pm.faces.ravel().tolist()) == set(range(len(pm.points)))


def test_our_polymesh_passes_the_rules(tmp_path):
    m = random_mesh(120, seed=3)
    path = write_openfoam(m, tmp_path / "case")
    pm = load_polymesh(path)
    assert check_polymesh(pm).ok
    rules(pm)
    names = [p.name for p in pm.patches]
    assert names == [*m.boundaries, "front", "back"]
    assert [p.type for p in pm.patches] == ["patch"] * len(m.boundaries) + ["empty", "empty"]
    assert pm.n_cells == m.n_elements and len(pm.points) == 2 * m.n_nodes
    assert [p.n_faces for p in pm.patches[:-2]] == [len(f) for f in m.boundaries.values()]


@pytest.mark.parametrize("break_it,rule", [
    ("flip_internal", "normal does not point from owner to neighbour"),
    ("flip_boundary", "normal does not point out of their cell"),
    ("swap_order", "upper-triangular"),
    ("owner_above", "owner >= neighbour"),
    ("extra_point", "used by no face"),
    ("open_cell", "not closed"),
    ("patch_gap", "starts at face"),
])
def test_checker_fails_where_it_must(break_it, rule):
    pm, _ = polymesh(random_mesh(80, seed=1))
    assert check_polymesh(pm).ok
    faces, owner, nb, points = pm.faces.copy(), pm.owner.copy(), pm.neighbour.copy(), pm.points.copy()
    patches = [dataclasses.replace(p) for p in pm.patches]
    n_int = len(nb)
    if break_it == "flip_internal":
        faces[3] = faces[3, ::-1]
    elif break_it == "flip_boundary":
        faces[n_int + 1] = faces[n_int + 1, ::-1]
    elif break_it == "swap_order":
        faces[[0, 5]], owner[[0, 5]], nb[[0, 5]] = faces[[5, 0]], owner[[5, 0]], nb[[5, 0]]
    elif break_it == "owner_above":
        owner[2], nb[2] = nb[2], owner[2]
        faces[2] = faces[2, ::-1]
    elif break_it == "extra_point":
        points = np.vstack([points, [[9.0, 9.0, 0.0]]])
    elif break_it == "open_cell":
        # a face's point replaced by another: its cells' faces no longer close (moving a point would not:
        # the area vectors of any closed surface add up to zero)
        faces[0, 1] = (faces[0, 1] + 7) % len(points)
    elif break_it == "patch_gap":
        patches[1].start += 1
    report = check_polymesh(dataclasses.replace(pm, faces=faces, owner=owner, neighbour=nb, points=points,
                                                patches=patches))
    assert not report.ok and any(rule in p for p in report.problems), report.problems


def test_round_trip(tmp_path, test_gri):
    for m in (read_gri(test_gri), random_mesh(200, seed=7)):
        back = read_openfoam(write_openfoam(m, tmp_path / "c"))
        assert_same_mesh(m, back, faces_exact=False)
        assert verify(back).ok


def test_path_forms(tmp_path):
    m = random_mesh(60, seed=2)
    target = write_openfoam(m, tmp_path / "case")
    assert target == tmp_path / "case" / "constant" / "polyMesh"
    for path in (tmp_path / "case", target):
        assert_same_mesh(m, read_openfoam(path), faces_exact=False)


@pytest.mark.parametrize("grouped", [True, False])
def test_periodic_pairs_become_cyclic_patches(tmp_path, grouped):
    m = square(5, grouped)
    target = write_openfoam(m, tmp_path / "p")
    pm = load_polymesh(target)
    assert check_polymesh(pm).ok
    rules(pm)
    cyc = {p.name: p for p in pm.patches if p.type == "cyclic"}
    expect = {"Right": "Left", "Left": "Right"} if grouped else {"periodic1_a": "periodic1_b",
                                                                "periodic1_b": "periodic1_a"}
    assert {k: p.extra["neighbourPatch"] for k, p in cyc.items()} == expect
    assert len({p.n_faces for p in cyc.values()}) == 1
    # face i of one side is the image of face i of the other, point 0 against point 0 (1 to the right)
    a, b = cyc["Right" if grouped else "periodic1_a"], cyc["Left" if grouped else "periodic1_b"]
    fa = pm.faces[a.start : a.start + a.n_faces]
    fb = pm.faces[b.start : b.start + b.n_faces][:, [0, 3, 2, 1]]
    assert np.allclose(pm.points[fa] - pm.points[fb], [1.0, 0.0, 0.0])
    back = read_openfoam(target)
    assert_same_mesh(m, back, faces_exact=False, periodic="unordered")
    assert verify(back).ok


def test_curved_mesh_corners_warning_and_strict(tmp_path):
    m = high_order(random_mesh(80, seed=4), 2)
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        target = write_openfoam(m, tmp_path / "c")
    assert len(w) == 1 and "curved elements" in str(w[0].message)
    back = read_openfoam(target)
    assert np.array_equal(back.nodes[back.elements], m.nodes[np.asarray(m.corners)])
    with pytest.raises(InputError, match="curved elements"):
        write_openfoam(m, tmp_path / "strict", strict=True)
    assert not (tmp_path / "strict").exists()


def test_thickness(tmp_path):
    pm = load_polymesh(write_openfoam(random_mesh(40), tmp_path / "t", thickness=0.25))
    assert set(np.unique(pm.points[:, 2]).tolist()) == {0.0, 0.25}


def test_folder_write_is_atomic(tmp_path):
    good = random_mesh(60, seed=1)
    target = write_openfoam(good, tmp_path / "case")
    before = {p.name: p.read_bytes() for p in target.iterdir()}
    cw = Mesh(good.nodes, good.elements[:, [0, 2, 1]], dict(good.boundaries))  # clockwise: breaks the rules
    with pytest.raises(InputError, match="OpenFOAM's rules once extruded"):
        write_openfoam(cw, tmp_path / "case")
    assert {p.name: p.read_bytes() for p in target.iterdir()} == before  # the old mesh, untouched
    assert sorted(p.name for p in target.parent.iterdir()) == ["polyMesh"]  # no temporary left
    write_openfoam(random_mesh(90, seed=2), tmp_path / "case")  # replaced whole
    assert {p.name: p.read_bytes() for p in target.iterdir()} != before
    assert sorted(p.name for p in target.parent.iterdir()) == ["polyMesh"]


def test_group_named_like_an_empty_patch(tmp_path):
    m = random_mesh(40)
    m = Mesh(m.nodes, m.elements, dict(zip(["front", "b", "c", "d"], m.boundaries.values())))
    with pytest.raises(InputError, match="'front' has the name of an empty patch"):
        write_openfoam(m, tmp_path / "x")


def test_binary_and_missing_files(tmp_path):
    target = write_openfoam(random_mesh(40), tmp_path / "c")
    points = target / "points"
    points.write_bytes(points.read_bytes().replace(b"format      ascii;", b"format      binary;"))
    with pytest.raises(FormatError, match="format binary; expected ascii"):
        read_openfoam(target)
    points.unlink()
    with pytest.raises(FormatError, match="points: missing"):
        read_openfoam(target)
    with pytest.raises(FormatError, match="no polyMesh here"):
        read_openfoam(tmp_path)


def test_gzipped_files_read(tmp_path):
    import gzip

    m = random_mesh(50, seed=5)
    target = write_openfoam(m, tmp_path / "g")
    for f in list(target.iterdir()):
        (target / (f.name + ".gz")).write_bytes(gzip.compress(f.read_bytes()))
        f.unlink()
    assert_same_mesh(m, read_openfoam(target), faces_exact=False)


# ------------------------------------------------------------------------------ shapes real files have
ONE = Mesh([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], [[0, 1, 2]], {"Wall": [[0, 1], [1, 2], [2, 0]]})


def test_a_one_element_mesh_has_no_interior_faces_and_reads_back(tmp_path):
    """Its neighbour list is empty ('0 ( )'), which numpy 2.4 parsed as one label; OpenFOAM itself writes the
    owner list of one cell as the uniform list '5{0}'."""
    target = write_openfoam(ONE, tmp_path / "one")
    assert load_polymesh(target).neighbour.size == 0
    assert_same_mesh(ONE, read_openfoam(target), faces_exact=False)
    owner = (target / "owner").read_bytes()
    (target / "owner").write_bytes(owner[: owner.index(b"5\n(")] + b"5{0}\n")
    assert_same_mesh(ONE, read_openfoam(target), faces_exact=False)


H = 2e-5  # the edges of the two trailing-edge cells of the real file


def trailing_edge_cells(seed: int = 0) -> Mesh:
    """Two cells of edges 2e-5 at a trailing-edge corner (1, 0), every other node just before x = 1: the side
    faces' area vectors, computed from absolute coordinates, did not close to 1e-12 of the cells' size."""
    rng = np.random.default_rng(seed)
    nodes = np.array([[1.0, 0.0], [1 - H, 0.1 * H], [1 - 2 * H, 0.0], [1 - H, -0.1 * H]])
    nodes[1:] += rng.uniform(-0.05, 0.05, (3, 2)) * H
    return Mesh(nodes, [[0, 1, 3], [1, 2, 3]], {"Wall": [[0, 1], [1, 2], [2, 3], [3, 0]]})


def thin_pair_far_away(seed: int = 0) -> Mesh:
    """A thin pair of cells of edges 2e-5 near (1024, 1024)."""
    rng = np.random.default_rng(seed)
    nodes = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * H / 2 + rng.normal(0, 0.1 * H, (4, 2)) + 1024.0
    return Mesh(nodes, [[0, 1, 2], [0, 2, 3]], {"Wall": [[0, 1], [1, 2], [2, 3], [3, 0]]})


@pytest.mark.parametrize("make", [trailing_edge_cells, thin_pair_far_away])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_tiny_cells_far_from_the_origin_are_written_when_verify_passes(tmp_path, make, seed):
    m = make(seed)
    assert verify(m).ok
    for moved in (m, m.replace(nodes=m.nodes + 0.5)):  # the same cells elsewhere
        pm, _ = polymesh(moved)
        assert check_polymesh(pm).ok, check_polymesh(pm).problems
        back = read_openfoam(write_openfoam(moved, tmp_path / "c"))
        assert_same_mesh(moved, back, faces_exact=False)


def test_a_thin_extrusion_reads_back(tmp_path):
    """The planes z = 0 and z = thickness are told apart relative to the cells' own thickness."""
    m = thin_pair_far_away()
    assert_same_mesh(m, read_openfoam(write_openfoam(m, tmp_path / "t", thickness=1e-10)), faces_exact=False)


def test_the_refusal_sends_to_verify_only_when_verify_fails(tmp_path, monkeypatch):
    import airfoilmesh.formats.openfoam as foam

    good = random_mesh(40, seed=3)
    cw = Mesh(good.nodes, good.elements[:, [0, 2, 1]], dict(good.boundaries))  # clockwise: verify fails too
    with pytest.raises(InputError, match=r"rules once extruded: .* \(airfoilmesh verify names what is wrong"):
        write_openfoam(cw, tmp_path / "cw")
    monkeypatch.setattr(foam, "check_polymesh", lambda pm: foam.PolyMeshReport(["a rule broken"]))
    with pytest.raises(InputError) as err:  # a fault of the writer, on a mesh verify passes
        write_openfoam(good, tmp_path / "good")
    assert "passes airfoilmesh verify" in str(err.value) and "verify names" not in str(err.value)
    assert not (tmp_path / "good").exists()


def test_coordinates_beyond_the_bound_are_refused_before_any_arithmetic(tmp_path):
    nodes = square(3).nodes.copy()
    nodes[4] = [0.5, 1.2e164]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow warning: nothing computed with them
        with pytest.raises(InputError, match=r"c/constant/polyMesh: node 4 \(0-based\) has the coordinates "
                                             r"\[0\.5, 1\.2e\+164\]; expected \|x\|, \|y\| <= 1e\+150"):
            write_openfoam(square(3).replace(nodes=nodes), tmp_path / "c")
        target = write_openfoam(square(3), tmp_path / "c")
        points = (target / "points").read_text()
        first = points.index("\n(\n") + 3
        (target / "points").write_text(points[:first] + "(0 1.2e164 0)" + points[points.index("\n", first):])
        with pytest.raises(FormatError, match=r"point 0 is \[0\.0, 1\.2e\+164, 0\.0\]; expected \|x\|, \|y\| <= "):
            read_openfoam(target)
