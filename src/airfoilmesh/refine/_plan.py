"""The refinement plan: the refined corner mesh made from the closure's split edges and removed families, with
each child's parent and reference triangle, before snapping and smoothing."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..mesh import Mesh
from ..topology import EdgeTopology, blocks, extend_periodic, match_faces
from ._closure import Families
from ._patterns import (
    N_PATTERN_REFS,
    RED,
    RED3,
    RED_CODES,
    REF6,
    REF_TABLE,
    children,
    face_len2,
    pattern_rows,
    reference_coordinates,
)
from .layers import LayerRefinement, thin_edges
from .smooth import complex_view

__all__ = ["NO_RECORD", "Plan", "make_plan", "split_boundaries", "uniform_parts", "uniform_plan"]

# The empty green record: (green (M,), parents (F, 3), midpoints (F, 3)) for no element and no family.
NO_RECORD = (np.zeros(0, dtype=np.int64), np.zeros((0, 3), dtype=np.int64), np.zeros((0, 3), dtype=np.int64))


@dataclass(eq=False)
class Plan:
    """A refinement made on the corners, before snapping and smoothing (shared with the curved path)."""

    base: Mesh                      # the input, order 1 (corners)
    topo: EdgeTopology              # its edges
    corners: np.ndarray             # (M', 3) the output elements
    x: np.ndarray                   # (N', 2) all nodes; the new ones at the straight midpoints
    boundaries: dict                # name -> (K', 2) split faces
    face_mid: dict                  # name -> (K,) new node on each input face, or -1
    periodic: list                  # periodic groups with the new midpoints paired
    mid_of_edge: np.ndarray         # (E,) new node on each input edge, or -1
    green: np.ndarray               # (M',) the output's green record
    green_parents: np.ndarray
    green_midpoints: np.ndarray
    new_families: int               # the families from this refinement are the last ``new_families``
    parent: np.ndarray              # (M',) input element of each output element
    ref_table: np.ndarray           # (T, 3, 2) reference triangles
    ref_code: np.ndarray            # (M',) row of ref_table of each output element
    touched: np.ndarray             # (K,) output elements with a new node
    inner: np.ndarray               # new nodes inside the domain (smoothed)
    marked: int
    split_edges: int
    uniform: bool = False           # every element red, child k of element e at 4 e + k
    touched_corners: np.ndarray | None = None  # (K, 3) corners of ``touched``, when the plan made them
    # (R, 3) the members (input elements) of the family of each child of a removed family, repeated to 3: row r
    # for the child of ``ref_code`` N_PATTERN_REFS + r (the curved path maps its nodes through them).
    family_members: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), dtype=np.int64))
    layers: LayerRefinement | None = None      # a layer mesh's quads, centres and stacks (set by the caller)

    def corners_of_touched(self) -> np.ndarray:
        """(K, 3) corners of the ``touched`` elements."""
        return self.corners[self.touched] if self.touched_corners is None else self.touched_corners

    @property
    def n_old(self) -> int:
        return self.base.n_nodes

    @property
    def parent_ref(self) -> np.ndarray:
        return np.take(self.ref_table, self.ref_code, axis=0)

    def new_family_records(self) -> tuple[np.ndarray, np.ndarray]:
        """Parents (F, 3) and midpoints (F, 3) of the green families this refinement made (the last ones of the
        record)."""
        k = len(self.green_parents) - self.new_families
        return self.green_parents[k:], self.green_midpoints[k:]


def _midpoints(topo: EdgeTopology, ids: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
    """``out`` (K, 2) = the midpoints ``0.5 (x[a] + x[b])`` of edges ``ids`` (a, b their nodes)."""
    a, b = np.divmod(topo.keys[ids], np.int64(max(topo.n_nodes, 1)))
    cv = complex_view(x)
    s = np.take(cv, a)
    s += np.take(cv, b)
    np.multiply(s.view(np.float64).reshape(-1, 2), 0.5, out=out)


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


def split_boundaries(mesh: Mesh, topo: EdgeTopology, mid_of_edge: np.ndarray):
    """The boundary groups with their split faces, the new node on each input face (-1: none) per group, and
    the periodic groups with the new midpoints paired (``mid_of_edge``: (E,) new node on each edge, or -1)."""
    boundaries, face_mid = {}, {}
    for name, faces in mesh.boundaries.items():
        ids = match_faces(topo, faces, mesh.n_nodes)
        mid = np.where(ids >= 0, mid_of_edge[np.maximum(ids, 0)], -1)
        boundaries[name] = _split_faces(faces, mid)
        face_mid[name] = mid
    periodic = []
    if mesh.periodic:  # a split edge's midpoint is paired with its image edge's midpoint, when that is split too
        periodic = extend_periodic(mesh.periodic, topo, mid_of_edge >= 0,
                                   lambda e1, e2, same: np.stack([mid_of_edge[e1], mid_of_edge[e2]], axis=1))
    return boundaries, face_mid, periodic


def _owners(x: np.ndarray, corners: np.ndarray, members: np.ndarray, kids: np.ndarray) -> np.ndarray:
    """For children of removed families: the member (input element) holding each child's centroid.

    members : (K, 3) the candidate input elements of each child (its family's members, repeated to 3)
    kids : (K, 3) the child's corner nodes
    """
    k = kids.shape[0]
    tri = x[corners[members]]                                       # (K, 3 members, 3 corners, 2)
    centroid = np.repeat(x[kids].mean(axis=1), 3, axis=0)[:, None]  # (3K, 1, 2)
    c = reference_coordinates(tri.reshape(-1, 3, 2), centroid).reshape(k, 3, 2)
    inside = np.minimum(np.minimum(c[..., 0], c[..., 1]), 1.0 - c[..., 0] - c[..., 1])
    return members[np.arange(k), np.argmax(inside, axis=1)]


def _family_refs(six_p: np.ndarray, owner_corners: np.ndarray, red_row: np.ndarray, code: np.ndarray) -> np.ndarray:
    """The parent-reference corners of children of removed families, exact: as the refinement placed them.

    Each child is a pattern child (``code``, a row of ``REF_TABLE``) of red child ``red_row % 4`` of the
    family triangle ``six_p[red_row // 4]`` (its corners and face midpoints, slots 0-5); its owner (a member of
    the family, ``owner_corners``) is a triangle of slots of the same family. Both are placed in the family
    triangle's reference frame where refinement put them, its midpoints at the middle of its faces (wherever
    smoothing or snapping has moved them since), and the child is expressed in the owner's frame: products and
    quotients of multiples of 1/4 by areas 1/4, 1/2 or 1 (a member is a quarter or a half of the family
    triangle), so every value is exact.

    six_p : (F, 6) nodes of the families' slots; owner_corners : (K, 3); red_row : (K,); code : (K,)
    """
    r = REF6[RED3[red_row % 4]]                    # (K, 3, 2) the red child in the family triangle
    c = np.take(REF_TABLE, code, axis=0)            # (K, 3, 2) the child in the red child
    kid = r[:, None, 0] + c[..., :1] * (r[:, None, 1] - r[:, None, 0]) + c[..., 1:] * (r[:, None, 2] - r[:, None, 0])
    slot = np.argmax(owner_corners[:, :, None] == six_p[red_row // 4][:, None, :], axis=2)
    return reference_coordinates(REF6[slot], kid)


def make_plan(base: Mesh, topo: EdgeTopology, split: np.ndarray, dissolved: np.ndarray, green: np.ndarray,
          fam: Families, marked: int, forget: np.ndarray | None = None) -> Plan:
    """Build the refined corner mesh from the closure's split edges and removed families (``dissolved``: their
    parents refined red); families in ``forget`` are dropped from the record, their members refined alone. The
    bisected triangles of a layer mesh's quads and its thin triangles make no family (their children are split
    again as triangles: ``docs/design/refinement.md``, "Layer meshes")."""
    n, m, e = base.n_nodes, base.n_elements, topo.n_edges
    corners, ee, x = base.corners, topo.elem_edges, base.nodes
    split_ids = np.flatnonzero(split[:e])
    ns = split_ids.size
    mid_of_edge = np.full(e, -1, dtype=np.int64)
    mid_of_edge[split_ids] = n + np.arange(ns, dtype=np.int64)
    inner_split = np.flatnonzero(split[e:fam.dummy])  # inner edges of removed families' parents
    nv = inner_split.size
    mid_of_inner = np.full(3 * fam.n, -1, dtype=np.int64)
    mid_of_inner[inner_split] = n + ns + np.arange(nv, dtype=np.int64)

    # Removed families: their parents' six slots (the midpoints of the faces split now are new nodes).
    fam_ids = np.flatnonzero(dissolved)
    p = fam.parents[fam_ids]
    pm = np.where(fam.pmids[fam_ids] >= 0, fam.pmids[fam_ids], mid_of_edge[np.maximum(fam.parent_edges[fam_ids], 0)])
    new_x = np.empty((n + ns + nv, 2))
    new_x[:n] = x
    _midpoints(topo, split_ids, x, new_x[n:n + ns])
    if nv:
        f_of, v = np.divmod(inner_split, 3)
        pos = np.searchsorted(fam_ids, f_of)
        a, b = pm[pos, (v + 1) % 3], pm[pos, (v + 2) % 3]  # the inner edge parallel to face v joins these
        new_x[n + ns:] = 0.5 * (new_x[a] + new_x[b])

    member = green >= 0
    gone = np.zeros(m, dtype=bool)
    gone[member] = dissolved[green[member]]
    sp = split[ee]
    rows = np.flatnonzero((sp[:, 0] | sp[:, 1] | sp[:, 2]) & ~gone)
    row_corners, row_mids = corners[rows], mid_of_edge[ee[rows]]
    six_w, mask_w, first_w = pattern_rows(row_corners, row_mids, lambda r: face_len2(x[row_corners[r]]))
    counts_w, kids_w, code_w = children(six_w, mask_w, first_w)

    # The red children of removed families' parents, closed where their faces are split.
    six_p = np.concatenate([p, pm], axis=1)
    red_rows = six_p[:, RED].reshape(-1, 3)
    ce = fam.cell_edges[fam_ids].reshape(-1, 3)
    is_inner = (ce >= e) & (ce < fam.dummy)
    cmid = np.where(ce < e, mid_of_edge[np.minimum(ce, e - 1)] if e else -1, -1)
    cmid[is_inner] = mid_of_inner[ce[is_inner] - e]
    six_r, mask_r, first_r = pattern_rows(red_rows, cmid, lambda r: fam.cell_len2[fam_ids].reshape(-1, 3)[r])
    counts_r, kids_r, code_r = children(six_r, mask_r, first_r)
    fam_counts = counts_r.reshape(-1, 4).sum(axis=1)

    # Placement: an element that is not split keeps its index. The first child of a split element takes
    # its index, the others are appended; a removed family's children fill its members' indices first.
    first_kid = (code_w & 3) == 0  # child j has code 4 p + j
    dest_w = np.empty(kids_w.shape[0], dtype=np.int64)
    dest_w[first_kid] = rows
    extra_w = np.count_nonzero(~first_kid)
    dest_w[~first_kid] = m + np.arange(extra_w)
    gone_idx = np.flatnonzero(gone)
    slots = gone_idx[np.argsort(green[gone_idx], kind="stable")]  # members grouped by family, in `fam_ids` order
    n_slots = np.bincount(green[gone_idx], minlength=fam.n)[fam_ids]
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
    touched_corners = np.concatenate([kids_w, kids_r])

    # Provenance: an input element's children by their pattern; a removed family's by the member holding them.
    parent = np.empty(total, dtype=np.int64)
    parent[:m] = np.arange(m)
    code = np.zeros(total, dtype=np.int64)
    parent[dest_w] = np.repeat(rows, counts_w)
    code[dest_w] = code_w
    table = REF_TABLE
    kid_members = np.zeros((0, 3), dtype=np.int64)
    if kids_r.shape[0]:
        start = np.cumsum(n_slots) - n_slots
        members = slots[start[:, None] + np.minimum(np.arange(3), n_slots[:, None] - 1)]  # (F_d, 3)
        kid_members = np.repeat(members, fam_counts, axis=0)
        owner = _owners(new_x, corners, kid_members, kids_r)
        parent[dest_r] = owner
        code[dest_r] = N_PATTERN_REFS + np.arange(kids_r.shape[0])
        red_row = np.repeat(np.arange(counts_r.size), counts_r)
        table = np.concatenate([REF_TABLE, _family_refs(six_p, corners[owner], red_row, code_r)])

    # The green record of the output: kept families, then the new ones.
    kept = np.flatnonzero(~dissolved if forget is None else ~dissolved & ~forget)
    renum = np.full(fam.n + 1, -1, dtype=np.int64)  # the last entry maps "no family" to -1
    renum[kept] = np.arange(kept.size)
    out_green = np.empty(total, dtype=np.int64)
    out_green[:m] = renum[green]
    gw = np.flatnonzero((counts_w == 2) | (counts_w == 3))
    if base.quads.size:  # a layer mesh: its quads' triangles and thin triangles make no family
        layer = thin_edges(base, topo) >= 0
        layer[base.quads.ravel()] = True
        gw = gw[~layer[rows[gw]]]
    fam_w = np.full(rows.size, -1, dtype=np.int64)
    fam_w[gw] = kept.size + np.arange(gw.size)
    gr = np.flatnonzero((counts_r == 2) | (counts_r == 3))
    fam_r = np.full(red_rows.shape[0], -1, dtype=np.int64)
    fam_r[gr] = kept.size + gw.size + np.arange(gr.size)
    out_green[dest_w] = np.repeat(fam_w, counts_w)
    out_green[dest_r] = np.repeat(fam_r, counts_r)
    out_parents = np.concatenate([fam.parents[kept], row_corners[gw], red_rows[gr]])
    out_pmids = np.concatenate([fam.pmids[kept], row_mids[gw], cmid[gr]])

    boundaries, face_mid, periodic = split_boundaries(base, topo, mid_of_edge)
    inner = np.concatenate([n + np.flatnonzero(topo.second[split_ids] >= 0), n + ns + np.arange(nv)])
    return Plan(base, topo, elements, new_x, boundaries, face_mid, periodic, mid_of_edge, out_green,
                 out_parents, out_pmids, gw.size + gr.size, parent, table, code, touched, inner, marked,
                 ns + nv, touched_corners=touched_corners, family_members=kid_members)


def uniform_parts(mesh: Mesh, topo: EdgeTopology):
    """The red refinement of every element: nodes (N + E, 2) and elements (4 M, 3)."""
    n, m = mesh.n_nodes, mesh.n_elements
    corners = mesh.corners
    new_x = np.empty((n + topo.n_edges, 2))
    new_x[:n] = mesh.nodes
    for i, j in blocks(topo.n_edges, 4):  # midpoints; block by block, no edge-sized temporaries
        a, b = np.divmod(topo.keys[i:j], max(n, 1))  # the edge's nodes
        np.add(np.take(mesh.nodes, a, axis=0), np.take(mesh.nodes, b, axis=0), out=new_x[n + i : n + j])
    new_x[n:] *= 0.5
    elements = np.empty((4 * m, 3), dtype=np.int64)
    ee = topo.elem_edges
    for i, j in blocks(m):
        six = np.concatenate([corners[i:j], ee[i:j] + n], axis=1)  # corners, then the midpoints of faces 0-2
        elements[4 * i : 4 * j] = np.take(six, RED, axis=1).reshape(-1, 3)
    return new_x, elements


def uniform_plan(base: Mesh, topo: EdgeTopology) -> Plan:
    """The plan of the red refinement of every element (:func:`uniform_parts`)."""
    n, m, e = base.n_nodes, base.n_elements, topo.n_edges
    new_x, elements = uniform_parts(base, topo)
    mid_of_edge = n + np.arange(e, dtype=np.int64)
    boundaries, face_mid, periodic = split_boundaries(base, topo, mid_of_edge)
    return Plan(base, topo, elements, new_x, boundaries, face_mid, periodic, mid_of_edge,
                 np.full(4 * m, -1, dtype=np.int64), *NO_RECORD[1:], 0, np.repeat(np.arange(m), 4), REF_TABLE,
                 np.tile(RED_CODES, m), np.arange(4 * m), n + np.flatnonzero(topo.second >= 0), m, e,
                 uniform=True)
