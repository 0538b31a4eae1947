"""Curving layer meshes (Mesh.quads): the wall's curvature carried up the columns, every element certified at
q = 2, 3, 4 where plain curving fails, the wall on its curve, the pairs kept; curved layer meshes refine certified."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from airfoilmesh import InputError, Mesh, curve, refine_local, refine_uniform, verify
from airfoilmesh.curving_engine import chord_points
from airfoilmesh.highorder import face_nodes
from airfoilmesh.topology import mesh_edges
from layer_meshes import circle_layers, naca_layers


@pytest.fixture(scope="module")
def circle():
    return circle_layers(n_wall=64)


@pytest.fixture(scope="module")
def naca():
    return naca_layers(max_spacing=0.08, growth=1.25)


def certified_on_curve(mesh: Mesh, curves: dict) -> None:
    rep = verify(mesh, curves=curves)
    assert rep.curved.uncertified == 0 and rep.curved.inverted == 0
    assert rep.curved.wall.max_distance <= 1e-12
    assert rep.hanging_nodes == 0 and rep.clockwise_elements == 0


@pytest.mark.parametrize("case", ["circle", "naca"])
@pytest.mark.parametrize("q", [2, 3, 4])
def test_every_element_certified(case, q, request):
    lm = request.getfixturevalue(case)
    r = curve(lm.mesh, q, curves=lm.curves)
    assert r.bounds.certified.all() and r.fixed == 0
    certified_on_curve(r.mesh, lm.curves)
    # the columns: every layer's elements curved, each layer's worst scaled Jacobian reported
    per_layer = r.layer_min_scaled_jacobian
    assert per_layer.size == int(r.layers.max()) + 1 and np.isfinite(per_layer).all()
    assert per_layer.min() == pytest.approx(r.bounds.scaled[r.layers >= 0].min())
    assert per_layer.min() > 0.5
    print(f"{case} q={q}: min scaled J {r.min_scaled_jacobian:.4f}; per layer {np.round(per_layer, 3).tolist()}")
    # the pairs follow the elements' new numbering
    m = lm.mesh
    assert np.array_equal(np.sort(r.element_map[r.mesh.quads], axis=1), np.sort(m.quads, axis=1))


def test_plain_curving_fails_on_the_same_mesh(circle):
    """Without its pairs the mesh curves as any other: the wall elements, 30 first heights high sagittas, fail."""
    m = circle.mesh
    with pytest.raises(InputError, match="cannot be curved"):
        curve(Mesh(m.nodes, m.corners, dict(m.boundaries)), 2, curves=circle.curves)


def _edge_disp(r, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(K, q-1, 2) displacement of the inner nodes of edges (a, b) of the curved mesh from their chord, a to b."""
    cm, q = r.mesh, r.order
    conn = cm.element_groups[0]
    lat_faces = [conn[:, [q, -1]], conn[:, [-1, 0]], conn[:, [0, q]]]  # corners (f+1, f+2) of face f
    fn = face_nodes(q)
    key = {}
    for f in range(3):
        ends = lat_faces[f]
        for e in range(len(conn)):
            key[(int(ends[e, 0]), int(ends[e, 1]))] = conn[e, fn[f, 1:-1]]
    out = []
    for u, v in zip(a.tolist(), b.tolist()):
        inner = key[(u, v)] if (u, v) in key else key[(v, u)][::-1]
        out.append(cm.nodes[inner])
    out = np.array(out)
    return out - chord_points(cm.nodes, a, b, q)


def test_layers_carry_the_walls_curvature(circle):
    """Each layer's edges across the column are the wall's curve displaced up (whole near the wall), the top of the
    column straight."""
    r = curve(circle.mesh, 3, curves=circle.curves)
    m = r.mesh
    qn = m.quad_nodes
    wall = circle.mesh.boundaries["Wall"]
    n = np.int64(m.n_nodes)
    key = qn[:, 0] * n + qn[:, 1]
    rows = np.flatnonzero(np.isin(key, wall[:, 0] * n + wall[:, 1]))
    d_wall = _edge_disp(r, qn[rows, 0], qn[rows, 1])
    d_up = _edge_disp(r, qn[rows, 3], qn[rows, 2])  # the first layer's top edge
    assert np.abs(d_wall).max() > 30 * circle.h0
    assert np.abs(d_up - d_wall).max() <= 1e-12 * np.abs(d_wall).max()
    by_bottom = {int(k): i for i, k in enumerate(key)}
    tops = []
    for q0 in rows[:8]:
        q = q0
        while (nxt := by_bottom.get(int(qn[q, 3] * n + qn[q, 2]))) is not None:
            q = nxt
        tops.append(q)
    tops = np.array(tops)
    assert np.abs(_edge_disp(r, qn[tops, 3], qn[tops, 2])).max() <= 1e-15


@pytest.mark.parametrize("q", [2, 3])
def test_refining_a_curved_layer_mesh_stays_certified(naca, q, caplog):
    c = curve(naca.mesh, q, curves=naca.curves).mesh
    with caplog.at_level(logging.WARNING):
        u = refine_uniform(c, curves=naca.curves)
        loc = refine_local(c, [(0.0, 0.0, 0.02)], curves=naca.curves)
    assert not caplog.records  # nothing needed a fix, nothing left off the curve
    for r in (u, loc):
        assert r.off_curve_nodes == 0
        certified_on_curve(r.mesh, naca.curves)
        assert r.mesh.orders[0] == q
    assert len(u.mesh.quads) == 4 * len(c.quads)


def test_curved_layer_mesh_refined_twice_keeps_its_layers(circle):
    c = curve(circle.mesh, 2, curves=circle.curves).mesh
    r = refine_uniform(c, curves=circle.curves, levels=2)
    certified_on_curve(r.mesh, circle.curves)
    assert len(r.mesh.quads) == 16 * len(c.quads)
    assert mesh_edges(r.mesh).n_edges > 0
