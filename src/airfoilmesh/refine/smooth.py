"""Relaxation smoothing (docs/reference.md [R7]) and the guard that every node move in the package goes through:
a move that would invert or collapse an element is halved until none does (``docs/design/refinement.md``)."""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..deprecation import positional_options
from ..errors import InputError, MeshError
from ..mesh import Mesh, MeshResult, as_mesh
from ..topology import blocks, element_areas, mesh_edges

__all__ = ["smooth", "SmoothResult", "guarded_move", "guarded_move_above", "GuardedMove", "neighbour_mean",
           "relax_guarded", "check_omega", "check_iterations", "complex_view", "MIN_AREA_FRACTION"]

log = logging.getLogger(__name__)

MIN_AREA_FRACTION = 1e-6
"""A moved element is valid when its area stays above this fraction of its area before the move."""

_MAX_HALVINGS = 12  # after this many halvings an offending node's move is given up entirely


def check_omega(omega: Any) -> float:
    """The relaxation factor as a float in [0, 1], or an :class:`InputError` naming the bad value."""
    try:
        w = float(omega)
    except (TypeError, ValueError):
        raise InputError(f"omega = {omega!r}; expected a number in [0, 1]") from None
    if not 0.0 <= w <= 1.0:
        raise InputError(f"omega = {omega!r}; expected a relaxation factor in [0, 1] (the course report uses 0.1, "
                         "docs/reference.md [R10])")
    return w


def check_iterations(iterations: Any) -> int:
    """The number of smoothing sweeps as an int >= 0, or an :class:`InputError` naming the bad value."""
    if isinstance(iterations, bool) or not isinstance(iterations, (int, np.integer)) or iterations < 0:
        raise InputError(f"iterations = {iterations!r}; expected a whole number >= 0")
    return int(iterations)


@dataclass(frozen=True)
class GuardedMove:
    """What :func:`guarded_move` did.

    Attributes
    ----------
    nodes : (N, 2) float64
        All node coordinates after the move (a new array).
    fraction : (K,) float64
        Fraction of the wanted move each moving node made: 1 where the move was taken whole, less where it
        was reduced (0: given up).
    """

    nodes: np.ndarray
    fraction: np.ndarray

    @property
    def reduced(self) -> np.ndarray:
        """(K,) bool: moving nodes whose move was reduced."""
        return self.fraction < 1.0

    @property
    def n_reduced(self) -> int:
        """Number of nodes whose move was reduced."""
        return int(np.count_nonzero(self.fraction < 1.0))


def guarded_move(nodes: np.ndarray, corners: np.ndarray, moving: np.ndarray, target: np.ndarray,
                 elements: np.ndarray | None = None, *,
                 min_area_fraction: float = MIN_AREA_FRACTION) -> GuardedMove:
    """Move some nodes towards targets without inverting or collapsing any element.

    Parameters
    ----------
    nodes : (N, 2) float64
        Coordinates before the move; every element must be valid (counter-clockwise, area > 0) here.
    corners : (M, 3) int64
        0-based corner nodes of the elements, counter-clockwise.
    moving : (K,) int64
        0-based indices of the nodes to move, without repeats.
    target : (K, 2) float64
        Wanted positions of the moving nodes.
    elements : (L,) int64, optional
        0-based elements including every one with a moving corner (a superset is fine; default: all).
    min_area_fraction : float
        An element is valid after the move when its area is above this fraction of its area before.

    Returns
    -------
    GuardedMove
        The new coordinates and each node's fraction of its move: a node of an element that would be invalid
        has its move halved, all such nodes at once, until every element is valid (after 12 halvings: 0).
    """
    moving = np.asarray(moving, dtype=np.int64)
    target = np.asarray(target, dtype=np.float64).reshape(-1, 2)
    nodes = np.asarray(nodes, dtype=np.float64)
    fraction = np.ones(moving.size)
    if moving.size == 0:
        return GuardedMove(nodes.copy(), fraction)
    tri = corners if elements is None else corners[np.asarray(elements, dtype=np.int64)]
    # Unscaled areas (scale=1.0): the guard compares exactly these, before and after.
    threshold = min_area_fraction * element_areas(nodes, tri, scale=1.0)
    return guarded_move_above(nodes, tri, moving, target, threshold)


def guarded_move_above(nodes: np.ndarray, tri: np.ndarray, moving: np.ndarray, target: np.ndarray,
                       threshold: np.ndarray) -> GuardedMove:
    """:func:`guarded_move` of the elements ``tri`` (L, 3) with their thresholds given: an element is valid after
    the move when its unscaled area (``element_areas(..., scale=1.0)``) is above ``threshold`` (L,), which this
    may change (where it is <= 0: -inf, an element invalid before the move is not held against it)."""
    moving = np.asarray(moving, dtype=np.int64)
    target = np.asarray(target, dtype=np.float64).reshape(-1, 2)
    threshold[threshold <= 0] = -np.inf
    moved = nodes.copy()
    moved[moving] = target
    bad = np.flatnonzero(element_areas(moved, tri, scale=1.0) <= threshold)
    return _halved(nodes, moved, tri, moving, target, threshold, bad)


def _halved(nodes: np.ndarray, moved: np.ndarray, tri: np.ndarray, moving: np.ndarray, target: np.ndarray,
            threshold: np.ndarray, bad: np.ndarray) -> GuardedMove:
    """The moves of :func:`guarded_move` from the state after the whole moves (``moved``, changed in place):
    ``threshold`` (min_area_fraction times the areas of ``tri`` before the move, -inf where that is <= 0) and
    the elements ``bad`` at or below it."""
    fraction = np.ones(moving.size)
    rounds = 0
    if bad.size:
        start = nodes[moving]
        step = target - start
        slot = np.full(nodes.shape[0], -1, dtype=np.int64)
        slot[moving] = np.arange(moving.size)
        st = slot[tri]
        halvings = np.zeros(moving.size, dtype=np.int64)
        changed = np.zeros(moving.size + 1, dtype=bool)  # the last entry stands for "not a moving node"
    # Terminates: a bad element always has a moving corner with fraction > 0 (all at 0 is the valid start),
    # and every round halves or zeroes the fraction of each such corner.
    while bad.size:
        rounds += 1
        s = st[bad].ravel()
        s = np.unique(s[s >= 0])
        s = s[fraction[s] > 0]
        if s.size == 0:  # only possible when ``elements`` missed an element of a moving node
            break
        halvings[s] += 1
        fraction[s] = np.where(halvings[s] > _MAX_HALVINGS, 0.0, 0.5 * fraction[s])
        moved[moving[s]] = start[s] + fraction[s, None] * step[s]
        # Only the elements around the nodes just moved back can have changed.
        changed[:] = False
        changed[s] = True
        check = np.flatnonzero(changed[st[:, 0]] | changed[st[:, 1]] | changed[st[:, 2]])
        bad = check[element_areas(moved, tri[check], scale=1.0) <= threshold[check]]
    log.debug("guarded_move: %d round(s)", rounds)
    return GuardedMove(moved, fraction)


def neighbour_mean(nodes: np.ndarray, corners: np.ndarray, which: np.ndarray) -> np.ndarray:
    """Mean position of the edge neighbours of interior nodes.

    Parameters
    ----------
    nodes : (N, 2) float64
    corners : (L, 3) int64
        0-based corners of (at least) every element that has one of ``which`` as a corner.
    which : (K,) int64
        0-based interior nodes: their elements form a closed fan, so the sum over them of the two other corners
        counts every neighbour exactly twice (no edge list is needed).

    Returns
    -------
    (K, 2) float64
    """
    which = np.asarray(which, dtype=np.int64)
    k = which.size
    slot = np.zeros(nodes.shape[0], dtype=np.int64)  # 0: not wanted, i + 1: which[i]
    slot[which] = np.arange(1, k + 1)
    cx = np.ascontiguousarray(nodes[:, 0])
    cy = np.ascontiguousarray(nodes[:, 1])
    count = np.zeros(k + 1)
    sx = np.zeros(k + 1)
    sy = np.zeros(k + 1)
    for j in range(3):  # the elements where a wanted node is corner j add their two other corners
        sj = slot[corners[:, j]]
        keep = np.flatnonzero(sj)
        sj = sj[keep]
        a, b = corners[keep, (j + 1) % 3], corners[keep, (j + 2) % 3]
        count += np.bincount(sj, minlength=k + 1)
        sx += np.bincount(sj, cx[a] + cx[b], minlength=k + 1)
        sy += np.bincount(sj, cy[a] + cy[b], minlength=k + 1)
    mean = np.empty((k, 2))
    with np.errstate(invalid="ignore", divide="ignore"):
        mean[:, 0] = sx[1:] / (2.0 * count[1:])
        mean[:, 1] = sy[1:] / (2.0 * count[1:])
    lonely = count[1:] == 0  # a node in no element of ``corners`` stays put
    mean[lonely] = nodes[which[lonely]]
    return mean


def complex_view(x: np.ndarray) -> np.ndarray:
    """(N,) complex128 view of (N, 2) float64 coordinates (x + iy): one gather fetches a node's x and y together
    (one cache line, where gathers from separate x and y arrays miss twice)."""
    return np.ascontiguousarray(x, dtype=np.float64).view(np.complex128).ravel()


def relax_guarded(nodes: np.ndarray, corners: np.ndarray, which: np.ndarray, omega: float,
                  extra: np.ndarray | None = None, *, min_area_fraction: float = MIN_AREA_FRACTION) -> GuardedMove:
    """One guarded sweep of smoothing on interior nodes: ``x_i -> (1 - omega) x_i + omega mean(x_j)``.

    The same, bit for bit, as ``guarded_move(nodes, concat(corners, extra), which, (1 - omega) nodes[which] +
    omega neighbour_mean(nodes, corners, which))``, with the neighbour sums in one pass over ``corners`` (block
    by block).

    Parameters
    ----------
    nodes : (N, 2) float64
    corners : (L, 3) int64
        Every element that has a node of ``which`` as a corner, once, valid (others may be listed too: they add
        nothing to the sums and stay valid).
    which : (K,) int64
        0-based interior nodes (see :func:`neighbour_mean`), without repeats.
    omega : float
    extra : (L', 3) int64, optional
        More triangles the move must keep valid (e.g. refinements to come).

    Returns
    -------
    GuardedMove
    """
    which = np.asarray(which, dtype=np.int64)
    extra = np.zeros((0, 3), dtype=np.int64) if extra is None else extra
    n, k = nodes.shape[0], which.size
    cv = complex_view(nodes)
    slot = np.zeros(n, dtype=np.int32 if k < 2**31 - 1 else np.int64)  # 0: not moving, i + 1: which[i]
    slot[which] = np.arange(1, k + 1)
    count = np.zeros(k + 1, dtype=np.int64)
    # The sum over its elements of the two other corners, for each node, per local corner j of the node: added
    # element by element in order (ufunc.at, like bincount), and the three added in the order neighbour_mean
    # adds them.
    sums = np.zeros((3, k + 1), dtype=np.complex128)
    for i, j in blocks(corners.shape[0], 4):
        blk = corners[i:j].T  # (3, B): corner c of each element is row c
        p = np.take(cv, blk)
        at = np.take(slot, blk)
        for c in range(3):
            keep = np.flatnonzero(at[c])
            s = np.take(at[c], keep)
            np.add.at(count, s, 1)
            w = np.take(p[(c + 1) % 3], keep)
            w += np.take(p[(c + 2) % 3], keep)
            np.add.at(sums[c], s, w)
    total = np.zeros(k + 1, dtype=np.complex128)
    for c in range(3):
        total += sums[c]
    mean = np.empty((k, 2))
    half = 2.0 * count[1:]
    with np.errstate(invalid="ignore", divide="ignore"):
        mean[:, 0] = total.real[1:] / half
        mean[:, 1] = total.imag[1:] / half
    lonely = count[1:] == 0  # a node in no element of ``corners`` stays put
    mean[lonely] = nodes[which[lonely]]
    target = (1 - omega) * nodes[which] + omega * mean

    moved = np.array(nodes, dtype=np.float64)
    moved[which] = target
    # Unscaled areas (scale=1.0), as guarded_move compares them; the extra triangles after the elements.
    before = [element_areas(nodes, corners, scale=1.0), element_areas(nodes, extra, scale=1.0)]
    threshold = min_area_fraction * np.concatenate(before)
    threshold[threshold <= 0] = -np.inf
    after = np.concatenate([element_areas(moved, corners, scale=1.0), element_areas(moved, extra, scale=1.0)])
    bad = np.flatnonzero(after <= threshold)
    if not bad.size:
        return GuardedMove(moved, np.ones(k))
    tri = np.concatenate([corners, extra])
    return _halved(nodes, moved, tri, which, target, threshold, bad)


@dataclass(frozen=True)
class SmoothResult(MeshResult):
    """What :func:`smooth` returns.

    Attributes
    ----------
    mesh : Mesh
        The smoothed mesh (same topology, new coordinates).
    moved : (K,) int64
        0-based nodes that were smoothed.
    guarded_nodes : int
        Nodes whose move was reduced (over all iterations) to keep every element valid.
    """

    mesh: Mesh
    moved: np.ndarray
    guarded_nodes: int


def _boundary_nodes(mesh: Mesh) -> np.ndarray:
    """(N,) bool: nodes on a one-sided edge, on a boundary face or in a periodic pair."""
    topo = mesh_edges(mesh)
    on = np.zeros(mesh.n_nodes, dtype=bool)
    on[topo.nodes_of(np.flatnonzero(topo.second < 0)).ravel()] = True
    for faces in mesh.boundaries.values():
        on[faces.ravel()] = True
    for _, pairs in mesh.periodic:
        on[pairs.ravel()] = True
    return on


def _sliding(mesh: Mesh, curves: Mapping[str, Any], allowed: np.ndarray):
    """Per curved group, the boundary nodes that may slide along its curve.

    Returns a list of (name, nodes (S,) int64, faces (K, 2) of the group, curve, parameters (S,) of the nodes).
    A node slides when it is in exactly one group and two of its faces, in no periodic pair, allowed, and
    not at a corner or joint of the curve.
    """
    n = mesh.n_nodes
    groups_of = np.zeros(n, dtype=np.int64)
    for faces in mesh.boundaries.values():
        g = np.zeros(n, dtype=bool)
        g[faces.ravel()] = True
        groups_of += g
    fixed = groups_of != 1
    for _, pairs in mesh.periodic:
        fixed[pairs.ravel()] = True
    plan = []
    for name, faces in mesh.boundaries.items():
        curve = curves.get(name)
        if curve is None or faces.size == 0:
            continue
        deg = np.bincount(faces.ravel(), minlength=n)
        cand = np.unique(faces.ravel())
        cand = cand[(deg[cand] == 2) & ~fixed[cand] & allowed[cand]]
        if cand.size == 0:
            continue
        _, t, _ = curve.project(mesh.nodes[cand])
        # Corners and joints (where the curvature jumps, e.g. a NACA section's x = p) stay mesh nodes.
        corner_t = np.concatenate([np.asarray(curve.corners, dtype=np.float64),
                                   np.asarray(getattr(curve, "joints", ()), dtype=np.float64), [curve.length]])
        near_corner = (np.abs(t[:, None] - corner_t[None, :]) <= 1e-9 * curve.length).any(axis=1)
        if (~near_corner).any():
            plan.append((name, cand[~near_corner], faces, curve, t[~near_corner]))
    return plan


@positional_options("omega", "iterations", "curves", "nodes")
def smooth(mesh: Mesh, *, omega: float, iterations: int = 1, curves: Mapping[str, Any] | None = None,
           nodes: Any = None) -> SmoothResult:
    """Relaxation smoothing of a whole mesh (docs/reference.md [R7]), guarded against inverted elements.

    Parameters
    ----------
    mesh : Mesh
        An order-1 mesh.
    omega : float
        In [0, 1]: each node moves to ``(1 - omega) x_i + omega * mean(x_j)`` over its edge neighbours ``j``,
        all at once (Jacobi); 0 moves nothing.
    iterations : int
        Sweeps, each from the positions of the previous one.
    curves : mapping of str to curve, optional
        Boundary group name -> curve: that group's nodes slide along it (corners stay); others stay fixed.
    nodes : array_like of int, optional
        0-based nodes to smooth (default: every interior and sliding node).

    Examples
    --------
    >>> from airfoilmesh import Mesh
    >>> mesh = Mesh([[0, 0], [1, 0], [1, 1], [0, 1], [0.3, 0.4]], [[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])
    >>> out = smooth(mesh, omega=1.0)
    >>> out.mesh.nodes[4].tolist(), out.moved.tolist()
    ([0.5, 0.5], [4])
    """
    mesh = as_mesh(mesh, "smooth")
    w = check_omega(omega)
    check_iterations(iterations)
    if mesh.order != 1:
        orders = " and ".join(str(q) for q in sorted(set(mesh.orders), reverse=True))
        raise MeshError(f"smoothing works on straight (order-1) meshes and this one has elements of order {orders}: "
                        "smooth its straight mesh, then curve it (airfoilmesh curve; refinement of a curved mesh "
                        "smooths it and keeps it curved)")
    n = mesh.n_nodes
    allowed = np.ones(n, dtype=bool)
    if nodes is not None:
        idx = np.asarray(nodes)
        if idx.size and not np.issubdtype(idx.dtype, np.integer):
            raise InputError(f"nodes must be 0-based node indices (integers), got dtype {idx.dtype}")
        idx = idx.astype(np.int64).ravel()
        if idx.size and (idx.min() < 0 or idx.max() >= n):
            bad = int(idx[(idx < 0) | (idx >= n)][0])
            raise InputError(f"node {bad} is outside 0..{n - 1} (0-based)")
        allowed = np.zeros(n, dtype=bool)
        allowed[idx] = True
    if curves:
        unknown = sorted(set(curves) - set(mesh.boundaries))
        if unknown:
            raise InputError(f"curves given for {', '.join(unknown)}, which are not boundary groups of the mesh "
                             f"({', '.join(mesh.boundaries)})")
    corners = mesh.corners
    interior = np.flatnonzero(~_boundary_nodes(mesh) & allowed)
    plan = _sliding(mesh, curves, allowed) if curves else []
    sliding = np.concatenate([c for _, c, _, _, _ in plan]) if plan else np.zeros(0, dtype=np.int64)
    x = np.array(mesh.nodes, copy=True)
    if w == 0 or iterations == 0 or (interior.size == 0 and sliding.size == 0):
        return SmoothResult(mesh, np.concatenate([interior, sliding]), 0)

    touch = np.zeros(n, dtype=bool)
    touch[interior] = True
    touch[sliding] = True
    local = np.flatnonzero(touch[corners].any(axis=1))
    sub = corners[local]
    reduced = np.zeros(n, dtype=bool)
    for _ in range(int(iterations)):
        target_i = (1 - w) * x[interior] + w * neighbour_mean(x, sub, interior)
        targets = [target_i]
        params = []
        for _, cand, faces, curve, t in plan:
            nb = np.zeros((n, 2))
            nb[:, 0] = np.bincount(faces[:, 0], x[faces[:, 1], 0], minlength=n)
            nb[:, 0] += np.bincount(faces[:, 1], x[faces[:, 0], 0], minlength=n)
            nb[:, 1] = np.bincount(faces[:, 0], x[faces[:, 1], 1], minlength=n)
            nb[:, 1] += np.bincount(faces[:, 1], x[faces[:, 0], 1], minlength=n)
            relaxed = (1 - w) * x[cand] + w * 0.5 * nb[cand]
            # warm start at the node's own parameter: it stays on its side of a thin trailing edge
            on_curve, t_new, _ = curve.project(relaxed, t_guess=t)
            targets.append(on_curve)
            params.append(t_new)
        move = np.concatenate([interior, sliding])
        target = np.concatenate(targets)
        back = np.zeros(sliding.size, dtype=bool)
        while True:
            g = guarded_move(x, corners, move, target, elements=local)
            # A sliding node whose move was cut would leave its curve: it stays where it was instead.
            cut = g.reduced[interior.size:] & ~back
            if not cut.any():
                break
            back |= cut
            target[interior.size:][cut] = x[sliding[cut]]
        reduced[interior[g.reduced[:interior.size]]] = True
        reduced[sliding[back]] = True
        x = g.nodes
        start = 0
        for k, (name, cand, faces, curve, t) in enumerate(plan):
            keep = ~back[start:start + cand.size]
            t = np.where(keep, params[k], t)
            plan[k] = (name, cand, faces, curve, t)
            start += cand.size
    n_guard = int(reduced.sum())
    if n_guard:
        log.warning("smoothing: the move of %d node(s) was reduced to keep every element valid", n_guard)
    return SmoothResult(mesh.replace(nodes=x), np.concatenate([interior, sliding]), n_guard)
