"""Edges and connectivity: the only place that finds edges.

Edges are found once, by sorting the element half-edges on a packed integer key of their node pair; no
coordinates are compared and there is no Python loop over elements or faces.

Conventions (the seed's): local face i of a triangle is the edge opposite local corner i, running
counter-clockwise from corner i+1 to corner i+2. I2E rows are (elemL, faceL, elemR, faceR) with
elemL < elemR and the interior normal pointing from L to R; B2E rows are (elem, face, group); Bn is the
outward normal. Rows are ordered as the seed's loop finds them: by element, and within an element by the
edges (n1, n2), (n2, n3), (n3, n1), that is faces 3, 1, 2 (1-based).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np

from .mesh import Mesh
from .textio import atomic_write, float_table, int_table

__all__ = ["EdgeTopology", "Connectivity", "FaceLengths", "edge_topology", "connectivity", "match_faces",
           "element_areas", "connectivity_tables", "write_connectivity_tables"]

# Half-edge j of an element runs from corner j to corner j+1; it is local face FACE_OF_HALF_EDGE[j].
_NEXT = np.array([1, 2, 0])
FACE_OF_HALF_EDGE = np.array([2, 0, 1])


def _freeze(*arrays):
    for a in arrays:
        a.flags.writeable = False


def _packed_sort(keys: np.ndarray, idx_bits: int) -> tuple[np.ndarray, np.ndarray]:
    """Sorted ``keys`` (non-negative, < 2**(63 - idx_bits)) and their stable order, by one sort of
    (key, index) packed in an int64: several times faster than an argsort, deterministic, and the sorted
    keys come out without a gather."""
    packed = keys << idx_bits
    packed |= np.arange(keys.size, dtype=np.int64)
    packed.sort()
    order = packed & ((1 << idx_bits) - 1)
    packed >>= idx_bits
    return packed, order


def _sorted_half_edges(lo: np.ndarray, hi: np.ndarray, n_nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """The keys ``lo * N + hi`` of the half-edges, sorted, and the order that sorts them (ties by index)."""
    n = lo.size
    base = np.int64(max(n_nodes, 1))
    if n == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    idx_bits = max(int(n - 1).bit_length(), 1)
    node_bits = max(int(base - 1).bit_length(), 1)
    group_bits = max(2 * node_bits + idx_bits - 63, 0)
    if group_bits == 0:
        return _packed_sort(lo * base + hi, idx_bits)
    # Too many bits for one packed key: split by the top bits of lo (the groups come out in order), so that
    # within a group the rest of lo, hi and the index fit one int64.
    low_bits = node_bits - group_bits
    top = lo >> low_bits
    # a stable partition by group: numpy's stable sort of <= 16-bit integers is a linear radix sort
    by_group = np.argsort(top.astype(np.uint16 if group_bits <= 16 else np.int64), kind="stable")
    bounds = np.concatenate([[0], np.cumsum(np.bincount(top, minlength=1 << group_bits))])
    keys = np.empty(n, dtype=np.int64)
    order = np.empty(n, dtype=np.int64)
    for g in np.flatnonzero(np.diff(bounds)).tolist():
        i, j = int(bounds[g]), int(bounds[g + 1])
        sel = by_group[i:j]
        packed = keys[i:j]
        np.bitwise_and(lo[sel], (1 << low_bits) - 1, out=packed)
        packed *= base
        packed += hi[sel]
        packed <<= idx_bits
        packed |= sel
        packed.sort()
        np.bitwise_and(packed, (1 << idx_bits) - 1, out=order[i:j])
        packed >>= idx_bits
        packed += (np.int64(g) << low_bits) * base
    return keys, order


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
    """
    corners = np.ascontiguousarray(corners, dtype=np.int64)
    a = corners.ravel()
    b = np.empty_like(corners)  # corner j+1 of each element (slices copy much faster than fancy indexing)
    b[:, :2] = corners[:, 1:]
    b[:, 2] = corners[:, 0]
    b = b.ravel()
    sk, order = _sorted_half_edges(np.minimum(a, b), np.maximum(a, b), n_nodes)
    new = np.empty(sk.size, dtype=bool)
    if sk.size:
        new[0] = True
        np.not_equal(sk[1:], sk[:-1], out=new[1:])
    starts = np.flatnonzero(new)
    count = np.diff(np.append(starts, sk.size))
    he_edge = np.empty(sk.size, dtype=np.int64)
    he_edge[order] = np.cumsum(new) - 1
    first = order[starts]
    second = np.full(starts.size, -1, dtype=np.int64)
    two = count >= 2
    second[two] = order[starts[two] + 1]
    ukeys = sk[starts]
    _freeze(ukeys, he_edge, first, second, count)
    return EdgeTopology(int(n_nodes), ukeys, he_edge, first, second, count)


def mesh_edges(mesh: Mesh) -> EdgeTopology:
    """The :class:`EdgeTopology` of a mesh's corner triangles, computed once and cached on the mesh."""
    return mesh._cached("edges", lambda: edge_topology(mesh.corners, mesh.n_nodes))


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


def element_areas(nodes: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """Signed areas (M,) of the corner triangles: positive for counter-clockwise elements.

    Parameters
    ----------
    nodes : (N, 2) float array
    corners : (M, 3) int array of 0-based corner nodes
    """
    x = np.ascontiguousarray(nodes[:, 0])
    y = np.ascontiguousarray(nodes[:, 1])
    i0, i1, i2 = corners[:, 0], corners[:, 1], corners[:, 2]
    x0 = x[i0]
    y0 = y[i0]
    area = (x[i1] - x0) * (y[i2] - y0)
    area -= (y[i1] - y0) * (x[i2] - x0)
    area *= 0.5
    return area


class FaceLengths(NamedTuple):
    """Face lengths: ``interior`` (NI,) in I2E order and ``boundary`` (NB,) in B2E order."""

    interior: np.ndarray
    boundary: np.ndarray


@dataclass(frozen=True, eq=False)
class Connectivity:
    """Face connectivity, normals, lengths and areas of a mesh (straight-sided faces between corners).

    All indices are 0-based (the text export adds 1). Arrays are read-only.

    Attributes
    ----------
    I2E : (NI, 4) int64
        Interior faces: elemL, faceL, elemR, faceR, with elemL < elemR; faces are local 0..2, face i opposite
        corner i.
    B2E : (NB, 3) int64
        Boundary faces: elem, face, group, where group indexes ``group_names`` (0-based).
    In : (NI, 2) float64
        Unit normal of each interior face, pointing from elemL to elemR.
    Bn : (NB, 2) float64
        Outward unit normal of each boundary face.
    Il : (NI,) float64
        Length of each interior face.
    Bl : (NB,) float64
        Length of each boundary face.
    area : (M,) float64
        Signed element areas (positive for counter-clockwise elements).
    group_names : tuple of str
        Boundary group names, in group order.
    I2Edge, B2Edge : (NI,), (NB,) int64
        Index of each interior / boundary face in ``topology.edges``.
    unmatched : (K,) int64
        Edges used by one element only that belong to no boundary group and have no periodic partner
        (empty on a valid mesh). Periodic edge pairs not listed in a boundary group become I2E rows.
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


def _split_half_edges(h: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Element, position j in the element, and local face of half-edges ``h = 3 * elem + j``."""
    elem = h // 3
    j = h - 3 * elem
    face = j + 2  # FACE_OF_HALF_EDGE[j] = (j + 2) % 3, without a gather
    face -= 3 * (face >= 3)
    return elem, j, face


def _face_geometry(x: np.ndarray, y: np.ndarray, corners_flat: np.ndarray, h: np.ndarray, j: np.ndarray):
    """Outward unit normals (K, 2) and lengths (K,) of half-edges ``h`` (position ``j`` in their element) of
    counter-clockwise elements."""
    a = corners_flat[h]
    b = corners_flat[h + 1 - 3 * (j == 2)]  # corner j + 1 of the same element
    dx = x[b] - x[a]
    dy = y[b] - y[a]
    length = np.hypot(dx, dy)
    n = np.empty((h.size, 2))
    with np.errstate(invalid="ignore", divide="ignore"):
        np.divide(dy, length, out=n[:, 0])
        np.divide(dx, length, out=n[:, 1])
    np.negative(n[:, 1], out=n[:, 1])
    n += 0.0  # turns -0.0 into 0.0, so the text tables show 0 as the seed's do
    return n, length


def connectivity(mesh: Mesh) -> Connectivity:
    """Interior and boundary face connectivity, normals, face lengths and element areas.

    Parameters
    ----------
    mesh : Mesh
        A mesh with counter-clockwise elements; for order q > 1 the faces are the straight segments
        between corners.

    Returns
    -------
    Connectivity
        I2E (NI, 4), B2E (NB, 3), In (NI, 2), Bn (NB, 2), Il (NI,), Bl (NB,), area (M,); 0-based indices.
        Computed once per mesh and cached on it.
    """
    return mesh._cached("connectivity", lambda: _connectivity(mesh))


def _periodic_face_pairs(mesh: Mesh, topo: EdgeTopology, unmatched: np.ndarray):
    """Pair one-sided, ungrouped edges that are periodic images of each other.

    Returns the half-edges of the smaller and the larger element of each pair (they become interior faces,
    I2E rows across the periodic boundary) and the edges left unmatched.
    """
    image = np.full(mesh.n_nodes, -1, dtype=np.int64)
    for _, pairs in mesh.periodic:
        image[pairs[:, 0]] = pairs[:, 1]
        image[pairs[:, 1]] = pairs[:, 0]
    e = topo.edges[unmatched]
    ia, ib = image[e[:, 0]], image[e[:, 1]]
    partner = np.full(unmatched.size, -1, dtype=np.int64)
    ok = (ia >= 0) & (ib >= 0)
    partner[ok] = match_faces(topo, np.stack([ia[ok], ib[ok]], axis=1), mesh.n_nodes)
    good = (partner >= 0) & np.isin(partner, unmatched) & (partner != unmatched)
    u, p = unmatched[good], partner[good]
    keep = u < p
    u, p = u[keep], p[keep]
    h1, h2 = topo.first[u], topo.first[p]
    left = np.minimum(h1, h2)
    right = np.maximum(h1, h2)
    return left, right, np.setdiff1d(unmatched, np.concatenate([u, p]))


def _connectivity(mesh: Mesh) -> Connectivity:
    topo = mesh_edges(mesh)
    corners = mesh.corners
    cflat = corners.ravel()
    x = np.ascontiguousarray(mesh.nodes[:, 0])
    y = np.ascontiguousarray(mesh.nodes[:, 1])

    edge_group = np.full(topo.n_edges, -1, dtype=np.int64)
    for g, faces in enumerate(mesh.boundaries.values()):
        ids = match_faces(topo, faces, mesh.n_nodes)
        edge_group[ids[ids >= 0]] = g

    one_sided = topo.second < 0
    unmatched = np.flatnonzero(one_sided & (edge_group < 0))
    # Rows in the order the seed's element loop meets them: sorted by the left element's half-edge.
    hL = np.sort(topo.first[~one_sided])
    iedge = topo.he_edge[hL]
    hR = topo.second[iedge]
    if mesh.periodic and unmatched.size:
        pL, pR, unmatched = _periodic_face_pairs(mesh, topo, unmatched)
        if pL.size:
            hL = np.concatenate([hL, pL])
            hR = np.concatenate([hR, pR])
            order = np.argsort(hL)
            hL, hR = hL[order], hR[order]
            iedge = topo.he_edge[hL]
    hb = np.sort(topo.first[one_sided & (edge_group >= 0)])
    bedge = topo.he_edge[hb]

    eL, jL, fL = _split_half_edges(hL)
    eR, _, fR = _split_half_edges(hR)
    I2E = np.stack([eL, fL, eR, fR], axis=1)
    eb, jb, fb = _split_half_edges(hb)
    B2E = np.stack([eb, fb, edge_group[bedge]], axis=1)

    In, Il = _face_geometry(x, y, cflat, hL, jL)
    Bn, Bl = _face_geometry(x, y, cflat, hb, jb)
    area = element_areas(mesh.nodes, corners)
    _freeze(I2E, B2E, In, Bn, Il, Bl, area, iedge, bedge, unmatched)
    return Connectivity(I2E, B2E, In, Bn, Il, Bl, area, tuple(mesh.boundaries), iedge, bedge, unmatched, topo)


def connectivity_tables(c: Connectivity) -> dict[str, bytes]:
    """The seed's text tables: 1-based indices, B2E's group written as -(group number), full-precision floats.

    Returns
    -------
    dict
        File name -> contents, for ``I2E.txt`` (elemL faceL elemR faceR), ``B2E.txt`` (elem face -group),
        ``In.txt`` and ``Bn.txt`` (nx ny) and ``Area.txt`` (one area per element).
    """
    b2e = c.B2E + np.array([1, 1, 0])
    b2e[:, 2] = -(c.B2E[:, 2] + 1)
    return {
        "I2E.txt": int_table(c.I2E + 1),
        "B2E.txt": int_table(b2e),
        "In.txt": float_table(c.In),
        "Bn.txt": float_table(c.Bn),
        "Area.txt": float_table(c.area),
    }


def write_connectivity_tables(c: Connectivity, folder) -> list:
    """Write :func:`connectivity_tables` into ``folder`` (created if needed), each file atomically."""
    from pathlib import Path

    folder = Path(folder)
    tables = connectivity_tables(c)  # everything is computed before anything is written
    folder.mkdir(parents=True, exist_ok=True)
    return [atomic_write(folder / name, data) for name, data in tables.items()]
