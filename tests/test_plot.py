"""Figures: what they draw (unique edges, the window, the groups in view, texts that neither collide nor
leave the figure), valid images of it, and the ``plot`` command."""

from __future__ import annotations

import re
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.image import imread
from matplotlib.path import Path as MplPath

from airfoilmesh import InputError, Mesh
from airfoilmesh.cli import main
from airfoilmesh.formats.gri import write_gri
from airfoilmesh.study import canvas, draw, edges, plot
from airfoilmesh.study.layout import fitted_ticks
from airfoilmesh.topology import mesh_edges
from conftest import random_mesh

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def check_png(path, width=None):
    """A real PNG of sensible size that is not blank; returns its (height, width)."""
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE
    img = imread(path)
    assert img.ndim == 3 and img.shape[2] in (3, 4)
    h, w = img.shape[:2]
    assert 200 <= h <= 4000 and 300 <= w <= 4000, img.shape
    if width is not None:
        assert w == width
    colours = np.unique(img[::3, ::3].reshape(-1, img.shape[2]), axis=0)
    assert len(colours) > 2, "the image is blank"
    return h, w


def new_axes():
    fig = Figure()
    FigureCanvasAgg(fig)
    return fig.add_subplot()


def edge_collection(ax):
    (lc,) = [c for c in ax.collections if c.get_gid() == "mesh-edges"]
    return lc


def drawn_edges(ax):
    """(length, width) in pixels of every edge the mesh's edge collection draws within the axes, read from its
    paths as drawn (each subpath an edge: a segment or a curved edge's polyline) and their line widths."""
    fig = ax.figure
    fig.canvas.draw()  # the axes' box and transform as drawn (equal aspect applied)
    lc = edge_collection(ax)
    paths = lc.get_paths()
    widths = np.resize(np.asarray(lc.get_linewidths(), dtype=float), len(paths)) * fig.dpi / 72.0
    box = ax.bbox
    lengths, drawn = [], []
    for path, width in zip(paths, widths):
        v = ax.transData.transform(path.vertices)
        starts = np.flatnonzero(path.codes == MplPath.MOVETO)
        step = np.hypot(*np.diff(v, axis=0).T)
        step[starts[1:] - 1] = 0.0  # no length from one edge's end to the next one's start
        length = np.add.reduceat(np.append(step, 0.0), starts)
        ends = np.append(starts[1:], len(v)) - 1
        mid = 0.5 * (v[starts] + v[ends])
        inside = (mid[:, 0] >= box.x0) & (mid[:, 0] <= box.x1) & (mid[:, 1] >= box.y0) & (mid[:, 1] <= box.y1)
        lengths.append(length[inside])
        drawn.append(np.full(inside.sum(), width))
    return np.concatenate(lengths), np.concatenate(drawn)


def readability(ax) -> float:
    """The median over the edges in view of their length on screen over their width (both in pixels)."""
    lengths, widths = drawn_edges(ax)
    return float(np.median(lengths / widths))


def group_collections(ax):
    """name -> the collection drawing that boundary group (labelled by its name; the mesh's edges, the coloured
    elements and unlabelled collections are not groups)."""
    return {c.get_label(): c for c in ax.collections
            if c.get_label() and not c.get_label().startswith("_") and c.get_gid() not in ("mesh-edges",
                                                                                      "element-values")}


def group_colours(fig):
    """name -> colour (hex) of every boundary group drawn in the figure, and of every element's sampled outline
    (lines labelled "NAME: sampled boundary, ...")."""
    from matplotlib.colors import to_hex

    colours = {}
    for ax in fig.axes:
        for name, c in group_collections(ax).items():
            colours.setdefault(name, set()).add(to_hex(c.get_edgecolor()[0]))
        for line in ax.lines:
            m = re.match(r"^([\w -]+): sampled boundary", line.get_label())
            if m:
                colours.setdefault(m.group(1), set()).add(to_hex(line.get_color()))
    assert all(len(c) == 1 for c in colours.values()), colours  # one colour per group within a figure
    return {name: next(iter(c)) for name, c in colours.items()}


def group_extents(ax):
    """name -> how far (pixels) each boundary group drawn on ``ax`` spans within the axes, in x or y: its pieces
    sampled at 33 points each, those inside the axes' box kept."""
    fig = ax.figure
    fig.canvas.draw()
    box = ax.bbox
    extents = {}
    for name, c in group_collections(ax).items():
        pieces = [np.asarray(seg) for seg in c.get_segments()]
        t = np.linspace(0.0, 1.0, 33)[:, None]
        pts = [ax.transData.transform(a + t * (b - a)) for p in pieces for a, b in zip(p[:-1], p[1:])]
        pts = np.concatenate(pts) if pts else np.zeros((0, 2))
        pts = pts[(pts[:, 0] >= box.x0) & (pts[:, 0] <= box.x1) & (pts[:, 1] >= box.y0) & (pts[:, 1] <= box.y1)]
        extents[name] = float(np.ptp(pts, axis=0).max()) if len(pts) else 0.0
    return extents


def seg_key(seg):
    a, b = (tuple(np.round(p, 12)) for p in np.asarray(seg))
    return (a, b) if a <= b else (b, a)


def grid_mesh(n: int = 8, shift=(0.0, 0.0)) -> Mesh:
    """The unit square (moved by ``shift``) in n x n squares cut in two; groups Bottom, Right, Top, Left."""
    i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
    nodes = np.stack([i.ravel(), j.ravel()], axis=1) / n + np.asarray(shift)
    k = lambda a, b: a * (n + 1) + b  # noqa: E731
    a, b = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    a, b = a.ravel(), b.ravel()
    tri = np.concatenate([np.stack([k(a, b), k(a + 1, b), k(a + 1, b + 1)], 1),
                          np.stack([k(a, b), k(a + 1, b + 1), k(a, b + 1)], 1)])
    s = np.arange(n)
    sides = {"Bottom": np.stack([k(s, 0), k(s + 1, 0)], 1), "Right": np.stack([k(n, s), k(n, s + 1)], 1),
             "Top": np.stack([k(s + 1, n), k(s, n)], 1), "Left": np.stack([k(0, s + 1), k(0, s)], 1)}
    return Mesh(nodes, tri, sides)


def text_boxes(fig):
    """(name, window extent) of every text drawn: titles, axis and tick labels, offset texts, and each legend."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    boxes = [(f"suptitle {t.get_text()!r}", t.get_window_extent(renderer)) for t in fig.texts if t.get_text()]
    for k, ax in enumerate(fig.axes):
        if not ax.get_visible():
            continue
        texts = [ax.title, ax.xaxis.label, ax.yaxis.label, ax.xaxis.get_offset_text(), ax.yaxis.get_offset_text()]
        for axis in (ax.xaxis, ax.yaxis):
            lo, hi = sorted(axis.get_view_interval())
            texts += [t.label1 for t in axis.get_major_ticks() if lo <= t.get_loc() <= hi]
        ticks = fitted_ticks(ax)
        texts += ticks.texts if ticks is not None else []  # the tick labels drawn without Tick objects
        boxes += [(f"axes {k} {t.get_text()!r}", t.get_window_extent(renderer)) for t in texts
                  if t.get_visible() and t.get_text()]
    legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    boxes += [(f"legend {i}", leg.get_window_extent(renderer)) for i, leg in enumerate(legends)]
    return boxes


def assert_laid_out(fig):
    """No two texts (or legends) overlap, none leaves the figure, and the figure legends cover no panel."""
    boxes = text_boxes(fig)
    assert len(boxes) > 5
    whole = fig.bbox
    for name, b in boxes:
        assert b.x0 >= whole.x0 - 1 and b.x1 <= whole.x1 + 1 and b.y0 >= whole.y0 - 1 and b.y1 <= whole.y1 + 1, \
            (name, b.bounds, whole.bounds)
    for i, (name_a, a) in enumerate(boxes):
        for name_b, b in boxes[i + 1:]:
            assert not a.overlaps(b), (name_a, a.bounds, name_b, b.bounds)
    panels = [ax.bbox for ax in fig.axes if ax.get_visible()]
    for leg in fig.legends:
        box = leg.get_window_extent(fig.canvas.get_renderer())
        assert not any(box.overlaps(p) for p in panels)


def legend_texts(legend):
    return [t.get_text() for t in legend.get_texts()]


@pytest.fixture(scope="module")
def mesh():
    return random_mesh(300, seed=4)


@pytest.fixture(scope="module")
def fine():
    return random_mesh(4000, seed=5, shuffle=False)


# --------------------------------------------------------------------------------------------- drawing
def _crosses(p, q, window):
    """Whether the segment pq meets the closed rectangle (Liang-Barsky clipping)."""
    x0, x1, y0, y1 = window
    t0, t1 = 0.0, 1.0
    d = q - p
    for pk, qk in ((-d[0], p[0] - x0), (d[0], x1 - p[0]), (-d[1], p[1] - y0), (d[1], y1 - p[1])):
        if pk == 0:
            if qk < 0:
                return False
        else:
            t = qk / pk
            if pk < 0:
                t0 = max(t0, t)
            else:
                t1 = min(t1, t)
    return t0 <= t1


def test_window_keeps_the_right_edges(mesh):
    window = (0.3, 0.55, 0.2, 0.6)
    ax = plot.draw_mesh(new_axes(), mesh, window=window)
    drawn = {seg_key(s) for s in edge_collection(ax).get_segments()}
    x0, x1, y0, y1 = window
    inside = lambda p: x0 <= p[0] <= x1 and y0 <= p[1] <= y1  # noqa: E731
    bbox, meets = set(), set()
    for a, b in mesh_edges(mesh).edges:  # the direct count, one edge at a time
        p, q = mesh.nodes[a], mesh.nodes[b]
        key = seg_key([p, q])
        if min(p[0], q[0]) <= x1 and max(p[0], q[0]) >= x0 and min(p[1], q[1]) <= y1 and max(p[1], q[1]) >= y0:
            bbox.add(key)
        if inside(p) or inside(q) or inside(0.5 * (p + q)) or _crosses(p, q, window):
            meets.add(key)
    assert len(drawn) == len(edge_collection(ax).get_segments())  # each edge once
    assert drawn == bbox
    assert meets <= drawn and len(meets) > 50
    assert len(drawn) < 0.5 * mesh_edges(mesh).n_edges
    np.testing.assert_array_equal(np.sort(plot.visible_edges(mesh, window)),
                                  np.flatnonzero([seg_key(mesh.nodes[e]) in bbox for e in mesh_edges(mesh).edges]))
    assert ax.get_xlim() == (x0, x1) and ax.get_ylim() == (y0, y1)
    assert ax.get_aspect() == 1.0 and ax.get_xlabel() == "x/c" and ax.get_ylabel() == "y/c"


def test_whole_mesh_draws_every_edge_once_with_groups(mesh):
    ax = plot.draw_mesh(new_axes(), mesh)
    segments = edge_collection(ax).get_segments()
    assert len(segments) == mesh_edges(mesh).n_edges
    drawn = {seg_key(s) for s in segments}
    assert len(drawn) == len(segments)  # unique: no edge twice (a triangle outline draws each interior edge twice)
    assert drawn == {seg_key(mesh.nodes[e]) for e in mesh_edges(mesh).edges}
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert legend == list(mesh.boundaries)
    group_colls = [c for c in ax.collections if c.get_label() in mesh.boundaries]
    assert [len(c.get_segments()) for c in group_colls] == [len(f) for f in mesh.boundaries.values()]
    colours = {tuple(c.get_colors()[0]) for c in group_colls}
    assert len(colours) == len(group_colls)  # distinct
    assert tuple(edge_collection(ax).get_colors()[0]) not in colours


def test_group_selection_and_linewidth(mesh, fine):
    ax = plot.draw_mesh(new_axes(), mesh, groups=False)
    assert len(ax.collections) == 1 and ax.get_legend() is None
    ax = plot.draw_mesh(new_axes(), mesh, groups=["Top"], linewidth=0.3)
    assert [c.get_label() for c in ax.collections[1:]] == ["Top"]
    assert list(edge_collection(ax).get_linewidths()) == pytest.approx([0.3])
    with pytest.raises(InputError, match="Nowhere"):
        plot.draw_mesh(new_axes(), mesh, groups=["Nowhere"])


def test_edge_widths_follow_the_edges_length_on_screen(mesh, fine):
    """Each edge is drawn EDGE_RATIO times thinner than it is long on screen (at most 0.8 pt): a dense mesh
    is an even grey, not a black blob, and a close-up of it draws its edges wider."""
    for m, window in [(mesh, None), (fine, None), (fine, (0.4, 0.5, 0.4, 0.5))]:
        ax = plot.draw_mesh(new_axes(), m, window=window)
        lengths, widths = drawn_edges(ax)
        thin = widths < draw.MAX_EDGE_WIDTH * ax.figure.dpi / 72 * 0.999
        assert np.all(lengths[thin] / widths[thin] >= draw.EDGE_RATIO * 0.999), window
        assert np.all(widths <= draw.MAX_EDGE_WIDTH * ax.figure.dpi / 72 + 1e-9)
        assert readability(ax) >= draw.EDGE_RATIO
    whole = np.median(drawn_edges(plot.draw_mesh(new_axes(), fine))[1])
    zoom = np.median(drawn_edges(plot.draw_mesh(new_axes(), fine, window=(0.4, 0.5, 0.4, 0.5)))[1])
    coarse = np.median(drawn_edges(plot.draw_mesh(new_axes(), mesh))[1])
    assert whole < coarse and zoom > whole
    assert len(edge_collection(plot.draw_mesh(new_axes(), fine)).get_paths()) <= 30


def test_edges_are_one_compound_path(mesh, monkeypatch):
    lc = edge_collection(plot.draw_mesh(new_axes(), mesh, linewidth=0.5))
    (path,) = lc.get_paths()  # one path object for all the edges, not one per edge
    n = mesh_edges(mesh).n_edges
    assert len(path.vertices) == 2 * n
    np.testing.assert_array_equal(path.codes, np.tile([MplPath.MOVETO, MplPath.LINETO], n))
    np.testing.assert_array_equal(path.vertices.reshape(-1, 2, 2), np.asarray(lc.get_segments()))
    monkeypatch.setattr(edges, "PATH_CHUNK", 100)  # large meshes: a few paths, each small enough for Agg
    lc = edge_collection(plot.draw_mesh(new_axes(), mesh, linewidth=0.5))
    assert [len(p.vertices) for p in lc.get_paths()] == [200] * (n // 100) + [2 * (n % 100)]
    assert {seg_key(s) for s in lc.get_segments()} == {seg_key(mesh.nodes[e]) for e in mesh_edges(mesh).edges}
    monkeypatch.undo()
    lc = edge_collection(plot.draw_mesh(new_axes(), mesh))  # each edge its own width: one path per width
    widths = list(lc.get_linewidths())
    assert len(lc.get_paths()) == len(widths) == len(set(widths)) > 1 and widths == sorted(widths, reverse=True)
    drawn = [seg_key(s) for p in lc.get_paths() for s in p.vertices.reshape(-1, 2, 2)]
    assert sorted(drawn) == sorted(seg_key(s) for s in lc.get_segments())
    assert set(drawn) == {seg_key(mesh.nodes[e]) for e in mesh_edges(mesh).edges} and len(drawn) == n


def test_compound_path_draws_the_pixels_of_separate_segments(mesh):
    """Where edges do not overlap inside a pixel (a coarse mesh, a fine image), the compound path gives
    the picture a LineCollection of one path per edge gives."""
    def render(kind):
        fig = Figure(figsize=(6, 6), dpi=150)
        FigureCanvasAgg(fig)
        ax = fig.add_axes((0, 0, 1, 1))
        segments = mesh.nodes[mesh_edges(mesh).edges]
        cls = LineCollection if kind == "separate" else edges.EdgeCollection
        ax.add_collection(cls(segments, linewidths=0.8, colors="k"))
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1)
        fig.canvas.draw()
        return np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(int)

    a, b = render("separate"), render("compound")
    assert (a < 128).mean() > 0.02  # lines were drawn
    assert (np.abs(a - b).max(axis=2) > 64).mean() < 0.002


def test_high_order_mesh_draws_its_corner_edges(mesh):
    topo = mesh_edges(mesh)
    n = mesh.n_nodes
    mids = 0.5 * (mesh.nodes[topo.edges[:, 0]] + mesh.nodes[topo.edges[:, 1]])
    c, f = mesh.corners, topo.elem_edges + n  # f[:, i] is the edge opposite corner i
    # TriLagrange q = 2 node order: corners 0, 2, 5; edge nodes 1 (0-1), 3 (0-2), 4 (1-2)
    q2 = np.stack([c[:, 0], f[:, 2], c[:, 1], f[:, 1], f[:, 0], c[:, 2]], axis=1)
    m2 = Mesh(np.vstack([mesh.nodes, mids]), q2, dict(mesh.boundaries))
    ax = plot.draw_mesh(new_axes(), m2)
    assert len(edge_collection(ax).get_segments()) == topo.n_edges


def test_legend_lists_only_the_groups_in_view():
    square = grid_mesh(8)
    ax = plot.draw_mesh(new_axes(), square, window=(0.3, 0.6, -0.1, 0.2))  # across the bottom side only
    assert legend_texts(ax.get_legend()) == ["Bottom"]
    assert [c.get_label() for c in ax.collections if c.get_gid() != "mesh-edges"] == ["Bottom"]
    ax = plot.draw_mesh(new_axes(), square, window=(0.3, 0.6, 0.3, 0.6))  # inside: no group in view
    assert ax.get_legend() is None and len(ax.collections) == 1
    ax = plot.draw_mesh(new_axes(), square, window=(0.9, 1.2, 0.9, 1.2))  # the top right corner
    assert legend_texts(ax.get_legend()) == ["Right", "Top"]
    # a face whose bounding box overlaps the window without the face meeting it is not "in view"
    diagonal = Mesh([[0, 0], [1, 0], [0, 1]], [[0, 1, 2]], {"Hyp": [[1, 2]], "Legs": [[2, 0], [0, 1]]})
    assert plot.groups_in_view(diagonal, (0.7, 1.0, 0.7, 1.0)) == []
    assert plot.groups_in_view(diagonal, (0.4, 1.0, 0.4, 1.0)) == ["Hyp"]
    assert plot.groups_in_view(square) == ["Bottom", "Right", "Top", "Left"]

    fig = plot.compare_figure([square, grid_mesh(16)], ["a", "b"], None, window=(0.3, 0.6, -0.1, 0.2))
    (legend,) = fig.legends
    assert legend_texts(legend) == ["Bottom"]
    fig = plot.grid_figure([square, square], ["a", "b"], None, window=[(0.9, 1.2, 0.4, 0.6), (0.4, 0.6, 0.3, 0.6)])
    assert legend_texts(fig.legends[0]) == ["Right"]
    fig = plot.grid_figure([square], ["a"], None, window=(0.3, 0.6, 0.3, 0.6))
    assert fig.legends == []
    fig = plot.mesh_figure(square, None, window=(0.9, 1.2, -0.2, 0.1))
    assert legend_texts(fig.axes[0].get_legend()) == ["Bottom", "Right"]


@given(st.lists(st.integers(-64, 96), min_size=4, max_size=4))
@settings(max_examples=300, deadline=None)
def test_faces_meeting_a_window_are_those_clipping_finds(k):
    # Ends on a grid of odd multiples of 1/64 (exact in binary), so both tests see the same arithmetic.
    window = (0.0, 1.0, 0.25, 0.75)
    xy = [(2 * v + 1) / 64 for v in k]
    nodes = np.array([[xy[0], xy[1]], [xy[2], xy[3]], [0.5, 0.5]])
    faces = np.array([[0, 1]])
    expected = _crosses(nodes[0], nodes[1], window)
    assert (len(edges.segments_meeting(nodes, faces, window)) == 1) == expected


def test_bad_windows():
    for bad, match in [((1, 0, 0, 1), "x0"), ((0, 1, 2, 2), "y0"), ((0, 1, 0), "four"),
                       ((0, np.nan, 0, 1), "finite"), ("abcd", "four")]:
        with pytest.raises(InputError, match=match):
            plot.check_window(bad)
    assert plot.check_window([0, 1, -1, 1]) == (0.0, 1.0, -1.0, 1.0)


def test_draw_points_and_airfoil_sampling():
    from airfoilmesh.geometry import three_element

    ax = plot.draw_points(new_axes(), [[0, 0], [1, 1], [2, 0]], color="r", label="p")
    assert len(ax.lines) == 1 and len(ax.lines[0].get_xdata()) == 3
    with pytest.raises(InputError):
        plot.draw_points(new_axes(), [1, 2, 3])
    with pytest.raises(AttributeError):  # matplotlib rejects misspelt options
        plot.draw_points(new_axes(), [[0, 0]], colour="r")
    elements = three_element(n=61)
    sampled = [e.curve.sample(0.05) for e in elements]
    ax = plot.draw_airfoil_sampling(new_axes(), elements, sampled)
    assert len(ax.lines) == 4  # a polygon per element and the full-resolution points
    ring = ax.lines[0].get_xydata()
    np.testing.assert_array_equal(ring[0], ring[-1])  # closed
    assert len(ring) == len(sampled[0]) + 1
    by_name = plot.draw_airfoil_sampling(new_axes(), elements, {e.name: s for e, s in zip(elements, sampled)})
    np.testing.assert_array_equal(by_name.lines[1].get_xydata(), ax.lines[1].get_xydata())
    with pytest.raises(InputError, match="one each"):
        plot.draw_airfoil_sampling(new_axes(), elements, sampled[:2])


# --------------------------------------------------------------------------------------------- figures
def test_mesh_figure(mesh, tmp_path):
    out = plot.mesh_figure(mesh, tmp_path / "whole.png")
    assert out == tmp_path / "whole.png"
    h, w = check_png(out, width=1200)
    fig = plot.mesh_figure(mesh, None)
    assert (h, w) == tuple(fig.canvas.get_width_height()[::-1])  # the file is this figure
    (ax,) = fig.axes
    assert fig.texts[0].get_text() == "Whole mesh"
    assert ax.get_title() == f"{mesh.n_elements:,} elements, {mesh.n_nodes:,} nodes"
    assert len(edge_collection(ax).get_segments()) == mesh_edges(mesh).n_edges
    x0, x1, y0, y1 = ax.get_xlim() + ax.get_ylim()
    lo, hi = mesh.nodes.min(axis=0), mesh.nodes.max(axis=0)
    assert x0 < lo[0] < hi[0] < x1 and y0 < lo[1] < hi[1] < y1
    assert_laid_out(fig)
    zoom = plot.mesh_figure(mesh, tmp_path / "zoom.png", window=(0.2, 0.8, 0.4, 0.6), title="A strip", dpi=100)
    h2, w2 = check_png(zoom, width=800)
    assert h2 < 500  # a wide window gets a shorter figure
    fig = plot.mesh_figure(mesh, None, window=(0.2, 0.8, 0.4, 0.6), title="A strip", dpi=100)
    assert fig.axes[0].get_xlim() == (0.2, 0.8) and fig.axes[0].get_ylim() == (0.4, 0.6)
    assert fig.texts[0].get_text() == "A strip"
    assert_laid_out(fig)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["whole.png", "zoom.png"]  # no temporary left
    for fmt in ("pdf", "svg"):
        assert plot.mesh_figure(mesh, tmp_path / f"m.{fmt}").stat().st_size > 1000


def test_png_holds_the_pixels_drawn(mesh, tmp_path):
    out = plot.mesh_figure(mesh, tmp_path / "m.png", window=(0.2, 0.6, 0.2, 0.6), dpi=60)
    fig = plot.mesh_figure(mesh, None, window=(0.2, 0.6, 0.2, 0.6), dpi=60)
    drawn = canvas.render(fig)
    stored = np.round(imread(out)[..., :3] * 255).astype(np.uint8)
    np.testing.assert_array_equal(stored, drawn)


def test_tick_labels_do_not_collide():
    """The seed's spot windows (x/c -0.29 to -0.09) gave labels "-0.275-0.250" run together."""
    moved = grid_mesh(16, shift=(-0.5, -0.3))
    spot = (-0.29, -0.09, -0.175, -0.025)
    for fig in (plot.grid_figure([moved, moved], ["level 1", "level 2"], None, window=spot),
                plot.grid_figure([moved] * 4, list("abcd"), None, window=[spot, spot, (0.1, 0.5, -0.2, 0.1),
                                                                          (-0.5, 0.5, -0.3, 0.7)], ncols=2),
                plot.compare_figure([moved, moved], ["a", "b"], None, window=spot),
                plot.compare_figure([moved] * 3, list("abc"), None, window=(0.0123, 0.0125, 0.1, 0.10015)),
                plot.mesh_figure(moved, None, window=(-0.4, 0.4, -0.01, 0.01))):
        assert_laid_out(fig)
        for ax in fig.axes:
            assert ax.get_xlim() in [(w[0], w[1]) for w in (spot, (0.1, 0.5, -0.2, 0.1), (-0.5, 0.5, -0.3, 0.7),
                                                            (0.0123, 0.0125, 0, 0), (-0.4, 0.4, 0, 0))]
            assert 3 <= len(fitted_ticks(ax).locations("x")[0]) <= 12


def test_figure_errors_write_nothing(mesh, tmp_path):
    target = tmp_path / "keep.png"
    target.write_bytes(b"old")
    with pytest.raises(InputError, match="x0"):
        plot.mesh_figure(mesh, target, window=(1, 0, 0, 1))
    with pytest.raises(InputError, match="dpi"):
        plot.mesh_figure(mesh, target, dpi=0)
    with pytest.raises(InputError, match=".png"):
        plot.mesh_figure(mesh, tmp_path / "m.jpeg")
    with pytest.raises(InputError, match="does not exist"):
        plot.mesh_figure(mesh, tmp_path / "no" / "m.png")
    with pytest.raises(InputError, match="label"):
        plot.compare_figure([mesh, mesh], ["one"], target)
    with pytest.raises(InputError, match="windows"):
        plot.grid_figure([mesh, mesh, mesh], list("abc"), target, window=[(0, 1, 0, 1), (0, 1, 0, 1)])
    with pytest.raises(InputError, match="ncols"):
        plot.grid_figure([mesh], ["a"], target, ncols=0)
    with pytest.raises(InputError, match="non-empty"):
        plot.histogram_figure({}, target, "t", "x")
    assert target.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.png"]


def test_compare_figure_shares_the_window(mesh, fine, tmp_path):
    out = plot.compare_figure([mesh, fine], ["before", "after"], tmp_path / "cmp.png",
                              window=(0.2, 0.6, 0.2, 0.6), title="Before and after")
    h, w = check_png(out)
    assert w == 1800 and h < w
    fig = plot.compare_figure([mesh, fine], ["before", "after"], None, window=(0.2, 0.6, 0.2, 0.6),
                              title="Before and after")
    assert [ax.get_xlim() + ax.get_ylim() for ax in fig.axes] == [(0.2, 0.6, 0.2, 0.6)] * 2
    assert fig.texts[0].get_text() == "Before and after\nx/c [0.2, 0.6], y/c [0.2, 0.6]"
    assert [ax.get_title().split("\n")[0] for ax in fig.axes] == ["before", "after"]
    assert [len(edge_collection(ax).get_segments()) for ax in fig.axes] == \
        [len(plot.visible_edges(m, (0.2, 0.6, 0.2, 0.6))) for m in (mesh, fine)]
    assert fig.axes[0].get_ylabel() == "y/c" and fig.axes[1].get_ylabel() == ""
    assert_laid_out(fig)
    out = plot.compare_figure([mesh, fine], ["coarse", "fine"], tmp_path / "cmp_whole.png")
    check_png(out)


def test_grid_figure(mesh, fine, tmp_path):
    out = plot.grid_figure([mesh, fine, mesh], ["level 1", "level 2", "level 3"], tmp_path / "grid.png",
                           title="Whole mesh after each level")
    h, w = check_png(out)
    assert w > h
    spots = [(0.1, 0.3, 0.1, 0.3), (0.6, 0.9, 0.6, 0.9)]
    out = plot.grid_figure([mesh, fine, mesh, fine], ["spot 1, L1", "spot 1, L2", "spot 2, L1", "spot 2, L2"],
                           tmp_path / "spots.png", window=[spots[0], spots[0], spots[1], spots[1]], ncols=2)
    h2, w2 = check_png(out)
    assert h2 > 0.6 * w2  # two rows
    fig = plot.grid_figure([mesh, fine, mesh], ["level 1", "level 2", "level 3"], None, title="Whole")
    assert [len(edge_collection(ax).get_segments()) for ax in fig.axes] == \
        [mesh_edges(m).n_edges for m in (mesh, fine, mesh)]
    assert fig.texts[0].get_text() == "Whole"
    assert_laid_out(fig)
    fig = plot.grid_figure([mesh, fine, mesh, fine], list("abcd"), None, window=[spots[0], spots[0], spots[1],
                                                                                 spots[1]], ncols=2)
    assert [ax.get_xlim() + ax.get_ylim() for ax in fig.axes] == [spots[0]] * 2 + [spots[1]] * 2
    x = sorted({round(ax.get_position().x0, 6) for ax in fig.axes})
    y = sorted({round(ax.get_position().y0, 6) for ax in fig.axes})
    assert len(x) == 2 and len(y) == 2  # a 2 x 2 grid
    assert_laid_out(fig)
    fig = plot.grid_figure([mesh] * 5, list("abcde"), None, ncols=3)
    assert [ax.get_visible() for ax in fig.axes] == [True] * 5 + [False]


def test_sampling_and_histogram_figures(mesh, fine, tmp_path):
    from airfoilmesh.geometry import three_element

    elements = three_element(n=61)
    out = plot.sampling_figure(elements, [e.curve.sample(0.05) for e in elements], tmp_path / "sampling.png")
    check_png(out, width=1200)
    fig = plot.sampling_figure(elements, [e.curve.sample(0.05) for e in elements], None)
    assert_laid_out(fig)

    def min_angle(m):
        p = m.nodes[m.corners]
        a = np.linalg.norm(p[:, 1] - p[:, 2], axis=1)
        b = np.linalg.norm(p[:, 2] - p[:, 0], axis=1)
        c = np.linalg.norm(p[:, 0] - p[:, 1], axis=1)
        cos = np.stack([(b**2 + c**2 - a**2) / (2 * b * c), (c**2 + a**2 - b**2) / (2 * c * a),
                        (a**2 + b**2 - c**2) / (2 * a * b)], axis=1)
        return np.degrees(np.arccos(np.clip(cos, -1, 1))).min(axis=1)

    data = {"coarse": min_angle(mesh), "fine": np.append(min_angle(fine), np.nan)}
    out = plot.histogram_figure(data, tmp_path / "angles.png", "Minimum angle per element",
                                "minimum angle (degrees)")
    check_png(out, width=1200)
    check_png(plot.histogram_figure({"one value": [30.0]}, tmp_path / "one.png", "t", "x", normalized=False))
    assert_laid_out(plot.histogram_figure(data, None, "Minimum angle per element", "minimum angle (degrees)"))


def test_quality_figure_is_laid_out(fine):
    from airfoilmesh.mesh_quality import quality

    fig = plot.quality_figure(quality(fine), None, title="Quality of the fine mesh")
    assert fig.texts[0].get_text() == "Quality of the fine mesh" and len(fig.axes) == 3
    assert_laid_out(fig)


def test_sampled_outline_is_not_hidden_by_the_dots():
    """Seed Fig. 1: 200 full-resolution points per element must not cover the sampled polygon drawn with them."""
    from airfoilmesh.geometry import three_element

    elements = three_element(n=201)
    sampled = [e.curve.sample(0.05) for e in elements]
    colour = np.array([int(draw.GROUP_COLORS[0][k:k + 2], 16) for k in (1, 3, 5)])  # the first element's

    def outline_pixels(with_dots: bool) -> int:
        fig = Figure(figsize=(8, 4), dpi=100)
        FigureCanvasAgg(fig)
        ax = plot.draw_airfoil_sampling(fig.add_subplot(), elements, sampled, legend=False)
        if not with_dots:
            ax.lines[-1].remove()  # the full-resolution points
        ax.set_xlim(-0.25, 0.05)  # the slat
        ax.set_ylim(-0.15, 0.05)
        fig.canvas.draw()
        img = np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(int)
        return int((np.abs(img - colour).max(axis=2) < 40).sum())

    alone = outline_pixels(False)
    assert alone > 500
    assert outline_pixels(True) > 0.9 * alone


def test_no_pyplot_and_lazy_matplotlib():
    code = ("import sys, airfoilmesh.cli; assert 'matplotlib' not in sys.modules, 'cli imports matplotlib'; "
            "import airfoilmesh.study.plot; assert 'matplotlib.pyplot' not in sys.modules, 'plot imports pyplot'")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr


# ------------------------------------------------------------------------------------------------- CLI
@pytest.fixture(scope="module")
def gri_files(tmp_path_factory, mesh, fine):
    folder = tmp_path_factory.mktemp("gri")
    return write_gri(mesh, folder / "coarse.gri"), write_gri(fine, folder / "fine.gri")


def test_cli_plot(gri_files, tmp_path, capsys):
    coarse, fine = gri_files
    out = tmp_path / "fig.png"
    assert main(["plot", str(coarse), "-o", str(out)]) == 0
    assert capsys.readouterr().out.strip() == str(out)
    check_png(out, width=1200)
    out = tmp_path / "zoom.png"
    assert main(["plot", str(coarse), "-o", str(out), "--window", "0.2", "0.6", "0.3", "0.5", "--groups",
                 "--title", "Zoom", "--dpi", "80"]) == 0
    check_png(out, width=640)


def test_cli_plot_names_the_unit_of_the_geometry(gri_files, tmp_path, monkeypatch):
    """A passage mesh (its sidecar's groups) is in mm, a mesh with an airfoil sidecar in chords, a .gri without a
    sidecar in plain x and y."""
    from airfoilmesh.formats.sidecar import write_sidecar
    from airfoilmesh.generate.passage import generate_passage, write_passage
    from airfoilmesh.geometry import CircleCurve
    from airfoilmesh.geometry.passage import course_passage

    drawn = []
    save = plot.save_figure
    monkeypatch.setattr(plot, "save_figure", lambda fig, path, dpi=150: (drawn.append(fig), save(fig, path, dpi))[1])

    def labels(argv):
        drawn.clear()
        assert main(argv) == 0
        (fig,) = drawn
        return [(ax.get_xlabel(), ax.get_ylabel()) for ax in fig.axes], [ax.get_title() for ax in fig.axes]

    passage = tmp_path / "passage.gri"
    write_passage(generate_passage(course_passage()), passage)
    axes, titles = labels(["plot", str(passage), "-o", str(tmp_path / "p.png"), "--window", "-5", "5", "0", "8"])
    assert axes == [("x (mm)", "y (mm)")] and "x [-5, 5], y [0, 8]" in titles[0]
    coarse, fine = gri_files
    assert labels(["plot", str(coarse), "-o", str(tmp_path / "a.png")])[0] == [("x", "y")]
    axes, _ = labels(["plot", str(coarse), "--compare", str(fine), "-o", str(tmp_path / "b.png")])
    assert axes == [("x", "y"), ("x", "")]
    airfoil = tmp_path / "airfoil.gri"
    write_gri(random_mesh(300, seed=4), airfoil)
    write_sidecar(airfoil, {"Bottom": CircleCurve((0.5, 0.5), 0.1)})
    assert labels(["plot", str(airfoil), "-o", str(tmp_path / "c.png")])[0] == [("x/c", "y/c")]


def test_cli_plot_compare(gri_files, tmp_path):
    coarse, fine = gri_files
    out = tmp_path / "cmp.png"
    assert main(["plot", str(coarse), "--compare", str(fine), "-o", str(out), "--window", "0", "0.5", "0",
                 "0.5"]) == 0
    h, w = check_png(out, width=1800)


def test_cli_plot_bad_input_exit_2(gri_files, tmp_path, capsys):
    coarse, _ = gri_files
    out = tmp_path / "fig.png"
    cases = [
        ["plot", str(coarse), "-o", str(out), "--window", "1", "0", "0", "1"],
        ["plot", str(coarse), "-o", str(out), "--window", "0", "1", "1", "1"],
        ["plot", str(tmp_path / "missing.gri"), "-o", str(out)],
        ["plot", str(coarse), "--compare", str(tmp_path / "missing.gri"), "-o", str(out)],
        ["plot", str(coarse), "-o", str(tmp_path / "fig.jpg")],
        ["plot", str(coarse), "-o", str(tmp_path / "nowhere" / "fig.png")],
    ]
    for argv in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.startswith("airfoilmesh: error:") and err.count("\n") == 1, err
    assert list(tmp_path.iterdir()) == []
