"""Which edges a view of a mesh draws, and the compound-path collection that holds them.

Culling by window (vectorised bounding-box and clipping tests), the curved edges of order-q elements as
polylines, and :class:`EdgeCollection`; docs/design/study.md says why they are so. Arrays of node pairs are
(K, 2) 0-based rows into an (N, 2) array of nodes.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.path import Path as MplPath

from .. import highorder as ho
from ..errors import InputError
from ..mesh import Mesh
from ..topology import mesh_edges

__all__ = ["Window", "CURVED_EDGE_POINTS", "PATH_CHUNK", "EdgeCollection", "check_window", "visible_edges",
           "curved_edges", "segments_overlapping", "segments_meeting", "polylines_overlapping"]


#: A view ``(x0, x1, y0, y1)``.
Window = tuple[float, float, float, float]
#: Segments per compound path: Agg rasterises a path in one go and refuses one of too many cells.
PATH_CHUNK = 1 << 17
#: Points of the polyline a curved edge is drawn with (8 segments).
CURVED_EDGE_POINTS = 9


class EdgeCollection(LineCollection):
    """A LineCollection of straight segments, and of polylines of a fixed number of points (curved edges),
    held as a few compound paths (MOVETO, then LINETO to each further point).

    Drawn the same as one path per segment, except that where thin edges overlap inside one pixel their
    coverage adds up (darker) instead of being composited edge by edge; building and drawing it costs no
    Python object per segment. ``get_segments`` gives the (2, 2) segments back, then the (P, 2) polylines.

    ``widths``, one per segment then one per polyline (points), draws each with its own width: the paths are
    made per width, each of them with its linewidth (``get_paths()[i]`` is drawn ``get_linewidths()[i]``
    wide); without it every edge takes ``linewidths``.
    """

    def __init__(self, segments, curved=None, widths=None, **kwargs):
        self._curved = np.zeros((0, 2, 2)) if curved is None else np.asarray(curved, dtype=np.float64)
        self._widths = None if widths is None else np.asarray(widths, dtype=np.float64).ravel()
        self._path_widths: list[float] = []
        super().__init__(segments, **kwargs)
        if self._widths is not None:
            self.set_linewidth(self._path_widths)

    def set_segments(self, segments):
        if segments is None:
            return
        seg = np.asarray(segments, dtype=np.float64).reshape(-1, 2, 2)
        self._segment_array = seg
        self._paths, self._path_widths = [], []
        widths = self._widths
        if widths is not None and len(widths) != len(seg) + len(self._curved):
            raise ValueError(f"{len(widths)} widths for {len(seg)} segments and {len(self._curved)} polylines")
        offset = 0
        for lines in (seg, self._curved):
            if len(lines):
                own = None if widths is None else widths[offset:offset + len(lines)]
                for w, rows in _by_width(own, len(lines)):
                    self._add_paths(lines[rows], w)
            offset += len(lines)
        self.stale = True

    def _add_paths(self, lines: np.ndarray, width: float | None) -> None:
        n = lines.shape[1]
        code = np.full(n, MplPath.LINETO, dtype=MplPath.code_type)
        code[0] = MplPath.MOVETO
        step = max(PATH_CHUNK * 2 // n, 1)  # about as many vertices per path as straight chunks have
        for start in range(0, len(lines), step):
            part = lines[start:start + step]
            self._paths.append(MplPath(part.reshape(-1, 2), np.tile(code, len(part))))
            if width is not None:
                self._path_widths.append(width)

    set_verts = set_segments
    set_paths = set_segments

    def get_segments(self):
        return list(self._segment_array) + list(self._curved)


def _by_width(widths: np.ndarray | None, n: int):
    """(width, rows) for each distinct width (all ``n`` rows and None without widths), widest first."""
    if widths is None:
        yield None, slice(None)
        return
    values, inverse = np.unique(widths, return_inverse=True)
    order = np.argsort(inverse, kind="stable")
    starts = np.searchsorted(inverse[order], np.arange(len(values) + 1))
    for k in range(len(values) - 1, -1, -1):
        yield float(values[k]), order[starts[k]:starts[k + 1]]


def check_window(window: Any) -> Window:
    """Validate a view window ``(x0, x1, y0, y1)``, in the mesh's coordinates.

    Parameters
    ----------
    window : sequence of 4 numbers
        Finite, ``x0 < x1`` and ``y0 < y1``; anything else raises InputError naming what is wrong.

    Returns
    -------
    tuple of 4 float

    Examples
    --------
    >>> check_window([0, 1, -0.5, 0.5])
    (0.0, 1.0, -0.5, 0.5)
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


def segments_overlapping(nodes: np.ndarray, pairs: np.ndarray, window: Window | None) -> np.ndarray:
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


def segments_meeting(nodes: np.ndarray, pairs: np.ndarray, window: Window | None) -> np.ndarray:
    """0-based rows of the (K, 2) node ``pairs`` whose segment meets the closed ``window`` (vectorised
    Liang-Barsky clipping: the part of the segment inside each of the four half-planes)."""
    rows = segments_overlapping(nodes, pairs, window)
    if window is None or len(rows) == 0:
        return rows
    x0, x1, y0, y1 = window
    p = nodes[pairs[rows, 0]]
    d = nodes[pairs[rows, 1]] - p
    lo = np.zeros(len(rows))
    hi = np.ones(len(rows))
    ok = np.ones(len(rows), dtype=bool)
    for dk, qk in ((-d[:, 0], p[:, 0] - x0), (d[:, 0], x1 - p[:, 0]), (-d[:, 1], p[:, 1] - y0),
                   (d[:, 1], y1 - p[:, 1])):
        parallel = dk == 0
        ok &= ~(parallel & (qk < 0))
        with np.errstate(divide="ignore", invalid="ignore"):
            t = qk / dk
        lo = np.where(~parallel & (dk < 0), np.maximum(lo, t), lo)
        hi = np.where(~parallel & (dk > 0), np.minimum(hi, t), hi)
    return rows[ok & (lo <= hi)]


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
    return segments_overlapping(mesh.nodes, mesh_edges(mesh).edges, w)


def curved_edges(mesh: Mesh, n_points: int = CURVED_EDGE_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """The curved edges of a mesh and the points they are drawn through.

    An edge is curved when an element of order q > 1 on it has an inner node of that face off the chord
    (by more than 1e-12 of the edge's length). Its points are the element's map on that face at ``n_points``
    evenly spaced face parameters (:func:`airfoilmesh.highorder.line_lagrange` of the face's nodes).

    Returns
    -------
    edges : (K,) int64
        Sorted 0-based rows of ``mesh_edges(mesh).edges``.
    points : (K, n_points, 2) float64
        The points of each, from one end node to the other.
    """
    if mesh.order == 1:
        return np.zeros(0, dtype=np.int64), np.zeros((0, n_points, 2))
    topo = mesh_edges(mesh)
    ee = topo.elem_edges
    ids, lines, start = [], [], 0
    for g, q in zip(mesh.element_groups, mesh.orders):
        if q > 1:
            fn = ho.face_nodes(q)
            trace = ho.line_lagrange(q, np.linspace(0.0, 1.0, n_points))[0]      # (P, q+1)
            t = (np.arange(1, q) / q)[:, None]
            for b in range(0, len(g), 1 << 15):  # blocks: the face coordinates of a block stay small
                fx = mesh.nodes[g[b:b + (1 << 15)][:, fn]]                        # (B, 3, q+1, 2)
                a, z = fx[:, :, :1], fx[:, :, -1:]
                off = np.abs(fx[:, :, 1:-1] - (a + t * (z - a))).max(axis=(2, 3))
                e, f = np.nonzero(off > 1e-12 * np.abs(z - a).max(axis=(2, 3)))
                ids.append(ee[start + b + e, f])
                lines.append(np.einsum("pk,ekc->epc", trace, fx[e, f]))
        start += len(g)
    if not ids:
        return np.zeros(0, dtype=np.int64), np.zeros((0, n_points, 2))
    edges, first = np.unique(np.concatenate(ids), return_index=True)
    return edges, np.concatenate(lines)[first]


def polylines_overlapping(points: np.ndarray, window: Window | None) -> np.ndarray:
    """0-based rows of the (K, P, 2) polylines whose bounding box overlaps ``window``."""
    if window is None or len(points) == 0:
        return np.arange(len(points), dtype=np.int64)
    x0, x1, y0, y1 = window
    lo, hi = points.min(axis=1), points.max(axis=1)
    return np.flatnonzero((lo[:, 0] <= x1) & (hi[:, 0] >= x0) & (lo[:, 1] <= y1) & (hi[:, 1] >= y0))
