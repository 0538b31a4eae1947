"""Gmsh .msh (4.1 ASCII and binary, 2.2 ASCII): round trips, Gmsh's own node orders, files made by Gmsh, files
opened by Gmsh, bad input."""

import warnings

import gmsh
import numpy as np
import pytest

from airfoilmesh import Mesh, verify
from airfoilmesh.formats.common import FormatError
from airfoilmesh.formats.gri import read_gri, write_gri
from airfoilmesh.formats.msh import LINE_TYPES, TRIANGLE_TYPES, msh_bytes, read_msh, write_msh
from airfoilmesh.formats.nodeorder import gri_from_recursive, recursive_order
from airfoilmesh.highorder import reference_nodes
from conftest import random_mesh
from formats_cases import assert_same_mesh, domain_left, high_order, square

VARIANTS = [("4.1", False), ("4.1", True), ("2.2", False)]
IDS = ["4.1-ascii", "4.1-binary", "2.2-ascii"]


@pytest.fixture
def session():
    gmsh.initialize(readConfigFiles=False, interruptible=False)
    gmsh.option.setNumber("General.Terminal", 0)
    yield gmsh
    gmsh.finalize()


def gmsh_mesh(session, geo_text: str, path, order: int = 1, version: float = 4.1, binary: bool = False):
    """Mesh a .geo with the Gmsh API and save it: a user's own Gmsh mesh."""
    geo = path.with_suffix(".geo")
    geo.write_text(geo_text)
    session.open(str(geo))
    session.model.mesh.generate(2)
    if order > 1:
        session.model.mesh.setOrder(order)
    session.option.setNumber("Mesh.MshFileVersion", version)
    session.option.setNumber("Mesh.Binary", int(binary))
    session.write(str(path))
    session.clear()
    return path


SQUARE_GEO = """SetFactory("Built-in");
Point(1) = {0, 0, 0, 0.25}; Point(2) = {1, 0, 0, 0.25}; Point(3) = {1, 1, 0, 0.25}; Point(4) = {0, 1, 0, 0.25};
Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 1};
Curve Loop(1) = {1, 2, 3, 4}; Plane Surface(1) = {1};
"""


# ------------------------------------------------------------------------------------------ round trips
@pytest.mark.parametrize("version,binary", VARIANTS, ids=IDS)
def test_round_trip_course_file(tmp_path, test_gri, version, binary):
    m = read_gri(test_gri)
    back = read_msh(write_msh(m, tmp_path / "t.msh", version, binary))
    assert_same_mesh(m, back)
    # .gri -> .msh -> .gri: the same file as .gri -> .gri
    write_gri(back, tmp_path / "t.gri")
    write_gri(m, tmp_path / "ref.gri")
    assert (tmp_path / "t.gri").read_bytes() == (tmp_path / "ref.gri").read_bytes()


@pytest.mark.parametrize("version,binary", VARIANTS, ids=IDS)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_round_trip_random_meshes(tmp_path, version, binary, seed):
    rng = np.random.default_rng(seed)
    m0 = random_mesh(150 + 50 * seed, seed=seed)
    m = m0.replace(nodes=m0.nodes * 123.456 + rng.standard_normal(2))  # awkward decimals
    nodes_before = m.nodes.copy()
    back = read_msh(write_msh(m, tmp_path / "r.msh", version, binary))
    assert_same_mesh(domain_left(m), back)  # the faces, stored either way, written with the domain on their left
    assert np.array_equal(m.nodes, nodes_before)  # the input is not changed


@pytest.mark.parametrize("version,binary", VARIANTS, ids=IDS)
@pytest.mark.parametrize("q", [2, 3])
def test_round_trip_high_order_mixed_groups_and_periodic(tmp_path, version, binary, q):
    m = high_order(square(6), q, split=20)  # an order-q group and an order-1 group, periodic left-right
    assert m.orders == (q, 1)
    back = read_msh(write_msh(m, tmp_path / "h.msh", version, binary))
    # faces of a group next to elements of two orders are written as lines of each order: the same faces,
    # grouped by order within the group
    assert_same_mesh(m, back, faces_exact=False)
    assert verify(back).ok


def test_periodic_round_trip_ungrouped(tmp_path):
    m = square(5, grouped=False)
    for version, binary in VARIANTS:
        back = read_msh(write_msh(m, tmp_path / "p.msh", version, binary))
        assert_same_mesh(m, back)
        assert verify(back).ok


def test_rotational_periodic_type_survives(tmp_path):
    m = square(3)
    theta = 0.3
    # the pairs of a rotation by theta about the origin: move the image nodes (the right side) onto the rotated
    # left side, a mesh that is not valid but whose transform is a rotation
    nodes = m.nodes.copy()
    a, b = m.periodic[0][1].T
    rot = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    nodes[a] = nodes[b] @ rot.T + [1.5, 0.2]
    r = m.replace(nodes=nodes, periodic=[("Rotational", m.periodic[0][1])], boundaries={})
    back = read_msh(write_msh(r, tmp_path / "rot.msh"))
    assert back.periodic[0][0] == "Rotational"
    assert np.array_equal(back.periodic[0][1], r.periodic[0][1])
    affine = _affine_of(tmp_path / "rot.msh")
    assert np.allclose(affine[:2, :2], rot) and np.allclose(affine[:2, 3], [1.5, 0.2])


def _affine_of(path) -> np.ndarray:
    text = path.read_text().split("$Periodic\n")[1].splitlines()
    return np.array([float(v) for v in text[2].split()[1:]]).reshape(4, 4)


# ------------------------------------------------------------------------------ Gmsh's node orders
@pytest.mark.parametrize("etype", sorted(TRIANGLE_TYPES))
def test_triangle_node_order_is_gmsh_s(session, etype):
    name, dim, order, n, coords, _ = session.model.mesh.getElementProperties(etype)
    assert (name, dim, order) == ("Triangle " + str(n), 2, TRIANGLE_TYPES[etype])
    ref = np.rint(np.asarray(coords).reshape(n, 2) * order).astype(int)
    assert np.array_equal(recursive_order(order), ref)
    # and the explicit conversion to .gri order puts every node at its .gri lattice point
    assert np.allclose(ref[gri_from_recursive(order)] / order, reference_nodes(order))


@pytest.mark.parametrize("etype", sorted(LINE_TYPES))
def test_line_node_order_is_gmsh_s(session, etype):
    _, dim, order, n, coords, _ = session.model.mesh.getElementProperties(etype)
    assert (dim, order, n) == (1, LINE_TYPES[etype], LINE_TYPES[etype] + 1)
    u = np.asarray(coords)  # in [-1, 1]: the two ends, then the inner nodes in order
    assert np.allclose(u, np.concatenate([[-1, 1], np.linspace(-1, 1, order + 1)[1:-1]]))


@pytest.mark.parametrize("version,binary", VARIANTS, ids=IDS)
def test_gmsh_set_order_mesh_reads_to_lattice_points(session, tmp_path, version, binary):
    # a real high-order Gmsh mesh of a flat square: each element's nodes, converted to .gri order, are the
    # lattice points of its straight triangle (node (i, j) at corner0 + i/q (corner1 - corner0) + j/q (...))
    path = gmsh_mesh(session, SQUARE_GEO + 'Physical Curve("Walls") = {1, 2, 3, 4};\n'
                                           'Physical Surface("Fluid") = {1};\n',
                     tmp_path / "sq3.msh", order=3, version=float(version), binary=binary)
    m = read_msh(path)
    assert m.orders == (3,)
    e = m.elements
    x = m.nodes[e]
    lattice = reference_nodes(3)
    expect = x[:, :1] + lattice[None, :, :1] * (x[:, 3:4] - x[:, :1]) + lattice[None, :, 1:] * (x[:, 9:10] - x[:, :1])
    assert np.allclose(x, expect, atol=1e-12)
    assert list(m.boundaries) == ["Walls"] and verify(m).ok


# ------------------------------------------------------------------------------ what Gmsh reads of ours
@pytest.mark.parametrize("version,binary", VARIANTS, ids=IDS)
@pytest.mark.parametrize("q", [1, 2, 3])
def test_gmsh_opens_our_files(session, tmp_path, version, binary, q):
    m = high_order(square(4), q) if q > 1 else random_mesh(200, seed=5)
    path = write_msh(m, tmp_path / "ours.msh", version, binary)
    session.open(str(path))
    names = {session.model.getPhysicalName(d, t): d for d, t in session.model.getPhysicalGroups()}
    assert names == {**{g: 1 for g in m.boundaries}, "Domain": 2}
    tags, xyz, _ = session.model.mesh.getNodes()
    assert len(tags) == m.n_nodes
    assert np.array_equal(xyz.reshape(-1, 3)[np.argsort(tags), :2], m.nodes)
    types, elem_tags, node_tags = session.model.mesh.getElements(2)
    assert [session.model.mesh.getElementProperties(t)[2] for t in types] == [q]
    assert sum(len(t) for t in elem_tags) == m.n_elements
    # Gmsh's nodes of each element, in Gmsh's order, are ours in .gri order once converted
    gm = np.asarray(node_tags[0], dtype=np.int64).reshape(m.n_elements, -1) - 1
    assert np.array_equal(gm[:, gri_from_recursive(q)], m.elements)
    for g, faces in m.boundaries.items():
        (dim, tag), = [(d, t) for d, t in session.model.getPhysicalGroups(1)
                       if session.model.getPhysicalName(d, t) == g]
        lines = [session.model.mesh.getElements(1, ent)[1] for ent in session.model.getEntitiesForPhysicalGroup(1, tag)]
        assert sum(len(x) for ls in lines for x in ls) == len(faces)


def test_gmsh_reads_our_periodic_links(session, tmp_path):
    for grouped in (True, False):
        m = square(4, grouped)
        write_msh(m, tmp_path / "per.msh")
        session.open(str(tmp_path / "per.msh"))
        found = []
        for _, tag in session.model.getEntities(1):
            master, nodes, masters, affine = session.model.mesh.getPeriodicNodes(1, tag)
            if len(nodes):
                found.append((np.stack([nodes, masters], 1).astype(np.int64) - 1, np.asarray(affine)))
        assert len(found) == 1
        pairs, affine = found[0]
        assert {tuple(x) for x in pairs.tolist()} == {tuple(x) for x in m.periodic[0][1].tolist()}  # Gmsh's own order
        assert np.allclose(affine.reshape(4, 4)[:3, 3], [1, 0, 0])
        session.clear()


# ------------------------------------------------------------------------------ meshes made by Gmsh
def test_users_own_geo_with_named_unnamed_physicals_and_points(session, tmp_path):
    geo = SQUARE_GEO + ('Physical Curve("Inflow") = {4};\nPhysical Curve(7) = {1, 3};\nPhysical Curve("Out") = {2};\n'
                        'Physical Point("Corner") = {1};\nPhysical Surface("Fluid") = {1};\n')
    for version, binary in VARIANTS:
        path = gmsh_mesh(session, geo, tmp_path / f"user{version}{binary}.msh", version=float(version), binary=binary)
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            m = read_msh(path)
        notes = [str(x.message) for x in w]
        assert len(notes) == 1 and "Group7" in notes[0] and "7" in notes[0]
        assert list(m.boundaries) == ["Inflow", "Group7", "Out"]  # by physical tag: 1, 7, 8 (points ignored)
        assert verify(m).ok
        assert {len(f) for f in m.boundaries.values()} == {4, 8}


def test_gmsh_mesh_without_physicals_groups_its_curves(session, tmp_path):
    path = gmsh_mesh(session, SQUARE_GEO, tmp_path / "plain.msh")
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        m = read_msh(path)
    assert len(w) == 1 and "no physical curve" in str(w[0].message)
    assert list(m.boundaries) == ["Curve1", "Curve2", "Curve3", "Curve4"]
    assert verify(m).ok


def test_clockwise_surface_is_reoriented(session, tmp_path):
    geo = SQUARE_GEO.replace("Curve Loop(1) = {1, 2, 3, 4}", "Curve Loop(1) = {-4, -3, -2, -1}")
    path = gmsh_mesh(session, geo + 'Physical Curve("All") = {1, 2, 3, 4};\nPhysical Surface("D") = {1};\n',
                     tmp_path / "cw.msh")
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        m = read_msh(path)
    assert any("clockwise" in str(x.message) for x in w)
    assert verify(m).ok


def test_embedded_curve_lines_are_left_out(session, tmp_path):
    geo = SQUARE_GEO + ('Point(5) = {0.3, 0.5, 0, 0.25}; Point(6) = {0.7, 0.5, 0, 0.25}; Line(5) = {5, 6};\n'
                        'Line{5} In Surface{1};\nPhysical Curve("Walls") = {1, 2, 3, 4};\n'
                        'Physical Curve("Wake") = {5};\n'
                        'Physical Surface("D") = {1};\n')
    path = gmsh_mesh(session, geo, tmp_path / "emb.msh")
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        m = read_msh(path)
    assert any("inside the domain" in str(x.message) for x in w)
    assert len(m.boundaries["Wake"]) == 0 and verify(m).ok


def test_gmsh_made_preset_round_trips_to_gri_and_back(tmp_path):
    from airfoilmesh import generate_preset

    gen = generate_preset(elements=1500)
    gmsh.initialize(readConfigFiles=False, interruptible=False)  # after generate, which opens its own session
    gmsh.option.setNumber("General.Terminal", 0)
    session = gmsh
    path = tmp_path / "preset.msh"
    (tmp_path / "preset.geo").write_text(gen.geo)
    session.open(str(tmp_path / "preset.geo"))
    session.model.mesh.generate(2)
    session.write(str(path))
    gmsh.finalize()
    m = read_msh(path)
    assert list(m.boundaries) == list(gen.mesh.boundaries)  # Bottom, Right, Left, Top, Slat, Main, Flap
    assert verify(m).ok
    write_gri(m, tmp_path / "preset.gri")
    g = read_gri(tmp_path / "preset.gri")
    for version, binary in VARIANTS:
        back = read_msh(write_msh(g, tmp_path / "again.msh", version, binary))
        assert_same_mesh(g, back)


def test_the_curved_preset_round_trips(tmp_path):
    from airfoilmesh import generate_preset
    from airfoilmesh.curving import curve

    gen = generate_preset(elements=1500)
    curved = curve(gen.mesh, 3, curves=gen.curves).mesh
    back = read_msh(write_msh(curved, tmp_path / "c.msh", "4.1", True))
    assert_same_mesh(domain_left(curved), back)
    assert verify(back).ok


# ------------------------------------------------------------------------------------------ bad input
def test_curved_quadrangles_are_a_clear_error(session, tmp_path):
    path = gmsh_mesh(session, SQUARE_GEO + "Recombine Surface{1};\n", tmp_path / "quads.msh", order=2)
    with pytest.raises(FormatError, match=r"quadrangle element.*Gmsh type 10.*expected triangles and 4-node") as err:
        read_msh(path)
    assert str(err.value).startswith(str(path))


def test_3d_elements_are_a_clear_error(session, tmp_path):
    session.model.add("box")
    session.model.occ.addBox(0, 0, 0, 1, 1, 1)
    session.model.occ.synchronize()
    session.option.setNumber("Mesh.MeshSizeMax", 0.5)
    session.model.mesh.generate(3)
    session.write(str(tmp_path / "box.msh"))
    with pytest.raises(FormatError, match="tetrahedron.*3D element"):
        read_msh(tmp_path / "box.msh")


def test_not_a_msh_file(tmp_path, test_gri):
    bad = tmp_path / "x.msh"
    bad.write_bytes(test_gri.read_bytes())
    with pytest.raises(FormatError, match=r"\.gri file; expected a Gmsh \.msh file"):
        read_msh(bad)


def test_ascii_block_structure_is_checked(tmp_path, test_gri):
    text = msh_bytes(read_gri(test_gri)).decode()
    # a token moved from one element line to the next: the totals agree, the lines do not
    body = text.split("$Elements\n")[1]
    lines = body.splitlines()
    k = next(i for i, ln in enumerate(lines) if ln.split() == ["2", "1", "2", "2"]) + 1  # the triangle block
    a, b = lines[k].split(), lines[k + 1].split()
    lines[k], lines[k + 1] = " ".join(a[:-1]), " ".join([a[-1], *b])
    bad = tmp_path / "shifted.msh"
    bad.write_text(text.split("$Elements\n")[0] + "$Elements\n" + "\n".join(lines) + "\n")
    line_no = text.split("$Elements\n")[0].count("\n") + 2 + k
    with pytest.raises(FormatError, match=rf"shifted\.msh:{line_no}: line has 3 values; expected 4"):
        read_msh(bad)


def test_truncated_binary_file(tmp_path, test_gri):
    data = msh_bytes(read_gri(test_gri), binary=True)
    bad = tmp_path / "cut.msh"
    bad.write_bytes(data[: data.index(b"$Elements") + 60])
    with pytest.raises(FormatError, match="ends early|fit in the file|does not end"):
        read_msh(bad)


def test_element_on_unknown_node(tmp_path, test_gri):
    text = msh_bytes(read_gri(test_gri), version="2.2").decode()
    bad = tmp_path / "node.msh"
    bad.write_text(text.replace("\n1 2 2 1 1 1 2 3\n", "\n1 2 2 1 1 1 2 9\n"))
    with pytest.raises(FormatError, match=r"node 9, which is not in \$Nodes"):
        read_msh(bad)


def test_unsupported_versions(tmp_path):
    for head, fragment in (("4.0 0 8", "version 4.0; expected 4.1 or 2.2"),
                           ("2.2 1 8", "binary version-2.2 file; expected ASCII")):
        bad = tmp_path / "v.msh"
        bad.write_text(f"$MeshFormat\n{head}\n$EndMeshFormat\n")
        with pytest.raises(FormatError, match=fragment):
            read_msh(bad)


def test_mesh_must_be_planar(tmp_path, test_gri):
    text = msh_bytes(read_gri(test_gri), version="2.2").decode()
    lines = text.split("\n")
    i = lines.index("$Nodes") + 2
    lines[i] = lines[i][: lines[i].rindex(" ")] + " 0.5"
    (tmp_path / "z.msh").write_text("\n".join(lines))
    with pytest.raises(FormatError, match="planar mesh"):
        read_msh(tmp_path / "z.msh")


def test_empty_group_survives(tmp_path):
    m = random_mesh(100, seed=4)
    m = m.replace(boundaries={**m.boundaries, "Unused": np.zeros((0, 2), dtype=np.int64)})
    for version, binary in VARIANTS:
        back = read_msh(write_msh(m, tmp_path / "e.msh", version, binary))
        assert list(back.boundaries) == list(m.boundaries) and len(back.boundaries["Unused"]) == 0


def test_group_names_with_spaces_and_quotes(tmp_path):
    m = random_mesh(100, seed=6)
    names = dict(zip(m.boundaries, ["far field", "a/b", "x.y", "wall_1"]))
    m = Mesh(m.nodes, m.elements, {names[k]: v for k, v in m.boundaries.items()})
    for version, binary in VARIANTS:
        back = read_msh(write_msh(m, tmp_path / "n.msh", version, binary))
        assert list(back.boundaries) == list(m.boundaries)


# ------------------------------------------------------------------------------ binary tables in blocks
def test_binary_tables_written_in_blocks_are_the_same_bytes(session, tmp_path, test_gri, monkeypatch):
    """The node and element tables are built a block of rows at a time in one reused buffer: with blocks of 7
    rows (the last one short, lines and triangles of order 2) the file is byte for byte the one written
    in a single block, Gmsh opens it and it reads back."""
    from airfoilmesh.formats import _msh_binary

    m = high_order(square(6), 2)
    for mesh in (read_gri(test_gri), m):
        whole = msh_bytes(mesh, binary=True)
        monkeypatch.setattr(_msh_binary.Table, "BLOCK_ROWS", 7)
        assert msh_bytes(mesh, binary=True) == whole
        path = write_msh(mesh, tmp_path / "blocks.msh", binary=True)
        assert path.read_bytes() == whole
        monkeypatch.undo()
        assert_same_mesh(read_msh(path), mesh)
        session.open(str(path))
        assert len(session.model.mesh.getNodes()[0]) == mesh.n_nodes
        session.clear()
