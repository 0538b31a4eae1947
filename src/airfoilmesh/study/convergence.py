"""The grid-convergence figure of ``airfoilmesh validate``: Cl and Cd per angle against the cell size, with the
extrapolated value at h = 0 and the published reference beside."""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from matplotlib.figure import Figure

from .canvas import DPI, check_output, finish, new_figure

__all__ = ["convergence_figure"]


def convergence_figure(runs: Sequence[Any], convergence: Mapping[float, Mapping[str, Any]],
                       reference: Mapping[float, tuple[float, float]], path: str | os.PathLike | None,
                       title: str, dpi: int = DPI) -> Path | Figure:
    """Cl (top row) and Cd (bottom row) against h = cells^(-1/2), one column per angle of ``runs`` (objects with
    ``alpha``, ``cells``, ``cl``, ``cd``); the Richardson-extrapolated value of ``convergence[alpha]["Cl"]`` at
    h = 0 as an open circle and ``reference[alpha]`` (Cl, Cd) as a dashed line. Failed runs (NaN) are left out.

    Examples
    --------
    >>> from types import SimpleNamespace as Run
    >>> runs = [Run(alpha=10.0, cells=n, cl=1.09 - 10 / n, cd=0.0123 + 1 / n) for n in (1000, 4000, 16000)]
    >>> fig = convergence_figure(runs, {}, {10.0: (1.0909, 0.01231)}, None, "NACA 0012")
    >>> [ax.get_ylabel() for ax in fig.axes]
    ['Cl', 'Cd']
    """
    check_output(path)
    alphas = sorted({float(r.alpha) for r in runs})
    fig = new_figure(2.0 + 2.6 * len(alphas), 5.2, dpi)
    grid = fig.add_gridspec(2, len(alphas), left=0.17 if len(alphas) == 1 else 0.08, right=0.97, top=0.86,
                            bottom=0.11, hspace=0.32, wspace=0.38)
    for j, alpha in enumerate(alphas):
        rows = sorted((r for r in runs if float(r.alpha) == alpha and math.isfinite(r.cl)), key=lambda r: r.cells)
        h = [r.cells ** -0.5 for r in rows]
        for i, (name, key) in enumerate((("Cl", "cl"), ("Cd", "cd"))):
            ax = fig.add_subplot(grid[i, j])
            ax.plot(h, [getattr(r, key) for r in rows], "o-", color="tab:blue", label="airfoilmesh + simpleFoam")
            g = convergence.get(alpha, {}).get(name)
            if g is not None and g.extrapolated is not None:
                ax.plot([0.0], [g.extrapolated], "o", mfc="none", color="tab:blue",
                        label=f"extrapolated (order {g.order:.2f})")
            if alpha in reference:
                ax.axhline(reference[alpha][i], ls="--", color="k", lw=1, label="reference")
            ax.set_xlim(left=0.0)
            ax.set_xlabel("h = cells$^{-1/2}$")
            if j == 0:
                ax.set_ylabel(name)
            if i == 0:
                ax.set_title(f"α = {alpha:g}°", fontsize=10)
            ax.tick_params(labelsize=8)
    if fig.axes:
        fig.axes[0].legend(fontsize=7, loc="best")
    fig.suptitle(title, fontsize=11)
    return finish(fig, path, dpi)
