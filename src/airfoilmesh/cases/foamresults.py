"""What an OpenFOAM (v1912) simpleFoam run of a case wrote: force coefficients, residuals, y+, patch fluxes, the
solver log's iterations and the failed checks of ``log.checkMesh``.

The function objects write ``postProcessing/<name>/<start time>/<file>.dat``, a table whose last ``#`` line names
its tab-separated columns; a restarted run writes a folder of its own, the latest of which is read.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..formats.common import FormatError

__all__ = ["force_coeffs", "residuals", "fluxes", "yplus", "checkmesh_failures", "solver_log", "SolverLog",
           "read_table", "postprocessing_file", "FORCE_FILES"]

#: The forceCoeffs output by release: ``coefficient.dat`` (ESI v1906 and later, so v1912), ``forceCoeffs.dat``
#: (OpenFOAM.org, and ESI before v1906).
FORCE_FILES = ("coefficient.dat", "forceCoeffs.dat")


def read_table(path: str | os.PathLike) -> tuple[list[str], list[list[str]]]:
    """The column names (the last ``#`` line before the rows, tab separated) and the rows (white-space split) of
    a postProcessing ``.dat`` file.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> p = pathlib.Path(tempfile.mkdtemp(), "t.dat")
    >>> _ = p.write_text("# Forces\\n# Time\\tCd\\tCl\\n1\\t0.5\\t1.2\\n2\\t0.4\\t1.1\\n")
    >>> read_table(p)
    (['Time', 'Cd', 'Cl'], [['1', '0.5', '1.2'], ['2', '0.4', '1.1']])
    """
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise FormatError(path, None, f"cannot read the table: {getattr(exc, 'strerror', None) or exc}") from None
    header: list[str] = []
    rows = []
    for line in text.splitlines():
        if line.startswith("#"):
            if not rows:
                header = [c.strip() for c in line[1:].split("\t") if c.strip()]
        elif line.strip():
            rows.append(line.split())
    return header, rows


def postprocessing_file(case: str | os.PathLike, function: str, names: tuple[str, ...]) -> Path:
    """``case/postProcessing/<function>/<latest start time>/<name>``, the first of ``names`` that exists."""
    folder = Path(case) / "postProcessing" / function
    times = []
    if folder.is_dir():
        for d in folder.iterdir():
            try:
                times.append((float(d.name), d))
            except ValueError:
                continue
    for _, d in sorted(times, reverse=True):
        for name in names:
            if (d / name).is_file():
                return d / name
    raise FormatError(folder, None, f"no {' or '.join(names)} here; expected the output of the {function} function "
                                    "object (run the case first: ./Allrun)")


def _columns(path: Path, names: list[str], rows: list[list[str]]) -> dict[str, np.ndarray]:
    try:
        a = np.array([[float(v) for v in r[: len(names)]] for r in rows], dtype=np.float64).reshape(-1, len(names))
    except ValueError:
        raise FormatError(path, None, f"a row is not {len(names)} numbers; expected the columns "
                                      f"{', '.join(names)}") from None
    return {n: a[:, i] for i, n in enumerate(names)}


def force_coeffs(case: str | os.PathLike) -> dict[str, np.ndarray]:
    """The forceCoeffs columns by name (``Time``, ``Cd``, ``Cs``, ``Cl``, ``CmRoll``, ``CmPitch``, ...), one value
    per iteration. With the case's ``pitchAxis (0 0 -1)``, ``CmPitch`` is positive nose up."""
    path = postprocessing_file(case, "forceCoeffs", FORCE_FILES)
    header, rows = read_table(path)
    return _columns(path, header, rows)


def residuals(case: str | os.PathLike) -> dict[str, np.ndarray]:
    """The initial residual of each solved component per iteration (``Ux``, ``Uy``, ``p``, ``nuTilda``, ...), with
    ``Time``, from the solverInfo function object (``residuals``)."""
    path = postprocessing_file(case, "residuals", ("solverInfo.dat", "residuals.dat"))
    header, rows = read_table(path)
    keep = [i for i, h in enumerate(header) if i == 0 or h.endswith("_initial")]
    try:
        table = np.array([[float(r[i]) for i in keep] for r in rows], dtype=np.float64).reshape(-1, len(keep))
    except (ValueError, IndexError):
        raise FormatError(path, None, "a row does not hold the initial residuals its header names") from None
    names = ["Time"] + [header[i].removesuffix("_initial") for i in keep[1:]]
    return {n: table[:, k] for k, n in enumerate(names)}


def fluxes(case: str | os.PathLike) -> dict[str, float]:
    """The last ``sum(phi)`` of each ``flux_<patch>`` function object, by patch (positive out of the domain)."""
    out = {}
    root = Path(case) / "postProcessing"
    for d in sorted(root.glob("flux_*")) if root.is_dir() else []:
        path = postprocessing_file(case, d.name, ("surfaceFieldValue.dat",))
        _, rows = read_table(path)
        if rows:
            out[d.name.removeprefix("flux_")] = float(rows[-1][1])
    return out


def yplus(case: str | os.PathLike) -> dict[str, tuple[float, float, float]]:
    """(min, max, average) y+ of each wall patch at the last time the yPlus function object wrote."""
    path = postprocessing_file(case, "yPlus", ("yPlus.dat",))
    _, rows = read_table(path)
    if not rows:
        return {}
    last = rows[-1][0]
    try:
        return {r[1]: (float(r[2]), float(r[3]), float(r[4])) for r in rows if r[0] == last}
    except (ValueError, IndexError):
        raise FormatError(path, None, "a row is not 'time patch min max average'") from None


def checkmesh_failures(log: str) -> list[str]:
    """The failed checks of a checkMesh log (its text): every line with ``***``, and a line saying so when the log
    does not end with ``Mesh OK.`` (checkMesh exits 0 even when checks fail).

    Examples
    --------
    >>> checkmesh_failures("    Mesh non-orthogonality Max: 33.2 average: 8.1\\n    Mesh OK.\\n")
    []
    >>> checkmesh_failures(" ***Error in coupled point location: 28 faces\\nFailed 1 mesh checks.\\n")
    ['***Error in coupled point location: 28 faces', "checkMesh did not report 'Mesh OK.'"]
    """
    bad = [line.strip() for line in log.splitlines() if "***" in line]
    if "Mesh OK." not in log:
        bad.append("checkMesh did not report 'Mesh OK.'")
    return bad


@dataclass(frozen=True)
class SolverLog:
    """From a solver log: the last iteration, whether SIMPLE converged, execution and clock time (s)."""

    iterations: int
    converged: bool
    execution_time: float
    clock_time: float


def solver_log(case: str | os.PathLike, log: str = "log.simpleFoam") -> SolverLog:
    """What ``case/log`` (simpleFoam's output, as Allrun writes it) says about the run."""
    path = Path(case) / log
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise FormatError(path, None, f"cannot read the log: {getattr(exc, 'strerror', None) or exc}") from None
    steps = re.findall(r"^Time = (\S+)", text, flags=re.M)
    times = re.findall(r"ExecutionTime = (\S+) s\s+ClockTime = (\S+) s", text)
    if not steps or not times:
        raise FormatError(path, None, "no 'Time =' and 'ExecutionTime' lines; expected a solver's log")
    return SolverLog(int(float(steps[-1])), "SIMPLE solution converged" in text, float(times[-1][0]),
                     float(times[-1][1]))
