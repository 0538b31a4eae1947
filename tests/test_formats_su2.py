"""SU2 (.su2): our reader and writer, the format's rules line by line, meshio's reader, and bad input."""

import re
import warnings

import numpy as np
import pytest

from airfoilmesh import InputError, Mesh, verify
from airfoilmesh.formats.common import FormatError
from airfoilmesh.formats.gri import read_gri
from airfoilmesh.formats.su2 import read_su2, su2_bytes, write_su2
from airfoilmesh.topology import match_faces, mesh_edges
from conftest import random_mesh
from formats_cases import assert_same_mesh, high_order, square


def check_su2_rules(text: str) -> dict:
    """The SU2 native format, checked line by line (https://su2code.github.io/docs_v7/Mesh-File): returns the
    counts and marker names, fails on the first line that breaks a rule."""
    lines = text.splitlines()
    assert lines[0] == "NDIME= 2"
    k = 1

    def keyword(key: str) -> str:
        nonlocal k
        m = re.fullmatch(rf"{key}= (\S+)", lines[k])
        assert m, f"line {k + 1}: {lines[k]!r}, expected {key}="
        k += 1
        return m.group(1)

    n_elem = int(keyword("NELEM"))
    elems = []
    for _ in range(n_elem):
        tok = lines[k].split()
        assert tok[0] == "5" and len(tok) == 4, f"line {k + 1}: a triangle is '5 a b c'"
        elems.append([int(t) for t in tok[1:]])
        k += 1
    n_poin = int(keyword("NPOIN"))
    points = []
    for _ in range(n_poin):
        tok = lines[k].split()
        assert len(tok) == 2, f"line {k + 1}: a 2D point is 'x y'"
        points.append([float(t) for t in tok])
        k += 1
    n_mark = int(keyword("NMARK"))
    markers = {}
    for _ in range(n_mark):
        name = keyword("MARKER_TAG")
        assert name not in markers and "=" not in name
        count = int(keyword("MARKER_ELEMS"))
        faces = []
        for _ in range(count):
            tok = lines[k].split()
            assert tok[0] == "3" and len(tok) == 3, f"line {k + 1}: a marker line is '3 a b'"
            faces.append([int(t) for t in tok[1:]])
            k += 1
        markers[name] = np.array(faces, dtype=np.int64).reshape(-1, 2)
    assert k == len(lines), "nothing after the markers"
    elems = np.array(elems, dtype=np.int64).reshape(-1, 3)
    points = np.array(points).reshape(-1, 2)
    # indices 0-based and in range; every point used ("NPOIN mismatch"); every marker line an edge of one
    # triangle (a boundary edge), with the triangle on its left
    assert elems.min() >= 0 and elems.max() < n_poin
    assert np.array_equal(np.unique(elems), np.arange(n_poin))
    m = Mesh(points, elems)
    topo = mesh_edges(m)
    for faces in markers.values():
        ids = match_faces(topo, faces, n_poin)
        assert (ids >= 0).all() and (topo.second[ids] < 0).all()
        h = topo.first[ids]
        assert np.array_equal(elems.ravel()[h], faces[:, 0])
    p = points[elems]
    d1, d2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    assert (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0] > 0).all()  # counter-clockwise
    return {"nelem": n_elem, "npoin": n_poin, "markers": markers, "points": points, "elems": elems}


def test_round_trip_course_file(tmp_path, test_gri):
    m = read_gri(test_gri)
    back = read_su2(write_su2(m, tmp_path / "t.su2"))
    assert_same_mesh(m, back, faces_exact=False)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_round_trip_and_rules(tmp_path, seed):
    rng = np.random.default_rng(seed)
    m0 = random_mesh(200, seed=seed)
    m = m0.replace(nodes=m0.nodes * 1e-3 + rng.standard_normal(2) * 1e5)  # awkward decimals
    path = write_su2(m, tmp_path / "r.su2")
    info = check_su2_rules(path.read_text())
    assert (info["nelem"], info["npoin"]) == (m.n_elements, m.n_nodes)
    assert list(info["markers"]) == list(m.boundaries)
    assert np.array_equal(info["points"], m.nodes)  # 17 significant digits: exact
    back = read_su2(path)
    assert_same_mesh(m, back, faces_exact=False)
    assert verify(back).ok


def test_meshio_reads_counts_and_marker_names(tmp_path, capfd):
    meshio = pytest.importorskip("meshio")
    m = random_mesh(300, seed=3)
    path = write_su2(m, tmp_path / "m.su2")
    capfd.readouterr()
    mm = meshio.read(path)
    err = capfd.readouterr().err
    # meshio keeps marker names only in its warnings (its tags are integers): each name, in order, with its tag
    found = re.findall(r"Surface tag\s+(\S+)\s+will be replaced by (\d+)", err)
    assert [name for name, _ in found] == list(m.boundaries)
    assert len(mm.points) == m.n_nodes
    assert len(mm.cells_dict["triangle"]) == m.n_elements
    assert np.array_equal(mm.cells_dict["triangle"], m.elements)
    tags = np.concatenate(mm.cell_data["su2:tag"])
    types = [b.type for b in mm.cells]
    lines = np.concatenate([c for t, c in zip(types, mm.cell_data["su2:tag"]) if t == "line"])
    for name, tag in found:
        assert int((lines == int(tag)).sum()) == len(m.boundaries[name])
    assert tags.size == m.n_elements + sum(len(f) for f in m.boundaries.values())


def test_curved_mesh_is_written_with_its_corners_and_one_warning(tmp_path):
    m = high_order(square(4, grouped=True).replace(periodic=[]), 3)
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        path = write_su2(m, tmp_path / "c.su2")
    assert len(w) == 1 and "curved elements" in str(w[0].message) and "renumbered" in str(w[0].message)
    info = check_su2_rules(path.read_text())
    back = read_su2(path)
    assert back.n_elements == m.n_elements and back.n_nodes == 25  # the corners only
    # the same triangles: corner coordinates agree element by element
    assert np.array_equal(back.nodes[back.elements], m.nodes[np.asarray(m.corners)])
    assert {k: len(v) for k, v in info["markers"].items()} == {k: len(v) for k, v in m.boundaries.items()}


def test_strict_refuses_curved_and_periodic(tmp_path):
    with pytest.raises(InputError, match="curved elements"):
        write_su2(high_order(random_mesh(50), 2), tmp_path / "c.su2", strict=True)
    with pytest.raises(InputError, match="periodic"):
        write_su2(square(3), tmp_path / "p.su2", strict=True)
    assert not list(tmp_path.iterdir())


def test_periodic_pairs_left_out_with_a_warning(tmp_path):
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        back = read_su2(write_su2(square(3), tmp_path / "p.su2"))
    assert len(w) == 1 and "MARKER_PERIODIC" in str(w[0].message)
    assert back.periodic == () and list(back.boundaries) == ["Bottom", "Right", "Top", "Left"]


def test_unused_nodes_are_compacted(tmp_path):
    m = random_mesh(100, seed=2)
    extra = np.vstack([[[5.0, 5.0]], m.nodes, [[7.0, 7.0]]])  # node 0 and the last are unused
    shifted = Mesh(extra, m.elements + 1, {k: v + 1 for k, v in m.boundaries.items()})
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        path = write_su2(shifted, tmp_path / "u.su2")
    assert len(w) == 1 and "2 node(s) used by no element" in str(w[0].message)
    info = check_su2_rules(path.read_text())
    assert info["npoin"] == m.n_nodes
    assert_same_mesh(m, read_su2(path), faces_exact=False)


def test_marker_names_become_tokens(tmp_path):
    m = random_mesh(80, seed=1)
    m = Mesh(m.nodes, m.elements, dict(zip(["far field", "a=b", "Top", "Left"], m.boundaries.values())))
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        back = read_su2(write_su2(m, tmp_path / "n.su2"))
    assert list(back.boundaries) == ["far_field", "a_b", "Top", "Left"]
    assert "marker names" in str(w[0].message)


# ------------------------------------------------------------------------------------------ reading
GOOD = """% a comment
NDIME= 2
NPOIN= 4 4
0 0 0
1 0 1
0 1 2
1 1 3
NELEM= 2
5 0 1 2 0
5 1 3 2 1

NMARK= 2
MARKER_TAG= lower
MARKER_ELEMS= 1
3 0 1
MARKER_TAG= rest
MARKER_ELEMS= 3
3 1 3
3 3 2
3 2 0
"""


def write(tmp_path, text, name="m.su2"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_reads_other_writers_layout(tmp_path):
    m = read_su2(write(tmp_path, GOOD))
    assert (m.n_nodes, m.n_elements) == (4, 2) and list(m.boundaries) == ["lower", "rest"]
    assert verify(m).ok


@pytest.mark.parametrize("change,fragment", [
    (("NDIME= 2", "NDIME= 3"), r":2: found NDIME= 3; expected 2"),
    (("5 1 3 2 1", "10 0 1 2 3 1"), r":10: found a tetrahedron \(SU2 type 10, a 3D element\)"),
    (("5 1 3 2 1", "12 0 1 2 3 0 1 2 3 1"), r"hexahedron \(SU2 type 12, a 3D element\)"),
    (("5 1 3 2 1", "9 0 1 3 3 1"), r":10: quadrilateral 1 \(corners \[1, 2, 4, 4\].*zero area; expected a simple"),
    (("5 1 3 2 1", "7 0 1 3 2 1"), r":10: found a element of type 7 \(SU2 type 7, not a triangle or quadrilateral\)"),
    (("NELEM= 2", "NELEM= 3"), r":8: element lines .*2 lines follow where this line announces 3"),
    (("NELEM= 2", "NELEM= 1"), r":10: found '5 1 3 2 1' after the 1 lines announced here"),
    (("5 1 3 2 1", "5 1 3 7 1"), r":10: element refers to node 7, outside 0..3"),
    (("NMARK= 2", "NMARK= 3"), r":12: NMARK= 3 but the file has 2 MARKER_TAG= lines"),
    (("3 0 1\n", "5 0 1 2\n"), r"boundary element of type 5 in marker 'lower'"),
    (("1 1 3", "1 x 3"), r":7: found '1 x 3'; expected node coordinates"),
])
def test_bad_files_name_the_line(tmp_path, change, fragment):
    with pytest.raises(FormatError, match=fragment):
        read_su2(write(tmp_path, GOOD.replace(*change, 1)))


def test_not_an_su2_file(tmp_path, test_gri):
    p = tmp_path / "x.su2"
    p.write_bytes(test_gri.read_bytes())
    with pytest.raises(FormatError, match=r"\.gri file; expected an SU2 mesh"):
        read_su2(p)


def test_our_fixed_width_columns_and_general_lines_read_alike(tmp_path):
    m = random_mesh(120, seed=9)
    ours = su2_bytes(m).decode()
    # the same file with single spaces (no fixed-width columns): the general parse
    loose = "\n".join(" ".join(line.split()) for line in ours.splitlines()) + "\n"
    a, b = read_su2(write(tmp_path, ours, "a.su2")), read_su2(write(tmp_path, loose, "b.su2"))
    assert_same_mesh(a, b)
    assert_same_mesh(m, a, faces_exact=False)
