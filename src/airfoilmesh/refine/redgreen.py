"""Uniform, local (red-green) and edge refinement of triangular meshes of any order, with snapping and smoothing
of the new nodes. How the closure works and why: ``docs/design/refinement.md``."""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from ..curvebase import check_curves, straight_base
from ..deprecation import deprecated, positional_options, warn_deprecated
from ..errors import InputError, MeshError
from ..mesh import Mesh, MeshResult, frozen
from ..topology import EdgeTopology, element_areas, match_faces, mesh_edges
from ._closure import closure, families, periodic_partners
from ._patterns import RED_CODES, REF6, REF_TABLE
from ._plan import NO_RECORD, Plan, make_plan, split_boundaries, uniform_parts, uniform_plan
from ._snap import place, report, snap, snap_uniform
from .curved import finish_curved
from .layers import layer_refinement, red_children, thin_edges
from .smooth import check_iterations, check_omega

__all__ = ["refine_uniform", "refine_uniform_result", "refine_local", "refine_marked", "refine_edges",
           "RefineResult", "elements_in_circles", "check_curves"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class RefineResult(MeshResult):
    """A refined mesh and what the refinement did; pass it as ``history=`` to the next local refinement of its
    mesh, so that it knows the green families. ``parent`` and ``parent_ref`` give every element's provenance.

    Attributes
    ----------
    mesh : Mesh
    green : (M,) int64
        The 0-based green family of each element of ``mesh``, or -1 (a red or unrefined element).
    green_parents, green_midpoints : (F, 3) int64
        Per green family: the 0-based corners (counter-clockwise) of the triangle its members replace, and the
        midpoint node on its local face i (opposite corner i), or -1 where that face is not split.
    new_nodes : (K,) int64
        0-based corner nodes made by this refinement (they follow the old corner nodes).
    marked, split_edges : int
        Elements flagged by the caller (for :func:`refine_edges`, edges given); input edges split (and inner
        edges of removed families' parents).
    guarded_nodes, off_curve_nodes : int
        Nodes whose move (snapping or smoothing) was reduced to keep every element valid; of them, the new
        boundary nodes left short of their curve.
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
    lineage: Callable[[], tuple[np.ndarray, np.ndarray, np.ndarray]] | None = field(default=None, repr=False)
    """Makes (parent, reference table, reference code) on first use (``parent_ref = table[code]``)."""

    @property
    def n_green(self) -> int:
        """Number of green elements in ``mesh``."""
        return int(np.count_nonzero(self.green >= 0))

    @cached_property
    def provenance(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(parent, table, code)``: ``parent`` and ``parent_ref = table[code]`` without making the (M, 3, 2)
        array; ``table`` (T, 3, 2) holds the reference triangles, ``code`` (M,) int64 the row of each element."""
        if self.lineage is None:
            m = self.mesh.n_elements
            return (frozen(np.arange(m, dtype=np.int64)), frozen(REF6[None, :3]),
                    frozen(np.zeros(m, dtype=np.int64)))
        parent, table, code = self.lineage()
        return (frozen(np.asarray(parent, dtype=np.int64)), frozen(np.asarray(table, dtype=np.float64)),
                frozen(np.asarray(code, dtype=np.int64)))

    @cached_property
    def _parent_ref(self) -> np.ndarray:
        _, table, code = self.provenance
        if self.lineage is None:
            return frozen(np.broadcast_to(REF6[:3], (code.size, 3, 2)))
        return frozen(np.take(table, code, axis=0))

    @property
    def parent(self) -> np.ndarray:
        """(M,) int64: for each element of ``mesh``, the 0-based element of the input mesh it comes from (an
        unrefined element is its own parent)."""
        return self.provenance[0]

    @property
    def parent_ref(self) -> np.ndarray:
        """(M, 3, 2) float64: the reference coordinates (xi, eta) of each element's corners in its parent's
        reference triangle (corners (0, 0), (1, 0), (0, 1)): the affine map of the child into the parent,
        ``x = x0 + xi (x1 - x0) + eta (x2 - x0)``, as the child was made (before snapping and smoothing).

        A child of a removed green family takes as parent the input element holding its centroid; its
        coordinates may lie outside [0, 1] (``docs/design/refinement.md``, "Provenance")."""
        return self._parent_ref


# --------------------------------------------------------------------------------------------- inputs
def _unpack(mesh: Any, history: Any = None) -> tuple[Mesh, tuple[np.ndarray, np.ndarray, np.ndarray] | None]:
    """The mesh and the green record of ``history`` (a previous :class:`RefineResult` of this mesh, or None)."""
    if isinstance(mesh, RefineResult):
        warn_deprecated("refinement: pass the mesh and the previous result as history= "
                        "(refine_marked(r.mesh, marked, history=r)), not the result", stacklevel=4)
        mesh, history = mesh.mesh, (mesh if history is None else history)
    if not isinstance(mesh, Mesh):
        raise InputError(f"expected a Mesh, got {type(mesh).__name__}")
    if history is None:
        return mesh, None
    if not isinstance(history, RefineResult):
        raise InputError(f"history= takes the RefineResult that made the mesh, got {type(history).__name__}")
    if history.mesh is not mesh and (history.mesh.n_elements != mesh.n_elements
                                     or not np.array_equal(history.mesh.corners, mesh.corners)):
        raise InputError("history= is the result of another mesh: pass the RefineResult whose .mesh is the mesh")
    return mesh, (history.green, history.green_parents, history.green_midpoints)


def _check_record(mesh: Mesh, record) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if record is None:
        return (np.full(mesh.n_elements, -1, dtype=np.int64),) + NO_RECORD[1:]
    green, parents, mids = (np.asarray(a, dtype=np.int64) for a in record)
    f = parents.shape[0] if parents.ndim == 2 else -1
    if (green.shape != (mesh.n_elements,) or parents.shape != (f, 3) or mids.shape != (f, 3)
            or (green.size and (green.min() < -1 or green.max() >= f))
            or (parents.size and (parents.min() < 0 or parents.max() >= mesh.n_nodes))
            or (mids.size and (mids.min() < -1 or mids.max() >= mesh.n_nodes))):
        raise MeshError("the green-closure record does not belong to this mesh (shapes, family or node indices)")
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


def _edge_marks(mesh: Mesh, topo: EdgeTopology, edges: Any) -> np.ndarray:
    """The edges to split as a mask over ``topo``'s edges, from a mask or (K, 2) node pairs."""
    arr = np.asarray(edges)
    e = topo.n_edges
    if arr.dtype == bool:
        if arr.shape != (e,):
            raise InputError(f"a boolean edge mask must have one entry per edge of mesh_edges(mesh) ({e}), got "
                             f"shape {arr.shape}")
        return arr.copy()
    if arr.size == 0:
        return np.zeros(e, dtype=bool)
    if arr.ndim != 2 or arr.shape[1] != 2 or not np.issubdtype(arr.dtype, np.integer):
        raise InputError(f"edges must be a boolean mask over mesh_edges(mesh) or (K, 2) 0-based node pairs, got "
                         f"shape {arr.shape} and dtype {arr.dtype}")
    arr = arr.astype(np.int64)
    if arr.min() < 0 or arr.max() >= mesh.n_nodes:
        bad = arr[((arr < 0) | (arr >= mesh.n_nodes)).any(axis=1)][0]
        raise InputError(f"edge ({bad[0]}, {bad[1]}) names a node outside 0..{mesh.n_nodes - 1} (0-based)")
    ids = match_faces(topo, arr, mesh.n_nodes)
    if (ids < 0).any():
        a, b = arr[np.flatnonzero(ids < 0)[0]]
        raise InputError(f"({a}, {b}) (0-based nodes) is not an edge of the mesh")
    out = np.zeros(e, dtype=bool)
    out[ids] = True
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


# ------------------------------------------------------------------------------------ green families


# ------------------------------------------------------------------------------------------ the plan


# ------------------------------------------------------------------------------ snapping and smoothing


# ------------------------------------------------------------------------------------------- dispatch
def _local_inputs(mesh: Any, omega: Any, iterations: Any, curves: Mapping[str, Any] | None, history: Any):
    """The checked inputs of a local or edge refinement: omega, iterations, the source mesh, its corner mesh,
    the green record in the corner mesh's numbering, and the curves."""
    w = check_omega(omega)
    iterations = check_iterations(iterations)
    source, record = _unpack(mesh, history)
    base, record = _straight(source, record)
    return w, iterations, source, base, record, check_curves(base, curves)


def _straight(mesh: Mesh, record):
    """The order-1 mesh of the corners (the mesh itself when it is one, in one group) and the record in its
    node numbering."""
    if mesh.orders == (1,):
        return mesh, record
    base, keep = straight_base(mesh)
    if record is not None and not np.array_equal(keep, np.arange(keep.size)):
        new = np.full(mesh.n_nodes + 1, -1, dtype=np.int64)  # the last entry keeps -1 as -1
        new[keep] = np.arange(keep.size)
        green, parents, pmids = (np.asarray(a, dtype=np.int64) for a in record)
        record = (green, new[parents], new[pmids])
    return base, record


def _result(plan: Plan, mesh: Mesh, off_curve: int, smoothed: int, order: np.ndarray | None = None) -> RefineResult:
    """The RefineResult of a plan whose elements are ``mesh``'s, renumbered by ``order`` (output element i is the
    plan's element ``order[i]``; None: the same numbering)."""
    green, parent, code = plan.green, plan.parent, plan.ref_code
    if order is not None:
        green, parent, code = green[order], parent[order], code[order]
    table, n = plan.ref_table, plan.n_old
    return RefineResult(mesh, frozen(green), frozen(plan.green_parents), frozen(plan.green_midpoints),
                        new_nodes=np.arange(n, n + plan.split_edges, dtype=np.int64), marked=plan.marked,
                        split_edges=plan.split_edges, guarded_nodes=off_curve + smoothed, off_curve_nodes=off_curve,
                        lineage=lambda: (parent, table, code))


def _finish(source: Mesh, plan: Plan, curves: dict, w: float, iterations: int, what: str) -> RefineResult:
    """Snap and smooth the plan's new nodes and make the result (curved meshes, or several element groups:
    :mod:`.curved`)."""
    if source.orders != (1,):
        out = finish_curved(source, plan, curves, w, iterations, what)
        report(what, out.off_curve, out.smoothed)
        if out.fixed:
            log.warning("%s: %d curved element(s) made invalid by putting new wall nodes on their curve were fixed "
                        "by relaxing their neighbours", what, out.fixed)
        return _result(plan, out.mesh, out.off_curve, out.smoothed, out.order)
    _, x, off_curve, smoothed = place(plan, plan.x, curves, w, iterations)
    report(what, off_curve, smoothed)
    quads = None if plan.layers is None else plan.layers.quads
    return _result(plan, Mesh(frozen(x), frozen(plan.corners), plan.boundaries, plan.periodic, quads=quads),
                   off_curve, smoothed)


def _with_layers(plan: Plan, curves: dict) -> Plan:
    """``plan`` with what it does to the quads of a layer mesh (:mod:`.layers`), when its input has quads."""
    base = plan.base
    if base.quads.size:
        kid = None if plan.uniform else red_children(plan.ref_code, plan.parent, base.n_elements)
        plan.layers = layer_refinement(base, plan.topo, plan.mid_of_edge, list(curves), kid, plan.corners)
    return plan


# ------------------------------------------------------------------------------------------ uniform
def _uniform_level(source: Mesh, curves: Mapping[str, Any] | None) -> RefineResult:
    """One level of uniform (red) refinement."""
    base, _ = _straight(source, None)
    curves = check_curves(base, curves)
    topo = mesh_edges(base)
    if source.orders != (1,):
        return _finish(source, _with_layers(uniform_plan(base, topo), curves), curves, 0.0, 0, "uniform refinement")
    n, m = base.n_nodes, base.n_elements
    new_x, elements = uniform_parts(base, topo)
    mid_of_edge = n + np.arange(topo.n_edges, dtype=np.int64)
    boundaries, face_mid, periodic = split_boundaries(base, topo, mid_of_edge)
    off_curve = 0
    if base.quads.size:  # a layer mesh: its quads' centres, and the stacks moved with their wall nodes
        layers = layer_refinement(base, topo, mid_of_edge, list(curves))
        new_x, off_curve = snap_uniform(new_x, elements, base.boundaries, face_mid, curves, layers,
                                        element_areas(base.nodes, base.corners, scale=1.0))
    elif curves:
        snap_elems = []
        for name in curves:
            ids = match_faces(topo, base.boundaries[name], n)
            owner = topo.elems_of(ids[ids >= 0]).ravel()  # one element on a true boundary face
            owner = owner[owner >= 0]
            snap_elems.append((4 * owner[:, None] + np.arange(4)).ravel())
        new_x, _, off_curve = snap(new_x, elements, base.boundaries, face_mid, curves, np.concatenate(snap_elems))
    report("uniform refinement", off_curve, 0)
    out = Mesh(frozen(new_x), frozen(elements), boundaries, periodic, quads=layers.quads if base.quads.size else None)
    return RefineResult(out, np.full(4 * m, -1, dtype=np.int64), *NO_RECORD[1:],
                        new_nodes=np.arange(n, n + topo.n_edges, dtype=np.int64), marked=m,
                        split_edges=topo.n_edges, guarded_nodes=off_curve, off_curve_nodes=off_curve,
                        lineage=lambda: (np.repeat(np.arange(m), 4), REF_TABLE, np.tile(RED_CODES, m)))


def _composed(first: RefineResult, then: RefineResult) -> RefineResult:
    """``then`` (a refinement of ``first.mesh``) with its provenance and counts relative to ``first``'s input."""

    def lineage():
        p1, t1, c1 = first.provenance
        p2, t2, c2 = then.provenance
        outer = t1[:, None]  # (T1, 1, 3, 2): the parent's corners in the grandparent
        inner = t2[None]     # (1, T2, 3, 2): the child's corners in the parent
        table = (outer[..., :1, :] + inner[..., :1] * (outer[..., 1:2, :] - outer[..., :1, :])
                 + inner[..., 1:2] * (outer[..., 2:3, :] - outer[..., :1, :]))
        return p1[p2], table.reshape(-1, 3, 2), c1[p2] * t2.shape[0] + c2

    return RefineResult(then.mesh, then.green, then.green_parents, then.green_midpoints,
                        new_nodes=np.concatenate([first.new_nodes, then.new_nodes]),
                        marked=first.marked, split_edges=first.split_edges + then.split_edges,
                        guarded_nodes=first.guarded_nodes + then.guarded_nodes,
                        off_curve_nodes=first.off_curve_nodes + then.off_curve_nodes, lineage=lineage)


@positional_options("curves")
def refine_uniform(mesh: Mesh, *, levels: int = 1, curves: Mapping[str, Any] | None = None) -> RefineResult:
    """Uniform refinement: every triangle becomes four (docs/reference.md [R8]).

    Parameters
    ----------
    mesh : Mesh
        N corner nodes, M elements, of any order (a curved mesh stays curved).
    levels : int
        Number of refinements.
    curves : mapping of str to curve, optional
        Boundary group name -> curve: that group's new nodes are projected onto it; others stay straight.

    Returns
    -------
    RefineResult
        Per level, element ``4 e + k`` (0-based) is child k of element e, in the order (n1, m12, m31),
        (n2, m23, m12), (n3, m31, m23), (m12, m23, m31); node ``N + i`` the midpoint of edge i of
        :func:`~airfoilmesh.topology.mesh_edges`; ``parent`` and ``parent_ref`` relative to ``mesh``.

    Examples
    --------
    >>> from airfoilmesh import Mesh
    >>> square = Mesh([[0, 0], [1, 0], [1, 1], [0, 1]], [[0, 1, 2], [0, 2, 3]], {"bottom": [[0, 1]]})
    >>> fine = refine_uniform(square, levels=2).mesh
    >>> fine.n_elements, fine.n_nodes, len(fine.boundaries["bottom"])
    (32, 25, 4)
    """
    if isinstance(levels, bool) or not isinstance(levels, (int, np.integer)) or levels < 0:
        raise InputError(f"levels = {levels!r}; expected a whole number >= 0")
    source, _ = _unpack(mesh)
    result = None
    for _ in range(int(levels)):
        level = _uniform_level(source if result is None else result.mesh, curves)
        result = level if result is None else _composed(result, level)
    if result is None:  # levels = 0: the mesh itself, each element its own parent
        m = source.n_elements
        return RefineResult(source, np.full(m, -1, dtype=np.int64), *NO_RECORD[1:],
                            new_nodes=np.zeros(0, dtype=np.int64))
    return result


refine_uniform_result = deprecated("refine_uniform_result", lambda mesh, curves=None: refine_uniform(
    mesh, curves=curves), "refine_uniform(mesh, curves=...)")


# -------------------------------------------------------------------------------------------- local
@positional_options("omega", "curves")
def refine_marked(mesh: Mesh, marked: Any, *, omega: float = 0.1, iterations: int = 1,
                  curves: Mapping[str, Any] | None = None, history: RefineResult | None = None) -> RefineResult:
    """Local red-green refinement of marked elements, with snapping and smoothing (docs/reference.md [R6]).

    Marked elements' edges are split, then the longest edge of every element with a split edge, until nothing
    changes; a green family is replaced by its parent, refined red (``docs/design/refinement.md``).

    Parameters
    ----------
    mesh : Mesh
        Of any order (a curved mesh stays curved).
    marked : (M,) bool array_like, or (K,) int array_like
        The elements to refine: a mask, or 0-based element indices.
    omega, iterations : float, int
        Relaxation factor in [0, 1] ([R7]) and sweeps of the new interior nodes' guarded smoothing.
    curves : mapping of str to curve, optional
        Boundary group name -> curve; that group's new nodes are projected onto it.
    history : RefineResult, optional
        The refinement that made ``mesh``, when refining again (its green families).

    Examples
    --------
    >>> from airfoilmesh import Mesh
    >>> square = Mesh([[0, 0], [1, 0], [1, 1], [0, 1]], [[0, 1, 2], [0, 2, 3]])
    >>> r = refine_marked(square, [0])  # element 0 red; element 1 bisected at the shared diagonal (green)
    >>> r.mesh.n_elements, r.n_green, r.parent.tolist()
    (6, 2, [0, 1, 0, 0, 0, 1])
    """
    w, iterations, source, base, record, curves = _local_inputs(mesh, omega, iterations, curves, history)
    marks = _marks(base, marked)
    green, parents, pmids = _check_record(base, record)
    topo = mesh_edges(base)
    fam = families(topo, base.nodes, parents, pmids, base.n_nodes)
    short = thin_edges(base, topo) if base.quads.size else None  # a layer mesh: its thin triangles split apart
    split, dissolved = closure(topo, base.nodes, base.corners, marks, green, fam, periodic_partners(base, topo),
                               short)
    plan = make_plan(base, topo, split, dissolved, green, fam, int(marks.sum()))
    return _finish(source, _with_layers(plan, curves), curves, w, iterations, "local refinement")


@positional_options("omega", "curves")
def refine_local(mesh: Mesh, regions: Iterable[Any], *, omega: float = 0.1, iterations: int = 1,
                 curves: Mapping[str, Any] | None = None, history: RefineResult | None = None) -> RefineResult:
    """Refine the elements whose centroid lies inside circles (docs/reference.md [R6]); see :func:`refine_marked`.

    Parameters
    ----------
    mesh : Mesh
    regions : iterable of (x, y, r)
        Circles: an element is flagged when the distance from its centroid to (x, y) is less than r.
    omega, iterations, curves, history
        As for :func:`refine_marked` (the course report smooths with omega = 0.1, docs/reference.md [R10]).

    Raises
    ------
    InputError
        If a circle flags no element (it names the circle).

    Examples
    --------
    >>> from airfoilmesh import Mesh
    >>> square = Mesh([[0, 0], [1, 0], [1, 1], [0, 1]], [[0, 1, 2], [0, 2, 3]])
    >>> r = refine_local(square, [(0.7, 0.3, 0.2)])  # the centroid of element 0 is (2/3, 1/3)
    >>> r.marked, r.mesh.n_elements
    (1, 6)
    """
    if isinstance(mesh, RefineResult):  # the old form: the previous result as the mesh
        mesh, history = _unpack(mesh)[0], (mesh if history is None else history)
    base = mesh
    regions = list(regions)
    marked, counts = elements_in_circles(base, regions)
    empty = [tuple(float(v) for v in spot) for spot, c in zip(regions, counts) if c == 0]
    if empty:
        x, y, r = empty[0]
        raise InputError(f"refinement spot ({x:g}, {y:g}, r={r:g}) contains no element centroid; "
                         "move it or make it larger")
    return refine_marked(mesh, marked, omega=omega, curves=curves, iterations=iterations, history=history)


@positional_options("omega", "curves", "iterations")
def refine_edges(mesh: Mesh, edges: Any, *, omega: float = 0.0, iterations: int = 1,
                 curves: Mapping[str, Any] | None = None, history: RefineResult | None = None) -> RefineResult:
    """Split exactly the given edges and their periodic partners, no closure (docs/reference.md [R15]).

    An element with 1, 2 or 3 split edges gets 2, 3 or 4 children (1 and 2 recorded as green families);
    element order as in :func:`refine_marked`. A pair that is not an edge is an InputError naming it.

    Parameters
    ----------
    mesh : Mesh
        A mesh of any order (a curved one stays curved).
    edges : (E,) bool array_like, or (K, 2) int array_like
        A mask over the edges of :func:`~airfoilmesh.topology.mesh_edges` (``mesh``'s corners), or 0-based
        node pairs (either direction).
    omega, iterations, curves, history
        As for :func:`refine_marked` (``omega`` 0 by default: nothing is smoothed).

    Examples
    --------
    >>> from airfoilmesh import Mesh
    >>> square = Mesh([[0, 0], [1, 0], [1, 1], [0, 1]], [[0, 1, 2], [0, 2, 3]])
    >>> r = refine_edges(square, [[0, 2]])  # the diagonal: each triangle bisected
    >>> r.mesh.n_elements, r.parent.tolist()
    (4, [0, 1, 0, 1])
    """
    w, iterations, source, base, record, curves = _local_inputs(mesh, omega, iterations, curves, history)
    green, parents, pmids = _check_record(base, record)
    topo = mesh_edges(base)
    if base is source:
        chosen = _edge_marks(base, topo, edges)
    else:  # given over the source's numbering: through node pairs into the corners' numbering
        pairs = mesh_edges(source).edges[_edge_marks(source, mesh_edges(source), edges)]
        keep = straight_base(source)[1]
        new = np.full(source.n_nodes, -1, dtype=np.int64)
        new[keep] = np.arange(keep.size)
        chosen = np.zeros(topo.n_edges, dtype=bool)
        chosen[match_faces(topo, new[pairs], base.n_nodes)] = True
    fam = families(topo, base.nodes, parents, pmids, base.n_nodes)
    partner = periodic_partners(base, topo)
    split = np.zeros(fam.dummy + 1, dtype=bool)
    split[:topo.n_edges] = chosen
    if partner is not None:
        p = partner[np.flatnonzero(chosen)]
        split[p[p >= 0]] = True
    member = green >= 0
    hit = split[topo.elem_edges[member]].any(axis=1)
    forget = np.zeros(fam.n, dtype=bool)
    forget[green[member][hit]] = True
    plan = make_plan(base, topo, split, np.zeros(fam.n, dtype=bool), green, fam, int(chosen.sum()), forget=forget)
    return _finish(source, _with_layers(plan, curves), curves, w, iterations, "edge refinement")
