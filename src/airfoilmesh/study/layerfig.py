"""The figure of a layer mesh's first-cell heights along each wall against their target (``quality --layer-plot``,
the viscous study)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from ..errors import InputError
from .canvas import DPI, check_output, finish, new_figure
from .draw import palette
from .layout import legend_height, place, suptitle, text_block, x_band

__all__ = ["first_height_figure", "MEASURED_GID", "TARGET_GID", "BAND_GID"]

#: The gids of the measured first heights (one line per surface and level), of the targets' lines and of their
#: bands of +-5 % (the issue's tolerance on the median).
MEASURED_GID, TARGET_GID, BAND_GID = "first-height", "first-height-target", "first-height-band"


def _sides(w) -> list[tuple[str, np.ndarray]]:
    """(label, faces in order of x) of the wall's upper and lower sides (the domain above or below the face)."""
    upper = np.asarray(w.upper if w.upper is not None else np.ones(len(w.first_height), bool))
    x = w.midpoints[:, 0] if w.midpoints is not None else np.arange(len(w.first_height), dtype=np.float64)
    out = []
    for label, pick in (("upper", upper), ("lower", ~upper)):
        idx = np.flatnonzero(pick)
        if idx.size:
            out.append((label, idx[np.argsort(x[idx], kind="stable")]))
    return out


def _log_axis(ax, reports, group: str) -> None:
    """A log y axis spanning the group's heights and targets, at least a factor 4, ticked at 1, 2, 3 and 5 times
    powers of ten (the heights of a y+ = 1 mesh lie within one decade)."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    values = [v for _, r in reports if group in r.walls
              for v in (*r.walls[group].first_height, r.walls[group].target) if v is not None and v > 0]
    lo, hi = (min(values), max(values)) if values else (1e-6, 1e-5)
    if hi / lo < 4.0:
        mid = np.sqrt(lo * hi)
        lo, hi = mid / 2.0, mid * 2.0
    ax.set_yscale("log")
    ax.set_ylim(lo / 1.25, hi * 1.25)
    ax.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 3.0, 5.0)))
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:.0e}".replace("e-0", "e-")))
    ax.yaxis.set_minor_formatter(NullFormatter())


def first_height_figure(reports: Sequence[tuple[str, Any]], path: str | os.PathLike | None,
                        title: str | None = None, dpi: int = DPI) -> Path | Figure:
    """Write the first-cell height along each wall group (one panel each) of one or more layer meshes, against
    their targets.

    Parameters
    ----------
    reports : sequence of (label, LayerReport)
        The meshes' :func:`~airfoilmesh.mesh_quality.layer_report` (with ``midpoints``), e.g. one per uniform
        level; the groups of the first are drawn.
    path, dpi
        As :func:`~.figures.mesh_figure`.
    title : str, optional
        Default: "First-cell height along the walls".

    Returns
    -------
    pathlib.Path or matplotlib.figure.Figure
        Per level and side a line of gid :data:`MEASURED_GID` (x of the faces' midpoints, their first heights),
        per level with a target a dotted line of gid :data:`TARGET_GID` at the target and a band of gid
        :data:`BAND_GID` of +-5 % round it; y on a log scale.
    """
    reports = list(reports)
    if not reports or not reports[0][1].walls:
        raise InputError("first-height figure: expected at least one layer report with a wall group")
    check_output(path)
    groups = list(reports[0][1].walls)
    heading = title or "First-cell height along the walls"
    colours = palette([label for label, _ in reports])
    entries = 2 * len(reports) + sum(1 for _, r in reports if any(w.target is not None for w in r.walls.values()))
    width, panel_h = 8.0, 2.6
    top = text_block(heading, "large", 8.0) + text_block("axes title", "medium", 4.0)
    gap = x_band() + text_block("axes title", "medium", 4.0)
    below = x_band() + legend_height(entries, 3, False)
    fig = new_figure(width, top + len(groups) * panel_h + (len(groups) - 1) * gap + below, dpi)
    axes = place(fig, len(groups), 1, (width - 1.3, panel_h), 1.05, top, 0.0, gap)
    handles: dict[str, Any] = {}
    for ax, group in zip(axes, groups):
        for label, report in reports:
            w = report.walls.get(group)
            if w is None:
                continue
            x = w.midpoints[:, 0] if w.midpoints is not None else np.arange(len(w.first_height), dtype=np.float64)
            for side, idx in _sides(w):
                (line,) = ax.plot(x[idx], w.first_height[idx], "-" if side == "upper" else "--", color=colours[label],
                                  linewidth=1.0, marker="." if len(idx) < 400 else None, markersize=3)
                line.set_gid(MEASURED_GID)
                handles.setdefault(f"{label}: {side} side", line)
            if w.target is not None:
                target = ax.axhline(w.target, color=colours[label], linestyle=":", linewidth=1.6, alpha=0.8)
                target.set_gid(TARGET_GID)
                band = ax.axhspan(0.95 * w.target, 1.05 * w.target, color=colours[label], alpha=0.1, linewidth=0)
                band.set_gid(BAND_GID)
                handles.setdefault(f"{label}: target {w.target:.3g}", target)
        _log_axis(ax, reports, group)
        ax.set_xlabel("x of the wall face's midpoint")
        ax.set_ylabel("first-cell height")
        ax.grid(True, which="both", alpha=0.25)
        ax.set_title(group, y=1.0)
    fig.legend(list(handles.values()), list(handles), loc="lower center", ncols=3, fontsize="small",
               borderaxespad=0.4)
    suptitle(fig, heading)
    return finish(fig, path, dpi)
