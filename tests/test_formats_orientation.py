"""Every writer writes a boundary face with the domain on its left (its element's counter-clockwise direction),
however the face is stored in the Mesh (docs/formats.md, each format's convention). The files are read here
directly, line by line or cell by cell, not by our readers (which accept faces in either direction), and the
.msh files by Gmsh itself too."""

import re
import warnings

import gmsh
import numpy as np
import pytest

import airfoilmesh as am
from airfoilmesh.formats.openfoam import load_polymesh
from conftest import random_mesh
from formats_cases import against_the_elements, high_order

STRAIGHT = against_the_elements(random_mesh(60, seed=2))
CURVED = against_the_elements(high_order(random_mesh(30, seed=3), 2))  # q = 2: lines corner, corner, middle


def element_edges(mesh) -> dict[tuple[int, int], int]:
    """Each directed corner edge j -> j+1 of each element (0-based), to the element's middle node on it (-1 on a
    straight element)."""
    out = {}
    for g, q in zip(mesh.element_groups, mesh.orders):
        lattice = [(i, j) for j in range(q + 1) for i in range(q + 1 - j)]
        corner = [lattice.index(p) for p in ((0, 0), (q, 0), (0, q))]
        middle = [lattice.index(p) for p in ((q // 2, 0), (q // 2, q // 2), (0, q // 2))] if q == 2 else None
        for e in g.tolist():
            for j in range(3):
                out[(e[corner[j]], e[corner[(j + 1) % 3]])] = e[middle[j]] if middle else -1
    return out


def assert_domain_left(mesh, lines: list[list[int]]):
    """``lines`` (0-based nodes: the two ends, then a q = 2 line's middle) run along an element's edge j -> j+1."""
    edges = element_edges(mesh)
    assert len(lines) == sum(len(f) for f in mesh.boundaries.values())
    for line in lines:
        assert (line[0], line[1]) in edges, f"line {line} runs with the domain on its right"
        if len(line) == 3:
            assert edges[(line[0], line[1])] == line[2]


def msh_lines(path) -> list[list[int]]:
    """The line elements of a 4.1 or 2.2 ASCII .msh, as written (0-based node tags: ours are node number + 1)."""
    text = path.read_text()
    body = text.split("$Elements\n")[1].split("$EndElements")[0].split("\n")
    out = []
    if text.split("$MeshFormat\n")[1].startswith("2.2"):
        for line in body[1:]:
            v = [int(t) for t in line.split()]
            if v and v[1] in (1, 8):  # 2-node and 3-node lines
                out.append(v[3 + v[2]:])
    else:
        k = 1
        while k < len(body) and body[k].strip():
            dim, _, etype, n = (int(t) for t in body[k].split())
            rows = [[int(t) for t in r.split()[1:]] for r in body[k + 1 : k + 1 + n]]
            if dim == 1:
                out += rows
            k += 1 + n
    return [[t - 1 for t in line] for line in out]


def su2_lines(path) -> list[list[int]]:
    lines = path.read_text().splitlines()
    out = []
    for i, line in enumerate(lines):
        m = re.match(r"MARKER_ELEMS=\s*(\d+)", line)
        if m:
            out += [[int(t) for t in row.split()[1:3]] for row in lines[i + 1 : i + 1 + int(m.group(1))]]
    return out


def vtu_lines(path) -> list[list[int]]:
    vtk = pytest.importorskip("vtk")
    r = vtk.vtkXMLUnstructuredGridReader()
    r.SetFileName(str(path))
    r.Update()
    grid = r.GetOutput()
    out = []
    for c in range(grid.GetNumberOfCells()):
        cell = grid.GetCell(c)
        if cell.GetCellDimension() == 1:
            ids = cell.GetPointIds()
            out.append([ids.GetId(k) for k in range(ids.GetNumberOfIds())])  # VTK's line order: ends, then middle
    return out


def openfoam_lines(folder) -> list[list[int]]:
    """The first two points of every patch face (a quad a, b, b', a' above the edge a -> b: its normal points out
    exactly when the domain is on the left of a -> b), as 2D nodes."""
    pm = load_polymesh(folder)
    n = len(pm.points) // 2
    out = []
    for p in pm.patches:
        if p.type == "patch":
            out += pm.faces[p.start : p.start + p.n_faces, :2].tolist()
    assert all(a < n and b < n for a, b in out)
    return out


@pytest.mark.parametrize("fmt", ["msh", "msh22", "su2", "vtu", "openfoam"])
@pytest.mark.parametrize("curved", [False, True], ids=["straight", "q2"])
def test_boundary_faces_stored_against_their_element_are_written_with_the_domain_on_their_left(tmp_path, fmt,
                                                                                               curved):
    mesh = CURVED if curved else STRAIGHT
    name = {"msh": "m.msh", "msh22": "m.msh", "su2": "m.su2", "vtu": "m.vtu", "openfoam": "case/"}[fmt]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # SU2, OpenFOAM: the corners of curved elements; SU2: no periodic pairs
        written = am.write(mesh, tmp_path / name, fmt)
    reader = {"msh": msh_lines, "msh22": msh_lines, "su2": su2_lines, "vtu": vtu_lines,
              "openfoam": openfoam_lines}[fmt]
    lines = reader(written)
    if fmt in ("su2", "openfoam"):  # the corner mesh: the nodes at corners, renumbered in order
        used = np.flatnonzero(np.bincount(np.asarray(mesh.corners).ravel(), minlength=mesh.n_nodes))
        lines = used[np.array(lines)].tolist()
    assert_domain_left(mesh, lines)


@pytest.mark.parametrize("binary", [False, True], ids=["ascii", "binary"])
@pytest.mark.parametrize("curved", [False, True], ids=["straight", "q2"])
def test_gmsh_reads_our_lines_with_the_domain_on_their_left(tmp_path, binary, curved):
    mesh = CURVED if curved else STRAIGHT
    path = am.write(mesh, tmp_path / "m.msh", "msh-binary" if binary else "msh")
    gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.open(str(path))
        lines = []
        for etype, _, nodes in zip(*gmsh.model.mesh.getElements(dim=1)):
            k = gmsh.model.mesh.getElementProperties(etype)[3]
            lines += (np.asarray(nodes, dtype=np.int64).reshape(-1, k) - 1).tolist()
    finally:
        gmsh.finalize()
    assert_domain_left(mesh, lines)
