"""Curving: a straight mesh made of order q, its wall edges on the true geometry (the ``curve`` stage).

The corners stay; the high-order nodes of the wall edges go on their curves, blended into their elements, and
every moved element is certified valid (fixed by relaxing its neighbours where it is not). The rules and the
result's layout: ``docs/design/curving.md``.
"""

from __future__ import annotations

import functools
import logging
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import highorder as ho
from .curvebase import check_curves, layer_columns, straight_base
from .curving_engine import (
    FIX_LAYERS,
    MIN_SCALED_JACOBIAN,
    Lattice,
    Overrides,
    Wall,
    assemble,
    fix_elements,
    layer_placement,
    periodic_pairs,
    wall_edges,
)
from .deprecation import warn_deprecated
from .errors import InputError
from .geometry.curve import BoundaryCurve
from .mesh import Mesh, MeshResult, as_mesh, frozen
from .topology import EdgeTopology, element_areas, mesh_edges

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

_TURN = 1e-6  # |sin| of the turn at a node above which a boundary polyline bends there
_STRAIGHT_TURNS = 4  # a group bending at no more nodes than this is straight pieces (a box far field)


@dataclass(frozen=True, eq=False)
class CurveResult(MeshResult):
    """A curved mesh and what curving did.

    Attributes
    ----------
    mesh : Mesh
        The curved mesh: at order q the elements on curved groups (and the neighbours a fix relaxed), then the
        others at order 1 (``docs/design/curving.md``, "Layout of the result").
    element_map : (M,) int64
        0-based input element of each output element.
    node_map : (N1,) int64
        0-based input node of each of the output's first N1 nodes (the corners); the others are new.
    order : int
        The order q of the curved group.
    fixed, relaxed : int
        Elements plain curving would have left invalid or badly distorted, fixed by relaxing neighbours; and
        the elements whose high-order nodes those fixes placed (the fixed ones and their neighbours).
    bounds : highorder.JacobianBounds
        Certified det J bounds of the output elements with a moved node (``curved_elements``).
    curved_elements : (K,) int64
        0-based output elements with a moved high-order node (the others are straight).
    layers : (K,) int64
        The layer of each curved element in its column of layer quads (0 on the wall; -1: not in a column).
    """

    mesh: Mesh
    element_map: np.ndarray
    node_map: np.ndarray
    order: int
    fixed: int
    relaxed: int
    bounds: ho.JacobianBounds
    curved_elements: np.ndarray
    layers: np.ndarray | None = None

    @property
    def min_scaled_jacobian(self) -> float:
        """The smallest certified scaled Jacobian over the curved elements (1.0 when none is curved)."""
        return float(self.bounds.scaled.min()) if self.curved_elements.size else 1.0

    @property
    def layer_min_scaled_jacobian(self) -> np.ndarray:
        """(L,) float64: the smallest certified scaled Jacobian of the curved elements of each layer (index 0 the
        wall's), over the layers of a layer mesh's columns; NaN for a layer none of whose elements is curved, empty
        without layers."""
        lay = self.layers if self.layers is not None else np.zeros(0, dtype=np.int64)
        on = lay >= 0
        if not on.any():
            return np.zeros(0)
        out = np.full(int(lay[on].max()) + 1, np.inf)
        np.minimum.at(out, lay[on], self.bounds.scaled[on])
        out[np.isinf(out)] = np.nan
        return out


# ------------------------------------------------------------------------------------------------ checks
def _check_order(order: Any) -> int:
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or not 1 <= order <= MAX_ORDER:
        raise InputError(f"order {order!r}: expected a whole number from 1 to {MAX_ORDER} (the geometric order q)")
    return int(order)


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


# ------------------------------------------------------------------------------------------------ failure
def _failure(base: Mesh, topo: EdgeTopology, wall: Wall, failed: np.ndarray, q: int, lower: float) -> InputError:
    e = int(failed[0])
    cx, cy = base.nodes[base.corners[e]].mean(axis=0)
    hit, at = wall.lookup(topo.elem_edges[e])
    where = f" next to group {wall.names[wall.group[at[hit][0]]]!r}" if hit.any() else ""
    more = f" ({failed.size - 1} more element(s) likewise)" if failed.size > 1 else ""
    return InputError(f"element {e + 1} (1-based, of the input) at ({cx:.6g}, {cy:.6g}){where} cannot be curved to "
                      f"order {q} without det J <= 0 (certified min det J {lower:.3g}), even relaxing {FIX_LAYERS} "
                      f"layers of neighbours{more}; refine the mesh there and curve again")



# ------------------------------------------------------------------------------------------------- curving
def curve_result(mesh: Mesh, curves: Mapping[str, Any] | None, order: int, scope: str = "wall", *,
                 fix: bool = True) -> CurveResult:
    """Deprecated: use ``curve(mesh, order, curves=curves, scope=scope, fix=fix)``, which returns this result."""
    warn_deprecated("curve_result() is replaced by curve(mesh, order, curves=...), which returns the CurveResult")
    return _curve(as_mesh(mesh, "curve_result"), curves, order, scope, fix)


def _curve(mesh: Mesh, curves: Mapping[str, Any] | None, order: int, scope: str, fix: bool) -> CurveResult:
    q = _check_order(order)
    if scope not in ("wall", "all"):
        raise InputError(f"scope {scope!r}: expected 'wall' (the elements on curved groups) or 'all'")
    curves = check_curves(mesh, curves)
    if mesh.order > 1:
        warnings.warn(f"the mesh is of order {'/'.join(map(str, mesh.orders))}: curved again from its corners "
                      "(its high-order nodes are dropped)", stacklevel=3)
    base, node_map = straight_base(mesh)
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
    lat = Lattice.of(q)
    wall = wall_edges(base, topo, curves, q)
    if scope == "all":
        in_q = np.ones(m, dtype=bool)
    else:
        in_q = np.zeros(m, dtype=bool)
        in_q[topo.first[wall.edges] // 3] = True
    over = Overrides.empty(q)
    level = np.full(m, -1, dtype=np.int64)
    if base.quads.size and wall.edges.size:  # a layer mesh: the wall's curvature carried up its columns
        lp = layer_placement(base, topo, lat, wall, layer_columns(base, topo, wall.edges))
        in_q[lp.elems] = True
        over = lp.over
        level[lp.elems] = lp.level
    asm = assemble(base, topo, lat, in_q, wall, over)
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
            in_q, over, fixed_set, relaxed_set, failed = fix_elements(base, topo, lat, in_q, wall, over, cand,
                                                              bounds.scaled[bad], invalid)
            if failed.size:
                lower = float(bounds.lower[bad][np.isin(cand, failed)].min())
                raise _failure(base, topo, wall, failed, q, lower)
            fixed, relaxed = len(fixed_set), len(relaxed_set)
            if fixed < cand.size:
                log.info("%d badly distorted element(s) kept as they are (valid; no relaxation improved them)",
                         cand.size - fixed)
            asm = assemble(base, topo, lat, in_q, wall, over)
            rows = np.flatnonzero(asm.moved)
            bounds = ho.jacobian_bounds(asm.nodes[asm.conn[rows]])
            if not bounds.valid:  # cannot happen: every accepted patch was certified as placed here
                raise _failure(base, topo, wall, asm.elems[rows[~bounds.certified]], q, float(bounds.lower.min()))

    rest = np.flatnonzero(~in_q)
    groups = [g for g in (asm.conn, base.corners[rest]) if len(g)]
    element_map = np.concatenate([asm.elems, rest])
    quads = None
    if base.quads.size:
        new = np.empty(m, dtype=np.int64)
        new[element_map] = np.arange(m)
        quads = new[base.quads]
    out = Mesh(asm.nodes, groups[0] if len(groups) == 1 else groups, dict(base.boundaries),
               periodic_pairs(base, topo, asm.slot, q), quads=quads)
    return CurveResult(out, element_map, node_map, q, fixed, relaxed, bounds, rows,
                       layers=frozen(level[asm.elems[rows]]))


def _old_form(fn):
    """Let :func:`curve` take the old form ``curve(mesh, curves, order[, scope])`` for one release."""

    @functools.wraps(fn)
    def call(mesh, *args, **kwargs):
        if args and (isinstance(args[0], Mapping) or args[0] is None):
            warn_deprecated("curve(mesh, curves, order): write curve(mesh, order, curves=curves)")
            kwargs["curves"], args = args[0], args[1:]
            if len(args) == 2:
                kwargs["scope"], args = args[1], args[:1]
        return fn(mesh, *args, **kwargs)

    return call


@_old_form
def curve(mesh: Mesh, order: int, *, curves: Mapping[str, Any] | None = None, scope: str = "wall",
          fix: bool = True) -> CurveResult:
    """The mesh made of order q, the high-order nodes of its wall edges on their curves.

    Parameters
    ----------
    mesh : Mesh
        A valid mesh; one of order > 1 is curved again from its corners (with a warning).
    order : int
        q, 1 to 4 (1: the straight mesh).
    curves : mapping of str to curve, optional
        Boundary group name -> ``BoundaryCurve``/``CircleCurve``: the curved groups; others stay straight.
    scope : {"wall", "all"}
        Order q for the elements on curved groups (the others order 1: ``docs/design/curving.md``), or all.
    fix : bool
        Relax the neighbours of elements plain curving leaves invalid or badly distorted (default); False:
        an invalid element is an error at once. An element nothing fixes is an InputError naming it.

    Examples
    --------
    >>> from airfoilmesh import CircleCurve, Mesh
    >>> rim = np.c_[np.cos(np.arange(6) * np.pi / 3), np.sin(np.arange(6) * np.pi / 3)]  # a hexagon in the circle
    >>> disc = Mesh(np.vstack([[0.0, 0.0], rim]), [[0, i, i % 6 + 1] for i in range(1, 7)],
    ...             {"wall": [[i, i % 6 + 1] for i in range(1, 7)]})
    >>> curved = curve(disc, 2, curves={"wall": CircleCurve((0.0, 0.0), 1.0)}).mesh
    >>> curved.orders, curved.n_nodes, bool(np.isclose(np.hypot(*curved.nodes.T).max(), 1.0))
    ((2,), 19, True)
    """
    return _curve(as_mesh(mesh, "curve"), curves, order, scope, fix)
