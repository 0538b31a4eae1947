"""The order-q node placement shared by curving and curved refinement: wall edges on their curves, blended into
their elements, numbered, and fixed where invalid by an elastic relaxation of their neighbours (certified by
:func:`airfoilmesh.highorder.jacobian_bounds`). How and why: ``docs/design/curving.md``."""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import highorder as ho
from .curvebase import LayerColumns, quad_edges, rough_parameters, stack_weights, wall_face_ends
from .errors import InputError
from .geometry.curve import BoundaryCurve
from .mesh import Mesh, corner_columns
from .topology import EdgeTopology, extend_periodic, match_faces

__all__ = [
    "FIX_LAYERS",
    "MIN_SCALED_JACOBIAN",
    "POISSON",
    "STEPS",
    "STIFFENING",
    "Assembled",
    "LayerPlacement",
    "Lattice",
    "Overrides",
    "Wall",
    "assemble",
    "chord_points",
    "face_forward",
    "fix_elements",
    "inner_order",
    "layer_placement",
    "periodic_pairs",
    "straight_points",
    "wall_edges",
]

MIN_SCALED_JACOBIAN = 0.1
"""Below this certified scaled Jacobian (min det J / max det J) a curved element counts as badly distorted and
a fix is tried (Gmsh's default ``Mesh.HighOrderThresholdMin`` is the same 0.1)."""
FIX_LAYERS = 3
"""Layers of neighbours a fix relaxes at most."""


# ------------------------------------------------------------------------------------------------ wall edges
@dataclass(frozen=True)
class Wall:
    """The wall edges (faces of curved groups): sorted edge ids, the displacement of their inner nodes from the
    straight positions, (K, q-1, 2) from the edge's smaller to its larger node, and their group's name."""

    edges: np.ndarray
    disp: np.ndarray
    group: np.ndarray
    names: tuple[str, ...]

    @classmethod
    def empty(cls, q: int, names: tuple[str, ...] = ()) -> Wall:
        """No wall edges (of order q)."""
        return cls(np.zeros(0, np.int64), np.zeros((0, q - 1, 2)), np.zeros(0, np.int64), names)

    def lookup(self, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(K,) bool: which of ``edges`` are wall edges, and (K,) their rows here (valid where True)."""
        pos = np.minimum(np.searchsorted(self.edges, edges), max(self.edges.size - 1, 0))
        hit = self.edges[pos] == edges if self.edges.size else np.zeros(edges.shape, dtype=bool)
        return hit, pos


def _node_parameters(curve: Any, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Curve parameter and distance to the curve of points that should lie on it."""
    if not isinstance(curve, BoundaryCurve):
        _, t, dist = curve.project(xy)
        return t, dist
    _, t, dist = curve.project(xy, t_guess=rough_parameters(curve, xy))
    off = np.flatnonzero(dist > 1e-9 * curve.length)
    if off.size:  # a node off the curve (a foreign mesh): the global closest point
        _, t[off], dist[off] = curve.project(xy[off])
    return t, dist


def wall_edges(base: Mesh, topo: EdgeTopology, curves: Mapping[str, Any], q: int) -> Wall:
    """The faces of the curved groups of ``base`` (a straight mesh, ``topo`` its edges) with their q-1 inner nodes
    on the curve, evenly in its parameter, the short way round; an InputError names a face of a group that is
    not a boundary edge, or whose curve does not follow it (wrong geometry)."""
    x = base.nodes
    k = np.arange(1, q) / q
    edges, disp, group = [], [], []
    for g, (name, curve) in enumerate(curves.items()):
        faces = base.boundaries[name]
        ids = match_faces(topo, faces, base.n_nodes)
        bad = (ids < 0) | (topo.second[np.maximum(ids, 0)] >= 0)
        if bad.any():
            a, b = faces[np.flatnonzero(bad)[0]] + 1
            raise InputError(f"face ({a}, {b}) (1-based) of group {name!r} is not a boundary edge of the mesh")
        ab = topo.nodes_of(ids)
        ends, inv = np.unique(ab, return_inverse=True)
        t_end, dist = _node_parameters(curve, x[ends])
        inv = inv.reshape(-1, 2)
        ta, tb = t_end[inv].T
        L = curve.length
        d = tb - ta
        d -= L * np.rint(d / L)  # the short way round, across the parameter seam if need be
        chord = np.hypot(*(x[ab[:, 1]] - x[ab[:, 0]]).T)
        # The curve must follow the group: each face's nodes near it, and as far apart along it as in space.
        off = dist[inv].max(axis=1)
        bad = (off > 0.1 * chord) | (np.abs(d) > 2.0 * chord + 1e-9 * L)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            a, b = ab[i] + 1
            raise InputError(f"face ({a}, {b}) (1-based) of group {name!r}, {chord[i]:.4g} long: its nodes are "
                             f"{abs(d[i]):.4g} apart along the curve and up to {off[i]:.3g} off it; the curve does "
                             "not follow the group there (wrong geometry for this mesh?)")
        far = dist > 1e-9 * L
        if far.any():
            warnings.warn(f"{int(far.sum())} node(s) of group {name!r} are up to {dist.max():.3g} off its curve; "
                          "the edge nodes between them are put on the curve", stacklevel=4)
        pos = curve.evaluate((ta[:, None] + d[:, None] * k).ravel()).reshape(-1, q - 1, 2)
        straight = chord_points(x, ab[:, 0], ab[:, 1], q)
        edges.append(ids)
        disp.append(pos - straight)
        group.append(np.full(ids.size, g))
    if not edges:
        return Wall.empty(q, tuple(curves))
    ids = np.concatenate(edges)
    ids, first = np.unique(ids, return_index=True)
    return Wall(ids, np.concatenate(disp)[first], np.concatenate(group)[first], tuple(curves))


# ---------------------------------------------------------------------------------------------- assembly
@dataclass(frozen=True)
class Overrides:
    """Placements made by fixes: displacements of edges' inner nodes (smaller to larger node) and of elements'
    interior nodes; each id array sorted and unique."""

    edges: np.ndarray
    edge_disp: np.ndarray
    elems: np.ndarray
    interior: np.ndarray

    @classmethod
    def empty(cls, q: int) -> Overrides:
        ni = (q - 1) * (q - 2) // 2
        return cls(np.zeros(0, np.int64), np.zeros((0, q - 1, 2)), np.zeros(0, np.int64), np.zeros((0, ni, 2)))

    def merged(self, edges, edge_disp, elems, interior) -> Overrides:
        """These placements with new ones added (a new one replaces an old one of the same id)."""
        e, i1 = np.unique(np.concatenate([edges, self.edges]), return_index=True)
        m, i2 = np.unique(np.concatenate([elems, self.elems]), return_index=True)
        return Overrides(e, np.concatenate([edge_disp, self.edge_disp])[i1], m,
                          np.concatenate([interior, self.interior])[i2])


@dataclass(frozen=True)
class Lattice:
    """Per-order constants: corner and face-inner columns, interior columns and barycentrics, the blend."""

    q: int
    corner_cols: tuple[int, int, int]
    face_cols: np.ndarray      # (3, q-1) columns of each face's inner nodes, in face order
    inner_cols: np.ndarray     # (ni,) columns of the interior nodes
    bary: np.ndarray           # (n, 3) barycentrics of every node
    blend: np.ndarray          # (3, ni, q-1)
    sub: np.ndarray            # (q*q, 3) the straight sub-triangles of the lattice (local columns)

    @classmethod
    def of(cls, q: int) -> Lattice:
        ref = ho.reference_nodes(q)
        ij = np.rint(ref * q).astype(int)
        inner = np.flatnonzero((ij[:, 0] > 0) & (ij[:, 1] > 0) & (ij.sum(axis=1) < q))
        bary = np.stack([1.0 - ref[:, 0] - ref[:, 1], ref[:, 0], ref[:, 1]], axis=1)

        def idx(i, j):
            return j * (q + 1) - j * (j - 1) // 2 + i

        sub = []
        for j in range(q):
            for i in range(q - j):
                sub.append((idx(i, j), idx(i + 1, j), idx(i, j + 1)))
                if i + j < q - 1:
                    sub.append((idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)))
        return cls(q, corner_columns(q), ho.face_nodes(q)[:, 1:-1], inner, bary, ho.edge_blend(q),
                   np.array(sub, dtype=np.int64))


def face_forward(corners: np.ndarray) -> np.ndarray:
    """(M, 3) bool: face f (from corner f+1 to corner f+2) runs from its edge's smaller node to its larger."""
    return np.stack([corners[:, (f + 1) % 3] < corners[:, (f + 2) % 3] for f in range(3)], axis=1)


def inner_order(fwd: np.ndarray, q: int) -> np.ndarray:
    """(..., q-1): the edge-node rank (smaller-to-larger) of each inner node of a face, in face order."""
    k = np.arange(q - 1)
    return np.where(fwd[..., None], k, q - 2 - k)


@dataclass(frozen=True)
class Assembled:
    """The order-q elements and their nodes as :func:`assemble` numbers them (0-based)."""

    nodes: np.ndarray          # (N', 2) all nodes
    elems: np.ndarray          # (Mc,) input ids of the order-q elements, sorted
    conn: np.ndarray           # (Mc, n) their node indices
    moved: np.ndarray          # (Mc,) bool: a high-order node moved from its straight position
    used_edges: np.ndarray     # (Eu,) edges with inner nodes, sorted
    slot: np.ndarray           # (E,) rank of each edge among used_edges (-1: none)


def chord_points(x: np.ndarray, a: np.ndarray, b: np.ndarray, q: int) -> np.ndarray:
    """(K, q-1, 2): the points at s = 1/q .. (q-1)/q on the straight segments from nodes a to nodes b."""
    xa = np.take(x, a, axis=0)
    d = np.take(x, b, axis=0)
    d -= xa
    out = np.empty((a.size, q - 1, 2))
    for i in range(1, q):
        np.multiply(d, i / q, out=out[:, i - 1])
        out[:, i - 1] += xa
    return out


def straight_points(x: np.ndarray, corners: np.ndarray, bary: np.ndarray) -> np.ndarray:
    """(M, P, 2): the points of barycentrics ``bary`` (P, 3) in the straight triangles ``corners`` (M, 3)."""
    out = np.zeros((corners.shape[0], bary.shape[0], 2))
    for j in range(3):
        xc = np.take(x, corners[:, j], axis=0)
        for i in range(bary.shape[0]):
            out[:, i] += bary[i, j] * xc
    return out


def assemble(base: Mesh, topo: EdgeTopology, lat: Lattice, in_q: np.ndarray, wall: Wall,
              over: Overrides) -> Assembled:
    """The elements ``in_q`` ((M,) bool) of ``base`` made of order q: every edge's inner nodes straight, moved
    by ``wall`` and by the fixes' placements ``over``, blended into the interior nodes; the corners first, then
    the edge nodes edge by edge (smaller to larger end node), then the interior nodes element by element."""
    q, x, n0 = lat.q, base.nodes, base.n_nodes
    C = np.flatnonzero(in_q)
    corners = base.corners[C]
    ee = topo.elem_edges[C]
    fwd = face_forward(corners)
    used = np.zeros(topo.n_edges, dtype=bool)
    used[ee.ravel()] = True
    used_ids = np.flatnonzero(used)
    slot = np.cumsum(used, dtype=np.int64) - 1
    slot[~used] = -1

    ab = topo.nodes_of(used_ids)
    edge_pos = chord_points(x, ab[:, 0], ab[:, 1], q)
    disp = np.zeros_like(edge_pos)
    moved_edge = np.zeros(used_ids.size, dtype=bool)
    for ids, d in ((wall.edges, wall.disp), (over.edges, over.edge_disp)):
        disp[slot[ids]] = d
        moved_edge[slot[ids]] = True
    edge_pos += disp

    ni = lat.inner_cols.size
    interior = straight_points(x, corners, lat.bary[lat.inner_cols])
    mv = moved_edge[slot[ee]]
    rows = np.flatnonzero(mv.any(axis=1))
    if ni and rows.size:
        face_disp = disp[slot[ee[rows]][..., None], inner_order(fwd[rows], q)]  # (R, 3, q-1, 2), face order
        interior[rows] += np.einsum("kim,rkmc->ric", lat.blend, face_disp)
    moved = mv.any(axis=1)
    if over.elems.size:
        at = np.searchsorted(C, over.elems)
        if ni:
            interior[at] = straight_points(x, corners[at], lat.bary[lat.inner_cols]) + over.interior
        moved[at] = True

    conn = np.empty((C.size, lat.bary.shape[0]), dtype=np.int64)
    conn[:, list(lat.corner_cols)] = corners
    for f in range(3):
        conn[:, lat.face_cols[f]] = n0 + slot[ee[:, f], None] * (q - 1) + inner_order(fwd[:, f], q)
    base_int = n0 + used_ids.size * (q - 1)
    conn[:, lat.inner_cols] = base_int + np.arange(C.size)[:, None] * ni + np.arange(ni)
    nodes = np.concatenate([x, edge_pos.reshape(-1, 2), interior.reshape(-1, 2)])
    return Assembled(nodes, C, conn, moved, used_ids, slot)


# -------------------------------------------------------------------------------------------- layer columns
@dataclass(frozen=True)
class LayerPlacement:
    """The high-order nodes of the elements of layer columns, the wall's curvature carried up each column.

    Attributes
    ----------
    over : Overrides
        Their placements: the inner nodes of the column's edges across it and of its quads' diagonals, and every
        element's interior nodes.
    elems : (K,) int64
        The elements of the columns, sorted (``over.elems``).
    level : (K,) int64
        The layer of each: its quad's level in its column (0 on the wall).
    lattice : (K, n, 2) float64 or None
        With ``full=True``: the displacement of every lattice node of each element.
    """

    over: Overrides
    elems: np.ndarray
    level: np.ndarray
    lattice: np.ndarray | None = None


def _side_heights(base: Mesh, qn: np.ndarray, ok: np.ndarray, a: np.ndarray, b: np.ndarray):
    """Heights along a column's left side (n0, n3 of each level's quad) and right side (n1, n2): (C, K, 2) each
    (bottom and top corner), and the nodes under each level on each side with their heights, (C, K) each."""
    x = base.nodes[:, 0] + 1j * base.nodes[:, 1]
    out = []
    for lo, bottom, top, first in ((3, 0, 3, a), (2, 1, 2, b)):
        under = np.concatenate([first[:, None], qn[:, :-1, lo]], axis=1)  # the side's node under each quad
        steps = np.stack([np.abs(x[qn[..., bottom]] - x[under]), np.abs(x[qn[..., top]] - x[qn[..., bottom]])], 2)
        z = np.cumsum((steps * ok[..., None]).reshape(ok.shape[0], -1), axis=1).reshape(ok.shape + (2,))
        z_under = np.concatenate([np.zeros((ok.shape[0], 1)), z[:, :-1, 1]], axis=1)
        out.append((z, under, z_under))
    return out


def layer_placement(base: Mesh, topo: EdgeTopology, lat: Lattice, wall: Wall, cols: LayerColumns,
                    full: bool = False) -> LayerPlacement:
    """The wall's displacement from each column's face, delta(s) at s = i/q across the column (s = 0 on its left
    side, 1 on its right), carried up as ``D = delta(s) w``, w the weight of
    :func:`~airfoilmesh.curvebase.stack_weights` at the element's corners (by their height along the column's
    side), linear in the element: 1 on the wall, 0 at the column's top. So each edge across the column is the
    wall's curve scaled by the weights at its ends, the same from both elements on it; the side edges (s = 0,
    1) and the column's top stay straight; lattice nodes have s in {i/q}, where delta is known
    (``docs/design/curving.md``, "Layer meshes"). ``base`` straight, ``cols`` on ``wall``'s edges; ``full``: also
    the displacement of every lattice node of each element."""
    q = lat.q
    hit, row = wall.lookup(cols.wall)
    keep = np.flatnonzero(hit & (cols.quad[:, 0] >= 0))
    if not keep.size:
        n = lat.bary.shape[0]
        return LayerPlacement(Overrides.empty(q), np.zeros(0, np.int64), np.zeros(0, np.int64),
                              np.zeros((0, n, 2)) if full else None)
    cols = LayerColumns(cols.quad[keep], cols.wall[keep], cols.paths)
    paths = cols.paths
    qe = quad_edges(base, topo)
    ok = cols.quad >= 0
    qn = qe.nodes[np.maximum(cols.quad, 0)]                            # (C, K, 4)
    a, b = wall_face_ends(base, topo, cols.wall)
    delta = np.zeros((keep.size, q + 1, 2))                            # the wall's displacement from a to b
    disp = wall.disp[row[keep]]
    delta[:, 1:q] = np.where((a < b)[:, None, None], disp, disp[:, ::-1])
    move = np.hypot(delta[..., 0], delta[..., 1]).max(axis=1)
    (zl, ul, zul), (zr, ur, zur) = _side_heights(base, qn, ok, a, b)
    top_l, top_r = zl.reshape(zl.shape[0], -1)[:, -1], zr.reshape(zr.shape[0], -1)[:, -1]

    def weight(z, c, side_top):  # the stack weights at heights z (K,) of columns c (K,)
        return stack_weights(z[:, None], side_top[c], move[c])[:, 0]

    ci, ki = np.nonzero(ok)
    quad = cols.quad[ci, ki]
    # each element of the columns: its corners' s and w. A quad's: n0..n3 at s = 0, 1, 1, 0; the triangles under
    # it: their nodes on the left (s = 0) and right (s = 1) sides between its quad and the one below
    nodes4 = qn[ci, ki]
    s4 = np.array([0.0, 1.0, 1.0, 0.0])
    w4 = np.stack([weight(zl[ci, ki, 0], ci, top_l), weight(zr[ci, ki, 0], ci, top_r),
                   weight(zr[ci, ki, 1], ci, top_r), weight(zl[ci, ki, 1], ci, top_l)], axis=1)
    elems = [base.quads[quad, 0], base.quads[quad, 1]]
    corner_s = [s4, s4]
    corner_nodes = [nodes4, nodes4]
    corner_w = [w4, w4]
    level = [ki, ki]
    owner = [np.arange(ci.size)] * 2
    m = paths.count(quad)
    if m.any():  # the triangles under the quads
        lvl = np.repeat(np.arange(ci.size), m)
        rows = np.repeat(paths.start[quad], m) + np.arange(m.sum()) - np.repeat(np.cumsum(m) - m, m)
        right = paths.third_right[rows]
        c3 = np.stack([paths.left[rows], paths.right[rows], paths.third[rows]], axis=1)
        s3 = np.stack([np.zeros(rows.size), np.ones(rows.size), right.astype(float)], axis=1)
        x = base.nodes[:, 0] + 1j * base.nodes[:, 1]
        cl, kl = ci[lvl], ki[lvl]

        def side_w(node, on_right):  # a node's weight by its height along its side, above the node under the level
            z = np.where(on_right, zur[cl, kl] + np.abs(x[node] - x[ur[cl, kl]]),
                         zul[cl, kl] + np.abs(x[node] - x[ul[cl, kl]]))
            return np.where(on_right, weight(z, cl, top_r), weight(z, cl, top_l))

        w3 = np.stack([side_w(c3[:, 0], False), side_w(c3[:, 1], True), side_w(c3[:, 2], right)], axis=1)
        elems.append(paths.tri[rows])
        corner_s.append(s3)
        corner_nodes.append(c3)
        corner_w.append(w3)
        level.append(kl)
        owner.append(lvl)
    elem = np.concatenate(elems)
    ec = base.corners[elem]
    sig = np.empty(ec.shape)
    wts = np.empty(ec.shape)
    start = 0
    for nodes, s_, w_ in zip(corner_nodes, corner_s, corner_w):  # each element's corners among its nodes
        r = slice(start, start + nodes.shape[0])
        slot = np.argmax(ec[r][:, :, None] == nodes[:, None, :], axis=2)
        sig[r] = (np.broadcast_to(s_, nodes.shape) if s_.ndim == 1 else s_)[np.arange(nodes.shape[0])[:, None], slot]
        wts[r] = np.take_along_axis(w_, slot, axis=1)
        start += nodes.shape[0]
    dc = delta[ci[np.concatenate(owner)]]                              # (R, q+1, 2)

    def disp_at(r: np.ndarray, bary: np.ndarray) -> np.ndarray:
        """(K, P, 2) D at barycentrics bary (K, P, 3) of elements rows r."""
        i = np.rint(np.einsum("kpj,kj->kp", bary, sig[r]) * q).astype(np.int64)
        w = np.einsum("kpj,kj->kp", bary, wts[r])
        return np.take_along_axis(dc[r], i[..., None].repeat(2, axis=2), axis=1) * w[..., None]

    every = np.arange(elem.size)
    ni = lat.inner_cols.size
    interior = disp_at(every, np.broadcast_to(lat.bary[lat.inner_cols], (every.size, ni, 3))) if ni else \
        np.zeros((every.size, 0, 2))
    # the edges that move, each once: a quad's bottom from its first triangle (but the wall face, and where the
    # triangles under it have it), its diagonal; its top from its second where triangles stand on it; each
    # triangle's way out
    n = ci.size
    i_e, j_f = qe.corner[quad, 0], qe.corner[quad, 1]
    nxt = np.zeros(n, dtype=bool)
    inner = ki + 1 < ok.shape[1]
    nxt[inner] = paths.count(np.maximum(cols.quad[ci[inner], ki[inner] + 1], 0)) * ok[ci[inner], ki[inner] + 1] > 0
    low = (ki > 0) & (m == 0)
    faces = [(every[:n][low], ((i_e + 2) % 3)[low]), (every[:n], i_e), (n + every[:n][nxt], ((j_f + 2) % 3)[nxt])]
    if m.any():
        tr = 2 * n + np.arange(rows.size)
        gone = np.where(paths.third_right[rows], paths.right[rows], paths.left[rows])  # the way out: opposite it
        faces.append((tr, np.argmax(ec[tr] == gone[:, None], axis=1)))
    fwd = face_forward(ec)
    ee = topo.elem_edges[elem]
    ids, moved = [], []
    for r, f in faces:
        if not r.size:
            continue
        d = disp_at(r, lat.bary[lat.face_cols[f]])                         # (K, q-1, 2) in face order
        ordered = np.empty_like(d)
        np.put_along_axis(ordered, inner_order(fwd[r, f], q)[..., None].repeat(2, axis=2), d, axis=1)
        ids.append(ee[r, f])
        moved.append(ordered)
    ids, moved = np.concatenate(ids), np.concatenate(moved)
    oe, oi = np.argsort(ids), np.argsort(elem)
    level = np.concatenate(level)
    lattice = disp_at(oi, np.broadcast_to(lat.bary, (oi.size,) + lat.bary.shape)) if full else None
    return LayerPlacement(Overrides(ids[oe], moved[oe], elem[oi], interior[oi]), elem[oi], level[oi], lattice)


# --------------------------------------------------------------------------------------------------- fixes
def _layers(corners: np.ndarray, n_nodes: int, seeds: np.ndarray, layers: int) -> np.ndarray:
    """Sorted elements within ``layers`` corner-sharing layers of ``seeds`` (seeds included)."""
    mask = np.zeros(corners.shape[0], dtype=bool)
    mask[seeds] = True
    for _ in range(layers):
        at = np.zeros(n_nodes, dtype=bool)
        at[corners[mask].ravel()] = True
        mask = at[corners].any(axis=1)
    return np.flatnonzero(mask)


# The relaxation: incremental linear elasticity, each cell stiffened by area**-STIFFENING, loaded in STEPS steps
# (why, and how the values were chosen: docs/design/curving.md, "The relaxation fix-up").
POISSON = 0.3
STIFFENING = 2.0
STEPS = 4


def _p1_elasticity(pos: np.ndarray, tris: np.ndarray):
    """Sparse P1 linear-elasticity stiffness (plane strain, Poisson ratio ``POISSON``) of a triangulation, degrees
    of freedom ``2 * node + component``; each triangle's modulus is ``area**-STIFFENING``."""
    from scipy.sparse import coo_matrix

    nu, chi = POISSON, STIFFENING
    p = pos[tris]  # (T, 3, 2)
    b = p[:, [1, 2, 0], 1] - p[:, [2, 0, 1], 1]
    c = p[:, [2, 0, 1], 0] - p[:, [1, 2, 0], 0]
    area2 = b[:, 0] * c[:, 1] - b[:, 1] * c[:, 0]
    T = tris.shape[0]
    B = np.zeros((T, 3, 6))
    B[:, 0, 0::2] = b
    B[:, 1, 1::2] = c
    B[:, 2, 0::2] = c
    B[:, 2, 1::2] = b
    B /= area2[:, None, None]
    D = np.array([[1 - nu, nu, 0], [nu, 1 - nu, 0], [0, 0, (1 - 2 * nu) / 2]]) / ((1 + nu) * (1 - 2 * nu))
    area = 0.5 * area2
    k = np.einsum("tki,kl,tlj->tij", B, D, B) * (area ** (1.0 - chi))[:, None, None]
    dof = (2 * tris[:, :, None] + np.arange(2)).reshape(T, 6)
    rows = np.repeat(dof, 6, axis=1).ravel()
    cols = np.tile(dof, (1, 6)).ravel()
    n = 2 * pos.shape[0]
    return coo_matrix((k.ravel(), (rows, cols)), shape=(n, n)).tocsr()


@dataclass(frozen=True)
class _Relaxed:
    patch: np.ndarray          # (P,) elements of the patch (input ids), sorted
    X: np.ndarray              # (P, n, 2) their relaxed node coordinates
    component: np.ndarray      # (P,) connected piece of the patch each belongs to
    edges: np.ndarray          # (K,) edges inside the patch (both elements in it), sorted
    edge_disp: np.ndarray      # (K, q-1, 2)
    interior: np.ndarray       # (P, ni, 2)


def _relax(base: Mesh, topo: EdgeTopology, lat: Lattice, patch: np.ndarray, wall: Wall,
           over: Overrides) -> _Relaxed:
    """Elastic extension of the fixed displacements (corners 0; wall edges on the curve; the patch's outer
    edges as they are) into the other high-order nodes of a patch, on the sub-lattice triangulation."""
    from scipy.sparse.csgraph import connected_components
    from scipy.sparse.linalg import splu

    q, x, n0 = lat.q, base.nodes, base.n_nodes
    ni = lat.inner_cols.size
    corners = base.corners[patch]
    ee = topo.elem_edges[patch]
    fwd = face_forward(corners)
    in_patch = np.zeros(base.n_elements, dtype=bool)
    in_patch[patch] = True

    # Keys of every lattice node: corners by node, edge nodes by (edge, rank), interior nodes by element.
    n = lat.bary.shape[0]
    keys = np.empty((patch.size, n), dtype=np.int64)
    keys[:, list(lat.corner_cols)] = corners
    for f in range(3):
        keys[:, lat.face_cols[f]] = n0 + ee[:, f, None] * (q - 1) + inner_order(fwd[:, f], q)
    edge_end = n0 + topo.n_edges * (q - 1)
    keys[:, lat.inner_cols] = edge_end + patch[:, None] * ni + np.arange(ni)
    uniq, loc = np.unique(keys, return_inverse=True)
    loc = loc.reshape(keys.shape)
    straight = straight_points(x, corners, lat.bary)
    pos = np.empty((uniq.size, 2))
    pos[loc.ravel()] = straight.reshape(-1, 2)

    # Fixed values: corners 0; inner nodes of edges with an element outside the patch: their current
    # displacement (the wall's, a former fix's, or 0: straight); interior nodes and inner edges: unknown.
    g = np.zeros((uniq.size, 2))
    known = uniq < n0
    is_edge = (uniq >= n0) & (uniq < edge_end)
    e_of = (uniq[is_edge] - n0) // (q - 1)
    r_of = (uniq[is_edge] - n0) % (q - 1)
    both = topo.elems_of(e_of)
    inside = (both[:, 1] >= 0) & in_patch[np.maximum(both, 0)].all(axis=1)
    ke = np.flatnonzero(is_edge)
    fixed_edge = ke[~inside]
    e_fixed, r_fixed = e_of[~inside], r_of[~inside]
    hit, at = wall.lookup(e_fixed)
    g[fixed_edge[hit]] = wall.disp[at[hit], r_fixed[hit]]
    if over.edges.size:
        opos = np.minimum(np.searchsorted(over.edges, e_fixed), over.edges.size - 1)
        ohit = (over.edges[opos] == e_fixed) & ~hit
        g[fixed_edge[ohit]] = over.edge_disp[opos[ohit], r_fixed[ohit]]
    known[fixed_edge] = True

    tris = loc[:, lat.sub].reshape(-1, 3)
    unknown = (2 * np.flatnonzero(~known)[:, None] + np.arange(2)).ravel()
    kn = (2 * np.flatnonzero(known)[:, None] + np.arange(2)).ravel()
    u = np.zeros(2 * uniq.size)
    step = g.ravel()[kn] / STEPS
    for _ in range(STEPS):
        # Incremental loading: each step is a linear elastic solve on the deformed sub-cells, so cells that
        # shrink get stiffer and pass the wall's bending on to their neighbours.
        A = _p1_elasticity(pos + u.reshape(-1, 2), tris)
        u[kn] += step
        if unknown.size:
            u[unknown] += splu(A[unknown][:, unknown].tocsc()).solve(-(A[unknown][:, kn] @ step))
    u = u.reshape(-1, 2)
    _, label = connected_components(A[0::2, 0::2], directed=False)

    inner_keys = ke[inside]
    inner_e, inner_r = e_of[inside], r_of[inside]
    edges = np.unique(inner_e)
    edge_disp = np.zeros((edges.size, q - 1, 2))
    edge_disp[np.searchsorted(edges, inner_e), inner_r] = u[inner_keys]
    X = straight + u[loc]
    interior = u[loc[:, lat.inner_cols]] if ni else np.zeros((patch.size, 0, 2))
    return _Relaxed(patch, X, label[loc[:, 0]], edges, edge_disp, interior)


def fix_elements(base: Mesh, topo: EdgeTopology, lat: Lattice, in_q: np.ndarray, wall: Wall, over: Overrides,
         candidates: np.ndarray, before: np.ndarray, invalid: np.ndarray):
    """Relax 1, 2, ... FIX_LAYERS layers round the candidate elements (input ids, with their scaled Jacobian
    ``before`` and whether they are ``invalid``).

    A connected piece of a patch is kept when all its elements are certified and its worst scaled Jacobian is
    better than its candidates' best so far; candidates go on to the next layer count while that is below
    :data:`MIN_SCALED_JACOBIAN`. Returns the new ``in_q``, overrides, the fixed and relaxed element sets and the
    candidates no relaxation made valid.
    """
    in_q = in_q.copy()
    best = before.astype(np.float64).copy()
    ok = ~invalid
    fixed, relaxed = set(), set()
    todo = np.arange(candidates.size)
    for layers in range(1, FIX_LAYERS + 1):
        if todo.size == 0:
            break
        patch = _layers(base.corners, base.n_nodes, candidates[todo], layers)
        r = _relax(base, topo, lat, patch, wall, over)
        b = ho.jacobian_bounds(r.X)
        comp_of_cand = r.component[np.searchsorted(patch, candidates[todo])]
        n_comp = int(r.component.max()) + 1
        good_comp = np.ones(n_comp, dtype=bool)
        np.logical_and.at(good_comp, r.component, b.certified)
        new_min = np.full(n_comp, np.inf)
        np.minimum.at(new_min, r.component, b.scaled)
        old_min = np.full(n_comp, np.inf)
        np.minimum.at(old_min, comp_of_cand, best[todo])
        good_comp &= new_min > old_min
        good = good_comp[r.component]
        if good.any():
            g_edges = np.isin(r.edges, _edges_of(topo, patch[good]))
            over = over.merged(r.edges[g_edges], r.edge_disp[g_edges], patch[good], r.interior[good])
            in_q[patch[good]] = True
            relaxed.update(patch[good].tolist())
            won = todo[good_comp[comp_of_cand]]
            fixed.update(candidates[won].tolist())
            best[won] = new_min[comp_of_cand[good_comp[comp_of_cand]]]
            ok[won] = True
        todo = todo[best[todo] < MIN_SCALED_JACOBIAN]
    return in_q, over, fixed, relaxed, candidates[~ok]


def _edges_of(topo: EdgeTopology, elems: np.ndarray) -> np.ndarray:
    return np.unique(topo.elem_edges[elems])


# ------------------------------------------------------------------------------------------------ periodic
def periodic_pairs(base: Mesh, topo: EdgeTopology, slot: np.ndarray, q: int) -> list[tuple[str, np.ndarray]]:
    """Periodic groups of ``base`` with the pairs of the inner nodes of periodic edges appended
    (:func:`~airfoilmesh.topology.extend_periodic`); ``slot`` (E,) is each edge's rank among the edges with inner
    nodes (-1: none), node ``N + slot * (q-1) + k`` its k-th inner node from its smaller end."""
    n0, k = base.n_nodes, np.arange(q - 1)

    def node_pairs(e1: np.ndarray, e2: np.ndarray, same: np.ndarray) -> np.ndarray:
        mine = n0 + slot[e1, None] * (q - 1) + k
        theirs = n0 + slot[e2, None] * (q - 1) + np.where(same[:, None], k, q - 2 - k)
        return np.stack([mine.ravel(), theirs.ravel()], axis=1)

    return extend_periodic(base.periodic, topo, slot >= 0, node_pairs)
