"""The viscous NACA 0012 preset on the command line (issue 20, points 1, 3, 4): ``generate --preset naca0012``,
its ``--print-config`` with the table of first heights, and ``quality`` on layer meshes (first heights per wall
against the target, growth, angles, aspect ratios; ``--layer-plot``)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from airfoilmesh.cli import main
from airfoilmesh.cli.common import read_mesh
from airfoilmesh.geometry.wall_units import CHORD_REYNOLDS, first_height, skin_friction
from airfoilmesh.mesh_quality import layer_report

H6 = first_height(1.0, 6e6)


@pytest.fixture(scope="module")
def naca(tmp_path_factory):
    """``generate --preset naca0012`` and the preset's config, in a folder of their own."""
    folder = tmp_path_factory.mktemp("naca0012")
    assert main(["generate", "--preset", "naca0012", "-o", str(folder / "naca.gri")]) == 0
    assert main(["refine", "uniform", str(folder / "naca.gri"), "-o", str(folder / "fine.gri")]) == 0
    return folder


def test_print_config_naca0012_shows_the_table_of_the_wall_units(capsys, tmp_path):
    assert main(["generate", "--print-config", "--preset", "naca0012"]) == 0
    text = capsys.readouterr().out
    rows = {}
    for line in text.splitlines():
        parts = line.lstrip("# ").split()
        if len(parts) == 3 and parts[0][0].isdigit():
            rows[float(parts[0])] = (float(parts[1]), float(parts[2]))
    assert sorted(rows) == sorted(CHORD_REYNOLDS)
    for re, (cf, h) in rows.items():  # the numbers are the correlation's, to the digits printed
        assert cf == pytest.approx(skin_friction(re), abs=5e-6)
        assert h == pytest.approx(first_height(1.0, re), rel=1e-3)
    assert "Cf = (2 log10 Re - 0.65)^-2.3" in text
    (tmp_path / "n.toml").write_text(text)  # and it is the preset itself
    from airfoilmesh.config import load_config, preset_config

    assert load_config(tmp_path / "n.toml").spec == preset_config("naca0012").spec


def test_generate_preset_naca0012_writes_the_layer_mesh(naca):
    mesh = read_mesh(naca / "naca.gri")  # its quads from the sidecar
    assert list(mesh.boundaries) == ["Farfield", "Airfoil"]
    assert len(mesh.quads) > 5000 and 15_000 < mesh.n_elements < 22_000
    assert (naca / "naca.geo").exists()
    w = layer_report(mesh, H6).walls["Airfoil"]
    assert np.nanmedian(w.first_height) == pytest.approx(H6, rel=1e-6)
    from airfoilmesh.formats.sidecar import find_sidecar

    circle = find_sidecar(naca / "naca.gri")["Farfield"]
    assert circle.radius == 500.0 and np.allclose(circle.center, (0.5, 0.0), atol=1e-3)
    radius = np.hypot(*(mesh.nodes[np.unique(mesh.boundaries["Farfield"])] - circle.center).T)
    np.testing.assert_allclose(radius, 500.0, rtol=1e-12)


def test_quality_reports_first_height_growth_angle_aspect_per_wall(naca, capsys):
    config = naca / "naca.toml"
    assert main(["generate", "--print-config", "--preset", "naca0012"]) == 0
    config.write_text(capsys.readouterr().out)
    assert main(["quality", str(naca / "naca.gri"), "--config", str(config)]) == 0
    text = capsys.readouterr().out
    mesh = read_mesh(naca / "naca.gri")
    w = layer_report(mesh, H6).walls["Airfoil"].stats()
    assert "boundary layers" in text and "  Airfoil" in text
    first = next(line for line in text.splitlines() if "first height" in line)
    assert f"min {w['first_min']:.4g}" in first and f"median {w['first_median']:.4g}" in first
    assert f"target {H6:.4g}" in first and "100% of 112 faces within 5 %" in first
    growth = next(line for line in text.splitlines() if "growth ratio" in line)
    assert f"median {w['growth_median']:.4g}" in growth and f"max {w['growth_max']:.4g}" in growth
    assert "growth within 5 % of 1.15: 100.0% of the layer pairs" in text
    assert f"aspect ratio (width / height) max {w['max_aspect']:.4g}" in text


def test_quality_json_and_halved_targets_of_a_refined_mesh(naca, capsys):
    """The refined mesh's first heights measured against the preset's target halved once (``--levels 1``): the
    median within 5 % (issue 20, point 5); without a target only the measured values."""
    assert main(["quality", str(naca / "fine.gri"), "--first-height", str(H6), "--levels", "1", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    wall = doc["layers"]["walls"]["Airfoil"]
    assert wall["target"] == pytest.approx(H6 / 2)
    assert wall["first_median"] == pytest.approx(H6 / 2, rel=0.05) and wall["within_5"] > 0.9
    assert doc["layers"]["inverted"] == 0 and doc["layers"]["max_angle"] <= 150
    assert main(["quality", str(naca / "fine.gri"), "--json"]) == 0
    bare = json.loads(capsys.readouterr().out)["layers"]["walls"]["Airfoil"]
    assert bare["target"] is None and bare["within_5"] is None
    assert bare["first_median"] == pytest.approx(wall["first_median"])


def test_layer_plot_draws_each_wall_against_its_target(naca, capsys):
    from airfoilmesh.study.layerfig import BAND_GID, MEASURED_GID, TARGET_GID
    from airfoilmesh.study.plot import first_height_figure

    out = naca / "heights.png"
    assert main(["quality", str(naca / "naca.gri"), "--first-height", str(H6), "--layer-plot", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and f"wrote {out}" in capsys.readouterr().out
    mesh = read_mesh(naca / "naca.gri")
    report = layer_report(mesh, H6)
    fig = first_height_figure([("coarse", report)], None)
    (ax,) = fig.axes
    assert ax.get_title() == "Airfoil" and ax.get_yscale() == "log"
    lines = [line for line in ax.get_lines() if line.get_gid() == MEASURED_GID]
    assert len(lines) == 2  # the upper and the lower side
    w = report.walls["Airfoil"]
    drawn = np.concatenate([line.get_xydata() for line in lines])
    assert len(drawn) == len(w.first_height)  # every face once
    expected = np.column_stack([w.midpoints[:, 0], w.first_height])
    np.testing.assert_allclose(drawn[np.lexsort(drawn.T[::-1])], expected[np.lexsort(expected.T[::-1])])
    for line in lines:  # each side drawn along the wall, from the leading to the trailing edge
        assert np.all(np.diff(line.get_xdata()) >= 0)
    (target,) = [line for line in ax.get_lines() if line.get_gid() == TARGET_GID]
    assert set(target.get_ydata()) == {H6}
    (band,) = [p for p in ax.patches if p.get_gid() == BAND_GID]  # +-5 % round the target, y in data units
    assert (band.get_y(), band.get_y() + band.get_height()) == pytest.approx((0.95 * H6, 1.05 * H6), rel=1e-9)
    y0, y1 = ax.get_ylim()
    assert y0 < 0.95 * H6 and y1 > 1.05 * H6  # the target in view, not a zoom on 1e-12 wiggles
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend == ["coarse: upper side", "coarse: lower side", f"coarse: target {H6:.3g}"]


def test_quality_layer_options_on_a_mesh_without_layers_exit_2(tmp_path, capsys):
    out = tmp_path / "x.png"
    assert main(["quality", "tests/data/course/test.gri", "--layer-plot", str(out)]) == 2
    err = capsys.readouterr().err
    assert "no boundary layers" in err and len(err.strip().splitlines()) == 1 and not out.exists()
    assert main(["quality", "tests/data/course/test.gri", "--layer-plot", str(tmp_path / "x.txt")]) == 2
    assert "expected a .png, .pdf or .svg" in capsys.readouterr().err


def test_quality_bad_targets_exit_2(naca, capsys):
    gri = str(naca / "naca.gri")
    assert main(["quality", gri, "--first-height", "-1"]) == 2
    assert "--first-height -1: expected a finite height > 0" in capsys.readouterr().err
    assert main(["quality", gri, "--first-height", "1e-5", "--levels", "-1"]) == 2
    assert "--levels -1" in capsys.readouterr().err
    (naca / "plain.toml").write_text("[mesh]\nelements = 2000\n")
    assert main(["quality", gri, "--config", str(naca / "plain.toml")]) == 2
    assert "no [boundary_layer] table" in capsys.readouterr().err
