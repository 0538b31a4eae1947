"""The red-green closure: which edges local refinement splits, and which green families it removes (longest-edge
propagation, docs/reference.md [R6])."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import MeshError
from ..mesh import Mesh
from ..topology import EdgeTopology, match_faces, periodic_face_pairs
from ._patterns import RED3, RED_FACES, face_len2
from .smooth import complex_view

__all__ = ["Families", "closure", "families", "periodic_partners"]


@dataclass(frozen=True, eq=False)
class Families:
    """The green families of a mesh and the red children their parents would have ("cells").

    Edge ids are in the extended space of the closure: the E edges of the mesh, then 3 inner edges per family
    (edge ``E + 3 f + v``: between the midpoints of family f's parent, parallel to its face v), then one edge
    that is never split (``dummy``: a half of a parent face that is not split yet, so not an edge this round).
    """

    parents: np.ndarray        # (F, 3) corner nodes of the parents
    pmids: np.ndarray          # (F, 3) midpoint node of parent face i, or -1
    parent_edges: np.ndarray   # (F, 3) mesh edge of parent face i where it is not split (-1 where it is)
    cell_edges: np.ndarray     # (F, 4, 3) extended edge of face j of red child c
    cell_longest: np.ndarray   # (F, 4) extended edge of each red child's longest face
    cell_len2: np.ndarray      # (F, 4, 3) squared face lengths of the red children (unsplit faces: straight)
    dummy: int

    @property
    def n(self) -> int:
        return self.parents.shape[0]


def families(topo: EdgeTopology, x: np.ndarray, parents: np.ndarray, pmids: np.ndarray, n_nodes: int) -> Families:
    """The :class:`Families` of a green record (``parents``, ``pmids``: (F, 3) corners and face midpoints, -1
    for none) on a mesh's edges ``topo`` and nodes ``x``; a MeshError where the record does not fit."""
    f = parents.shape[0]
    e = topo.n_edges
    faces = np.stack([parents[:, [1, 2]], parents[:, [2, 0]], parents[:, [0, 1]]], axis=1)  # (F, 3, 2)
    parent_edges = match_faces(topo, faces.reshape(-1, 2), n_nodes).reshape(f, 3)
    if f and not np.array_equal(parent_edges >= 0, pmids < 0):
        raise MeshError("the green-closure record does not match the mesh (a parent face is neither an edge "
                        "nor split)")
    dummy = e + 3 * f
    cell_edges = np.empty((f, 4, 3), dtype=np.int64)
    fam = np.arange(f, dtype=np.int64)
    for c in range(4):
        for j, (kind, i, s) in enumerate(RED_FACES[c]):
            if kind == 1:
                cell_edges[:, c, j] = e + 3 * fam + i
            else:
                half = match_faces(topo, np.stack([parents[:, s], pmids[:, i]], axis=1), n_nodes)
                split = pmids[:, i] >= 0
                if (half[split] < 0).any():
                    raise MeshError("the green-closure record does not match the mesh (half of a split parent "
                                    "face is not an edge)")
                cell_edges[:, c, j] = np.where(split, half, dummy)
    xm = np.where((pmids >= 0)[..., None], x[np.maximum(pmids, 0)], 0.5 * (x[faces[..., 0]] + x[faces[..., 1]]))
    six = np.concatenate([x[parents], xm], axis=1)  # (F, 6, 2)
    len2 = face_len2(six[:, RED3].reshape(-1, 3, 2)).reshape(f, 4, 3)
    longest = np.take_along_axis(cell_edges, np.argmax(len2, axis=2)[..., None], axis=2)[..., 0]
    return Families(parents, pmids, parent_edges, cell_edges, longest, len2, dummy)


def periodic_partners(mesh: Mesh, topo: EdgeTopology) -> np.ndarray | None:
    """(E,) int64: the periodic partner edge of each one-sided edge (-1: none), or None without periodic pairs.

    Partners are found as the connectivity finds periodic faces: through the images of the edge's two nodes in
    a periodic group (:func:`~airfoilmesh.topology.periodic_face_pairs`), by topology, never by coordinates.
    """
    if not mesh.periodic:
        return None
    one = np.flatnonzero(topo.second < 0)
    left, right, _ = periodic_face_pairs(mesh, topo, one)
    a, b = topo.he_edge[left], topo.he_edge[right]
    partner = np.full(topo.n_edges, -1, dtype=np.int64)
    partner[a] = b
    partner[b] = a
    return partner


def _unique_small(ids: np.ndarray, scratch: np.ndarray) -> np.ndarray:
    """Sorted unique ids, through a boolean scratch array (all False, left so) when there are many."""
    if ids.size * 32 < scratch.size:
        return np.unique(ids)
    scratch[ids] = True
    out = np.flatnonzero(scratch)
    scratch[out] = False
    return out


def _elements_on(topo: EdgeTopology, ids: np.ndarray, scratch: np.ndarray) -> np.ndarray:
    """The elements on edges ``ids``, sorted and unique (``scratch``: all False, (M,) bool, left so)."""
    a = topo.first[ids] // 3
    s = topo.second[ids]
    b = s[s >= 0] // 3
    if (a.size + b.size) * 32 < scratch.size:
        return np.unique(np.concatenate([a, b]))
    scratch[a] = True
    scratch[b] = True
    out = np.flatnonzero(scratch)
    scratch[out] = False
    return out


def _longest_faces(x: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """(K,) local index of the longest face of each triangle (ties: the lower index)."""
    p = np.take(complex_view(x), corners)
    d = p[:, [2, 0, 1]] - p[:, [1, 2, 0]]  # face i: from corner i+1 to corner i+2
    l0, l1, l2 = (d[:, i].real ** 2 + d[:, i].imag ** 2 for i in range(3))
    return np.where(l0 >= np.maximum(l1, l2), 0, np.where(l1 >= l2, 1, 2))


def closure(topo: EdgeTopology, x: np.ndarray, corners: np.ndarray, marked: np.ndarray, green: np.ndarray,
             fam: Families, partner: np.ndarray | None, short: np.ndarray | None = None):
    """The edges to split and the green families to remove (``docs/design/refinement.md``, "The closure").

    Every edge of a marked element is split (a marked green element removes its family instead); a green
    element with a split edge removes its family, whose parent's unsplit faces are then split; every element
    or red child of a removed family with a split edge has its longest edge split; a split periodic edge splits
    its partner. Iterated over the front of newly split edges until nothing changes. ``short`` (M,) int64: the
    shortest edge of each thin element of a layer mesh (-1: not thin), which is bisected across it alone, and
    refined red when another of its edges is split (``docs/design/refinement.md``, "Layer meshes").

    Returns
    -------
    split : (E + 3 F + 1,) bool over the extended edges (see :class:`Families`)
    dissolved : (F,) bool
    """
    ee = topo.elem_edges
    m, e, f = ee.shape[0], topo.n_edges, fam.n
    member = green >= 0
    split = np.zeros(fam.dummy + 1, dtype=bool)
    dissolved = np.zeros(f, dtype=bool)
    longest = np.full(m, -1, dtype=np.int64)  # the longest edge of each element, found when first needed
    scratch = np.zeros(m, dtype=bool)
    scratch_e = np.zeros(split.size, dtype=bool)
    new_e = ee[marked & ~member].ravel()
    new_f = np.unique(green[marked & member])
    while new_e.size or new_f.size:
        if new_f.size:
            dissolved[new_f] = True
            pe = fam.parent_edges[new_f].ravel()
            new_e = np.concatenate([new_e, pe[pe >= 0]])
        if partner is not None and new_e.size:
            p = partner[new_e[new_e < e]]
            new_e = np.concatenate([new_e, p[p >= 0]])
        new_e = _unique_small(new_e[~split[new_e]], scratch_e)  # (an edge of two marked elements comes twice)
        split[new_e] = True
        around = _elements_on(topo, new_e[new_e < e], scratch)
        is_member = member[around]
        rows = around[~is_member]
        thin_red = np.zeros(0, dtype=np.int64)
        if short is not None:
            s_row = short[rows]
            thin = s_row >= 0
            t_rows, t_short = rows[thin], s_row[thin]
            t_edges = ee[t_rows]
            thin_red = t_edges[(split[t_edges] & (t_edges != t_short[:, None])).any(axis=1)].ravel()
            rows = rows[~thin]
        hit = green[around[is_member]]
        inner = new_e[(new_e >= e) & (new_e < fam.dummy)]
        check = np.concatenate([hit[dissolved[hit]], (inner - e) // 3, new_f])
        new_f = np.unique(hit[~dissolved[hit]])

        # Elements with a split edge (all of ``rows``: they are on the edges just split): their longest edge too.
        unknown = rows[longest[rows] < 0]
        if unknown.size:
            longest[unknown] = np.take(ee.ravel(), 3 * unknown + _longest_faces(x, corners[unknown]))
        lo = longest[rows]
        need = [lo[~split[lo]], thin_red[~split[thin_red]]]
        # Red children of removed families with a split edge: the same (a half face not yet an edge excepted).
        if check.size:
            fams = np.unique(check)
            ce = fam.cell_edges[fams].reshape(-1, 3)
            lo = fam.cell_longest[fams].ravel()[split[ce].any(axis=1)]
            need.append(lo[~split[lo] & (lo != fam.dummy)])
        new_e = np.concatenate(need)
    return split, dissolved
