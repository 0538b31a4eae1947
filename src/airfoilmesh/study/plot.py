"""Figures of meshes and airfoil sampling (the seed's Figures 1-14), with matplotlib's Agg backend.

This is the only module that imports matplotlib. It never touches pyplot: every figure is a
:class:`matplotlib.figure.Figure` with its own ``FigureCanvasAgg``, so no global figure state is created or
leaked, and it works without a display. The ``draw_*`` functions take an ``Axes`` and return it; the
``*_figure`` functions build a whole figure, render it to bytes and write it atomically
(:func:`airfoilmesh.formats.textio.atomic_write`), so a failure never leaves a half-written image behind.

Speed: the edges of a mesh are one :class:`~matplotlib.collections.LineCollection` built from
:func:`airfoilmesh.topology.mesh_edges` (each edge once, no loop over elements), and a zoom window first
drops every edge whose bounding box misses the window (one vectorised test), so a close-up of a
million-element mesh only draws the few thousand edges it shows.

Edges of high-order (curved) elements are drawn as the straight chords between their corner nodes.
"""

from __future__ import annotations

import io
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure

from ..errors import InputError
from ..mesh import Mesh
from ..formats.textio import atomic_write
from ..topology import mesh_edges

__all__ = [
    "check_window",
    "visible_edges",
    "draw_mesh",
    "draw_points",
    "draw_airfoil_sampling",
    "mesh_figure",
    "compare_figure",
    "grid_figure",
    "sampling_figure",
    "histogram_figure",
    "FORMATS",
]

#: File formats a figure can be written in, chosen by the path's suffix.
FORMATS = ("png", "pdf", "svg")

Window = tuple[float, float, float, float]

_DPI = 150
_EDGE_COLOR = "0.15"
# Boundary-group colours: matplotlib's tab10 without its grey, which would vanish among the mesh edges.
_GROUP_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#bcbd22",
                 "#17becf")
_MESH_GID = "mesh-edges"


# ------------------------------------------------------------------------------------------- helpers
def check_window(window: Any) -> Window:
    """Validate a view window.

    Parameters
    ----------
    window : sequence of 4 numbers
        ``(x0, x1, y0, y1)`` in the mesh's coordinates (chords), ``x0 < x1`` and ``y0 < y1``.

    Returns
    -------
    tuple of 4 float

    Raises
    ------
    InputError
        If it is not four finite numbers with ``x0 < x1`` and ``y0 < y1``.
    """
    try:
        w = np.asarray(window, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"window {window!r}: expected four numbers x0 x1 y0 y1") from None
    if w.shape != (4,):
        raise InputError(f"window {window!r}: expected four numbers x0 x1 y0 y1, got shape {w.shape}")
    if not np.isfinite(w).all():
        raise InputError(f"window {w.tolist()}: expected finite numbers x0 x1 y0 y1")
    x0, x1, y0, y1 = (float(v) for v in w)
    if not x0 < x1:
        raise InputError(f"window x0 = {x0:g} >= x1 = {x1:g}; expected x0 < x1 (order: x0 x1 y0 y1)")
    if not y0 < y1:
        raise InputError(f"window y0 = {y0:g} >= y1 = {y1:g}; expected y0 < y1 (order: x0 x1 y0 y1)")
    return x0, x1, y0, y1


def _overlapping(nodes: np.ndarray, pairs: np.ndarray, window: Window | None) -> np.ndarray:
    """0-based rows of the (K, 2) node ``pairs`` whose segment's bounding box overlaps ``window``."""
    if window is None or len(pairs) == 0:
        return np.arange(len(pairs), dtype=np.int64)
    x0, x1, y0, y1 = window
    xa = nodes[pairs[:, 0], 0]
    xb = nodes[pairs[:, 1], 0]
    rows = np.flatnonzero((np.minimum(xa, xb) <= x1) & (np.maximum(xa, xb) >= x0))
    p = pairs[rows]
    ya = nodes[p[:, 0], 1]
    yb = nodes[p[:, 1], 1]
    return rows[(np.minimum(ya, yb) <= y1) & (np.maximum(ya, yb) >= y0)]


def visible_edges(mesh: Mesh, window: Any = None) -> np.ndarray:
    """The edges a view of ``mesh`` draws.

    An edge is kept when its bounding box overlaps the window: this keeps every edge with an end or its
    midpoint inside and every edge crossing the window (and a few that pass just outside a corner).

    Parameters
    ----------
    mesh : Mesh
    window : (x0, x1, y0, y1) or None
        None keeps every edge.

    Returns
    -------
    (K,) ndarray of int64
        0-based rows of ``mesh_edges(mesh).edges``, in increasing order.
    """
    w = None if window is None else check_window(window)
    return _overlapping(mesh.nodes, mesh_edges(mesh).edges, w)


def _extent(points: Sequence[np.ndarray], margin: float = 0.03) -> Window:
    """The window around all the (n, 2) point arrays, with a margin (a fraction of the larger side)."""
    lo = np.min([p.min(axis=0) for p in points if len(p)], axis=0)
    hi = np.max([p.max(axis=0) for p in points if len(p)], axis=0)
    pad = margin * max(float(np.max(hi - lo)), 1e-12)
    return float(lo[0] - pad), float(hi[0] + pad), float(lo[1] - pad), float(hi[1] + pad)


def _bounds(meshes: Sequence[Mesh], margin: float = 0.03) -> Window:
    """The window showing every node of every mesh, with a margin."""
    return _extent([m.nodes for m in meshes], margin)


def _auto_linewidth(n_edges: int) -> float:
    """Edge line width in points: 0.8 for a few thousand edges, thinner as more are drawn (>= 0.1)."""
    return float(np.clip(0.8 * math.sqrt(5000.0 / max(n_edges, 1)), 0.1, 0.8))


def _group_colors(names: Sequence[str]) -> dict[str, str]:
    return {name: _GROUP_COLORS[i % len(_GROUP_COLORS)] for i, name in enumerate(names)}


def _group_names(meshes: Sequence[Mesh]) -> list[str]:
    names: dict[str, None] = {}
    for m in meshes:
        names.update(dict.fromkeys(m.boundaries))
    return list(names)


def _format_of(path: str | os.PathLike) -> str:
    suffix = Path(path).suffix.lower().lstrip(".")
    if suffix not in FORMATS:
        raise InputError(f"figure file {os.fspath(path)!r}: unknown suffix {Path(path).suffix!r}; "
                         f"expected one of {', '.join('.' + f for f in FORMATS)}")
    return suffix


def _new_figure(width: float, height: float, dpi: int) -> Figure:
    if not (isinstance(dpi, (int, np.integer)) and 10 <= dpi <= 1200):
        raise InputError(f"dpi {dpi!r}: expected an integer from 10 to 1200")
    fig = Figure(figsize=(width, height), dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, path: str | os.PathLike, dpi: int) -> Path:
    fmt = _format_of(path)
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=dpi)
    return atomic_write(path, buf.getvalue())


def _check_output(path: str | os.PathLike) -> None:
    _format_of(path)
    parent = Path(path).parent
    if not parent.is_dir():
        raise InputError(f"figure file {os.fspath(path)!r}: the folder {os.fspath(parent)!r} does not exist")


def _aspect(windows: Sequence[Window]) -> float:
    """The largest height/width ratio of the windows (sets the panel height so little space is wasted)."""
    return max((w[3] - w[2]) / (w[1] - w[0]) for w in windows)


def _height(panel_width: float, aspect: float, lo: float, hi: float) -> float:
    return float(np.clip(panel_width * aspect, lo, hi))


def _describe(mesh: Mesh, window: Window | None) -> str:
    text = f"{mesh.n_elements:,} elements, {mesh.n_nodes:,} nodes"
    if window is not None:
        x0, x1, y0, y1 = window
        text += f"\nx/c [{x0:.4g}, {x1:.4g}], y/c [{y0:.4g}, {y1:.4g}]"
    return text


def _style_axes(ax, window: Window) -> None:
    x0, x1, y0, y1 = window
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal", adjustable="box")  # the window's limits stay exact; the box takes its shape
    ax.set_xlabel("x/c")
    ax.set_ylabel("y/c")


def _figure_legend(fig: Figure, axes) -> None:
    """One legend for the whole figure below the panels: each boundary group once."""
    handles: dict[str, Any] = {}
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(lab, h)
    if handles:
        fig.legend(list(handles.values()), list(handles), loc="outside lower center",
                   ncols=min(len(handles), 7), fontsize="small", title="boundary groups",
                   title_fontsize="small")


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


# ------------------------------------------------------------------------------------------- drawing
def draw_mesh(
    ax,
    mesh: Mesh,
    window: Any = None,
    groups: bool | Sequence[str] = True,
    linewidth: float | None = None,
    color: Any = _EDGE_COLOR,
    group_colors: Mapping[str, Any] | None = None,
    legend: bool = True,
):
    """Draw the edges of a mesh, with its boundary groups overlaid.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    mesh : Mesh
        Its corner triangles are drawn; each edge once (:func:`~airfoilmesh.topology.mesh_edges`).
    window : (x0, x1, y0, y1) or None
        The view: sets the axis limits, and only edges whose bounding box overlaps it are drawn
        (:func:`visible_edges`). None shows the whole mesh.
    groups : bool or sequence of str
        Overlay the boundary groups (True: all, False: none, or the names of the ones to show), each in its
        own colour with a legend entry.
    linewidth : float or None
        Edge width in points; None chooses it from the number of edges drawn (0.8 down to 0.1).
    color : matplotlib colour
        The edge colour.
    group_colors : mapping of str to colour, optional
        Colour of each boundary group (default: a fixed palette in the mesh's group order).
    legend : bool
        Add a legend of the boundary groups beside the axes.

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``, with equal aspect and axis labels x/c, y/c. The edges are its collection with gid
        ``"mesh-edges"``.

    Raises
    ------
    InputError
        For a bad window or an unknown group name.
    """
    w = None if window is None else check_window(window)
    if groups is True:
        names = list(mesh.boundaries)
    elif groups is False or groups is None:
        names = []
    else:
        names = list(groups)
        unknown = [g for g in names if g not in mesh.boundaries]
        if unknown:
            raise InputError(f"unknown boundary groups {unknown}; the mesh has {list(mesh.boundaries)}")
    nodes = mesh.nodes
    edges = mesh_edges(mesh).edges
    shown = edges[_overlapping(nodes, edges, w)]
    lw = _auto_linewidth(len(shown)) if linewidth is None else float(linewidth)
    lc = LineCollection(nodes[shown], linewidths=lw, colors=color, zorder=1, label="_mesh edges")
    lc.set_gid(_MESH_GID)
    ax.add_collection(lc, autolim=False)  # limits are set below; autoscaling would walk every segment

    colors = dict(_group_colors(list(mesh.boundaries)))
    colors.update(group_colors or {})
    glw = min(max(2.5 * lw, 1.0), 2.0)
    for name in names:
        faces = mesh.boundaries[name]
        faces = faces[_overlapping(nodes, faces, w)]
        gc = LineCollection(nodes[faces], linewidths=glw, colors=colors[name], zorder=2, label=name,
                            capstyle="round")
        ax.add_collection(gc, autolim=False)
    _style_axes(ax, w if w is not None else _bounds([mesh]))
    if legend and names:
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize="small", title="boundary groups",
                  title_fontsize="small", borderaxespad=0.0)
    return ax


def draw_points(ax, points: Any, **kw):
    """Draw points as markers.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    points : (n, 2) array_like of float
        Coordinates.
    **kw
        Passed to ``ax.plot`` (``marker``, ``markersize``, ``color``, ``label``, ...); matplotlib rejects
        unknown names. Defaults: ``marker="."``, ``markersize=3``, ``linestyle="none"``.

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.
    """
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2:
        raise InputError(f"points must be an (n, 2) array, got shape {p.shape}")
    style = {"marker": ".", "markersize": 3.0, "linestyle": "none"}
    style.update(kw)
    ax.plot(p[:, 0], p[:, 1], **style)
    return ax


def draw_airfoil_sampling(ax, elements: Sequence[Any], sampled: Sequence[Any] | Mapping[str, Any],
                          legend: bool = True):
    """Draw each element's full-resolution points against its sampled boundary polygon (seed Fig. 1).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    elements : sequence of AirfoilElement
        Each with ``.name`` and ``.points`` (n, 2), the outline at full resolution.
    sampled : sequence of (m, 2) array_like, or mapping of element name to one
        The boundary points the mesh uses for each element (e.g. ``element.curve.sample(spacing)``), in
        curve order; drawn as a closed polygon.
    legend : bool
        Add a legend with the point counts beside the axes.

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``, with equal aspect, axis labels x/c, y/c and a legend giving the point counts.

    Raises
    ------
    InputError
        If ``sampled`` does not give one polygon per element.
    """
    elements = list(elements)
    if isinstance(sampled, Mapping):
        missing = [e.name for e in elements if e.name not in sampled]
        if missing:
            raise InputError(f"no sampled points for elements {missing}; given {list(sampled)}")
        polys = [sampled[e.name] for e in elements]
    else:
        polys = list(sampled)
        if len(polys) != len(elements):
            raise InputError(f"{len(polys)} sampled polygons for {len(elements)} elements; expected one each")
    colors = _group_colors([e.name for e in elements])
    rings = []
    for e, poly in zip(elements, polys):
        ring = np.asarray(poly, dtype=np.float64)
        if ring.ndim != 2 or ring.shape[1] != 2 or len(ring) < 2:
            raise InputError(f"sampled points of {e.name!r} must be an (m, 2) array, m >= 2; got {ring.shape}")
        rings.append(ring)
    for e, ring in zip(elements, rings):
        closed = np.vstack([ring, ring[:1]])
        ax.plot(closed[:, 0], closed[:, 1], "-", marker="o", markersize=4.0, markerfacecolor="none",
                markeredgewidth=0.8, linewidth=1.0, color=colors[e.name], zorder=2,
                label=f"{e.name}: sampled boundary, {len(ring)} points")
    full = [np.asarray(e.points, dtype=np.float64) for e in elements]
    if full:
        draw_points(ax, np.concatenate(full), marker=".", markersize=2.0, color="k", zorder=3,
                    label="full resolution: " + ", ".join(f"{e.name} {len(p)}" for e, p in zip(elements, full))
                    + " points")
    if full:
        _style_axes(ax, _extent(full + rings))
    if legend:
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize="small", borderaxespad=0.0)
    return ax


# ------------------------------------------------------------------------------------------- figures
def mesh_figure(
    mesh: Mesh,
    path: str | os.PathLike,
    window: Any = None,
    title: str | None = None,
    groups: bool | Sequence[str] = True,
    dpi: int = _DPI,
    linewidth: float | None = None,
) -> Path:
    """Write a figure of one mesh (seed Figs. 2, 3).

    Parameters
    ----------
    mesh : Mesh
    path : str or os.PathLike
        The image file; its suffix chooses the format (``.png``, ``.pdf``, ``.svg``). Written atomically.
    window : (x0, x1, y0, y1) or None
        The view; None shows the whole mesh.
    title : str or None
        The figure title (default: "Whole mesh" or "Mesh close-up"); the panel title gives the element and
        node counts and the window.
    groups : bool or sequence of str
        Overlay the boundary groups (see :func:`draw_mesh`).
    dpi : int
        Resolution. The figure is 8 in wide and up to 6 in tall, shorter for a wide window (1200 x 900
        pixels for a square window at the default 150 dpi).
    linewidth : float or None
        Edge width in points (None: chosen from the number of edges shown).

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    InputError
        For a bad window, dpi or file suffix, or a missing folder.
    """
    w = None if window is None else check_window(window)
    _check_output(path)
    # 8 in wide (the legend takes about 2.4 in), as tall as the window's shape needs, at most 6 in.
    fig = _new_figure(8.0, _height(5.6, _aspect([w if w is not None else _bounds([mesh])]), 1.6, 4.6) + 1.4, dpi)
    ax = fig.add_subplot()
    draw_mesh(ax, mesh, window=w, groups=groups, linewidth=linewidth)
    ax.set_title(_describe(mesh, w), fontsize="small")
    fig.suptitle(title if title is not None else ("Whole mesh" if w is None else "Mesh close-up"))
    return _save(fig, path, dpi)


def compare_figure(
    meshes: Sequence[Mesh],
    labels: Sequence[str],
    path: str | os.PathLike,
    window: Any = None,
    title: str | None = None,
    groups: bool | Sequence[str] = True,
    dpi: int = _DPI,
) -> Path:
    """Write meshes side by side in the same window (before/after, e.g. smoothing with omega = 0.25 vs 0.1).

    Parameters
    ----------
    meshes : sequence of Mesh
        One panel each, left to right (1 to 4 fit well).
    labels : sequence of str
        A label for each panel, e.g. ``["before", "after"]``.
    path : str or os.PathLike
        The image file (``.png``, ``.pdf``, ``.svg``), written atomically.
    window : (x0, x1, y0, y1) or None
        The view shared by all panels; None: the union of the meshes' extents.
    title : str or None
        The figure title (default: the labels joined by "vs").
    groups : bool or sequence of str
        Overlay the boundary groups, with one legend below the panels.
    dpi : int

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    InputError
        If there are no meshes or the labels do not match them, or for a bad window, dpi, suffix or folder.
    """
    meshes = list(meshes)
    labels = [str(s) for s in labels]
    if not meshes or len(labels) != len(meshes):
        raise InputError(f"{len(meshes)} meshes and {len(labels)} labels; expected one label per mesh (>= 1)")
    w = check_window(window) if window is not None else _bounds(meshes)
    _check_output(path)
    n = len(meshes)
    width = min(6.0 * n, 18.0)
    extra = 2.0 + (0.6 if groups and _group_names(meshes) else 0.0)  # titles, x label, legend
    fig = _new_figure(width, _height(width / n - 0.9, _aspect([w]), 1.5, 6.0) + extra, dpi)
    axes = fig.subplots(1, n, sharex=True, sharey=True, squeeze=False)[0]
    colors = _group_colors(_group_names(meshes))
    for ax, mesh, label in zip(axes, meshes, labels):
        draw_mesh(ax, mesh, window=w, groups=groups, group_colors=colors, legend=False)
        ax.set_title(f"{label}\n{_describe(mesh, None)}", fontsize="small")
    for ax in axes[1:]:
        ax.set_ylabel("")
    _figure_legend(fig, axes)
    x0, x1, y0, y1 = w
    fig.suptitle((title if title is not None else " vs ".join(labels))
                 + f"\nx/c [{x0:.4g}, {x1:.4g}], y/c [{y0:.4g}, {y1:.4g}]")
    return _save(fig, path, dpi)


def grid_figure(
    meshes: Sequence[Mesh],
    labels: Sequence[str],
    path: str | os.PathLike,
    window: Any = None,
    title: str | None = None,
    ncols: int | None = None,
    groups: bool | Sequence[str] = True,
    dpi: int = _DPI,
) -> Path:
    """Write a grid of mesh panels (seed Figs. 9-14: each uniform level; the spots after levels 1 and 2).

    Parameters
    ----------
    meshes : sequence of Mesh
        One panel each, in row-major order; a mesh may appear more than once (with different windows).
    labels : sequence of str
        A label for each panel.
    path : str or os.PathLike
        The image file (``.png``, ``.pdf``, ``.svg``), written atomically.
    window : None, (x0, x1, y0, y1), or a sequence of those (one per panel, None for a whole mesh)
        One window shared by every panel, or a window per panel (e.g. four refinement spots, each after
        levels 1 and 2, with ``ncols=2``).
    title : str or None
        The figure title (default: "n meshes").
    ncols : int or None
        Panels per row (default: up to 3).
    groups : bool or sequence of str
        Overlay the boundary groups, with one legend below the panels.
    dpi : int

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    InputError
        If there are no meshes, the labels or windows do not match them, ``ncols < 1``, or for a bad
        window, dpi, suffix or folder.
    """
    meshes = list(meshes)
    labels = [str(s) for s in labels]
    if not meshes or len(labels) != len(meshes):
        raise InputError(f"{len(meshes)} meshes and {len(labels)} labels; expected one label per mesh (>= 1)")
    n = len(meshes)
    if ncols is None:
        ncols = min(n, 3)
    if not (isinstance(ncols, (int, np.integer)) and ncols >= 1):
        raise InputError(f"ncols {ncols!r}: expected a positive integer")
    ncols = min(int(ncols), n)
    nrows = -(-n // ncols)
    windows = _windows(window, n)
    _check_output(path)
    width = min(4.8 * ncols, 18.0)
    aspect = _aspect([w if w is not None else _bounds([m]) for m, w in zip(meshes, windows)])
    row = _height(width / ncols - 0.9, aspect, 1.2, 6.0) + 1.3  # panel, its 3-line title and x label
    extra = 0.7 + (0.6 if groups and _group_names(meshes) else 0.0)  # title, legend
    fig = _new_figure(width, min(nrows * row + extra, 24.0), dpi)
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    colors = _group_colors(_group_names(meshes))
    for ax, mesh, label, w in zip(axes, meshes, labels, windows):
        draw_mesh(ax, mesh, window=w, groups=groups, group_colors=colors, legend=False)
        ax.set_title(f"{label}\n{_describe(mesh, w)}", fontsize="small")
    for ax in axes[n:]:
        ax.set_visible(False)
    _figure_legend(fig, axes[:n])
    fig.suptitle(title if title is not None else f"{n} meshes")
    return _save(fig, path, dpi)


def sampling_figure(
    elements: Sequence[Any],
    sampled: Sequence[Any] | Mapping[str, Any],
    path: str | os.PathLike,
    window: Any = None,
    title: str | None = None,
    dpi: int = _DPI,
) -> Path:
    """Write the full-resolution airfoil points against the sampled boundary (seed Fig. 1).

    Parameters
    ----------
    elements : sequence of AirfoilElement
    sampled : sequence of (m, 2) array_like, or mapping of element name to one
        See :func:`draw_airfoil_sampling`.
    path : str or os.PathLike
        The image file (``.png``, ``.pdf``, ``.svg``), written atomically.
    window : (x0, x1, y0, y1) or None
        The view (e.g. a trailing edge); None shows every element.
    title : str or None
        The figure title (default: "Full-resolution airfoil points vs sampled boundary").
    dpi : int

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    w = None if window is None else check_window(window)
    _check_output(path)
    fig = _new_figure(8.0, 6.0, dpi)
    ax = fig.add_subplot()
    draw_airfoil_sampling(ax, elements, sampled, legend=False)
    if w is not None:
        _style_axes(ax, w)
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=2, fontsize="small")
    legend_height = 0.25 * math.ceil(len(labels) / 2) + 0.3
    fig.set_figheight(_height(7.0, (y1 - y0) / (x1 - x0), 1.0, 5.0) + 0.9 + legend_height)
    ax.set_title(title if title is not None else "Full-resolution airfoil points vs sampled boundary")
    return _save(fig, path, dpi)


def histogram_figure(
    data: Mapping[str, Any],
    path: str | os.PathLike,
    title: str,
    xlabel: str,
    bins: int = 40,
    normalized: bool = True,
    dpi: int = _DPI,
) -> Path:
    """Write overlaid histograms of one quantity for several meshes (e.g. the minimum angle per element).

    Parameters
    ----------
    data : mapping of str to (k,) array_like of float
        Label -> values (non-finite values are left out); all share the same bins.
    path : str or os.PathLike
        The image file (``.png``, ``.pdf``, ``.svg``), written atomically.
    title : str
        What is shown, e.g. "Minimum angle per element".
    xlabel : str
        The quantity and its unit, e.g. "minimum angle (degrees)".
    bins : int
        Number of bins over the range of all values.
    normalized : bool
        Plot the fraction of each data set's values per bin (so meshes of different sizes compare), rather
        than the count.
    dpi : int

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    InputError
        If ``data`` is empty or holds no finite value, or ``bins < 1``.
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
    _check_output(path)
    lo, hi = float(every.min()), float(every.max())
    if hi <= lo:
        lo, hi = lo - 0.5, hi + 0.5
    edges = np.linspace(lo, hi, int(bins) + 1)
    fig = _new_figure(8.0, 6.0, dpi)
    ax = fig.add_subplot()
    colors = _group_colors(list(values))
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
    ax.set_title(title)
    return _save(fig, path, dpi)


def quality_figure(report: Any, path: str | os.PathLike, title: str | None = None, dpi: int = _DPI) -> Path:
    """Write the quality histograms of one mesh (angles, aspect ratios, neighbour area ratios).

    Parameters
    ----------
    report : airfoilmesh.quality.QualityReport
    path : str or os.PathLike
        The image file, written atomically.
    title : str, optional
        Defaults to "Mesh quality (M elements)".

    Returns
    -------
    pathlib.Path
    """
    from ..quality import plot_quality

    _check_output(path)
    fig = _new_figure(12.0, 4.0, dpi)
    plot_quality(report, fig.subplots(1, 3))
    fig.suptitle(title or f"Mesh quality ({report.n_elements:,} elements)")
    return _save(fig, path, dpi)
