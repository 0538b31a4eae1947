"""Refinement of curved (order-q) meshes: every child on its parent's map, new wall nodes on the true curve, each
child certified (inheriting its parent's certificate where it can). How and why: ``docs/design/curving.md``,
"Curved refinement"."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from .. import highorder as ho
from ..curvebase import layer_columns
from ..curving_engine import (
    Lattice,
    Overrides,
    Wall,
    assemble,
    chord_points,
    face_forward,
    fix_elements,
    inner_order,
    layer_placement,
    periodic_pairs,
    straight_points,
    wall_edges,
)
from ..errors import InputError, MeshError
from ..mesh import Mesh, corner_columns, frozen
from ..topology import FACE_OF_HALF_EDGE, mesh_edges
from ._patterns import N_PATTERN_REFS, RED_CODES, reference_coordinates
from ._plan import Plan
from ._snap import place

__all__ = ["CurvedRefinement", "finish_curved"]

_BLOCK = 1 << 14  # elements per block of the passes over all children (their temporaries stay in cache)


# ---------------------------------------------------------------------------------------------- inputs
def _orders(source: Mesh) -> tuple[np.ndarray, int]:
    orders = np.array(source.orders, dtype=np.int64)
    high = sorted(set(orders[orders > 1].tolist()))
    if len(high) > 1:
        raise MeshError(f"refinement keeps one curved order; this mesh has element groups of orders "
                        f"{'/'.join(map(str, source.orders))}")
    return orders, (high[0] if high else 1)


def _group_order(source: Mesh, plan: Plan) -> tuple[np.ndarray, list[np.ndarray]]:
    """The group of every output element (its parent's) and the output elements of each group, in plan order."""
    sizes = [len(g) for g in source.element_groups]
    group_of = np.repeat(np.arange(len(sizes)), sizes)[plan.parent]
    order = np.argsort(group_of, kind="stable")
    bounds = np.searchsorted(group_of[order], np.arange(len(sizes) + 1))
    return group_of, [order[bounds[g]:bounds[g + 1]] for g in range(len(sizes))]


def _parent_nodes(source: Mesh, orders: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The node coordinates (Mq, n, 2) of the input's order-q elements (groups in order) and the row there of
    every input element (-1: order 1)."""
    row_of = np.full(source.n_elements, -1, dtype=np.int64)
    start, rows, blocks = 0, 0, []
    for g, grp in enumerate(source.element_groups):
        if orders[g] > 1:
            row_of[start:start + len(grp)] = rows + np.arange(len(grp))
            rows += len(grp)
            blocks.append(source.nodes[grp])
        start += len(grp)
    return np.concatenate(blocks), row_of


def _conforming(source: Mesh, topo, orders: np.ndarray) -> np.ndarray:
    """(M,) bool: input elements every face of which shared with an order-q element shares its nodes too (the same
    node ids, in reverse order), so that the two maps agree on it exactly."""
    q = int(orders.max())
    w = q + 1
    faces = ho.face_nodes(q).ravel()
    rows = np.full((source.n_elements, faces.size), -1, dtype=np.int64)  # each element's face nodes, face by face
    start = 0
    for g, grp in enumerate(source.element_groups):
        if orders[g] > 1:
            rows[start:start + len(grp)] = grp[:, faces]
        start += len(grp)
    two = np.flatnonzero(topo.second >= 0)
    ea, eb = topo.first[two] // 3, topo.second[two] // 3
    both = (rows[ea, 0] >= 0) & (rows[eb, 0] >= 0)
    ea, eb, two = ea[both], eb[both], two[both]
    fa, fb = FACE_OF_HALF_EDGE[topo.first[two] % 3], FACE_OF_HALF_EDGE[topo.second[two] % 3]
    na = rows[ea[:, None], fa[:, None] * w + np.arange(w)]
    nb = rows[eb[:, None], fb[:, None] * w + np.arange(w)[::-1]]
    bad = ~(na == nb).all(axis=1)
    ok = np.ones(source.n_elements, dtype=bool)
    ok[ea[bad]] = False
    ok[eb[bad]] = False
    return ok


# ------------------------------------------------------------------------------------------ the children
def _mapped_reference_nodes(tri: np.ndarray, q: int) -> np.ndarray:
    """(K, n, 2): the order-q reference nodes of children with reference corners tri (K, 3, 2), in their parent."""
    r = ho.reference_nodes(q)
    return tri[:, None, 0] + r[None, :, :1] * (tri[:, None, 1] - tri[:, None, 0]) + r[None, :, 1:] * (
        tri[:, None, 2] - tri[:, None, 0])


def _child_matrix(tri: np.ndarray, q: int) -> np.ndarray:
    """(n, n): a child's nodes from its parent's, for a child of reference corners tri (3, 2)."""
    return ho.lagrange(q, _mapped_reference_nodes(tri[None], q)[0])


def _child_nodes(Xp: np.ndarray, parents: np.ndarray, codes: np.ndarray, table: np.ndarray, q: int,
                 uniform: bool) -> np.ndarray:
    """(K, n, 2) the parent's map at each child's reference nodes, one matrix per reference triangle of the
    split patterns (a few dozen); the rows of children of removed families (codes from ``N_PATTERN_REFS``) are
    left for :func:`_family_child_nodes`. The map is taken relative to the parent's first node, so its rounding
    is relative to the element's size. ``uniform``: the children are the red ones of the rows of Xp, four by
    four."""
    n = Xp.shape[1]
    if uniform:
        L = np.concatenate([_child_matrix(table[c], q) for c in RED_CODES])  # (4 n, n)
        X = np.empty((Xp.shape[0], 4 * n, 2))
        for i in range(0, Xp.shape[0], _BLOCK):
            P = Xp[i:i + _BLOCK]
            np.matmul(L, P - P[:, :1], out=X[i:i + _BLOCK])
            X[i:i + _BLOCK] += P[:, :1]
        return X.reshape(-1, n, 2)
    X = np.empty((parents.size, n, 2))
    rows = np.flatnonzero(codes < N_PATTERN_REFS)
    order = rows[np.argsort(codes[rows], kind="stable")]
    kinds, cuts = np.unique(codes[order], return_index=True)
    cuts = np.append(cuts, order.size)
    for k, code in enumerate(kinds):
        sel = order[cuts[k]:cuts[k + 1]]
        P = Xp[parents[sel]]
        P0 = P[:, :1].copy()
        P -= P0
        X[sel] = np.matmul(_child_matrix(table[code], q), P)
        X[sel] += P0
    return X


def _family_child_nodes(Xp: np.ndarray, row_of: np.ndarray, x: np.ndarray, base_corners: np.ndarray,
                        members: np.ndarray, corners: np.ndarray, lat: Lattice) -> np.ndarray:
    """(R, n, 2) the nodes of children of removed families on the piecewise map of their family's triangle.

    The triangle is the union of its members (input elements), whose maps agree on the edges they share; each
    node is put on the map of the member containing its straight position (the member where its barycentric
    coordinates are least negative), at those coordinates; an order-1 member's map is the identity. So a face of
    a child on a face of the family's triangle is on that member's face, hence on its neighbour's, and no map is
    evaluated outside its element.

    Parameters
    ----------
    Xp : (Mq, n, 2) the nodes of the input's order-q elements; row_of : (M,) their row there (-1: order 1)
    x : (N', 2) the nodes as the plan made them (the input's corners first); base_corners : (M, 3) the input's
    members : (R, 3) each child's family members, repeated to 3; corners : (R, 3) the children's corners
    """
    q, n = lat.q, lat.bary.shape[0]
    out = np.empty((members.shape[0], n, 2))
    block = max(1, _BLOCK // n)  # the members' nodes for every node of a block: (B n, n, 2) floats
    for i in range(0, members.shape[0], block):
        mem = members[i:i + block]
        b = mem.shape[0]
        S = np.matmul(lat.bary, x[corners[i:i + block]])                 # (B, n, 2) straight positions
        tri = x[base_corners[mem]]                                       # (B, 3, 3, 2)
        ref = reference_coordinates(tri.reshape(-1, 3, 2), np.repeat(S, 3, axis=0)).reshape(b, 3, n, 2)
        inside = np.minimum(np.minimum(ref[..., 0], ref[..., 1]), 1.0 - ref[..., 0] - ref[..., 1])
        best = np.argmax(inside, axis=1)                                 # (B, n)
        ref = np.take_along_axis(ref, best[:, None, :, None], axis=1)[:, 0].reshape(-1, 2)
        row = row_of[np.take_along_axis(mem, best, axis=1)].ravel()      # (B n,)
        val = S.reshape(-1, 2)
        curved = np.flatnonzero(row >= 0)
        if curved.size:
            P = Xp[row[curved]]
            P0 = P[:, 0].copy()
            P -= P0[:, None]
            val[curved] = np.einsum("kj,kjd->kd", ho.lagrange(q, ref[curved]), P) + P0
        out[i:i + block] = val.reshape(b, n, 2)
    return out


def _move_with_corners(X: np.ndarray, bary: np.ndarray, corners: np.ndarray, before: np.ndarray,
                       after: np.ndarray) -> np.ndarray:
    """Move every element's nodes by the linear interpolation of its corners' moves (in place); returns the
    elements that moved."""
    at = (after != before).any(axis=1)
    if not at.any():
        return np.zeros(0, dtype=np.int64)
    moved = np.flatnonzero(at[corners[:, 0]] | at[corners[:, 1]] | at[corners[:, 2]])
    c = corners[moved]
    X[moved] += np.matmul(bary, after[c] - before[c])
    return moved


def _put_walls(X: np.ndarray, lat: Lattice, x: np.ndarray, corners: np.ndarray, ctopo, kid_of: np.ndarray,
               wall: Wall) -> np.ndarray:
    """Set the inner nodes of every wall face onto the curve (``wall``'s placement) and blend the change into
    the element's interior nodes (in place); returns the elements with a wall face."""
    q = lat.q
    h = ctopo.first[wall.edges]  # a wall edge is one-sided: its one half-edge
    rows = kid_of[h // 3]
    face = FACE_OF_HALF_EDGE[h % 3]
    keep = rows >= 0
    rows, face, disp = rows[keep], face[keep], wall.disp[keep]
    for f in range(3):
        r, dsp = rows[face == f], disp[face == f]
        if r.size == 0:
            continue
        a, b = corners[r, (f + 1) % 3], corners[r, (f + 2) % 3]
        dsp = np.take_along_axis(dsp, inner_order(a < b, q)[..., None], axis=1)  # into face order
        new = chord_points(x, a, b, q) + dsp
        cols = lat.face_cols[f]
        change = new - X[r][:, cols]
        X[r[:, None], cols[None, :]] = new
        if lat.inner_cols.size:
            X[r[:, None], lat.inner_cols[None, :]] += np.einsum("im,rmc->ric", lat.blend[f], change)
    return np.unique(rows)


def _put_layer_walls(X: np.ndarray, lat: Lattice, cbase: Mesh, ctopo, kid_of: np.ndarray, wall: Wall):
    """Put the inner nodes of the wall faces under layer columns (of ``cbase``, the children's corner mesh with
    its quads) onto the curve as ``wall`` places them, the change carried up each column as curving carries the
    wall's curvature (:func:`airfoilmesh.curving_engine.layer_placement`), in place in X. Returns the other wall
    faces (for :func:`_put_walls`) and the rows of X moved."""
    q = lat.q
    cols = layer_columns(cbase, ctopo, wall.edges)
    on = np.isin(wall.edges, cols.wall)
    if not on.any():
        return wall, np.zeros(0, dtype=np.int64)
    edges = wall.edges[on]
    h = ctopo.first[edges]
    rows = kid_of[h // 3]
    ok = rows >= 0
    edges, h, rows = edges[ok], h[ok], rows[ok]
    face = FACE_OF_HALF_EDGE[h % 3]
    c = cbase.corners[h // 3]
    fwd = face_forward(c)[np.arange(h.size), face]
    now = _face_values(X, rows, face, lat, fwd)                     # (K, q-1, 2) smaller to larger node
    hit, at = wall.lookup(edges)
    ab = ctopo.nodes_of(edges)
    change = chord_points(cbase.nodes, ab[:, 0], ab[:, 1], q) + wall.disp[at] - now
    lp = layer_placement(cbase, ctopo, lat, Wall(edges, change, wall.group[at], wall.names), cols, full=True)
    moved = kid_of[lp.elems]
    keep = moved >= 0
    X[moved[keep]] += lp.lattice[keep]
    rest = ~np.isin(wall.edges, edges)
    return Wall(wall.edges[rest], wall.disp[rest], wall.group[rest], wall.names), moved[keep]


def _face_values(X: np.ndarray, rows: np.ndarray, faces: np.ndarray, lat: Lattice, forward: np.ndarray) -> np.ndarray:
    """(R, q-1, 2) the inner nodes of face ``faces[r]`` of child ``rows[r]``, from its smaller to its larger node."""
    cols = lat.face_cols[faces]  # (R, q-1) in face order
    cols = np.where(forward[:, None], cols, cols[:, ::-1])
    return np.take(X.reshape(-1, 2), rows[:, None] * X.shape[1] + cols, axis=0)


def _assemble_children(X: np.ndarray, lat: Lattice, x: np.ndarray, corners: np.ndarray, ee: np.ndarray,
                       ctopo, kid_of: np.ndarray, prefer: np.ndarray):
    """Nodes and connectivity of the order-q children (rows of X): corners ``x`` first, then the inner nodes of
    every used edge (from the element of its first half-edge in the child mesh's edge topology, unless only the
    other is ``prefer``-red or of order q; smaller to larger node), then each child's interior nodes.

    Returns nodes, conn (K, n), the used edges (sorted) and their slot (E,).
    """
    q, k = lat.q, X.shape[0]
    n0 = x.shape[0]
    fwd = face_forward(corners)
    h1, h2 = ctopo.first, ctopo.second
    k1 = kid_of[h1 // 3]
    k2 = np.where(h2 >= 0, kid_of[np.maximum(h2, 0) // 3], -1)
    use = (k1 >= 0) | (k2 >= 0)
    used = np.flatnonzero(use)
    slot = np.cumsum(use, dtype=np.int64) - 1
    slot[~use] = -1
    a, b = k1[used], k2[used]
    # The edge's nodes from a child on its parent's map where there is one (the other is certified directly).
    own = (a >= 0) & ((b < 0) | prefer[np.maximum(a, 0)] | ~prefer[np.maximum(b, 0)])
    c = np.where(own, a, b)
    f = FACE_OF_HALF_EDGE[np.where(own, h1[used], h2[used]) % 3]
    edge_pos = _face_values(X, c, f, lat, fwd[c, f])
    ni = lat.inner_cols.size
    conn = np.empty((k, lat.bary.shape[0]), dtype=np.int64)
    conn[:, list(corner_columns(q))] = corners
    for g in range(3):
        conn[:, lat.face_cols[g]] = n0 + slot[ee[:, g], None] * (q - 1) + inner_order(fwd[:, g], q)
    conn[:, lat.inner_cols] = n0 + used.size * (q - 1) + np.arange(k)[:, None] * ni + np.arange(ni)
    nodes = np.concatenate([x, edge_pos.reshape(-1, 2), X[:, lat.inner_cols].reshape(-1, 2)])
    return nodes, conn, used, slot


# --------------------------------------------------------------------------------------------- validity
@dataclass(frozen=True)
class _Inherited:
    """Constants of the bound of det J of an element within a small change of its nodes from a known map."""

    t_norm: float   # max row sum of |T|: Bernstein coefficients of det J from its values at the degree-d lattice
    c_g: float      # max over that lattice of sum |grad phi|: |x_xi| <= c_g max |X - X0|

    @classmethod
    @cache
    def of(cls, q: int) -> _Inherited:
        d = 2 * (q - 1)
        G = ho.lagrange_gradients(q, ho.reference_nodes(d))
        return cls(float(np.abs(ho.detj_bernstein_matrix(q)).sum(axis=1).max()), float(np.abs(G).sum(axis=1).max()))

    def lower(self, det: np.ndarray, size: np.ndarray, amax: np.ndarray, off: np.ndarray | float = 0.0) -> np.ndarray:
        """Lower bounds of det J of elements whose nodes are within ``off`` (plus rounding), in every coordinate,
        of a map whose det J is at least ``det``; ``size`` bounds max |X - X0| and ``amax`` max |X|:
        ``det - t_norm c_g^2 (4 size e + 2 e^2)`` (each derivative moves by at most ``c_g e``, det J at the
        lattice by the rest, and its Bernstein coefficients by ``t_norm`` times that)."""
        e = off + 256 * np.finfo(float).eps * (amax + size)
        size = size + e
        return det - self.t_norm * self.c_g ** 2 * (4 * size * e + 2 * e * e)


@dataclass(frozen=True)
class _Bounds:
    """Per order-q element of a mesh (its order-q groups in order): a certified lower bound of det J, and upper
    bounds of max |X - X0| and of max |X| over its nodes (coordinates)."""

    lower: np.ndarray
    size: np.ndarray
    amax: np.ndarray


def _measured(X: np.ndarray, rows: np.ndarray, size: np.ndarray, amax: np.ndarray) -> None:
    for i in range(0, rows.size, _BLOCK):
        r = rows[i:i + _BLOCK]
        P = X[r]
        size[r] = np.abs(P - P[:, :1]).max(axis=(1, 2))
        amax[r] = np.abs(P).max(axis=(1, 2))


def _parent_bounds(source: Mesh, Xp: np.ndarray, q: int, lat: Lattice) -> _Bounds:
    """The input's :class:`_Bounds`: known on meshes this module made; else, for an element whose nodes are (to
    rounding) at its straight positions, twice its area less the bound of that difference, and
    :func:`airfoilmesh.highorder.jacobian_bounds` for the others."""
    def build():
        m = Xp.shape[0]
        lower, size, amax = np.empty(m), np.empty(m), np.empty(m)
        rule = _Inherited.of(q)
        eps = np.finfo(float).eps
        for i in range(0, m, _BLOCK):
            P = Xp[i:i + _BLOCK]
            j = slice(i, i + P.shape[0])
            P0 = P[:, :1]
            a, b = P[:, q] - P0[:, 0], P[:, -1] - P0[:, 0]
            det = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
            straight = np.matmul(lat.bary[:, 1:], np.stack([a, b], axis=1)) + P0  # (B, n, 2)
            size[j] = np.abs(P - P0).max(axis=(1, 2))
            amax[j] = np.abs(P).max(axis=(1, 2))
            lower[j] = rule.lower(det - 8 * eps * np.abs(det), size[j], amax[j], np.abs(P - straight).max(axis=(1, 2)))
        rest = np.flatnonzero(~(lower > 0))
        if rest.size:
            lower[rest] = ho.jacobian_bounds(Xp[rest]).lower
        return _Bounds(lower, size, amax)

    return source.cached("refine_bounds", build)


def _certify(X: np.ndarray, nodes: np.ndarray, conn: np.ndarray, direct: np.ndarray, parent: _Bounds,
             prow: np.ndarray, codes: np.ndarray, table: np.ndarray, q: int) -> tuple[_Bounds, np.ndarray]:
    """Certified :class:`_Bounds` of the children (rows of X) and their scaled-Jacobian bounds (1 where inherited).

    A child that is its parent's map (to rounding: ``direct`` False) inherits the parent's certificate:
    ``det J >= det A * lower``, less the bound of what rounding can change (:meth:`_Inherited.lower`, with the
    child's extent bounded by the parent's through its node matrix). The others, and those this does not
    certify, are certified by :func:`airfoilmesh.highorder.jacobian_bounds`.
    """
    k = conn.shape[0]
    lower, size, amax = np.full(k, -np.inf), np.zeros(k), np.zeros(k)
    scaled = np.ones(k)
    inherit = np.flatnonzero(~direct & (parent.lower[prow] > 0))
    if inherit.size:
        kinds, inv = np.unique(codes[inherit], return_inverse=True)
        spread, gain, det_a = np.empty(kinds.size), np.empty(kinds.size), np.empty(kinds.size)
        for i, code in enumerate(kinds):
            L = _child_matrix(table[code], q)
            spread[i] = np.abs(L - L[:1]).sum(axis=1).max()  # |Xc - Xc0| <= spread max |Xp - Xp0| (rows sum to 1)
            gain[i] = np.abs(L).sum(axis=1).max()             # |Xc| <= gain max |Xp|
            r = table[code]
            det_a[i] = (r[1, 0] - r[0, 0]) * (r[2, 1] - r[0, 1]) - (r[1, 1] - r[0, 1]) * (r[2, 0] - r[0, 0])
        p = prow[inherit]
        size[inherit] = spread[inv] * parent.size[p]
        amax[inherit] = gain[inv] * parent.amax[p]
        lower[inherit] = _Inherited.of(q).lower(det_a[inv] * parent.lower[p], size[inherit], amax[inherit])
    rest = np.flatnonzero(~(lower > 0))
    if rest.size:
        b = ho.jacobian_bounds(nodes[conn[rest]])
        lower[rest] = b.lower
        scaled[rest] = b.scaled
        _measured(X, rest, size, amax)
    return _Bounds(lower, size, amax), scaled


# ---------------------------------------------------------------------------------------------- fixing
def _overrides(X: np.ndarray, lat: Lattice, x: np.ndarray, corners: np.ndarray, ee: np.ndarray,
               kids: np.ndarray, used: np.ndarray, slot: np.ndarray, nodes: np.ndarray) -> Overrides:
    """The high-order nodes of the children ``kids`` (rows of X; edge nodes as assembled in ``nodes``) as
    :mod:`airfoilmesh.curving_engine`'s placements: each used edge's inner nodes and every child's interior nodes, as
    displacements from the straight positions."""
    q, n0 = lat.q, x.shape[0]
    edge_pos = nodes[n0:n0 + used.size * (q - 1)].reshape(used.size, q - 1, 2)
    ends = np.zeros((used.size, 2), dtype=np.int64)  # each used edge's nodes, smaller first
    for f in range(3):
        a, b = corners[:, (f + 1) % 3], corners[:, (f + 2) % 3]
        ends[slot[ee[:, f]], 0] = np.minimum(a, b)
        ends[slot[ee[:, f]], 1] = np.maximum(a, b)
    edge_disp = edge_pos - chord_points(x, ends[:, 0], ends[:, 1], q)
    interior = X[:, lat.inner_cols] - straight_points(x, corners, lat.bary[lat.inner_cols])
    return Overrides(used, edge_disp, kids, interior)


def _only_used(wall: Wall, slot: np.ndarray) -> Wall:
    keep = slot[wall.edges] >= 0 if wall.edges.size else np.zeros(0, dtype=bool)
    return Wall(wall.edges[keep], wall.disp[keep], wall.group[keep], wall.names)


def _invalid_error(cbase: Mesh, failed: np.ndarray, q: int, lower: float, what: str) -> InputError:
    e = int(failed[0])
    cx, cy = cbase.nodes[cbase.corners[e]].mean(axis=0)
    more = f" ({failed.size - 1} more element(s) likewise)" if failed.size > 1 else ""
    return InputError(f"{what}: element {e + 1} (1-based, of the refined corner mesh) at ({cx:.6g}, {cy:.6g}) cannot "
                      f"be made valid at order {q} (certified min det J {lower:.3g}) even relaxing its neighbours"
                      f"{more}; the curved input is too coarse there for its curve")


# -------------------------------------------------------------------------------------------- the result
@dataclass(frozen=True)
class CurvedRefinement:
    """The refined mesh of :func:`finish_curved` and what placing its nodes did.

    Attributes
    ----------
    mesh : Mesh
    order : (M',) int64
        The plan's element (0-based) of each element of ``mesh``.
    off_curve, smoothed, fixed : int
        New wall nodes left short of their curve, nodes whose smoothing was reduced, and elements that putting
        the new wall nodes on their curve made invalid and relaxing their neighbours fixed.
    """

    mesh: Mesh
    order: np.ndarray
    off_curve: int
    smoothed: int
    fixed: int = 0


def finish_curved(source: Mesh, plan: Plan, curves: dict, w: float, iterations: int, what: str) -> CurvedRefinement:
    """The refinement of a curved mesh (or one of several element groups) from the plan of its corners: the
    plan's new nodes snapped and smoothed, every order-q child placed and certified (``docs/design/curving.md``,
    "Curved refinement"); ``what`` names the refinement in errors."""
    orders, q = _orders(source)
    group_of, members = _group_order(source, plan)
    if q == 1:  # several order-1 groups: the order-1 placement, the groups kept
        _, x, off_curve, smoothed = place(plan, plan.x, curves, w, iterations)
        order = np.concatenate(members)
        mesh = Mesh(frozen(x), [plan.corners[g] for g in members], plan.boundaries, plan.periodic,
                    quads=_quads_in(plan, order))
        return CurvedRefinement(mesh, order, off_curve, smoothed)

    lat = Lattice.of(q)
    cc = list(corner_columns(q))
    is_q = orders[group_of] > 1
    kids = np.flatnonzero(is_q)
    corners = plan.corners[kids]
    Xp, row_of = _parent_nodes(source, orders)
    parent_of = plan.parent[kids]
    prow = row_of[parent_of]
    codes = plan.ref_code[kids]
    X = _child_nodes(Xp, prow, codes, plan.ref_table, q, plan.uniform and kids.size == 4 * Xp.shape[0])
    in_family = np.flatnonzero(codes >= N_PATTERN_REFS)
    if in_family.size:
        X[in_family] = _family_child_nodes(Xp, row_of, plan.x, plan.base.corners,
                                           plan.family_members[codes[in_family] - N_PATTERN_REFS],
                                           corners[in_family], lat)

    # Corners: the new ones on their parent's map (from one of their children, the others agree to rounding on a
    # conforming input); the children of removed families (on their family's piecewise map) and of non-conforming
    # parents follow their corners, and are certified directly.
    x = np.array(plan.x, copy=True)
    direct = (codes >= N_PATTERN_REFS) | ~_conforming(source, plan.topo, orders)[parent_of]
    source_of = np.full(x.shape[0], -1, dtype=np.int64)  # the child corner (3 k + j) each node is taken from
    fam = np.flatnonzero(direct)
    for rows in (fam, np.flatnonzero(~direct)):  # a node of both kinds of children: on an inherited child's map
        source_of[corners[rows].ravel()] = (3 * rows[:, None] + np.arange(3)).ravel()
    new = plan.n_old + np.flatnonzero(source_of[plan.n_old:] >= 0)
    k, j = np.divmod(source_of[new], 3)
    x[new] = X[k, np.array(cc)[j]]
    X[fam] += np.matmul(lat.bary, x[corners[fam]] - X[fam][:, cc])

    snapped, smoothed_x, off_curve, smoothed = place(plan, x, curves, w, iterations)
    direct[_move_with_corners(X, lat.bary, corners, x, snapped)] = True
    cbase = Mesh(snapped, plan.corners, plan.boundaries, plan.periodic, quads=_quads_in(plan, None))
    ctopo = mesh_edges(cbase)
    ee = ctopo.elem_edges[kids]
    kid_of = np.full(plan.corners.shape[0], -1, dtype=np.int64)
    kid_of[kids] = np.arange(kids.size)
    wall = wall_edges(cbase, ctopo, curves, q) if curves else Wall.empty(q)
    if cbase.quads.size and wall.edges.size:  # a layer mesh: the walls' change carried up the columns
        wall, moved = _put_layer_walls(X, lat, cbase, ctopo, kid_of, wall)
        direct[moved] = True
    direct[_put_walls(X, lat, snapped, corners, ctopo, kid_of, wall)] = True
    at = (smoothed_x != snapped).any(axis=1)
    touched = np.flatnonzero(at[corners[:, 0]] | at[corners[:, 1]] | at[corners[:, 2]])
    X_before = X[touched]  # before smoothing, to undo it where it makes an element invalid
    _move_with_corners(X, lat.bary, corners, snapped, smoothed_x)
    direct[touched] = True
    x = smoothed_x

    parent = _parent_bounds(source, Xp, q, lat)
    while True:
        nodes, conn, used, slot = _assemble_children(X, lat, x, corners, ee, ctopo, kid_of, ~direct)
        bounds, scaled = _certify(X, nodes, conn, direct, parent, prow, codes, plan.ref_table, q)
        bad = np.flatnonzero(~(bounds.lower > 0))
        if bad.size == 0:
            break
        # Undo the smoothing of the corners of invalid elements (their state before it is snapping's).
        back = np.unique(corners[bad])
        back = back[(x[back] != snapped[back]).any(axis=1)]
        if back.size == 0:
            break
        smoothed += back.size
        x = x.copy()
        x[back] = snapped[back]
        X[touched] = X_before
        _move_with_corners(X, lat.bary, corners, snapped, x)
    in_q = np.zeros(plan.corners.shape[0], dtype=bool)
    in_q[kids] = True
    rows_q = kids
    cmesh = Mesh(x, plan.corners, plan.boundaries, plan.periodic)
    fixed = 0
    if bad.size:  # snapping made them invalid: relax their neighbourhoods as curving does
        over = _overrides(X, lat, x, corners, ee, kids, used, slot, nodes)
        wall_used = _only_used(wall, slot)
        cand = kids[bad]
        in_q, over, fixed_set, _, failed = fix_elements(cmesh, ctopo, lat, in_q, wall_used, over, cand, scaled[bad],
                                                np.ones(cand.size, dtype=bool))
        if failed.size:
            raise _invalid_error(cmesh, failed, q, float(bounds.lower[bad][np.isin(cand, failed)].min()), what)
        fixed = len(fixed_set)
        asm = assemble(cmesh, ctopo, lat, in_q, wall_used, over)
        b = ho.jacobian_bounds(asm.nodes[asm.conn])
        if not b.valid:  # cannot happen: every accepted patch was certified as placed here
            raise _invalid_error(cmesh, asm.elems[~b.certified], q, float(b.lower.min()), what)
        nodes, conn, used, slot, rows_q = asm.nodes, asm.conn, asm.used_edges, asm.slot, asm.elems
        size, amax = np.zeros(rows_q.size), np.zeros(rows_q.size)
        _measured(asm.nodes[asm.conn], np.arange(rows_q.size), size, amax)
        bounds = _Bounds(b.lower, size, amax)

    # Groups: the children of group g in group g (relaxed order-1 elements join the first order-q group).
    row_in = np.full(plan.corners.shape[0], -1, dtype=np.int64)
    row_in[rows_q] = np.arange(rows_q.size)
    promoted = in_q & ~is_q
    first_q = int(np.flatnonzero(orders > 1)[0])
    groups, order, q_rows = [], [], []
    for g, elems in enumerate(members):
        if orders[g] > 1:
            if g == first_q and promoted.any():
                elems = np.concatenate([elems, np.flatnonzero(promoted)])
            groups.append(frozen(conn[row_in[elems]]))
            q_rows.append(row_in[elems])
        else:
            elems = elems[~promoted[elems]]
            groups.append(frozen(plan.corners[elems]))
        order.append(elems)
    periodic = periodic_pairs(cmesh, ctopo, slot, q) if plan.periodic else []
    order = np.concatenate(order)
    mesh = Mesh(frozen(nodes), groups if len(groups) > 1 else groups[0], plan.boundaries, periodic,
                quads=_quads_in(plan, order))
    q_rows = np.concatenate(q_rows)
    mesh.cached("refine_bounds", lambda: _Bounds(bounds.lower[q_rows], bounds.size[q_rows], bounds.amax[q_rows]))
    return CurvedRefinement(mesh, order, off_curve, smoothed, fixed)


def _quads_in(plan: Plan, order: np.ndarray | None) -> np.ndarray | None:
    """The plan's quads (its layers') renumbered as the output's elements (output i is plan element order[i];
    None: the plan's numbering)."""
    if plan.layers is None:
        return None
    if order is None:
        return plan.layers.quads
    new = np.empty(order.size, dtype=np.int64)
    new[order] = np.arange(order.size)
    return new[plan.layers.quads]
