"""Projection onto the walls (wall distance, closest point, x_b) and the sizing function h(d, x_b)."""

from __future__ import annotations

import numpy as np
import pytest

from airfoilmesh.errors import ConfigError, InputError
from airfoilmesh.geometry import CircleCurve, three_element
from airfoilmesh.geometry.passage import course_passage
from airfoilmesh.sizing import SIZING_DEFAULTS, SizingFunction, Walls, project_walls


@pytest.fixture(scope="module")
def passage():
    return course_passage()


@pytest.fixture(scope="module")
def walls(passage):
    return Walls(passage.walls, axial=passage.axial)


def _normal(curve, t):
    d1 = curve.evaluate(t, 1)
    return np.column_stack([d1[:, 1], -d1[:, 0]]) / np.hypot(*d1.T)[:, None]  # outward for ccw


def _reference(curves, points, per_piece=256):
    """Brute force: Newton from the nearest of 256 samples per spline piece (a tie window of ~1e-8)."""
    w = Walls(curves)
    s = w._width.size
    w._sample_seg = np.repeat(np.arange(s), per_piece)
    w._sample_u = (w._width[:, None] * np.arange(per_piece) / per_piece).ravel()
    w._samples = w._evaluate(w._sample_seg, w._sample_u)[0]
    w._tree = None
    near = w.tree.query(points)[1]
    _, _, pos, f = w._newton(points[:, 0].copy(), points[:, 1].copy(), w._sample_seg[near], w._sample_u[near])
    return np.sqrt(f), pos


def test_points_off_the_spline_project_back_exactly(passage, walls):
    rng = np.random.default_rng(3)
    blade = passage.blade
    t = rng.uniform(0.05, blade.length - 0.05, 4000)  # away from the trailing-edge corner
    off = rng.uniform(1e-6, 0.05, t.size)
    foot = blade.evaluate(t)
    p = foot + off[:, None] * _normal(blade, t)
    proj = walls.project(p)
    assert (proj.wall == 0).all()
    np.testing.assert_allclose(proj.distance, off, rtol=0, atol=1e-12)
    np.testing.assert_allclose(proj.closest, foot, rtol=0, atol=1e-12)
    np.testing.assert_allclose(proj.t, t, rtol=0, atol=1e-10)
    np.testing.assert_array_equal(proj.x_b, proj.closest[:, 0])
    on = walls.project(foot)  # points on the spline: distance 0 to rounding
    assert on.distance.max() <= 1e-12


def test_the_upper_wall_is_the_blade_shifted_by_the_pitch(passage, walls):
    t = np.linspace(0.1, passage.blade.length - 0.1, 500)
    p = passage.blade.evaluate(t) + 0.02 * _normal(passage.blade, t)
    low, high = walls.project(p), walls.project(p + [0.0, 18.0])
    assert (low.wall == 0).all() and (high.wall == 1).all()
    np.testing.assert_allclose(high.distance, low.distance, atol=1e-12)
    np.testing.assert_allclose(high.x_b, low.x_b, atol=1e-12)


def test_matches_brute_force_everywhere(passage, walls):
    """Random points over the passage's box (inside the blades too, where the closest point jumps across the
    thin trailing edge): the nearest wall point, to 1e-12."""
    rng = np.random.default_rng(0)
    p = np.column_stack([rng.uniform(-26.5, 26.4, 40_000), rng.uniform(-13.3, 16.8, 40_000)])
    proj = walls.project(p)
    ref, _ = _reference(passage.walls, p)
    assert np.abs(proj.distance - ref).max() <= 1e-12
    _, _, d0 = passage.blade.project(p[:2000])  # the curve's own projection agrees
    d1 = Walls([passage.blade]).project(p[:2000]).distance
    np.testing.assert_allclose(d1, d0, atol=1e-12)


def test_few_points_and_many_points_agree(walls):
    rng = np.random.default_rng(5)
    p = np.column_stack([rng.uniform(-40, 40, 60_000), rng.uniform(-30, 30, 60_000)])
    whole = walls.project(p)
    pieces = [walls.project(p[i:i + 7]) for i in range(0, 700, 7)]
    np.testing.assert_allclose(np.concatenate([q.distance for q in pieces]), whole.distance[:700], atol=1e-12)


def test_trailing_edge_corner_wedge_projects_onto_the_corner(passage, walls):
    te = passage.trailing_edge
    a, b = passage.blade.evaluate(1e-6, 1)[0], -passage.blade.evaluate(passage.blade.length - 1e-6, 1)[0]
    bisector = -(a / np.hypot(*a) + b / np.hypot(*b))
    bisector /= np.hypot(*bisector)
    p = te + np.outer([0.01, 0.5, 3.0], bisector)
    proj = walls.project(p)
    np.testing.assert_array_equal(proj.closest, np.tile(te, (3, 1)))
    np.testing.assert_allclose(proj.distance, [0.01, 0.5, 3.0], atol=1e-12)
    assert (proj.t == 0).all()


def test_three_element_walls_and_circles():
    elements = three_element()
    curves = {e.name: e.curve for e in elements}
    rng = np.random.default_rng(2)
    p = np.column_stack([rng.uniform(-0.5, 1.5, 20_000), rng.uniform(-0.5, 0.5, 20_000)])
    proj = project_walls(p, curves)
    ref, _ = _reference(curves, p, per_piece=16)  # 4,000 pieces a section: samples 2e-6 to 5e-5 apart
    assert np.abs(proj.distance - ref).max() <= 1e-12
    circle = CircleCurve((3.0, 0.0), 0.5)
    both = Walls({**curves, "Cylinder": circle}).project(p + [2.0, 0.0])
    exact = np.abs(np.hypot(p[:, 0] - 1.0, p[:, 1]) - 0.5)
    on_circle = both.wall == 3
    assert on_circle.any()
    np.testing.assert_allclose(both.distance[on_circle], exact[on_circle], atol=1e-15)


def test_bad_points_and_walls():
    curves = {e.name: e.curve for e in three_element()}
    with pytest.raises(InputError, match=r"\(n, 2\)"):
        project_walls(np.zeros((3, 3)), curves)
    with pytest.raises(InputError, match="NaN"):
        project_walls([[0.0, np.nan]], curves)
    with pytest.raises(InputError, match="no walls"):
        Walls({})


# ----------------------------------------------------------------------------------------- sizing function
def test_default_sizing_function_shape(passage, walls):
    h = SizingFunction.for_walls(walls)
    c = passage.chord
    assert h.chord == pytest.approx(c) and h.edges == pytest.approx((passage.leading_edge[0], passage.trailing_edge[0]))
    mid = 0.5 * (passage.leading_edge[0] + passage.trailing_edge[0])
    at_wall = h(0.0, mid)
    assert at_wall == pytest.approx(SIZING_DEFAULTS["wall"] * c, rel=1e-6)
    assert h(0.0, passage.leading_edge[0]) == pytest.approx(SIZING_DEFAULTS["edge"] * at_wall)
    assert h(0.0, passage.trailing_edge[0]) == pytest.approx(SIZING_DEFAULTS["edge"] * at_wall)
    d = np.linspace(0, 30, 50)
    grow = h(d, np.full_like(d, mid))
    assert (np.diff(grow) >= 0).all() and grow[-1] == pytest.approx(SIZING_DEFAULTS["far"] * c)
    assert (h(d, np.full_like(d, mid)) > 0).all()
    twice = h.with_factor(2.0)
    np.testing.assert_allclose(twice(d, d), 2 * h(d, d), rtol=1e-15)
    pts = np.array([[0.0, 5.0], [20.0, 0.0]])
    proj = walls.project(pts)
    np.testing.assert_array_equal(h.at(pts, walls), h(proj.distance, proj.x_b))


@pytest.mark.parametrize("chord", [1.0, 7.3, 45.0])
def test_the_edge_refinement_reaches_edge_width_chords_along_the_wall(chord):
    # h between the edges, in units of c, is a function of (x_b - x_k) / c alone: the edge width scales with c
    h = SizingFunction(chord=chord, edges=(2.0 * chord, 3.0 * chord), edge_width=0.05)
    s = np.linspace(-0.3, 0.3, 61)  # chords from the leading edge
    mid = 2.5 * chord
    rel = h(np.zeros_like(s), 2.0 * chord + s * chord) / h(0.0, mid)
    want = 1.0 - (1.0 - h.edge) * np.exp(-(np.minimum(np.abs(s), np.abs(s - 1.0)) / 0.05) ** 2)
    np.testing.assert_allclose(rel, want, rtol=1e-12)
    one_width = h(0.0, 2.0 * chord + 0.05 * chord) / h(0.0, mid)
    assert one_width == pytest.approx(1.0 - (1.0 - h.edge) / np.e, rel=1e-12)  # e^-1 of the dip, at any chord


@pytest.mark.parametrize("key,value,match", [("wall", 0.0, "wall = 0"), ("wall", -1.0, "wall = -1"),
                                             ("factor", 0.0, "factor = 0"), ("edge", 1.5, "edge = 1.5"),
                                             ("far", 0.001, "far = 0.001 is below"), ("growth", -0.1, "growth"),
                                             ("edge_width", float("nan"), "edge_width")])
def test_sizing_function_must_be_positive(walls, key, value, match):
    with pytest.raises(ConfigError, match=match):
        SizingFunction.for_walls(walls, **{key: value})


def test_unknown_sizing_key(walls):
    with pytest.raises(ConfigError, match="unknown sizing key 'wal'"):
        SizingFunction.for_walls(walls, wal=0.1)


def test_walks_that_run_out_of_hops_go_on(passage, walls, monkeypatch):
    """One hop per walk: every walk that crosses a piece stops early and goes on from there, to the same
    closest points."""
    import airfoilmesh.sizing as sizing

    rng = np.random.default_rng(7)
    p = np.column_stack([rng.uniform(-26.5, 26.4, 5000), rng.uniform(-13.3, 16.8, 5000)])
    want = walls.project(p)
    monkeypatch.setattr(sizing, "_HOPS", 1)
    got = Walls(passage.walls, axial=passage.axial).project(p)
    np.testing.assert_allclose(got.distance, want.distance, rtol=0, atol=1e-12)
    np.testing.assert_allclose(got.closest, want.closest, rtol=0, atol=1e-12)


def test_sizing_function_scaled_to_a_mesh():
    from airfoilmesh import Mesh

    # a strip: two wall faces of length 1 and 3 (median 2) on y = 0, its longest edge the diagonal (5, 3)
    mesh = Mesh([[0.0, 0], [1, 0], [4, 0], [0, 3], [4, 3]], [[0, 1, 3], [1, 2, 4], [1, 4, 3]],
                {"Wall": [[0, 1], [1, 2]], "Top": [[4, 3]]})
    walls = Walls({"Wall": CircleCurve((2.0, -1.0), 1.0)})  # c: the circle's extent, 2
    h = SizingFunction.for_mesh(mesh, walls)
    assert h.chord == 2.0 and h.wall == 2.0 / 2.0 and h.far == np.hypot(3.0, 3.0) / 2.0
    assert h(0.0, 2.0) == 2.0  # at the wall, away from the edges: the mesh's median wall face
    assert h.growth == SIZING_DEFAULTS["growth"] and h.edge == SIZING_DEFAULTS["edge"]
    given = SizingFunction.for_mesh(mesh, walls, wall=0.1, factor=2.0)  # what is given wins
    assert given.wall == 0.1 and given.far == h.far and given.factor == 2.0
    with pytest.raises(InputError, match="no faces on the walls"):
        SizingFunction.for_mesh(mesh, Walls({"Slat": CircleCurve((2.0, -1.0), 1.0)}))
