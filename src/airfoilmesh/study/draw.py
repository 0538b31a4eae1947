"""Drawing on a matplotlib Axes: a mesh's edges and boundary groups, points, an airfoil's sampling.

Each ``draw_*`` function takes an ``Axes`` and returns it; bad input raises InputError.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..errors import InputError
from ..mesh import Mesh
from ..topology import match_faces, mesh_edges
from .edges import (
    EdgeCollection,
    Window,
    check_window,
    curved_edges,
    polylines_overlapping,
    segments_meeting,
    segments_overlapping,
)
from .layout import style_axes

__all__ = ["draw_mesh", "draw_points", "draw_airfoil_sampling", "draw_circles", "groups_in_view", "group_selection",
           "group_names", "group_palette", "palette", "edge_widths", "pixels_per_unit", "extent", "bounds",
           "EDGE_COLOR", "GROUP_COLORS", "MESH_GID", "VALUES_GID", "EDGE_RATIO", "MAX_EDGE_WIDTH", "MIN_EDGE_WIDTH",
           "MIN_GROUP_EXTENT", "GROUP_WIDTH", "CIRCLE_LABEL"]


#: The colour of a mesh's edges.
EDGE_COLOR = "0.15"
#: Boundary-group colours: matplotlib's tab10 without its grey, which would vanish among the mesh edges.
GROUP_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#bcbd22",
                "#17becf")
#: The gid of the collection of a mesh's edges (figures find it by this).
MESH_GID = "mesh-edges"
#: The gid of the collection of elements coloured by a value (``draw_mesh(element_values=...)``).
VALUES_GID = "element-values"
#: An edge is drawn this many times thinner than it is long on screen (up to :data:`MAX_EDGE_WIDTH`), so that a
#: region of edges too short to tell apart becomes an even grey instead of a black blob.
EDGE_RATIO = 8.0
#: The widest and the thinnest edge, points.
MAX_EDGE_WIDTH, MIN_EDGE_WIDTH = 0.8, 0.005
#: Edge widths are rounded down to steps of this ratio (each width one compound path).
_WIDTH_STEP = 2.0 ** 0.25
#: The width of a boundary group's line, points (with an explicit edge width w: 2.5 w within 1 to 2).
GROUP_WIDTH = 1.5
#: A boundary group is drawn and listed in a legend only where its part in the window spans this many points.
MIN_GROUP_EXTENT = 6.0
#: The legend label of the refinement circles of :func:`draw_circles`.
CIRCLE_LABEL = "refinement circle"


def edge_widths(lengths: Any, dpi: float) -> np.ndarray:
    """Line widths (points) of edges ``lengths`` pixels long on screen: 1 / :data:`EDGE_RATIO` of the length,
    rounded down to a step of 2^(1/4), within :data:`MIN_EDGE_WIDTH` .. :data:`MAX_EDGE_WIDTH`.

    Examples
    --------
    >>> edge_widths([100.0, 4.0, 0.0], 72).round(4).tolist()  # 4 px at 72 dpi: 0.5 pt, rounded down
    [0.8, 0.4757, 0.005]
    """
    want = np.asarray(lengths, dtype=np.float64) / EDGE_RATIO * 72.0 / dpi
    with np.errstate(divide="ignore"):
        steps = np.ceil(np.log(MAX_EDGE_WIDTH / np.maximum(want, MIN_EDGE_WIDTH)) / np.log(_WIDTH_STEP) - 1e-9)
    return np.maximum(MAX_EDGE_WIDTH * _WIDTH_STEP ** -np.maximum(steps, 0.0), MIN_EDGE_WIDTH)


def pixels_per_unit(ax, window: Window) -> float:
    """Pixels per unit length of ``ax`` showing ``window`` at equal aspect (the box shrinks to the window)."""
    fig = ax.figure
    _, _, w, h = ax.get_position().bounds
    width, height = fig.get_size_inches() * fig.dpi
    x0, x1, y0, y1 = window
    return float(min(w * width / (x1 - x0), h * height / (y1 - y0)))


def palette(names: Sequence[str]) -> dict[str, str]:
    """A colour of :data:`GROUP_COLORS` for each name, in order (repeating after nine)."""
    return {name: GROUP_COLORS[i % len(GROUP_COLORS)] for i, name in enumerate(names)}


def _closed(faces: np.ndarray) -> bool:
    """Whether the (K, 2) faces close on themselves: every node is the end of exactly two faces."""
    return len(faces) > 2 and bool(np.all(np.bincount(faces.ravel())[np.unique(faces)] == 2))


def group_palette(meshes: Sequence[Mesh]) -> dict[str, str]:
    """A colour for each boundary group of the meshes: the closed groups (the walls of bodies, such as airfoil
    elements) first, in order, then the others (a far field's sides), so that an element has the colour of
    :func:`draw_airfoil_sampling` in every figure, whether or not the far field is in it."""
    names = group_names(meshes)
    closed = {n for m in meshes for n, faces in m.boundaries.items() if _closed(faces)}
    return palette([n for n in names if n in closed] + [n for n in names if n not in closed])


def group_names(meshes: Sequence[Mesh]) -> list[str]:
    """The boundary group names of all the meshes, each once, in order of appearance."""
    names: dict[str, None] = {}
    for m in meshes:
        names.update(dict.fromkeys(m.boundaries))
    return list(names)


def extent(points: Sequence[np.ndarray], margin: float = 0.03) -> Window:
    """The window around all the (n, 2) point arrays, with a margin (a fraction of the larger side)."""
    lo = np.min([p.min(axis=0) for p in points if len(p)], axis=0)
    hi = np.max([p.max(axis=0) for p in points if len(p)], axis=0)
    pad = margin * max(float(np.max(hi - lo)), 1e-12)
    return float(lo[0] - pad), float(hi[0] + pad), float(lo[1] - pad), float(hi[1] + pad)


def bounds(meshes: Sequence[Mesh], margin: float = 0.03) -> Window:
    """The window showing every node of every mesh, with a margin."""
    return extent([m.nodes for m in meshes], margin)


def group_selection(mesh: Mesh, groups: bool | Sequence[str] | None) -> list[str]:
    """The names ``groups`` asks for (True: all, False/None: none, or a list), checked against the mesh."""
    if groups is True:
        return list(mesh.boundaries)
    if groups is False or groups is None:
        return []
    names = list(groups)
    unknown = [g for g in names if g not in mesh.boundaries]
    if unknown:
        raise InputError(f"unknown boundary groups {unknown}; the mesh has {list(mesh.boundaries)}")
    return names


def groups_in_view(mesh: Mesh, window: Any = None, groups: bool | Sequence[str] = True,
                   scale: float | None = None) -> list[str]:
    """The boundary groups a view of ``mesh`` shows: those with a face that meets the window, and with ``scale``
    only those whose part in the window spans at least :data:`MIN_GROUP_EXTENT` points.

    Parameters
    ----------
    mesh : Mesh
    window : (x0, x1, y0, y1) or None
        None: the whole mesh (every group with a face).
    groups : bool or sequence of str
        The groups asked for (see :func:`draw_mesh`).
    scale : float, optional
        Points per unit length of the view; a group smaller than that on screen is not visible.

    Returns
    -------
    list of str
        In the mesh's order (or the order asked for); these are the legend entries of :func:`draw_mesh`.
    """
    w = None if window is None else check_window(window)
    view = w if w is not None else bounds([mesh])
    shown = []
    for name in group_selection(mesh, groups):
        faces = mesh.boundaries[name]
        rows = segments_meeting(mesh.nodes, faces, w)
        if not len(rows):
            continue
        if scale is not None:
            p = mesh.nodes[faces[rows].ravel()]
            lo = np.maximum(p.min(axis=0), (view[0], view[2]))
            hi = np.minimum(p.max(axis=0), (view[1], view[3]))
            if float(np.max(hi - lo)) * scale < MIN_GROUP_EXTENT:
                continue
        shown.append(name)
    return shown


def draw_mesh(
    ax,
    mesh: Mesh,
    window: Any = None,
    groups: bool | Sequence[str] = True,
    linewidth: float | None = None,
    color: Any = EDGE_COLOR,
    group_colors: Mapping[str, Any] | None = None,
    legend: bool = True,
    element_values: Any = None,
    norm: Any = None,
):
    """Draw the edges of a mesh, each once, with its boundary groups overlaid.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Placed in its figure (the edges' widths follow its size).
    mesh : Mesh
        Straight edges between their end nodes, curved ones through the points of :func:`~.edges.curved_edges`.
    window : (x0, x1, y0, y1), optional
        The axis limits; only the edges whose bounding box overlaps it are drawn (default: the whole mesh).
    groups : bool or sequence of str
        The groups to overlay (True: all), each in its colour; a group with no face in the window, or too small
        there to see (:func:`groups_in_view`), is left out.
    linewidth, color : optional
        The edges' width in points (default: each its own, :func:`edge_widths` of its length on screen), colour.
    group_colors, legend : optional
        Overrides of the colours of :func:`group_palette`; whether to add a legend of the groups shown, beside.
    element_values, norm : optional
        (M,) values, one per element, to colour the elements by (YlOrRd, through ``norm``, default their range).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``, equal aspect; the edges are its collection of gid :data:`MESH_GID`, each group one labelled by it,
        the coloured elements one of gid :data:`VALUES_GID` (its ``element_ids``: the 0-based elements drawn).
    """
    w = None if window is None else check_window(window)
    view = w if w is not None else bounds([mesh])
    px = pixels_per_unit(ax, view)
    names = groups_in_view(mesh, w, groups, scale=px * 72.0 / ax.figure.dpi)
    nodes = mesh.nodes
    topo = mesh_edges(mesh)
    edges = topo.edges
    curved_ids, curved_points = curved_edges(mesh)
    rows = segments_overlapping(nodes, edges, w)
    if curved_ids.size:  # curved edges are culled by their own points' box, which a bulge may take into view
        rows = rows[~np.isin(rows, curved_ids, assume_unique=True)]
    shown = nodes[edges[rows]]
    curved_shown = curved_points[polylines_overlapping(curved_points, w)]
    if linewidth is None:
        lengths = np.concatenate([np.hypot(*(shown[:, 1] - shown[:, 0]).T),
                                  np.hypot(*np.diff(curved_shown, axis=1).transpose(2, 0, 1)).sum(axis=1)])
        widths = edge_widths(lengths * px, ax.figure.dpi)
        lc = EdgeCollection(shown, curved=curved_shown, widths=widths, colors=color, zorder=1, label="_mesh edges")
        glw = GROUP_WIDTH
    else:
        lc = EdgeCollection(shown, curved=curved_shown, linewidths=float(linewidth), colors=color, zorder=1,
                            label="_mesh edges")
        glw = min(max(2.5 * float(linewidth), 1.0), 2.0)
    lc.set_gid(MESH_GID)
    ax.add_collection(lc, autolim=False)  # limits are set below; autoscaling would walk every segment
    if element_values is not None:
        _draw_values(ax, mesh, element_values, w, norm)

    colors = group_palette([mesh])
    colors.update(group_colors or {})
    for name in names:
        faces = mesh.boundaries[name]
        faces = faces[segments_meeting(nodes, faces, w)]
        bent = np.zeros(len(faces), dtype=bool)
        bent_points = None
        if curved_ids.size:
            ids = match_faces(topo, faces, mesh.n_nodes)
            at = np.minimum(np.searchsorted(curved_ids, ids), curved_ids.size - 1)
            bent = (ids >= 0) & (curved_ids[at] == ids)
            bent_points = curved_points[at[bent]]
        gc = EdgeCollection(nodes[faces[~bent]], curved=bent_points, linewidths=glw, colors=colors[name],
                             zorder=2, label=name, capstyle="round")
        ax.add_collection(gc, autolim=False)
    style_axes(ax, view)
    if legend and names:
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize="small", title="boundary groups",
                  title_fontsize="small", borderaxespad=0.0)
    return ax


def _draw_values(ax, mesh: Mesh, values: Any, window: Window | None, norm: Any) -> None:
    """The elements whose bounding box overlaps ``window``, filled by their value."""
    from matplotlib.collections import PolyCollection
    from matplotlib.colors import Normalize

    v = np.asarray(values, dtype=np.float64).ravel()
    if v.shape != (mesh.n_elements,):
        raise InputError(f"element_values: {v.size} values for {mesh.n_elements} elements; expected one each")
    tri = mesh.nodes[mesh.corners]  # (M, 3, 2)
    keep = np.arange(mesh.n_elements)
    if window is not None:
        x0, x1, y0, y1 = window
        lo, hi = tri.min(axis=1), tri.max(axis=1)
        keep = np.flatnonzero((lo[:, 0] <= x1) & (hi[:, 0] >= x0) & (lo[:, 1] <= y1) & (hi[:, 1] >= y0))
    finite = v[keep][np.isfinite(v[keep])]
    if norm is None:
        norm = Normalize(*(finite.min(), finite.max()) if finite.size else (0.0, 1.0))
    pc = PolyCollection(tri[keep], array=v[keep], cmap="YlOrRd", norm=norm, edgecolors="none", zorder=0.5)
    pc.set_gid(VALUES_GID)
    pc.element_ids = keep  # the 0-based elements drawn, in the order of the array
    ax.add_collection(pc, autolim=False)


def draw_circles(ax, circles: Any, label: str = CIRCLE_LABEL):
    """Draw circles ``(x, y, r)`` (refinement spots) dashed, black over a white halo, so they show on any mesh.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    circles : sequence of (x, y, r)
        Centres and radii, in the mesh's coordinates (r > 0), else InputError.
    label : str
        The legend label of the circles (one entry for all).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``, with one :class:`matplotlib.patches.Circle` per circle (and an empty line labelled ``label``).
    """
    from matplotlib import patheffects
    from matplotlib.patches import Circle

    c = np.asarray(circles, dtype=np.float64).reshape(-1, 3) if len(circles) else np.zeros((0, 3))
    if not (np.all(np.isfinite(c)) and np.all(c[:, 2] > 0)):
        raise InputError(f"circles {np.asarray(circles).tolist()}: expected (x, y, r) rows, finite, r > 0")
    halo = [patheffects.withStroke(linewidth=3.0, foreground="white")]
    style = dict(color="k", linewidth=1.3, linestyle=(0, (4, 2.5)))
    for x, y, r in c:
        ax.add_patch(Circle((x, y), r, fill=False, zorder=3, path_effects=halo, label="_" + label,
                            **{("edgecolor" if k == "color" else k): v for k, v in style.items()}))
    if len(c):
        ax.plot([], [], label=label, **style)  # the legend's entry: a dashed line, not a dashed box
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
    """Draw each element's full-resolution points against its sampled boundary polygon.

    docs/reference.md [R12], Fig. 1.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    elements : sequence of AirfoilElement
        Each with ``.name`` and ``.points`` (n, 2), the outline at full resolution.
    sampled : sequence of (m, 2) array_like, or mapping of element name to one
        The boundary points the mesh uses for each element, in curve order, drawn as a closed polygon; not one
        per element: InputError.
    legend : bool
        A legend with the point counts, beside the axes.

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``, with equal aspect and axis labels x/c, y/c.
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
    colors = palette([e.name for e in elements])
    rings = []
    for e, poly in zip(elements, polys):
        ring = np.asarray(poly, dtype=np.float64)
        if ring.ndim != 2 or ring.shape[1] != 2 or len(ring) < 2:
            raise InputError(f"sampled points of {e.name!r} must be an (m, 2) array, m >= 2; got {ring.shape}")
        rings.append(ring)
    for e, ring in zip(elements, rings):
        closed = np.vstack([ring, ring[:1]])
        # The sampled outline is drawn over the full-resolution dots: at 200 points per element the dots
        # touch each other and would hide the outline they are compared with.
        ax.plot(closed[:, 0], closed[:, 1], "-", marker="o", markersize=4.0, markerfacecolor="none",
                markeredgewidth=0.8, linewidth=1.0, color=colors[e.name], zorder=3,
                label=f"{e.name}: sampled boundary, {len(ring)} points")
    full = [np.asarray(e.points, dtype=np.float64) for e in elements]
    if full:
        draw_points(ax, np.concatenate(full), marker=".", markersize=2.5, color="0.35", zorder=2,
                    label="full resolution: " + ", ".join(f"{e.name} {len(p)}" for e, p in zip(elements, full))
                    + " points")
    if full:
        style_axes(ax, extent(full + rings))
    if legend:
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize="small", borderaxespad=0.0)
    return ax
