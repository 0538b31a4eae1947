"""Figures: valid, non-blank images; window clipping draws the right edges; the ``plot`` command."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from conftest import random_mesh
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.image import imread

from airfoilmesh import InputError, Mesh, write_gri
from airfoilmesh.study import plot
from airfoilmesh.cli import main
from airfoilmesh.topology import mesh_edges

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


def seg_key(seg):
    a, b = (tuple(np.round(p, 12)) for p in np.asarray(seg))
    return (a, b) if a <= b else (b, a)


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
    assert len(edge_collection(ax).get_segments()) == mesh_edges(mesh).n_edges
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
    assert edge_collection(ax).get_linewidths()[0] == pytest.approx(0.3)
    with pytest.raises(InputError, match="Nowhere"):
        plot.draw_mesh(new_axes(), mesh, groups=["Nowhere"])
    lw_coarse = edge_collection(plot.draw_mesh(new_axes(), mesh)).get_linewidths()[0]
    lw_fine = edge_collection(plot.draw_mesh(new_axes(), fine)).get_linewidths()[0]
    lw_zoom = edge_collection(plot.draw_mesh(new_axes(), fine, window=(0.4, 0.5, 0.4, 0.5))).get_linewidths()[0]
    assert lw_fine < lw_coarse and lw_zoom > lw_fine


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
    assert h == 900  # 8 x 6 in at 150 dpi for a square mesh
    zoom = plot.mesh_figure(mesh, tmp_path / "zoom.png", window=(0.2, 0.8, 0.4, 0.6), title="A strip", dpi=100)
    h, w = check_png(zoom, width=800)
    assert h < 500  # a wide window gets a shorter figure
    assert [p.name for p in tmp_path.iterdir()] != [] and not list(tmp_path.glob(".*tmp"))
    for fmt in ("pdf", "svg"):
        assert plot.mesh_figure(mesh, tmp_path / f"m.{fmt}").stat().st_size > 1000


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


def test_sampling_and_histogram_figures(mesh, fine, tmp_path):
    from airfoilmesh.geometry import three_element

    elements = three_element(n=61)
    out = plot.sampling_figure(elements, [e.curve.sample(0.05) for e in elements], tmp_path / "sampling.png")
    check_png(out, width=1200)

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
