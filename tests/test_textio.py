"""Exact float text: every double reads back bit-identical; the line scan and the one-call number parse."""

import re

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from airfoilmesh.formats import textscan
from airfoilmesh.formats.textio import float_table, int_table
from airfoilmesh.formats.textscan import parse_numbers, scan_lines
from mutations import index, integer


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=1, max_size=200))
def test_floats_round_trip_bit_identical(values):
    v = np.array(values, dtype=np.float64)
    back = np.array(float_table(v).split(), dtype=np.float64)
    assert np.array_equal(back.view(np.int64), v.view(np.int64))


def test_awkward_values():
    v = np.array([0.0, -0.0, 0.1, 1 / 3, 1e23, 9.999999999999999e22, 5e-324, 2.2250738585072014e-308,
                  1.7976931348623157e308, 99.99999999999999, 1e-5, 123456789.0, -7.0])
    back = np.array(float_table(v).split(), dtype=np.float64)
    assert np.array_equal(back.view(np.int64), v.view(np.int64))


def test_random_large_table_round_trips():
    rng = np.random.default_rng(0)
    v = (rng.standard_normal((50_000, 2)) * 10.0 ** rng.integers(-30, 30, (50_000, 2)))
    back = np.fromstring(float_table(v), sep=" ").reshape(v.shape)
    assert np.array_equal(back, v)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.integers(-10**12, 10**12), min_size=1, max_size=100))
def test_ints_round_trip(values):
    a = np.array(values).reshape(-1, 1)
    assert np.array(int_table(a).split(), dtype=np.int64).tolist() == values


def test_atomic_write_of_pieces_with_reserved_blocks(tmp_path):
    """A large file's blocks are reserved before it is written: the file holds exactly the pieces, a size
    announced too large leaves no zeros at the end, and a failure while the pieces are made keeps the old
    file and leaves no temporary one."""
    from airfoilmesh.formats.textio import atomic_write_parts

    big = np.arange(400_000, dtype="<i8")  # 3.2 MB: above the size from which blocks are reserved
    pieces = [b"head\n", memoryview(big).cast("B"), b"\ntail\n"]
    path = tmp_path / "big.bin"
    atomic_write_parts(path, pieces)
    expect = b"".join(bytes(p) for p in pieces)
    assert path.read_bytes() == expect
    atomic_write_parts(path, iter(pieces), size=len(expect) + 12345)
    assert path.read_bytes() == expect

    def failing():
        yield b"partial"
        raise RuntimeError("failure while making the data")

    with pytest.raises(RuntimeError, match="failure while making"):
        atomic_write_parts(path, failing(), size=2 * len(expect))
    assert path.read_bytes() == expect
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.bin"]


@pytest.mark.parametrize("text", [b"", b"\n", b" ", b"\t\r\n  \n", b"\n" * 10_000])
@pytest.mark.parametrize("dtype", [np.int64, np.float64])
def test_whitespace_holds_no_number(text, dtype):
    # numpy 2.4's fromstring finds [0] (or [-1.]) in whitespace: an empty OpenFOAM list '0 ( )' read as one label
    assert parse_numbers(text, dtype, 0).tolist() == []
    assert parse_numbers(text, dtype, 1) is None
    assert parse_numbers(b"7" + text, dtype, 1).tolist() == [7]


@st.composite
def texts(draw) -> bytes:
    """Up to 300 bytes of a, b, space, tab, newline (every choice from booleans: mutations.py)."""
    return bytes(b"ab \t\n"[index(draw, 5)] for _ in range(integer(draw, 0, 300)))


@settings(max_examples=150, deadline=None, derandomize=True, database=None)
@given(text=texts(), limit=st.builds(int, st.booleans()).map(lambda b: 3 + 5 * b), chunk=st.booleans())
@example(text=b"aaaa", limit=3, chunk=False)
@example(text=b"ab\n   \n      aaaa", limit=3, chunk=True)
def test_the_first_long_token_is_found_wherever_it_lies(text, limit, chunk):
    """Against a regular expression, with chunks of 7 bytes (tokens across chunk boundaries) or the usual ones."""
    want = next((m.start() for m in re.finditer(rb"[^\x00-\x20]+", text) if m.end() - m.start() > limit), -1)
    with pytest.MonkeyPatch.context() as mp:
        if chunk:
            mp.setattr(textscan, "_CHUNK", 7)
        assert scan_lines(text, max_token=limit).long_token == want
        assert scan_lines(text, max_token=limit, drop_blank=True).long_token == want
        assert scan_lines(text).long_token == -1  # not looked for
