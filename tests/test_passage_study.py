"""The passage study (airfoilmesh run --preset passage) and its figures."""

from __future__ import annotations

import numpy as np
import pytest

from airfoilmesh.cli import main
from airfoilmesh.formats.gri import read_gri
from airfoilmesh.geometry.passage import course_passage
from airfoilmesh.study.passage import PASSAGE_MESHES, run_passage_study, sample_points, tiled


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    folder = tmp_path_factory.mktemp("passage-study")
    assert main(["run", "--preset", "passage", "-o", str(folder), "--quiet"]) == 0
    return folder


def test_study_files_and_counts(study):
    for name in PASSAGE_MESHES:
        assert (study / name).exists() and (study / name.replace(".gri", ".geom.json")).exists()
    counts = [read_gri(study / name).n_elements for name in PASSAGE_MESHES]
    assert 1000 <= counts[0] <= 1500
    assert abs(counts[1] - 2000) <= 100  # about 2,000 after refinement to the sizing function
    assert counts[2:] == [4 * counts[1], 16 * counts[1], 64 * counts[1]]
    for table in ("I2E.txt", "B2E.txt", "In.txt", "Bn.txt", "Area.txt"):
        assert (study / "coarse" / table).exists() and (study / "refined" / table).exists()
    rows = np.loadtxt(study / "projections.txt")
    assert rows.shape[1] == 8 and len(rows) >= 30
    figs = sorted(p.name for p in study.glob("fig*.png"))
    assert figs == ["fig01_coarse.png", "fig02_projections.png", "fig03_sizing.png", "fig04_refined.png",
                    "fig05_refined_edges.png", "fig06_uniform.png", "fig07_uniform_edges.png"]
    assert len(list(study.glob("quality_*.png"))) == 5


def test_study_report(study):
    text = (study / "report.md").read_text()
    assert text.count("| PASS |") == 5 and "FAIL" not in text
    assert "largest edge length / h on the final mesh is 0." in text
    assert "| -7 | WallBottom |" in text and "periodic pairs" in text
    for fig in study.glob("fig*.png"):
        assert f"({fig.name})" in text
    assert "[passage]" in text  # the config used


def test_tiled_copies_and_samples():
    from airfoilmesh.generate.passage import generate_passage

    p = course_passage()
    mesh = generate_passage(p).mesh
    t = tiled(mesh, p.translation)
    assert t.n_elements == 3 * mesh.n_elements and set(t.boundaries) == set(mesh.boundaries)
    np.testing.assert_array_equal(t.nodes[mesh.n_nodes:2 * mesh.n_nodes], mesh.nodes)
    np.testing.assert_allclose(t.nodes[2 * mesh.n_nodes:] - mesh.nodes, np.tile([0.0, 18.0], (mesh.n_nodes, 1)))
    pts = sample_points(p)
    from airfoilmesh.geometry import points_in_polygon

    assert len(pts) >= 30 and points_in_polygon(pts, p.boundary()).all()


def test_field_and_projection_figures():
    from airfoilmesh.errors import InputError
    from airfoilmesh.generate.passage import generate_passage
    from airfoilmesh.sizing import SizingFunction, Walls
    from airfoilmesh.study.plot import field_figure, projection_figure

    p = course_passage()
    mesh = generate_passage(p).mesh
    walls = Walls(p.walls)
    h = SizingFunction.for_walls(walls).at(mesh.nodes, walls)
    fig = field_figure(mesh, h, None, label="h (mm)")
    assert [c.get_gid() for c in fig.axes[0].collections].count("field") == 1
    assert fig.axes[1].get_ylabel() == "h (mm)"  # the colour bar
    pts = sample_points(p)
    fig = projection_figure(mesh, pts, walls.project(pts).closest, None)
    seg = next(c for c in fig.axes[0].collections if c.get_gid() == "projections")
    assert len(seg.get_segments()) == len(pts)
    with pytest.raises(InputError, match="one per node"):
        field_figure(mesh, h[:-1], None)


def test_study_without_figures_writes_no_figure(tmp_path):
    result = run_passage_study(folder=tmp_path, quiet=True, figures=False)
    assert not list(tmp_path.glob("*.png")) and result.report.exists()
    assert all(check.ok for check in result.checks.values())
    assert result.loop.max_ratio <= 1.0 and result.projection["max_off_spline"] <= 1e-12


@pytest.fixture(scope="module")
def passage_figures(study):
    """(task, Figure) of every figure of the passage study, rebuilt unsaved from its files, and its meshes."""
    from airfoilmesh.config import preset_config
    from airfoilmesh.formats.sidecar import find_sidecar
    from airfoilmesh.mesh_quality import quality
    from airfoilmesh.refine import refine_uniform
    from airfoilmesh.sizing import Walls
    from airfoilmesh.study import passage, plot

    cfg = preset_config("passage")
    p = cfg.passage
    names = [n[:-4] for n in PASSAGE_MESHES]
    meshes = {n: read_gri(study / f"{n}.gri") for n in names}
    walls = Walls(p.walls, axial=p.axial)
    fine = refine_uniform(meshes["coarse"], curves=find_sidecar(study / "coarse.gri"), levels=2).mesh
    points = sample_points(p)
    tasks = passage._figure_tasks(p, meshes, fine, cfg.sizing.function(walls).at(fine.nodes, walls), points,
                                  walls.project(points), cfg.study.uniform_levels,
                                  {n: quality(m) for n, m in meshes.items()})
    figures = [(t, getattr(passage if t.function == "passage_figure" else plot, t.function)(path=None, **t.kwargs))
               for t in tasks]
    return meshes, figures


def test_tiled_figures_give_one_passages_counts(passage_figures):
    """fig01 shows three passages of the 1,259-element mesh: its subtitle says 1,259 elements (as the caption does),
    and that three passages are shown; so does every panel of a tiled figure."""
    import re

    meshes, figures = passage_figures
    coarse = meshes["coarse"]
    task, fig = figures[0]
    assert task.file == "fig01_coarse.png" and f"({coarse.n_elements:,} elements" in task.caption
    assert fig.axes[0].get_title() == f"{coarse.n_elements:,} elements, {coarse.n_nodes:,} nodes; three passages shown"
    counts = {(m.n_elements, m.n_nodes) for m in meshes.values()}
    tiled_panels = 0
    for task, fig in figures:
        for ax in fig.axes:
            for elements, nodes in re.findall(r"([\d,]+) elements, ([\d,]+) nodes", ax.get_title()):
                pair = (int(elements.replace(",", "")), int(nodes.replace(",", "")))
                if task.kwargs.get("tiles", 1) > 1:
                    assert pair in counts and "three passages shown" in ax.get_title(), (task.file, ax.get_title())
                    tiled_panels += 1
    assert tiled_panels == 2 + 6 + 2 * 3 + 3


def test_passage_figures_are_in_millimetres_readable_and_coloured_alike(passage_figures):
    from test_plot import group_colours, readability

    _, figures = passage_figures
    seen: dict[str, set] = {}
    mesh_panels = 0
    for task, fig in figures:
        for name, colour in group_colours(fig).items():
            seen.setdefault(name, set()).add(colour)
        for ax in fig.axes:
            if any(c.get_gid() == "mesh-edges" for c in ax.collections):
                assert ax.get_xlabel() == "x (mm)" and ax.get_ylabel() in ("y (mm)", ""), task.file
                assert "x/c" not in ax.get_title()
                assert readability(ax) >= 3.0, task.file
                mesh_panels += 1
    assert mesh_panels >= 15
    assert len(seen) == 8 and all(len(c) == 1 for c in seen.values()), seen
