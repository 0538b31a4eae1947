"""Uniform and local (red-green) refinement of order-1 triangular meshes, with snapping and smoothing.

Every split edge gets one new node at its midpoint, found by topology (:func:`~airfoilmesh.topology.mesh_edges`):
the new node of edge ``e`` is ``N + rank of e among the split edges`` (``N + e`` for uniform refinement), so
no coordinates are ever compared. A triangle (n1, n2, n3) with all three edges split ("red") becomes

    (n1, m12, m31), (n2, m23, m12), (n3, m31, m23), (m12, m23, m31);

local refinement closes the refined region with "green" triangles: an element with one split edge becomes two
triangles (its opposite corner joined to the midpoint), with two split edges three (see
:func:`refine_marked` for the diagonal), with three it is refined red. Boundary faces are split in two
(same direction, same group, same order), periodic pairs are extended to the new midpoints, new nodes on a
curved boundary group are projected onto its curve, and (local refinement) the new interior nodes are
relaxed towards the mean of their neighbours (the seed's eq. 4). Snapping and smoothing go through
:func:`~airfoilmesh.refine.smooth.guarded_move`, so no element is ever inverted.

Green closures are remembered (:class:`RefineResult`): refining a green element again would make ever
thinner triangles, so the green family is first replaced by its parent, which is then refined red (the
standard red-green rule). The mesh itself stays a plain :class:`~airfoilmesh.Mesh`.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InputError, MeshError
from ..geometry.curve import BoundaryCurve
from ..mesh import Mesh
from ..quality import triangle_angles
from .smooth import check_omega, guarded_move, neighbour_mean
from ..topology import EdgeTopology, _blocks, match_faces, mesh_edges

__all__ = ["refine_uniform", "refine_uniform_result", "refine_local", "refine_marked", "RefineResult",
           "elements_in_circles", "check_curves"]

log = logging.getLogger(__name__)

# Children of a red triangle, as columns of [c0, c1, c2, m0, m1, m2] (m_i: midpoint of face i, opposite c_i).
_RED = np.array([0, 5, 4, 1, 3, 5, 2, 4, 3, 5, 3, 4])
_NO_RECORD = (np.zeros(0, dtype=np.int64), np.zeros((0, 3), dtype=np.int64), np.zeros((0, 3), dtype=np.int64))


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False)
class RefineResult:
    """A refined mesh and what the refinement did.

    Attributes
    ----------
    mesh : Mesh
        The refined mesh.
    green : (M,) int64
        For each element of ``mesh``, the 0-based green family it belongs to, or -1 (a red or unrefined
        element).
    green_parents : (F, 3) int64
        For each green family, the 0-based corner nodes (counter-clockwise) of the triangle its members
        replace.
    green_midpoints : (F, 3) int64
        For each green family, the 0-based midpoint node on local face i of its parent (face i opposite
        corner i), or -1 where that face is not split.
    new_nodes : (K,) int64
        0-based indices of the nodes made by this refinement (they follow the old ones).
    marked : int
        Elements flagged by the caller (before the closure).
    split_edges : int
        Edges of the input mesh that were split.
    guarded_nodes : int
        Nodes whose move (snapping or smoothing) was reduced to keep every element valid.
    off_curve_nodes : int
        New boundary nodes that could not be put on their curve without inverting an element (a subset of
        ``guarded_nodes``).

    Notes
    -----
    Pass a ``RefineResult`` (instead of its ``mesh``) to the next :func:`refine_marked`/:func:`refine_local`
    so that it knows the green families; with a bare :class:`~airfoilmesh.Mesh` every element counts as red.
    """

    mesh: Mesh
    green: np.ndarray
    green_parents: np.ndarray
    green_midpoints: np.ndarray
    new_nodes: np.ndarray
    marked: int = 0
    split_edges: int = 0
    guarded_nodes: int = 0
    off_curve_nodes: int = 0

    @property
    def n_green(self) -> int:
        """Number of green elements in ``mesh``."""
        return int(np.count_nonzero(self.green >= 0))


# --------------------------------------------------------------------------------------------- inputs
def _unpack(mesh: Any) -> tuple[Mesh, tuple[np.ndarray, np.ndarray, np.ndarray] | None]:
    if isinstance(mesh, RefineResult):
        record = (mesh.green, mesh.green_parents, mesh.green_midpoints)
        mesh = mesh.mesh
    elif isinstance(mesh, Mesh):
        record = None
    else:
        raise InputError(f"expected a Mesh or a RefineResult, got {type(mesh).__name__}")
    if mesh.order != 1:
        raise MeshError(f"refinement works on order-1 (straight) meshes; this mesh has element orders "
                        f"{mesh.orders}")
    return mesh, record


def check_curves(mesh: Mesh, curves: Mapping[str, Any] | None) -> dict[str, Any]:
    """The curves of a mesh's boundary groups, checked: group name -> curve.

    Raises
    ------
    InputError
        If a curve names a group the mesh does not have, or is not a curve (no ``project``).
    """
    if not curves:
        return {}
    unknown = [name for name in curves if name not in mesh.boundaries]
    if unknown:
        raise InputError(f"geometry given for {', '.join(map(repr, unknown))}, which the mesh has no boundary "
                         f"group of (its groups: {', '.join(mesh.boundaries)})")
    for name, curve in curves.items():
        if not callable(getattr(curve, "project", None)):
            raise InputError(f"the geometry of group {name!r} is a {type(curve).__name__}, not a curve")
    return dict(curves)


def _check_record(mesh: Mesh, record) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if record is None:
        return (np.full(mesh.n_elements, -1, dtype=np.int64),) + _NO_RECORD[1:]
    green, parents, mids = (np.asarray(a, dtype=np.int64) for a in record)
    f = parents.shape[0] if parents.ndim == 2 else -1
    if (green.shape != (mesh.n_elements,) or parents.shape != (f, 3) or mids.shape != (f, 3)
            or (green.size and (green.min() < -1 or green.max() >= f))):
        raise MeshError("the green-closure record does not belong to this mesh (shapes or family indices)")
    return green, parents, mids


def _marks(mesh: Mesh, marked: Any) -> np.ndarray:
    m = mesh.n_elements
    arr = np.asarray(marked)
    if arr.dtype == bool:
        if arr.shape != (m,):
            raise InputError(f"a boolean mark mask must have one entry per element ({m}), got shape {arr.shape}")
        return arr.copy()
    arr = arr.ravel()
    if arr.size and not np.issubdtype(arr.dtype, np.integer):
        raise InputError(f"marked elements must be a boolean mask or 0-based element indices, got dtype {arr.dtype}")
    arr = arr.astype(np.int64)
    if arr.size and (arr.min() < 0 or arr.max() >= m):
        bad = int(arr[(arr < 0) | (arr >= m)][0])
        raise InputError(f"marked element {bad} is outside 0..{m - 1} (0-based)")
    out = np.zeros(m, dtype=bool)
    out[arr] = True
    return out


def elements_in_circles(mesh: Mesh, regions: Iterable[Any]) -> tuple[np.ndarray, list[int]]:
    """Elements whose centroid lies within distance r of (x, y), for each circle (x, y, r).

    Parameters
    ----------
    mesh : Mesh
    regions : iterable of (x, y, r)

    Returns
    -------
    marked : (M,) bool
        Union over the circles.
    counts : list of int
        Elements flagged by each circle.
    """
    centroid = mesh.nodes[mesh.corners].mean(axis=1)
    marked = np.zeros(mesh.n_elements, dtype=bool)
    counts = []
    for spot in regions:
        try:
            x, y, r = (float(v) for v in spot)
        except (TypeError, ValueError):
            raise InputError(f"refinement spot {spot!r}: expected three numbers (x, y, r)") from None
        if not (np.isfinite([x, y, r]).all() and r > 0):
            raise InputError(f"refinement spot ({x:g}, {y:g}, r={r:g}): expected finite x, y and a radius > 0")
        inside = np.hypot(centroid[:, 0] - x, centroid[:, 1] - y) < r
        counts.append(int(inside.sum()))
        marked |= inside
    return marked, counts


# ---------------------------------------------------------------------------------------- splitting
def _dest(starts: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """Output rows: row block i of ``counts[i]`` rows starting at ``starts[i]``, concatenated."""
    local = np.cumsum(counts) - counts
    return np.repeat(starts - local, counts) + np.arange(int(counts.sum()), dtype=np.int64)


def _split_rows(corners: np.ndarray, mids: np.ndarray, x: np.ndarray):
    """Split triangles by their split faces.

    Parameters
    ----------
    corners : (K, 3) int64, counter-clockwise
    mids : (K, 3) int64, midpoint node of face i or -1 (face i not split)
    x : (N', 2) coordinates of all nodes, the midpoints included

    Returns
    -------
    counts : (K,) children of each row (1 = kept)
    children : (sum counts, 3) the children, in row order
    green : (K,) bool, rows closed green (1 or 2 split faces)
    """
    split = mids >= 0
    k = split[:, 0].astype(np.int8) + split[:, 1] + split[:, 2]  # (not .sum(axis=1): slow on a short axis)
    counts = np.array([1, 2, 3, 4], dtype=np.int64)[k]
    off = np.cumsum(counts) - counts
    out = np.repeat(corners, counts, axis=0)  # right for the rows kept whole; the others are overwritten

    i = np.flatnonzero(k == 3)
    if i.size:
        blk = np.concatenate([corners[i], mids[i]], axis=1)[:, _RED].reshape(-1, 3)
        out[_dest(off[i], np.full(i.size, 4))] = blk

    i = np.flatnonzero(k == 1)
    if i.size:
        r = np.argmax(split[i], axis=1)  # the split face
        rot = (r[:, None] + np.arange(3)) % 3
        c = np.take_along_axis(corners[i], rot, axis=1)
        m = mids[i, r]
        blk = np.stack([c[:, 0], c[:, 1], m, c[:, 0], m, c[:, 2]], axis=1).reshape(-1, 3)
        out[_dest(off[i], np.full(i.size, 2))] = blk

    i = np.flatnonzero(k == 2)
    if i.size:
        r = np.argmin(split[i], axis=1)  # the face that is not split
        rot = (r[:, None] + np.arange(3)) % 3
        c = np.take_along_axis(corners[i], rot, axis=1)
        mm = np.take_along_axis(mids[i], rot, axis=1)
        c0, c1, c2, m1, m2 = c[:, 0], c[:, 1], c[:, 2], mm[:, 1], mm[:, 2]
        # The corner triangle (c0, m2, m1) is fixed; the trapezoid (m2, c1, c2, m1) takes either diagonal.
        a1 = np.stack([m2, c1, c2], axis=1)
        a2 = np.stack([m2, c2, m1], axis=1)
        b1 = np.stack([m2, c1, m1], axis=1)
        b2 = np.stack([c1, c2, m1], axis=1)
        qa = np.minimum(triangle_angles(x, a1).min(axis=1), triangle_angles(x, a2).min(axis=1))
        qb = np.minimum(triangle_angles(x, b1).min(axis=1), triangle_angles(x, b2).min(axis=1))
        # Ties (a symmetric trapezoid): the diagonal from the midpoint of the longer split edge.
        la = np.hypot(*(x[c1] - x[c0]).T)  # the edge of m2
        lb = np.hypot(*(x[c2] - x[c0]).T)  # the edge of m1
        use_a = (qa > qb + 1e-12) | ((np.abs(qa - qb) <= 1e-12) & (la >= lb))
        first = np.where(use_a[:, None], a1, b1)
        second = np.where(use_a[:, None], a2, b2)
        blk = np.stack([np.stack([c0, m2, m1], axis=1), first, second], axis=1).reshape(-1, 3)
        out[_dest(off[i], np.full(i.size, 3))] = blk

    return counts, out, (k == 1) | (k == 2)


def _closure(topo: EdgeTopology, marked: np.ndarray, green: np.ndarray, parents: np.ndarray,
             pmids: np.ndarray, n_nodes: int):
    """The edges to split, the red elements and the green families to dissolve.

    Red elements have all their edges split; an element all of whose edges are split is red; a green
    element that is marked or has a split edge dissolves its family, whose parent is refined red (its edges
    that are edges of the mesh are split; the others are already split at ``pmids``). Iterated over the
    front of newly split edges until nothing changes.

    Returns
    -------
    split : (E,) bool
    red : (M,) bool
    dissolved : (F,) bool
    parent_edges : (F, 3) int64, edge of parent face i, -1 where that face is already split
    """
    ee = topo.elem_edges
    member = green >= 0
    f = parents.shape[0]
    faces = np.stack([parents[:, [1, 2]], parents[:, [2, 0]], parents[:, [0, 1]]], axis=1)
    parent_edges = match_faces(topo, faces.reshape(-1, 2), n_nodes).reshape(f, 3)
    if f and not np.array_equal(parent_edges >= 0, pmids < 0):
        raise MeshError("the green-closure record does not match the mesh (a parent face is neither an edge "
                        "nor split)")
    split = np.zeros(topo.n_edges, dtype=bool)
    red = marked & ~member
    dissolved = np.zeros(f, dtype=bool)
    new_dis = np.unique(green[marked & member])
    dissolved[new_dis] = True
    new_red = np.flatnonzero(red)
    seen = np.zeros(ee.shape[0], dtype=bool)
    while new_dis.size or new_red.size:
        pe = parent_edges[new_dis].ravel()
        e = np.concatenate([ee[new_red].ravel(), pe[pe >= 0]])
        e = e[~split[e]]
        if e.size == 0:
            break
        split[e] = True
        # The elements on the newly split edges (a mask, not np.unique: cheaper for large fronts).
        around = topo.elems_of(e).ravel()
        seen[around[around >= 0]] = True
        cand = np.flatnonzero(seen)
        seen[cand] = False
        ec = ee[cand]
        n_split = split[ec[:, 0]].astype(np.int8) + split[ec[:, 1]] + split[ec[:, 2]]
        mem = member[cand]
        new_dis = np.unique(green[cand[mem & (n_split > 0)]])
        new_dis = new_dis[~dissolved[new_dis]]
        dissolved[new_dis] = True
        new_red = cand[~mem & (n_split == 3) & ~red[cand]]
        red[new_red] = True
    return split, red, dissolved, parent_edges


def _virtual_red_children(x: np.ndarray, parents: np.ndarray, pmids: np.ndarray):
    """The red children of green parents, with the straight midpoints of their unsplit faces appended as
    extra nodes.

    Returns the coordinates (N + V, 2) and the children (4 F, 3), counter-clockwise.
    """
    missing = pmids < 0
    faces = np.stack([parents[:, [1, 2]], parents[:, [2, 0]], parents[:, [0, 1]]], axis=1)[missing]
    mids = np.array(pmids, copy=True)
    mids[missing] = x.shape[0] + np.arange(faces.shape[0])
    xv = np.concatenate([x, 0.5 * (x[faces[:, 0]] + x[faces[:, 1]])])
    return xv, np.concatenate([parents, mids], axis=1)[:, _RED].reshape(-1, 3)


def _split_faces(faces: np.ndarray, mid: np.ndarray) -> np.ndarray:
    """Boundary faces (K, 2), each with a midpoint node (or -1), as the faces after splitting, in order."""
    s = mid >= 0
    n = 1 + s.astype(np.int64)
    out = np.repeat(faces, n, axis=0)
    start = np.cumsum(n) - n
    first = start[s]
    out[first, 1] = mid[s]
    out[first + 1, 0] = mid[s]
    return out


def _periodic(mesh: Mesh, topo: EdgeTopology, mid_of_edge: np.ndarray) -> list[tuple[str, np.ndarray]]:
    """Periodic groups with the pairs of the new midpoints appended."""
    n = mesh.n_nodes
    split_ids = np.flatnonzero(mid_of_edge >= 0)
    ends = topo.nodes_of(split_ids)
    out = []
    for kind, pairs in mesh.periodic:
        new = []
        if pairs.size and split_ids.size:
            # A node may be the image of several nodes (a corner): try each of its images in turn.
            order = np.argsort(pairs[:, 0], kind="stable")
            sp = pairs[order]
            rank = np.arange(len(sp)) - np.searchsorted(sp[:, 0], sp[:, 0])
            for ru in range(int(rank.max()) + 1):
                img_u = np.full(n, -1, dtype=np.int64)
                img_u[sp[rank == ru, 0]] = sp[rank == ru, 1]
                for rv in range(int(rank.max()) + 1):
                    img_v = np.full(n, -1, dtype=np.int64)
                    img_v[sp[rank == rv, 0]] = sp[rank == rv, 1]
                    bu, bv = img_u[ends[:, 0]], img_v[ends[:, 1]]
                    ok = (bu >= 0) & (bv >= 0) & (bu != bv)
                    e2 = match_faces(topo, np.stack([bu[ok], bv[ok]], axis=1), n)
                    hit = e2 >= 0
                    hit[hit] = mid_of_edge[e2[hit]] >= 0
                    a = mid_of_edge[split_ids[ok][hit]]
                    b = mid_of_edge[e2[hit]]
                    new.append(np.stack([a, b], axis=1))
        extra = np.unique(np.concatenate(new), axis=0) if new else np.zeros((0, 2), dtype=np.int64)
        out.append((kind, np.concatenate([pairs, extra])))
    return out


def _rough_parameters(curve: Any, xy: np.ndarray) -> np.ndarray:
    """Parameter of the nearest of 4096 samples of the curve, for each point: a warm start."""
    from scipy.spatial import cKDTree

    t = np.linspace(0.0, curve.length, 4096, endpoint=False)
    _, i = cKDTree(curve.evaluate(t)).query(xy)
    return t[i]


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
    _, t_end, dist = curve.project(x[ends], t_guess=_rough_parameters(curve, x[ends]))
    off = np.flatnonzero(dist > 1e-9 * length)  # not on the curve (a foreign mesh): the global answer
    if off.size:
        t_end[off] = curve.project(x[ends[off]])[1]
    ta, tb = t_end[inv[: a.size]], t_end[inv[a.size:]]
    d = tb - ta
    d = np.where(d > 0.5 * length, d - length, np.where(d < -0.5 * length, d + length, d))
    guess = np.mod(ta + 0.5 * d, length)
    return curve.project(x[m], t_guess=guess)[0]


def _snap(x: np.ndarray, corners: np.ndarray, boundaries: Mapping[str, np.ndarray], face_mid: dict,
          curves: Mapping[str, Any], elements: np.ndarray | None):
    """Project the new boundary nodes of curved groups onto their curves (guarded).

    Returns the new coordinates, the snapped nodes and the number whose snap was reduced.
    """
    moving, targets = [], []
    for name, curve in curves.items():
        mid = face_mid.get(name)
        if mid is None:
            continue
        s = mid >= 0
        if not s.any():
            continue
        faces = boundaries[name][s]
        targets.append(_snap_targets(curve, x, faces[:, 0], faces[:, 1], mid[s]))
        moving.append(mid[s])
    if not moving:
        return x, np.zeros(0, dtype=np.int64), 0
    moving = np.concatenate(moving)
    targets = np.concatenate(targets)
    moving, first = np.unique(moving, return_index=True)  # a face listed twice has one midpoint
    g = guarded_move(x, corners, moving, targets[first], elements=elements)
    return g.nodes, moving, g.n_reduced


def _report(what: str, off_curve: int, smoothed: int) -> None:
    if off_curve:
        log.warning("%s: %d new boundary node(s) were left short of their curve: snapping them fully would "
                    "invert an element", what, off_curve)
    if smoothed:
        log.warning("%s: the smoothing move of %d node(s) was reduced to keep every element valid", what, smoothed)


# ------------------------------------------------------------------------------------------ uniform
def refine_uniform_result(mesh: Mesh | RefineResult, curves: Mapping[str, Any] | None = None) -> RefineResult:
    """One level of uniform (red) refinement; see :func:`refine_uniform`. Returns a :class:`RefineResult`."""
    mesh, _ = _unpack(mesh)
    curves = check_curves(mesh, curves)
    n, m = mesh.n_nodes, mesh.n_elements
    topo = mesh_edges(mesh)
    corners = mesh.corners
    new_x = np.empty((n + topo.n_edges, 2))
    new_x[:n] = mesh.nodes
    for i, j in _blocks(topo.n_edges, 4):  # midpoints; block by block, no edge-sized temporaries
        a, b = np.divmod(topo.keys[i:j], max(n, 1))  # the edge's nodes
        np.add(np.take(mesh.nodes, a, axis=0), np.take(mesh.nodes, b, axis=0), out=new_x[n + i : n + j])
    new_x[n:] *= 0.5
    elements = np.empty((4 * m, 3), dtype=np.int64)
    ee = topo.elem_edges
    for i, j in _blocks(m):
        six = np.concatenate([corners[i:j], ee[i:j] + n], axis=1)  # corners, then the midpoints of faces 0-2
        elements[4 * i : 4 * j] = np.take(six, _RED, axis=1).reshape(-1, 3)

    boundaries, face_mid = {}, {}
    for name, faces in mesh.boundaries.items():
        ids = match_faces(topo, faces, n)
        mid = np.where(ids >= 0, n + ids, -1)
        boundaries[name] = _split_faces(faces, mid)
        face_mid[name] = mid
    mid_of_edge = n + np.arange(topo.n_edges, dtype=np.int64)
    periodic = _periodic(mesh, topo, mid_of_edge) if mesh.periodic else []

    off_curve = 0
    if curves:
        snap_elems = []
        for name in curves:
            ids = match_faces(topo, mesh.boundaries[name], n)
            owner = topo.elems_of(ids[ids >= 0]).ravel()  # one element on a true boundary face
            owner = owner[owner >= 0]
            snap_elems.append((4 * owner[:, None] + np.arange(4)).ravel())
        new_x, _, off_curve = _snap(new_x, elements, mesh.boundaries, face_mid, curves,
                                    np.concatenate(snap_elems))
    _report("uniform refinement", off_curve, 0)
    out = Mesh(_frozen(new_x), _frozen(elements), boundaries, periodic)
    return RefineResult(out, np.full(4 * m, -1, dtype=np.int64), *_NO_RECORD[1:],
                        new_nodes=np.arange(n, n + topo.n_edges, dtype=np.int64), marked=m,
                        split_edges=topo.n_edges, guarded_nodes=off_curve, off_curve_nodes=off_curve)


def refine_uniform(mesh: Mesh | RefineResult, curves: Mapping[str, Any] | None = None, *,
                   levels: int = 1) -> Mesh:
    """Uniform refinement: every triangle becomes four (the seed's section 2.4).

    Parameters
    ----------
    mesh : Mesh or RefineResult
        An order-1 mesh with N nodes, M elements and E edges.
    curves : mapping of str to curve, optional
        Boundary group name -> curve (``BoundaryCurve``/``CircleCurve``): the new nodes of that group are
        projected onto it. Groups without a curve (the far field) are straight: their midpoints stay.
        None: every group is straight.
    levels : int
        Number of refinements.

    Returns
    -------
    Mesh
        ``4 M`` elements per level: element ``4 e + k`` (0-based) is child k of element e, in the order
        (n1, m12, m31), (n2, m23, m12), (n3, m31, m23), (m12, m23, m31). Node ``N + i`` is the midpoint of
        edge i of :func:`~airfoilmesh.topology.mesh_edges`. Boundary faces are split in two in place (same
        direction and group), periodic pairs are extended to the midpoints.
    """
    if isinstance(levels, bool) or not isinstance(levels, (int, np.integer)) or levels < 0:
        raise InputError(f"levels = {levels!r}; expected a whole number >= 0")
    out, _ = _unpack(mesh)
    for _ in range(int(levels)):
        out = refine_uniform_result(out, curves).mesh
    return out


# -------------------------------------------------------------------------------------------- local
def refine_marked(mesh: Mesh | RefineResult, marked: Any, omega: float = 0.1,
                  curves: Mapping[str, Any] | None = None) -> RefineResult:
    """Local red-green refinement of marked elements, with snapping and smoothing (the seed's section 2.3).

    Parameters
    ----------
    mesh : Mesh or RefineResult
        An order-1 mesh; pass the previous :class:`RefineResult` when refining again, so that its green
        closures are known.
    marked : (M,) bool array_like, or (K,) int array_like
        The elements to refine: a mask, or 0-based element indices.
    omega : float
        Relaxation factor of the smoothing of the new interior nodes (eq. 4), in [0, 1]; 0 moves nothing.
    curves : mapping of str to curve, optional
        Boundary group name -> curve; new nodes on those groups are projected onto their curve.

    Returns
    -------
    RefineResult

    Notes
    -----
    * Every edge of a marked element is split. The closure then follows the seed's step 8: an element
      with one split edge becomes two triangles (the opposite corner joined to the midpoint), with two
      split edges three: the corner triangle at the vertex shared by the split edges, and the remaining
      trapezoid cut by the diagonal that gives the larger minimum angle of its two triangles (on a tie,
      the diagonal from the midpoint of the longer split edge); with three split edges it is refined red.
      The result is conforming: no hanging nodes.
    * Red-green rule: a green element (a member of a closure family recorded in ``mesh``, a
      :class:`RefineResult`) is never split again. When it is marked, or when one of its edges must be
      split, its family is removed and the parent triangle is refined red instead, reusing the midpoints
      already on its faces; that can in turn split the parent's other faces. A marked green element is thus
      replaced by red children of its parent, a quarter of the parent's area (the green element had half
      or less). So every element stays at most one green closure away from a red descendant of the input
      mesh, and repeated refinement at one spot keeps the minimum angle bounded.
    * The new nodes on edges inside the domain are smoothed once: ``(1 - omega) x + omega mean(neighbours)``
      after the boundary nodes are snapped; both moves are guarded (:func:`~airfoilmesh.refine.smooth.guarded_move`).
      The smoothing guard also checks the red refinement of every new green parent (with the straight
      midpoints of its other faces), so that removing the family later can never make an inverted element
      from a smoothed midpoint.
    * Element order: an element that is not split keeps its index; the first child of a split element
      takes its index and its other children are appended after the M old elements (in the order of
      their parents); the children of a removed green family take its members' indices first.
    """
    w = check_omega(omega)
    mesh, record = _unpack(mesh)
    curves = check_curves(mesh, curves)
    marks = _marks(mesh, marked)
    green, parents, pmids = _check_record(mesh, record)
    n, m = mesh.n_nodes, mesh.n_elements
    topo = mesh_edges(mesh)
    corners = mesh.corners
    ee = topo.elem_edges
    x = mesh.nodes

    split, _, dissolved, parent_edges = _closure(topo, marks, green, parents, pmids, n)
    split_ids = np.flatnonzero(split)
    ns = split_ids.size
    mid_of_edge = np.full(topo.n_edges, -1, dtype=np.int64)
    mid_of_edge[split_ids] = n + np.arange(ns, dtype=np.int64)
    ends = topo.nodes_of(split_ids)
    new_x = np.concatenate([x, 0.5 * (x[ends[:, 0]] + x[ends[:, 1]])])

    member = green >= 0
    gone = np.zeros(m, dtype=bool)
    gone[member] = dissolved[green[member]]
    sp = split[ee]
    rows = np.flatnonzero((sp[:, 0] | sp[:, 1] | sp[:, 2]) & ~gone)
    row_corners, row_mids = corners[rows], mid_of_edge[ee[rows]]
    counts_w, kids_w, green_w = _split_rows(row_corners, row_mids, new_x)

    # Removed green families: their parents refined red, then closed where a half of a face is split.
    fam = np.flatnonzero(dissolved)
    p = parents[fam]
    pm = np.where(pmids[fam] >= 0, pmids[fam], mid_of_edge[np.maximum(parent_edges[fam], 0)])
    red_rows = np.concatenate([p, pm], axis=1)[:, _RED].reshape(-1, 3)
    rf = np.stack([red_rows[:, [1, 2]], red_rows[:, [2, 0]], red_rows[:, [0, 1]]], axis=1).reshape(-1, 2)
    old = (rf < n).all(axis=1)
    rmid = np.full(rf.shape[0], -1, dtype=np.int64)
    eid = match_faces(topo, rf[old], n)
    rmid[np.flatnonzero(old)[eid >= 0]] = mid_of_edge[eid[eid >= 0]]
    rmid = rmid.reshape(-1, 3)
    counts_r, kids_r, green_r = _split_rows(red_rows, rmid, new_x)
    fam_counts = counts_r.reshape(-1, 4).sum(axis=1)

    # Placement: an element that is not split keeps its index. The first child of a split element takes
    # its index, the others are appended; a removed family's children fill its members' indices first.
    j = np.arange(kids_w.shape[0]) - np.repeat(np.cumsum(counts_w) - counts_w, counts_w)
    first_w = j == 0
    dest_w = np.empty(kids_w.shape[0], dtype=np.int64)
    dest_w[first_w] = rows
    extra_w = np.count_nonzero(~first_w)
    dest_w[~first_w] = m + np.arange(extra_w)
    gone_idx = np.flatnonzero(gone)
    slots = gone_idx[np.argsort(green[gone_idx], kind="stable")]  # members grouped by family, in `fam` order
    n_slots = np.bincount(green[gone_idx], minlength=parents.shape[0])[fam]
    j = np.arange(kids_r.shape[0]) - np.repeat(np.cumsum(fam_counts) - fam_counts, fam_counts)
    in_slot = j < np.repeat(n_slots, fam_counts)
    dest_r = np.empty(kids_r.shape[0], dtype=np.int64)
    dest_r[in_slot] = slots[(np.repeat(np.cumsum(n_slots) - n_slots, fam_counts) + j)[in_slot]]
    extra_r = np.count_nonzero(~in_slot)
    dest_r[~in_slot] = m + extra_w + np.arange(extra_r)
    total = m + extra_w + extra_r
    elements = np.empty((total, 3), dtype=np.int64)
    elements[:m] = corners
    elements[dest_w] = kids_w
    elements[dest_r] = kids_r
    touched = np.concatenate([dest_w, dest_r])  # every element with a new node is one of these

    # The green record of the output: kept families, then the new ones.
    kept = np.flatnonzero(~dissolved)
    renum = np.full(parents.shape[0] + 1, -1, dtype=np.int64)  # the last entry maps "no family" to -1
    renum[kept] = np.arange(kept.size)
    out_green = np.empty(total, dtype=np.int64)
    out_green[:m] = renum[green]
    gw = np.flatnonzero(green_w)
    fam_w = np.full(rows.size, -1, dtype=np.int64)
    fam_w[gw] = kept.size + np.arange(gw.size)
    gr = np.flatnonzero(green_r)
    fam_r = np.full(red_rows.shape[0], -1, dtype=np.int64)
    fam_r[gr] = kept.size + gw.size + np.arange(gr.size)
    out_green[dest_w] = np.repeat(fam_w, counts_w)
    out_green[dest_r] = np.repeat(fam_r, counts_r)
    out_parents = np.concatenate([parents[kept], row_corners[gw], red_rows[gr]])
    out_pmids = np.concatenate([pmids[kept], row_mids[gw], rmid[gr]])

    boundaries, face_mid = {}, {}
    for name, faces in mesh.boundaries.items():
        ids = match_faces(topo, faces, n)
        mid = np.where(ids >= 0, mid_of_edge[np.maximum(ids, 0)], -1)
        boundaries[name] = _split_faces(faces, mid)
        face_mid[name] = mid
    periodic = _periodic(mesh, topo, mid_of_edge) if mesh.periodic else []

    off_curve = 0
    if curves:
        new_x, _, off_curve = _snap(new_x, elements, mesh.boundaries, face_mid, curves, touched)
    smoothed = 0
    inner = n + np.flatnonzero(topo.second[split_ids] >= 0)
    if w > 0 and inner.size:
        sub = elements[touched]
        target = (1 - w) * new_x[inner] + w * neighbour_mean(new_x, sub, inner)
        # The guard also keeps valid the red refinement each new green parent would get later, when its
        # family is removed: that refinement reuses the midpoints smoothed here.
        xv, virtual = _virtual_red_children(new_x, out_parents[kept.size:], out_pmids[kept.size:])
        g = guarded_move(xv, np.concatenate([elements, virtual]), inner, target,
                         elements=np.concatenate([touched, total + np.arange(len(virtual))]))
        new_x, smoothed = g.nodes[:new_x.shape[0]], g.n_reduced
    _report("local refinement", off_curve, smoothed)

    out = Mesh(_frozen(new_x), _frozen(elements), boundaries, periodic)
    return RefineResult(out, _frozen(out_green), _frozen(out_parents), _frozen(out_pmids),
                        new_nodes=np.arange(n, n + ns, dtype=np.int64), marked=int(marks.sum()),
                        split_edges=ns, guarded_nodes=off_curve + smoothed, off_curve_nodes=off_curve)


def refine_local(mesh: Mesh | RefineResult, regions: Iterable[Any], omega: float = 0.1,
                 curves: Mapping[str, Any] | None = None) -> RefineResult:
    """Refine the elements whose centroid lies inside circles (the seed's local refinement).

    Parameters
    ----------
    mesh : Mesh or RefineResult
    regions : iterable of (x, y, r)
        Circles: an element is flagged when the distance from its centroid to (x, y) is less than r.
    omega : float
        Smoothing relaxation factor (the seed uses 0.1).
    curves : mapping of str to curve, optional

    Returns
    -------
    RefineResult
        See :func:`refine_marked`.

    Raises
    ------
    InputError
        If a circle flags no element (it names the circle).
    """
    base, _ = _unpack(mesh)
    regions = list(regions)
    marked, counts = elements_in_circles(base, regions)
    empty = [tuple(float(v) for v in spot) for spot, c in zip(regions, counts) if c == 0]
    if empty:
        x, y, r = empty[0]
        raise InputError(f"refinement spot ({x:g}, {y:g}, r={r:g}) contains no element centroid; "
                         "move it or make it larger")
    return refine_marked(mesh, marked, omega=omega, curves=curves)
