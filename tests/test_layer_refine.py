"""Refinement of layer meshes (Mesh.quads): pairs carried to the children, new wall nodes on the curve with their
stacks moved along, first heights halved, nothing inverted; local refinement refines whole columns."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from airfoilmesh import Mesh, refine_local, refine_marked, refine_uniform, verify
from airfoilmesh.mesh_quality import triangle_angles
from airfoilmesh.refine import refine_edges
from airfoilmesh.topology import element_areas
from layer_meshes import circle_layers, naca_layers


@pytest.fixture(scope="module")
def circle():
    return circle_layers(n_wall=64)


@pytest.fixture(scope="module")
def naca():
    return naca_layers(max_spacing=0.08, growth=1.25)


def wall_quads(mesh: Mesh, wall: str = "Wall") -> np.ndarray:
    """(F,) the quad whose first edge (n0 -> n1) is each wall face (a, b) as the mesh stores it (-1: none)."""
    qn = mesh.quad_nodes
    n = np.int64(mesh.n_nodes)
    key = qn[:, 0] * n + qn[:, 1]
    order = np.argsort(key)
    f = mesh.boundaries[wall]
    want = f[:, 0] * n + f[:, 1]
    pos = np.minimum(np.searchsorted(key[order], want), key.size - 1)
    return np.where(key[order][pos] == want, order[pos], -1)


def first_heights(mesh: Mesh, rows: np.ndarray) -> np.ndarray:
    """Height of the wall-row quads ``rows``: the distance of their top edge's middle from the wall face's line."""
    q = mesh.quad_nodes[rows]
    x = mesh.nodes
    b0, b1 = x[q[:, 0]], x[q[:, 1]]
    top = 0.5 * (x[q[:, 2]] + x[q[:, 3]])
    u, v = b1 - b0, top - b0
    return np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]) / np.hypot(u[:, 0], u[:, 1])


def wall_distance(mesh: Mesh, curve, wall: str = "Wall") -> float:
    return float(curve.project(mesh.nodes[np.unique(mesh.boundaries[wall])])[2].max())


@pytest.mark.parametrize("case", ["circle", "naca"])
def test_three_uniform_levels_keep_the_layers(case, request, caplog):
    lm = request.getfixturevalue(case)
    mesh, curve = lm.mesh, lm.curves["Wall"]
    rows = wall_quads(mesh)
    assert (rows >= 0).all()  # the fixture: every wall face under a column
    angles = [float(triangle_angles(mesh.nodes, mesh.corners).max())]
    for level in range(1, 4):
        with caplog.at_level(logging.WARNING):
            r = refine_uniform(mesh, curves=lm.curves)
        fine = r.mesh
        assert r.off_curve_nodes == 0 and not caplog.records
        assert (element_areas(fine.nodes, fine.corners) > 0).all()
        assert wall_distance(fine, curve) <= 1e-12
        assert len(fine.quads) == 4 * len(mesh.quads)  # and Mesh() checked that every pair shares an edge
        rows = wall_quads(fine)
        assert (rows >= 0).all()  # every wall face is a quad's first edge: wall side first
        h = first_heights(fine, rows)
        assert np.abs(h / (lm.h0 / 2 ** level) - 1).max() <= 0.05
        angles.append(float(triangle_angles(fine.nodes, fine.corners).max()))
        mesh = fine
    print(f"{case}: largest angle per level", [round(a, 2) for a in angles])
    assert max(angles) <= angles[0] + 1.0


def test_children_pair_around_the_diagonal_middle(circle):
    """The eight children of a quad's two triangles make its four sub-quads, the centre node at the mean of the
    quad's corners; with no curve nothing else moves."""
    mesh = circle.mesh
    fine = refine_uniform(mesh).mesh
    qn, fq = mesh.quad_nodes, fine.quad_nodes.reshape(-1, 4, 4)
    # sub-quad k holds corner k of its parent quad, at its own position k
    assert np.array_equal(fq[:, np.arange(4), np.arange(4)], qn)
    centre = fq[:, 0, 2]
    assert (fq[:, :, [2, 3, 0, 1]][:, np.arange(4), np.arange(4)] == centre[:, None]).all()
    assert np.allclose(fine.nodes[centre], mesh.nodes[qn].mean(axis=1), rtol=0, atol=1e-15)


def test_without_quads_the_snap_inverts_and_is_held_back(circle, caplog):
    """Today's refinement of the same mesh without its pairs leaves every new wall node short of the curve."""
    m = circle.mesh
    plain = Mesh(m.nodes, m.corners, dict(m.boundaries))
    with caplog.at_level(logging.WARNING):
        r = refine_uniform(plain, curves=circle.curves)
    assert r.off_curve_nodes == len(m.boundaries["Wall"])
    assert len(r.mesh.quads) == 0


def test_local_refinement_at_the_leading_edge(naca, caplog):
    mesh, curve = naca.mesh, naca.curves["Wall"]
    with caplog.at_level(logging.WARNING):
        r = refine_local(mesh, [(0.0, 0.0, 0.02)], curves=naca.curves)
    fine = r.mesh
    assert r.off_curve_nodes == 0 and r.guarded_nodes == 0 and not caplog.records
    rep = verify(fine)
    assert rep.hanging_nodes == 0 and rep.clockwise_elements == 0 and rep.closure_max < 1e-12
    assert wall_distance(fine, curve) <= 1e-12
    assert len(fine.boundaries["Wall"]) > len(mesh.boundaries["Wall"])
    # whole columns refined: no thin slivers from bisecting a layer triangle across its long diagonal
    assert triangle_angles(fine.nodes, fine.corners).max() < 125.0
    # pairs: both triangles red -> their four sub-quads; both unsplit -> kept as they were
    kids = np.bincount(r.parent, minlength=mesh.n_elements)
    pair_of = np.full(mesh.n_elements, -1)
    pair_of[mesh.quads.ravel()] = np.repeat(np.arange(len(mesh.quads)), 2)
    pq = pair_of[r.parent[fine.quads]]
    from_one = pq[(pq[:, 0] == pq[:, 1]) & (pq[:, 0] >= 0), 0]
    per_pair = np.bincount(from_one, minlength=len(mesh.quads))
    both_red = (kids[mesh.quads] == 4).all(axis=1)
    assert both_red.sum() > 100
    assert (per_pair[both_red] == 4).all()
    untouched = (kids[mesh.quads] == 1).all(axis=1)
    kept = set(map(tuple, fine.quads.tolist()))
    assert all((e, f) in kept for e, f in mesh.quads[untouched].tolist())


def test_local_refinement_of_a_small_spot_refines_the_whole_column(naca, caplog):
    """Marking one wall-row triangle splits its wall face: its column is refined up to its top, so the stack moves
    with the new wall node (else the snap would be held back: 40 times the first height)."""
    mesh = naca.mesh
    le = int(np.argmin(mesh.nodes[mesh.boundaries["Wall"][:, 0], 0]))
    face = mesh.boundaries["Wall"][le]
    e = int(mesh.quads[wall_quads(mesh)[le], 0])
    assert set(face.tolist()) <= set(mesh.corners[e].tolist())
    with caplog.at_level(logging.WARNING):
        r = refine_marked(mesh, [e], curves=naca.curves)
    assert r.off_curve_nodes == 0 and not caplog.records
    assert wall_distance(r.mesh, naca.curves["Wall"]) <= 1e-12
    assert r.mesh.n_elements > mesh.n_elements + 100  # a column of ~30 quads, red


def test_refinement_after_local_refinement(naca, caplog):
    """A locally refined layer mesh refines again (locally, with its history, and uniformly) on the curve."""
    r1 = refine_local(naca.mesh, [(0.0, 0.0, 0.02)], curves=naca.curves)
    with caplog.at_level(logging.WARNING):
        r2 = refine_local(r1.mesh, [(0.0, 0.0, 0.01)], curves=naca.curves, history=r1)
        u = refine_uniform(r1.mesh, curves=naca.curves)
    for r in (r2, u):
        assert r.off_curve_nodes == 0
        assert wall_distance(r.mesh, naca.curves["Wall"]) <= 1e-12
        assert (element_areas(r.mesh.nodes, r.mesh.corners) > 0).all()
        assert len(r.mesh.quads) > len(r1.mesh.quads)
    assert not caplog.records


def test_edge_refinement_drops_the_pairs_it_splits(circle):
    m = circle.mesh
    e = m.quads[10]
    shared = sorted(set(m.corners[e[0]].tolist()) & set(m.corners[e[1]].tolist()))
    r = refine_edges(m, [shared])  # the diagonal of one quad: both triangles bisected
    assert len(r.mesh.quads) == len(m.quads) - 1
    assert verify(r.mesh).hanging_nodes == 0


@pytest.mark.parametrize("case", ["circle", "naca"])
def test_adaptive_cycles_then_uniform_then_curved(case, request, caplog):
    """Marks scattered over the mesh, refined with their history cycle after cycle (adaptation's way), then one
    uniform level and curving: every new wall node on the curve, no sliver, every curved element certified."""
    from airfoilmesh import curve

    lm = request.getfixturevalue(case)
    mesh, curve_w = lm.mesh, lm.curves["Wall"]
    rng = np.random.default_rng(1)
    r = None
    with caplog.at_level(logging.WARNING):
        for _ in range(2):
            r = refine_marked(mesh, rng.random(mesh.n_elements) < 0.01, curves=lm.curves, history=r)
            mesh = r.mesh
            assert r.off_curve_nodes == 0 and wall_distance(mesh, curve_w) <= 1e-12
            assert triangle_angles(mesh.nodes, mesh.corners).max() < 125.0
            assert verify(mesh).hanging_nodes == 0
        u = refine_uniform(mesh, curves=lm.curves)
    assert u.off_curve_nodes == 0 and not caplog.records
    assert (element_areas(u.mesh.nodes, u.mesh.corners) > 0).all()
    c = curve(u.mesh, 3, curves=lm.curves)
    assert c.bounds.certified.all() and c.fixed == 0
