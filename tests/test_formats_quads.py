"""Quads in the files (issue 20 points 2 and 7): the formats that carry quads write each pair of
``Mesh.quads`` as one quadrilateral (OpenFOAM: one hexahedron), ``triangles=True`` / ``--triangles`` splits them,
and every reader turns a file's quads back into paired triangles (Gmsh's own quad layers included)."""

from __future__ import annotations

import collections

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import airfoilmesh as am
from airfoilmesh.cli import main
from airfoilmesh.errors import FileInputError
from airfoilmesh.formats.gri import read_gri
from airfoilmesh.formats.openfoam import load_polymesh
from airfoilmesh.formats.sidecar import find_sidecar_quads
from airfoilmesh.topology import mesh_edges
from conftest import random_mesh
from layer_meshes import circle_layers, naca_layers

#: name -> (file name, registry format): every writer that carries quads, each Gmsh variant
TARGETS = {"msh41": ("m.msh", "msh"), "msh41-binary": ("m.msh", "msh-binary"), "msh22": ("m.msh", "msh22"),
           "su2": ("m.su2", "su2"), "vtu": ("m.vtu", "vtu"), "openfoam": ("case/", "openfoam")}


def out(tmp_path, name: str) -> str:
    """The output path of writer ``name`` in a folder of its own under ``tmp_path`` (made here)."""
    (tmp_path / name).mkdir(exist_ok=True)
    return f"{tmp_path}/{name}/{TARGETS[name][0]}"


def rows(a) -> set:
    return {tuple(r) for r in np.asarray(a).tolist()}


def unpaired(mesh) -> set:
    lone = np.ones(mesh.n_elements, dtype=bool)
    lone[np.asarray(mesh.quads).ravel()] = False
    return rows(np.asarray(mesh.corners)[lone])


def assert_same_cells(a, b):
    """Same nodes, the same quads (each the same four nodes from the same first corner), the same unpaired triangles,
    the same boundary faces (as unordered pairs)."""
    assert np.array_equal(a.nodes, b.nodes)
    assert len(b.quads) == len(a.quads) and rows(b.quad_nodes) == rows(a.quad_nodes)
    assert unpaired(b) == unpaired(a)
    assert list(b.boundaries) == list(a.boundaries)
    for k in a.boundaries:
        assert {frozenset(f) for f in a.boundaries[k].tolist()} == {frozenset(f) for f in b.boundaries[k].tolist()}


def randomly_paired(n_points: int, seed: int, share: float = 0.7):
    """A random Delaunay mesh with a random share of its convex neighbour pairs made quads."""
    mesh = random_mesh(n_points, seed=seed)
    rng = np.random.default_rng(seed)
    topo = mesh_edges(mesh)
    inner = np.flatnonzero(topo.second >= 0)
    rng.shuffle(inner)
    used = np.zeros(mesh.n_elements, dtype=bool)
    pairs = []
    for e in inner[: int(share * len(inner))]:  # a greedy matching: small meshes only
        a, b = int(topo.first[e] // 3), int(topo.second[e] // 3)
        if not (used[a] or used[b]):
            used[a] = used[b] = True
            pairs.append((a, b) if rng.random() < 0.5 else (b, a))
    trial = mesh.replace(quads=pairs)
    p = trial.nodes[trial.quad_nodes]
    d1, d2 = np.roll(p, -1, axis=1) - p, np.roll(p, 1, axis=1) - p
    turn = d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]
    convex = (turn > 1e-3 * np.abs(turn).max()).all(axis=1)  # OpenFOAM's cells must be convex
    return mesh.replace(quads=np.asarray(pairs)[convex])


# ------------------------------------------------------------------------------------------ round trips
@pytest.mark.parametrize("name", list(TARGETS))
@pytest.mark.parametrize("layers", [circle_layers, naca_layers], ids=["circle", "naca"])
def test_layer_meshes_round_trip_with_their_quads(tmp_path, name, layers):
    mesh = layers().mesh
    back = am.read(am.write(mesh, out(tmp_path, name), TARGETS[name][1]))
    assert_same_cells(mesh, back)
    assert am.verify(back).ok


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 10**6), n=st.integers(20, 150))
def test_random_pairings_round_trip_in_every_format(tmp_path_factory, seed, n):
    mesh = randomly_paired(n, seed)
    folder = tmp_path_factory.mktemp("q")
    for name, (_, fmt) in TARGETS.items():
        back = am.read(am.write(mesh, out(folder, name), fmt))
        assert_same_cells(mesh, back)


@pytest.mark.parametrize("name", list(TARGETS))
def test_triangles_true_splits_every_quad(tmp_path, name):
    mesh = naca_layers().mesh
    back = am.read(am.write(mesh, out(tmp_path, name), TARGETS[name][1], triangles=True))
    assert len(back.quads) == 0 and back.n_elements == mesh.n_elements
    assert rows(back.corners) == rows(mesh.corners)


def test_the_writers_own_triangles_option(tmp_path):
    from airfoilmesh.formats.msh import write_msh
    from airfoilmesh.formats.openfoam import write_openfoam
    from airfoilmesh.formats.su2 import write_su2
    from airfoilmesh.formats.vtu import write_vtu

    mesh = circle_layers().mesh
    for write, name in ((write_msh, "a.msh"), (write_su2, "a.su2"), (write_vtu, "a.vtu"), (write_openfoam, "case")):
        assert len(am.read(write(mesh, tmp_path / name, triangles=True)).quads) == 0
        assert len(am.read(write(mesh, tmp_path / name)).quads) == len(mesh.quads)


def test_openfoam_writes_one_hexahedron_per_quad(tmp_path):
    mesh = naca_layers().mesh
    pm = load_polymesh(am.write(mesh, f"{tmp_path}/case/"))
    n_cells = mesh.n_elements - len(mesh.quads)
    assert pm.n_cells == n_cells
    front = pm.sizes[-2 * n_cells : -n_cells]
    assert collections.Counter(front.tolist()) == {4: len(mesh.quads), 3: n_cells - len(mesh.quads)}
    split = load_polymesh(am.write(mesh, f"{tmp_path}/tri/", triangles=True))
    assert split.n_cells == mesh.n_elements and (split.sizes[-mesh.n_elements :] == 3).all()


# ------------------------------------------------------------------------------------------ other tools
@pytest.mark.parametrize("name", ["msh41", "msh41-binary", "msh22", "su2", "vtu"])
def test_meshio_reads_our_quads(tmp_path, name):
    meshio = pytest.importorskip("meshio")
    mesh = circle_layers().mesh
    path = am.write(mesh, out(tmp_path, name), TARGETS[name][1])
    cells = collections.Counter()
    for block in meshio.read(path).cells:
        cells[block.type] += len(block.data)
    assert cells["quad"] == len(mesh.quads)
    assert cells["triangle"] == mesh.n_elements - 2 * len(mesh.quads)


def test_vtk_reads_our_quads_counter_clockwise(tmp_path):
    vtk = pytest.importorskip("vtk")
    mesh = circle_layers().mesh
    reader = vtk.vtkXMLUnstructuredGridReader()
    reader.SetFileName(str(am.write(mesh, tmp_path / "m.vtu")))
    reader.Update()
    grid = reader.GetOutput()
    types = collections.Counter(grid.GetCellType(i) for i in range(grid.GetNumberOfCells()))
    assert types[vtk.VTK_QUAD] == len(mesh.quads)
    assert types[vtk.VTK_TRIANGLE] == mesh.n_elements - 2 * len(mesh.quads)
    quads = [i for i in range(grid.GetNumberOfCells()) if grid.GetCellType(i) == vtk.VTK_QUAD]
    for i in quads[:: max(1, len(quads) // 50)]:
        p = np.array([grid.GetPoint(grid.GetCell(i).GetPointId(k))[:2] for k in range(4)])
        x, y = p[:, 0], p[:, 1]
        assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0


def _gmsh_layer_mesh(path):
    """A circle in a square by Gmsh, with a BoundaryLayer field of quads (Quads = 1) round the circle."""
    import gmsh

    gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("bl")
        geo = gmsh.model.geo
        c = geo.addPoint(0, 0, 0, 0.05)
        p = [geo.addPoint(0.5 * np.cos(t), 0.5 * np.sin(t), 0, 0.05) for t in (0, np.pi)]
        arcs = [geo.addCircleArc(p[0], c, p[1]), geo.addCircleArc(p[1], c, p[0])]
        q = [geo.addPoint(x, y, 0, 0.5) for x, y in ((-3, -3), (3, -3), (3, 3), (-3, 3))]
        lines = [geo.addLine(q[i], q[(i + 1) % 4]) for i in range(4)]
        s = geo.addPlaneSurface([geo.addCurveLoop(lines), geo.addCurveLoop(arcs)])
        geo.synchronize()
        gmsh.model.addPhysicalGroup(1, arcs, name="Wall")
        gmsh.model.addPhysicalGroup(1, lines, name="Farfield")
        gmsh.model.addPhysicalGroup(2, [s], name="Domain")
        f = gmsh.model.mesh.field.add("BoundaryLayer")
        gmsh.model.mesh.field.setNumbers(f, "CurvesList", arcs)
        for key, value in (("Size", 0.002), ("Ratio", 1.3), ("Thickness", 0.05), ("Quads", 1)):
            gmsh.model.mesh.field.setNumber(f, key, value)
        gmsh.model.mesh.field.setAsBoundaryLayer(f)
        gmsh.model.mesh.generate(2)
        tags, nodes = gmsh.model.mesh.getElementsByType(3)
        gmsh.write(str(path))
        return len(tags), {frozenset(r) for r in (nodes.reshape(-1, 4) - 1).tolist()}
    finally:
        gmsh.finalize()


def test_a_gmsh_boundary_layer_of_quads_reads_into_paired_triangles(tmp_path):
    n_quads, quads = _gmsh_layer_mesh(tmp_path / "bl.msh")  # Gmsh numbers its nodes 1..N: index = tag - 1
    mesh = am.read(tmp_path / "bl.msh")
    assert n_quads > 100 and len(mesh.quads) == n_quads
    assert {frozenset(r) for r in mesh.quad_nodes.tolist()} == quads
    assert am.verify(mesh).ok
    # and on through our writers, the same quads
    for name, (_, fmt) in TARGETS.items():
        assert_same_cells(mesh, am.read(am.write(mesh, out(tmp_path, name), fmt)))


# ------------------------------------------------------------------------------------------ curved meshes
def test_a_curved_layer_mesh_keeps_curved_triangles_or_writes_corner_quads(tmp_path):
    from airfoilmesh.curving import curve

    layers = circle_layers()
    curved = curve(layers.mesh, 2, curves=layers.curves).mesh
    assert len(curved.quads) == len(layers.mesh.quads)
    for name in ("msh41", "vtu"):  # curved cells exactly: the triangles, no quad in the file
        back = am.read(am.write(curved, out(tmp_path, name), TARGETS[name][1]))
        assert back.order == 2 and len(back.quads) == 0 and back.n_elements == curved.n_elements
    for name in ("su2", "openfoam"):  # straight cells only: the corners, the quads as quads (with the warning)
        with pytest.warns(UserWarning, match="written with their corners"):
            path = am.write(curved, out(tmp_path, name), TARGETS[name][1])
        back = am.read(path)
        assert back.order == 1 and rows(back.quad_nodes) == rows(layers.mesh.quad_nodes)
        with pytest.raises(am.InputError, match="curved elements"):
            am.write(curved, out(tmp_path, name), TARGETS[name][1], strict=True)


# ------------------------------------------------------------------------------------------ the command line
def test_convert_of_a_gri_and_its_sidecar_writes_hexahedra(tmp_path, capsys):
    mesh = naca_layers().mesh
    gri = tmp_path / "layers.gri"
    am.write(mesh, gri)
    from airfoilmesh.formats.sidecar import write_sidecar

    write_sidecar(gri, {}, mesh.quads)
    assert main(["convert", str(gri), f"{tmp_path}/case/"]) == 0
    pm = load_polymesh(tmp_path / "case" / "constant" / "polyMesh")
    assert pm.n_cells == mesh.n_elements - len(mesh.quads)
    assert main(["convert", str(gri), f"{tmp_path}/tri/", "--triangles"]) == 0
    assert load_polymesh(tmp_path / "tri" / "constant" / "polyMesh").n_cells == mesh.n_elements
    capsys.readouterr()


def test_generate_writes_quads_unless_triangles(tmp_path, capsys):
    meshio = pytest.importorskip("meshio")
    from airfoilmesh.config import preset_toml

    (tmp_path / "naca0012.toml").write_text(preset_toml("naca0012"))
    config = ["--config", str(tmp_path / "naca0012.toml")]
    assert main(["generate", *config, "-o", str(tmp_path / "a.su2")]) == 0
    assert main(["generate", *config, "-o", str(tmp_path / "b.su2"), "--triangles"]) == 0
    capsys.readouterr()
    a, b = (meshio.read(tmp_path / n, file_format="su2") for n in ("a.su2", "b.su2"))
    quads = sum(len(c.data) for c in a.cells if c.type == "quad")
    assert quads > 1000 and not any(c.type == "quad" for c in b.cells)
    assert sum(len(c.data) for c in b.cells if c.type == "triangle") == \
        sum(len(c.data) for c in a.cells if c.type == "triangle") + 2 * quads
    # the sidecar keeps the pairs either way (a .gri of the same name shares it): the commands read them back
    from airfoilmesh.cli.common import read_mesh

    assert len(am.read(tmp_path / "b.su2").quads) == 0
    assert len(find_sidecar_quads(tmp_path / "b.su2")) == quads == len(read_mesh(tmp_path / "b.su2").quads)


def test_refine_writes_quads_unless_triangles(tmp_path, capsys):
    layers = circle_layers()
    gri = tmp_path / "c.gri"
    am.write(layers.mesh, gri)
    from airfoilmesh.formats.sidecar import write_sidecar

    write_sidecar(gri, layers.curves, layers.mesh.quads)
    assert main(["refine", "uniform", str(gri), "-o", str(tmp_path / "r.vtu")]) == 0
    assert main(["refine", "uniform", str(gri), "-o", str(tmp_path / "t.vtu"), "--triangles"]) == 0
    capsys.readouterr()
    r, t = am.read(tmp_path / "r.vtu"), am.read(tmp_path / "t.vtu")
    assert len(r.quads) == 4 * len(layers.mesh.quads) and len(t.quads) == 0
    assert r.n_elements == t.n_elements == 4 * layers.mesh.n_elements
    assert len(read_gri(gri).quads) == 0  # the .gri itself: triangles only


# ------------------------------------------------------------------------------------------ bad input
def test_a_self_crossing_quad_names_the_file(tmp_path):
    nodes = np.array([[0.0, 0], [1, 0], [1, 1], [0, 1]])
    bow_tie = "NDIME= 2\nNELEM= 1\n9 0 2 1 3\nNPOIN= 4\n" + "".join(f"{x} {y}\n" for x, y in nodes) + "NMARK= 0\n"
    (tmp_path / "b.su2").write_text(bow_tie)
    with pytest.raises(FileInputError, match=r"b\.su2:3: quadrilateral 1 .*self-crossing"):
        am.read(tmp_path / "b.su2")
    meshio = pytest.importorskip("meshio")
    meshio.write(tmp_path / "b.vtu", meshio.Mesh(np.column_stack([nodes, np.zeros(4)]), [("quad", [[0, 2, 1, 3]])]))
    with pytest.raises(FileInputError, match=r"b\.vtu: quadrilateral 1 .*self-crossing"):
        am.read(tmp_path / "b.vtu")


def test_su2_quads_read_alike_from_our_columns_and_from_general_lines(tmp_path):
    from airfoilmesh.formats.su2 import su2_bytes

    mesh = circle_layers().mesh
    ours = su2_bytes(mesh).decode()  # two blocks of fixed columns: the triangles', then the quads'
    loose = "\n".join(" ".join(line.split()) for line in ours.splitlines()) + "\n"
    (tmp_path / "a.su2").write_text(ours)
    (tmp_path / "b.su2").write_text(loose)
    a, b = am.read(tmp_path / "a.su2"), am.read(tmp_path / "b.su2")
    assert np.array_equal(a.elements, b.elements) and np.array_equal(a.quads, b.quads)
    assert_same_cells(mesh, a)
