"""Curved edges in figures: drawn as polylines on the element's map (>= 8 points), in the one compound path,
the boundary groups over them likewise, and the picture follows the true curve where the chord does not."""

from __future__ import annotations

from math import pi

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.path import Path as MplPath

from airfoilmesh import highorder as ho
from airfoilmesh.cli import main
from airfoilmesh.curving import curve
from airfoilmesh.formats.gri import write_gri
from airfoilmesh.study import edges, plot
from airfoilmesh.topology import match_faces, mesh_edges
from conftest import circle_annulus


@pytest.fixture(scope="module")
def meshes():
    mesh, circle = circle_annulus()
    curves = {"Wall": circle}
    return mesh, curve(mesh, 3, curves=curves).mesh, curves


def new_axes():
    fig = Figure(figsize=(6, 6), dpi=100)
    FigureCanvasAgg(fig)
    return fig.add_axes((0, 0, 1, 1))


def collection(ax, label=None):
    if label is None:
        (c,) = [c for c in ax.collections if c.get_gid() == "mesh-edges"]
    else:
        (c,) = [c for c in ax.collections if c.get_label() == label]
    return c


def test_curved_edges_are_the_wall_edges_on_the_elements_map(meshes):
    _, q3, _ = meshes
    ids, points = plot.curved_edges(q3)
    topo = mesh_edges(q3)
    wall = np.sort(match_faces(topo, q3.boundaries["Wall"], q3.n_nodes))
    assert np.array_equal(ids, wall)  # only the wall edges are bent (the others' nodes are on their chords)
    assert points.shape == (12, plot.CURVED_EDGE_POINTS, 2) and plot.CURVED_EDGE_POINTS >= 8
    # the points are the element's map on its face (highorder.map_points at the face's reference points)
    h = topo.first[ids]
    elem, face = h // 3, (h % 3 + 2) % 3
    s = np.linspace(0, 1, plot.CURVED_EDGE_POINTS)
    corner = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    X = q3.nodes[q3.element_groups[0][elem]]
    for k in range(3):
        rows = np.flatnonzero(face == k)
        a, b = corner[(k + 1) % 3], corner[(k + 2) % 3]
        ref = a + s[:, None] * (b - a)
        np.testing.assert_allclose(points[rows], ho.map_points(X[rows], ref), atol=1e-14)
    # so their ends are the edge's nodes and they run close to the circle (cubic interpolation of 30 degrees)
    r = np.hypot(points[..., 0], points[..., 1])
    assert np.abs(r - 1).max() < 2e-4 and np.abs(r[:, [0, -1]] - 1).max() < 1e-14


def test_one_compound_path_of_segments_then_polylines(meshes):
    _, q3, _ = meshes
    ax = plot.draw_mesh(new_axes(), q3)
    lc = collection(ax)
    n_edges, n_curved = mesh_edges(q3).n_edges, 12
    P = plot.CURVED_EDGE_POINTS
    paths = lc.get_paths()
    assert len(paths) == 2  # one for the segments, one for the polylines: no path per edge
    assert len(paths[0].vertices) == 2 * (n_edges - n_curved) and len(paths[1].vertices) == P * n_curved
    code = np.r_[MplPath.MOVETO, [MplPath.LINETO] * (P - 1)]
    np.testing.assert_array_equal(paths[1].codes, np.tile(code, n_curved))
    segments = lc.get_segments()
    assert len(segments) == n_edges  # each edge once
    assert sorted({len(s) for s in segments}) == [2, P]
    wall = collection(ax, "Wall").get_segments()
    assert len(wall) == 12 and all(len(s) == P for s in wall)  # the group drawn on its curved faces
    assert all(len(s) == 2 for s in collection(ax, "Farfield").get_segments())


def test_large_path_chunks_hold_whole_polylines(meshes, monkeypatch):
    _, q3, _ = meshes
    monkeypatch.setattr(edges, "PATH_CHUNK", 9)  # 18 vertices a path: 9 segments, or two 9-point polylines
    paths = collection(plot.draw_mesh(new_axes(), q3)).get_paths()
    P, n_edges = plot.CURVED_EDGE_POINTS, mesh_edges(q3).n_edges
    assert all(len(p.vertices) <= 18 for p in paths)
    curved = paths[-6:]  # the 12 polylines, two a path, after the segments
    assert [len(p.vertices) for p in curved] == [2 * P] * 6
    code = np.r_[MplPath.MOVETO, [MplPath.LINETO] * (P - 1)]
    assert all(np.array_equal(p.codes, np.tile(code, 2)) for p in curved)
    assert sum(len(p.vertices) for p in paths[:-6]) == 2 * (n_edges - 12)


def test_straight_mesh_draws_no_polyline(meshes):
    mesh, _, _ = meshes
    ids, points = plot.curved_edges(mesh)
    assert ids.size == 0 and points.shape == (0, plot.CURVED_EDGE_POINTS, 2)
    lc = collection(plot.draw_mesh(new_axes(), mesh))
    assert len(lc.get_paths()) == 1 and all(len(s) == 2 for s in lc.get_segments())


def test_window_keeps_the_curved_edges_whose_points_meet_it(meshes):
    _, q3, _ = meshes
    # a thin window just outside the chord of the wall edge round angle 15 degrees, inside its bulge
    mid = np.array([np.cos(pi / 12), np.sin(pi / 12)])
    chord_mid = np.cos(pi / 12) * mid
    c = 0.5 * (mid + chord_mid)
    w = (c[0] - 1e-3, c[0] + 1e-3, c[1] - 1e-3, c[1] + 1e-3)
    drawn = collection(plot.draw_mesh(new_axes(), q3, window=w)).get_segments()
    assert any(len(s) == plot.CURVED_EDGE_POINTS for s in drawn)


def _dark_at(fig, ax, xy) -> bool:
    fig.canvas.draw()
    img = np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(int)
    px, py = ax.transData.transform(xy)
    row, col = int(round(img.shape[0] - py)), int(round(px))
    return bool((img[row - 1:row + 2, col - 1:col + 2].sum(axis=2) < 600).any())


def test_the_picture_follows_the_circle_not_the_chord(meshes):
    mesh, q3, _ = meshes
    a = pi / 12  # between wall nodes 0 (0 deg) and 1 (30 deg)
    on_circle, on_chord = (np.cos(a), np.sin(a)), (np.cos(a) ** 2, np.cos(a) * np.sin(a))
    window = (0.9, 1.02, 0.2, 0.32)
    images = {}
    for name, m in (("straight", mesh), ("q3", q3)):
        fig = plot.mesh_figure(m, None, window=window, groups=False, linewidth=1.0)
        (ax,) = fig.axes
        images[name] = (_dark_at(fig, ax, on_circle), _dark_at(fig, ax, on_chord))
    assert images["q3"] == (True, False)
    assert images["straight"] == (False, True)


def test_plot_command_on_a_curved_preset(tmp_path):
    from airfoilmesh.generate import generate_preset

    g = generate_preset(elements=800)
    r = curve(g.mesh, 3, curves=g.curves)
    write_gri(r.mesh, tmp_path / "q3.gri")
    out = tmp_path / "q3.png"
    assert main(["plot", str(tmp_path / "q3.gri"), "-o", str(out), "--window", "-0.25", "-0.1", "-0.15",
                 "-0.05"]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    fig = plot.mesh_figure(r.mesh, None, window=(-0.25, -0.1, -0.15, -0.05))
    segments = collection(fig.axes[0]).get_segments()
    assert any(len(s) == plot.CURVED_EDGE_POINTS for s in segments)


def test_quality_figure_of_a_curved_mesh_has_the_scaled_jacobian_panel(meshes):
    from airfoilmesh import quality

    straight, curved, _ = meshes
    assert len(plot.quality_figure(quality(straight), None).axes) == 3
    report = quality(curved)
    fig = plot.quality_figure(report, None)
    assert len(fig.axes) == 4
    ax = fig.axes[3]
    (hist,) = ax.patches  # one StepPatch: its counts and bin edges
    counts, bins, _ = hist.get_data()
    assert counts.sum() == report.scaled_jacobian.size == 12  # every curved element in a bar
    assert bins[0] <= report.scaled_jacobian.min() and bins[-1] >= report.scaled_jacobian.max()
    assert ax.get_title() == f"scaled Jacobian: min {report.min_scaled_jacobian:.3g}"
