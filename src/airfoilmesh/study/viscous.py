"""The viscous study in one call (``airfoilmesh run --preset naca0012``, or ``run`` of any config with
``[boundary_layer]``): the coarse layer mesh, its uniform levels, the layers measured on every level, figures and
``report.md``.

:func:`run_viscous_study` is a script of public calls: ``generate``, ``refine_uniform`` with the curves (new wall
nodes on the spline, the stacks moved with them, the quads kept), ``verify`` with the curves,
``layer_report``. What it must show (issue 20, points 4 and 5): the first height halves each level, no element
inverts or exceeds 150 degrees, the wall nodes stay on their curves.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..cases.writer import study_cases_check, write_cases
from ..config import Config, preset_config
from ..errors import InputError
from ..formats.textio import atomic_write
from ..generate import generate, write_generated
from ..generate.viscous import first_heights
from ..mesh import Mesh
from ..mesh_quality import LayerReport, layer_report
from ..verification import verify
from .runner import (
    FigurePool,
    FigureSpec,
    Progress,
    StudyOutputs,
    listed,
    numbered,
    read_back,
    report_end,
    uniform_levels,
    unnumbered,
    view_window,
    warn_failed,
    worker_count,
    write_meshes,
)

__all__ = ["run_viscous_study", "ViscousStudyResult", "LevelRow", "level_rows", "MAX_ANGLE"]

#: The largest angle a layer mesh may have anywhere (issue 20: no sliver above 150 degrees).
MAX_ANGLE = 150.0


@dataclass(frozen=True)
class LevelRow:
    """One row of the report's table: one wall group of one mesh of the study, measured.

    Attributes
    ----------
    mesh, group, level : str, str, int
        ``coarse``, ``uniform1``, ...; the wall group (an element's name); uniform refinements of the coarse mesh.
    elements, quads : int
        The mesh's elements and quads (its layer cells).
    first_median, first_min, first_max, target : float
        The group's measured first-cell heights (wall-normal, on its quads); the configured one halved ``level``
        times.
    within_5, halving : float, float or None
        The share of faces within 5 % of the target; the median over the previous level's (None: coarse).
    y_plus : float or None
        The y+ estimate: the configured y+ times median / target (None when the config gives a first height).
    growth_median, max_angle : float
        The median ratio of consecutive layer heights; the mesh's largest angle (all elements), degrees.
    inverted, verified, wall_distance : int, bool, float
        Elements with a non-positive area; ``verify`` with the curves passed; the largest distance of the group's
        wall nodes from its curve.
    """

    mesh: str
    group: str
    level: int
    elements: int
    quads: int
    first_median: float
    first_min: float
    first_max: float
    target: float
    within_5: float
    halving: float | None
    y_plus: float | None
    growth_median: float
    max_angle: float
    inverted: int
    verified: bool
    wall_distance: float


@dataclass
class ViscousStudyResult(StudyOutputs):
    """What :func:`run_viscous_study` made: the :class:`~.runner.StudyOutputs`, the layer reports and the rows."""

    layers: dict[str, LayerReport] = field(default_factory=dict)
    """Per mesh its :func:`~airfoilmesh.mesh_quality.layer_report` against the halved targets."""
    rows: list[LevelRow] = field(default_factory=list)
    """The report's table: per mesh and layered wall group (:func:`level_rows`)."""
    cases: dict = field(default_factory=dict)
    """``run --case``: the :class:`~airfoilmesh.cases.CaseResult` of each mesh, by its name."""


def level_rows(cfg: Config, meshes: dict[str, Mesh], curves, result: ViscousStudyResult) -> list[LevelRow]:
    """The rows of the report: each layered wall group of each mesh (in level order), from the result's checks
    and layer reports (the largest angle is the layer report's, of all elements); the wall distances measured here
    by projecting the group's nodes on its curve."""
    rows: list[LevelRow] = []
    previous: dict[str, float] = {}
    for level, (name, mesh) in enumerate(meshes.items()):
        report, check = result.layers[name], result.checks[name]
        for group, w in report.walls.items():
            s = w.stats()
            spec = cfg.spec.layers_of(group)
            nodes = mesh.nodes[np.unique(mesh.boundaries[group])]
            rows.append(LevelRow(
                name, group, level, mesh.n_elements, len(mesh.quads), s["first_median"], s["first_min"],
                s["first_max"], w.target, s["within_5"],
                s["first_median"] / previous[group] if group in previous else None,
                None if spec is None or spec.y_plus is None else spec.y_plus * s["first_median"] / w.target,
                s["growth_median"], report.max_angle, report.inverted, check.ok,
                float(curves[group].project(nodes)[2].max(initial=0.0))))
            previous[group] = s["first_median"]
    return rows


def run_viscous_study(config: Config | None = None, folder: str | Path = "airfoilmesh-viscous", quiet: bool = False,
                      figures: bool = True, workers: int | None = None, figure_timeout: float | None = None,
                      case: str | None = None) -> ViscousStudyResult:
    """Run the viscous study and write its meshes, figures and ``report.md`` into ``folder``.

    Parameters
    ----------
    config : Config, optional
        Elements, mesh sizes and ``[boundary_layer]`` (default: the ``naca0012`` preset, y+ = 1 at Re = 6e6);
        ``[study] uniform_levels`` levels (3: 1.15 million elements for the preset).
    folder, quiet, figures, workers, figure_timeout, case
        As :func:`airfoilmesh.study.run_study`.

    Returns
    -------
    ViscousStudyResult
    """
    cfg = config or preset_config("naca0012")
    if not isinstance(cfg, Config) or cfg.spec.boundary_layer is None:
        raise InputError("the viscous study needs a config with a [boundary_layer] table (e.g. --preset naca0012)")
    folder = Path(folder)
    levels = cfg.study.uniform_levels
    names = ["coarse"] + [f"uniform{k}" for k in range(1, levels + 1)]
    n_steps = 4 + levels + (1 if figures else 0) + study_cases_check(folder, names, case)
    result = ViscousStudyResult(folder)
    figs: list[FigureSpec] = []

    with FigurePool(worker_count(workers) if figures else 0) as pool, Progress(n_steps, quiet) as progress:
        def queue(specs: list[FigureSpec]) -> None:
            if figures:
                figs.extend(specs)
                pool.submit(unnumbered(specs))

        with progress.step("coarse layer mesh with Gmsh") as step:
            gen = generate(cfg.elements, cfg.spec)
            coarse = gen.mesh
            curves = dict(gen.curves)
            step.name += f": {coarse.n_elements:,} elements, {len(coarse.quads):,} quads"
        meshes = {"coarse": coarse, **uniform_levels(progress, coarse, curves, levels)}
        queue(_mesh_figures(cfg, [meshes[n] for n in names[:3]]))
        heights = {e.name: h for e, h in zip(cfg.elements, first_heights(cfg.elements, cfg.spec)) if h is not None}
        with progress.step("verification and the layers of every mesh"):
            for level, (name, mesh) in enumerate(meshes.items()):
                result.checks[name] = verify(mesh, curves=curves)
                warn_failed(name, result.checks[name])
                result.layers[name] = layer_report(mesh, {g: h * 0.5**level for g, h in heights.items()},
                                                   groups=list(heights))
            result.rows = level_rows(cfg, meshes, curves, result)
        queue([_first_height_figure(result.layers)])
        with progress.step("write meshes, sidecars and .geo"):
            folder.mkdir(parents=True, exist_ok=True)
            write_generated(gen, folder / "coarse.gri")
            write_meshes(folder, {name: meshes[name] for name in names[1:]}, curves)
            read_back(result, names)
        if case is not None:
            with progress.step(f"{case} cases of the meshes") as step:
                result.cases = write_cases(meshes, folder, case, flow=cfg.flow, curves=curves)
                step.name += f": {', '.join(f'{n}-{case}' for n in names)}"
        if figures:
            with progress.step("figures"):
                result.figures = pool.draw(numbered(figs), folder, figure_timeout)
        with progress.step("report"):
            result.timings = list(progress.timings)
            result.report = atomic_write(folder / "report.md", _report(cfg, result, heights))
    result.timings = list(progress.timings)
    return result


# ---------------------------------------------------------------------------------------------- figures
def _chord(element) -> float:
    return float(np.hypot(*(np.asarray(element.trailing_edge) - element.leading_edge)))


def _mesh_figures(cfg: Config, shown: list[Mesh]) -> list[FigureSpec]:
    """The whole layer region, and each layered element's leading and trailing edge, coarse and the first two
    levels side by side (the later levels' cells are too fine to see at these scales)."""
    layered = [e for e in cfg.elements if cfg.spec.layers_of(e.name) is not None]
    labels = ["coarse"] + [f"level {k}" for k in range(1, len(shown))]
    pts = np.vstack([np.asarray(e.points) for e in layered])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    extent = float(np.max(hi - lo))
    margin = 0.08 * extent
    whole = (lo[0] - margin, hi[0] + margin, lo[1] - 0.2 * extent, hi[1] + 0.2 * extent)  # the stacks' full height
    coarse = shown[0]
    figs: list[FigureSpec] = [
        ("layers", f"The layer region round {listed(e.name for e in layered)} on the coarse mesh "
         f"({len(coarse.quads):,} quads, each drawn as its two triangles): the stacks grow until their layer height "
         "reaches the wall spacing, Gmsh's isotropic triangles outside.", "mesh_figure",
         dict(mesh=coarse, window=whole, title="Boundary layers, coarse mesh"), coarse.n_elements)]
    for kind, where, half in (("leading_edge", "leading edge", 0.03), ("trailing_edge", "trailing edge", 0.02)):
        meshes, panel_labels, windows = [], [], []
        for e in layered:
            x, y = e.leading_edge if kind == "leading_edge" else e.trailing_edge
            shift = 0.3 * half * _chord(e) * (1 if kind == "leading_edge" else -1)  # more wall than wake in view
            w = view_window(x + shift, y, half * _chord(e))
            for mesh, label in zip(shown, labels):
                meshes.append(mesh)
                panel_labels.append(f"{e.name} {where}: {label}")
                windows.append(w)
        what = ("the stacks leave the wall normal to it, first cell h0 high" if kind == "leading_edge" else
                "the fan of stacks round the sharp trailing edge (a blunt one: a fan at each corner)")
        figs.append((kind, f"Close-up of the {where}: {what}; each uniform level splits every layer in two and puts "
                     "the new wall nodes on the spline.", "grid_figure",
                     dict(meshes=meshes, labels=panel_labels, window=windows, ncols=len(shown),
                          title=f"Layers at the {where}"), sum(m.n_elements for m in meshes) // 20))
    return figs


def _first_height_figure(layers: dict[str, LayerReport]) -> FigureSpec:
    return ("first_height", "The first-cell height on every wall face (measured wall-normal on its quad) along the "
            "wall, the upper side solid and the lower dashed, for the coarse mesh and each uniform level, against "
            "its target (dotted, with a band of +-5 %): each level halves it.", "first_height_figure",
            dict(reports=list(layers.items()), title="First-cell height along the wall, each level"), 0)


# ----------------------------------------------------------------------------------------------- report
def _reynolds(re: float) -> str:
    """``6e6``, ``1.5e7``: a Reynolds number as a config writes it."""
    return f"{re:.3g}".replace("e+0", "e").replace("e+", "e")


def _report(cfg: Config, result: ViscousStudyResult, heights: dict[str, float]) -> str:
    layered = list(heights)
    specs = {g: cfg.spec.layers_of(g) for g in layered}
    how = []
    for g, s in specs.items():
        given = (f"y+ = {s.y_plus:g} at Re = {_reynolds(s.reynolds)}" if s.y_plus is not None
                 else f"first height {s.first_height:g}")
        how.append(f"{g}: {given}, first height {heights[g]:.5g}, growth {s.growth:g}")
    far = (f"a circle of radius {cfg.spec.farfield_radius or cfg.spec.farfield_half_width:g}"
           if cfg.spec.farfield_shape == "circle" else f"the square ±{cfg.spec.farfield_half_width:g}")
    last = result.rows[-1] if result.rows else None
    lines = ["# airfoilmesh viscous study", "",
             "A mesh with boundary layers for a wall-resolved RANS solver, and its uniform refinements: quad layers "
             "(each kept as its two triangles, `Mesh.quads`, listed in the sidecar) extruded from the walls, the "
             "first cell's height from a target y+ by Schlichting's flat-plate skin friction Cf = (2 log10 Re − "
             "0.65)^−2.3, fans at sharp corners, Gmsh's triangles outside. Each uniform level splits every triangle "
             "into four, keeps the quads paired, puts the new wall nodes on the spline and moves the stacks above "
             "them with them, so the first height halves.", "",
             f"Layers: {'; '.join(how)}. Far field: {far}.", "",
             "## The layers on every level", "",
             "Measured on the meshes as written: the first-cell height of each wall face is the wall-normal height "
             "of the quad on it; the target is the configured one halved each level; y+ is the configured y+ "
             "scaled by median / target (the flat-plate estimate, not a solution's y+); the angle is the mesh's "
             "largest; the wall distance is the largest distance of the wall's nodes from its curve. The growth "
             "is the median ratio of consecutive cell heights: a refined level splits each layer into two equal "
             "halves, so its ratios alternate between 1 and the configured growth (median about 1), and every "
             "second cell keeps the configured ratio.", "",
             "| mesh | wall | elements | quads | first height: median (min-max) | target | median / target − 1 | "
             "faces within 5 % | ratio to previous level | y+ | growth (median) | largest angle | inverted | "
             "verify | wall nodes off the curve |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in result.rows:
        ratio = "" if r.halving is None else f"{r.halving:.4f}"
        yp = "—" if r.y_plus is None else f"{r.y_plus:.3f}"
        lines.append(f"| [{r.mesh}.gri]({r.mesh}.gri) | {r.group} | {r.elements:,} | {r.quads:,} | "
                     f"{r.first_median:.4e} ({r.first_min:.3e}-{r.first_max:.3e}) | {r.target:.4e} | "
                     f"{r.first_median / r.target - 1:+.2e} | {r.within_5:.1%} | {ratio} | {yp} | "
                     f"{r.growth_median:.4f} | {r.max_angle:.2f}° | {r.inverted} | "
                     f"{'PASS' if r.verified else 'FAIL'} | {r.wall_distance:.1e} |")
    ok = all(r.verified and r.inverted == 0 and r.max_angle <= MAX_ANGLE for r in result.rows)
    halves = all(r.halving is None or abs(r.halving / 0.5 - 1) <= 0.05 for r in result.rows)
    lines += ["", ("Every mesh verifies, none has an inverted element or an angle above "
                   f"{MAX_ANGLE:g}°" if ok else "**Not every mesh verifies, or one has an inverted element or an "
                   f"angle above {MAX_ANGLE:g}°: see the table.**")
              + ("; the first height halves each level (within 5 %)." if halves else
                 "; **the first height does not halve each level within 5 %.**"), ""]
    if last is not None and last.level:
        size = result.meshes[last.mesh].stat().st_size / 1e6 if last.mesh in result.meshes else 0.0
        lines += [f"The finest level, {last.mesh}, has {last.elements:,} elements ({size:.0f} MB of `.gri`); "
                  f"`[study] uniform_levels = {max(last.level - 1, 0)}` leaves it out.", ""]
    return "\n".join(lines + report_end(result, cfg.source))
