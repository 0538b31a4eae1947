"""The blade passage's study in one call (``airfoilmesh run --preset passage``, docs/reference.md [R15]).

:func:`run_passage_study` is a script of public calls: the periodic coarse mesh, projections onto the walls,
the sizing function, refinement to it, uniform levels, connectivity with periodic faces as interior faces,
verification, figures with the neighbouring passages tiled, ``report.md``.
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..cases.writer import study_cases_check, write_cases
from ..config import PASSAGE_REFINED_ELEMENTS, PassageConfig, preset_config
from ..errors import InputError
from ..formats.tables import write_connectivity_tables
from ..formats.textio import atomic_write
from ..generate.passage import generate_passage, write_passage
from ..geometry import points_in_polygon
from ..geometry.passage import PASSAGE_GROUPS, PERIODIC_PAIRS
from ..mesh import Mesh
from ..mesh_quality import QualityReport
from ..refine import refine_uniform
from ..refine.size import refine_size
from ..sizing import Walls, projection_table
from ..topology import connectivity, mesh_edges
from .runner import (
    FigurePool,
    FigureSpec,
    Progress,
    StudyOutputs,
    check_meshes,
    numbered,
    quality_tasks,
    read_back,
    report_end,
    uniform_levels,
    unnumbered,
    view_window,
    worker_count,
    write_meshes,
)
from .units import PASSAGE_UNIT

__all__ = ["run_passage_study", "PassageStudyResult", "tiled", "sample_points", "passage_figure", "PASSAGE_MESHES"]

#: The meshes the passage study writes, in order (uniform levels beyond 3 follow the pattern).
PASSAGE_MESHES = ("coarse.gri", "refined.gri", "uniform1.gri", "uniform2.gri", "uniform3.gri")



@dataclass
class PassageStudyResult(StudyOutputs):
    """What :func:`run_passage_study` made: files, counts, checks, the refinement loop, timings."""

    loop: Any = None
    """The :class:`~airfoilmesh.refine.size.SizeRefineResult` of the refinement to the sizing function."""
    loop_seconds: float = 0.0
    projection: dict[str, float] = field(default_factory=dict)
    """Sample projections: ``points``, ``max_off_spline`` (largest distance of a closest point to its wall's
    spline), ``min_d``, ``max_d``."""
    cases: dict = field(default_factory=dict)
    """``run --case``: the :class:`~airfoilmesh.cases.CaseResult` of each mesh, by its name."""


# -------------------------------------------------------------------------------------------------- helpers
def tiled(mesh: Mesh, translation: Any, below: int = 1, above: int = 1) -> Mesh:
    """The mesh with copies shifted by ``-below .. above`` times ``translation`` (the neighbouring passages).

    Only the middle copy keeps the boundary groups (the periodic lines and walls show where the copies meet);
    the copies' nodes are not merged, nor are periodic pairs kept: a picture, not a mesh to compute on.
    """
    t = np.asarray(translation, dtype=np.float64)
    shifts = list(range(-below, above + 1))
    n = mesh.n_nodes
    nodes = np.concatenate([mesh.nodes + k * t for k in shifts])
    corners = np.concatenate([mesh.corners + i * n for i in range(len(shifts))])
    middle = shifts.index(0) * n
    return Mesh(nodes, corners, {k: v + middle for k, v in mesh.boundaries.items()})


def sample_points(passage, count: int = 48, seed: int = 0) -> np.ndarray:
    """About ``count`` points spread over the passage (random, repeatable; a third near the walls' edges)."""
    rng = np.random.default_rng(seed)
    boundary = passage.boundary()
    lo, hi = boundary.min(axis=0), boundary.max(axis=0)
    pts = rng.uniform(lo, hi, (20 * count, 2))
    pts = pts[points_in_polygon(pts, boundary)][: 2 * count // 3]
    edges = []
    for centre in (passage.leading_edge, passage.trailing_edge, passage.leading_edge + passage.translation,
                   passage.trailing_edge + passage.translation):
        near = centre + rng.uniform(-3.0, 3.0, (20, 2))
        edges.append(near[points_in_polygon(near, boundary)][: max(1, count // 12)])
    return np.concatenate([pts, *edges])


def passage_figure(kind: str, path, unit: str = PASSAGE_UNIT, tiles: int = 1, **kwargs):
    """Draw ``airfoilmesh.study.plot.<kind>`` with its axes in ``unit`` (the plot functions say chords) and write
    it to ``path`` (None: return the Figure); the figure workers call this.

    ``tiles``: the meshes drawn are that many passages tiled (:func:`tiled`), so each panel's counts are a
    passage's, with "three passages shown".
    """
    from . import plot

    fig = plot.relabel(getattr(plot, kind)(path=None, **kwargs), unit)
    if tiles > 1:
        shown = {2: "two", 3: "three"}.get(tiles, str(tiles))
        for ax in fig.axes:
            ax.set_title(_per_tile(ax.get_title(), tiles, shown), fontsize="small", y=1.0)
    return fig if path is None else plot.save_figure(fig, path)


def _per_tile(text: str, tiles: int, shown: str) -> str:
    """``"3,777 elements, 2,094 nodes"`` of ``tiles`` tiled copies as one copy's counts, and how many are shown."""
    def one(match: re.Match) -> str:
        elements, nodes = (int(g.replace(",", "")) // tiles for g in match.groups())
        return f"{elements:,} elements, {nodes:,} nodes; {shown} passages shown"

    return re.sub(r"([\d,]+) elements, ([\d,]+) nodes", one, text)


def _window(centre: np.ndarray, half: float = 3.0) -> tuple[float, float, float, float]:
    return view_window(centre[0], centre[1], half)


def _periodic_match(mesh: Mesh, translation: np.ndarray) -> tuple[float, float]:
    """Largest |offset - translation| along and across it over the periodic pairs (0 when exact)."""
    t = np.asarray(translation)
    unit = t / np.hypot(*t)
    across = np.array([unit[1], -unit[0]])
    worst_along = worst_across = 0.0
    for _, pairs in mesh.periodic:
        d = mesh.nodes[pairs[:, 0]] - mesh.nodes[pairs[:, 1]]
        worst_across = max(worst_across, float(np.abs(d @ across).max(initial=0.0)))
        worst_along = max(worst_along, float(np.abs(d @ unit - np.hypot(*t)).max(initial=0.0)))
    return worst_along, worst_across


# ---------------------------------------------------------------------------------------------------- study
def run_passage_study(config=None, folder: str | Path = "airfoilmesh-passage", quiet: bool = False,
                      figures: bool = True, workers: int | None = None,
                      figure_timeout: float | None = None, case: str | None = None) -> PassageStudyResult:
    """Run the passage study and write meshes, tables, figures and ``report.md`` into ``folder``.

    Parameters
    ----------
    config : PassageConfig, optional
        The passage, coarse mesh, sizing and study settings (default: the built-in passage of [R15]).
    folder : path
        Output folder, created if needed; only the files the study writes are replaced.
    quiet, figures, workers, figure_timeout, case
        As :func:`airfoilmesh.study.run_study` (``case``: a solver case beside each mesh).

    Returns
    -------
    PassageStudyResult
    """
    cfg = config or preset_config("passage")
    if not isinstance(cfg, PassageConfig):
        raise InputError("run_passage_study needs a passage config (a [passage] table)")
    folder = Path(folder)
    passage = cfg.passage
    levels = cfg.study.uniform_levels
    names = ["coarse", "refined"] + [f"uniform{k}" for k in range(1, levels + 1)]
    result = PassageStudyResult(folder)
    n_steps = 6 + levels + (1 if figures else 0) + study_cases_check(folder, names, case)
    target = cfg.sizing.elements

    figs: list[FigureSpec] = []  # in the figures' order, each started as soon as its meshes exist

    with FigurePool(worker_count(workers) if figures else 0) as pool, Progress(n_steps, quiet) as progress:
        def queue(make, *args) -> None:
            if figures:
                specs = make(*args)
                figs.extend(specs)
                pool.submit(unnumbered(specs, __name__))

        walls = Walls(passage.walls, axial=passage.axial)
        sizing = cfg.sizing.function(walls)
        with progress.step("coarse passage mesh with Gmsh (periodic)") as step:
            gen = generate_passage(passage, spec=cfg.spec, sizing=sizing if cfg.spec.size == "sizing" else None)
            coarse = gen.mesh
            curves = dict(gen.curves)
            step.name += f": {coarse.n_elements:,} elements"
        queue(_coarse_figures, passage, coarse)
        with progress.step("projections and the sizing function on a fine mesh") as step:
            points = sample_points(passage)
            proj = walls.project(points)
            off = max(float(passage.walls[name].project(proj.closest[proj.wall == k])[2].max(initial=0.0))
                      for k, name in enumerate(walls.names))
            result.projection = {"points": len(points), "max_off_spline": off,
                                 "min_d": float(proj.distance.min()), "max_d": float(proj.distance.max())}
            fine = refine_uniform(coarse, curves=curves, levels=2).mesh
            h_fine = sizing.at(fine.nodes, walls)
            step.name += f": {len(points)} points, h on {fine.n_elements:,} elements"
        queue(_sizing_figures, coarse, fine, h_fine, points, proj)
        with progress.step("refinement to the sizing function") as step:
            kw = dict(walls=walls, omega=cfg.sizing.omega, iterations=cfg.sizing.iterations,
                      max_elements=cfg.sizing.max_elements)
            t0 = time.perf_counter()
            if target is not None:
                loop = refine_size(coarse, sizing, elements=target, curves=curves, **kw)
            else:
                loop = refine_size(coarse, sizing, curves=curves, **kw)
            result.loop_seconds = time.perf_counter() - t0
            result.loop = loop
            step.name += f": {loop.mesh.n_elements:,} elements in {loop.cycles} cycles"
        queue(_refined_figures, passage, coarse, loop.mesh)
        meshes = {"coarse": coarse, "refined": loop.mesh, **uniform_levels(progress, loop.mesh, curves, levels)}
        queue(_uniform_figures, passage, [meshes[n] for n in names[2:]])
        with progress.step("verification (closure, periodic) and quality of every mesh"):
            check_meshes(result, meshes)
        quality_figures = quality_tasks(meshes, result.qualities) if figures else []
        pool.submit(quality_figures)
        with progress.step("write meshes, sidecars, .geo, tables and projections"):
            folder.mkdir(parents=True, exist_ok=True)
            write_passage(gen, folder / "coarse.gri")
            write_meshes(folder, {name: meshes[name] for name in names[1:]}, curves)
            for name in ("coarse", "refined"):
                write_connectivity_tables(connectivity(meshes[name]), folder / name)
            atomic_write(folder / "projections.txt", projection_table(points, proj, walls.names))
            read_back(result, names)
        if case is not None:  # run --case: a solver case beside each mesh
            with progress.step(f"{case} cases of the meshes") as step:
                result.cases = write_cases(meshes, folder, case, flow=cfg.flow, curves=curves)
                step.name += f": {', '.join(f'{n}-{case}' for n in names)}"
        if figures:
            with progress.step("figures"):  # most were drawn meanwhile: the rest, and the files
                result.figures = pool.draw(numbered(figs, __name__) + quality_figures, folder, figure_timeout)
        with progress.step("report"):
            result.timings = list(progress.timings)
            result.report = atomic_write(folder / "report.md",
                                         _report(cfg, result, meshes, names, sizing,
                                                 target or PASSAGE_REFINED_ELEMENTS))
    result.timings = list(progress.timings)
    return result


# -------------------------------------------------------------------------------------------------- figures
def _figure_tasks(passage, meshes: dict[str, Mesh], fine: Mesh, h_fine: np.ndarray, points, proj, levels: int,
                  qualities: dict[str, QualityReport]):
    """The study's figures, numbered, then the quality figures; the study makes the same list stage by stage."""
    coarse, refined = meshes["coarse"], meshes["refined"]
    figs = _coarse_figures(passage, coarse) + _sizing_figures(coarse, fine, h_fine, points, proj)
    figs += _refined_figures(passage, coarse, refined)
    figs += _uniform_figures(passage, [meshes[f"uniform{k}"] for k in range(1, levels + 1)])
    return numbered(figs, __name__) + quality_tasks(meshes, qualities)


def _figure(name, caption, kind, cost, **kw) -> FigureSpec:
    return name, caption, "passage_figure", dict(kind=kind, **kw), cost


def _edge_windows(passage) -> dict[str, tuple[float, float, float, float]]:
    """The close-ups: leading edge, trailing edge, the outlet's periodic seam."""
    return {"le": _window(passage.leading_edge), "te": _window(passage.trailing_edge),
            "seam": _window(passage.trailing_edge + 0.5 * passage.axial * passage.outflow, 4.0)}


def _coarse_figures(passage, coarse: Mesh) -> list[FigureSpec]:
    return [_figure("coarse", f"The coarse mesh ({coarse.n_elements:,} elements, the same size everywhere: no "
                    "clustering) with the neighbouring passages tiled above and below: the periodic lines (coloured) "
                    "match node for node.", "mesh_figure", 3 * coarse.n_elements,
                    mesh=tiled(coarse, passage.translation), tiles=3, title="Coarse passage mesh, tiled")]


def _sizing_figures(coarse: Mesh, fine: Mesh, h_fine: np.ndarray, points, proj) -> list[FigureSpec]:
    return [_figure("projections", f"{len(points)} sample points joined to their closest points on the walls (the "
                    "wall distance d and the projected point, whose x is x_b): the suction side of the blade below, "
                    "the pressure side of the blade above, and the corners at the leading and trailing edges.",
                    "projection_figure", coarse.n_elements, mesh=coarse, points=points, closest=proj.closest,
                    title="Projections onto the walls"),
            _figure("sizing", f"The sizing function h(d, x_b) on a fine mesh ({fine.n_elements:,} elements, the "
                    "coarse mesh refined twice): small at the walls, smallest at the leading and trailing edges, "
                    "growing with the wall distance up to its largest size.", "field_figure", 2 * fine.n_elements,
                    mesh=fine, values=h_fine, label="h (mm)", title="Sizing function h(d, x_b)")]


def _refined_figures(passage, coarse: Mesh, refined: Mesh) -> list[FigureSpec]:
    t = passage.translation
    w = _edge_windows(passage)
    tiles = [tiled(coarse, t), tiled(refined, t)]
    return [_figure("refined", f"The mesh refined to the sizing function ({refined.n_elements:,} elements), tiled: "
                    "every edge no longer than h at its midpoint; the periodic faces stay matched.", "mesh_figure",
                    3 * refined.n_elements, mesh=tiles[1], tiles=3, title="Refined passage mesh, tiled"),
            _figure("refined_edges", "Leading edge, trailing edge and the outlet's periodic seam of the coarse and "
                    "the refined mesh, neighbouring passages tiled.", "grid_figure",
                    6 * (coarse.n_elements + refined.n_elements), meshes=tiles * 3, labels=["coarse", "refined"] * 3,
                    window=[w["le"], w["le"], w["te"], w["te"], w["seam"], w["seam"]], ncols=2, tiles=3,
                    title="Coarse and refined at the edges and a periodic seam")]


def _uniform_figures(passage, uniform: list[Mesh]) -> list[FigureSpec]:
    if not uniform:
        return []
    w = _edge_windows(passage)
    tiles = [tiled(m, passage.translation) for m in uniform]
    labels = [f"level {k}" for k in range(1, len(uniform) + 1)]
    drawn = sum(3 * m.n_elements for m in uniform)
    return [_figure("uniform", "Each uniform refinement (every triangle into four, new wall nodes on the spline), "
                    "tiled.", "grid_figure", drawn, meshes=tiles, labels=labels, tiles=3,
                    title="Uniform refinement, tiled"),
            _figure("uniform_edges", "The leading edge and the outlet's periodic seam after each uniform refinement.",
                    "grid_figure", drawn // 20, meshes=tiles * 2, labels=labels * 2,
                    window=[w["le"]] * len(uniform) + [w["seam"]] * len(uniform), ncols=len(uniform), tiles=3,
                    title="Uniform refinement at the leading edge and a periodic seam")]


# --------------------------------------------------------------------------------------------------- report
def _report(cfg, result: PassageStudyResult, meshes: dict[str, Mesh], names, sizing, target: int) -> str:
    p = cfg.passage
    loop = result.loop
    c = p.corners
    lines = ["# airfoilmesh passage study", "",
             "One passage of the course's turbine blade cascade, meshed as the course asks: a coarse mesh with no "
             "clustering and matched periodic nodes, the projection of points onto the walls (wall distance d and "
             "x_b), a sizing function h(d, x_b), refinement of every edge longer than h until none is (about "
             f"{target:,} elements), then {cfg.study.uniform_levels} uniform refinements. Faces on the periodic "
             "boundaries are interior faces in the connectivity (one I2E row per periodic face pair). Lengths in "
             "millimetres.", "",
             "## The passage", "",
             f"- Blade: {len(p.blade.points) - 1} points splined as one curve from the trailing edge "
             f"({c['TE'][0]:.6g}, {c['TE'][1]:.6g}) over the suction side through the leading edge "
             f"({c['LE'][0]:.6g}, {c['LE'][1]:.6g}) (slope-continuous there) and back along the pressure side; the "
             f"trailing edge is a corner. Axial chord {p.chord:.6g}.",
             f"- Pitch {p.pitch:g} along ({p.direction[0]:g}, {p.direction[1]:g}); inflow line "
             f"{p.inflow:g} ahead of the leading edge (x = {c['A'][0]:.6g}), outflow line {p.outflow:g} behind the "
             f"trailing edge (x = {c['B'][0]:.6g}); passage area {p.area():.6g}.",
             "- Boundary groups, in the order of B2E's group numbers:", "",
             "| B2E | group | what |", "|---|---|---|"]
    what = {"Inflow": "the inflow line", "Outflow": "the outflow line",
            "PeriodicBottomInlet": "periodic, ahead of the blade (bottom)",
            "PeriodicTopInlet": "its image one pitch above", "PeriodicBottomOutlet": "periodic, behind the blade",
            "PeriodicTopOutlet": "its image one pitch above",
            "WallBottom": "the blade's suction side (the bottom of the passage)",
            "WallTop": "the pressure side of the blade above (the top of the passage)"}
    lines += [f"| -{i} | {g} | {what[g]} |" for i, g in enumerate(PASSAGE_GROUPS, start=1)]
    lines += ["", "The `.gri` files end with two `Translational` periodic groups: "
              + " and ".join(f"{top} as the image of {bottom}" for bottom, top in PERIODIC_PAIRS)
              + " (each pair: the top node first).", "",
              "## Meshes", "", "| mesh | file | elements | nodes | ratio to previous |", "|---|---|---|---|---|"]
    prev = None
    for name in names:
        n = result.counts[name]
        ratio = f"{n / prev:.4f}" if prev else ""
        lines.append(f"| {name} | [{name}.gri]({name}.gri) | {n:,} | {meshes[name].n_nodes:,} | {ratio} |")
        prev = n
    spec = cfg.spec
    lines += ["", f"The coarse mesh: Gmsh (algorithm {spec.algorithm}), {spec.size} size"
              + (f", asked for {spec.elements:,} ± {spec.tolerance:.0%}" if spec.elements else "") + ".", ""]
    lines += ["## Sizing function and the refinement loop", "",
              "h(d, x_b) = factor · c · min(far, wall · e(x_b) + growth · d / c), with e(x_b) = 1 − (1 − edge) · "
              "exp(−(min_k |x_b − x_k| / (edge_width · c))²), c the axial chord and x_k the leading and trailing "
              "edges' x:", "",
              "| wall | edge | edge_width | growth | far | factor | c |", "|---|---|---|---|---|---|---|",
              f"| {sizing.wall:g} | {sizing.edge:g} | {sizing.edge_width:g} | {sizing.growth:g} | {sizing.far:g} | "
              f"{loop.factor:.6g} | {sizing.chord:.6g} |", "",
              f"h ranges from {sizing(0.0, np.array(sizing.edges)).min():.4g} (at the leading and trailing edges) "
              f"to {sizing.factor * sizing.chord * sizing.far:.4g} (factor 1)."
              + (f" The target of {target:,} elements (within 5 %) is met with the factor {loop.factor:.6g}"
                 + (" as given." if loop.factor == sizing.factor else " (tuned from the given "
                    f"{sizing.factor:g}).") if cfg.sizing.elements else ""), "",
              f"Refinement: {loop.cycles} cycles, elements {' → '.join(f'{n:,}' for n in loop.counts)}, edges "
              f"flagged per cycle {', '.join(f'{n:,}' for n in loop.flagged)}; the largest edge length / h on the "
              f"final mesh is {loop.max_ratio:.4f}. Smoothing ω = {cfg.sizing.omega:g}, {cfg.sizing.iterations} "
              f"sweeps per cycle. The whole loop took {result.loop_seconds:.2f} s (with the factor search).", "",
              "## Projections", "",
              f"{result.projection['points']} sample points projected onto the walls ([projections.txt]"
              "(projections.txt): x y d x_closest y_closest x_b t wall): wall distance from "
              f"{result.projection['min_d']:.4g} to {result.projection['max_d']:.4g}; every closest point lies on "
              f"its wall's spline to {result.projection['max_off_spline']:.1e}.", "",
              "## Verification", "",
              ("| mesh | max closure / perimeter | conforming | oriented | periodic mismatch | periodic faces per "
               "side | unpaired | pairs Δx, Δy − pitch | min angle | max angle | verdict |"),
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    for name in names:
        v, q = result.checks[name], result.qualities[name]
        per = v.periodic
        along, across = _periodic_match(meshes[name], p.translation)
        sides = ", ".join(f"{a}/{b}" for a, b in per.faces) if per else "—"
        lines.append(f"| {name} | {v.closure_max_relative:.2e} | {'yes' if v.conforming else 'NO'} | "
                     f"{'yes' if v.oriented else 'NO'} | {per.max_mismatch:.1e} | {sides} | {per.unpaired_faces} | "
                     f"{across:.0e}, {along:.0e} | {q.min_angle:.2f}° | {q.max_angle:.2f}° | "
                     f"{'PASS' if v.ok else 'FAIL'} |")
    cc = {name: connectivity_counts(meshes[name]) for name in ("coarse", "refined")}
    lines += ["", "Connectivity tables (periodic faces as interior faces): "
              + "; ".join(f"{name} ({cc[name][0]:,} I2E rows, {cc[name][1]:,} of them periodic pairs, "
                          f"{cc[name][2]:,} B2E rows): "
                          + ", ".join(f"[{t}]({name}/{t})"
                                      for t in ("I2E.txt", "B2E.txt", "In.txt", "Bn.txt", "Area.txt"))
                          for name in cc) + ". The Gmsh model: [coarse.geo](coarse.geo).", ""]
    return "\n".join(lines + report_end(result, cfg.source))


def connectivity_counts(mesh: Mesh) -> tuple[int, int, int]:
    """(I2E rows, of them periodic face pairs, B2E rows) of the mesh's connectivity."""
    c = connectivity(mesh)
    interior = int((mesh_edges(mesh).second >= 0).sum())
    return len(c.I2E), len(c.I2E) - interior, len(c.B2E)
