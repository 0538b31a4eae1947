"""Quality measures (angles, aspect ratio, neighbour area ratio), histograms, and the quality command."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from airfoilmesh import Mesh
from airfoilmesh.cli import main
from airfoilmesh.formats.gri import write_gri
from airfoilmesh.mesh_quality import (
    ANGLE_BINS,
    aspect_ratios,
    neighbour_area_ratios,
    plot_quality,
    quality,
    text_histogram,
    triangle_angles,
)
from conftest import random_mesh

S3 = np.sqrt(3.0)


def two_triangles() -> Mesh:
    """An equilateral triangle and a right isosceles one sharing an edge (areas sqrt(3)/4 and 1/4)."""
    p = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, S3 / 2], [0.5, -0.5]])
    return Mesh(p, [[0, 1, 2], [0, 3, 1]], {"Wall": [[1, 2], [2, 0], [0, 3], [3, 1]]})


def test_angles_of_known_triangles():
    m = two_triangles()
    a = triangle_angles(m.nodes, m.corners)
    np.testing.assert_allclose(a[0], [60, 60, 60], atol=1e-12)
    np.testing.assert_allclose(a[1], [45, 90, 45], atol=1e-12)
    r = random_mesh(100, seed=0)
    np.testing.assert_allclose(triangle_angles(r.nodes, r.corners).sum(axis=1), 180.0, atol=1e-10)


def test_aspect_ratio_and_area_ratio():
    m = two_triangles()
    ar = aspect_ratios(m.nodes, m.corners)
    assert ar[0] == pytest.approx(1.0)
    # right isosceles: R = hypotenuse / 2, r = (a + b - c) / 2
    c = 1.0
    leg = 1 / np.sqrt(2)
    assert ar[1] == pytest.approx((c / 2) / (2 * (2 * leg - c) / 2))
    ratio = neighbour_area_ratios(m)
    area = np.array([S3 / 4, 0.25])
    np.testing.assert_allclose(ratio, [area.max() / area.min()] * 2)
    degenerate = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    assert np.isinf(aspect_ratios(degenerate, np.array([[0, 1, 2]]))[0])


def reference_quality(mesh: Mesh) -> dict:
    """The report's numbers the slow, obvious way: the law of cosines, Heron's formula, a dict of edges."""
    angles, aspect, area, edge_elems = [], [], [], {}
    for e, t in enumerate(mesh.corners.tolist()):
        p = [np.asarray(mesh.nodes[i], dtype=float) for i in t]
        side = [float(np.hypot(*(p[(i + 2) % 3] - p[(i + 1) % 3]))) for i in range(3)]  # opposite corner i
        for i in range(3):
            a, b, c = side[i], side[(i + 1) % 3], side[(i + 2) % 3]
            angles.append(np.degrees(np.arccos(np.clip((b * b + c * c - a * a) / (2 * b * c), -1, 1))))
        s = sum(side) / 2
        heron = np.sqrt(s * (s - side[0]) * (s - side[1]) * (s - side[2]))
        area.append(heron)
        aspect.append((side[0] * side[1] * side[2] / (4 * heron)) / (2 * heron / s))  # R / 2r
        for i in range(3):
            edge_elems.setdefault(frozenset((t[i], t[(i + 1) % 3])), []).append(e)
    ratio = [1.0] * len(area)
    for elems in edge_elems.values():
        if len(elems) == 2:
            a, b = area[elems[0]], area[elems[1]]
            for e in elems:
                ratio[e] = max(ratio[e], max(a, b) / min(a, b))
    return {"elements": len(area), "min_angle": min(angles), "median_angle": float(np.median(angles)),
            "max_angle": max(angles), "max_aspect_ratio": max(aspect), "max_area_ratio": max(ratio)}


def test_quality_report_numbers_of_known_triangles():
    q = quality(two_triangles())
    # angles 60, 60, 60 and 45, 90, 45; R / 2r of the right isosceles triangle is (1 + sqrt 2) / 2
    assert q.min_angle == pytest.approx(45) and q.max_angle == pytest.approx(90)
    assert q.median_angle == pytest.approx(60)
    assert q.max_aspect_ratio == pytest.approx((1 + np.sqrt(2)) / 2)
    assert q.max_area_ratio == pytest.approx(np.sqrt(3))  # (sqrt(3)/4) / (1/4)
    assert q.summary() == pytest.approx({"elements": 2, "min_angle": 45, "median_angle": 60, "max_angle": 90,
                                         "max_aspect_ratio": (1 + np.sqrt(2)) / 2, "max_area_ratio": np.sqrt(3)})


def test_quality_report_matches_the_slow_reference():
    m = random_mesh(300, seed=5)
    q = quality(m)
    assert q.angles.shape == (m.n_elements, 3) and q.aspect.shape == (m.n_elements,)
    assert q.area_ratio.shape == (m.n_elements,)
    assert q.summary() == pytest.approx(reference_quality(m), rel=1e-9)
    text = q.format()
    assert f"min {reference_quality(m)['min_angle']:.3f}" in text
    assert "angle (degrees)" in text and "aspect ratio" in text and "[50, 60)" in text


def test_text_histogram_counts_every_value():
    values = np.array([0.0, 5.0, 59.9, 60.0, 180.0])
    text = text_histogram(values, ANGLE_BINS)
    counts = [int(line.split()[2]) for line in text.splitlines()]
    assert sum(counts) == 5 and counts[0] == 2 and counts[-1] == 1
    assert "[170, 180)" in text
    inf_bins = np.array([1.0, 2.0, np.inf])
    assert "inf" in text_histogram(np.array([1.5, 1e9]), inf_bins)


def histogram_of(ax):
    """(counts, bin edges) of the one histogram (a StepPatch) an axes of :func:`plot_quality` draws."""
    (patch,) = ax.patches
    counts, edges, _ = patch.get_data()
    return counts, edges


def test_plot_quality_draws_three_histograms(tmp_path):
    m = random_mesh(80, seed=1)
    q = quality(m)
    axes = plot_quality(q)
    assert len(axes) == 3 and axes[0].figure is axes[2].figure
    # what is drawn: every corner in the angle bars, every element in each ratio's bars, at the right place
    (angles, edges), aspect, area = (histogram_of(ax) for ax in axes)
    assert angles.sum() == 3 * m.n_elements and aspect[0].sum() == area[0].sum() == m.n_elements
    np.testing.assert_array_equal(angles, np.histogram(q.angles.ravel(), edges)[0])
    ref = reference_quality(m)
    assert axes[0].get_title() == f"angles: min {ref['min_angle']:.1f}, max {ref['max_angle']:.1f}"
    assert axes[1].get_title() == f"aspect ratio: max {ref['max_aspect_ratio']:.3g}"
    assert axes[2].get_title() == f"area ratio: max {ref['max_area_ratio']:.3g}"
    assert [ax.get_xscale() for ax in axes] == ["linear", "log", "log"]
    path = tmp_path / "q.png"
    axes[0].figure.savefig(path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def jittered_grid(n: int = 24, jitter: float = 0.12, seed: int = 0) -> Mesh:
    """An n x n grid of squares cut in two, interior nodes moved by up to ``jitter`` cells: angles of about
    30-120 degrees, as a mesh generator's are."""
    i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
    nodes = np.stack([i.ravel(), j.ravel()], axis=1).astype(float)
    inner = ((i > 0) & (i < n) & (j > 0) & (j < n)).ravel()
    nodes[inner] += np.random.default_rng(seed).uniform(-jitter, jitter, (inner.sum(), 2))
    k = lambda a, b: a * (n + 1) + b  # noqa: E731
    a, b = (g.ravel() for g in np.meshgrid(np.arange(n), np.arange(n), indexing="ij"))
    tri = np.concatenate([np.stack([k(a, b), k(a + 1, b), k(a + 1, b + 1)], 1),
                          np.stack([k(a, b), k(a + 1, b + 1), k(a, b + 1)], 1)])
    s = np.arange(n)
    wall = np.concatenate([np.stack([k(s, 0), k(s + 1, 0)], 1), np.stack([k(n, s), k(n, s + 1)], 1),
                           np.stack([k(s + 1, n), k(s, n)], 1), np.stack([k(0, s + 1), k(0, s)], 1)])
    return Mesh(nodes / n, tri, {"Wall": wall})


@pytest.mark.parametrize("mesh", [random_mesh(80, seed=1), random_mesh(2000, seed=3), jittered_grid()],
                         ids=["random-80", "random-2000", "grid"])
def test_histogram_axes_are_marked_and_their_bins_fit_the_data(mesh):
    """Log axes say so in their label, every tick has a label, and the bins cover the data and not much more
    (angles in 30-120 degrees: not 10 degree bins over 0-180)."""
    from airfoilmesh.study.layout import fitted_ticks
    from airfoilmesh.study.plot import quality_figure

    q = quality(mesh)
    fig = quality_figure(q, None)
    fig.canvas.draw()
    for ax, values in zip(fig.axes, (q.angles.ravel(), q.aspect, q.area_ratio)):
        log = ax.get_xscale() == "log"
        assert log == ("(log scale)" in ax.get_xlabel()), ax.get_xlabel()
        lo, hi = ax.get_xlim()
        assert not [t for t in ax.xaxis.get_major_ticks() + ax.xaxis.get_minor_ticks() if lo <= t.get_loc() <= hi]
        ticks = fitted_ticks(ax)  # the ticks drawn: one mark and one label each
        at, labels = ticks.locations("x")
        assert len(at) >= 3 and all(labels) and len(labels) == len(at), (at, labels)  # every tick labelled
        assert sorted(t.get_text() for t in ticks.texts if t.get_va() == "top") == sorted(labels)
        counts, edges = histogram_of(ax)
        assert edges[0] <= values.min() and edges[-1] >= values.max() and counts.sum() == values.size
        f = np.log if log else (lambda v: v)
        span = f(values.max()) - f(values.min())
        assert f(edges[-1]) - f(edges[0]) <= max(1.5 * span, f(1.0 + 1e-6) if log else 1.0), ax.get_xlabel()
        assert 15 <= len(counts) <= 40


def test_matplotlib_is_not_imported_by_quality():
    code = ("import sys, airfoilmesh.mesh_quality, airfoilmesh.refine, airfoilmesh.refine.smooth, airfoilmesh.cli; "
            "print('matplotlib' in sys.modules)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.stdout.strip() == "False", r.stderr


def test_cli_quality(tmp_path, capsys):
    gri = tmp_path / "m.gri"
    write_gri(random_mesh(150, seed=2), gri)
    fig = tmp_path / "fig.png"
    assert main(["quality", str(gri), "--plot", str(fig)]) == 0
    out = capsys.readouterr().out
    assert "min" in out and "median" in out and "aspect ratio" in out and "#" in out
    assert fig.read_bytes()[:4] == b"\x89PNG"
    from matplotlib.image import imread

    image = imread(fig)
    assert image.shape[1] > 2.5 * image.shape[0]  # three panels side by side (12 x 3.6 inches)
    blue = (image[..., 2] > 0.6) & (image[..., 0] < 0.3)  # tab:blue angle bars
    orange = (image[..., 0] > 0.9) & (image[..., 1] > 0.4) & (image[..., 1] < 0.6) & (image[..., 2] < 0.2)
    assert blue.mean() > 0.005 and orange.mean() > 0.002
    assert main(["quality", str(gri), "--json"]) == 0
    import json

    d = json.loads(capsys.readouterr().out)
    assert d == pytest.approx(reference_quality(random_mesh(150, seed=2)), rel=1e-9)
    assert main(["quality", str(gri), "--plot", str(tmp_path / "fig.txt")]) == 2
    assert not (tmp_path / "fig.txt").exists()
