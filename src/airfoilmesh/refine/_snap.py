"""Snapping and smoothing of a refinement's new nodes: new wall nodes onto their curves, new interior nodes
relaxed (docs/reference.md [R7]); both guarded so that no element, nor the red refinement of a new green
family, is ever inverted."""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..curvebase import rough_parameters
from ..geometry.curve import BoundaryCurve
from ..topology import element_areas
from ._patterns import RED
from ._plan import NO_RECORD, Plan
from .layers import LayerRefinement
from .smooth import MIN_AREA_FRACTION, guarded_move, guarded_move_above, relax_guarded

__all__ = ["place", "report", "snap", "snap_targets", "snap_uniform"]

log = logging.getLogger(__name__)


def _snap_targets(curve: Any, x: np.ndarray, a: np.ndarray, b: np.ndarray, m: np.ndarray) -> np.ndarray:
    """Points on ``curve`` for the midpoints ``m`` of the boundary faces (a, b) (all (K,) node indices).

    For a spline the closest point is looked for next to the middle of the parameters of a and b (a warm
    start that is both faster and right where the curve comes back close, as at a thin trailing edge);
    nodes a, b that are not on the curve get the full search.
    """
    if not isinstance(curve, BoundaryCurve):
        return curve.project(x[m])[0]
    ends, inv = np.unique(np.concatenate([a, b]), return_inverse=True)
    length = curve.length
    _, t_end, dist = curve.project(x[ends], t_guess=rough_parameters(curve, x[ends]))
    off = np.flatnonzero(dist > 1e-9 * length)  # not on the curve (a foreign mesh): the global answer
    if off.size:
        t_end[off] = curve.project(x[ends[off]])[1]
    ta, tb = t_end[inv[: a.size]], t_end[inv[a.size:]]
    d = tb - ta
    d = np.where(d > 0.5 * length, d - length, np.where(d < -0.5 * length, d + length, d))
    guess = np.mod(ta + 0.5 * d, length)
    return curve.project(x[m], t_guess=guess)[0]


def snap_targets(x: np.ndarray, faces: Mapping[str, np.ndarray], face_mid: Mapping[str, np.ndarray],
                 curves: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """The new boundary nodes of curved groups and their points on the curves: (K,) nodes, (K, 2) targets."""
    moving, targets = [], []
    for name, curve in curves.items():
        mid = face_mid.get(name)
        if mid is None or not (mid >= 0).any():
            continue
        s = mid >= 0
        f = faces[name][s]
        targets.append(_snap_targets(curve, x, f[:, 0], f[:, 1], mid[s]))
        moving.append(mid[s])
    if not moving:
        return np.zeros(0, dtype=np.int64), np.zeros((0, 2))
    moving = np.concatenate(moving)
    targets = np.concatenate(targets)
    moving, first = np.unique(moving, return_index=True)  # a face listed twice has one midpoint
    return moving, targets[first]


def _around(corners: np.ndarray, nodes: np.ndarray, among: np.ndarray, n_nodes: int,
            among_corners: np.ndarray | None = None) -> np.ndarray:
    """The elements of ``among`` with a corner in ``nodes`` (``among_corners``: ``corners[among]``, if known)."""
    at = np.zeros(n_nodes, dtype=bool)
    at[nodes] = True
    c = corners[among] if among_corners is None else among_corners
    return among[at[c[:, 0]] | at[c[:, 1]] | at[c[:, 2]]]


def snap(x: np.ndarray, corners: np.ndarray, faces: Mapping[str, np.ndarray], face_mid: dict,
         curves: Mapping[str, Any], elements: np.ndarray, element_corners: np.ndarray | None = None,
         families: tuple[np.ndarray, np.ndarray] | None = None, layers: LayerRefinement | None = None):
    """Project the new boundary nodes of curved groups onto their curves (guarded), with their stacks (``layers``).

    ``elements`` must hold every element with a new node (``element_corners``: their corners, if known).
    ``families``: the parents and midpoints of the new green families, whose red refinements (to come when a
    family is removed) the move must keep valid too, as smoothing does (:func:`_smooth_new`): a snapped midpoint
    of a thin parent's wall face can invert the red child between the midpoints while both green members stay
    valid (the midpoint moves by the sagitta: the members invert past their full height, that child past half).
    ``layers``: a layer mesh's refinement: its quads' centres and the stacks above the new wall nodes move too.
    Returns the new coordinates, the snapped nodes and the number whose snap was reduced.
    """
    moving, targets = snap_targets(x, faces, face_mid, curves)
    snapped = moving
    if layers is not None:
        up, up_targets = layers.moves(x, moving, targets)
        moving, targets = np.concatenate([moving, up]), np.concatenate([targets, up_targets])
    if not moving.size:
        return x, moving, 0
    near = _around(corners, moving, elements, x.shape[0], element_corners)
    parents, pmids = families if families is not None else NO_RECORD[1:]
    at = np.zeros(x.shape[0], dtype=bool)
    at[moving] = True
    hit = at[parents].any(axis=1) | (at[np.maximum(pmids, 0)] & (pmids >= 0)).any(axis=1)  # families it can move
    if not hit.any():
        g = guarded_move(x, corners, moving, targets, elements=near)
        return g.nodes, snapped, int(np.count_nonzero(g.reduced[:snapped.size]))
    # Guarded with the middles of the parents' unsplit faces where they are now; where a parent's corner moves,
    # its middles move with it, which _families_kept_valid checks (sending such moves back).
    n = x.shape[0]
    xv, virtual, middles = _virtual_red_children(x, parents[hit], pmids[hit])
    sub = corners[near]
    g = guarded_move(xv, np.concatenate([sub, virtual]), moving, targets)
    x1, back = _families_kept_valid(x, g.nodes[:n], sub, virtual, middles, moving)
    return x1, snapped, int(np.count_nonzero((g.reduced | back)[:snapped.size]))


def snap_uniform(x: np.ndarray, elements: np.ndarray, faces: Mapping[str, np.ndarray], face_mid: dict,
                 curves: Mapping[str, Any], layers: LayerRefinement, parent_area: np.ndarray):
    """:func:`snap` for the uniform refinement of a layer mesh (every element red, child k of element e at
    ``4 e + k``, ``elements`` all of them): the wall nodes with their stacks and the quads' centres, guarded on
    every child, whose area before the move is a quarter of its parent's (``parent_area``, unscaled).
    Returns the new coordinates and the number of new wall nodes whose snap was reduced."""
    moving, targets = snap_targets(x, faces, face_mid, curves)
    up, up_targets = layers.moves(x, moving, targets)
    threshold = np.repeat((0.25 * MIN_AREA_FRACTION) * parent_area, 4)
    g = guarded_move_above(x, elements, np.concatenate([moving, up]), np.concatenate([targets, up_targets]),
                           threshold)
    return g.nodes, int(np.count_nonzero(g.reduced[:moving.size]))


def _virtual_red_children(x: np.ndarray, parents: np.ndarray, pmids: np.ndarray):
    """The red children of green parents, with the straight midpoints of their unsplit faces appended as
    extra nodes.

    Returns the coordinates (N + V, 2), the children (4 F, 3), counter-clockwise, and the (V, 2) nodes whose
    middle each extra node is.
    """
    missing = pmids < 0
    faces = np.stack([parents[:, [1, 2]], parents[:, [2, 0]], parents[:, [0, 1]]], axis=1)[missing]
    mids = np.array(pmids, copy=True)
    mids[missing] = x.shape[0] + np.arange(faces.shape[0])
    return _with_middles(x, faces), np.concatenate([parents, mids], axis=1)[:, RED].reshape(-1, 3), faces


def _with_middles(x: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """``x`` with the middles of the node pairs ``faces`` appended."""
    return np.concatenate([x, 0.5 * (x[faces[:, 0]] + x[faces[:, 1]])])


def _families_kept_valid(x0: np.ndarray, x1: np.ndarray, sub: np.ndarray, virtual: np.ndarray,
                         faces: np.ndarray, moving: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Undo moves (``x0`` -> ``x1``, real nodes) that would make the red refinement of a new green parent invalid.

    The guard checks those refinements (``virtual``) with the straight midpoints of the parents' unsplit faces
    where they were before the move; but a parent's corner may be a node that moved (a parent made inside a
    removed family has new midpoints for corners), and its straight midpoints move with it. Where such a
    refinement is invalid once they are put back in the middle, the moved nodes of its parent go back to ``x0``
    (and so do those of any element of ``sub`` that this makes invalid, until none is: all back is ``x0``,
    valid). Returns the coordinates and the (K,) bool of the ``moving`` nodes sent back.
    """
    n = x0.shape[0]
    back = np.zeros(moving.size, dtype=bool)
    if not virtual.size:
        return x1, back
    threshold_v = MIN_AREA_FRACTION * _virtual_areas(x0, virtual, faces)
    threshold_v[threshold_v <= 0] = -np.inf
    bad_v = _virtual_areas(x1, virtual, faces) <= threshold_v
    if not bad_v.any():  # the usual case
        return x1, back
    slot = np.full(n, -1, dtype=np.int64)
    slot[moving] = np.arange(moving.size)
    # the nodes a virtual child depends on: its real corners, and the ends of its appended midpoints
    extra = np.maximum(virtual - n, 0)
    dep = np.concatenate([np.where(virtual < n, virtual, faces[extra, 0]),
                          np.where(virtual < n, virtual, faces[extra, 1])], axis=1)
    threshold_s = MIN_AREA_FRACTION * element_areas(x0, sub, scale=1.0)
    threshold_s[threshold_s <= 0] = -np.inf
    check_s = np.zeros(0, dtype=np.int64)
    while True:
        bad = np.concatenate([dep[bad_v].ravel(),
                              sub[check_s][element_areas(x1, sub[check_s], scale=1.0) <= threshold_s[check_s]].ravel()])
        s = slot[bad]
        s = np.unique(s[s >= 0])
        s = s[~back[s]]
        if not s.size:
            return x1, back
        x1 = x1.copy()
        x1[moving[s]] = x0[moving[s]]
        back[s] = True
        at = np.zeros(n, dtype=bool)
        at[moving[s]] = True
        check_s = np.flatnonzero(at[sub[:, 0]] | at[sub[:, 1]] | at[sub[:, 2]])
        bad_v = _virtual_areas(x1, virtual, faces) <= threshold_v


def _virtual_areas(x: np.ndarray, virtual: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Signed areas of the virtual red children (``x``: the real nodes; node ``N + i`` is the middle of
    ``faces[i]``), unscaled as the guard computes them."""
    n = x.shape[0]
    p = x[np.minimum(virtual, n - 1)]
    extra = virtual >= n
    f = faces[virtual[extra] - n]
    p[extra] = 0.5 * (x[f[:, 0]] + x[f[:, 1]])
    return element_areas(p.reshape(-1, 2), np.arange(3 * virtual.shape[0]).reshape(-1, 3), scale=1.0)


def _smooth_new(x: np.ndarray, sub: np.ndarray, inner: np.ndarray, w: float, iterations: int,
                parents: np.ndarray, pmids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``iterations`` guarded sweeps of smoothing (docs/reference.md [R7]) on the new interior nodes.

    ``sub`` holds the corners of every element with a new node (the plan's touched elements; those without a
    node of ``inner`` add nothing to the sums and cannot be made invalid). The guard also keeps valid the red
    refinement each new green parent (``parents``, ``pmids``) would get later, when its family is removed: that
    refinement reuses the midpoints smoothed here (and the straight midpoints of the parent's other faces, which
    move with its corners: :func:`_families_kept_valid`).
    Returns the coordinates and the (K,) bool of the nodes whose move was reduced.
    """
    n = x.shape[0]
    xv, virtual, faces = _virtual_red_children(x, parents, pmids)
    reduced = np.zeros(inner.size, dtype=bool)
    for _ in range(iterations):
        g = relax_guarded(xv, sub, inner, w, virtual)
        x1, back = _families_kept_valid(xv[:n], g.nodes[:n], sub, virtual, faces, inner)
        reduced |= g.reduced | back
        xv = _with_middles(x1, faces) if back.any() else g.nodes
    return xv[:n], reduced


def place(plan: Plan, x: np.ndarray, curves: dict, w: float, iterations: int):
    """Snap the new boundary nodes and smooth the new interior ones (both guarded on the corner triangles).

    Returns the coordinates after snapping, after smoothing, the nodes whose snap and whose smoothing were
    reduced (counts).
    """
    off_curve = 0
    layers = plan.layers
    if curves or layers is not None:
        x, _, off_curve = snap(x, plan.corners, plan.base.boundaries, plan.face_mid, curves, plan.touched,
                               plan.touched_corners, plan.new_family_records(), layers)
    snapped = x
    smoothed = 0
    inner = plan.inner
    if layers is not None:  # the layers' new nodes keep their structure: not smoothed
        inner = inner[~np.isin(inner, layers.still)]
    if w > 0 and iterations and inner.size:
        x, reduced = _smooth_new(x, plan.corners_of_touched(), inner, w, iterations, *plan.new_family_records())
        smoothed = int(reduced.sum())
    return snapped, x, off_curve, smoothed


def report(what: str, off_curve: int, smoothed: int) -> None:
    """Log a warning for the new boundary nodes left short of their curve and the reduced smoothing moves."""
    if off_curve:
        log.warning("%s: %d new boundary node(s) were left short of their curve: snapping them fully would "
                    "invert an element", what, off_curve)
    if smoothed:
        log.warning("%s: the smoothing move of %d node(s) was reduced to keep every element valid", what, smoothed)
