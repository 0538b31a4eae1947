"""Relaxation smoothing (eq. 4), the inversion guard, sliding along curves, and the smooth command."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_mesh

from airfoilmesh import InputError, Mesh, read_gri, verify, write_gri
from airfoilmesh.cli import main
from airfoilmesh.geometry import CircleCurve
from airfoilmesh.formats.sidecar import read_sidecar, sidecar_path, write_sidecar
from airfoilmesh.refine.smooth import guarded_move, neighbour_mean, smooth
from airfoilmesh.topology import element_areas, mesh_edges


def _reference_mean(mesh: Mesh, nodes: np.ndarray) -> np.ndarray:
    """Mean of the edge neighbours, from the unique edges (the slow, obvious way)."""
    e = mesh_edges(mesh).edges
    acc = np.zeros((mesh.n_nodes, 2))
    cnt = np.zeros(mesh.n_nodes)
    np.add.at(acc, e[:, 0], mesh.nodes[e[:, 1]])
    np.add.at(acc, e[:, 1], mesh.nodes[e[:, 0]])
    np.add.at(cnt, e.ravel(), 1)
    return acc[nodes] / cnt[nodes, None]


def _interior(mesh: Mesh) -> np.ndarray:
    return np.setdiff1d(np.arange(mesh.n_nodes), np.unique(np.concatenate(list(mesh.boundaries.values()))))


def l_shape_mesh() -> Mesh:
    """A fan around node 0 inside an L-shaped hexagon: the mean of its neighbours lies in the notch, outside."""
    ring = np.array([[0, 0], [4, 0], [4, 1], [1, 1], [1, 4], [0, 4]], dtype=float)
    p = np.vstack([[0.5, 0.5], ring])
    tri = np.array([[0, 1 + i, 1 + (i + 1) % 6] for i in range(6)])
    faces = np.array([[1 + i, 1 + (i + 1) % 6] for i in range(6)])
    return Mesh(p, tri, {"Wall": faces})


def test_neighbour_mean_matches_the_edge_definition():
    m = random_mesh(150, seed=4)
    inner = _interior(m)
    np.testing.assert_allclose(neighbour_mean(m.nodes, m.corners, inner), _reference_mean(m, inner), rtol=0,
                               atol=1e-14)
    # only the elements around the wanted nodes are needed
    sub = m.corners[np.isin(m.corners, inner[:10]).any(axis=1)]
    np.testing.assert_allclose(neighbour_mean(m.nodes, sub, inner[:10]), _reference_mean(m, inner[:10]),
                               atol=1e-14)


def test_smooth_is_eq4_on_interior_nodes_and_keeps_the_boundary():
    from test_refine import lattice_mesh

    m = lattice_mesh(10, jitter=0.3)
    w = 0.3
    r = smooth(m, w)
    inner = _interior(m)
    expected = (1 - w) * m.nodes[inner] + w * _reference_mean(m, inner)
    assert r.guarded_nodes == 0
    np.testing.assert_allclose(r.mesh.nodes[inner], expected, atol=1e-15)
    boundary = np.setdiff1d(np.arange(m.n_nodes), inner)
    np.testing.assert_array_equal(r.mesh.nodes[boundary], m.nodes[boundary])
    np.testing.assert_array_equal(r.mesh.corners, m.corners)
    assert set(r.moved) == set(inner)
    assert verify(r.mesh).ok


def test_omega_zero_and_zero_iterations_move_nothing():
    m = random_mesh(100, seed=1)
    for r in (smooth(m, 0.0, iterations=3), smooth(m, 0.5, iterations=0)):
        np.testing.assert_array_equal(r.mesh.nodes, m.nodes)
        assert r.guarded_nodes == 0


def test_iterations_are_jacobi_sweeps():
    m = random_mesh(120, seed=2)
    twice = smooth(smooth(m, 0.2).mesh, 0.2).mesh
    np.testing.assert_allclose(smooth(m, 0.2, iterations=2).mesh.nodes, twice.nodes, atol=1e-15)


def test_subset_of_nodes():
    m = random_mesh(120, seed=3)
    inner = _interior(m)
    pick = np.concatenate([inner[:5], np.unique(m.boundaries["Bottom"])[:2]])  # boundary ones are ignored
    r = smooth(m, 0.5, nodes=pick)
    changed = np.flatnonzero((r.mesh.nodes != m.nodes).any(axis=1))
    assert set(changed) <= set(inner[:5]) and changed.size > 0
    with pytest.raises(InputError, match="outside"):
        smooth(m, 0.5, nodes=[m.n_nodes])
    with pytest.raises(InputError, match="omega"):
        smooth(m, -0.1)


def test_guard_stops_smoothing_from_inverting():
    m = l_shape_mesh()
    target = _reference_mean(m, np.array([0]))
    naive = np.array(m.nodes)
    naive[0] = target[0]
    assert element_areas(naive, m.corners).min() < 0  # the plain eq. 4 step with omega = 1 inverts
    r = smooth(m, 1.0)
    assert r.guarded_nodes == 1
    assert verify(r.mesh).ok and element_areas(r.mesh.nodes, m.corners).min() > 0
    moved = r.mesh.nodes[0] - m.nodes[0]
    step = target[0] - m.nodes[0]
    frac = np.dot(moved, step) / np.dot(step, step)
    assert 0 < frac < 1 and np.log2(1 / frac) == pytest.approx(round(np.log2(1 / frac)))  # halved


def test_guarded_move_halves_only_the_offenders():
    m = l_shape_mesh()
    x = m.nodes
    g = guarded_move(x, m.corners, np.array([0]), np.array([[1.7, 1.7]]))
    assert g.n_reduced == 1 and g.fraction[0] in (0.5, 0.25, 0.125)
    assert element_areas(g.nodes, m.corners).min() > 0
    ok = guarded_move(x, m.corners, np.array([0]), np.array([[0.6, 0.4]]))
    assert ok.n_reduced == 0 and ok.fraction[0] == 1.0
    np.testing.assert_array_equal(ok.nodes[0], [0.6, 0.4])
    none = guarded_move(x, m.corners, np.zeros(0, dtype=np.int64), np.zeros((0, 2)))
    np.testing.assert_array_equal(none.nodes, x)


def test_boundary_nodes_slide_along_their_curve():
    from test_refine import ANNULUS_CURVES, annulus_mesh

    m = annulus_mesh()
    # push the inner-circle nodes along the circle, unevenly
    nodes = np.array(m.nodes)
    inner = np.unique(m.boundaries["Inner"])
    a = np.arctan2(nodes[inner, 1], nodes[inner, 0]) + 0.08 * np.sin(3 * np.arctan2(nodes[inner, 1], nodes[inner, 0]))
    nodes[inner] = 0.5 * np.stack([np.cos(a), np.sin(a)], axis=1)
    m = m.replace(nodes=nodes)
    assert verify(m).ok
    fixed = smooth(m, 0.5)
    np.testing.assert_array_equal(fixed.mesh.nodes[inner], m.nodes[inner])  # no curves: boundary stays
    slid = smooth(m, 0.5, iterations=3, curves=ANNULUS_CURVES)
    assert verify(slid.mesh).ok
    r = np.hypot(*slid.mesh.nodes[inner].T)
    assert np.abs(r - 0.5).max() < 1e-12  # still on the circle
    assert np.abs(slid.mesh.nodes[inner] - m.nodes[inner]).max() > 1e-3  # and moved along it
    with pytest.raises(InputError, match="not boundary groups"):
        smooth(m, 0.5, curves={"Nope": CircleCurve((0, 0), 1)})


def test_cli_smooth(tmp_path, capsys):
    from test_refine import ANNULUS_CURVES, annulus_mesh

    m = annulus_mesh()
    gri = tmp_path / "ring.gri"
    write_gri(m, gri)
    write_sidecar(gri, ANNULUS_CURVES)
    out = tmp_path / "smooth.gri"
    assert main(["smooth", str(gri), "-o", str(out), "--omega", "0.2", "--iterations", "2"]) == 0
    s = read_gri(out)
    assert verify(s).ok and s.n_elements == m.n_elements
    assert set(read_sidecar(sidecar_path(out))) == {"Inner", "Outer"}  # the geometry travels with the mesh
    assert "smoothed" in capsys.readouterr().out
    out2 = tmp_path / "slide.gri"
    assert main(["smooth", str(gri), "-o", str(out2), "--omega", "0.2", "--slide"]) == 0
    assert verify(read_gri(out2)).ok
    bare = tmp_path / "bare.gri"
    write_gri(m, bare)
    bad = tmp_path / "bad.gri"
    assert main(["smooth", str(bare), "-o", str(bad), "--omega", "0.2", "--slide"]) == 2
    assert main(["smooth", str(gri), "-o", str(bad), "--omega", "1.5"]) == 2
    assert not bad.exists()
    assert capsys.readouterr().err.count("error:") == 2
