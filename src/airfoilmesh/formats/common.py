"""What the format modules share beyond text: their error type, a file's bytes, what its first bytes look like,
boundary faces as half-edges, linear (corner) meshes, and the checks of the triangles and groups read.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..errors import FileInputError, InputError
from ..mesh import Mesh, corner_columns
from ..topology import element_areas

__all__ = ["MAX_COORDINATE", "FormatError", "boundary_half_edges", "checked_groups", "corner_view", "counter_clockwise",
           "face_edges", "face_node_columns", "face_use_counts", "linear_mesh", "planar", "read_bytes", "safe_name",
           "sniff", "unbounded_node", "unused_nodes", "BOUND_EXPECTED", "DEGENERATE", "degenerate_triangles",
           "curved_loss"]

MAX_COORDINATE = 1e150
"""Largest |x| or |y| the readers accept: beyond it, areas (products of coordinate differences) overflow."""
BOUND_EXPECTED = f"expected |x|, |y| <= {MAX_COORDINATE:.0e} (beyond, areas overflow float64)"


class FormatError(FileInputError):
    """A file that does not follow its format (or that this project cannot represent); ``path``, ``line``
    (None: the whole file, or binary) and ``message`` as :class:`~airfoilmesh.errors.FileInputError`."""


def unbounded_node(nodes: np.ndarray) -> tuple[int, bool] | None:
    """The first node (0-based) of ``nodes`` (N, 2) with a coordinate that is not finite or beyond
    ±MAX_COORDINATE, and whether it is not finite; None when every coordinate is within (the usual case, decided
    by one minimum and one maximum)."""
    if nodes.size == 0 or (-MAX_COORDINATE <= nodes.min() and nodes.max() <= MAX_COORDINATE):  # False for NaN
        return None
    bad = ~np.isfinite(nodes).all(axis=1)
    if bad.any():
        return int(np.flatnonzero(bad)[0]), True
    return int(np.flatnonzero((np.abs(nodes) > MAX_COORDINATE).any(axis=1))[0]), False


def unused_nodes(n_nodes: int, groups: list[np.ndarray]) -> int:
    """How many of the nodes 0..n_nodes-1 no element of ``groups`` (element arrays, 0-based) uses."""
    used = np.zeros(n_nodes, dtype=bool)
    for e in groups:
        used[e.ravel()] = True
    return n_nodes - int(np.count_nonzero(used))


def read_bytes(path: str, error: type[FileInputError] = FormatError) -> bytes:
    """The bytes of the file ``path``; an OSError becomes ``error`` naming the file."""
    try:
        return Path(path).read_bytes()
    except OSError as exc:
        raise error(path, None, f"cannot read the file: {exc.strerror or exc}") from None


def boundary_half_edges(mesh: Mesh) -> dict[str, np.ndarray]:
    """The half-edge of every boundary face, per group: ``h = 3 * elem + j`` runs from corner j to corner j+1
    of element ``elem``, so the face is oriented with the domain on its left (0-based).

    Found without the mesh's edge topology (:func:`face_edges`).

    Raises
    ------
    InputError
        If a face is not an edge of an element.
    """
    if not mesh.boundaries:
        return {}
    faces = np.concatenate(list(mesh.boundaries.values()))
    _, h = face_edges(np.asarray(mesh.corners), faces, mesh.n_nodes)
    out, start = {}, 0
    for name, f in mesh.boundaries.items():
        mine = h[start : start + len(f)]
        start += len(f)
        if (mine < 0).any():
            a, b = f[int(np.flatnonzero(mine < 0)[0])]
            raise InputError(f"boundary face ({a}, {b}) (0-based) of group {name!r} is not an edge of the mesh")
        out[name] = mine
    return out


def face_node_columns(q: int) -> np.ndarray:
    """(3, q+1) columns of the nodes along the edge of half-edge j (corner j to corner j+1), in order, for an
    order-q element in ``.gri`` order (0-based)."""
    from ..highorder import face_nodes

    f = face_nodes(q)  # row k: face k, from corner k+1 to corner k+2; half-edge j is face (j + 2) % 3
    return f[[2, 0, 1]]


def linear_mesh(mesh: Mesh, what: str) -> tuple[Mesh, np.ndarray, list[str]]:
    """The order-1 mesh of the corners (its quads kept), with its unused nodes removed, for the formats that hold
    only that.

    Returns
    -------
    mesh : Mesh
        Corners only, one element group, nodes renumbered in their original order (only the used ones).
    kept : (N',) int64
        The original (0-based) index of each node kept.
    lost : list of str
        What was dropped, for a warning (empty when nothing was).
    """
    lost = []
    corners = np.asarray(mesh.corners)
    used = np.zeros(mesh.n_nodes, dtype=bool)
    used[corners.ravel()] = True
    if mesh.order > 1:
        n_high = sum(len(g) for g, q in zip(mesh.element_groups, mesh.orders) if q > 1)
        lost.append(f"{what} holds straight triangles only: {n_high} curved elements (order "
                    f"{', '.join(str(q) for q in sorted(set(mesh.orders)) if q > 1)}) written with their corners")
    kept = np.flatnonzero(used)
    n_unused = mesh.n_nodes - kept.size
    if mesh.order == 1 and n_unused:
        lost.append(f"{n_unused} node(s) used by no element left out ({what} allows no unused points); the "
                    "nodes are renumbered")
    elif n_unused:
        lost.append(f"{n_unused} node(s) not at a corner (or used by no element) left out; the nodes are "
                    "renumbered")
    if kept.size == mesh.n_nodes:
        return (mesh if mesh.order == 1 and len(mesh.element_groups) == 1 else
                Mesh(mesh.nodes, corners, dict(mesh.boundaries), list(mesh.periodic), mesh.quads)), kept, lost
    new = np.full(mesh.n_nodes, -1, dtype=np.int64)
    new[kept] = np.arange(kept.size)
    periodic = []
    for kind, pairs in mesh.periodic:
        both = used[pairs].all(axis=1)
        periodic.append((kind, new[pairs[both]]))
    return Mesh(mesh.nodes[kept], new[corners], {k: new[v] for k, v in mesh.boundaries.items()}, periodic,
                mesh.quads), kept, lost


def curved_loss(holds: str, order: int) -> str:
    """The ``strict=True`` refusal of a format of straight cells (``holds``: "SU2 holds straight triangles only")
    for a mesh of geometric order ``order`` > 1."""
    return (f"{holds} and the mesh has curved elements (order {order}); without --strict they are written with their "
            "corners")


_UNSAFE = re.compile(r"[^A-Za-z0-9_.+\-]")


def safe_name(name: str) -> str:
    """A group name as one plain token (letters, digits, ``_ . + -``; anything else becomes ``_``)."""
    return _UNSAFE.sub("_", name) or "_"


def corner_view(group: np.ndarray, q: int) -> np.ndarray:
    """(M, 3) corners of an element group of order q."""
    return group if q == 1 else group[:, list(corner_columns(q))]


# ----------------------------------------------------------------------------------------- triangles


def planar(xyz: np.ndarray) -> bool:
    """Whether the points (N, 3), N > 0, lie at one z, to 1e-12 of their extent (the usual case, z all equal,
    decided without touching x and y)."""
    z = xyz[:, 2]
    spread = float(z.max() - z.min())
    return spread == 0.0 or spread <= 1e-12 * max(1.0, float(np.abs(xyz[:, :2]).max()))


DEGENERATE = 1e-13
"""A triangle is degenerate (zero area, for every reader) when twice its area is at most DEGENERATE times the square
of its longer edge from corner 0: relative to its own size, so that rounding cannot decide its orientation."""


def degenerate_triangles(nodes: np.ndarray, corners: np.ndarray, area: np.ndarray) -> np.ndarray:
    """The (0-based) triangles of ``corners`` (M, 3) whose signed ``area`` (M,) is zero against their size
    (:data:`DEGENERATE`). Only the triangles small against the extent of ``nodes`` (N, 2) are measured."""
    if area.size == 0:
        return np.zeros(0, dtype=np.int64)
    x, y = nodes[:, 0], nodes[:, 1]  # a column at a time: quicker than a min along axis 0
    extent2 = float(x.max() - x.min()) ** 2 + float(y.max() - y.min()) ** 2
    cand = np.flatnonzero(np.abs(area) <= 0.5 * DEGENERATE * extent2)  # no edge is longer than the extent
    if cand.size == 0:
        return cand
    p = nodes[corners[cand]]
    d1, d2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    size2 = np.maximum((d1 * d1).sum(axis=1), (d2 * d2).sum(axis=1))
    return cand[2 * np.abs(area[cand]) <= DEGENERATE * size2]


def counter_clockwise(path: str, nodes: np.ndarray, elements: np.ndarray, corners: np.ndarray, reflect: np.ndarray,
                      notes: list[str], where=None) -> np.ndarray:
    """``elements`` with its clockwise triangles turned counter-clockwise (columns permuted by ``reflect``), a note
    saying how many; a triangle of zero area against its size (:func:`degenerate_triangles`, as the ``.gri`` reader
    decides it) is an error (``where(i)`` gives its line, if known)."""
    a = element_areas(nodes, corners, scale=1.0)  # the readers bound |x|, |y| (unbounded_node): no overflow
    zero = degenerate_triangles(nodes, corners, a)
    if zero.size:
        i = int(zero[0])
        raise FormatError(path, where(i) if where else None, f"triangle {i + 1} has zero area (corners "
                                                             f"{(corners[i] + 1).tolist()}, 1-based); expected a "
                                                             "proper triangle")
    if (a > 0).all():
        return elements
    cw = a < 0
    elements = np.array(elements)
    elements[cw] = elements[cw][:, reflect]
    notes.append(f"{path}: {int(cw.sum())} clockwise triangle(s) reoriented counter-clockwise")
    return elements


def face_edges(corners: np.ndarray, faces: np.ndarray, n_nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """Each face (a node pair, either direction) looked up among the triangles' edges, cheaper than the full edge
    topology when there are few faces: only the edges whose two nodes are on faces are looked up (a few thousand
    among millions), block by block.

    Returns
    -------
    uses : (K,) int64
        How many triangles have the face as an edge: 1 on the boundary, 2 inside, 0 for a pair that is no edge.
    half : (K,) int64
        The half-edge ``3 * elem + j`` (corner j to corner j+1 of element ``elem``) of one of them, -1 for none.
    """
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 2)
    base = np.int64(max(n_nodes, 1))
    keys = np.minimum(faces[:, 0], faces[:, 1]) * base + np.maximum(faces[:, 0], faces[:, 1])
    if keys.size == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    uniq, inverse = np.unique(keys, return_inverse=True)
    uses = np.zeros(uniq.size, dtype=np.int64)
    half = np.full(uniq.size, -1, dtype=np.int64)
    on_face = np.zeros(max(n_nodes, 1), dtype=bool)
    on_face[faces.ravel()] = True
    step = 1 << 16
    for i in range(0, corners.shape[0], step):
        c = corners[i : i + step]
        flag = np.take(on_face, c)
        for j in range(3):
            cand = np.flatnonzero(flag[:, j] & flag[:, (j + 1) % 3])
            if cand.size == 0:
                continue
            a, b = c[cand, j], c[cand, (j + 1) % 3]
            k = np.minimum(a, b) * base + np.maximum(a, b)
            pos = np.minimum(np.searchsorted(uniq, k), uniq.size - 1)
            hit = uniq[pos] == k
            uses += np.bincount(pos[hit], minlength=uniq.size)
            half[pos[hit]] = 3 * (i + cand[hit]) + j  # an edge of two elements: either (the check is verify's)
    inverse = inverse.ravel()
    return uses[inverse], half[inverse]


def face_use_counts(corners: np.ndarray, faces: np.ndarray, n_nodes: int) -> np.ndarray:
    """(K,) how many triangles have each face as an edge (the ``uses`` of :func:`face_edges`)."""
    return face_edges(corners, faces, n_nodes)[0]


def checked_groups(path: str, named: list[tuple[str, np.ndarray]], corners: np.ndarray, n_nodes: int,
                   notes: list[str], what: str = "line") -> dict[str, np.ndarray]:
    """Boundary groups from (name, faces) pairs, in order (faces of a repeated name join its group): a face that
    is no edge of a triangle is an error; faces inside the domain (embedded curves) are left out with a note."""
    out: dict[str, np.ndarray] = {}
    every = [f for _, f in named]
    uses = face_use_counts(corners, np.concatenate(every) if every else np.zeros((0, 2), np.int64), n_nodes)
    start = 0
    inside = 0
    for name, faces in named:
        u = uses[start : start + len(faces)]
        start += len(faces)
        if (u == 0).any():
            a, b = faces[int(np.flatnonzero(u == 0)[0])]
            raise FormatError(path, None, f"a {what} of boundary group {name!r} (nodes {a + 1}, {b + 1}, 1-based in "
                                          "file order) is not an edge of any triangle; expected boundary faces on "
                                          "the mesh")
        if (u > 1).any():
            inside += int((u > 1).sum())
            faces = faces[u == 1]
        out[name] = np.concatenate([out[name], faces]) if name in out else faces
    if inside:
        notes.append(f"{path}: {inside} {what}(s) lie inside the domain (embedded curves); left out of the boundary "
                     "groups")
    return out


def sniff(head: bytes) -> str | None:
    """Which known format the first bytes of a file look like (None if none): to name a mismatch."""
    h = head.lstrip(b"\xef\xbb\xbf").lstrip()
    if h.startswith(b"$MeshFormat"):
        return "a Gmsh .msh file"
    if h.startswith((b"<?xml", b"<VTKFile")):
        return "an XML file (VTK .vtu?)"
    if re.match(rb"(%[^\n]*\n\s*)*NDIME\s*=", h):
        return "an SU2 file"
    if b"FoamFile" in h[:400]:
        return "an OpenFOAM file"
    if re.match(rb"\d+[ \t]+\d+([ \t]+\d+)?[ \t]*\r?\n", h):
        return "a .gri file"
    return None
