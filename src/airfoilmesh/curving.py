"""Curving: a straight mesh made of order q, its wall edges on the true geometry (the ``curve`` stage).

The rule, for order q (1..4):

- The corners never move: the order-1 mesh (its corners) is the input's.
- Every edge of an order-q element gets q-1 nodes, shared by the edge's two elements; every order-q element gets
  (q-1)(q-2)/2 interior nodes. All start at their straight positions (the straight triangle's map at the
  reference nodes).
- The inner nodes of a wall edge (a face of a curved boundary group) are put on its curve, evenly spaced in the
  curve's parameter between the edge's two end nodes, going the short way round (so an edge across the
  parameter seam, e.g. next to a trailing-edge corner at ``t = 0``, takes the wrapped interval). Their
  displacement from the straight positions is blended into the element by polynomial edge blending
  (:func:`airfoilmesh.highorder.edge_blend`): a face with displacement ``d(s)`` moves the element by
  ``la lb phi(lb - la)``, a polynomial of degree q equal to ``d`` on that face and zero on the two others, so
  only the element's interior nodes move with it. Other edges stay straight.
- Every element with a moved node is certified (det J > 0 everywhere, from the Bernstein coefficients of det J,
  :func:`airfoilmesh.highorder.jacobian_bounds`). An element that is not certified, or whose scaled Jacobian
  (min det J / max det J) is below :data:`MIN_SCALED_JACOBIAN`, is fixed by relaxing its neighbourhood: the
  high-order nodes of the elements within 1, then 2, then 3 layers of it (elements sharing a corner) are
  placed by extending the wall displacement as an elastic deformation (linear elasticity on the
  sub-triangulation of the order-q lattices, stiffer in smaller cells, loaded in a few steps; corners, the wall
  edges and the patch's outer edges fixed), which curves the neighbours' edges too and spreads the wall's
  bending over the layer. A fix is kept when every element of its patch is certified and its worst scaled
  Jacobian got better; the relaxed elements join the order-q group. An element that no fix makes valid is an
  :class:`~airfoilmesh.errors.InputError` naming it; nothing invalid is ever returned.

Layout of the result (the course's curved meshes): element group 0 holds, at order q, the elements with a face on
a curved boundary group and the neighbours a fix relaxed, in input order; group 1 the other elements at order 1,
in input order (``scope="all"``: one group of every element at order q, in input order). So the elements are
renumbered; :attr:`CurveResult.element_map` gives the input element of each output element. Nodes: the input's
corner nodes first, in input order (``node_map``), then the edge nodes edge by edge (edges in the order of
:func:`~airfoilmesh.topology.mesh_edges`, each edge's q-1 nodes from its smaller to its larger end node), then
the interior nodes element by element in output order (lattice order). Boundary groups keep their corner pairs;
periodic pairs are extended to the edge nodes of periodic edges.
"""

from __future__ import annotations

import logging
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import highorder as ho
from .errors import InputError
from .geometry.curve import BoundaryCurve
from .mesh import Mesh, corner_columns
from .topology import EdgeTopology, element_areas, match_faces, mesh_edges

__all__ = [
    "FIX_LAYERS",
    "MAX_ORDER",
    "MIN_SCALED_JACOBIAN",
    "CurveResult",
    "curve",
    "curve_result",
    "curved_groups",
    "fit_curves",
]

log = logging.getLogger(__name__)

MAX_ORDER = 4
MIN_SCALED_JACOBIAN = 0.1
"""Below this certified scaled Jacobian (min det J / max det J) a curved element counts as badly distorted and
a fix is tried (Gmsh's default ``Mesh.HighOrderThresholdMin`` is the same 0.1)."""
FIX_LAYERS = 3
"""Layers of neighbours a fix relaxes at most."""

_TURN = 1e-6  # |sin| of the turn at a node above which a boundary polyline bends there
_STRAIGHT_TURNS = 4  # a group bending at no more nodes than this is straight pieces (a box far field)


@dataclass(frozen=True, eq=False)
class CurveResult:
    """A curved mesh and what curving did.

    Attributes
    ----------
    mesh : Mesh
        The curved mesh (layout in the module docstring).
    element_map : (M,) int64
        0-based input element of each output element.
    node_map : (N1,) int64
        0-based input node of each of the output's first N1 nodes (the corners); the others are new.
    order : int
        The order q of the curved group.
    fixed : int
        Elements that plain curving would have left invalid or badly distorted, fixed by relaxing neighbours.
    relaxed : int
        Elements whose high-order nodes those fixes placed (the fixed ones and their relaxed neighbours).
    bounds : highorder.JacobianBounds
        Certified det J bounds of the output elements with a moved node (``curved_elements``).
    curved_elements : (K,) int64
        0-based output elements with a moved high-order node (the others are straight).
    """

    mesh: Mesh
    element_map: np.ndarray
    node_map: np.ndarray
    order: int
    fixed: int
    relaxed: int
    bounds: ho.JacobianBounds
    curved_elements: np.ndarray

    @property
    def min_scaled_jacobian(self) -> float:
        """The smallest certified scaled Jacobian over the curved elements (1.0 when none is curved)."""
        return float(self.bounds.scaled.min()) if self.curved_elements.size else 1.0


# ------------------------------------------------------------------------------------------------ checks
def _check_order(order: Any) -> int:
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or not 1 <= order <= MAX_ORDER:
        raise InputError(f"order {order!r}: expected a whole number from 1 to {MAX_ORDER} (the geometric order q)")
    return int(order)


def _check_curves(mesh: Mesh, curves: Mapping[str, Any] | None) -> dict[str, Any]:
    # imported here: refinement will call curving to keep its elements curved
    from .refine import check_curves

    return check_curves(mesh, curves)


def _straight_base(mesh: Mesh) -> tuple[Mesh, np.ndarray]:
    """The order-1 mesh of the corners and the input node of each of its nodes (nodes used by no corner are
    dropped, the others keep their order); the mesh itself when it is that already."""
    corners = mesh.corners
    used = np.zeros(mesh.n_nodes, dtype=bool)
    used[corners.ravel()] = True
    if used.all() and mesh.orders == (1,):
        return mesh, np.arange(mesh.n_nodes)
    keep = np.flatnonzero(used)
    new = np.full(mesh.n_nodes, -1, dtype=np.int64)
    new[keep] = np.arange(keep.size)
    periodic = [(kind, new[pairs[used[pairs].all(axis=1)]]) for kind, pairs in mesh.periodic]
    base = Mesh(mesh.nodes[keep], new[corners], {k: new[v] for k, v in mesh.boundaries.items()}, periodic)
    return base, keep


# ------------------------------------------------------------------------------------- group shapes, fitting
def _group_turns(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For the nodes used by exactly two faces of a group: the node, its two neighbours along the group."""
    ends = np.concatenate([faces, faces[:, ::-1]])  # (node, neighbour) both ways
    order = np.argsort(ends[:, 0], kind="stable")
    ends = ends[order]
    node, start, count = np.unique(ends[:, 0], return_index=True, return_counts=True)
    two = count == 2
    return node[two], ends[start[two], 1], ends[start[two] + 1, 1]


def _sin_turn(nodes: np.ndarray, v: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|sin| of the angle between the two faces at v (0 where they continue in a straight line)."""
    p, r = nodes[a] - nodes[v], nodes[b] - nodes[v]
    cross = p[:, 0] * r[:, 1] - p[:, 1] * r[:, 0]
    return np.abs(cross) / (np.hypot(*p.T) * np.hypot(*r.T))


def curved_groups(mesh: Mesh) -> list[str]:
    """The boundary groups that bend at more than a few nodes (airfoils, circles), in group order.

    A group whose faces turn at four nodes or fewer is straight pieces (a box far field) and is never curved.
    """
    out = []
    for name, faces in mesh.boundaries.items():
        if len(faces) == 0:
            continue
        v, a, b = _group_turns(faces)
        if int((_sin_turn(mesh.nodes, v, a, b) > _TURN).sum()) > _STRAIGHT_TURNS:
            out.append(name)
    return out


def _loop_order(faces: np.ndarray, name: str) -> tuple[np.ndarray, bool]:
    """The nodes of a group's faces in order along them (one closed loop or one open chain), and whether closed.

    The depth-first order of a chain from one of its ends (of a loop, from any node) is its order along it.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import depth_first_order

    nodes, inv = np.unique(faces, return_inverse=True)
    f = inv.reshape(-1, 2)
    n = nodes.size
    deg = np.bincount(f.ravel(), minlength=n)
    if (deg > 2).any():
        bad = nodes[np.flatnonzero(deg > 2)[0]]
        raise InputError(f"group {name!r}: node {bad + 1} (1-based) is on {int(deg.max())} of its faces; --fit "
                         "needs each curved group to be one chain of faces")
    ends = np.flatnonzero(deg == 1)
    graph = coo_matrix((np.ones(len(f)), (f[:, 0], f[:, 1])), shape=(n, n)).tocsr()
    order = depth_first_order(graph, int(ends[0]) if ends.size else 0, directed=False,
                              return_predecessors=False)
    if order.size != n:
        raise InputError(f"group {name!r} is several separate chains of faces; --fit needs one chain per group")
    return nodes[order], ends.size == 0


def _fit_one(nodes: np.ndarray, faces: np.ndarray, name: str) -> BoundaryCurve:
    chain, closed = _loop_order(faces, name)
    pts = nodes[chain]
    if not closed:
        return BoundaryCurve(pts)  # an open chain: its two ends are corners, joined by a straight segment
    # The trailing-edge corner: the sharpest turn. A blunt trailing edge is two sharp turns next to each
    # other: start at one and end at the other, so that the base face is the straight closing segment.
    prev, nxt = np.roll(pts, 1, axis=0) - pts, np.roll(pts, -1, axis=0) - pts
    cos = np.einsum("ij,ij->i", prev, nxt) / (np.hypot(*prev.T) * np.hypot(*nxt.T))
    sharp = np.argsort(cos)[::-1]  # largest cos = smallest interior angle = sharpest corner first
    i = int(sharp[0])
    blunt = len(pts) > 4 and cos[sharp[1]] > -0.5 and abs(int(sharp[1]) - i) in (1, len(pts) - 1)
    if blunt:
        # pts[a] -> pts[b] is the base face: the open outline runs from b round to a, and closes straight
        j = int(sharp[1])
        b = j if (j - i) % len(pts) == 1 else i
        return BoundaryCurve(np.roll(pts, -b, axis=0))
    return BoundaryCurve(np.vstack([np.roll(pts, -i, axis=0), pts[i:i + 1]]))


def fit_curves(mesh: Mesh, groups: list[str] | None = None) -> dict[str, BoundaryCurve]:
    """Chord-length cubic splines through the nodes of boundary groups (not the true geometry).

    Parameters
    ----------
    mesh : Mesh
    groups : list of str, optional
        The groups to fit (default :func:`curved_groups`).

    Returns
    -------
    dict
        Group name -> :class:`~airfoilmesh.geometry.BoundaryCurve` through the group's corner nodes in order
        along it, starting at its sharpest corner (the trailing edge), which the spline keeps; a blunt trailing
        edge (two sharp corners joined by one face) keeps both corners and that face straight.

    Raises
    ------
    InputError
        For an unknown group, or one that is not a single chain of faces.
    """
    names = curved_groups(mesh) if groups is None else list(groups)
    out = {}
    for name in names:
        if name not in mesh.boundaries:
            raise InputError(f"no boundary group {name!r} to fit (the mesh's groups: {', '.join(mesh.boundaries)})")
        out[name] = _fit_one(mesh.nodes, mesh.boundaries[name], name)
    return out


# ------------------------------------------------------------------------------------------------ wall edges
@dataclass(frozen=True)
class _Wall:
    """The wall edges (faces of curved groups): sorted edge ids, the displacement of their inner nodes from the
    straight positions, (K, q-1, 2) from the edge's smaller to its larger node, and their group's name."""

    edges: np.ndarray
    disp: np.ndarray
    group: np.ndarray
    names: tuple[str, ...]

    def lookup(self, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(K,) bool: which of ``edges`` are wall edges, and (K,) their rows here (valid where True)."""
        pos = np.minimum(np.searchsorted(self.edges, edges), max(self.edges.size - 1, 0))
        hit = self.edges[pos] == edges if self.edges.size else np.zeros(edges.shape, dtype=bool)
        return hit, pos


def _rough_parameters(curve: Any, xy: np.ndarray) -> np.ndarray:
    """Parameter of the nearest of 4096 samples of the curve, for each point: a warm start."""
    from scipy.spatial import cKDTree

    t = np.linspace(0.0, curve.length, 4096, endpoint=False)
    return t[cKDTree(curve.evaluate(t)).query(xy)[1]]


def _node_parameters(curve: Any, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Curve parameter and distance to the curve of points that should lie on it."""
    if not isinstance(curve, BoundaryCurve):
        _, t, dist = curve.project(xy)
        return t, dist
    _, t, dist = curve.project(xy, t_guess=_rough_parameters(curve, xy))
    off = np.flatnonzero(dist > 1e-9 * curve.length)
    if off.size:  # a node off the curve (a foreign mesh): the global closest point
        _, t[off], dist[off] = curve.project(xy[off])
    return t, dist


def _wall_edges(base: Mesh, topo: EdgeTopology, curves: Mapping[str, Any], q: int) -> _Wall:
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
        straight = _chord_points(x, ab[:, 0], ab[:, 1], q)
        edges.append(ids)
        disp.append(pos - straight)
        group.append(np.full(ids.size, g))
    if not edges:
        return _Wall(np.zeros(0, np.int64), np.zeros((0, q - 1, 2)), np.zeros(0, np.int64), tuple(curves))
    ids = np.concatenate(edges)
    ids, first = np.unique(ids, return_index=True)
    return _Wall(ids, np.concatenate(disp)[first], np.concatenate(group)[first], tuple(curves))


# ---------------------------------------------------------------------------------------------- assembly
@dataclass(frozen=True)
class _Overrides:
    """Placements made by fixes: displacements of edges' inner nodes (smaller to larger node) and of elements'
    interior nodes; each id array sorted and unique."""

    edges: np.ndarray
    edge_disp: np.ndarray
    elems: np.ndarray
    interior: np.ndarray

    @classmethod
    def empty(cls, q: int) -> _Overrides:
        ni = (q - 1) * (q - 2) // 2
        return cls(np.zeros(0, np.int64), np.zeros((0, q - 1, 2)), np.zeros(0, np.int64), np.zeros((0, ni, 2)))

    def merged(self, edges, edge_disp, elems, interior) -> _Overrides:
        """These placements with new ones added (a new one replaces an old one of the same id)."""
        e, i1 = np.unique(np.concatenate([edges, self.edges]), return_index=True)
        m, i2 = np.unique(np.concatenate([elems, self.elems]), return_index=True)
        return _Overrides(e, np.concatenate([edge_disp, self.edge_disp])[i1], m,
                          np.concatenate([interior, self.interior])[i2])


@dataclass(frozen=True)
class _Lattice:
    """Per-order constants: corner and face-inner columns, interior columns and barycentrics, the blend."""

    q: int
    corner_cols: tuple[int, int, int]
    face_cols: np.ndarray      # (3, q-1) columns of each face's inner nodes, in face order
    inner_cols: np.ndarray     # (ni,) columns of the interior nodes
    bary: np.ndarray           # (n, 3) barycentrics of every node
    blend: np.ndarray          # (3, ni, q-1)
    sub: np.ndarray            # (q*q, 3) the straight sub-triangles of the lattice (local columns)

    @classmethod
    def of(cls, q: int) -> _Lattice:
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


def _face_forward(corners: np.ndarray) -> np.ndarray:
    """(M, 3) bool: face f (from corner f+1 to corner f+2) runs from its edge's smaller node to its larger."""
    return np.stack([corners[:, (f + 1) % 3] < corners[:, (f + 2) % 3] for f in range(3)], axis=1)


def _inner_order(fwd: np.ndarray, q: int) -> np.ndarray:
    """(..., q-1): the edge-node rank (smaller-to-larger) of each inner node of a face, in face order."""
    k = np.arange(q - 1)
    return np.where(fwd[..., None], k, q - 2 - k)


@dataclass(frozen=True)
class _Assembled:
    nodes: np.ndarray          # (N', 2) all nodes
    elems: np.ndarray          # (Mc,) input ids of the order-q elements, sorted
    conn: np.ndarray           # (Mc, n) their node indices
    moved: np.ndarray          # (Mc,) bool: a high-order node moved from its straight position
    used_edges: np.ndarray     # (Eu,) edges with inner nodes, sorted
    slot: np.ndarray           # (E,) rank of each edge among used_edges (-1: none)


def _chord_points(x: np.ndarray, a: np.ndarray, b: np.ndarray, q: int) -> np.ndarray:
    """(K, q-1, 2): the points at s = 1/q .. (q-1)/q on the straight segments from nodes a to nodes b."""
    xa = np.take(x, a, axis=0)
    d = np.take(x, b, axis=0)
    d -= xa
    out = np.empty((a.size, q - 1, 2))
    for i in range(1, q):
        np.multiply(d, i / q, out=out[:, i - 1])
        out[:, i - 1] += xa
    return out


def _straight_points(x: np.ndarray, corners: np.ndarray, bary: np.ndarray) -> np.ndarray:
    """(M, P, 2): the points of barycentrics ``bary`` (P, 3) in the straight triangles ``corners`` (M, 3)."""
    out = np.zeros((corners.shape[0], bary.shape[0], 2))
    for j in range(3):
        xc = np.take(x, corners[:, j], axis=0)
        for i in range(bary.shape[0]):
            out[:, i] += bary[i, j] * xc
    return out


def _assemble(base: Mesh, topo: EdgeTopology, lat: _Lattice, in_q: np.ndarray, wall: _Wall,
              over: _Overrides) -> _Assembled:
    q, x, n0 = lat.q, base.nodes, base.n_nodes
    C = np.flatnonzero(in_q)
    corners = base.corners[C]
    ee = topo.elem_edges[C]
    fwd = _face_forward(corners)
    used = np.zeros(topo.n_edges, dtype=bool)
    used[ee.ravel()] = True
    used_ids = np.flatnonzero(used)
    slot = np.cumsum(used, dtype=np.int64) - 1
    slot[~used] = -1

    ab = topo.nodes_of(used_ids)
    edge_pos = _chord_points(x, ab[:, 0], ab[:, 1], q)
    disp = np.zeros_like(edge_pos)
    moved_edge = np.zeros(used_ids.size, dtype=bool)
    for ids, d in ((wall.edges, wall.disp), (over.edges, over.edge_disp)):
        disp[slot[ids]] = d
        moved_edge[slot[ids]] = True
    edge_pos += disp

    ni = lat.inner_cols.size
    interior = _straight_points(x, corners, lat.bary[lat.inner_cols])
    mv = moved_edge[slot[ee]]
    rows = np.flatnonzero(mv.any(axis=1))
    if ni and rows.size:
        face_disp = disp[slot[ee[rows]][..., None], _inner_order(fwd[rows], q)]  # (R, 3, q-1, 2), face order
        interior[rows] += np.einsum("kim,rkmc->ric", lat.blend, face_disp)
    moved = mv.any(axis=1)
    if over.elems.size:
        at = np.searchsorted(C, over.elems)
        if ni:
            interior[at] = _straight_points(x, corners[at], lat.bary[lat.inner_cols]) + over.interior
        moved[at] = True

    conn = np.empty((C.size, lat.bary.shape[0]), dtype=np.int64)
    conn[:, list(lat.corner_cols)] = corners
    for f in range(3):
        conn[:, lat.face_cols[f]] = n0 + slot[ee[:, f], None] * (q - 1) + _inner_order(fwd[:, f], q)
    base_int = n0 + used_ids.size * (q - 1)
    conn[:, lat.inner_cols] = base_int + np.arange(C.size)[:, None] * ni + np.arange(ni)
    nodes = np.concatenate([x, edge_pos.reshape(-1, 2), interior.reshape(-1, 2)])
    return _Assembled(nodes, C, conn, moved, used_ids, slot)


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


# The relaxation: incremental linear elasticity. Rigid motions cost nothing in elasticity (unlike a Laplace
# extension), and stiffening by area**-STIFFENING makes the small cells next to the wall move nearly rigidly,
# so they carry the wall's rotation on to the next edges; loading in STEPS steps, each on the deformed cells,
# follows large bending. Chosen on coarse three-element meshes (wall spacing 0.08 to 0.25 chord, no leading
# edge refinement): these values fixed every element there that could be fixed, with the best worst case.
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


def _relax(base: Mesh, topo: EdgeTopology, lat: _Lattice, patch: np.ndarray, wall: _Wall,
           over: _Overrides) -> _Relaxed:
    """Elastic extension of the fixed displacements (corners 0; wall edges on the curve; the patch's outer
    edges as they are) into the other high-order nodes of a patch, on the sub-lattice triangulation."""
    from scipy.sparse.csgraph import connected_components
    from scipy.sparse.linalg import splu

    q, x, n0 = lat.q, base.nodes, base.n_nodes
    ni = lat.inner_cols.size
    corners = base.corners[patch]
    ee = topo.elem_edges[patch]
    fwd = _face_forward(corners)
    in_patch = np.zeros(base.n_elements, dtype=bool)
    in_patch[patch] = True

    # Keys of every lattice node: corners by node, edge nodes by (edge, rank), interior nodes by element.
    n = lat.bary.shape[0]
    keys = np.empty((patch.size, n), dtype=np.int64)
    keys[:, list(lat.corner_cols)] = corners
    for f in range(3):
        keys[:, lat.face_cols[f]] = n0 + ee[:, f, None] * (q - 1) + _inner_order(fwd[:, f], q)
    edge_end = n0 + topo.n_edges * (q - 1)
    keys[:, lat.inner_cols] = edge_end + patch[:, None] * ni + np.arange(ni)
    uniq, loc = np.unique(keys, return_inverse=True)
    loc = loc.reshape(keys.shape)
    straight = _straight_points(x, corners, lat.bary)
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


def _fix(base: Mesh, topo: EdgeTopology, lat: _Lattice, in_q: np.ndarray, wall: _Wall, over: _Overrides,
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


def _failure(base: Mesh, topo: EdgeTopology, wall: _Wall, failed: np.ndarray, q: int, lower: float) -> InputError:
    e = int(failed[0])
    cx, cy = base.nodes[base.corners[e]].mean(axis=0)
    hit, at = wall.lookup(topo.elem_edges[e])
    where = f" next to group {wall.names[wall.group[at[hit][0]]]!r}" if hit.any() else ""
    more = f" ({failed.size - 1} more element(s) likewise)" if failed.size > 1 else ""
    return InputError(f"element {e + 1} (1-based, of the input) at ({cx:.6g}, {cy:.6g}){where} cannot be curved to "
                      f"order {q} without det J <= 0 (certified min det J {lower:.3g}), even relaxing {FIX_LAYERS} "
                      f"layers of neighbours{more}; refine the mesh there and curve again")


# ------------------------------------------------------------------------------------------------ periodic
def _periodic(base: Mesh, topo: EdgeTopology, asm: _Assembled, q: int) -> list[tuple[str, np.ndarray]]:
    """Periodic groups with the pairs of the inner nodes of periodic edges appended (same convention: the
    first node of a pair is the image of the second)."""
    n0 = base.n_nodes
    ends = topo.nodes_of(asm.used_edges)
    out = []
    for kind, pairs in base.periodic:
        new = []
        if pairs.size and asm.used_edges.size:
            # A node may be the image of several nodes (a corner): try each of its images in turn.
            sp = pairs[np.argsort(pairs[:, 0], kind="stable")]
            rank = np.arange(len(sp)) - np.searchsorted(sp[:, 0], sp[:, 0])
            for ru in range(int(rank.max()) + 1):
                img_u = np.full(n0, -1, dtype=np.int64)
                img_u[sp[rank == ru, 0]] = sp[rank == ru, 1]
                for rv in range(int(rank.max()) + 1):
                    img_v = np.full(n0, -1, dtype=np.int64)
                    img_v[sp[rank == rv, 0]] = sp[rank == rv, 1]
                    A, B = img_u[ends[:, 0]], img_v[ends[:, 1]]
                    ok = np.flatnonzero((A >= 0) & (B >= 0) & (A != B))
                    e2 = match_faces(topo, np.stack([A[ok], B[ok]], axis=1), n0)
                    hit = e2 >= 0
                    hit[hit] = asm.slot[e2[hit]] >= 0
                    e1, e2, same = asm.used_edges[ok[hit]], e2[hit], (A < B)[ok[hit]]
                    k = np.arange(q - 1)
                    mine = n0 + asm.slot[e1, None] * (q - 1) + k
                    theirs = n0 + asm.slot[e2, None] * (q - 1) + np.where(same[:, None], k, q - 2 - k)
                    new.append(np.stack([mine.ravel(), theirs.ravel()], axis=1))
        extra = np.unique(np.concatenate(new), axis=0) if new else np.zeros((0, 2), dtype=np.int64)
        out.append((kind, np.concatenate([pairs, extra])))
    return out


# ------------------------------------------------------------------------------------------------- curving
def curve_result(mesh: Mesh, curves: Mapping[str, Any] | None, order: int, scope: str = "wall", *,
                 fix: bool = True) -> CurveResult:
    """Curve a mesh to order ``order``; see :func:`curve` (this also returns the element map and the counts).

    Parameters
    ----------
    fix : bool
        Relax the neighbours of elements that plain curving leaves invalid or badly distorted (default).
        With False an invalid element is an error at once and distorted ones are kept.
    """
    q = _check_order(order)
    if scope not in ("wall", "all"):
        raise InputError(f"scope {scope!r}: expected 'wall' (the elements on curved groups) or 'all'")
    curves = _check_curves(mesh, curves)
    if mesh.order > 1:
        warnings.warn(f"the mesh is of order {'/'.join(map(str, mesh.orders))}: curved again from its corners "
                      "(its high-order nodes are dropped)", stacklevel=2)
    base, node_map = _straight_base(mesh)
    m = base.n_elements
    area = element_areas(base.nodes, base.corners)
    if (area <= 0).any():
        e = int(np.flatnonzero(area <= 0)[0])
        raise InputError(f"element {e + 1} (1-based) is clockwise or flat (corners {(base.corners[e] + 1).tolist()});"
                         " expected counter-clockwise elements")
    identity = np.arange(m)
    if q == 1:
        bounds = ho.JacobianBounds(np.zeros(0), np.zeros(0), np.zeros(0, bool), np.zeros(0, bool))
        return CurveResult(base, identity, node_map, 1, 0, 0, bounds, np.zeros(0, dtype=np.int64))

    topo = mesh_edges(base)
    lat = _Lattice.of(q)
    wall = _wall_edges(base, topo, curves, q)
    if scope == "all":
        in_q = np.ones(m, dtype=bool)
    else:
        in_q = np.zeros(m, dtype=bool)
        in_q[topo.first[wall.edges] // 3] = True
    over = _Overrides.empty(q)
    asm = _assemble(base, topo, lat, in_q, wall, over)
    rows = np.flatnonzero(asm.moved)
    bounds = ho.jacobian_bounds(asm.nodes[asm.conn[rows]])
    bad = ~bounds.certified | (bounds.scaled < MIN_SCALED_JACOBIAN)
    fixed = relaxed = 0
    if bad.any():
        cand = asm.elems[rows[bad]]
        invalid = ~bounds.certified[bad]
        if not fix:
            if invalid.any():
                raise _failure(base, topo, wall, cand[invalid], q, float(bounds.lower[bad][invalid].min()))
        else:
            in_q, over, fixed_set, relaxed_set, failed = _fix(base, topo, lat, in_q, wall, over, cand,
                                                              bounds.scaled[bad], invalid)
            if failed.size:
                lower = float(bounds.lower[bad][np.isin(cand, failed)].min())
                raise _failure(base, topo, wall, failed, q, lower)
            fixed, relaxed = len(fixed_set), len(relaxed_set)
            if fixed < cand.size:
                log.info("%d badly distorted element(s) kept as they are (valid; no relaxation improved them)",
                         cand.size - fixed)
            asm = _assemble(base, topo, lat, in_q, wall, over)
            rows = np.flatnonzero(asm.moved)
            bounds = ho.jacobian_bounds(asm.nodes[asm.conn[rows]])
            if not bounds.valid:  # cannot happen: every accepted patch was certified as placed here
                raise _failure(base, topo, wall, asm.elems[rows[~bounds.certified]], q, float(bounds.lower.min()))

    rest = np.flatnonzero(~in_q)
    groups = [g for g in (asm.conn, base.corners[rest]) if len(g)]
    out = Mesh(asm.nodes, groups[0] if len(groups) == 1 else groups, dict(base.boundaries),
               _periodic(base, topo, asm, q))
    element_map = np.concatenate([asm.elems, rest])
    return CurveResult(out, element_map, node_map, q, fixed, relaxed, bounds, rows)


def curve(mesh: Mesh, curves: Mapping[str, Any] | None, order: int, scope: str = "wall") -> Mesh:
    """The mesh made of order ``order``, the high-order nodes of its wall edges on their curves.

    Parameters
    ----------
    mesh : Mesh
        A valid mesh (counter-clockwise). A mesh already of order > 1 is curved again from its corners (a
        warning says so).
    curves : mapping of str to curve, or None
        Boundary group name -> :class:`~airfoilmesh.geometry.BoundaryCurve` or ``CircleCurve``: the curved
        groups. Other groups (the far field) stay straight.
    order : int
        The geometric order q, 1 to 4; 1 gives the straight mesh back.
    scope : {"wall", "all"}
        ``"wall"``: the elements with a face on a curved group (and neighbours a fix relaxed) become order q, the
        others stay order 1 in a second group; ``"all"``: every element is order q, in one group.

    Returns
    -------
    Mesh
        Element and node layout in the module docstring; :func:`curve_result` also gives the element map.

    Raises
    ------
    InputError
        For an order outside 1..4, an unknown scope or group, or an element that cannot be made valid (named,
        1-based, with where it is).
    """
    return curve_result(mesh, curves, order, scope).mesh
