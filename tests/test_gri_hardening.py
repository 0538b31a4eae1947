"""The .gri reader never crashes, hangs or accepts a wrong mesh (issue 10, part 1).

Each case found by feeding the reader mutated files has its own test; the property test at the end mutates
valid files (tokens, lines, bytes) and checks the whole class: a valid mesh or a one-line GriError, nothing else.
"""

import json
import re
import signal
import subprocess
import sys
import tracemalloc
import warnings
from contextlib import contextmanager
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from airfoilmesh import GriError, Mesh, verify
from airfoilmesh.errors import quote
from airfoilmesh.formats._gri_checks import group_names
from airfoilmesh.formats.gri import gri_bytes, read_gri
from airfoilmesh.formats.textio import float_table, int_table
from airfoilmesh.formats.textscan import MAX_TOKEN
from airfoilmesh.topology import edge_topology, element_areas, match_faces
from conftest import COURSE, random_mesh, write
from mutations import EDITS, integer, mutated, pick

SQUARE = (COURSE / "test.gri").read_text().rstrip("\n") + "\n"  # the seed's two triangles, lines 1..17
MESSAGE_LIMIT = 400  # characters of a message after "file:line: " (it quotes at most ~80 of the file)


def error_of(tmp_path, text, name="bad.gri") -> GriError:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with pytest.raises(GriError) as info:
            read_gri(write(tmp_path, text, name))
    assert caught == [], "a file that fails gives no warnings, only its error"
    assert_one_bounded_line(info.value)
    return info.value


def read_quietly(path) -> Mesh:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return read_gri(path)


def assert_one_bounded_line(err: GriError):
    text = str(err)
    assert "\n" not in text and "\r" not in text, text
    assert len(err.detail) <= MESSAGE_LIMIT, (len(err.detail), err.detail)
    assert text.isprintable(), repr(text)


def assert_names(err: GriError, line: int, *fragments: str):
    assert err.line == line, str(err)
    for fragment in fragments:
        assert fragment in err.detail, str(err)


# ------------------------------------------------------------------------------------------------ integers
@pytest.mark.parametrize("old, new, line, fragment", [
    ("2 4 3", "1_1 99999999999999999999 3", 17, "found '1_1' on an order-1 element line; expected an integer"),
    ("2 4 3", "2 99999999999999999999 3", 17, "found '99999999999999999999' on an order-1 element line, too large"),
    ("2 4 3", "2 9223372036854775808 3", 17, "too large"),
    ("2 4 3", "2 -99999999999999999999 3", 17, "too large"),
    ("2 4 3", "2 4 +", 17, "found '+' on an order-1 element line; expected an integer"),
    ("2 4 3", "2 - 4", 17, "found '-'"),
    ("2 4 3", "2 4 3e0", 17, "found '3e0'"),
    ("2 4 3", "2 4 0x3", 17, "found '0x3'"),
    ("1 2\n1 2 Right", "1 2_0\n1 2 Right", 8, "found '2_0' on a boundary face line"),
    ("1 0\n0 1", "1_0 0\n0 1", 3, "found '1_0' on a node coordinate line; expected a number"),
    ("4 2 2", "4_0 2 2", 1, "found '4_0' where nNode belongs"),
    ("1 2 Bottom", "1 2_0 Bottom", 7, "found '2_0' where nf belongs"),
    ("1 2 Bottom", f"{2**63} 2 Bottom", 7, "found nBFace = '9223372036854775808', too large"),
    ("2 1 TriLagrange", f"{2**63} 1 TriLagrange", 15, "found nElem = '9223372036854775808', too large"),
    ("2 1 TriLagrange", "2 1000000 TriLagrange", 15, "found Order = 1000000; expected a positive integer (at most 32)"),
    ("4 2 2", f"{10**12} 2 2", 18, "file ends after 16 of the 1000000000000 node coordinate lines"),
])
def test_integers_are_plain_bounded_decimals(tmp_path, old, new, line, fragment):
    assert_names(error_of(tmp_path, SQUARE.replace(old, new)), line, fragment)


@pytest.mark.parametrize("nf", [2**63, 10**12, 34, 0])
def test_nf_is_checked_on_an_empty_group(tmp_path, nf):
    text = SQUARE.replace("4\n1 2 Bottom", f"5\n0 {nf} Empty\n1 2 Bottom")
    err = error_of(tmp_path, text)
    assert_names(err, 7, "nf", "expected the number of nodes per face, 2 (at most 33)")


def test_signs_and_leading_zeros_read_as_numpy_does(tmp_path):
    # what the fast path accepts, the token-by-token path accepts too: the same mesh either way
    m = read_gri(write(tmp_path, SQUARE.replace("4 2 2", "+4 2 2").replace("2 4 3", "0002 +4 03")))
    assert m.elements.tolist() == [[0, 1, 2], [1, 3, 2]]


# -------------------------------------------------------------------------------------- repeated titles
def strip_mesh(k: int):
    """A 1 x k strip of 2k triangles; its 2k + 2 boundary faces."""
    x = np.arange(k + 1, dtype=float)
    nodes = np.concatenate([np.stack([x, 0 * x], 1), np.stack([x, 0 * x + 1], 1)])
    i = np.arange(k)
    a, b, c, d = i, i + 1, k + 1 + i, k + 2 + i
    tri = np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)])
    faces = np.concatenate([np.stack([a, b], 1), np.stack([d, c], 1), [[k, 2 * k + 1], [k + 1, 0]]])
    return nodes, tri, faces


def one_group_per_face(nodes, tri, faces, title="Wall") -> str:
    parts = [f"{len(nodes)} {len(tri)} 2\n", float_table(nodes).decode(), f"{len(faces)}\n"]
    parts += [f"1 2 {title}\n{a + 1} {b + 1}\n" for a, b in faces]
    parts += [f"{len(tri)} 1 TriLagrange\n", int_table(tri + 1).decode()]
    return "".join(parts)


def test_repeated_titles_renamed_with_one_warning(tmp_path):
    nodes, tri, faces = strip_mesh(999)  # 2,000 groups, all titled Wall
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        m = read_gri(write(tmp_path, one_group_per_face(nodes, tri, faces)))
    assert len(caught) == 1
    text = str(caught[0].message)
    assert "1999 boundary groups repeat an earlier title" in text and "'Wall_2' ... 'Wall_2000'" in text
    assert "\n" not in text and len(text) < 300
    assert list(m.boundaries) == ["Wall"] + [f"Wall_{i}" for i in range(2, 2001)]
    assert verify(m).ok


def test_group_names_are_linear_and_keep_the_first_free_name():
    assert group_names(["A", "A", "A_2", "A", "B"])[0] == ["A", "A_2", "A_2_2", "A_3", "B"]
    titles = ["Wall"] * 20_000 + ["Wall_5", "Wall"]
    names, renamed = group_names(titles)  # quadratic renaming took 49 s here
    assert len(set(names)) == len(names) == len(titles)
    assert names[:3] == ["Wall", "Wall_2", "Wall_3"] and names[-2:] == ["Wall_5_2", "Wall_20001"]
    assert len(renamed) == 20_001


def test_a_long_title_is_quoted_short(tmp_path):
    title = "T" * 256  # the longest token read (MAX_TOKEN)
    text = SQUARE.replace("Right\n2 4", f"{title}\n2 3").replace("Top", title)
    err = error_of(tmp_path, text)
    assert_names(err, 10, "is an interior edge", "TTT...")


# ---------------------------------------------------------------------------------------- line structure
@pytest.mark.parametrize("old, new, line, fragment", [
    # node lines '0 0 2' / '0' were read as nodes (0, 0) and (2, 0)
    ("0 0\n1 0\n", "0 0 2\n0\n", 2, "found 3 values ('0 0 2') on a node coordinate line and 1 on the next; "
                                    "expected 2 on each (tokens shifted between lines)"),
    # element lines '1 2 3 2' / '4 3' were read as two triangles
    ("1 2 3\n2 4 3", "1 2 3 2\n4 3", 16, "found 4 values ('1 2 3 2') on an order-1 element line and 2 on the next"),
    ("1 2 3\n2 4 3", "1 2\n2 4 3", 16, "found 2 values ('1 2') on an order-1 element line; expected 3 "
                                       "(line 1 of the 2 order-1 element lines that line 15 announces)"),
    ("1 0\n0 1\n", "1 0 0 0\n0 1\n", 3, "found 4 values ('1 0 0 0') on a node coordinate line; expected 2"),
])
def test_each_line_has_the_announced_values(tmp_path, old, new, line, fragment):
    assert_names(error_of(tmp_path, SQUARE.replace(old, new)), line, fragment)


def test_shifted_face_tokens_in_a_group(tmp_path):
    text = SQUARE.replace("4\n1 2 Bottom\n1 2\n1 2 Right\n2 4\n", "3\n2 2 BottomRight\n1 2 2\n4\n")
    assert_names(error_of(tmp_path, text), 8, "tokens shifted")


def test_uniform_extra_columns_on_node_lines_are_dropped(tmp_path):
    lines = SQUARE.splitlines()
    lines[1:5] = [f"{line} 0" for line in lines[1:5]]  # a z coordinate on every node line
    m = read_gri(write(tmp_path, "\n".join(lines) + "\n"))
    assert m.nodes.tolist() == [[0, 0], [1, 0], [0, 1], [1, 1]] and verify(m).ok


@pytest.mark.parametrize("text, line, fragment", [
    # one element line missing: the element group's header is named, not the periodic header after it
    (SQUARE.replace("4 2 2", "4 3 2").replace("2 1 TriLagrange", "3 1 TriLagrange")
     + "1 PeriodicGroup\n0 Translational\n", 15,
     "found '3 1 TriLagrange', announcing 3 order-1 element lines of 3 values, but line 18 has 2 values"),
    # one pair more than announced: the periodic group's header is named
    (SQUARE + "1 PeriodicGroup\n1 Translational\n2 1\n4 3\n", 19,
     "found '1 Translational', announcing 1 periodic node pair line, but line 21 after them ('4 3') is one more"),
    # one element line more than announced
    (SQUARE.replace("4 2 2", "4 1 2").replace("2 1 TriLagrange", "1 1 TriLagrange"), 15,
     "found '1 1 TriLagrange', announcing 1 order-1 element line, but line 17 after them ('2 4 3') is one more"),
])
def test_a_count_that_disagrees_names_its_header(tmp_path, text, line, fragment):
    assert_names(error_of(tmp_path, text), line, fragment)


@pytest.mark.parametrize("old, new, line, fragment", [
    ("1 2 Bottom", "1 2 Bottom extra", 7, "found '1 2 Bottom extra' (4 tokens, at most 3)"),
    ("2 1 TriLagrange", "2 1 TriLagrange extra", 15, "found '2 1 TriLagrange extra' (4 tokens, at most 3)"),
    ("2 4 3\n", "2 4 3\n1 PeriodicGroup\n1 Translational extra\n2 1\n", 19, "found '1 Translational extra'"),
    ("2 4 3\n", "2 4 3\n1 PeriodicGroup extra\n1 Translational\n2 1\n", 18, "found '1 PeriodicGroup extra' after"),
])
def test_extra_tokens_on_headers(tmp_path, old, new, line, fragment):
    assert_names(error_of(tmp_path, SQUARE.replace(old, new)), line, fragment)


# ------------------------------------------------------------------------------------------ wrong meshes
FAN = """5 4 2
0 0
1 0
0 1
1 1
{x} {y}
4
1 2 Bottom
1 2
1 2 Right
2 4
1 2 Top
4 3
1 2 Left
3 1
4 1 TriLagrange
1 2 5
2 4 5
4 3 5
3 1 5
"""


def test_a_folded_mesh_is_rejected_naming_both_elements(tmp_path):
    assert verify(read_gri(write(tmp_path, FAN.format(x=0.5, y=0.5), "fan.gri"))).ok
    # the centre moved across the bottom edge: element 1 turns clockwise and was "reoriented" and accepted
    err = error_of(tmp_path, FAN.format(x=0.5, y=-0.2))
    assert_names(err, 17, "elements 1 (line 17) and 4 (line 20) lie on the same side of their common edge (1, 5)",
                 "folds over itself")


def test_a_node_paired_with_itself(tmp_path):
    err = error_of(tmp_path, SQUARE + "1 PeriodicGroup\n2 Translational\n2 1\n3 3\n")
    assert_names(err, 21, "pairs node 3 with itself; expected two different nodes")


PERIODIC = """4 2 2
0 0
1 0
0 1
{x4} 1
2
1 2 Bottom
1 2
1 2 Top
4 3
2 1 TriLagrange
1 2 3
2 4 3
1 PeriodicGroup
2 {kind}
2 1
4 3
"""


def test_translational_pairs_are_one_translation(tmp_path):
    assert verify(read_gri(write(tmp_path, PERIODIC.format(x4=1, kind="Translational"), "p.gri"))).ok
    near = read_gri(write(tmp_path, PERIODIC.format(x4=1 + 1e-7, kind="Translational"), "near.gri"))
    assert near.periodic[0][1].tolist() == [[1, 0], [3, 2]]  # within 1e-6 of the domain size: read
    err = error_of(tmp_path, PERIODIC.format(x4=1.01, kind="Translational"))
    assert_names(err, 17, "periodic pair (4, 3) is offset by (1.01, 0), the first pair's (line 16) is (1, 0)",
                 "expected one translation for all the pairs of a Translational group")
    three = PERIODIC.format(x4=1, kind="Translational").replace("2 Translational\n2 1\n", "3 Translational\n1 2\n2 1\n")
    err = error_of(tmp_path, three)  # of three pairs, the one off the median is named
    assert_names(err, 16, "periodic pair (1, 2) is offset by (-1, 0), the group's median offset is (1, 0)")



def test_rotational_pairs_are_one_rotation(tmp_path):
    """A Rotational group's pairs must be one rigid motion (fitted by least squares): a translation is one,
    and a pair whose nodes are not as far apart as its partner's is not one. (Its faces are grouped: a
    Rotational group's faces stay boundary faces.)"""
    def rotational(x4):
        return PERIODIC.format(x4=x4, kind="Rotational").replace("2\n1 2 Bottom", "4\n1 2 Bottom").replace(
            "1 2 Top\n4 3\n", "1 2 Top\n4 3\n1 2 Right\n2 4\n1 2 Left\n3 1\n")

    assert verify(read_gri(write(tmp_path, rotational(1), "p.gri"))).ok
    read_gri(write(tmp_path, rotational(1 + 1e-7), "near.gri"))  # within 1e-6 of the domain size: read
    err = error_of(tmp_path, rotational(1.01))
    assert_names(err, 21, "periodic pair (4, 3) is 2.49994e-05 off the rotation that fits the group's pairs best",
                 "expected one rotation for all the pairs of a Rotational group")


def test_periodic_edges_that_pair_with_nothing(tmp_path):
    text = SQUARE.replace("4\n1 2 Bottom", "2\n1 2 Bottom").replace("1 2 Right\n2 4\n", "").replace(
        "1 2 Left\n3 1\n", "") + "2 PeriodicGroup\n1 Translational\n1 4\n1 Translational\n3 2\n"
    err = error_of(tmp_path, text)
    assert "no Translational periodic group pairs it with one other such edge" in err.detail, str(err)


# ------------------------------------------------------------------------------------- float arithmetic
def scaled_square(factor: float) -> str:
    lines = SQUARE.splitlines()
    lines[1:5] = [f"{float(a) * factor!r} {float(b) * factor!r}" for a, b in (s.split() for s in lines[1:5])]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("factor", [1e100, 1e-100, 2.0**-500, 1e150])
def test_large_and_small_coordinates_read_and_verify(tmp_path, factor):
    m = read_gri(write(tmp_path, scaled_square(factor)))
    rep = verify(m)
    assert rep.ok, rep.format()
    np.testing.assert_allclose(element_areas(m.nodes, m.corners), [0.5 * factor**2] * 2, rtol=1e-15)


@pytest.mark.parametrize("factor, line, fragment", [
    (1e155, 3, "node 2 has coordinates (1e+155, 0); expected |x|, |y| <= 1e+150"),
    (1e300, 3, "expected |x|, |y| <= 1e+150"),
    (1e-160, 16, "has an area below the smallest float64"),
])
def test_coordinates_the_arithmetic_cannot_hold(tmp_path, factor, line, fragment):
    # at 1e155 the areas were NaN (and passed) or "zero" for proper triangles
    assert_names(error_of(tmp_path, scaled_square(factor)), line, fragment)


def test_areas_do_not_overflow_in_their_products():
    # both products of the cross product overflow (inf - inf = NaN unscaled); the area itself is finite
    pts = [(0, 0), (1.9e154, 1e154), (2e154, 1.9e154)]
    exact = Fraction(pts[1][0]) * Fraction(pts[2][1]) - Fraction(pts[1][1]) * Fraction(pts[2][0])
    area = element_areas(np.array(pts, dtype=float), np.array([[0, 1, 2]]))
    assert np.isfinite(area[0]) and area[0] == pytest.approx(float(exact / 2), rel=1e-15)
    with np.errstate(all="ignore"):
        naive = pts[1][0] * pts[2][1] - pts[1][1] * pts[2][0]
    assert not np.isfinite(naive)  # what the scaling avoids


# --------------------------------------------------------------------------------------------- messages
@pytest.mark.parametrize("bad", [
    b"x" * 100_000,  # one huge token
    b"\xff\xfe\x9b[31m\xc3\x28",  # bytes that are not UTF-8 (a terminal escape among them)
    "caf\u00e9\u202e\u2028".encode(),  # printable and non-printable Unicode
])
def test_what_is_found_is_quoted_short_and_escaped(tmp_path, bad):
    err = error_of(tmp_path, SQUARE.encode().replace(b"2 4 3", b"2 4 " + bad))
    assert err.line == 17


@pytest.mark.parametrize("bad, line", [(b"\x1b[31m", 17), (b"\x00", 17)])
def test_control_characters_are_not_text(tmp_path, bad, line):
    err = error_of(tmp_path, SQUARE.encode().replace(b"2 4 3", b"2 4 3" + bad))
    assert_names(err, line, "a control character; expected text")


def test_a_binary_file(tmp_path):
    err = error_of(tmp_path, bytes(range(256)) * 4)
    assert_names(err, 1, "found the byte 0x00, a control character")


def test_a_huge_header_line_is_not_split(tmp_path):
    err = error_of(tmp_path, b"1 " * 5_000_000)  # 10 MB on one line
    assert_names(err, 1, "(5000000 tokens, at most 3)")


def test_utf8_bom_and_crlf_and_tabs(tmp_path):
    text = "\ufeff" + SQUARE.replace(" ", "\t").replace("\n", "\r\n")
    assert verify(read_gri(write(tmp_path, text))).ok


# a repeated title and clockwise elements (two warnings), then an edge in no group (the error)
BAD_AFTER_WARNINGS = SQUARE.replace("Top", "Right").replace("1 2 3\n2 4 3", "1 3 2\n2 3 4").replace(
    "4\n1 2 Bottom\n1 2\n", "3\n")


def test_cli_error_is_exactly_one_line_even_after_warnings(tmp_path, capsys):
    from airfoilmesh.cli import main

    p = write(tmp_path, BAD_AFTER_WARNINGS)
    for argv in (["info", str(p)], ["verify", str(p)], ["connectivity", str(p), "-o", str(tmp_path / "out")]):
        assert main(argv) == 2
        captured = capsys.readouterr()
        lines = captured.err.splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"airfoilmesh: error: {p}:14: edge (1, 2)"), captured.err
        assert captured.out == ""
    assert not (tmp_path / "out").exists()
    # a warning of the reader (a file that reads), then an error of the command: still one line
    cw = write(tmp_path, SQUARE.replace("1 2 3\n2 4 3", "1 3 2\n2 3 4"), "cw.gri")
    marked = write(tmp_path, "one\n", "marked.txt")
    assert main(["refine", "local", str(cw), "-o", str(tmp_path / "r.gri"), "--marked", str(marked)]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"airfoilmesh: error: {marked}:1: ") and lines[0].endswith(
        "(1 earlier warning not shown)"), lines
    assert main(["info", str(cw)]) == 0  # and on success the warnings are shown
    assert "2 clockwise element(s) reoriented" in capsys.readouterr().err


def test_cli_error_one_line_in_a_subprocess(tmp_path):
    p = write(tmp_path, SQUARE.encode().replace(b"2 4 3", b"2 4 \x9b[2J" + b"9" * 250))
    r = subprocess.run([sys.executable, "-m", "airfoilmesh", "verify", str(p)], capture_output=True, timeout=120,
                       check=False)
    assert r.returncode == 2 and r.stdout == b""
    lines = r.stderr.decode().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"airfoilmesh: error: {p}:17: found '"), r.stderr
    assert len(lines[0]) < len(str(p)) + MESSAGE_LIMIT and "\x9b" not in lines[0] and lines[0].isprintable()


# ----------------------------------------------------------------------------------------------- memory
def test_blank_line_path_memory(tmp_path):
    # A file with a blank line first took 18 bytes per file byte; now the reader's own peak (beyond the mesh it
    # returns, cached edges included) stays below 4 bytes per file byte.
    from airfoilmesh.bench import bench_mesh

    mesh, _ = bench_mesh(440_000)
    data = b"\n" + gri_bytes(mesh)
    p = write(tmp_path, data)
    del mesh
    tracemalloc.start()
    try:
        back = read_gri(p)
        kept, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert len(data) > 19e6 and back.n_elements > 400_000
    assert (peak - kept) / len(data) < 4.0, ((peak - kept) / len(data), peak, kept, len(data))


# ----------------------------------------------------------------------------------- verify and reorient
def test_verify_reports_the_elements_the_reader_reoriented(tmp_path, capsys):
    from airfoilmesh.cli import main

    p = write(tmp_path, SQUARE.replace("1 2 3\n2 4 3", "1 3 2\n2 3 4"))  # every element clockwise
    m = read_quietly(p)
    assert m.reoriented_elements == 2
    rep = verify(m)
    assert rep.ok and rep.clockwise_elements == 0 and rep.reoriented_elements == 2
    assert "0 clockwise (reoriented 2 clockwise elements when read)" in rep.format()
    assert main(["verify", "--json", str(p)]) == 0
    assert json.loads(capsys.readouterr().out)["reoriented_elements"] == 2
    assert verify(m.replace(nodes=m.nodes * 2)).reoriented_elements == 0  # a derived mesh: not read
    assert "reoriented" not in verify(read_gri(write(tmp_path, SQUARE, "ccw.gri"))).format()


# -------------------------------------------------------------------------------- q = 2, three-node faces
def q2_text(mesh: Mesh, face_order: str = "cmc") -> tuple[str, dict]:
    """A q = 2 .gri of ``mesh`` (a midpoint node per edge), boundary faces listed with three nodes:
    corner, midpoint, corner ("cmc", the format's face order) or corner, corner, midpoint ("ccm")."""
    n = mesh.n_nodes
    topo = edge_topology(mesh.corners, n)
    nodes = np.concatenate([mesh.nodes, mesh.nodes[topo.edges].mean(axis=1)])
    c, ee = mesh.corners, topo.elem_edges + n  # ee[:, i]: midpoint of the face opposite corner i
    elems = np.stack([c[:, 0], ee[:, 2], c[:, 1], ee[:, 1], ee[:, 0], c[:, 2]], axis=1)
    parts = [f"{len(nodes)} {len(elems)} 2\n", float_table(nodes).decode(), f"{len(mesh.boundaries)}\n"]
    for name, faces in mesh.boundaries.items():
        mid = match_faces(topo, faces, n) + n
        three = np.stack([faces[:, 0], mid, faces[:, 1]] if face_order == "cmc" else
                         [faces[:, 0], faces[:, 1], mid], axis=1)
        parts += [f"{len(faces)} 3 {name}\n", int_table(three + 1).decode()]
    parts += [f"{len(elems)} 2 TriLagrange\n", int_table(elems + 1).decode()]
    return "".join(parts), dict(mesh.boundaries)


@pytest.mark.parametrize("face_order", ["cmc", "ccm"])
def test_q2_mesh_with_three_node_faces(tmp_path, face_order):
    mesh = random_mesh(40, seed=3)
    text, expected = q2_text(mesh, face_order)
    m = read_gri(write(tmp_path, text))
    assert m.orders == (2,) and np.array_equal(m.corners, mesh.corners)
    assert list(m.boundaries) == list(expected)
    for name, faces in expected.items():  # the two corners of each face, not a corner and the midpoint
        assert m.boundaries[name].tolist() == faces.tolist()
    assert verify(m).ok


def test_neighbours_that_list_other_nodes_along_their_edge(tmp_path):
    """Two q = 2 elements of an interior edge must list its middle node alike: with a corner of the mesh in its
    place on one side (found by the mutated files), each element is valid alone, but the curved edges do not
    meet (verify: the elements' area is not the area the boundary encloses)."""
    text = BASE_FILES[2].decode()  # q2_text(random_mesh(9, seed=5))
    lines = text.splitlines()
    k = lines.index(next(ln for ln in lines if ln.endswith("TriLagrange"))) + 1  # the first element's line
    first = lines[k].split()
    bad = lines.copy()
    bad[k] = " ".join([first[0], "1", *first[2:]])  # its edge 0 -> 1 gets node 1 (a corner elsewhere) as middle
    err = error_of(tmp_path, "\n".join(bad) + "\n")
    assert err.line > k + 1 and f"(line {k + 1})" in err.detail, str(err)
    assert f"share the edge ({first[0]}, {first[2]}) but list other nodes along it ([{first[0]}, 1, {first[2]}]" \
        in err.detail and "expected the same edge nodes on both sides" in err.detail, str(err)


def test_three_node_face_with_another_middle_node(tmp_path):
    """The node a corner-midpoint-corner face lists between its corners must be its element's edge node: a
    face whose middle node is another edge's midpoint (or a corner) is refused, naming its line."""
    mesh = random_mesh(40, seed=3)
    text, _ = q2_text(mesh)
    lines = text.splitlines()
    k = next(i for i, line in enumerate(lines) if line.endswith(f" 3 {next(iter(mesh.boundaries))}")) + 2
    first, other = lines[k - 1].split(), lines[k].split()
    for middle in (other[1], other[0]):  # another face's midpoint, a corner elsewhere
        bad = lines.copy()
        bad[k - 1] = f"{first[0]} {middle} {first[2]}"
        err = error_of(tmp_path, "\n".join(bad) + "\n")
        assert_names(err, k, f"boundary face [{first[0]}, {middle}, {first[2]}]",
                     f"not its element's along that edge ([{first[0]}, {first[1]}, {first[2]}])",
                     "expected the element's own edge nodes, in order")
    reversed_ok = lines.copy()
    reversed_ok[k - 1] = f"{first[2]} {first[1]} {first[0]}"  # the same face the other way round: read
    read_gri(write(tmp_path, "\n".join(reversed_ok) + "\n", "reversed.gri"))


# ------------------------------------------------------------------------------------- the whole class
def _base_files() -> list[bytes]:
    periodic = PERIODIC.format(x4=1, kind="Translational").encode()
    q2, _ = q2_text(random_mesh(9, seed=5))
    randoms = [gri_bytes(random_mesh(n, seed=s)) for n, s in ((6, 1), (10, 2), (14, 3))]
    return [SQUARE.encode(), periodic, q2.encode(), *randoms]


BASE_FILES = _base_files()
JUNK = [b"0", b"-1", b"1", b"2", b"3", b"5", b"9", b"+", b"-", b"1_1", b"99999999999999999999", b"9223372036854775808",
        b"1e3", b"0x10", b"nan", b"inf", b"-inf", b"1e400", b"1e155", b"1e-160", b"-0", b"0.5", b"abc",
        b"TriLagrange", b"QuadLagrange", b"PeriodicGroup", b"Translational", b"\xff", b"\x00", b"", b"1 2", b"\t"]


GRI_EDITS = [e for e in EDITS if e not in ("truncate", "8 bytes")]


def mutated_files():
    return mutated(BASE_FILES, JUNK, GRI_EDITS)


@contextmanager
def no_hang(seconds: float):
    """Fail instead of hanging (Unix; elsewhere a no-op)."""
    if not hasattr(signal, "setitimer"):
        yield
        return

    def alarm(*_):
        raise TimeoutError(f"the read took more than {seconds} s")

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


@settings(max_examples=400, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(data=mutated_files())
def test_mutated_files_give_a_valid_mesh_or_one_line_error(tmp_path, data):
    p = tmp_path / "mutated.gri"
    p.write_bytes(data)
    try:
        with no_hang(20), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            mesh = read_gri(p)
    except GriError as err:
        assert err.path == str(p) and (err.line is None or 1 <= err.line <= data.count(b"\n") + 1)
        assert_one_bounded_line(err)
        return
    rep = verify(mesh)
    if not rep.ok:
        # only a periodic file may read with faces that do not close to 1e-14: Translational pairs off their
        # translation by up to 1e-6 of the domain size (a folded mesh fails closure by far more); pairs of
        # other types (a rotation, a type the reader does not know) are not checked for geometry
        areas = element_areas(mesh.nodes, mesh.corners)
        assert mesh.periodic and rep.conforming and rep.oriented and np.isfinite(areas).all(), rep.format()
        if all(kind.lower() == "translational" for kind, _ in mesh.periodic):
            assert rep.closure_max_relative < 1e-5, rep.format()


CURVED = """6 1 2
0 0
{x2} {y2}
1 0
0 0.5
0.5 0.5
0 1
3
1 2 Bottom
1 3
1 2 Hypotenuse
3 6
1 2 Left
6 1
1 2 TriLagrange
1 2 3 4 5 6
"""


def test_a_curved_element_inverted_inside_is_refused_naming_its_line(tmp_path):
    """Its corners are counter-clockwise, so only the certified det J bound sees that its bottom edge's middle
    node, pushed up past the opposite corner's side, turns part of it inside out."""
    assert verify(read_gri(write(tmp_path, CURVED.format(x2=0.5, y2=0.1)))).ok  # a mildly curved edge: valid
    with pytest.raises(GriError, match=r"m\.gri:16: order-2 element is inverted inside: its Jacobian determinant "
                                       r"is negative somewhere \(certified lower bound -"):
        read_gri(write(tmp_path, CURVED.format(x2=0.5, y2=0.8)))


# ------------------------------------------------------------------------------------------------- tokens
BOM = b"\xef\xbb\xbf"


@st.composite
def hostile_tokens(draw) -> bytes:
    """A number too long or too large for its place: a sign, up to 20,000 digits (zeros first, or not), and a point,
    an exponent or a letter after them (every choice from booleans: mutations.py)."""
    digits = pick(draw, [b"0", b"1", b"9"]) * integer(draw, 1, 20_000)
    lead = pick(draw, [b"", b"0" * 300, b"1"])
    tail = pick(draw, [b"", b".5", b"e400", b"e-400", b"x", b"e" + b"9" * 300])
    return pick(draw, [b"", b"-", b"+"]) + lead + digits + tail


def with_token(data: bytes, where: int, token: bytes) -> tuple[bytes, int]:
    """``data`` with its token number ``where`` (modulo their count) replaced; and the line (1-based) it is on."""
    spans = [(m.start(), m.end()) for m in re.finditer(rb"\S+", data)]
    a, b = spans[where % len(spans)]
    return data[:a] + token + data[b:], data.count(b"\n", 0, a) + 1


def outcome(path):
    """The mesh read (its arrays), or the error's message without the file name."""
    try:
        m = read_quietly(path)
    except GriError as err:
        assert_one_bounded_line(err)
        return err.line, err.detail
    return m.nodes.tolist(), [g.tolist() for g in m.element_groups], {k: v.tolist() for k, v in m.boundaries.items()}


@st.composite
def base_files(draw) -> bytes:
    return pick(draw, BASE_FILES)


@st.composite
def positions(draw) -> int:
    return integer(draw, 0, 2**20)


@settings(max_examples=60, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(base=base_files(), where=positions(), token=hostile_tokens())
@example(base=SQUARE.encode(), where=0, token=b"1" * 10_001)  # nNode: Python's int() raised "Exceeds the limit"
@example(base=SQUARE.encode(), where=3, token=b"0" * 10_000 + b"1")  # a node coordinate, zeros first
@example(base=SQUARE.encode(), where=40, token=b"0" * 10_000 + b"1")  # an element index, zeros first: int() raised
@example(base=SQUARE.encode(), where=4, token=b"1" * 40_000 + b"x")  # took a minute to refuse (a quadratic match)
@example(base=SQUARE.encode(), where=5, token=b"1e" + b"9" * 5_000)  # a huge float
@example(base=SQUARE.encode(), where=5, token=b"-1e99999")  # a huge float, short: not finite
@example(base=SQUARE.encode(), where=40, token=b"9" * 200)  # a huge integer within the bound: too large
def test_a_huge_or_long_token_anywhere_is_refused_on_its_line(tmp_path, base, where, token):
    data, line = with_token(base, where, token)
    with no_hang(20):
        got = outcome(write(tmp_path, data, "t.gri"))
    if len(token) > MAX_TOKEN:  # refused by the scan, before any token is converted
        assert got == (line, f"found a token of {len(token)} characters ({quote(token[:200])}); expected numbers "
                             f"and titles of at most {MAX_TOKEN} characters"), got


@settings(max_examples=60, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(data=mutated_files())
@example(data=SQUARE.encode())
def test_a_byte_order_mark_before_the_first_line_changes_nothing(tmp_path, data):
    """Read as blanks (Windows editors write one): the file with the mark reads as the file without it, or fails on
    the same line with the same message."""
    if not data.startswith(BOM):
        assert outcome(write(tmp_path, BOM + data, "bom.gri")) == outcome(write(tmp_path, data, "plain.gri"))


@pytest.mark.parametrize("text, line", [(BOM + BOM + SQUARE.encode(), 1),  # a second mark is text
                                        (SQUARE.encode().replace(b"\n0 0\n", b"\n" + BOM + b"0 0\n"), 2)])
def test_a_byte_order_mark_anywhere_else_is_text(tmp_path, text, line):
    assert_names(error_of(tmp_path, text), line, "found '\\ufeff")
