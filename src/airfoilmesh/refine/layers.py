"""Refinement of layer meshes (meshes with ``Mesh.quads``): the quads carried to the children, each refined quad's
centre, and the stacks above new wall nodes moved with them onto the curve. How and why:
``docs/design/refinement.md``, "Layer meshes"."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..curvebase import (
    STACK_DECAY,
    LayerColumns,
    QuadEdges,
    layer_columns,
    quad_edges,
    quad_links,
    stack_weights,
    wall_edge_ids,
)
from ..mesh import Mesh
from ..topology import EdgeTopology
from ._patterns import N_PATTERN_REFS, RED_CODES
from .smooth import complex_view

__all__ = ["LayerRefinement", "column_marks", "distinct", "layer_refinement", "red_children"]


@dataclass(frozen=True)
class LayerRefinement:
    """What a refinement does to the quads of a layer mesh.

    Attributes
    ----------
    quads : (P, 2) int64
        The output's quads: the four sub-quads of a pair both of whose triangles are refined red (wall side
        first, four rows per parent quad: at n0, n1, n2, n3); a pair whose elements of the same indices still
        share an edge (unsplit, or bisected across a stack edge) as it is; the others dropped.
    centres : (R,) int64
        The new node at the middle of each refined quad's diagonal; ``corners`` (R, 4) its quad's nodes.
    chains : (C, L) int64
        Per column of refined quads on a wall face of a curved group: its new wall node, then the new nodes up
        the middle of the column (the diagonal's middle, the top edge's, ...), -1 past the column's top.
    edges : (R, 5) int64
        The edges of the refined quads (bottom, right, top, left, diagonal; see
        :class:`~airfoilmesh.curvebase.QuadEdges`).
    """

    quads: np.ndarray
    centres: np.ndarray
    corners: np.ndarray
    chains: np.ndarray
    edges: np.ndarray

    def nodes(self, mid_of_edge: np.ndarray) -> np.ndarray:
        """(J,) sorted new nodes on the refined quads' edges (``mid_of_edge``: the new node of each input edge)."""
        return distinct(mid_of_edge[self.edges])

    def moves(self, x: np.ndarray, moving: np.ndarray, targets: np.ndarray, decay: float = STACK_DECAY):
        """The moves that go with the new wall nodes ``moving`` (sorted, none of them a centre) going to ``targets``:
        each refined quad's centre from the middle of its diagonal n1-n3 to the mean of its four corners (shifted
        by their difference when it is elsewhere, on a curved parent's map), and each chain whose wall node moves
        carried with it by :func:`~airfoilmesh.curvebase.stack_weights` of the height along the chain.

        Returns the (K,) other nodes that move and their (K, 2) targets.
        """
        cv = complex_view(x)
        c = self.corners
        centre = cv[self.centres] + 0.25 * ((cv[c[:, 0]] + cv[c[:, 2]]) - (cv[c[:, 1]] + cv[c[:, 3]]))
        ch = self.chains
        if ch.size and moving.size:
            pos = np.minimum(np.searchsorted(moving, ch[:, 0]), moving.size - 1)
            hit = moving[pos] == ch[:, 0]
            ch, pos = ch[hit], pos[hit]
        else:
            ch, pos = ch[:0], np.zeros(0, dtype=np.int64)
        if not ch.size:
            return self.centres, centre.view(np.float64).reshape(-1, 2)
        xc = cv.copy()
        xc[self.centres] = centre
        d = complex_view(targets)[pos] - xc[ch[:, 0]]
        ok = ch >= 0
        p = xc[np.maximum(ch, 0)]
        z = np.zeros(ch.shape)
        np.cumsum(np.abs(np.diff(p, axis=1)) * ok[:, 1:], axis=1, out=z[:, 1:])
        w = stack_weights(z, z[:, -1], np.abs(d), decay)
        take = ok & (w > 0)
        take[:, 0] = False  # the wall node's own move is its snap
        rows, cols = np.nonzero(take)
        up = ch[rows, cols]
        on_chain = np.zeros(x.shape[0], dtype=bool)
        on_chain[up] = True
        alone = self.centres[~on_chain[self.centres]]
        nodes = np.concatenate([alone, up])
        out = np.concatenate([xc[alone], xc[up] + w[rows, cols] * d[rows]])
        return nodes, out.view(np.float64).reshape(-1, 2)


def red_children(code: np.ndarray, parent: np.ndarray, m: int) -> np.ndarray:
    """From a refinement's provenance (``code``, ``parent`` of each output element; ``m`` input elements): (M, 4)
    the output element of child k of each input element refined red (k < 3 at its corner k, 3 the middle; -1
    where it is not red)."""
    kid = np.full((m, 4), -1, dtype=np.int64)
    red = np.flatnonzero((code >= RED_CODES[0]) & (code <= RED_CODES[-1]) & (code < N_PATTERN_REFS))
    kid[parent[red], code[red] - RED_CODES[0]] = red
    return kid


def _children(qe: QuadEdges, pairs: np.ndarray, kid: np.ndarray | None, rows: np.ndarray | None) -> np.ndarray:
    """(4 R, 2) the sub-quads of the quads ``rows`` (all: None) of ``pairs``, wall side first, four per quad: at n0,
    n1, n2, n3 (``kid``: see :func:`red_children`; None: child k of element t is 4 t + k)."""
    corner = qe.corner if rows is None else qe.corner[rows]
    p = pairs if rows is None else pairs[rows]
    i, j = corner[:, 0], corner[:, 1]
    out = np.empty((p.shape[0], 4, 2), dtype=np.int64)
    # (sub-quad, side): (element: 0 the first triangle, 1 the second; its child: a corner, or 3 the middle)
    plan = (((0, i), (0, 3)),                    # at n0: the first triangle's corner child and its middle
            ((0, (i + 1) % 3), (1, (j + 2) % 3)),  # at n1: the corner children of both
            ((1, 3), (1, j)),                    # at n2: the second's middle and its corner child
            ((0, (i + 2) % 3), (1, (j + 1) % 3)))  # at n3
    for a, sides in enumerate(plan):
        for b, (t, c) in enumerate(sides):
            if kid is None:
                out[:, a, b] = 4 * p[:, t] + c
            else:
                out[:, a, b] = kid.ravel()[4 * p[:, t] + c]
    return out.reshape(-1, 2)


def layer_refinement(mesh: Mesh, topo: EdgeTopology, mid_of_edge: np.ndarray, curved: list[str],
                     kid: np.ndarray | None = None, corners: np.ndarray | None = None) -> LayerRefinement:
    """The :class:`LayerRefinement` of a refinement of ``mesh`` (``topo`` its edges) with new node
    ``mid_of_edge[e]`` on edge e (-1: not split), ``kid`` of :func:`red_children` (None: uniform, child k of element
    e is 4 e + k) and ``corners`` (M', 3) the output's elements (for the pairs kept); ``curved``: the boundary
    groups whose new nodes are snapped."""
    pairs = mesh.quads
    qe = quad_edges(mesh, topo)
    if kid is None:
        red = None
        quads = _children(qe, pairs, None, None)
        nodes, edges = qe.nodes, qe.edges
    else:
        red = (kid[pairs] >= 0).all(axis=(1, 2))
        rq = np.flatnonzero(red)
        rest = pairs[~red]
        quads = np.concatenate([rest[_share_edge(corners[rest[:, 0]], corners[rest[:, 1]])],
                                _children(qe, pairs, kid, rq)])
        nodes, edges = qe.nodes[rq], qe.edges[rq]
    centres = mid_of_edge[edges[:, 4]]
    cols = layer_columns(mesh, topo, wall_edge_ids(mesh, topo, curved)) if curved else None
    return LayerRefinement(quads, centres, nodes, _chains(cols, qe, red, mid_of_edge), edges)


def _share_edge(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(K,) bool: triangles a (K, 3) and b (K, 3) share exactly two corners."""
    common = np.zeros(a.shape[0], dtype=np.int64)
    for i in range(3):
        common += (a[:, i] == b[:, 0]) | (a[:, i] == b[:, 1]) | (a[:, i] == b[:, 2])
    return common == 2


def distinct(ids: np.ndarray) -> np.ndarray:
    """The distinct values >= 0 of ``ids``, sorted (by a mask: quicker than a sort or a hash for many)."""
    ids = ids[ids >= 0]
    if not ids.size:
        return np.zeros(0, dtype=np.int64)
    at = np.zeros(int(ids.max()) + 1, dtype=bool)
    at[ids] = True
    return np.flatnonzero(at)


def _chains(cols: LayerColumns | None, qe: QuadEdges, red: np.ndarray | None, mid_of_edge: np.ndarray) -> np.ndarray:
    """(C, L) per column whose wall face is split: its new wall node, then for each refined quad up from the
    wall the new nodes at its bottom edge's middle (when the column reaches it through a triangle), its
    diagonal's and its top edge's, -1 past the first quad not refined (``red``: (Q,) bool; None: all)."""
    if cols is None or cols.quad.size == 0:
        return np.zeros((0, 1), dtype=np.int64)
    base = mid_of_edge[cols.wall]
    cq, cl = cols.quad[base >= 0], cols.link[base >= 0]
    ok = cq >= 0
    if red is not None:
        ok &= red[np.maximum(cq, 0)]
        ok = np.cumprod(ok, axis=1, dtype=bool)  # up to the first quad not refined
    c, k = cq.shape
    out = np.full((c, 3 * k + 1), -1, dtype=np.int64)
    out[:, 0] = base[base >= 0]
    linked = ok & (cl >= 0)
    for j, col, at in ((1, 0, linked), (2, 4, ok), (3, 2, ok)):  # bottom (through a triangle only), diagonal, top
        part = out[:, j::3]
        part[at] = mid_of_edge[qe.edges[cq[at], col]]
    return _packed(out)


def _packed(rows: np.ndarray) -> np.ndarray:
    """``rows`` with the entries >= 0 of each row moved to its front, in order (the rest -1)."""
    keep = rows >= 0
    order = np.argsort(~keep, axis=1, kind="stable")
    out = np.take_along_axis(rows, order, axis=1)
    width = int(keep.sum(axis=1).max()) if rows.size else 0
    return out[:, :max(width, 1)]


def column_marks(mesh: Mesh, topo: EdgeTopology, split: np.ndarray) -> np.ndarray | None:
    """(M,) bool: the elements of every column of quads (both triangles of each quad, and the triangles the column
    passes through) in which an edge across the column is split (a quad's bottom or top edge, or the wall face
    under it), so that the closure refines whole columns red and splits nothing else of a layer but the stack
    edges beside them; None when there is none. ``split``: (E,) bool the edges the closure splits."""
    if not mesh.quads.size:
        return None
    qe = quad_edges(mesh, topo)
    links = quad_links(mesh, topo)
    seed = split[qe.edges[:, 0]] | split[qe.edges[:, 2]]
    lq = np.flatnonzero(links.link >= 0)
    if lq.size:  # a column standing on a wall face through a triangle: that face
        te = topo.elem_edges[links.link[lq]]
        seed[lq] |= (split[te] & (topo.second[te] < 0)).any(axis=1)
    if not seed.any():
        return None
    nq = seed.size
    below = np.full(nq, -1, dtype=np.int64)
    has = links.above >= 0
    below[links.above[has]] = np.flatnonzero(has)
    inc = seed.copy()
    for step in (links.above, below):  # the whole column of each seed, up and down
        front = np.flatnonzero(seed)
        while front.size:
            front = step[front]
            front = front[front >= 0]
            front = front[~inc[front]]
            inc[front] = True
    out = np.zeros(mesh.n_elements, dtype=bool)
    out[mesh.quads[inc].ravel()] = True
    lk = links.link[inc]
    out[lk[lk >= 0]] = True
    return out
