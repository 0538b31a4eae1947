"""``airfoilmesh validate``: a preset's mesh family run with simpleFoam and Spalart-Allmaras, against published
values.

``naca0012`` is the NASA Turbulence Modeling Resource's verification case (Re = 6e6, M = 0.15, alpha 0, 10 and
15 degrees; :data:`~.cases.gridconv.TMR_NACA0012_SA`): the viscous preset and its uniform refinements, Cl, Cd and
y+ per level, the observed order and the extrapolated value. ``three-element`` runs the built-in three-element
airfoil's family at Re = 1e6, 8 degrees, which has no published reference: its convergence is the result. How
the runs are set up and what the numbers mean: docs/guide/validate.md.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from .cases import Flow, grid_convergence, read_case_info, write_case
from .cases.foamresults import force_coeffs, solver_log, yplus
from .cases.foamrun import run_openfoam
from .cases.gridconv import TMR_NACA0012_SA, TMR_PAGES, GridConvergence, cell_size
from .errors import InputError, quote
from .formats.common import FormatError
from .formats.textio import atomic_write
from .mesh import Mesh

__all__ = ["VALIDATIONS", "ValidationRun", "Validation", "validate", "validation_table", "family_convergence"]

#: The validation cases: name -> (preset config, Reynolds number, Mach number, angles of attack in degrees).
VALIDATIONS = {
    "naca0012": ("naca0012", 6.0e6, 0.15, (0.0, 10.0, 15.0)),
    "three-element": ("three-element", 1.0e6, 0.15, (8.0,)),
}


#: A run is steady when the means of Cl and Cd over the two halves of its last :data:`WINDOW` iterations differ by
#: less than this, relative (Cl relative to max(|Cl|, 0.1)). On the finer levels the residuals fall below 1e-6
#: while Cd still drifts by percents, so every run goes its whole count and is judged by its forces.
STEADY = 1e-3
WINDOW = 500


@dataclass(frozen=True)
class ValidationRun:
    """One simpleFoam run: the level (0 the coarse mesh), its cells, the angle, the last Cl and Cd, the wall y+
    (largest average over the walls, largest maximum), the iterations, ``status`` ("steady": the forces settled,
    :data:`STEADY`; "drifting: ..." with their ranges; "failed": the solver stopped or diverged), its seconds."""

    level: int
    cells: int
    alpha: float
    cl: float
    cd: float
    yplus_average: float
    yplus_max: float
    iterations: int
    status: str
    seconds: float


@dataclass(frozen=True)
class Validation:
    """What :func:`validate` ran (``runs``) and the grid convergence of Cl and Cd per angle over the three finest
    levels (``convergence[alpha]["Cl"]``; empty below three levels)."""

    case: str
    reynolds: float
    mach: float
    runs: tuple[ValidationRun, ...]
    convergence: dict[float, dict[str, GridConvergence]] = field(default_factory=dict)


def _cells(mesh: Mesh) -> int:
    """The solver's cells: a layer quad is one cell, every other triangle one."""
    return mesh.n_elements - len(mesh.quads)


def _family(preset: str, levels: int, log: Callable[[str], None]) -> tuple[list[Mesh], dict]:
    from .config import preset_config
    from .generate import generate
    from .refine import refine_uniform

    cfg = preset_config(preset)
    gen = generate(cfg.elements, cfg.spec)
    meshes = [gen.mesh]
    for _ in range(1, levels):
        meshes.append(refine_uniform(meshes[-1], curves=gen.curves).mesh)
    log(f"meshes: {', '.join(f'{_cells(m):,}' for m in meshes)} cells")
    return meshes, gen.curves


def validate(case: str, folder: str | os.PathLike, *, levels: int = 3, alphas: Sequence[float] | None = None,
             iterations: int = 4000, log: Callable[[str], None] = print) -> Validation:
    """Run the family of validation ``case`` (a key of :data:`VALIDATIONS`) with simpleFoam and SA in ``folder``.

    Each level and angle is a case folder ``L<level>_a<alpha>`` (kept, with its logs); each runs ``iterations``
    iterations (the residuals do not stop it) and is judged by its forces (:data:`STEADY`). A finished run found
    there is read, or, when it still drifts after fewer iterations, continued to ``iterations``. Writes
    ``validation.md`` (:func:`validation_table`) and ``validation.png`` (Cl and Cd against the cell size). Needs
    OpenFOAM (FileNotFoundError otherwise).

    Raises
    ------
    InputError
        An unknown case, fewer than 1 or more than 4 levels.
    """
    if case not in VALIDATIONS:
        raise InputError(f"validation {quote(case)}; expected one of {', '.join(VALIDATIONS)}")
    if isinstance(levels, bool) or not isinstance(levels, int) or not 1 <= levels <= 4:
        raise InputError(f"levels = {quote(levels)}; expected 1 to 4 mesh levels")
    preset, reynolds, mach, default_alphas = VALIDATIONS[case]
    alphas = tuple(float(a) for a in (default_alphas if alphas is None else alphas))
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    meshes, curves = _family(preset, levels, log)
    runs = []
    for level, mesh in enumerate(meshes):
        for alpha in alphas:
            flow = Flow(mach=mach, reynolds=reynolds, alpha=alpha, model="spalart-allmaras", iterations=iterations,
                        wall="auto", residual=None)
            where = folder / f"L{level}_a{alpha:g}"
            source = f"{case} level {level}: {_cells(mesh)} cells"
            earlier = _earlier(where, source, flow)
            if earlier == "read":
                r = _result(where, level, _cells(mesh), alpha, math.nan, True)
            else:
                if earlier == "continue":  # from its last iteration (startFrom latestTime) to the new count
                    _extend(where, iterations)
                else:
                    write_case(mesh, where, flow=flow, curves=curves, force=True, source=source)
                start = time.perf_counter()
                done = run_openfoam(where, ["simpleFoam"], log="log.simpleFoam", timeout=None)
                r = _result(where, level, _cells(mesh), alpha, time.perf_counter() - start, done.returncode == 0)
            runs.append(r)
            took = "read from an earlier run" if math.isnan(r.seconds) else f"{r.seconds:.0f} s"
            log(f"level {level}, alpha {alpha:g}: Cl {r.cl:.4f}, Cd {r.cd:.5f}, y+ {r.yplus_average:.2f} "
                f"(max {r.yplus_max:.2f}), {r.iterations} iterations ({r.status}), {took}")
    out = Validation(case, reynolds, mach, tuple(runs), family_convergence(runs, alphas, levels))
    atomic_write(folder / "validation.md", validation_table(out))
    from .study.convergence import convergence_figure

    reference = {float(a): v["CFL3D"] for a, v in TMR_NACA0012_SA.items()} if case == "naca0012" else {}
    convergence_figure(out.runs, out.convergence, reference, folder / "validation.png",
                       f"{case}: Spalart-Allmaras, Re = {reynolds:.3g}" + (" (dashed: the TMR's CFL3D)" if reference
                                                                           else ""))
    return out


def _earlier(case: Path, source: str, flow: Flow) -> str | None:
    """What ``case`` already holds of this mesh and flow: "read" (a finished run of as many iterations or more,
    or of fewer that is steady), "continue" (a finished run of fewer that still drifts), or None (run it anew)."""
    try:
        info = read_case_info(case)
        log = (case / "log.simpleFoam").read_text()
        keys = ("alpha", "mach", "model", "residual")
        same = {k: info["flow"].get(k) for k in keys} == {k: getattr(flow, k) for k in keys}
        if not (info.get("mesh") == source and same and info["flow"].get("reynolds") == flow.re
                and log.rstrip().endswith("End")):
            return None
        if int(info["flow"]["iterations"]) >= flow.iterations or _steadiness(force_coeffs(case)) == "steady":
            return "read"
    except (InputError, OSError, UnicodeDecodeError, FormatError, KeyError, ValueError):
        return None
    return "continue"


def _extend(case: Path, iterations: int) -> None:
    """Set the case's end (and last write) to ``iterations``, in its controlDict and its case.json."""
    for entry in ("endTime", "writeInterval"):
        run_openfoam(case, ["foamDictionary", "system/controlDict", "-entry", entry, "-set", str(iterations)])
    info = read_case_info(case)
    info["flow"]["iterations"] = iterations
    atomic_write(case / "case.json", json.dumps(info, indent=1) + "\n")


def _steadiness(coeffs: dict) -> str:
    """"steady" when the means of Cl and Cd over the two halves of the last :data:`WINDOW` iterations differ by
    less than :data:`STEADY` (relative; a converged run's forces wander about their mean without drifting), else
    "drifting" with those relative changes."""
    drift = {}
    for name, floor in (("Cl", 0.1), ("Cd", 1e-12)):
        v = coeffs[name][-WINDOW:]
        half = len(v) // 2
        change = abs(float(v[half:].mean() - v[:half].mean())) if half else float("inf")
        drift[name] = change / max(abs(float(v[-1])), floor)
    if len(coeffs["Cl"]) >= WINDOW and max(drift.values()) < STEADY:
        return "steady"
    return f"drifting: Cl {drift['Cl']:.1e}, Cd {drift['Cd']:.1e} over the last {min(len(coeffs['Cl']), WINDOW)}"


def _result(case: Path, level: int, cells: int, alpha: float, seconds: float, ran: bool) -> ValidationRun:
    """The run's last values; a solver that stopped with an error (or with a non-finite or absurd force) gives
    NaN values and ``status`` "failed"."""
    run = solver_log(case)
    try:
        coeffs = force_coeffs(case)
        cl, cd = float(coeffs["Cl"][-1]), float(coeffs["Cd"][-1])
    except (FormatError, IndexError):  # stopped before the first forces were written
        cl = cd = math.nan
    walls = yplus(case) if ran else {}
    status = _steadiness(coeffs) if not math.isnan(cl) else "failed"
    if not ran or not (abs(cl) < 100 and abs(cd) < 100):
        cl = cd = math.nan
        status = "failed"
    return ValidationRun(level, cells, alpha, cl, cd, max((v[2] for v in walls.values()), default=math.nan),
                         max((v[1] for v in walls.values()), default=math.nan), run.iterations, status, seconds)


def family_convergence(runs: Sequence[ValidationRun], alphas: Sequence[float],
                       levels: int) -> dict[float, dict[str, GridConvergence]]:
    """Cl and Cd's grid convergence per angle over the three finest of ``levels`` levels; an angle with a run
    that is not steady (failed or drifting), or fewer than three levels, has none."""
    if levels < 3:
        return {}
    out = {}
    for alpha in alphas:
        rows = [r for r in runs if r.alpha == alpha][-3:]
        if any(r.status != "steady" for r in rows):  # an unfinished run's value is no level of a family
            continue
        h = [cell_size(r.cells) for r in rows]
        out[alpha] = {"Cl": grid_convergence(h, [r.cl for r in rows]), "Cd": grid_convergence(h, [r.cd for r in rows])}
    return out


def _number(v: float | None, digits: int) -> str:
    return "-" if v is None or not math.isfinite(v) else f"{v:.{digits}f}"


def validation_table(v: Validation) -> str:
    """The Markdown report of a :class:`Validation`: a row per run, the TMR's values beside (for ``naca0012``)
    and the observed order and extrapolated value per angle.

    Examples
    --------
    >>> run = ValidationRun(0, 10671, 10.0, 1.0538, 0.01713, 0.57, 1.65, 4000, "steady", 53.0)
    >>> validation_table(Validation("naca0012", 6e6, 0.15, (run,))).splitlines()[-1]
    '| 0 | 10,671 | 10 | 1.0538 | 0.01713 | 1.0909 | 0.01231 | 0.57 | 1.65 | 4000 (steady) |'
    """
    reference = TMR_NACA0012_SA if v.case == "naca0012" else {}
    lines = [f"# Validation: {v.case}, Spalart-Allmaras, Re = {v.reynolds:.3g}, M = {v.mach:g} (simpleFoam, "
             "incompressible)", ""]
    if reference:
        lines += [f"Reference: CFL3D on the 897x257 grid, {TMR_PAGES['validation']}", ""]
    lines += ["| level | cells | alpha | Cl | Cd | Cl TMR | Cd TMR | y+ avg | y+ max | iterations (status) |",
              "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in v.runs:
        ref = reference.get(int(r.alpha), {}).get("CFL3D") if float(r.alpha).is_integer() else None
        lines.append(f"| {r.level} | {r.cells:,} | {r.alpha:g} | {_number(r.cl, 4)} | {_number(r.cd, 5)} | "
                     f"{_number(ref[0] if ref else None, 4)} | {_number(ref[1] if ref else None, 5)} | "
                     f"{_number(r.yplus_average, 2)} | {_number(r.yplus_max, 2)} | {r.iterations} ({r.status}) |")
    if v.convergence:
        lines += ["", "| alpha | quantity | observed order | extrapolated | GCI fine | note |",
                  "|---:|---|---:|---:|---:|---|"]
        for alpha, conv in v.convergence.items():
            for name, g in conv.items():
                gci = None if g.gci_fine is None else 100 * g.gci_fine
                lines.append(f"| {alpha:g} | {name} | {_number(g.order, 2)} | {_number(g.extrapolated, 5)} | "
                             f"{_number(gci, 2)}{'' if gci is None else ' %'} | {g.note} |")
    return "\n".join(lines) + "\n"
