"""VTK XML .vtu: round trips, read by VTK itself (Lagrange cells included) and by meshio, VTK's node order,
the cell data against the project's own measures, others' .vtu files, bad input."""

import warnings

import numpy as np
import pytest

from airfoilmesh import verify
from airfoilmesh.formats.common import FormatError
from airfoilmesh.formats.gri import read_gri
from airfoilmesh.formats.nodeorder import recursive_order
from airfoilmesh.formats.vtu import (
    VTK_LAGRANGE_CURVE,
    VTK_LAGRANGE_TRIANGLE,
    VTK_LINE,
    VTK_TRIANGLE,
    read_vtu,
    write_vtu,
)
from airfoilmesh.highorder import curved_areas, map_points
from airfoilmesh.mesh_quality import aspect_ratios, triangle_angles
from airfoilmesh.topology import element_areas
from airfoilmesh.verification import closure_error
from conftest import random_mesh
from formats_cases import assert_same_mesh, domain_left, high_order, square

vtk = pytest.importorskip("vtk")
from vtk.util.numpy_support import vtk_to_numpy  # noqa: E402


def vtk_read(path):
    r = vtk.vtkXMLUnstructuredGridReader()
    r.SetFileName(str(path))
    r.Update()
    assert r.GetErrorCode() == 0
    return r.GetOutput()


# ------------------------------------------------------------------------------------------ round trips
def test_round_trip_course_file(tmp_path, test_gri):
    m = read_gri(test_gri)
    assert_same_mesh(m, read_vtu(write_vtu(m, tmp_path / "t.vtu")))


@pytest.mark.parametrize("seed", [0, 1])
def test_round_trip_random(tmp_path, seed):
    m0 = random_mesh(250, seed=seed)
    m = m0.replace(nodes=m0.nodes * 1e-7 + 0.1234567)
    assert_same_mesh(domain_left(m), read_vtu(write_vtu(m, tmp_path / "r.vtu")))  # faces stored either way


@pytest.mark.parametrize("q", [2, 3])
def test_round_trip_high_order_and_periodic(tmp_path, q):
    m = high_order(square(5), q, split=12)
    back = read_vtu(write_vtu(m, tmp_path / "h.vtu"))
    assert_same_mesh(m, back, faces_exact=False)  # a group's faces are written by the order of their element
    assert verify(back).ok


def test_without_cell_data(tmp_path):
    m = random_mesh(100, seed=3)
    path = write_vtu(m, tmp_path / "plain.vtu", cell_data=False)
    grid = vtk_read(path)
    names = {grid.GetCellData().GetArrayName(i) for i in range(grid.GetCellData().GetNumberOfArrays())}
    assert names == {"element_group", "boundary_group"}
    assert_same_mesh(domain_left(m), read_vtu(path))


# ------------------------------------------------------------------------------------------ VTK itself
@pytest.mark.parametrize("q", [2, 3, 4, 5, 6])
def test_lagrange_node_order_is_vtk_s(q):
    n = (q + 1) * (q + 2) // 2
    cell = vtk.vtkLagrangeTriangle()
    cell.GetPointIds().SetNumberOfIds(n)
    cell.GetPoints().SetNumberOfPoints(n)
    cell.Initialize()
    pc = cell.GetParametricCoords()
    ref = np.array([pc[3 * i : 3 * i + 2] for i in range(n)])
    assert np.allclose(ref, recursive_order(q) / q)


@pytest.mark.parametrize("q", [1, 2, 3])
def test_vtk_reads_counts_types_data_and_names(tmp_path, q):
    m = high_order(random_mesh(200, seed=4), q) if q > 1 else random_mesh(200, seed=4)
    path = write_vtu(m, tmp_path / "v.vtu")
    grid = vtk_read(path)
    n_faces = sum(len(f) for f in m.boundaries.values())
    assert grid.GetNumberOfPoints() == m.n_nodes
    assert grid.GetNumberOfCells() == m.n_elements + n_faces
    types = np.array([grid.GetCellType(i) for i in range(grid.GetNumberOfCells())])
    tri, line = (VTK_TRIANGLE, VTK_LINE) if q == 1 else (VTK_LAGRANGE_TRIANGLE, VTK_LAGRANGE_CURVE)
    assert (types[: m.n_elements] == tri).all() and (types[m.n_elements :] == line).all()
    pts = vtk_to_numpy(grid.GetPoints().GetData())
    assert np.array_equal(pts[:, :2], m.nodes) and (pts[:, 2] == 0).all()
    cd = grid.GetCellData()
    arrays = {cd.GetArrayName(i): vtk_to_numpy(cd.GetArray(i)) for i in range(cd.GetNumberOfArrays())}
    assert set(arrays) == {"area", "min_angle", "aspect_ratio", "closure_error", "element_group", "boundary_group"}
    groups = arrays["boundary_group"][m.n_elements :]
    assert [int((groups == g + 1).sum()) for g in range(len(m.boundaries))] == [len(f) for f in m.boundaries.values()]
    fd = grid.GetFieldData()
    names = {fd.GetArrayName(i): vtk_to_numpy(fd.GetArray(i)).tolist() for i in range(fd.GetNumberOfArrays())}
    for g, name in enumerate(m.boundaries):
        assert names[name] == [g + 1, 1]


def test_vtk_evaluates_a_lagrange_cell_where_we_map_it(tmp_path):
    m = high_order(random_mesh(120, seed=7), 3, bend=0.08)
    grid = vtk_read(write_vtu(m, tmp_path / "l.vtu"))
    rng = np.random.default_rng(0)
    for e in (0, 17, m.n_elements - 1):
        cell = grid.GetCell(e)
        assert cell.GetCellType() == VTK_LAGRANGE_TRIANGLE
        X = m.nodes[m.elements[e]][None]
        for xi, eta in [(0.2, 0.3), (1 / 3, 1 / 3), tuple(rng.dirichlet([1, 1, 1])[:2])]:
            x = [0.0, 0.0, 0.0]
            weights = [0.0] * cell.GetNumberOfPoints()
            sub = vtk.reference(0)
            cell.EvaluateLocation(sub, [xi, eta, 0.0], x, weights)
            assert np.allclose(x[:2], map_points(X, [(xi, eta)])[0, 0], atol=1e-12)


# ------------------------------------------------------------------------------------------ cell data
def test_cell_data_are_the_project_s_measures(tmp_path):
    meshio = pytest.importorskip("meshio")
    m0 = random_mesh(300, seed=8)
    m = m0.replace(nodes=m0.nodes * 123.456 + 1e3)  # awkward coordinates: closure errors of rounding, not 0
    mm = meshio.read(write_vtu(m, tmp_path / "q.vtu"))
    data = {k: np.concatenate(v) for k, v in mm.cell_data.items()}
    n = m.n_elements
    assert np.allclose(data["area"][:n], element_areas(m.nodes, m.corners), rtol=1e-13)
    assert np.allclose(data["min_angle"][:n], triangle_angles(m.nodes, m.corners).min(axis=1), rtol=1e-12)
    assert np.allclose(data["aspect_ratio"][:n], aspect_ratios(m.nodes, m.corners), rtol=1e-12)
    # each face's n l is the connectivity's, bit for bit; the three are added in another order
    from airfoilmesh.verification import closure_vectors

    _, perimeter = closure_vectors(m)
    ref, ours = closure_error(m), data["closure_error"][:n]
    assert (ref > 0).mean() > 0.1 and (ours > 0).mean() > 0.1  # rounding, not zeros
    assert (ours == ref).mean() > 0.8  # most sums come out bit for bit the same
    assert (np.abs(ours - ref) <= 4 * np.finfo(float).eps * perimeter).all()
    assert np.isnan(data["area"][n:]).all() and (data["element_group"][:n] == 1).all()
    assert (data["boundary_group"][:n] == 0).all() and (data["element_group"][n:] == 0).all()


def test_curved_cell_data(tmp_path):
    meshio = pytest.importorskip("meshio")
    m = high_order(square(4), 3, split=8)
    mm = meshio.read(write_vtu(m, tmp_path / "c.vtu"))
    data = {k: np.concatenate(v) for k, v in mm.cell_data.items()}
    # meshio groups cells by type: its blocks are the curved group, the straight group, then the lines
    curved, straight = m.element_groups
    areas = np.concatenate(mm.cell_data["area"])
    assert np.allclose(areas[: len(curved)], curved_areas(m.nodes[curved]), rtol=1e-13)
    assert np.allclose(areas[len(curved) : m.n_elements], element_areas(m.nodes, straight), rtol=1e-13)
    assert (data["closure_error"][: m.n_elements] < 1e-14).all()


# ------------------------------------------------------------------------------------------ meshio
@pytest.mark.parametrize("q", [1, 3])
def test_meshio_reads_our_file(tmp_path, q):
    meshio = pytest.importorskip("meshio")
    m = high_order(square(4), q) if q > 1 else random_mesh(150, seed=2)
    mm = meshio.read(write_vtu(m, tmp_path / "m.vtu"))
    assert np.array_equal(mm.points[:, :2], m.nodes)
    blocks = {b.type: b.data for b in mm.cells}
    tri = blocks["triangle" if q == 1 else "VTK_LAGRANGE_TRIANGLE"]
    assert len(tri) == m.n_elements
    # meshio hands the Lagrange cells over in VTK's order; taking them back to .gri order gives our elements
    from airfoilmesh.formats.nodeorder import gri_from_recursive

    assert np.array_equal(np.asarray(tri)[:, gri_from_recursive(q)], m.elements)
    lines = blocks["line" if q == 1 else "VTK_LAGRANGE_CURVE"]
    assert len(lines) == sum(len(f) for f in m.boundaries.values())
    names = {k: list(v) for k, v in mm.field_data.items() if k in m.boundaries}
    assert names == {name: [g + 1, 1] for g, name in enumerate(m.boundaries)}
    assert [k for k in mm.field_data if not k.startswith("periodic:")] == ["airfoilmesh_vtu", *m.boundaries]


def test_we_read_meshio_s_files(tmp_path):
    meshio = pytest.importorskip("meshio")
    m = random_mesh(200, seed=5)
    faces = np.concatenate(list(m.boundaries.values()))
    tags = np.concatenate([np.full(len(f), g + 1) for g, f in enumerate(m.boundaries.values())])
    mm = meshio.Mesh(np.column_stack([m.nodes, np.zeros(m.n_nodes)]), [("triangle", m.elements), ("line", faces)],
                     cell_data={"gmsh:physical": [np.zeros(m.n_elements, dtype=int), tags]},
                     field_data={name: np.array([g + 1, 1]) for g, name in enumerate(m.boundaries)})
    for binary, compression in ((True, "zlib"), (True, None), (False, None)):
        path = tmp_path / f"meshio_{binary}_{compression}.vtu"
        meshio.write(path, mm, binary=binary, compression=compression)
        back = read_vtu(path)
        exact = np.array_equal if binary else lambda a, b: np.allclose(a, b, rtol=1e-10)  # its ASCII: 12 digits
        assert exact(back.nodes, m.nodes) and np.array_equal(back.elements, m.elements)
        # meshio writes no field data to .vtu: the groups come back by their gmsh:physical tag
        assert {k: len(v) for k, v in back.boundaries.items()} == {
            f"Group{g + 1}": len(v) for g, v in enumerate(m.boundaries.values())}
        assert verify(back).ok


def test_lines_without_groups_become_one_group(tmp_path):
    meshio = pytest.importorskip("meshio")
    m = random_mesh(100, seed=6)
    faces = np.concatenate(list(m.boundaries.values()))
    mm = meshio.Mesh(np.column_stack([m.nodes, np.zeros(m.n_nodes)]), [("triangle", m.elements), ("line", faces)])
    meshio.write(tmp_path / "plain.vtu", mm)
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        back = read_vtu(tmp_path / "plain.vtu")
    assert len(w) == 1 and "Boundary" in str(w[0].message)
    assert list(back.boundaries) == ["Boundary"] and verify(back).ok


# ------------------------------------------------------------------------------------------ bad input
def test_curved_quads_and_3d_cells_are_errors(tmp_path):
    meshio = pytest.importorskip("meshio")
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1.0]])
    quad8 = np.array([[0, 0, 0], [2, 0, 0], [2, 2, 0], [0, 2, 0], [1, 0, 0], [2, 1, 0], [1, 2, 0], [0, 1, 0.0]])
    meshio.write(tmp_path / "quad8.vtu", meshio.Mesh(quad8, [("quad8", [list(range(8))])]))
    with pytest.raises(FormatError, match=r"1 quadratic quadrilateral cell\(s\) \(VTK type 23, not a triangle or "
                                          r"4-point quad\)"):
        read_vtu(tmp_path / "quad8.vtu")
    meshio.write(tmp_path / "tet.vtu", meshio.Mesh(pts, [("tetra", [[0, 1, 3, 4]])]))
    with pytest.raises(FormatError, match=r"tetrahedron cell\(s\) \(VTK type 10, a 3D cell\)"):
        read_vtu(tmp_path / "tet.vtu")


def test_not_a_vtu_file(tmp_path, test_gri):
    p = tmp_path / "x.vtu"
    p.write_bytes(test_gri.read_bytes())
    with pytest.raises(FormatError, match=r"\.gri file; expected a VTK XML file"):
        read_vtu(p)
    p.write_text("<VTKFile type='PolyData'><PolyData/></VTKFile>")
    with pytest.raises(FormatError, match="expected <VTKFile type=\"UnstructuredGrid\">"):
        read_vtu(p)


def test_truncated_file(tmp_path):
    data = write_vtu(random_mesh(100, seed=1), tmp_path / "ok.vtu").read_bytes()
    (tmp_path / "cut.vtu").write_bytes(data[: len(data) // 2])
    with pytest.raises(FormatError, match="past the end|malformed"):
        read_vtu(tmp_path / "cut.vtu")


def _piece(points, conn, offsets, types):
    arr = " ".join
    return (f'<Piece NumberOfPoints="{len(points)}" NumberOfCells="{len(types)}"><Points>'
            f'<DataArray type="Float64" NumberOfComponents="3" format="ascii">{arr(str(v) for p in points for v in p)}'
            '</DataArray></Points><Cells>'
            f'<DataArray type="Int64" Name="connectivity" format="ascii">{arr(map(str, conn))}</DataArray>'
            f'<DataArray type="Int64" Name="offsets" format="ascii">{arr(map(str, offsets))}</DataArray>'
            f'<DataArray type="UInt8" Name="types" format="ascii">{arr(map(str, types))}</DataArray>'
            '</Cells></Piece>')


def test_pieces_lines_between_triangles_and_unused_connectivity(tmp_path):
    """Triangles are taken by their offsets, never assumed consecutive: two pieces, the first with a value
    after its last cell's points, and a line between two triangles, give the elements the file says."""
    square = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
    shifted = [(p[0] + 1, p[1], 0) for p in square]
    cases = [  # (first piece, second piece)
        (_piece(square, [0, 1, 2, 2, 3, 0, 1], [3, 6], [5, 5]),  # two triangles, then an unused value
         _piece(shifted, [0, 1, 2, 0, 2, 3], [3, 6], [5, 5])),
        (_piece(square, [0, 1, 2, 0, 1, 2, 3, 0], [3, 5, 8], [5, 3, 5]),  # triangle, line, triangle
         _piece(shifted, [0, 1, 2, 0, 2, 3], [3, 6], [5, 5])),
    ]
    expect = [[[0, 1, 2], [2, 3, 0], [4, 5, 6], [4, 6, 7]], [[0, 1, 2], [2, 3, 0], [4, 5, 6], [4, 6, 7]]]
    for (first, second), elements in zip(cases, expect):
        path = tmp_path / "pieces.vtu"
        path.write_text('<?xml version="1.0"?><VTKFile type="UnstructuredGrid" version="1.0"><UnstructuredGrid>'
                        f"{first}{second}</UnstructuredGrid></VTKFile>")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            m = read_vtu(path)
        assert m.elements.tolist() == elements
        assert m.n_nodes == 8


def test_large_files_are_read_array_by_array(tmp_path, monkeypatch):
    """A large file with raw appended data is read array by array from the file (its head only as bytes):
    with that path forced on small files (and a tiny head chunk) every kind of file reads as it does whole,
    and a file cut short or with something after </VTKFile> fails or falls back the same way."""
    meshio = pytest.importorskip("meshio")
    from airfoilmesh.formats import vtu

    m = random_mesh(200, seed=7)
    files = {"ours": write_vtu(m, tmp_path / "ours.vtu"),
             "curved": write_vtu(high_order(square(4), 3), tmp_path / "curved.vtu")}
    mm = meshio.Mesh(np.column_stack([m.nodes, np.zeros(m.n_nodes)]), [("triangle", m.elements)])
    for binary, compression in ((True, "zlib"), (True, None), (False, None)):
        files[f"meshio-{binary}-{compression}"] = tmp_path / f"mio_{binary}_{compression}.vtu"
        meshio.write(files[f"meshio-{binary}-{compression}"], mm, binary=binary, compression=compression)
    data = files["ours"].read_bytes()
    files["trailing"] = tmp_path / "trailing.vtu"
    files["trailing"].write_bytes(data + b"<!-- after -->\n")
    files["cut"] = tmp_path / "cut.vtu"
    files["cut"].write_bytes(data[: len(data) * 2 // 3])

    def outcome(path):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                return read_vtu(path)
        except FormatError as exc:
            return str(exc)

    whole = {k: outcome(p) for k, p in files.items()}
    monkeypatch.setattr(vtu, "_READ_WHOLE_BELOW", 0)
    monkeypatch.setattr(vtu, "_HEAD_CHUNK", 5)
    with open(files["ours"], "rb") as f:
        head, stop = vtu._head(f)
    assert stop is not None and head.endswith(b"_") and len(head) < len(data) // 4  # the arrays were not read
    for k, path in files.items():
        got = outcome(path)
        if isinstance(whole[k], str):
            assert got == whole[k], k
        else:
            assert_same_mesh(got, whole[k])
    assert isinstance(whole["cut"], str) and "past the end" in whole["cut"]
