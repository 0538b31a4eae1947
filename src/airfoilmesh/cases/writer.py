"""``write_case``: a solver case folder from a mesh, built beside the target and renamed into place.

A case folder holds ``case.json`` (what it was made from and for: the roles, the flow, the y+ estimate); an
existing folder is replaced only when it is empty or such a case, else only with ``force``.
"""

from __future__ import annotations

import contextlib
import json
import os
import secrets
import shutil
import tempfile
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError, quote
from ..formats.textio import check_output_folder
from ..mesh import Mesh
from .flow import Flow
from .foamdicts import OPENFOAM_VERSION
from .roles import Reference, Roles, assign_roles, reference, wall_treatment, wall_yplus

__all__ = ["write_case", "write_cases", "CaseResult", "SOLVERS", "CASE_FILE", "FORMAT", "is_case",
           "check_case_folder", "read_case_info", "study_cases_check"]

SOLVERS = ("openfoam", "su2")
CASE_FILE = "case.json"
FORMAT = "airfoilmesh-case"


@dataclass(frozen=True)
class CaseResult:
    """What :func:`write_case` wrote: the folder, its files, the roles, the flow (its chord set), the reference
    element, the estimated y+ of the wall cells (one per wall face) and the wall treatment chosen."""

    folder: Path
    solver: str
    files: tuple[Path, ...]
    roles: Roles
    flow: Flow
    reference: Reference
    yplus: np.ndarray
    treatment: str

    def summary(self) -> str:
        """One line: the solver, the model and Reynolds number, the walls, the y+ estimate and the treatment."""
        yp = f"y+ {np.median(self.yplus):.3g} (median), {self.yplus.max():.3g} (max)" if len(self.yplus) else "no y+"
        return (f"{self.solver} case {self.folder}: {self.flow.model}, Re {self.flow.re:.4g}, alpha "
                f"{self.flow.alpha:g}; walls {', '.join(self.roles.walls)}; estimated {yp}; "
                f"{self.treatment if self.flow.turbulent else 'no wall treatment (not turbulent)'}")


def is_case(folder: str | os.PathLike) -> bool:
    """Whether ``folder`` holds a case airfoilmesh wrote (its ``case.json``)."""
    with contextlib.suppress(OSError, ValueError, AttributeError):
        return json.loads((Path(folder) / CASE_FILE).read_text()).get("format") == FORMAT
    return False


def check_case_folder(folder: str | os.PathLike, force: bool = False) -> Path:
    """``folder`` as a case's output: absent, empty, a case, or (with ``force``) any folder; else an InputError."""
    folder = check_output_folder(folder)
    if folder.is_dir() and not force and any(folder.iterdir()) and not is_case(folder):
        raise InputError(f"{folder}: the folder exists and is not an airfoilmesh case (no {CASE_FILE}); expected a "
                         "new or empty folder, or --force to write the case into it")
    return folder


def read_case_info(folder: str | os.PathLike) -> dict:
    """The ``case.json`` of a case folder (roles, flow, reference, y+, treatment) as a dict."""
    path = Path(folder) / CASE_FILE
    try:
        info = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise InputError(f"{path}: cannot read the case description: {exc}") from None
    if not isinstance(info, dict) or info.get("format") != FORMAT:
        raise InputError(f"{path}: not an airfoilmesh case description (expected \"format\": \"{FORMAT}\")")
    return info


def _info(result: CaseResult, source: str | None) -> str:
    flow = result.flow
    doc = {"format": FORMAT, "version": 1, "solver": result.solver, "mesh": source,
           "openfoam": OPENFOAM_VERSION if result.solver == "openfoam" else None,
           "roles": result.roles.to_dict(),
           "flow": {"mach": flow.mach, "reynolds": flow.re, "velocity": flow.speed, "viscosity": flow.nu,
                    "alpha": flow.alpha, "chord": flow.length, "depth": flow.depth, "model": flow.model,
                    "iterations": flow.iterations, "wall": flow.wall, "residual": flow.residual},
           "reference": {"group": result.reference.group, "chord": result.reference.chord,
                         "moment_point": result.reference.quarter_chord.tolist()},
           "yplus": {"median": float(np.median(result.yplus)) if len(result.yplus) else None,
                     "max": float(result.yplus.max()) if len(result.yplus) else None},
           "wall_treatment": result.treatment if flow.turbulent else None}
    return json.dumps(doc, indent=1) + "\n"


def _install(built: Path, target: Path) -> None:
    """Move every entry of ``built`` into ``target`` (created if needed), each replacing the entry of its name;
    the rest of ``target`` is left. Each entry is renamed into place, so none is ever half written."""
    if not target.exists():
        os.replace(built, target)
        return
    for entry in sorted(built.iterdir()):
        dest = target / entry.name
        old = None
        if dest.exists() or dest.is_symlink():
            old = Path(tempfile.mkdtemp(prefix=f".{entry.name}.old.", dir=target))
            os.replace(dest, old / entry.name)
        os.replace(entry, dest)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    built.rmdir()


def write_case(mesh: Mesh, folder: str | os.PathLike, solver: str = "openfoam", *, flow: Flow | None = None,
               walls: Iterable[str] | None = None, curves: Mapping | None = None, name: str = "mesh",
               force: bool = False, source: str | None = None) -> CaseResult:
    """Write a case for ``solver`` (``"openfoam"`` or ``"su2"``) of ``mesh`` into ``folder``.

    Parameters
    ----------
    flow : Flow, optional
        The flow (default ``Flow()``); a ``chord`` of None becomes the chord of the largest wall.
    walls, curves : optional
        The wall groups, or the geometry whose groups are the walls (:func:`~.roles.assign_roles`).
    name : str
        The SU2 files' name (``NAME.su2``, ``NAME.cfg``).
    force : bool
        Write into an existing folder that is not a case (its other files are kept).
    source : str, optional
        Where the mesh came from, recorded in ``case.json``.

    Raises
    ------
    InputError
        An unknown solver, no wall group, a folder that is not a case (without ``force``), or what the solver's
        writer refuses; nothing is written then.
    """
    if solver not in SOLVERS:
        raise InputError(f"solver {quote(solver)}; expected one of {', '.join(SOLVERS)}")
    flow = flow or Flow()
    folder = check_case_folder(folder, force)
    where = f"{source}: " if source else ""
    roles = assign_roles(mesh, walls=walls, curves=curves, alpha=flow.alpha, where=where)
    ref = reference(mesh, roles.walls, curves)
    if flow.chord is None:
        flow = flow.replace(chord=ref.chord)
    yplus = wall_yplus(mesh, roles.walls, flow)
    treatment = wall_treatment(yplus, flow.wall)
    folder.parent.mkdir(parents=True, exist_ok=True)
    built = _new_folder(folder.parent, folder.name)
    try:
        if solver == "openfoam":
            from .openfoam import write_openfoam_case

            files = write_openfoam_case(mesh, built, flow, roles, ref.quarter_chord, treatment)
        else:
            from .su2 import write_su2_case

            files = write_su2_case(mesh, built, name, flow, roles, ref.quarter_chord)
        result = CaseResult(folder, solver, (), roles, flow, ref, yplus, treatment)
        (built / CASE_FILE).write_text(_info(result, source))
        files = [*files, built / CASE_FILE]
        _install(built, folder)
    except BaseException:
        shutil.rmtree(built, ignore_errors=True)
        raise
    final = tuple(folder / Path(f).relative_to(built) for f in files)
    return CaseResult(folder, solver, final, roles, flow, ref, yplus, treatment)


def _new_folder(parent: Path, name: str) -> Path:
    """A new empty folder ``.NAME.<random>.tmp`` in ``parent``, with the usual permissions (the umask's)."""
    while True:
        path = parent / f".{name}.{secrets.token_hex(4)}.tmp"
        with contextlib.suppress(FileExistsError):
            path.mkdir()
            return path


def write_cases(meshes: Mapping[str, Mesh], folder: str | os.PathLike, solver: str = "openfoam", *,
                flow: Flow | None = None, curves: Mapping | None = None) -> dict[str, CaseResult]:
    """A case per mesh, each in ``folder / f"{name}-{solver}"`` (what ``airfoilmesh run --case`` writes)."""
    folder = Path(folder)
    return {name: write_case(mesh, folder / f"{name}-{solver}", solver, flow=flow, curves=curves, name=name,
                             source=f"{name}.gri") for name, mesh in meshes.items()}


def study_cases_check(folder: str | os.PathLike, names: Iterable[str], solver: str | None) -> int:
    """Before a study computes: check ``solver`` and each case folder ``run --case`` will write (InputError if
    one is refused); the number of progress steps this adds (0 without a solver)."""
    if solver is None:
        return 0
    if solver not in SOLVERS:
        raise InputError(f"--case {quote(solver)}; expected one of {', '.join(SOLVERS)}")
    for name in names:
        check_case_folder(Path(folder) / f"{name}-{solver}")
    return 1
