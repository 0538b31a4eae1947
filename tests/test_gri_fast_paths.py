"""The .gri reader's and writer's fast paths give what the general ones give, bit for bit.

The reader parses the blocks our writer writes (fixed columns) without a per-number parse, and falls back to
numpy's parser for anything else; the writer formats integers four digits at a time, block by block.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import airfoilmesh.formats._gri_lines as gri_lines
from airfoilmesh import Mesh
from airfoilmesh.formats.gri import read_gri, write_gri
from airfoilmesh.formats.textio import POW10, float_table, format_ints, int_table, join_columns
from airfoilmesh.formats.textscan import fixed_format_floats
from conftest import random_mesh

finite = st.floats(allow_nan=False, allow_infinity=False).filter(lambda v: v == 0 or 1e-290 <= abs(v) <= 1e290)


def _general(text: bytes, shape) -> np.ndarray:
    return np.fromstring(text, dtype=np.float64, sep=" ").reshape(shape)


@settings(max_examples=200, deadline=None)
@given(hnp.arrays(np.float64, hnp.array_shapes(min_dims=2, max_dims=2, max_side=40), elements=finite))
def test_fixed_format_floats_read_back_what_float_table_wrote(a):
    text = float_table(a)
    values, end = fixed_format_floats(text, 0, a.shape[0], a.shape[1])
    assert end == len(text)
    np.testing.assert_array_equal(values.view(np.int64), a.view(np.int64))  # -0.0 too
    np.testing.assert_array_equal(values.view(np.int64), _general(text, a.shape).view(np.int64))


@settings(max_examples=300, deadline=None)
@given(hnp.arrays(np.float64, (5, 2), elements=finite), st.integers(0, 249), st.integers(0, 255))
def test_a_changed_byte_is_refused_or_read_as_numpy_reads_it(a, at, byte):
    # anything but the exact layout goes to the general parser; a layout still exact reads as numpy reads it
    text = bytearray(float_table(a))
    text[at] = byte
    got = fixed_format_floats(bytes(text), 0, 5, 2)
    if got is not None:
        np.testing.assert_array_equal(got[0].view(np.int64), _general(bytes(text), (5, 2)).view(np.int64))


def _halfway_texts(count: int) -> list[bytes]:
    """Fields whose value, in extended precision, falls exactly halfway between two doubles."""
    rng = np.random.default_rng(7)
    out = []
    while len(out) < count:
        mant = rng.integers(10**16, 10**17, 200_000)
        x = mant.astype(np.longdouble) / POW10[340 + 16 + 3]  # values in [1e-3, 1e-2)
        for m in mant[(x.view(np.uint64)[::2] & 0x7FF) == 0x400][: count - len(out)]:
            s = str(int(m))
            out.append(f" {s[0]}.{s[1:]}e-03 ".encode())
    return out


def test_values_halfway_in_extended_precision_are_rounded_from_the_text():
    texts = _halfway_texts(40)
    text = b"".join(t + b"\n" for t in texts)
    values, _ = fixed_format_floats(text, 0, len(texts), 1)
    expect = np.array([float(t) for t in texts])
    np.testing.assert_array_equal(values[:, 0].view(np.int64), expect.view(np.int64))
    rounded_twice = np.array([float(np.longdouble(int(t[1:2] + t[3:19])) / POW10[340 + 19]) for t in texts])
    assert (rounded_twice != expect).any()  # rounding the extended value again would be wrong for some


def test_read_gri_takes_the_fast_path_and_reads_what_the_general_path_reads(tmp_path, monkeypatch):
    mesh = random_mesh(400, seed=3)
    mesh = Mesh(mesh.nodes * 1e-3 - 0.25, mesh.elements, mesh.boundaries)
    path = write_gri(mesh, tmp_path / "m.gri")
    calls = []
    fast = gri_lines._fixed_block
    monkeypatch.setattr(gri_lines, "_fixed_block", lambda *a: calls.append(fast(*a)) or calls[-1])
    a = read_gri(path)
    assert len(calls) == 2 + len(mesh.boundaries) and all(c is not None for c in calls)  # every block, fast
    monkeypatch.setattr(gri_lines, "_fixed_block", lambda *a: None)
    b = read_gri(path)
    np.testing.assert_array_equal(a.nodes.view(np.int64), b.nodes.view(np.int64))
    np.testing.assert_array_equal(a.nodes, mesh.nodes)
    np.testing.assert_array_equal(a.elements, b.elements)
    for name in mesh.boundaries:
        np.testing.assert_array_equal(a.boundaries[name], b.boundaries[name])


def test_unaligned_and_blank_separated_blocks_read_the_general_way(tmp_path):
    # lines not in our writer's columns (unaligned integers, a blank line inside a block, a value with fewer
    # digits) are parsed by the general parser and read the same
    text = ("4 2 2\n0.0 0.0\n 1.0000000000000000e+00  0.0000000000000000e+00\n1 1\n\n0 1\n1\n4 2 Wall\n1 2\n2 3\n"
            "3 4\n4 1\n2 1 TriLagrange\n1 2 3\n1   3 4\n")
    (tmp_path / "u.gri").write_text(text)
    m = read_gri(tmp_path / "u.gri")
    assert m.elements.tolist() == [[0, 1, 2], [0, 2, 3]]
    np.testing.assert_array_equal(m.nodes, [[0, 0], [1, 0], [1, 1], [0, 1]])


@settings(max_examples=100, deadline=None)
@given(hnp.arrays(np.int64, hnp.array_shapes(min_dims=2, max_dims=2, max_side=30),
                  elements=st.integers(0, 2**62) | st.integers(0, 99)))
def test_int_table_as_format_ints_writes_it(a):
    assert int_table(a) == join_columns([format_ints(a[:, i]) for i in range(a.shape[1])])


def test_int_table_of_negative_values_as_before():
    a = np.array([[-3, 10], [4, -200]])
    assert int_table(a) == b"-3   10\n 4 -200\n"


@pytest.mark.parametrize("rows", [1, (1 << 14) + 3])
def test_blocks_of_rows_join_seamlessly(rows):
    rng = np.random.default_rng(rows)
    a = rng.integers(0, 10**7, (rows, 3))
    assert int_table(a) == join_columns([format_ints(a[:, i]) for i in range(3)])
    f = rng.standard_normal((rows, 2))
    np.testing.assert_array_equal(fixed_format_floats(float_table(f), 0, rows, 2)[0], f)


def test_fixed_width_ints_take_no_digit_for_a_carriage_return():
    from airfoilmesh.formats.textscan import fixed_width_ints

    assert fixed_width_ints(b"1 2 3\r\n1 2 34\n", 0, 2) is None  # one width, but only the first line ends in CR LF
    values, end = fixed_width_ints(b" 1 2 3\r\n10 2 3\r\n", 0, 2)
    assert values.tolist() == [[1, 2, 3], [10, 2, 3]] and end == 16


@settings(max_examples=100, deadline=None)
@given(hnp.arrays(np.int64, hnp.array_shapes(min_dims=2, max_dims=2, max_side=20), elements=st.integers(0, 10**9)),
       st.integers(0, 10**6), st.integers(0, 255))
def test_fixed_width_ints_read_int_table_or_refuse(a, at, byte):
    from airfoilmesh.formats.textscan import fixed_width_ints

    text = int_table(a)
    values, end = fixed_width_ints(text, 0, a.shape[0])
    np.testing.assert_array_equal(values, a)
    changed = bytearray(text)
    changed[at % len(text)] = byte
    got = fixed_width_ints(bytes(changed), 0, a.shape[0])
    if got is not None:  # still our layout: the numbers numpy reads
        np.testing.assert_array_equal(got[0].ravel(), np.fromstring(bytes(changed), dtype=np.int64, sep=" "))
