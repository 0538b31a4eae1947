"""The figures, one function each (docs/reference.md [R12]); the layout of several mesh panels is shared.

A ``*_figure`` function writes its image atomically to ``path`` and returns the path, or returns the unsaved
:class:`~matplotlib.figure.Figure` when ``path`` is None, so that what it shows can be inspected.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure

from ..errors import InputError
from ..mesh import Mesh
from .canvas import DPI, check_output, finish, new_figure
from .draw import (
    CIRCLE_LABEL,
    MESH_GID,
    bounds,
    draw_airfoil_sampling,
    draw_circles,
    draw_mesh,
    group_palette,
    groups_in_view,
    palette,
)
from .edges import Window, check_window
from .layout import (
    FittedTicks,
    fitted_ticks,
    legend_height,
    max_aspect,
    place,
    side_legend_width,
    style_axes,
    suptitle,
    text_block,
    widened,
    x_band,
    x_label_width,
    y_band,
)

__all__ = ["mesh_figure", "compare_figure", "grid_figure", "sampling_figure", "histogram_figure", "quality_figure",
           "field_figure", "projection_figure", "relabel"]


def _describe(mesh: Mesh, window: Window | None) -> str:
    text = f"{mesh.n_elements:,} elements, {mesh.n_nodes:,} nodes"
    if window is not None:
        x0, x1, y0, y1 = window
        text += f"\nx/c [{x0:.4g}, {x1:.4g}], y/c [{y0:.4g}, {y1:.4g}]"
    return text


def _figure_legend(fig: Figure, axes) -> None:
    """One legend for the whole figure below the panels: each boundary group in view once (and the refinement
    circle, when drawn, last)."""
    handles: dict[str, Any] = {}
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(lab, h)
    if CIRCLE_LABEL in handles:
        handles[CIRCLE_LABEL] = handles.pop(CIRCLE_LABEL)
    if handles:
        title = "boundary groups" if CIRCLE_LABEL not in handles else None
        fig.legend(list(handles.values()), list(handles), loc="lower center", ncols=min(len(handles), 7),
                   fontsize="small", title=title, title_fontsize="small", borderaxespad=0.4)


def _windows(window: Any, n: int) -> list[Window | None]:
    """One window per panel: None, one shared window, or a sequence of n windows (None entries allowed)."""
    if window is None:
        return [None] * n
    if not isinstance(window, (Sequence, np.ndarray)):
        raise InputError(f"window {window!r}: expected (x0, x1, y0, y1) or one such window per panel")
    if len(window) == 4 and all(np.isscalar(v) for v in window):
        w = check_window(window)
        return [w] * n
    if len(window) != n:
        raise InputError(f"{len(window)} windows for {n} panels; expected one window or one per panel")
    return [None if w is None else check_window(w) for w in window]


def _panels(meshes: Sequence[Mesh], labels: Sequence[str]) -> tuple[list[Mesh], list[str]]:
    """The meshes and their labels as lists, one label per mesh (at least one mesh), else InputError."""
    meshes, labels = list(meshes), [str(s) for s in labels]
    if not meshes or len(labels) != len(meshes):
        raise InputError(f"{len(meshes)} meshes and {len(labels)} labels; expected one label per mesh (>= 1)")
    return meshes, labels


def mesh_figure(
    mesh: Mesh,
    path: str | os.PathLike | None,
    window: Any = None,
    title: str | None = None,
    groups: bool | Sequence[str] = True,
    dpi: int = DPI,
    linewidth: float | None = None,
    *,
    circles: Any = None,
) -> Path | Figure:
    """Write a figure of one mesh, whole or in a window, 8 in wide (docs/reference.md [R12], Figs. 2-3).

    Parameters
    ----------
    mesh : Mesh
    path : str, os.PathLike or None
        The image (.png, .pdf or .svg), written atomically; None returns the Figure unsaved.
    window : (x0, x1, y0, y1), optional
        The view (default: the whole mesh); a bad one, like a bad dpi or path, raises InputError.
    title, groups, dpi, linewidth
        The heading (default "Whole mesh" or "Mesh close-up"), the resolution, and as :func:`~.draw.draw_mesh`.
    circles : sequence of (x, y, r), optional
        Refinement circles to draw (:func:`~.draw.draw_circles`), listed in the legend.

    Returns
    -------
    pathlib.Path or matplotlib.figure.Figure

    Examples
    --------
    >>> import tempfile
    >>> m = Mesh([[0, 0], [1, 0], [1, 1], [0, 1]], [[0, 1, 2], [0, 2, 3]], {"Wall": [[0, 1], [1, 2], [2, 3], [3, 0]]})
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     print(mesh_figure(m, Path(tmp) / "square.png").name)
    square.png
    """
    w = None if window is None else check_window(window)
    check_output(path)
    view = w if w is not None else bounds([mesh])
    heading = title if title is not None else ("Whole mesh" if w is None else "Mesh close-up")
    caption = _describe(mesh, w)
    width = 8.0
    label = x_label_width([view], 5.0)  # an x tick label may sit on either edge of the panel
    left = max(y_band([view], 4.0), label / 2 + 0.05)
    extra = [CIRCLE_LABEL] if circles is not None and len(circles) else []

    def right(names):
        return side_legend_width(names + extra, "boundary groups") if names + extra else max(0.3, label / 2 + 0.05)

    shown = groups_in_view(mesh, w, groups)
    panel_w = width - left - right(shown)
    panel_h = float(np.clip(panel_w * max_aspect([view]), 1.6, 4.6))  # a tall window narrows the box instead
    shown = groups_in_view(mesh, w, groups, scale=_points_per_unit(view, panel_w, panel_h))
    panel_w = width - left - right(shown)  # a smaller legend: a wider panel, still showing those groups
    panel_h = float(np.clip(panel_w * max_aspect([view]), 1.6, 4.6))
    top = text_block(heading, "large", 8.0) + text_block(caption, "small", 8.0)
    fig = new_figure(width, top + panel_h + x_band() + 0.1, dpi)
    (ax,) = place(fig, 1, 1, (panel_w, panel_h), left, top, 0.0, 0.0)
    draw_mesh(ax, mesh, window=w, groups=shown, linewidth=linewidth, legend=False)
    if extra:
        draw_circles(ax, circles)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize="small",
                  title="boundary groups" if not extra else None, title_fontsize="small", borderaxespad=0.0)
    ax.set_title(caption, fontsize="small", y=1.0)
    suptitle(fig, heading)
    return finish(fig, path, dpi)


def _points_per_unit(view: Window, panel_w: float, panel_h: float) -> float:
    """Points per unit length of a panel ``panel_w`` x ``panel_h`` inches showing ``view`` at equal aspect."""
    x0, x1, y0, y1 = view
    return 72.0 * min(panel_w / (x1 - x0), panel_h / (y1 - y0))


def compare_figure(
    meshes: Sequence[Mesh],
    labels: Sequence[str],
    path: str | os.PathLike | None,
    window: Any = None,
    title: str | None = None,
    groups: bool | Sequence[str] = True,
    dpi: int = DPI,
    *,
    circles: Any = None,
    element_values: Sequence[Any] | None = None,
    value_label: str = "value",
) -> Path | Figure:
    """Write meshes side by side in one window (before and after; docs/reference.md [R10]: two omegas).

    Parameters
    ----------
    meshes, labels : sequence of Mesh, sequence of str
        One panel each, left to right (1 to 4 fit well), and a label for each, e.g. ``["before", "after"]``.
    path, title, groups, dpi
        As :func:`mesh_figure` (default title: the labels joined by "vs"); one legend below the panels.
    window : (x0, x1, y0, y1), optional
        The view of every panel (default: all the meshes).
    circles : sequence of (x, y, r), optional
        Refinement circles drawn on every panel (:func:`~.draw.draw_circles`).
    element_values, value_label : optional
        One (M,) array per mesh (e.g. aspect ratios) to colour its elements by, on one scale with a colour bar
        named ``value_label``.

    Returns
    -------
    pathlib.Path or matplotlib.figure.Figure

    Examples
    --------
    >>> m = Mesh([[0, 0], [1, 0], [1, 1], [0, 1]], [[0, 1, 2], [0, 2, 3]], {"Wall": [[0, 1], [1, 2], [2, 3], [3, 0]]})
    >>> [ax.get_title().splitlines()[0] for ax in compare_figure([m, m], ["before", "after"], None).axes]
    ['before', 'after']
    """
    meshes, labels = _panels(meshes, labels)
    w = check_window(window) if window is not None else bounds(meshes)
    check_output(path)
    n = len(meshes)
    x0, x1, y0, y1 = w
    heading = ((title if title is not None else " vs ".join(labels))
               + f"\nx/c [{x0:.4g}, {x1:.4g}], y/c [{y0:.4g}, {y1:.4g}]")
    captions = [f"{label}\n{_describe(mesh, None)}" for label, mesh in zip(labels, meshes)]
    fig = _mesh_panels(meshes, [w] * n, captions, heading, n, groups, dpi, min(6.0 * n, 18.0), (1.5, 6.0),
                       share=True, circles=circles, values=_values(element_values, n), value_label=value_label)
    return finish(fig, path, dpi)


def _values(values: Sequence[Any] | None, n: int) -> list[Any] | None:
    """The per-panel element values (None: none), one array (or None) per panel, else InputError."""
    if values is None:
        return None
    values = list(values)
    if len(values) != n:
        raise InputError(f"{len(values)} element_values for {n} panels; expected one array (or None) per panel")
    return values


def grid_figure(
    meshes: Sequence[Mesh],
    labels: Sequence[str],
    path: str | os.PathLike | None,
    window: Any = None,
    title: str | None = None,
    ncols: int | None = None,
    groups: bool | Sequence[str] = True,
    dpi: int = DPI,
    *,
    circles: Any = None,
    element_values: Sequence[Any] | None = None,
    value_label: str = "value",
) -> Path | Figure:
    """Write a grid of mesh panels, each in its own window (docs/reference.md [R12], Figs. 9-14).

    Parameters
    ----------
    meshes : sequence of Mesh
        One panel each, row by row; a mesh may appear more than once (in different windows).
    labels : sequence of str
        A label per panel.
    path, title, groups, dpi
        As :func:`mesh_figure` (default title: "n meshes"); one legend below the panels.
    window : (x0, x1, y0, y1), or a sequence of those (None: a whole mesh), optional
        One window for every panel, or one per panel (e.g. four spots after levels 1 and 2, ``ncols=2``).
    ncols : int, optional
        Panels per row (default: up to 3).
    circles, element_values, value_label : optional
        As :func:`compare_figure`.

    Returns
    -------
    pathlib.Path or matplotlib.figure.Figure
    """
    meshes, labels = _panels(meshes, labels)
    n = len(meshes)
    if ncols is None:
        ncols = min(n, 3)
    if not (isinstance(ncols, (int, np.integer)) and ncols >= 1):
        raise InputError(f"ncols {ncols!r}: expected a positive integer")
    ncols = min(int(ncols), n)
    windows = _windows(window, n)
    check_output(path)
    captions = [f"{label}\n{_describe(mesh, w)}" for label, mesh, w in zip(labels, meshes, windows)]
    heading = title if title is not None else f"{n} meshes"
    fig = _mesh_panels(meshes, windows, captions, heading, ncols, groups, dpi, min(4.8 * ncols, 18.0),
                       (1.2, 6.0), share=False, circles=circles, values=_values(element_values, n),
                       value_label=value_label)
    return finish(fig, path, dpi)


def _mesh_panels(meshes: Sequence[Mesh], windows: Sequence[Window | None], captions: Sequence[str],
                 heading: str, ncols: int, groups, dpi: int, width: float, heights: tuple[float, float],
                 share: bool, circles: Any = None, values: list[Any] | None = None,
                 value_label: str = "value") -> Figure:
    """The layout of :func:`compare_figure` and :func:`grid_figure`: panels in rows of ``ncols``, each with its
    caption above, the heading on top and one legend of the groups in view below.

    ``width`` is the figure's width (inches); a panel is as tall as the widest window's shape needs within
    ``heights``. ``share``: one window for all, so only the first panel labels the y axis. ``circles`` are
    drawn on every panel; ``values`` colour each panel's elements on one scale, with a colour bar at the right.
    """
    n = len(meshes)
    nrows = -(-n // ncols)
    views = [w if w is not None else bounds([m]) for m, w in zip(meshes, windows)]
    circled = circles is not None and len(circles) > 0
    aspect = max_aspect(views)
    caption = max(text_block(c, "small", 8.0) for c in captions)
    top = text_block(heading, "large", 8.0) + caption
    hspace = x_band() + caption + 0.1

    label = x_label_width(views, width / ncols)  # an x tick label may sit on either edge of a panel
    right = max(0.25, label / 2 + 0.05)

    def bottom(shown) -> float:
        entries = len(dict.fromkeys(name for names in shown for name in names)) + circled
        return x_band() + legend_height(entries, min(entries, 7), not circled) + 0.05

    def panel(band: float, below: float) -> tuple[float, float, float, float]:
        left = max(band, label / 2 + 0.05)
        wspace = label + 0.15 if share else max(band + 0.1, label + 0.15)  # shared: no y labels between
        panel_w = (width - left - right - (ncols - 1) * wspace) / ncols
        panel_h = float(np.clip(panel_w * aspect, *heights))
        panel_h = max(min(panel_h, (24.0 - top - below - (nrows - 1) * hspace) / nrows), 0.8)  # <= 24 in
        return left, wspace, panel_w, panel_h

    below = bottom([groups_in_view(m, w, groups) for m, w in zip(meshes, windows)])
    band = y_band(views, panel(0.8, below)[3])  # the y labels' width depends on the panel height, and back
    left, wspace, panel_w, panel_h = panel(band, below)
    below = bottom([groups_in_view(m, w, groups, scale=_points_per_unit(v, panel_w, panel_h))
                    for m, w, v in zip(meshes, windows, views)])
    fig = new_figure(width, top + nrows * panel_h + (nrows - 1) * hspace + below, dpi)
    axes = place(fig, nrows, ncols, (panel_w, panel_h), left, top, wspace, hspace, share=share)
    colors = group_palette(meshes)
    norm = _shared_norm(meshes, windows, values)
    for k, (ax, mesh, w, text) in enumerate(zip(axes, meshes, windows, captions)):
        draw_mesh(ax, mesh, window=w, groups=groups, group_colors=colors, legend=False,
                  element_values=None if values is None else values[k], norm=norm)
        if circled:
            draw_circles(ax, circles)
        ax.set_title(text, fontsize="small", y=1.0)
    if share:
        for ax in axes[1:]:
            ax.set_ylabel("")
            fitted_ticks(ax).labels_y = False
    for ax in axes[n:]:
        ax.set_visible(False)
    _figure_legend(fig, axes[:n])
    if norm is not None:
        _colour_bar(fig, axes[:n], norm, value_label)
    suptitle(fig, heading)
    return fig


def _shared_norm(meshes: Sequence[Mesh], windows: Sequence[Window | None], values: list[Any] | None):
    """One colour scale over the values of the elements in view in every panel (None without values)."""
    if values is None or all(v is None for v in values):
        return None
    from matplotlib.colors import Normalize

    lo, hi = np.inf, -np.inf
    for mesh, w, v in zip(meshes, windows, values):
        if v is None:
            continue
        v = np.asarray(v, dtype=np.float64).ravel()
        if v.shape != (mesh.n_elements,):
            raise InputError(f"element_values: {v.size} values for {mesh.n_elements} elements; expected one each")
        tri = mesh.nodes[mesh.corners]
        if w is not None:
            lo_xy, hi_xy = tri.min(axis=1), tri.max(axis=1)
            v = v[(lo_xy[:, 0] <= w[1]) & (hi_xy[:, 0] >= w[0]) & (lo_xy[:, 1] <= w[3]) & (hi_xy[:, 1] >= w[2])]
        v = v[np.isfinite(v)]
        if v.size:
            lo, hi = min(lo, float(v.min())), max(hi, float(v.max()))
    if not lo <= hi:
        lo, hi = 0.0, 1.0
    return Normalize(lo, hi if hi > lo else lo + 1.0)


def _colour_bar(fig: Figure, axes, norm, label: str) -> None:
    """A colour bar of ``norm`` right of the panels, as tall as they are (the figure widened for it)."""
    from matplotlib.cm import ScalarMappable

    width, height = widened(fig, 1.1)
    for ax in axes:
        ax.apply_aspect()  # the boxes as drawn: shrunk to their windows' shape
    boxes = [ax.get_position() for ax in axes]
    x1 = max(b.x1 for b in boxes)
    y0, y1 = min(b.y0 for b in boxes), max(b.y1 for b in boxes)
    cax = fig.add_axes((x1 + 0.2 / width, y0, 0.18 / width, y1 - y0))
    bar = fig.colorbar(ScalarMappable(norm=norm, cmap="YlOrRd"), cax=cax)
    bar.set_label(label, fontsize="small")
    cax.tick_params(labelsize="small")


def sampling_figure(
    elements: Sequence[Any],
    sampled: Sequence[Any] | Mapping[str, Any],
    path: str | os.PathLike | None,
    window: Any = None,
    title: str | None = None,
    dpi: int = DPI,
) -> Path | Figure:
    """Write the full-resolution airfoil points against the sampled boundary (docs/reference.md [R12], Fig. 1).

    Parameters
    ----------
    elements : sequence of AirfoilElement
    sampled : sequence of (m, 2) array_like, or mapping of element name to one
        See :func:`~.draw.draw_airfoil_sampling`.
    path, title, dpi
        As :func:`mesh_figure` (default title: "Full-resolution airfoil points vs sampled boundary").
    window : (x0, x1, y0, y1), optional
        The view, e.g. a trailing edge (default: every element).

    Returns
    -------
    pathlib.Path or matplotlib.figure.Figure
    """
    w = None if window is None else check_window(window)
    check_output(path)
    fig = new_figure(8.0, 6.0, dpi)
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))  # placed below, once the view is known
    draw_airfoil_sampling(ax, elements, sampled, legend=False)
    if w is not None:
        style_axes(ax, w)
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    handles, labels = ax.get_legend_handles_labels()
    heading = title if title is not None else "Full-resolution airfoil points vs sampled boundary"
    left = y_band([(x0, x1, y0, y1)], 3.0)
    panel_w = 8.0 - left - 0.3
    panel_h = float(np.clip(panel_w * (y1 - y0) / (x1 - x0), 1.0, 5.0))
    top = text_block(heading, "large", 10.0)
    fig.set_figheight(top + panel_h + x_band() + legend_height(len(labels), 2, False) + 0.05)
    height = fig.get_figheight()
    ax.set_position((left / 8.0, 1.0 - (top + panel_h) / height, panel_w / 8.0, panel_h / height))
    fig.legend(handles, labels, loc="lower center", ncols=2, fontsize="small", borderaxespad=0.4)
    ax.set_title(heading, y=1.0)
    return finish(fig, path, dpi)


def histogram_figure(
    data: Mapping[str, Any],
    path: str | os.PathLike | None,
    title: str,
    xlabel: str,
    bins: int = 40,
    normalized: bool = True,
    dpi: int = DPI,
) -> Path | Figure:
    """Write overlaid histograms of one quantity for several meshes (e.g. the minimum angle per element).

    Parameters
    ----------
    data : mapping of str to (k,) array_like of float
        Label -> values, on shared bins; non-finite values are left out. Empty data, or none finite: InputError.
    path, dpi
        As :func:`mesh_figure`.
    title, xlabel : str
        What is shown ("Minimum angle per element") and its unit ("minimum angle (degrees)").
    bins : int
        Bins over the range of all values (>= 1).
    normalized : bool
        The fraction of each data set's values per bin (meshes of different sizes compare), not the count.

    Returns
    -------
    pathlib.Path or matplotlib.figure.Figure
    """
    if not isinstance(data, Mapping) or not data:
        raise InputError("histogram data: expected a non-empty mapping of label -> values")
    if not (isinstance(bins, (int, np.integer)) and bins >= 1):
        raise InputError(f"bins {bins!r}: expected a positive integer")
    values = {str(k): np.asarray(v, dtype=np.float64).ravel() for k, v in data.items()}
    values = {k: v[np.isfinite(v)] for k, v in values.items()}
    every = np.concatenate(list(values.values()))
    if every.size == 0:
        raise InputError("histogram data holds no finite value")
    check_output(path)
    lo, hi = float(every.min()), float(every.max())
    if hi <= lo:
        lo, hi = lo - 0.5, hi + 0.5
    edges = np.linspace(lo, hi, int(bins) + 1)
    fig = new_figure(8.0, 6.0, dpi)
    top = text_block(title, "large", 10.0)
    (ax,) = place(fig, 1, 1, (8.0 - 1.2, 6.0 - top - x_band() - 0.1), 0.95, top, 0.0, 0.0)
    colors = palette(list(values))
    for name, v in values.items():
        counts, _ = np.histogram(v, bins=edges)
        heights = counts / max(v.size, 1) if normalized else counts
        ax.stairs(heights, edges, color=colors[name], linewidth=1.5,
                  label=f"{name} ({v.size:,} values, median {np.median(v):.4g})" if v.size else f"{name} (empty)")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("fraction of values" if normalized else "count")
    ax.set_xlim(lo, hi)
    ax.set_ylim(bottom=0)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    ax.set_title(title, y=1.0)
    return finish(fig, path, dpi)


def quality_figure(report: Any, path: str | os.PathLike | None, title: str | None = None,
                   dpi: int = DPI) -> Path | Figure:
    """Write the quality histograms of one mesh: angles, aspect ratios, neighbour area ratios, and on a curved mesh
    the certified scaled Jacobian of its curved elements (``airfoilmesh quality --plot``).

    Parameters
    ----------
    report : airfoilmesh.mesh_quality.QualityReport
    path, dpi
        As :func:`mesh_figure`.
    title : str, optional
        Default: "Mesh quality (M elements)".

    Returns
    -------
    pathlib.Path or matplotlib.figure.Figure
    """
    from ..mesh_quality import plot_quality

    check_output(path)
    heading = title or f"Mesh quality ({report.n_elements:,} elements)"
    n = 3 if report.scaled_jacobian is None else 4  # a curved mesh: its scaled Jacobian too
    width = 4.0 * n
    fig = new_figure(width, 4.0, dpi)
    top = text_block(heading, "large", 8.0) + text_block("axes title", "large", 8.0)
    band = 0.95  # counts of up to six digits
    panel_w = (width - band - 0.25 - (n - 1) * (band + 0.1)) / n
    axes = place(fig, 1, n, (panel_w, 4.0 - top - x_band() - 0.1), band, top, band + 0.1, 0.0)
    plot_quality(report, axes)
    for ax in axes:  # the same ticks, drawn without matplotlib's Tick objects
        x = "fit"
        if ax.get_xscale() == "log":
            values = ax.xaxis.get_major_locator().tick_values(*ax.get_xlim())
            x = (values, [ax.xaxis.get_major_formatter()(v) for v in values])
        FittedTicks(ax, x=x, y="fit")
    suptitle(fig, heading)
    return finish(fig, path, dpi)


def relabel(fig: Figure, unit: str | None) -> Figure:
    """Name the axes of a figure's mesh panels ``x (unit)``, ``y (unit)`` (plain ``x``, ``y`` when ``unit`` is
    None) instead of x/c, y/c (chords), in their labels and window captions too; returns ``fig``.
    """
    x, y = ("x", "y") if unit is None else (f"x ({unit})", f"y ({unit})")
    for ax in fig.axes:
        if ax.get_xlabel() == "x/c":
            ax.set_xlabel(x)
        if ax.get_ylabel() == "y/c":
            ax.set_ylabel(y)
        title = ax.get_title()
        if "x/c [" in title:
            ax.set_title(title.replace("x/c [", "x [").replace("y/c [", "y ["), fontsize="small", y=1.0)
    for text in fig.texts:  # a suptitle with the shared window of a comparison
        if "x/c [" in text.get_text():
            text.set_text(text.get_text().replace("x/c [", "x [").replace("y/c [", "y ["))
    return fig


def field_figure(mesh: Mesh, values: Any, path: str | os.PathLike | None, window: Any = None,
                 title: str | None = None, label: str = "value", levels: int = 16, edges: bool = True,
                 groups: bool | Sequence[str] = False, dpi: int = DPI) -> Path | Figure:
    """Write filled contours of a field given at the nodes of a mesh (the sizing function h, docs/reference.md [R15]).

    Parameters
    ----------
    mesh : Mesh
        Its corner triangles carry the field, linear on each.
    values : (N,) array_like of float
        One finite value per node.
    path, window, groups, dpi
        As :func:`mesh_figure` (default: no groups).
    title, label : str
        The heading (default "Contours of LABEL") and the field's name on the colour bar.
    levels, edges : int, bool
        Contour levels (2 to 256); whether to draw the mesh's edges, thin, over the contours.

    Returns
    -------
    pathlib.Path or matplotlib.figure.Figure
        Its contour set has gid ``"field"``.
    """
    v = np.asarray(values, dtype=np.float64).ravel()
    if v.shape != (mesh.n_nodes,) or not np.all(np.isfinite(v)):
        raise InputError(f"values must be {mesh.n_nodes} finite numbers (one per node), got shape {v.shape}")
    if not (isinstance(levels, (int, np.integer)) and 2 <= levels <= 256):
        raise InputError(f"levels {levels!r}: expected an integer from 2 to 256")
    check_output(path)
    fig = mesh_figure(mesh, None, window=window, title=title or f"Contours of {label}", groups=groups, dpi=dpi,
                      linewidth=0.15 if edges else 0.0)
    ax = fig.axes[0]
    from matplotlib.tri import Triangulation

    tri = Triangulation(mesh.nodes[:, 0], mesh.nodes[:, 1], np.asarray(mesh.corners))
    lo, hi = float(v.min()), float(v.max())
    span = hi - lo if hi > lo else max(abs(hi), 1.0)
    # The top level a little above the largest value: a region at exactly the top level (a capped size) would
    # be left unfilled.
    steps = np.linspace(lo, lo + span * (1 + 1e-9), int(levels) + 1)
    cs = ax.tricontourf(tri, v, levels=steps, cmap="viridis", zorder=0)
    cs.set_gid("field")
    for coll in ax.collections:
        if coll.get_gid() == MESH_GID:
            coll.set_color("white" if edges else "none")
            coll.set_alpha(0.35)
    width, height = widened(fig, 1.1)
    x0, y0, bw, bh = ax.get_position().bounds
    cax = fig.add_axes(((x0 + bw) + 0.25 / width, y0, 0.18 / width, bh))
    bar = fig.colorbar(cs, cax=cax)
    bar.set_label(label, fontsize="small")
    cax.tick_params(labelsize="small")
    return finish(fig, path, dpi)


def projection_figure(mesh: Mesh, points: Any, closest: Any, path: str | os.PathLike | None, window: Any = None,
                      title: str | None = None, groups: bool | Sequence[str] = True,
                      dpi: int = DPI) -> Path | Figure:
    """Write sample points joined to their closest points on the walls, over a mesh drawn light (the wall distance d
    and the projected x_b of docs/reference.md [R15]).

    Parameters
    ----------
    mesh : Mesh
    points, closest : (n, 2) array_like of float
        The points and their closest wall points (:meth:`airfoilmesh.sizing.Walls.project`).
    path, window, title, groups, dpi
        As :func:`mesh_figure` (default title: "Projections onto the walls").

    Returns
    -------
    pathlib.Path or matplotlib.figure.Figure
        Its segments are the collection with gid ``"projections"``.
    """
    p = np.asarray(points, dtype=np.float64)
    q = np.asarray(closest, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2 or q.shape != p.shape:
        raise InputError(f"points and closest must be two (n, 2) arrays of one shape, got {p.shape} and {q.shape}")
    check_output(path)
    fig = mesh_figure(mesh, None, window=window, title=title or "Projections onto the walls", groups=groups,
                      dpi=dpi, linewidth=0.2)
    ax = fig.axes[0]
    for coll in ax.collections:
        if coll.get_gid() == MESH_GID:
            coll.set_color("0.7")
    seg = LineCollection(np.stack([p, q], axis=1), colors="k", linewidths=0.8, zorder=4)
    seg.set_gid("projections")
    ax.add_collection(seg, autolim=False)
    ax.plot(p[:, 0], p[:, 1], "o", markersize=3.0, color="#d62728", zorder=5, label="points")
    ax.plot(q[:, 0], q[:, 1], "o", markersize=3.0, markerfacecolor="none", color="#1f77b4", zorder=5,
            label="closest wall points")
    return finish(fig, path, dpi)
