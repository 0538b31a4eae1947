"""Exact float text: every double reads back bit-identical."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from airfoilmesh.formats.textio import float_table, int_table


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
