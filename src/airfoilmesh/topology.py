"""Edges and connectivity (I2E, B2E, normals, lengths, areas): the only place that finds edges.

Edges are found by sorting the element half-edges on a packed integer key of their node pair: no coordinate
is compared. Conventions (docs/reference.md [R3]): local face i is the edge opposite corner i; I2E rows are
(elemL, faceL, elemR, faceR) with elemL < elemR and In pointing from L to R; B2E rows are (elem, face, group)
with Bn outward. A face on a periodic boundary and its image are one interior face.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np

from ._edge_sort import sorted_half_edges
from .deprecation import positional_options
from .errors import InputError
from .mesh import Mesh, as_mesh

__all__ = ["EdgeTopology", "Connectivity", "FaceLengths", "edge_topology", "mesh_edges", "connectivity", "match_faces",
           "element_areas", "coordinate_scale", "blocks", "periodic_face_pairs", "extend_periodic", "PERIODIC_MODES"]

# Half-edge j of an element runs from corner j to corner j+1; it is local face FACE_OF_HALF_EDGE[j].
FACE_OF_HALF_EDGE = np.array([2, 0, 1])


def _freeze(*arrays):
    for a in arrays:
        a.flags.writeable = False


# Elements per block where a pass over the mesh is done block by block: the block's temporaries stay in the
# cache and are recycled by the allocator, where whole-mesh temporaries would be fresh pages on every call.
_BLOCK = 1 << 15


def blocks(n: int, scale: int = 1):
    """``(start, stop)`` of consecutive blocks of ``scale * _BLOCK`` covering ``range(n)``."""
    size = scale * _BLOCK
    return [(i, min(i + size, n)) for i in range(0, n, size)]


def _corner_pairs(corners: np.ndarray):
    """The node pairs of the half-edges ``h = 3 * elem + j`` (corner j to corner j + 1) of (M, 3) int64
    ``corners``, smaller node first, block by block: ``(start, lo, hi)`` (a ``_edge_sort.Pairs`` pass). The same
    two scratch arrays serve every block (the consumer is done with one block before it asks for the next)."""
    size = min(_BLOCK, corners.shape[0])
    lo_buf, hi_buf = np.empty((size, 3), dtype=np.int64), np.empty((size, 3), dtype=np.int64)
    for i, j in blocks(corners.shape[0]):
        a = corners[i:j]
        lo, hi = lo_buf[: j - i], hi_buf[: j - i]
        hi[:, :2] = a[:, 1:]
        hi[:, 2] = a[:, 0]
        np.minimum(a, hi, out=lo)
        np.maximum(a, hi, out=hi)
        yield 3 * i, lo.ravel(), hi.ravel()


def _corner_spread(corners: np.ndarray) -> int:
    """The largest ``hi - lo`` of the half-edges: the largest spread of an element's corner numbers."""
    spread = 0
    for i, j in blocks(corners.shape[0]):
        a = corners[i:j]
        hi = np.maximum(np.maximum(a[:, 0], a[:, 1]), a[:, 2])
        hi -= np.minimum(np.minimum(a[:, 0], a[:, 1]), a[:, 2])
        spread = max(spread, int(hi.max(initial=0)))
    return spread


@dataclass(frozen=True, eq=False)
class EdgeTopology:
    """The unique edges of a triangulation and how elements use them (coordinate-free).

    Half-edge ``h = 3 * elem + j`` runs from corner j to corner j+1 of element ``elem``; it is local face
    ``FACE_OF_HALF_EDGE[j]`` (the face opposite the third corner).

    Attributes
    ----------
    n_nodes : int
        Number of nodes N of the mesh (the base of the edge keys).
    keys : (E,) int64
        Sorted keys ``a * N + b`` (a < b) of the unique edges.
    he_edge : (3M,) int64
        Edge index of every half-edge.
    first, second : (E,) int64
        The half-edges of each edge, smaller first; ``second`` is -1 for a one-sided edge.
    edge_count : (E,) int64
        How many element faces use each edge (1 or 2 on a valid mesh; more is a non-manifold edge).
    """

    n_nodes: int
    keys: np.ndarray
    he_edge: np.ndarray
    first: np.ndarray
    second: np.ndarray
    edge_count: np.ndarray

    @property
    def n_edges(self) -> int:
        return self.keys.shape[0]

    @cached_property
    def edges(self) -> np.ndarray:
        """(E, 2) int64 0-based node pairs of the unique edges, smaller node first, sorted."""
        n = np.int64(max(self.n_nodes, 1))
        e = np.stack([self.keys // n, self.keys % n], axis=1)
        _freeze(e)
        return e

    def nodes_of(self, ids: np.ndarray) -> np.ndarray:
        """(K, 2) node pairs (smaller first) of edges ``ids``: ``edges[ids]`` without building ``edges``."""
        a, b = np.divmod(self.keys[ids], np.int64(max(self.n_nodes, 1)))
        return np.stack([a, b], axis=-1)

    def elems_of(self, ids: np.ndarray) -> np.ndarray:
        """(K, 2) elements on edges ``ids`` (-1 for none): ``edge_elems[ids]`` without building ``edge_elems``."""
        second = self.second[ids]
        return np.stack([self.first[ids] // 3, np.where(second >= 0, second // 3, -1)], axis=-1)

    @cached_property
    def elem_edges(self) -> np.ndarray:
        """(M, 3) int64 edge index of local face i (0-based) of every element."""
        ee = np.empty((self.he_edge.size // 3, 3), dtype=np.int64)
        ee[:, FACE_OF_HALF_EDGE] = self.he_edge.reshape(-1, 3)
        _freeze(ee)
        return ee

    @cached_property
    def edge_elems(self) -> np.ndarray:
        """(E, 2) int64 elements on each edge, smaller index first; -1 where there is none."""
        out = np.stack([self.first // 3, np.where(self.second >= 0, self.second // 3, -1)], axis=1)
        _freeze(out)
        return out

    @cached_property
    def edge_faces(self) -> np.ndarray:
        """(E, 2) int64 local face (0-based) of each edge in the elements of ``edge_elems``; -1 for none."""
        out = np.stack([FACE_OF_HALF_EDGE[self.first % 3],
                        np.where(self.second >= 0, FACE_OF_HALF_EDGE[self.second % 3], -1)], axis=1)
        _freeze(out)
        return out


def edge_topology(corners: np.ndarray, n_nodes: int) -> EdgeTopology:
    """Find the unique edges of a triangulation.

    Parameters
    ----------
    corners : (M, 3) int array
        0-based corner nodes of each element.
    n_nodes : int
        Number of nodes N (the key base).

    Returns
    -------
    EdgeTopology

    Examples
    --------
    >>> t = edge_topology(np.array([[0, 1, 2], [0, 2, 3]]), 4)
    >>> t.edges.tolist(), t.second.tolist(), t.elem_edges.tolist()
    ([[0, 1], [0, 2], [0, 3], [1, 2], [2, 3]], [-1, 3, -1, -1, -1], [[3, 1, 0], [4, 2, 1]])
    """
    return _edges(corners, n_nodes, False)[0]


def _edges(corners: np.ndarray, n_nodes: int, faces: bool):
    """:func:`edge_topology`, and with ``faces`` the two half-edges of every two-sided edge in the order of the
    first (as :func:`_interior_half_edges`) and its edge, found by the same scatter: ``(topology, hL, hR, edge)``
    (None for the last three without ``faces``)."""
    corners = np.ascontiguousarray(corners, dtype=np.int64)
    n = corners.size
    keys, order = sorted_half_edges(lambda: _corner_pairs(corners), n, n_nodes, lambda: _corner_spread(corners))
    new = np.empty(n, dtype=bool)
    if n:
        new[0] = True
        np.not_equal(keys[1:], keys[:-1], out=new[1:])
    starts = np.flatnonzero(new)
    del new
    count = np.empty_like(starts)
    np.subtract(starts[1:], starts[:-1], out=count[:-1])
    if starts.size:
        count[-1] = n - starts[-1]
    ukeys = np.take(keys, starts)
    del keys
    first = np.take(order, starts)
    starts += 1
    second = np.take(order, starts, mode="clip")
    starts -= 1
    second[count < 2] = -1
    # The edge of every half-edge: scatters of the edges' own half-edges (no array of the sorted places), into one
    # slot more, where the -1 of the one-sided edges' second half-edges lands. For the interior faces, the first
    # half-edge of an edge carries its second + 1 in the high 32 bits (0 for a one-sided edge): read off in
    # half-edge order, they are the faces in the element loop's order, with their second half-edges.
    faces = faces and n < 2**31
    value = np.arange(first.size, dtype=np.int64)
    if faces:
        high = second + 1
        high <<= 32
        value |= high
        del high
    slots = np.empty(n + 1, dtype=np.int64)
    slots[first] = value
    slots[second] = np.arange(first.size, dtype=np.int64)
    del value
    he_edge = slots[:n]
    many = np.flatnonzero(count > 2)  # a non-manifold edge's third and later half-edges
    if many.size:
        extra = count[many] - 2
        place = np.repeat(starts[many] + 2 - np.cumsum(extra) + extra, extra) + np.arange(int(extra.sum()))
        he_edge[np.take(order, place)] = np.repeat(many, extra)
    del order
    hL = hR = iedge = None
    if faces:
        hL = np.flatnonzero(he_edge >= 1 << 32)
        hR = np.take(he_edge, hL)
        iedge = hR & ((1 << 32) - 1)
        hR >>= 32
        hR -= 1
        he_edge &= (1 << 32) - 1
    _freeze(ukeys, he_edge, first, second, count)
    return EdgeTopology(int(n_nodes), ukeys, he_edge, first, second, count), hL, hR, iedge


def mesh_edges(mesh: Mesh) -> EdgeTopology:
    """The :class:`EdgeTopology` of a mesh's corner triangles, computed once and cached on the mesh."""
    return mesh.cached("edges", lambda: edge_topology(mesh.corners, mesh.n_nodes))


def match_faces(topo: EdgeTopology, faces: np.ndarray, n_nodes: int) -> np.ndarray:
    """Edge index of each face (node pair, either direction), or -1 where the pair is not an edge.

    Parameters
    ----------
    topo : EdgeTopology
    faces : (K, 2) int array of 0-based node pairs
    n_nodes : int

    Returns
    -------
    (K,) int64 array of 0-based edge indices.
    """
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 2)
    keys = faces.min(axis=1) * np.int64(max(n_nodes, 1)) + faces.max(axis=1)
    ukeys = topo.keys
    if ukeys.size == 0:
        return np.full(keys.size, -1, dtype=np.int64)
    pos = np.searchsorted(ukeys, keys)
    pos = np.minimum(pos, ukeys.size - 1)
    return np.where(ukeys[pos] == keys, pos, -1).astype(np.int64)


def coordinate_scale(nodes: np.ndarray) -> float:
    """A power of two near the largest |coordinate| (1 if there is none): coordinates divided by it are below 2
    in magnitude, exactly (no rounding), so products of their differences neither overflow nor underflow."""
    if nodes.size == 0:
        return 1.0
    m = float(max(-nodes.min(), nodes.max()))
    if not np.isfinite(m) or m == 0:
        return 1.0
    return float(np.ldexp(1.0, int(np.frexp(m)[1]) - 1))


def element_areas(nodes: np.ndarray, corners: np.ndarray, *, scale: float | None = None) -> np.ndarray:
    """Signed areas (M,) of the corner triangles: positive for counter-clockwise elements.

    The one area formula of the package, ``((x1 - x0)(y2 - y0) - (y1 - y0)(x2 - x0)) / 2``, evaluated block by
    block on the coordinates divided by ``scale`` (a power of two; by default :func:`coordinate_scale`), so
    that no product overflows or underflows; bit for bit the unscaled value where that one is exact. Give
    ``scale=1.0`` to skip the scan of the coordinates when they are known to be moderate.

    Parameters
    ----------
    nodes : (N, 2) float array
    corners : (M, 3) int array of 0-based corner nodes

    Examples
    --------
    >>> element_areas(np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]), np.array([[0, 1, 2], [0, 2, 1]]))
    array([ 0.5, -0.5])
    """
    s = coordinate_scale(nodes) if scale is None else float(scale)
    z = np.ascontiguousarray(nodes, dtype=np.float64)
    if s != 1.0:
        z = z / s
    z = z.view(np.complex128).ravel()  # one gather per corner: x + iy
    m = corners.shape[0]
    area = np.empty(m)
    for i, j in blocks(m):
        p = np.take(z, corners[i:j])
        d1 = p[:, 1] - p[:, 0]
        d2 = p[:, 2] - p[:, 0]
        np.subtract(d1.real * d2.imag, d1.imag * d2.real, out=area[i:j])
    area *= 0.5 * s
    area *= s
    return area


class FaceLengths(NamedTuple):
    """Face lengths: ``interior`` (NI,) in I2E order and ``boundary`` (NB,) in B2E order."""

    interior: np.ndarray
    boundary: np.ndarray


@dataclass(frozen=True, eq=False)
class Connectivity:
    """Face connectivity, normals, lengths and areas of a mesh (straight faces between corners).

    All indices are 0-based (the text tables add 1); faces are local 0..2, face i opposite corner i; every
    array is read-only. NI interior faces, NB boundary faces, M elements.

    Attributes
    ----------
    I2E : (NI, 4) int64
        elemL, faceL, elemR, faceR, with elemL < elemR.
    B2E : (NB, 3) int64
        elem, face, group (an index into ``group_names``).
    In, Bn : (NI, 2), (NB, 2) float64
        Unit normals: interior from elemL to elemR; boundary outward.
    Il, Bl : (NI,), (NB,) float64
        Face lengths.
    area : (M,) float64
        Signed element areas (positive counter-clockwise).
    group_names : tuple of str
    I2Edge, B2Edge : (NI,), (NB,) int64
        Index of each face in ``topology.edges``.
    unmatched : (K,) int64
        One-sided edges in no boundary group and with no periodic partner (empty on a valid mesh).
    topology : EdgeTopology
    """

    I2E: np.ndarray
    B2E: np.ndarray
    In: np.ndarray
    Bn: np.ndarray
    Il: np.ndarray
    Bl: np.ndarray
    area: np.ndarray
    group_names: tuple[str, ...]
    I2Edge: np.ndarray
    B2Edge: np.ndarray
    unmatched: np.ndarray
    topology: EdgeTopology

    @property
    def face_length(self) -> FaceLengths:
        """Face lengths as ``(interior, boundary)``, in I2E and B2E order."""
        return FaceLengths(self.Il, self.Bl)


def _face_rows(out: np.ndarray, *sides: np.ndarray) -> None:
    """The element and local face of half-edges ``h = 3 * elem + j``, one array (K,) per side, into the columns
    (elem, face, elem, face, ...) of ``out`` (K, C), block by block through a small table: one contiguous write
    of each block's rows (a column at a time would pass over the whole table once per column)."""
    width = 2 * len(sides)
    size = min(_BLOCK, out.shape[0])
    rows, e = np.empty((size, width), dtype=np.int64), np.empty(size, dtype=np.int64)
    for i, j in blocks(out.shape[0]):
        b = j - i
        for k, h in enumerate(sides):
            np.floor_divide(h[i:j], 3, out=e[:b])
            rows[:b, 2 * k] = e[:b]
            e[:b] *= 3
            np.subtract(h[i:j], e[:b], out=e[:b])
            np.take(FACE_OF_HALF_EDGE, e[:b], out=rows[:b, 2 * k + 1], mode="clip")
        out[i:j, :width] = rows[:b]


def _unit_normals(v: np.ndarray, normal: np.ndarray, length: np.ndarray) -> None:
    """Outward unit normals (K, 2) and lengths (K,) of half-edge vectors ``v`` (K,) complex, into ``normal`` and
    ``length``: the vector (dx, dy) turned clockwise, (dy, -dx) / length."""
    np.hypot(v.real, v.imag, out=length)
    with np.errstate(invalid="ignore", divide="ignore"):
        np.divide(v.imag, length, out=normal[:, 0])
        np.divide(v.real, length, out=normal[:, 1])
    np.negative(normal[:, 1], out=normal[:, 1])
    normal += 0.0  # turns -0.0 into 0.0, so the text tables show 0, as docs/reference.md [R9] prints them


def _face_geometry(nodes: np.ndarray, corners: np.ndarray, hL: np.ndarray, hb: np.ndarray):
    """Signed element areas, and the outward normals and lengths of the half-edges ``hL`` and ``hb``
    (each sorted), in one pass over the elements, block by block: one gather of each block's corners (x + iy
    together), its half-edge vectors, then those of the block's faces taken from them.

    Bit for bit the same areas as :func:`element_areas` (``y2 - y0`` is exactly ``-(y0 - y2)``), from the
    same scaled coordinates; lengths scale back exactly (hypot commutes with a power of two).
    """
    s = coordinate_scale(nodes)
    z = np.ascontiguousarray(nodes, dtype=np.float64)
    if s != 1:
        z = z / s
    z = z.view(np.complex128).ravel()
    m = corners.shape[0]
    area = np.empty(m)
    out = [(h, np.empty((h.size, 2)), np.empty(h.size)) for h in (hL, hb)]
    spans = blocks(m)
    edges = 3 * np.array([i for i, _ in spans] + [m], dtype=np.int64)
    rows = [np.searchsorted(h, edges) for h in (hL, hb)]
    size = min(_BLOCK, m)  # scratch arrays for every block, made once (take with out= and mode="clip" fills them)
    p, d = np.empty((size, 3), dtype=np.complex128), np.empty((size, 3), dtype=np.complex128)
    product, local, v = np.empty(size), np.empty(3 * size, dtype=np.int64), np.empty(3 * size, dtype=np.complex128)
    for k, (i, j) in enumerate(spans):
        b = j - i
        np.take(z, corners[i:j], out=p[:b], mode="clip")  # (B, 3) corners
        # half-edge j runs from corner j to corner j + 1: x and y of the first two at once, then the third
        np.subtract(p[:b].view(np.float64).ravel()[2:], p[:b].view(np.float64).ravel()[:-2],
                    out=d[:b].view(np.float64).ravel()[:-2])
        np.subtract(p[:b, 0], p[:b, 2], out=d[:b, 2])
        a = area[i:j]
        np.multiply(d[:b, 0].imag, d[:b, 2].real, out=a)
        a -= np.multiply(d[:b, 0].real, d[:b, 2].imag, out=product[:b])
        a *= 0.5
        for (h, normal, length), r in zip(out, rows):
            r0, r1 = r[k], r[k + 1]
            if r1 > r0:
                np.subtract(h[r0:r1], 3 * i, out=local[: r1 - r0])
                np.take(d[:b].ravel(), local[: r1 - r0], out=v[: r1 - r0], mode="clip")
                _unit_normals(v[: r1 - r0], normal[r0:r1], length[r0:r1])
    (_, In, Il), (_, Bn, Bl) = out
    if s != 1:
        area *= s  # twice, as s * s may overflow
        area *= s
        Il *= s
        Bl *= s
    return area, In, Il, Bn, Bl


def _interior_half_edges(topo: EdgeTopology) -> tuple[np.ndarray, np.ndarray]:
    """The two half-edges (smaller first) of every two-sided edge, in the order of the first: the order the
    seed's element loop meets the faces. No sort: each second half-edge is scattered at its first, and the
    firsts are read off in order."""
    two = np.flatnonzero(topo.second >= 0)
    n = topo.he_edge.size
    partner = np.full(n, -1, dtype=np.int32 if n < 2**31 else np.int64)
    partner[np.take(topo.first, two)] = np.take(topo.second, two)
    hL = np.flatnonzero(partner >= 0)
    return hL, np.take(partner, hL).astype(np.int64)


PERIODIC_MODES = ("interior", "boundary")
"""How :func:`connectivity` treats faces on periodic boundaries: ``"interior"`` (the default, docs/reference.md [R15])
pairs every face with its periodic image into one I2E row, listed in a boundary group or not; ``"boundary"``
keeps the faces listed in boundary groups as B2E rows (and pairs only the periodic faces in no group)."""


@positional_options("periodic")
def connectivity(mesh: Mesh, *, periodic: str = "interior") -> Connectivity:
    """Interior and boundary face connectivity, normals, face lengths and element areas.

    Parameters
    ----------
    mesh : Mesh
        A mesh with counter-clockwise elements; for order q > 1 the faces are the straight segments
        between corners.
    periodic : {"interior", "boundary"}
        ``"interior"`` (default): a face on a periodic boundary and its image make one I2E row, even when
        listed in boundary groups. ``"boundary"``: faces listed in boundary groups stay B2E rows.

    Returns
    -------
    Connectivity
        0-based; computed once per mesh and mode and cached on the mesh.

    Examples
    --------
    >>> from airfoilmesh import Mesh
    >>> square = Mesh([[0, 0], [1, 0], [1, 1], [0, 1]], [[0, 1, 2], [0, 2, 3]],
    ...               {"Bottom": [[0, 1]], "Right": [[1, 2]], "Top": [[2, 3]], "Left": [[3, 0]]})
    >>> c = connectivity(square)
    >>> c.I2E.tolist(), c.In.round(4).tolist(), c.area.tolist()
    ([[0, 1, 1, 2]], [[-0.7071, 0.7071]], [0.5, 0.5])
    """
    mesh = as_mesh(mesh, "connectivity")
    if periodic not in PERIODIC_MODES:
        raise InputError(f"periodic = {periodic!r}; expected one of {', '.join(map(repr, PERIODIC_MODES))}")
    key = "connectivity" if periodic == "interior" else "connectivity:periodic-boundary"
    return mesh.cached(key, lambda: _connectivity(mesh, periodic == "interior"))


def periodic_face_pairs(mesh: Mesh, topo: EdgeTopology, unmatched: np.ndarray, translated_only: bool = False):
    """Pair one-sided, ungrouped edges that are periodic images of each other (``translated_only``: through
    the ``Translational`` groups only).

    Edge (a, b) is the image of edge (a', b') when one periodic group pairs a with a' and b with b' (a pair
    counts in both directions). A node may have images in several groups (each corner of a doubly periodic
    mesh has one per direction) and, where pairs chain, several in one group: every image is tried, group
    by group, so an edge is paired through the group that holds both its nodes. An edge that would pair
    with more than one edge is ambiguous and left unmatched (verify reports it).

    Returns the half-edges of the smaller and the larger element of each pair (they become interior faces,
    I2E rows across the periodic boundary) and the edges left unmatched.
    """
    ends = topo.nodes_of(unmatched)
    found = [np.zeros((0, 2), dtype=np.int64)]
    for kind, pairs in mesh.periodic:
        if translated_only and kind.lower() != "translational":
            continue
        src = np.concatenate([pairs[:, 0], pairs[:, 1]])
        order = np.argsort(src, kind="stable")
        src = src[order]
        dst = np.concatenate([pairs[:, 1], pairs[:, 0]])[order]
        # images of node v in this group: dst[start[v] : start[v] + count[v]]
        start = [np.searchsorted(src, ends[:, k], "left") for k in (0, 1)]
        count = [np.searchsorted(src, ends[:, k], "right") - start[k] for k in (0, 1)]
        for ra in range(int(count[0].max(initial=0))):  # a few rounds (one per image), not one per node
            for rb in range(int(count[1].max(initial=0))):
                ok = np.flatnonzero((count[0] > ra) & (count[1] > rb))
                image = np.stack([dst[start[0][ok] + ra], dst[start[1][ok] + rb]], axis=1)
                partner = match_faces(topo, image, mesh.n_nodes)
                u = unmatched[ok]
                hit = (partner > u) & np.isin(partner, unmatched)  # each pair once, from its smaller edge
                found.append(np.stack([u[hit], partner[hit]], axis=1))
    pair = np.unique(np.concatenate(found), axis=0)
    _, inv, uses = np.unique(pair.ravel(), return_inverse=True, return_counts=True)
    pair = pair[(uses[inv.reshape(-1, 2)] == 1).all(axis=1)]
    h1, h2 = topo.first[pair[:, 0]], topo.first[pair[:, 1]]
    left = np.minimum(h1, h2)
    right = np.maximum(h1, h2)
    return left, right, np.setdiff1d(unmatched, pair.ravel())


def _connectivity(mesh: Mesh, periodic_interior: bool = True) -> Connectivity:
    made = []

    def build():  # the edges, and the interior faces from the same scatter
        topo, *faces = _edges(mesh.corners, mesh.n_nodes, True)
        made.extend(faces)
        return topo

    topo = mesh.cached("edges", build)
    corners = mesh.corners

    edge_group = np.full(topo.n_edges, -1, dtype=np.int64)
    for g, faces in enumerate(mesh.boundaries.values()):
        ids = match_faces(topo, faces, mesh.n_nodes)
        edge_group[ids[ids >= 0]] = g

    one_sided = topo.second < 0
    unmatched = np.flatnonzero(one_sided & (edge_group < 0))
    hL, hR, iedge = made if made and made[0] is not None else (*_interior_half_edges(topo), None)
    boundary = one_sided & (edge_group >= 0)
    candidates = np.flatnonzero(one_sided) if periodic_interior else unmatched
    if mesh.periodic and candidates.size:
        # only translated faces: across a rotation the face's normal turns, so one In cannot serve both sides
        # (a Rotational group's faces stay boundary faces, in their groups)
        pL, pR, _ = periodic_face_pairs(mesh, topo, candidates, translated_only=True)
        if pL.size:
            paired = np.concatenate([np.take(topo.he_edge, pL), np.take(topo.he_edge, pR)])
            boundary[paired] = False  # a periodic face pair is an interior face, whatever groups list it
            unmatched = np.setdiff1d(unmatched, paired)
            hL = np.concatenate([hL, pL])
            hR = np.concatenate([hR, pR])
            order = np.argsort(hL, kind="stable")
            hL, hR = hL[order], hR[order]
            iedge = None
    if iedge is None:
        iedge = np.take(topo.he_edge, hL)
    hb = np.sort(topo.first[boundary])
    bedge = np.take(topo.he_edge, hb)

    I2E = np.empty((hL.size, 4), dtype=np.int64)
    _face_rows(I2E, hL, hR)
    del hR
    B2E = np.empty((hb.size, 3), dtype=np.int64)
    _face_rows(B2E, hb)
    B2E[:, 2] = edge_group[bedge]

    area, In, Il, Bn, Bl = _face_geometry(mesh.nodes, corners, hL, hb)
    _freeze(I2E, B2E, In, Bn, Il, Bl, area, iedge, bedge, unmatched)
    return Connectivity(I2E, B2E, In, Bn, Il, Bl, area, tuple(mesh.boundaries), iedge, bedge, unmatched, topo)


def extend_periodic(periodic, topo: EdgeTopology, carrying: np.ndarray, node_pairs) -> list[tuple[str, np.ndarray]]:
    """Periodic groups (kind, (K, 2) pairs) with the pairs of new edge nodes appended, found by topology.

    An edge carrying new nodes (``carrying``: (E,) bool over ``topo``'s edges) whose nodes u < v have images
    u', v' in a group (a pair (u, u') maps u to u'; a node with several images tries each) is matched with the
    edge (u', v') when that carries new nodes too. ``node_pairs(e1, e2, same)`` gives the (K, 2) 0-based node
    pairs of matched edges ``e1``, ``e2`` (``same``: u' < v', e2 runs the same way from its smaller node). Each
    group's new pairs are appended sorted and unique.
    """
    n = topo.n_nodes
    ids = np.flatnonzero(carrying)
    ends = topo.nodes_of(ids)
    out = []
    for kind, pairs in periodic:
        new = []
        if pairs.size and ids.size:
            sp = pairs[np.argsort(pairs[:, 0], kind="stable")]
            rank = np.arange(len(sp)) - np.searchsorted(sp[:, 0], sp[:, 0])  # which image of its node a pair is
            for ru in range(int(rank.max()) + 1):
                img_u = np.full(n, -1, dtype=np.int64)
                img_u[sp[rank == ru, 0]] = sp[rank == ru, 1]
                for rv in range(int(rank.max()) + 1):
                    img_v = np.full(n, -1, dtype=np.int64)
                    img_v[sp[rank == rv, 0]] = sp[rank == rv, 1]
                    a, b = img_u[ends[:, 0]], img_v[ends[:, 1]]
                    ok = np.flatnonzero((a >= 0) & (b >= 0) & (a != b))
                    e2 = match_faces(topo, np.stack([a[ok], b[ok]], axis=1), n)
                    hit = e2 >= 0
                    hit[hit] = carrying[e2[hit]]
                    new.append(node_pairs(ids[ok[hit]], e2[hit], (a < b)[ok[hit]]))
        extra = np.unique(np.concatenate(new), axis=0) if new else np.zeros((0, 2), dtype=np.int64)
        out.append((kind, np.concatenate([pairs, extra])))
    return out
