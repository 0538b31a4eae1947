"""The immutable mesh object every stage of the pipeline takes and returns."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any

import numpy as np

from .deprecation import warn_deprecated
from .errors import MeshError

__all__ = ["Mesh", "MeshResult", "as_mesh", "frozen", "order_of", "corner_columns", "periodic_transform",
           "periodic_mismatch"]


def order_of(nodes_per_element: int) -> int:
    """Geometric order q of a TriLagrange element with (q+1)(q+2)/2 nodes.

    Raises
    ------
    MeshError
        If ``nodes_per_element`` is not a triangular number >= 3.
    """
    q = int(round((np.sqrt(8 * nodes_per_element + 1) - 3) / 2))
    if q < 1 or (q + 1) * (q + 2) // 2 != nodes_per_element:
        raise MeshError(
            f"{nodes_per_element} nodes per element is not a TriLagrange count (q+1)(q+2)/2 = 3, 6, 10, ..."
        )
    return q


def corner_columns(q: int) -> tuple[int, int, int]:
    """0-based columns of the three corner nodes in a TriLagrange element of order q."""
    return 0, q, (q + 1) * (q + 2) // 2 - 1


def periodic_transform(nodes: np.ndarray, kind: str, pairs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The rigid motion ``x -> R x + t`` that takes the second node of each periodic pair onto the first.

    ``Translational``: R = I and t the median offset (so that an odd pair out stands out rather than moving
    t); ``Rotational``: R and t by least squares over the pairs (2D Procrustes). ``pairs`` is (P, 2), 0-based.

    Returns
    -------
    R : (2, 2) float64
    t : (2,) float64
    """
    a, b = nodes[pairs[:, 0]], nodes[pairs[:, 1]]
    if kind.lower() != "rotational" or len(pairs) < 2:
        return np.eye(2), (np.median(a - b, axis=0) if len(pairs) else np.zeros(2))
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    h = (b - cb).T @ (a - ca)
    theta = np.arctan2(h[0, 1] - h[1, 0], h[0, 0] + h[1, 1])
    c, s = np.cos(theta), np.sin(theta)
    rot = np.array([[c, -s], [s, c]])
    return rot, ca - rot @ cb


def periodic_mismatch(nodes: np.ndarray, kind: str, pairs: np.ndarray) -> np.ndarray:
    """(P,) the distance of each pair's first node from the image of its second under the group's motion
    (:func:`periodic_transform`)."""
    rot, t = periodic_transform(nodes, kind, pairs)
    d = nodes[pairs[:, 0]] - (nodes[pairs[:, 1]] @ rot.T + t)
    return np.hypot(d[:, 0], d[:, 1])


def frozen(a: np.ndarray, *, copy: bool = False) -> np.ndarray:
    """``a`` as a C-contiguous read-only array; ``copy=True`` first copies an array someone could still write."""
    if copy and (a.flags.writeable or not a.flags.c_contiguous):
        a = np.array(a, copy=True)
    a = np.ascontiguousarray(a)
    a.flags.writeable = False
    return a


def _index_array(a: Any, what: str, width: int | None, n_nodes: int) -> np.ndarray:
    arr = np.asarray(a)
    if arr.size == 0:
        arr = arr.reshape(0, width if width is not None else (arr.shape[1] if arr.ndim == 2 else 0))
    if arr.ndim != 2 or (width is not None and arr.shape[1] != width):
        want = f"(K, {width})" if width is not None else "(K, k)"
        raise MeshError(f"{what} must be a {want} array of node indices, got shape {arr.shape}")
    if arr.size and not np.issubdtype(arr.dtype, np.integer):
        raise MeshError(f"{what} must hold integers, got dtype {arr.dtype}")
    arr = arr.astype(np.int64, copy=False)
    if arr.size:
        lo, hi = int(arr.min()), int(arr.max())
        if lo < 0 or hi >= n_nodes:
            bad = lo if lo < 0 else hi
            raise MeshError(f"{what} refers to node {bad}, outside 0..{n_nodes - 1} (0-based)")
    return frozen(arr, copy=True)


class Mesh:
    """An unstructured triangular mesh, immutable.

    Parameters
    ----------
    nodes : (N, 2) array_like of float64
        Node coordinates.
    elements : (M, k) array_like of int, or a sequence of such arrays
        0-based node indices of each element, counter-clockwise corners. ``k = (q+1)(q+2)/2`` for
        TriLagrange elements of order ``q`` (node order as in the ``.gri`` format). A sequence of arrays
        gives several element groups, which may differ in order; elements are numbered across groups in
        sequence order.
    boundaries : mapping of str to (K, 2) array_like of int
        Named boundary groups, in group order; each row is the pair of 0-based corner nodes of one face.
    periodic : sequence of (str, (P, 2) array_like of int), optional
        Periodic groups: the type (e.g. ``"Translational"``) and pairs (a, b), node a the image of node b.
    quads : (Q, 2) array_like of int, optional
        Quadrilaterals kept as their two triangles: each row two 0-based elements sharing an edge (see
        :attr:`quad_nodes`). Formats that carry quads write them as quads; ``.gri`` writes the triangles.

    Notes
    -----
    Arrays are copied on construction and made read-only, so derived data cached on the mesh (its
    connectivity) can never go stale. Only cheap checks are made here (shapes, dtypes, index range, finite
    coordinates); :func:`airfoilmesh.verify` checks orientation, conformity and closure.
    """

    __slots__ = ("_nodes", "_groups", "_boundaries", "_periodic", "_quads", "_cache")

    def __init__(
        self,
        nodes: Any,
        elements: Any,
        boundaries: Mapping[str, Any] | None = None,
        periodic: Sequence[tuple[str, Any]] | None = None,
        quads: Any = None,
    ):
        pts = np.asarray(nodes)
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise MeshError(f"nodes must be an (N, 2) array, got shape {pts.shape}")
        if not (np.issubdtype(pts.dtype, np.floating) or np.issubdtype(pts.dtype, np.integer)):
            raise MeshError(f"nodes must be numbers, got dtype {pts.dtype}")
        pts = pts.astype(np.float64, copy=False)
        if not np.isfinite(pts).all():
            bad = int(np.flatnonzero(~np.isfinite(pts).all(axis=1))[0])
            raise MeshError(f"node {bad} (0-based) has a non-finite coordinate {pts[bad].tolist()}")
        n = pts.shape[0]

        if isinstance(elements, np.ndarray) or (
            isinstance(elements, Sequence) and len(elements) and np.isscalar(np.asarray(elements[0]).flat[0])
            and np.asarray(elements[0]).ndim == 1
        ):
            raw_groups = [elements]
        else:
            raw_groups = list(elements)
        if not raw_groups:
            raise MeshError("a mesh needs at least one element group")
        groups = []
        for g, arr in enumerate(raw_groups):
            what = "elements" if len(raw_groups) == 1 else f"element group {g}"
            idx = _index_array(arr, what, None, n)
            order_of(idx.shape[1])
            groups.append(idx)

        bnd: dict[str, np.ndarray] = {}
        for name, faces in (boundaries or {}).items():
            if not isinstance(name, str) or not name:
                raise MeshError(f"boundary group names must be non-empty strings, got {name!r}")
            bnd[name] = _index_array(faces, f"boundary group {name!r}", 2, n)

        per = []
        for item in periodic or ():
            try:
                kind, pairs = item
            except (TypeError, ValueError):
                raise MeshError("periodic must be a sequence of (type, (P, 2) pairs)") from None
            per.append((str(kind), _index_array(pairs, f"periodic group {kind!r}", 2, n)))

        n_elements = sum(g.shape[0] for g in groups)
        pairs = _index_array(np.zeros((0, 2), dtype=np.int64) if quads is None else quads, "quads", 2, n_elements)
        if pairs.size and np.bincount(pairs.ravel(), minlength=n_elements).max() > 1:
            e = int(np.flatnonzero(np.bincount(pairs.ravel(), minlength=n_elements) > 1)[0])
            raise MeshError(f"element {e} (0-based) is in two quads; expected each element in one quad at most")

        object.__setattr__(self, "_nodes", frozen(pts, copy=True))
        object.__setattr__(self, "_groups", tuple(groups))
        object.__setattr__(self, "_boundaries", MappingProxyType(bnd))
        object.__setattr__(self, "_periodic", tuple(per))
        object.__setattr__(self, "_quads", pairs)
        object.__setattr__(self, "_cache", {})
        if pairs.size:
            self.quad_nodes  # noqa: B018 - checks that each pair shares an edge

    def __setattr__(self, name, value):
        raise AttributeError("Mesh is immutable; use Mesh.replace(...) to make a changed copy")

    def __delattr__(self, name):
        raise AttributeError("Mesh is immutable")

    def __reduce__(self):
        groups = self._groups[0] if len(self._groups) == 1 else list(self._groups)
        return (Mesh, (self._nodes, groups, dict(self._boundaries), list(self._periodic), self._quads))

    # ----------------------------------------------------------------------------------------- arrays
    @property
    def nodes(self) -> np.ndarray:
        """(N, 2) float64 node coordinates, read-only."""
        return self._nodes

    @property
    def element_groups(self) -> tuple[np.ndarray, ...]:
        """The element groups, each an (M_g, k_g) int64 array of 0-based node indices, read-only."""
        return self._groups

    @property
    def elements(self) -> np.ndarray:
        """(M, k) int64 0-based node indices of all elements (all groups, one order), read-only.

        Raises
        ------
        MeshError
            If the groups have different orders (use :attr:`element_groups` or :attr:`corners`).
        """
        if len(self._groups) == 1:
            return self._groups[0]
        widths = {g.shape[1] for g in self._groups}
        if len(widths) != 1:
            raise MeshError("element groups differ in order; use Mesh.element_groups or Mesh.corners")
        return self.cached("elements", lambda: frozen(np.concatenate(self._groups), copy=True))

    @property
    def corners(self) -> np.ndarray:
        """(M, 3) int64 0-based corner nodes of every element (the order-1 triangle), read-only."""
        if len(self._groups) == 1 and self._groups[0].shape[1] == 3:
            return self._groups[0]

        def build():
            parts = [g[:, list(corner_columns(order_of(g.shape[1])))] for g in self._groups]
            return frozen(np.concatenate(parts), copy=True)

        return self.cached("corners", build)

    @property
    def boundaries(self) -> Mapping[str, np.ndarray]:
        """Read-only mapping: group name -> (K, 2) int64 0-based corner-node pairs, in group order."""
        return self._boundaries

    @property
    def periodic(self) -> tuple[tuple[str, np.ndarray], ...]:
        """Periodic groups: (type, (P, 2) int64 node pairs), read-only."""
        return self._periodic

    @property
    def quads(self) -> np.ndarray:
        """(Q, 2) int64: the element pairs that make quadrilaterals (empty for a triangle mesh), read-only."""
        return self._quads

    @property
    def quad_nodes(self) -> np.ndarray:
        """(Q, 4) int64 corner nodes of each quad, counter-clockwise, starting at the corner of its first
        triangle opposite the shared edge (so a quad whose first triangle is (n0, n1, n3) is n0 n1 n2 n3).

        Raises
        ------
        MeshError
            If the two triangles of a pair do not share exactly one edge.
        """

        def build():
            c = self.corners
            a = [np.ascontiguousarray(col) for col in c[self._quads[:, 0]].T]  # the three corner columns
            b = [np.ascontiguousarray(col) for col in c[self._quads[:, 1]].T]
            in_b = [(x == b[0]) | (x == b[1]) | (x == b[2]) for x in a]  # a's corners that b has too
            in_a = [(x == a[0]) | (x == a[1]) | (x == a[2]) for x in b]
            shared_a = in_b[0].astype(np.int8) + in_b[1] + in_b[2]
            shared_b = in_a[0].astype(np.int8) + in_a[1] + in_a[2]
            bad = (shared_a != 2) | (shared_b != 2)
            if bad.any():
                q = int(np.flatnonzero(bad)[0])
                raise MeshError(f"quad {q} (0-based): elements {self._quads[q].tolist()} do not share one edge")
            # a's corner opposite the shared edge, then a's next two corners and b's corner that a lacks
            i = np.where(~in_b[0], 0, np.where(~in_b[1], 1, 2))
            far = np.where(~in_a[0], b[0], np.where(~in_a[1], b[1], b[2]))
            first, second = i == 0, i == 1
            out = np.empty((len(i), 4), dtype=np.int64)
            out[:, 0] = np.where(first, a[0], np.where(second, a[1], a[2]))
            out[:, 1] = np.where(first, a[1], np.where(second, a[2], a[0]))
            out[:, 2] = far
            out[:, 3] = np.where(first, a[2], np.where(second, a[0], a[1]))
            return frozen(out)

        return self.cached("quad_nodes", build)

    @property
    def orders(self) -> tuple[int, ...]:
        """Geometric order q of each element group."""
        return tuple(order_of(g.shape[1]) for g in self._groups)

    @property
    def order(self) -> int:
        """The geometric order q, when all element groups share it (else the highest)."""
        return max(self.orders)

    @property
    def reoriented_elements(self) -> int:
        """How many elements were clockwise in the ``.gri`` file this mesh was read from (the reader turned
        them counter-clockwise); 0 for a mesh made otherwise, derived from another, or unpickled."""
        return self._cache.get("reoriented_elements", 0)

    @property
    def n_nodes(self) -> int:
        return self._nodes.shape[0]

    @property
    def n_elements(self) -> int:
        return sum(g.shape[0] for g in self._groups)

    def __repr__(self) -> str:
        groups = ", ".join(f"{k}:{len(v)}" for k, v in self._boundaries.items())
        return (
            f"Mesh(nodes={self.n_nodes}, elements={self.n_elements}, order={self.orders}, "
            f"boundaries={{{groups}}}, periodic={len(self._periodic)}"
            + (f", quads={len(self._quads)})" if len(self._quads) else ")")
        )

    # -------------------------------------------------------------------------------------- derived
    def cached(self, key: str, build):
        """``build()``, computed on the first call for ``key`` and kept on the mesh (derived data only: the mesh
        is immutable, so what is derived from it never goes stale)."""
        cache = self._cache
        if key not in cache:
            cache[key] = build()
        return cache[key]


    def replace(self, **changes) -> Mesh:
        """A new mesh with some of ``nodes``, ``elements``, ``boundaries``, ``periodic``, ``quads`` replaced (new
        ``elements`` drop the quads unless ``quads`` is given too)."""
        unknown = set(changes) - {"nodes", "elements", "boundaries", "periodic", "quads"}
        if unknown:
            raise TypeError(f"Mesh.replace() got unknown fields {sorted(unknown)}")
        groups = self._groups[0] if len(self._groups) == 1 else list(self._groups)
        args = dict(nodes=self._nodes, elements=groups, boundaries=dict(self._boundaries),
                    periodic=list(self._periodic), quads=self._quads)
        if "elements" in changes and "quads" not in changes:
            args["quads"] = None
        args.update(changes)
        new = Mesh(**args)
        if set(changes) == {"nodes"}:
            # Topology is unchanged; derived data that depends only on it can be shared.
            for key in ("edges", "quad_nodes"):
                if key in self._cache:
                    new._cache[key] = self._cache[key]
        return new


class MeshResult:
    """The family of what the operations return (refinement, smoothing, curving, adaptation, generation): the
    mesh made, ``result.mesh``, and what the operation did, in the attributes of each result type.

    For one release a result also answers for its mesh (``result.nodes``, and a result passed where a Mesh is
    expected), with a DeprecationWarning: operations that returned a Mesh now return their result.
    """

    def __getattr__(self, name: str):
        if name.startswith("__") or name == "mesh" or not hasattr(Mesh, name):
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        warn_deprecated(f"{type(self).__name__}.{name}: use .mesh.{name}")
        return getattr(self.mesh, name)


def as_mesh(mesh: Any, what: str = "mesh") -> Mesh:
    """``mesh`` itself when it is a :class:`Mesh`; the mesh of a :class:`MeshResult`, with a DeprecationWarning.

    Raises
    ------
    MeshError
        For anything else, naming ``what`` and the type given.
    """
    if isinstance(mesh, Mesh):
        return mesh
    if isinstance(mesh, MeshResult) and isinstance(getattr(mesh, "mesh", None), Mesh):
        warn_deprecated(f"{what}: pass a Mesh (result.mesh), not a {type(mesh).__name__}", stacklevel=4)
        return mesh.mesh
    raise MeshError(f"{what} must be a Mesh, got {type(mesh).__name__}")
