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
    stack_weights,
    wall_edge_ids,
)
from ..mesh import Mesh
from ..topology import EdgeTopology
from ._patterns import N_PATTERN_REFS, RED_CODES
from .smooth import complex_view

__all__ = ["THIN", "LayerRefinement", "distinct", "layer_refinement", "red_children", "thin_edges"]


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
        the middle of the column (the diagonal's middle, the top edge's, ...), -1 past the column's top;
        ``chain_centre`` (C, L) the row of ``centres`` of each entry that is a centre, -1 for the others.
    still : (J,) int64
        The new nodes in the layers (on an edge of a quad's triangle or of a thin triangle, :data:`THIN`), sorted:
        not smoothed, which would tear thin cells (none listed for a uniform refinement, which smooths nothing).
    """

    quads: np.ndarray
    centres: np.ndarray
    corners: np.ndarray
    chains: np.ndarray
    chain_centre: np.ndarray
    still: np.ndarray

    def moves(self, x: np.ndarray, moving: np.ndarray, targets: np.ndarray, decay: float = STACK_DECAY):
        """The moves that go with the new wall nodes ``moving`` (sorted, none of them a centre) going to ``targets``:
        each refined quad's centre from the middle of its diagonal n1-n3 to the mean of its four corners (shifted
        by their difference when it is elsewhere, on a curved parent's map), and each chain whose wall node moves
        carried with it by :func:`~airfoilmesh.curvebase.stack_weights` of the height along the chain.

        Returns the (K,) other nodes that move and their (K, 2) targets.
        """
        cv = complex_view(x)
        c = self.corners
        shift = 0.25 * ((cv[c[:, 0]] + cv[c[:, 2]]) - (cv[c[:, 1]] + cv[c[:, 3]]))
        ch, cc = self.chains, self.chain_centre
        if ch.size and moving.size:
            pos = np.minimum(np.searchsorted(moving, ch[:, 0]), moving.size - 1)
            hit = moving[pos] == ch[:, 0]
            ch, cc, pos = ch[hit], cc[hit], pos[hit]
        else:
            ch, cc, pos = ch[:0], cc[:0], np.zeros(0, dtype=np.int64)
        ok = ch >= 0
        p = cv[np.maximum(ch, 0)]
        at = cc >= 0
        p[at] += shift[cc[at]]                                  # the chain's centres where they go
        d = complex_view(targets)[pos] - p[:, 0] if ch.size else np.zeros(0, dtype=np.complex128)
        z = np.zeros(ch.shape)
        np.cumsum(np.abs(np.diff(p, axis=1)) * ok[:, 1:], axis=1, out=z[:, 1:])
        w = stack_weights(z, z[:, -1], np.abs(d), decay)
        take = ok & (w > 0)
        take[:, 0] = False  # the wall node's own move is its snap
        alone = np.ones(self.centres.size, dtype=bool)
        alone[cc[take & at]] = False
        rows, cols = np.nonzero(take)
        nodes = np.concatenate([self.centres[alone], ch[rows, cols]])
        out = np.concatenate([cv[self.centres[alone]] + shift[alone], p[rows, cols] + w[rows, cols] * d[rows]])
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
        still = np.zeros(0, dtype=np.int64)
    else:
        red = (kid[pairs] >= 0).all(axis=(1, 2))
        rq = np.flatnonzero(red)
        rest = pairs[~red]
        quads = np.concatenate([rest[_share_edge(corners[rest[:, 0]], corners[rest[:, 1]])],
                                _children(qe, pairs, kid, rq)])
        nodes, edges = qe.nodes[rq], qe.edges[rq]
        layer = thin_edges(mesh, topo) >= 0
        layer[pairs.ravel()] = True
        still = distinct(mid_of_edge[topo.elem_edges[layer]])
    centres = mid_of_edge[edges[:, 4]]
    cols = layer_columns(mesh, topo, wall_edge_ids(mesh, topo, curved)) if curved else None
    centre_of = None
    if red is not None:  # the row of each refined quad among them
        centre_of = np.full(red.size, -1, dtype=np.int64)
        centre_of[rq] = np.arange(rq.size)
    return LayerRefinement(quads, centres, nodes, *_chains(cols, qe, red, mid_of_edge, centre_of), still)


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


def _chains(cols: LayerColumns | None, qe: QuadEdges, red: np.ndarray | None, mid_of_edge: np.ndarray,
            centre_of: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """(C, L) per column whose wall face is split: its new wall node, then for each refined quad up from the
    wall the new nodes on the edges across the column through the triangles under it (the last: its bottom
    edge; none when it stands on the quad below), on its diagonal and on its top edge, -1 past the first quad not
    refined (``red``: (Q,) bool; None: all) or missing node; and (C, L) the centre row of each diagonal's middle
    (``centre_of`` each quad's, None: the quad itself), else -1."""
    if cols is None or cols.quad.size == 0:
        return np.zeros((0, 1), dtype=np.int64), np.zeros((0, 1), dtype=np.int64)
    base = mid_of_edge[cols.wall]
    has = base >= 0
    cq, base = cols.quad[has], base[has]
    ok = cq >= 0
    if red is not None:
        ok &= red[np.maximum(cq, 0)]
        ok = np.cumprod(ok, axis=1, dtype=bool)  # up to the first quad not refined
    n = np.where(ok, cols.paths.count(np.maximum(cq, 0)), 0)
    size = np.where(ok, n + 2, 0)               # per level: the edges through its triangles, diagonal, top
    pos = 1 + np.cumsum(size, axis=1) - size
    out = np.full((cq.shape[0], 1 + int(size.sum(axis=1).max(initial=0))), -1, dtype=np.int64)
    cen = np.full(out.shape, -1, dtype=np.int64)
    out[:, 0] = base
    r, k = np.nonzero(ok)
    q, p = cq[r, k], pos[r, k]
    m = n[r, k]
    out[r, p + m] = mid_of_edge[qe.edges[q, 4]]
    cen[r, p + m] = q if centre_of is None else centre_of[q]
    out[r, p + m + 1] = mid_of_edge[qe.edges[q, 2]]
    if m.any():
        j = np.arange(m.sum()) - np.repeat(np.cumsum(m) - m, m)  # each triangle's place under its quad
        rows = np.repeat(cols.paths.start[q], m) + j
        out[np.repeat(r, m), np.repeat(p, m) + j] = mid_of_edge[cols.paths.exit[rows]]
        ok_run = np.cumprod(out >= 0, axis=1, dtype=bool)  # a triangle's edge not split ends the chain
        out[~ok_run] = -1
        cen[~ok_run] = -1
    return out, cen


THIN = 0.5
"""A triangle of a layer mesh whose shortest edge is below this fraction of its longest is thin: bisected only
across its shortest edge, refined red when another of its edges is split (``docs/design/refinement.md``)."""


def thin_edges(mesh: Mesh, topo: EdgeTopology) -> np.ndarray:
    """(M,) int64: the shortest edge of each thin element (:data:`THIN`), -1 for the others; cached on the mesh."""

    def build():
        x = mesh.nodes[:, 0] + 1j * mesh.nodes[:, 1]
        c = mesh.corners
        length = np.stack([np.abs(x[c[:, (f + 2) % 3]] - x[c[:, (f + 1) % 3]]) for f in range(3)], axis=1)
        f = np.argmin(length, axis=1)  # face f: opposite corner f
        r = np.arange(c.shape[0])
        thin = length[r, f] < THIN * length.max(axis=1)
        return np.where(thin, topo.elem_edges[r, f], -1)

    return mesh.cached("thin_edges", build)
