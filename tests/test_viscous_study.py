"""The viscous study (``airfoilmesh run --preset naca0012``, issue 20 points 4 and 5) and the three-element
airfoil's viscous config (point 3): the report's rows are measured on the meshes, the first height halves each
level, nothing inverts or exceeds 150 degrees, the wall nodes stay on the curve; the figures show that."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from airfoilmesh.cli import main
from airfoilmesh.cli.common import read_mesh
from airfoilmesh.config import load_config, parse_config, preset_toml
from airfoilmesh.formats.sidecar import find_sidecar
from airfoilmesh.geometry.wall_units import first_height
from airfoilmesh.mesh_quality import layer_report
from airfoilmesh.study.viscous import MAX_ANGLE, run_viscous_study

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "three-element-viscous.toml"
H6 = first_height(1.0, 6e6)


def two_levels() -> str:
    """The NACA 0012 preset with two uniform levels (the third, 1.15 million elements, is the command's)."""
    text = preset_toml("naca0012")
    assert "uniform_levels = 3" in text
    return text.replace("uniform_levels = 3", "uniform_levels = 2")


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    folder = tmp_path_factory.mktemp("viscous")
    return run_viscous_study(parse_config(two_levels()), folder, quiet=True, workers=2)


def test_rows_hold_the_measured_layers_of_every_level(study):
    rows = study.rows
    assert [(r.mesh, r.group, r.level) for r in rows] == [("coarse", "Airfoil", 0), ("uniform1", "Airfoil", 1),
                                                           ("uniform2", "Airfoil", 2)]
    for r in rows:
        mesh = read_mesh(study.meshes[r.mesh])  # the file as written, its quads from the sidecar
        assert (mesh.n_elements, len(mesh.quads)) == (r.elements, r.quads) == (study.counts[r.mesh], r.quads)
        w = layer_report(mesh, H6 / 2**r.level).walls["Airfoil"]
        assert r.first_median == pytest.approx(np.nanmedian(w.first_height), rel=1e-12)
        assert r.target == pytest.approx(H6 / 2**r.level, rel=1e-12)
        assert r.first_median == pytest.approx(r.target, rel=0.05) and r.within_5 >= 0.9
        assert r.y_plus == pytest.approx(1.0, rel=0.05)
        assert r.inverted == 0 and r.max_angle <= MAX_ANGLE and r.verified
        assert r.wall_distance <= 1e-12
        curve = find_sidecar(study.meshes[r.mesh])["Airfoil"]
        wall = mesh.nodes[np.unique(mesh.boundaries["Airfoil"])]
        assert r.wall_distance == pytest.approx(curve.project(wall)[2].max(), abs=1e-18)
    assert rows[0].halving is None
    for prev, r in zip(rows, rows[1:]):
        assert r.halving == pytest.approx(0.5, rel=0.05)
        assert r.elements == 4 * prev.elements and r.quads == 4 * prev.quads  # every quad into four, still paired


def test_report_shows_the_rows(study):
    text = study.report.read_text()
    table = [line for line in text.splitlines() if line.startswith("| [")]
    assert len(table) == len(study.rows)
    for line, r in zip(table, study.rows):
        cells = [c.strip() for c in line.strip("|").split("|")]
        assert cells[0] == f"[{r.mesh}.gri]({r.mesh}.gri)" and cells[1] == r.group
        assert cells[2] == f"{r.elements:,}" and cells[3] == f"{r.quads:,}"
        assert cells[4].startswith(f"{r.first_median:.4e}") and cells[5] == f"{r.target:.4e}"
        assert cells[9] == f"{r.y_plus:.3f}" and cells[11] == f"{r.max_angle:.2f}°"
        assert cells[12] == "0" and cells[13] == "PASS"
    assert "the first height halves each level (within 5 %)" in text
    assert "y+ = 1 at Re = 6e6" in text and "uniform2, has" in text
    for fig in sorted(study.folder.glob("fig*.png")):
        assert f"]({fig.name})" in text


def test_figures_are_drawn_and_named(study):
    names = sorted(p.name for p in study.folder.glob("fig*.png"))
    assert names == ["fig01_layers.png", "fig02_leading_edge.png", "fig03_trailing_edge.png",
                     "fig04_first_height.png"]
    for path in study.folder.glob("fig*.png"):
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _figures(study):
    """The study's figures rebuilt unsaved from the meshes it wrote: (spec, Figure) by name."""
    from airfoilmesh.study import plot, viscous

    cfg = parse_config(two_levels())
    meshes = [read_mesh(study.meshes[n]) for n in ("coarse", "uniform1", "uniform2")]
    specs = viscous._mesh_figures(cfg, meshes) + [viscous._first_height_figure(study.layers)]
    return {name: (kwargs, getattr(plot, function)(path=None, **kwargs)) for name, _, function, kwargs, _ in specs}


def test_close_ups_show_the_edges_and_their_layers(study):
    from airfoilmesh.study import plot

    figs = _figures(study)
    (element,) = parse_config(two_levels()).elements
    for name, point in (("leading_edge", element.leading_edge), ("trailing_edge", element.trailing_edge)):
        kwargs, fig = figs[name]
        panels = [ax for ax in fig.axes if any(c.get_gid() == "mesh-edges" for c in ax.collections)]
        assert [ax.get_title().splitlines()[0] for ax in panels] == [
            f"Airfoil {name.replace('_', ' ')}: {label}" for label in ("coarse", "level 1", "level 2")]
        for ax, mesh, window in zip(panels, kwargs["meshes"], kwargs["window"]):
            x0, x1, y0, y1 = ax.get_xlim() + ax.get_ylim()
            assert (x0, x1, y0, y1) == pytest.approx(window)
            assert x0 < point[0] < x1 and y0 < point[1] < y1  # the edge itself in view
            (edges,) = [c for c in ax.collections if c.get_gid() == "mesh-edges"]
            assert len(edges.get_segments()) == len(plot.visible_edges(mesh, window)) > 500
            assert mesh.quads.size  # the layer meshes themselves
    kwargs, fig = figs["layers"]
    (ax,) = [a for a in fig.axes if any(c.get_gid() == "mesh-edges" for c in a.collections)]
    x0, x1, y0, y1 = ax.get_xlim() + ax.get_ylim()
    assert x0 < 0 and x1 > 1 and y0 < -0.06 and y1 > 0.06  # the whole airfoil and its stacks


def test_first_height_figure_draws_every_level_against_its_target(study):
    from airfoilmesh.study.layerfig import MEASURED_GID, TARGET_GID

    _, fig = _figures(study)["first_height"]
    (ax,) = fig.axes
    measured = [line for line in ax.get_lines() if line.get_gid() == MEASURED_GID]
    targets = sorted(float(line.get_ydata()[0]) for line in ax.get_lines() if line.get_gid() == TARGET_GID)
    assert targets == pytest.approx(sorted(H6 / 2**k for k in range(3)), rel=1e-12)
    assert len(measured) == 6  # three levels, two sides each
    for k, name in enumerate(("coarse", "uniform1", "uniform2")):
        w = study.layers[name].walls["Airfoil"]
        ys = np.concatenate([line.get_ydata() for line in measured[2 * k: 2 * k + 2]])
        np.testing.assert_allclose(np.sort(ys), np.sort(w.first_height))
        assert np.all(np.abs(ys / (H6 / 2**k) - 1) < 0.05)
        colours = {line.get_color() for line in measured[2 * k: 2 * k + 2]}
        assert len(colours) == 1  # one colour per level
    assert len({line.get_color() for line in measured}) == 3
    y0, y1 = ax.get_ylim()
    shown = [t for t in ax.get_yticks() if y0 <= t <= y1]
    assert len(shown) >= 3  # the decade the heights lie in is ticked at 1, 2, 3, 5 times a power of ten
    assert y0 < H6 / 4 * 0.95 and y1 > H6 * 1.05  # every level and its band in view


def test_run_dispatches_layer_configs_to_the_viscous_study(tmp_path, capsys):
    config = tmp_path / "naca.toml"
    config.write_text(two_levels().replace("uniform_levels = 2", "uniform_levels = 1"))
    out = tmp_path / "out"
    assert main(["run", str(config), "-o", str(out), "--no-figures", "--quiet"]) == 0
    text = (out / "report.md").read_text()
    assert text.startswith("# airfoilmesh viscous study") and not list(out.glob("fig*.png"))
    assert sorted(p.name for p in out.glob("*.gri")) == ["coarse.gri", "uniform1.gri"]
    assert len(read_mesh(out / "uniform1.gri").quads) == 4 * len(read_mesh(out / "coarse.gri").quads)


def test_three_element_viscous_example_meets_its_first_height():
    """The README's example: layers on all three elements at y+ = 1, Re = 9e6, first heights within 5 % of the
    target on 90 % of the faces, the median within 1e-9."""
    from airfoilmesh.generate import generate
    from airfoilmesh.generate.viscous import reference_chord

    cfg = load_config(EXAMPLE)
    result = generate(cfg.elements, cfg.spec)
    target = first_height(1.0, 9e6, reference_chord(cfg.elements))
    assert target == pytest.approx(3.07e-6, rel=1e-3)
    report = layer_report(result.mesh, target)
    assert list(report.walls) == ["Slat", "Main", "Flap"]
    for w in report.walls.values():
        assert np.nanmedian(w.first_height) == pytest.approx(target, rel=1e-9) and w.within(0.05) >= 0.9
    assert report.inverted == 0 and report.max_angle <= MAX_ANGLE
    assert cfg.spec.layers_of("Slat").growth == 1.12 and cfg.study.uniform_levels == 2
    assert re.search(r"uniform_levels = 2\b", EXAMPLE.read_text())


def test_the_example_file_is_the_three_element_viscous_preset(capsys):
    assert main(["generate", "--print-config", "--preset", "three-element-viscous"]) == 0
    assert capsys.readouterr().out == EXAMPLE.read_text()
    from airfoilmesh.config import preset_config

    assert preset_config("three-element-viscous").spec == load_config(EXAMPLE).spec
