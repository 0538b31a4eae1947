"""The three-element study in one call (``airfoilmesh run``, docs/reference.md [R1], [R10]-[R12]): coarse mesh,
local and uniform refinement, curved copies, an adaptation example (:mod:`.adaptation`), figures, report.

:func:`run_study` is a script of public calls; every mesh is made and checked in memory before any file is written.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..cases.writer import study_cases_check, write_cases
from ..config import Config, Spot, default_spots, preset_config
from ..curving import CurveResult, curve
from ..errors import InputError
from ..formats.tables import write_connectivity_tables
from ..formats.textio import atomic_write
from ..generate import PRESET_ELEMENTS, generate, write_generated
from ..geometry import three_element
from ..mesh import Mesh
from ..mesh_quality import QualityReport, aspect_ratios, triangle_angles
from ..refine import elements_in_circles, refine_local
from ..topology import connectivity
from ..verification import verify
from .adaptation import (
    Adaptation,
    adaptation_figure,
    adaptation_section,
    centre_sites,
    run_adaptation,
    write_adaptation,
)
from .runner import (
    FigurePool,
    FigureSpec,
    FigureTask,
    Progress,
    StudyOutputs,
    check_meshes,
    listed,
    numbered,
    quality_tasks,
    read_back,
    report_end,
    uniform_levels,
    unnumbered,
    view_window,
    warn_failed,
    worker_count,
    write_meshes,
)

__all__ = ["run_study", "StudyResult", "SpotQuality", "spot_quality", "MESH_FILES", "SEED_TABLE_1"]

#: The meshes the study writes, in order (uniform levels beyond 3 follow the same pattern), then the curved
#: copies of the coarse and local meshes (``[study] order``, 3 by default: ``coarse_q3.gri``, ``local_q3.gri``).
MESH_FILES = ("coarse.gri", "local.gri", "uniform1.gri", "uniform2.gri", "uniform3.gri")
CURVED = ("coarse", "local")

#: Table 1 of the report of docs/reference.md [R11]: elements of each mesh of its study, for its three-element
#: airfoil at 1,554 coarse elements. Our report sets our counts beside these.
SEED_TABLE_1 = {"coarse": 1554, "local": 2084, "uniform1": 8336, "uniform2": 33344, "uniform3": 133376}


@dataclass(frozen=True)
class SpotQuality:
    """Quality of the elements of one mesh whose centroid lies in a refinement spot.

    Attributes
    ----------
    label : str
        Which mesh (``"coarse"``, ``"omega = 0.1"``, ...).
    elements : int
        Elements whose centroid lies in the spot.
    max_aspect_ratio, mean_aspect_ratio : float
        Largest and mean R / (2 r) of those elements (1 = equilateral).
    min_angle : float
        Smallest angle of those elements, degrees.
    """

    label: str
    elements: int
    max_aspect_ratio: float
    mean_aspect_ratio: float
    min_angle: float


def spot_quality(mesh: Mesh, spot: Spot, label: str) -> SpotQuality:
    """Aspect ratios and angles of the elements of ``mesh`` whose centroid lies within ``spot``.

    Raises
    ------
    InputError
        If no element centroid lies in the spot.
    """
    inside, (n,) = elements_in_circles(mesh, [(spot.x, spot.y, spot.r)])
    if n == 0:
        raise InputError(f"spot {spot.name!r} contains no element centroid of the {label} mesh")
    corners = mesh.corners[inside]
    aspect = aspect_ratios(mesh.nodes, corners)
    return SpotQuality(label, n, float(aspect.max()), float(aspect.mean()),
                       float(triangle_angles(mesh.nodes, corners).min()))


@dataclass
class StudyResult(StudyOutputs):
    """What :func:`run_study` made: the :class:`~.runner.StudyOutputs`, smoothing rows, curved copies, adaptation."""

    smoothing: list[SpotQuality] = field(default_factory=list)
    """At the first spot: the coarse mesh, then local refinement smoothed with ``omega_compare`` and with
    ``omega`` (empty when ``omega_compare`` is None)."""
    curved: dict[str, CurveResult] = field(default_factory=dict)
    """The curved copies by name (``coarse_q3``, ``local_q3``); their checks are in ``checks``."""
    adaptation: Adaptation | None = None
    """The adaptation example's cycles (``[study] adapt_cycles``; None for 0)."""
    cases: dict = field(default_factory=dict)
    """``run --case``: the :class:`~airfoilmesh.cases.CaseResult` of each straight mesh, by its name."""


# -------------------------------------------------------------------------------------------- windows
def _airfoil_window(mesh: Mesh, curves) -> tuple[float, float, float, float]:
    """The slat-main-flap close-up: the airfoil groups' bounding box with a margin, 4:3-ish."""
    idx = np.unique(np.concatenate([mesh.boundaries[n].ravel() for n in curves]))
    p = mesh.nodes[idx]
    lo, hi = p.min(axis=0), p.max(axis=0)
    size = hi - lo
    margin = 0.12 * size.max()
    cx, cy = (lo + hi) / 2
    half_w = size[0] / 2 + margin
    half_h = max(size[1] / 2 + margin, 0.6 * half_w)
    return (cx - half_w, cx + half_w, cy - half_h, cy + half_h)


def _spot_window(spot: Spot, scale: float = 2.5) -> tuple[float, float, float, float]:
    return view_window(spot.x, spot.y, scale * spot.r)


# ---------------------------------------------------------------------------------------------- study
def _check_spots(mesh: Mesh, spots: tuple[Spot, ...]) -> None:
    _, counts = elements_in_circles(mesh, [(s.x, s.y, s.r) for s in spots])
    for spot, n in zip(spots, counts):
        if n == 0:
            raise InputError(f"refinement spot {spot.name!r} at ({spot.x:g}, {spot.y:g}) with r = {spot.r:g} "
                             "contains no element centroid of the coarse mesh; move it or make it larger")


def run_study(config: Config | None = None, folder: str | Path = "airfoilmesh-study", quiet: bool = False,
              figures: bool = True, workers: int | None = None,
              figure_timeout: float | None = None, case: str | None = None) -> StudyResult:
    """Run the three-element study and write its meshes, tables, figures and ``report.md`` into ``folder``.

    Coarse mesh, local refinement at the spots, uniform levels, curved copies, the adaptation example
    (docs/reference.md [R1], [R6]-[R12]); every mesh is checked before any file is written.

    Parameters
    ----------
    config : Config, optional
        Geometry, mesh and ``[study]`` settings (default: the built-in three-element airfoil).
    folder : path
        Output folder, created if needed; only the files the study writes are replaced.
    quiet, figures : bool
        Print nothing but errors; draw the figures (the meshes, tables and report are always written).
    workers, figure_timeout : optional
        Figure worker processes (default: the CPUs, 2 to 4); seconds the figures may take (see
        :meth:`~.runner.FigurePool.draw`) before a TimeoutError.
    case : str, optional
        ``"openfoam"`` or ``"su2"``: a solver case of each straight mesh beside it, in ``NAME-openfoam/``
        (``NAME-su2/``), for the config's ``[flow]`` (:func:`airfoilmesh.cases.write_cases`).

    Returns
    -------
    StudyResult
    """
    cfg = config or preset_config()
    folder = Path(folder)
    study = cfg.study
    spots = study.spots if study.spots is not None else default_spots(cfg.elements)
    if not spots:
        raise InputError("the study needs at least one refinement spot ([study] spots)")
    levels = study.uniform_levels
    names = ["coarse", "local"] + [f"uniform{k}" for k in range(1, levels + 1)]
    q = study.order
    n_steps = 5 + levels + (1 if figures else 0) + (1 if q > 1 else 0) + (1 if study.adapt_cycles else 0)
    n_steps += study_cases_check(folder, names, case)
    result = StudyResult(folder)

    figs: list[FigureSpec] = []  # in the figures' order, each started as soon as its meshes exist

    with FigurePool(worker_count(workers) if figures else 0) as pool, Progress(n_steps, quiet) as progress:
        def queue(make, *args) -> None:
            if figures:
                specs = make(*args)
                figs.extend(specs)
                pool.submit(unnumbered(specs))

        with progress.step("coarse mesh with Gmsh") as step:
            gen = generate(cfg.elements, cfg.spec)
            coarse = gen.mesh
            curves = dict(gen.curves)
            _check_spots(coarse, spots)
            step.name += f": {coarse.n_elements:,} elements"
        queue(_coarse_figures, cfg, curves, coarse)
        circles = [(s.x, s.y, s.r) for s in spots]
        with progress.step(f"local refinement at {len(spots)} spots, omega = {study.omega:g}") as step:
            local = refine_local(coarse, circles, omega=study.omega, curves=curves).mesh
            compare = None
            if study.omega_compare is not None:
                compare = refine_local(coarse, circles, omega=study.omega_compare, curves=curves).mesh
            step.name += f": {local.n_elements:,} elements"
        queue(_local_figures, coarse, local, compare, spots, study)
        meshes = {"coarse": coarse, "local": local, **uniform_levels(progress, local, curves, levels)}
        queue(_uniform_figures, cfg, curves, coarse, [meshes[n] for n in names[2:]], spots)
        if q > 1:
            with progress.step(f"coarse and local meshes curved to order {q}") as step:
                for name in CURVED:
                    result.curved[f"{name}_q{q}"] = curve(meshes[name], q, curves=curves)
                high = [len(r.mesh.element_groups[0]) for r in result.curved.values()]
                step.name += f": {' and '.join(f'{n:,}' for n in high)} elements of order {q}"
        if study.adapt_cycles:
            cycles = f"{study.adapt_cycles} cycle{'s' if study.adapt_cycles > 1 else ''}"
            with progress.step(f"adaptation: {cycles} at {centre_sites(cfg.elements)}") as step:
                result.adaptation = run_adaptation(coarse, curves, cfg.elements, study.adapt_cycles, omega=study.omega)
                step.name += f": {' -> '.join(f'{c.mesh.n_elements:,}' for c in result.adaptation.cycles)} elements"
                for c in result.adaptation.cycles:
                    warn_failed(c.name, c.check)
        queue(_late_figures, cfg, coarse, result.curved.get(f"coarse_q{q}"), result.adaptation, spots)
        with progress.step("verification and quality of every mesh"):
            check_meshes(result, meshes)
            for name, curved in result.curved.items():
                result.checks[name] = verify(curved.mesh, curves=curves)
                warn_failed(name, result.checks[name])
            if compare is not None:
                result.smoothing = _smoothing_rows(coarse, local, compare, circles, curves, spots[0], study)
        quality_figures = quality_tasks(meshes, result.qualities) if figures else []
        pool.submit(quality_figures)

        with progress.step("write meshes, sidecars, .geo and coarse tables"):
            folder.mkdir(parents=True, exist_ok=True)
            write_generated(gen, folder / "coarse.gri")
            write_meshes(folder, {name: meshes[name] for name in names[1:]}, curves)
            write_meshes(folder, {name: curved.mesh for name, curved in result.curved.items()}, curves)
            result.meshes.update((name, folder / f"{name}.gri") for name in result.curved)
            if result.adaptation is not None:
                result.meshes.update(write_adaptation(result.adaptation, folder, curves))
            write_connectivity_tables(connectivity(coarse), folder / "coarse")
            read_back(result, names)  # Table 1 from the files as written

        if case is not None:  # run --case: a solver case beside each straight mesh
            with progress.step(f"{case} cases of the meshes") as step:
                result.cases = write_cases({n: meshes[n] for n in names}, folder, case, flow=cfg.flow, curves=curves)
                step.name += f": {', '.join(f'{n}-{case}' for n in names)}"

        if figures:
            with progress.step("figures"):  # most were drawn meanwhile: the rest, and the files
                result.figures = pool.draw(numbered(figs) + quality_figures, folder, figure_timeout)

        with progress.step("report"):
            result.timings = list(progress.timings)
            result.report = atomic_write(folder / "report.md", _report(cfg, result, spots, names, levels))
    result.timings = list(progress.timings)
    return result


def _smoothing_rows(coarse: Mesh, local: Mesh, compare: Mesh, circles, curves, spot: Spot,
                    study) -> list[SpotQuality]:
    """The first spot's quality: coarse, unsmoothed (unless an omega is 0), omega_compare, omega."""
    rows = [spot_quality(coarse, spot, "coarse")]
    if 0 not in (study.omega, study.omega_compare):
        unsmoothed = refine_local(coarse, circles, omega=0.0, curves=curves).mesh
        rows.append(spot_quality(unsmoothed, spot, "ω = 0 (not smoothed)"))
    rows.append(spot_quality(compare, spot, f"ω = {study.omega_compare:g}"))
    rows.append(spot_quality(local, spot, f"ω = {study.omega:g}"))
    return rows


# ---------------------------------------------------------------------------------------------- figures
def _figure_tasks(cfg: Config, curves, meshes: dict[str, Mesh], compare: Mesh | None, spots, study,
                  levels: int, qualities: dict[str, QualityReport],
                  curved: CurveResult | None = None, adaptation: Adaptation | None = None) -> list[FigureTask]:
    """The study's figures, numbered consecutively (the report's Figures 1-14 for the preset, [R12]), then, with a
    curved copy of the coarse mesh, the straight mesh against it at the first two spots (the slat leading edge
    and the slat-main gap for the preset), then the adaptation example's meshes at the gaps.

    A geometry with fewer spots, or no omega comparison, gets fewer figures and the later ones move up: the
    numbers never skip. Titles name what is shown; the element and node counts are in the panel titles only.
    The study makes the same list stage by stage (:func:`_coarse_figures` ...), each drawn as soon as it can be.
    """
    coarse = meshes["coarse"]
    figs = _coarse_figures(cfg, curves, coarse)
    figs += _local_figures(coarse, meshes["local"], compare, spots, study)
    figs += _uniform_figures(cfg, curves, coarse, [meshes[f"uniform{k}"] for k in range(1, levels + 1)], spots)
    figs += _late_figures(cfg, coarse, curved, adaptation, spots)
    return numbered(figs) + quality_tasks(meshes, qualities)


def _views(cfg: Config, curves, coarse: Mesh) -> tuple[tuple[float, float, float, float], str]:
    """The airfoil close-up's window and the elements' names in a sentence."""
    return (cfg.study.windows.get("airfoil") or _airfoil_window(coarse, curves)), listed(e.name for e in cfg.elements)


def _coarse_figures(cfg: Config, curves, coarse: Mesh) -> list[FigureSpec]:
    """The sampling, the whole coarse mesh and its close-up of the airfoil."""
    airfoil, elements = _views(cfg, curves, coarse)
    sampled = {name: coarse.nodes[_ordered_loop(coarse.boundaries[name])] for name in curves}
    return [("sampling", "Full-resolution airfoil points against the boundary sampled for the mesh "
             "(every sampled node lies on the element's spline).", "sampling_figure",
             dict(elements=list(cfg.elements), sampled=sampled, window=airfoil,
                  title="Airfoil points (full resolution) and sampled boundary"), 0),
            ("coarse", f"The whole coarse mesh ({coarse.n_elements:,} elements), far field at "
             f"±{cfg.spec.farfield_half_width:g} chords.", "mesh_figure",
             dict(mesh=coarse, title="Coarse mesh"), coarse.n_elements),
            ("coarse_airfoil", f"The coarse mesh near {elements}: the box size field and the finer gaps.",
             "mesh_figure", dict(mesh=coarse, window=airfoil, title=f"Coarse mesh near {elements}"),
             coarse.n_elements)]


def _local_figures(coarse: Mesh, local: Mesh, compare: Mesh | None, spots, study) -> list[FigureSpec]:
    """The omega comparison (with ``omega_compare``) and each spot before and after local refinement."""
    circles = [(s.x, s.y, s.r) for s in spots]
    figs = [] if compare is None else [_omega_figure(compare, local, spots[0], circles, study)]
    for i, spot in enumerate(spots, 1):
        figs.append((f"local_{i}", f"Before and after local refinement (ω = {study.omega:g}) at {spot.name} "
                     f"(r = {spot.r:g}, the circle dashed).", "compare_figure",
                     dict(meshes=[coarse, local], labels=["coarse", "locally refined"], window=_spot_window(spot),
                          title=f"Local refinement at {spot.name}", circles=circles),
                     coarse.n_elements + local.n_elements))
    return figs


def _uniform_figures(cfg: Config, curves, coarse: Mesh, uniform: list[Mesh], spots) -> list[FigureSpec]:
    """The uniform levels: whole, near the airfoil, and the first two levels at each spot."""
    if not uniform:
        return []
    airfoil, elements = _views(cfg, curves, coarse)
    labels = [f"level {k}" for k in range(1, len(uniform) + 1)]
    drawn = sum(m.n_elements for m in uniform)
    figs = [("uniform_whole", "The whole mesh after each uniform refinement.", "grid_figure",
             dict(meshes=uniform, labels=labels, title="Uniform refinement: whole mesh"), drawn),
            ("uniform_airfoil", f"Close-up of {elements} after each uniform refinement.", "grid_figure",
             dict(meshes=uniform, labels=labels, window=airfoil, title=f"Uniform refinement near {elements}"),
             drawn)]
    two = uniform[:2]
    circles = [(s.x, s.y, s.r) for s in spots]
    for i, spot in enumerate(spots, 1):
        figs.append((f"uniform_spot_{i}", f"{spot.name} after uniform levels "
                     f"{', '.join(str(k) for k in range(1, len(two) + 1))} (the refinement circle dashed).",
                     "grid_figure", dict(meshes=two, labels=labels[:2], window=_spot_window(spot), circles=circles,
                                         title=f"Uniform refinement at {spot.name}"), sum(m.n_elements for m in two)))
    return figs


def _late_figures(cfg: Config, coarse: Mesh, curved: CurveResult | None, adaptation: Adaptation | None,
                  spots) -> list[FigureSpec]:
    """The curved copy against the coarse mesh, and the adaptation example (when the study makes them)."""
    figs = [] if curved is None else [_curved_figure(coarse, curved, spots)]
    if adaptation is not None:
        figs.append(adaptation_figure(adaptation, sites=centre_sites(cfg.elements)))
    return figs


def _omega_figure(compare: Mesh, local: Mesh, spot: Spot, circles, study) -> FigureSpec:
    """omega_compare against omega at the first spot, the elements coloured by aspect ratio on one scale, and a
    caption that says what differs, from the numbers of the report's smoothing section."""
    big, small = (spot_quality(m, spot, "") for m in (compare, local))
    a, b = f"ω = {study.omega_compare:g}", f"ω = {study.omega:g}"
    rounder = big.mean_aspect_ratio < small.mean_aspect_ratio
    caption = (f"Local refinement at {spot.name} smoothed with {a} (left) and {b} (right), each element coloured "
               "by its aspect ratio R / 2r on one scale (1 = equilateral, darker = more stretched), the refinement "
               f"circle dashed. In the circle the largest aspect ratio is {big.max_aspect_ratio:.3f} with {a} "
               f"against {small.max_aspect_ratio:.3f} with {b} and the mean {big.mean_aspect_ratio:.3f} against "
               f"{small.mean_aspect_ratio:.3f}: the larger ω leaves the elements "
               + ("a little rounder, not more stretched." if rounder else "more stretched."))
    return ("omega", caption, "compare_figure",
            dict(meshes=[compare, local], labels=[a, b], window=_spot_window(spot), circles=circles,
                 element_values=[aspect_ratios(m.nodes, m.corners) for m in (compare, local)],
                 value_label="aspect ratio R / 2r", title=f"Smoothing after local refinement at {spot.name}"),
            2 * local.n_elements)


def _curved_figure(coarse: Mesh, curved: CurveResult, spots) -> FigureSpec:
    """The coarse mesh against its curved copy at the first two spots (close: the walls' curvature shows)."""
    q, shown = curved.order, list(spots[:2])
    meshes, labels, windows = [], [], []
    for spot in shown:
        w = _spot_window(spot, 0.8)
        meshes += [coarse, curved.mesh]
        labels += [f"{spot.name}: straight", f"{spot.name}: q = {q}"]
        windows += [w, w]
    where = listed(s.name for s in shown)
    caption = (f"The coarse mesh (straight) against its copy of order {q} at {where}: the wall edges of order {q} "
               "lie on the true curves and are drawn on their elements' map.")
    return ("curved", caption, "grid_figure",
            dict(meshes=meshes, labels=labels, window=windows, ncols=2, title=f"Straight against q = {q} at {where}"),
            2 * (coarse.n_elements + curved.mesh.n_elements))


def _ordered_loop(faces: np.ndarray) -> np.ndarray:
    """Node order around a closed boundary group whose faces each start where the previous one ends."""
    nxt = dict(zip(faces[:, 0].tolist(), faces[:, 1].tolist()))
    start = int(faces[0, 0])
    order = [start]
    node = nxt[start]
    while node != start and len(order) <= len(faces):
        order.append(node)
        node = nxt[node]
    return np.array(order)


def _report(cfg: Config, result: StudyResult, spots, names, levels) -> str:
    lines = ["# airfoilmesh study", "",
             "The seed's mesh study (AE623 Project 1, \"Mesh Generation\") made in one command: a coarse Delaunay "
             "mesh from Gmsh around the airfoil elements, local refinement at the spots below with smoothing, "
             f"then {levels} uniform refinement(s) (each triangle into four). New boundary nodes are projected "
             "onto the spline of each element's full-resolution outline. Every mesh is verified: the closure "
             "error |Σ n l| of each element, conformity and orientation.", "",
             "Elements: " + ", ".join(e.name for e in cfg.elements) +
             f"; far field ±{cfg.spec.farfield_half_width:g}; Gmsh algorithm {cfg.spec.algorithm}.", "",
             "Refinement spots (elements whose centroid lies within r of the centre):", "",
             "| spot | x | y | r |", "|---|---|---|---|"]
    lines += [f"| {s.name} | {s.x:.5g} | {s.y:.5g} | {s.r:g} |" for s in spots]
    lines += ["", "## Table 1: element counts", ""] + _table_1(cfg, result, names)
    lines += ["", "## Verification", "",
              "| mesh | max closure | max closure / perimeter | conforming | oriented | min angle | max angle |",
              "|---|---|---|---|---|---|---|"]
    for name in names:
        c, q = result.checks[name], result.qualities[name]
        lines.append(f"| {name} | {c.closure_max:.2e} | {c.closure_max_relative:.2e} | "
                     f"{'yes' if c.conforming else 'NO'} | {'yes' if c.oriented else 'NO'} | "
                     f"{q.min_angle:.2f}° | {q.max_angle:.2f}° |")
    if result.curved:
        lines += [""] + _curved_section(result)
    if result.adaptation is not None:
        shown = [p.name for p, _ in result.figures if p.name.endswith("_adaptation.png")]
        lines += [""] + adaptation_section(result.adaptation, shown[0] if shown else None,
                                           sites=centre_sites(cfg.elements))
    lines += ["", "Connectivity tables of the coarse mesh (the seed's I2E, B2E, In, Bn, Area): "
              + ", ".join(f"[{t}](coarse/{t})" for t in ("I2E.txt", "B2E.txt", "In.txt", "Bn.txt", "Area.txt"))
              + ". The Gmsh model: [coarse.geo](coarse.geo).", ""]
    if result.smoothing:
        lines += _smoothing_section(result, spots[0], cfg.study)
    return "\n".join(lines + report_end(result, cfg.source))


def _curved_section(result: StudyResult) -> list[str]:
    """The curved copies: how they were made and their verification rows."""
    first = next(iter(result.curved.values()))
    q = first.order
    lines = [f"## Curved meshes (order {q})", "",
             f"The coarse and local meshes curved to order {q} (`airfoilmesh curve -q {q}`): the elements with a face "
             f"on an airfoil are of order {q}, the nodes of their wall edges on the element's spline, the others stay "
             "of order 1; det J > 0 is certified in every curved element (Bernstein coefficients of det J). The "
             "closure of a curved element is the sum over its faces of the integral of n ds; its areas are "
             "integrals of det J, and they add up to the area the curved boundary encloses.", "",
             f"| file | elements | of order {q} | fixed | max closure | max closure / perimeter | min det J | "
             "min scaled Jacobian | wall nodes: max distance | area: elements vs boundary | verified |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, r in result.curved.items():
        c = result.checks[name]
        k = c.curved
        wall = "not checked" if k.wall is None else f"{k.wall.max_distance:.1e}"
        lines.append(f"| [{name}.gri]({name}.gri) | {r.mesh.n_elements} | {len(r.mesh.element_groups[0])} | "
                     f"{r.fixed} | {c.closure_max:.2e} | {c.closure_max_relative:.2e} | {k.min_detj:.3e} | "
                     f"{k.min_scaled_jacobian:.3f} | {wall} | {k.area_relative:.1e} | "
                     f"{'yes' if c.ok else 'NO'} |")
    return lines


def _is_report_run(cfg: Config) -> bool:
    """Whether the run is the report's ([R11]): its three-element airfoil, meshed at its coarse count."""
    preset = three_element()
    return (cfg.spec.elements == PRESET_ELEMENTS and len(cfg.elements) == len(preset)
            and all(a.points.shape == b.points.shape and np.array_equal(a.points, b.points)
                    for a, b in zip(cfg.elements, preset)))


def _table_1(cfg: Config, result: StudyResult, names) -> list[str]:
    """Table 1 from the counts read back from the files, beside the report's ([R11]) for the report's run."""
    coarse = result.counts["coarse"]
    target = cfg.spec.elements
    lines = [f"Counts read back from the files as written. The coarse mesh has {coarse:,} elements"
             + (f" (asked for {target:,} ± {cfg.spec.tolerance:.0%})." if target else " (sizes as given).")]
    beside = _is_report_run(cfg)
    if beside:
        lines += ["", "| mesh | file | elements | seed | ours / seed | ratio to previous |",
                  "|---|---|---|---|---|---|"]
    else:
        lines += ["", "| mesh | file | elements | ratio to previous |", "|---|---|---|---|"]
    prev = None
    for name in names:
        n = result.counts[name]
        ratio = f"{n / prev:.4f}" if prev else ""
        row = f"| {name} | [{name}.gri]({name}.gri) | {n} |"
        if beside:
            theirs = SEED_TABLE_1.get(name)
            row += f" {theirs} | {n / theirs:.3f} ({n / theirs - 1:+.1%}) |" if theirs else " — | — |"
        lines.append(f"{row} {ratio} |")
        prev = n
    if not beside:
        lines += ["", "The seed's Table 1 (" + ", ".join(f"{v:,}" for v in SEED_TABLE_1.values())
                  + f") is for its three-element airfoil meshed at {PRESET_ELEMENTS:,} elements; this run is "
                  "not that, so it is not set beside it."]
    return lines


#: When the larger omega is "markedly" more anisotropic than the smaller: its largest aspect ratio is this
#: many times larger, or its smallest angle this many degrees smaller.
_MARKED_ASPECT, _MARKED_ANGLE = 1.25, 5.0


def _smoothing_section(result: StudyResult, spot: Spot, study) -> list[str]:
    """ω = omega_compare against ω = omega at the first spot, with the numbers and what they show."""
    rows = result.smoothing
    big, small = rows[-2], rows[-1]
    shown = any(path.name == "fig04_omega.png" for path, _ in result.figures)
    lines = [f"## Smoothing at {spot.name}: {big.label} against {small.label}", "",
             "The seed smoothed with ω = 0.1 after local refinement and also showed ω = 0.25 at its first spot, "
             "the slat leading edge (its Fig. 4), where it found \"highly anisotropic elements in the region "
             "of refinement for higher values of ω\". Here are the elements whose centroid lies in the spot "
             f"(r = {spot.r:g}) after the same refinement smoothed with each ω"
             + (" ([fig04_omega.png](fig04_omega.png))" if shown else "") + ":", "",
             "| mesh | elements in the spot | max aspect ratio | mean aspect ratio | smallest angle |",
             "|---|---|---|---|---|"]
    lines += [f"| {r.label} | {r.elements} | {r.max_aspect_ratio:.3f} | {r.mean_aspect_ratio:.3f} | "
              f"{r.min_angle:.2f}° |" for r in rows]
    numbers = (f"the largest aspect ratio (R / 2r, 1 = equilateral) is {big.max_aspect_ratio:.3f} against "
               f"{small.max_aspect_ratio:.3f} ({big.max_aspect_ratio / small.max_aspect_ratio - 1:+.1%}), the "
               f"smallest angle {big.min_angle:.2f}° against {small.min_angle:.2f}°, and the mean aspect ratio "
               f"{big.mean_aspect_ratio:.3f} against {small.mean_aspect_ratio:.3f}")
    marked = (big.max_aspect_ratio > _MARKED_ASPECT * small.max_aspect_ratio
              or big.min_angle < small.min_angle - _MARKED_ANGLE)
    if marked:
        verdict = (f"Here too {big.label} is markedly more anisotropic than {small.label}, as the seed found: "
                   f"{numbers}.")
    else:
        average = "more" if big.mean_aspect_ratio < small.mean_aspect_ratio else "less"
        verdict = (f"Here {big.label} is not markedly more anisotropic than {small.label}: {numbers}; the "
                   f"average element is {average} isotropic with the larger ω. This differs from the seed's "
                   "\"highly anisotropic\" elements. Our smoothing moves only the nodes the refinement made, "
                   "and reduces any move that would turn an element over.")
    unsmoothed = [r for r in rows if r.label.startswith("ω = 0 ")]
    if unsmoothed:
        u, coarse = unsmoothed[0], rows[0]
        verdict += (f" Without smoothing the smallest angle is {u.min_angle:.2f}° (coarse mesh "
                    f"{coarse.min_angle:.2f}°) and the largest aspect ratio {u.max_aspect_ratio:.3f}")
        if abs(u.min_angle - small.min_angle) < _MARKED_ANGLE:
            already = abs(coarse.min_angle - u.min_angle) < 1.0
            maker = "the coarse mesh already has" if already else "the refinement makes"
            verdict += f": smoothing hardly changes the worst element, which {maker}."
        else:
            verdict += "."
    return lines + ["", verdict, ""]
