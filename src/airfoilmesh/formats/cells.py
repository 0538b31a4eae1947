"""Cells of the formats that carry quadrilaterals: a mesh's paired triangles as quads for the writers, and the
quads of a file as pairs of triangles for the readers (docs/design/formats.md, "Quads in the files").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..mesh import Mesh
from .common import FormatError, degenerate_triangles

__all__ = ["Cells", "mesh_cells", "paired_triangles", "interleaved"]


@dataclass(frozen=True)
class Cells:
    """The cells a mesh of corners is written as: its unpaired triangles and its quads, in cell order.

    Attributes
    ----------
    is_quad : (C,) bool
        Per cell, in cell order (each cell at the position of its lowest element), whether it is a quad.
    triangles : (T,) int64
        The 0-based element of each triangle cell, in cell order.
    quads : (Q, 2) int64
        The two 0-based elements of each quad cell, in cell order.
    quad_nodes : (Q, 4) int64
        The corner nodes of each quad, counter-clockwise (:attr:`~airfoilmesh.Mesh.quad_nodes`).
    cell_of : (M,) int64
        The 0-based cell of each element.
    """

    is_quad: np.ndarray
    triangles: np.ndarray
    quads: np.ndarray
    quad_nodes: np.ndarray
    cell_of: np.ndarray


def mesh_cells(mesh: Mesh, triangles: bool = False) -> Cells:
    """The cells of ``mesh``'s corners: each pair of :attr:`~airfoilmesh.Mesh.quads` one quad, every other
    element a triangle (``triangles=True``: every element a triangle).

    Examples
    --------
    >>> square = Mesh([[0.0, 0], [1, 0], [1, 1], [0, 1], [2, 0]], [[0, 1, 3], [1, 2, 3], [1, 4, 2]], quads=[[0, 1]])
    >>> c = mesh_cells(square)
    >>> c.is_quad.tolist(), c.triangles.tolist(), c.quad_nodes.tolist(), c.cell_of.tolist()
    ([True, False], [2], [[0, 1, 2, 3]], [0, 0, 1])
    """
    m = mesh.n_elements
    pairs = np.zeros((0, 2), dtype=np.int64) if triangles else np.asarray(mesh.quads)
    lead = np.ones(m, dtype=bool)  # an element that starts a cell: a triangle, or the lower element of a quad
    low, high = pairs.min(axis=1), pairs.max(axis=1)
    lead[high] = False
    cell_of = np.cumsum(lead) - 1
    cell_of[high] = cell_of[low]
    quad_at = np.full(m, -1, dtype=np.int64)
    quad_at[low] = np.arange(len(pairs))
    starts = np.flatnonzero(lead)
    is_quad = quad_at[starts] >= 0
    order = quad_at[starts[is_quad]]  # the quads in cell order
    quad_nodes = np.asarray(mesh.quad_nodes)[order] if len(pairs) else np.zeros((0, 4), dtype=np.int64)
    return Cells(is_quad, starts[~is_quad], pairs[order], quad_nodes, cell_of)


def paired_triangles(path: str, nodes: np.ndarray, quads: np.ndarray, notes: list[str],
                     where=None) -> tuple[np.ndarray, np.ndarray]:
    """Each quad of a file (``quads`` (Q, 4) 0-based nodes, in either turning sense) as two counter-clockwise
    triangles split along its diagonal n1-n3 (along n0-n2 where that one leaves the quad, at a reflex corner),
    so that the first triangle is (n0, n1, n3) and the pair's :attr:`~airfoilmesh.Mesh.quad_nodes` are the quad
    as written; clockwise quads are turned (a note says how many).

    Returns
    -------
    first, second : (Q, 3) int64

    Raises
    ------
    FormatError
        A quad that is no simple quadrilateral (self-crossing, or of zero area against its size); ``where(i)`` gives
        the line of quad i, if known.

    Examples
    --------
    >>> nodes = np.array([[0.0, 0], [1, 0], [1, 1], [0, 1]])
    >>> a, b = paired_triangles("f", nodes, np.array([[0, 3, 2, 1]]), [])  # clockwise: turned
    >>> a.tolist(), b.tolist()
    ([[0, 1, 3]], [[1, 2, 3]])
    """
    q = np.asarray(quads, dtype=np.int64).reshape(-1, 4)
    if len(q) == 0:
        empty = np.zeros((0, 3), dtype=np.int64)
        return empty, empty
    cw = (_area(nodes, q[:, [0, 1, 2]]) + _area(nodes, q[:, [0, 2, 3]])) < 0  # from each one's first corner
    if cw.any():
        q = q.copy()
        q[cw] = q[cw][:, [0, 3, 2, 1]]
        notes.append(f"{path}: {int(cw.sum())} clockwise quadrilateral(s) reoriented counter-clockwise")

    def split(r):
        a, b = r[:, [0, 1, 3]], r[:, [1, 2, 3]]
        area = [_area(nodes, a), _area(nodes, b)]
        bad = np.zeros(len(r), dtype=bool)
        for t, s in zip((a, b), area):
            bad |= s <= 0
            bad[degenerate_triangles(nodes, t, s)] = True
        return a, b, bad

    a, b, bad = split(q)
    if bad.any():  # a reflex corner at n1 or n3: the other diagonal
        turned = q[bad][:, [1, 2, 3, 0]]
        ta, tb, still = split(turned)
        if still.any():
            i = int(np.flatnonzero(bad)[np.flatnonzero(still)[0]])
            raise FormatError(path, where(i) if where else None,
                              f"quadrilateral {i + 1} (corners {(q[i] + 1).tolist()}, 1-based) is self-crossing or of "
                              "zero area; expected a simple quadrilateral")
        a[bad], b[bad] = ta, tb
    return a, b


def _area(nodes: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(K,) the signed areas of triangles ``t`` (K, 3), from each one's first corner."""
    x, y = np.ascontiguousarray(nodes[:, 0]), np.ascontiguousarray(nodes[:, 1])  # a column at a time: quicker
    px, py = [np.take(x, t[:, k]) for k in range(3)], [np.take(y, t[:, k]) for k in range(3)]
    return 0.5 * ((px[1] - px[0]) * (py[2] - py[0]) - (px[2] - px[0]) * (py[1] - py[0]))


def interleaved(is_quad: np.ndarray, triangles: np.ndarray, first: np.ndarray,
                second: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The elements of cells in file order (``is_quad`` (C,)): each triangle cell one element (``triangles``
    (T, k), in order), each quad cell its two triangles (``first``, ``second`` (Q, 3), in order), one after the
    other; and the (Q, 2) 0-based pairs of the quads. Order-1 rows only when there are quads (k = 3).

    Examples
    --------
    >>> e, pairs = interleaved(np.array([False, True]), np.array([[4, 5, 6]]), np.array([[0, 1, 3]]),
    ...                        np.array([[1, 2, 3]]))
    >>> e.tolist(), pairs.tolist()
    ([[4, 5, 6], [0, 1, 3], [1, 2, 3]], [[1, 2]])
    """
    if len(first) == 0:
        return triangles, np.zeros((0, 2), dtype=np.int64)
    size = np.where(is_quad, 2, 1)
    start = np.cumsum(size) - size
    out = np.empty((int(size.sum()), 3), dtype=np.int64)
    out[start[~is_quad]] = triangles
    at = start[is_quad]
    out[at], out[at + 1] = first, second
    return out, np.stack([at, at + 1], axis=1)
