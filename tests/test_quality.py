"""Quality measures (angles, aspect ratio, neighbour area ratio), histograms, and the quality command."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from conftest import random_mesh

from airfoilmesh import Mesh, write_gri
from airfoilmesh.cli import main
from airfoilmesh.quality import (ANGLE_BINS, aspect_ratios, neighbour_area_ratios, plot_quality, quality,
                                 text_histogram, triangle_angles)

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


def test_quality_report_numbers_and_arrays():
    m = random_mesh(300, seed=5)
    q = quality(m)
    assert q.angles.shape == (m.n_elements, 3) and q.aspect.shape == (m.n_elements,)
    assert q.area_ratio.shape == (m.n_elements,)
    assert q.min_angle == pytest.approx(q.angles.min()) and q.max_angle == pytest.approx(q.angles.max())
    assert q.median_angle == pytest.approx(np.median(q.angles))
    assert q.max_aspect_ratio == pytest.approx(q.aspect.max()) and q.max_area_ratio >= 1
    assert q.summary()["elements"] == m.n_elements
    text = q.format()
    assert "angle (degrees)" in text and "aspect ratio" in text and "[50, 60)" in text


def test_text_histogram_counts_every_value():
    values = np.array([0.0, 5.0, 59.9, 60.0, 180.0])
    text = text_histogram(values, ANGLE_BINS)
    counts = [int(line.split()[2]) for line in text.splitlines()]
    assert sum(counts) == 5 and counts[0] == 2 and counts[-1] == 1
    assert "[170, 180)" in text
    inf_bins = np.array([1.0, 2.0, np.inf])
    assert "inf" in text_histogram(np.array([1.5, 1e9]), inf_bins)


def test_plot_quality_draws_three_histograms(tmp_path):
    q = quality(random_mesh(80, seed=1))
    axes = plot_quality(q)
    assert len(axes) == 3 and axes[0].figure is axes[2].figure
    path = tmp_path / "q.png"
    axes[0].figure.savefig(path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_matplotlib_is_not_imported_by_quality():
    code = ("import sys, airfoilmesh.quality, airfoilmesh.refine, airfoilmesh.refine.smooth, airfoilmesh.cli; "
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
    assert main(["quality", str(gri), "--json"]) == 0
    import json

    d = json.loads(capsys.readouterr().out)
    assert set(d) == {"elements", "min_angle", "median_angle", "max_angle", "max_aspect_ratio", "max_area_ratio"}
    assert main(["quality", str(gri), "--plot", str(tmp_path / "fig.txt")]) == 2
    assert not (tmp_path / "fig.txt").exists()
