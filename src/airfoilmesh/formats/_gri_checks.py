"""The mesh a ``.gri`` file describes, checked: node ranges, orientation, edges, boundary and periodic groups."""

from __future__ import annotations

import numpy as np

from ..errors import quote
from ..mesh import Mesh, corner_columns, periodic_mismatch
from ..topology import blocks, coordinate_scale, edge_topology, match_faces, periodic_face_pairs
from ._gri_lines import GriReader, first_true, plural
from .common import DEGENERATE, face_node_columns, unused_nodes
from .nodeorder import reflect_permutation

__all__ = ["build_mesh", "group_names"]

def _check_range(r: GriReader, arr: np.ndarray, k0: int, n_node: int, what: str) -> None:
    if arr.size == 0 or (arr.min() >= 1 and arr.max() <= n_node):
        return
    bad = (arr < 1) | (arr > n_node)
    row = first_true(bad.any(axis=1))
    r.strict_line(k0 + row, np.int64, what)  # a lone sign or a number too large is named as such
    value = int(arr[row][bad[row]][0])
    r.fail(k0 + row, f"{what} refers to node {value}; expected 1..nNode = {n_node}")


def _orientation(z: np.ndarray, c: np.ndarray, tiny2: float):
    """Which corner triangles ``c`` are clockwise, which are degenerate (area tiny against the size, or twice
    the area below ``tiny2``), and which of their half-edges run to a higher node (``up``, (M, 3)), block by
    block (no mesh-sized float temporaries); ``z`` the nodes as complex numbers x + iy (one gather a corner)."""
    cw = np.empty(c.shape[0], dtype=bool)
    degenerate = np.empty(c.shape[0], dtype=bool)
    up = np.empty(c.shape, dtype=bool)
    for i, j in blocks(c.shape[0]):
        ct = c[i:j].T
        for k in range(3):
            np.less(ct[k], ct[(k + 1) % 3], out=up[i:j, k])
        p = np.take(z, ct)  # (3, B)
        d1, d2 = p[1] - p[0], p[2] - p[0]
        dx1, dy1, dx2, dy2 = d1.real, d1.imag, d2.real, d2.imag
        area2 = dx1 * dy2 - dy1 * dx2
        size2 = np.maximum(dx1 * dx1 + dy1 * dy1, dx2 * dx2 + dy2 * dy2)
        size = np.abs(area2)
        np.less_equal(size, DEGENERATE * size2, out=degenerate[i:j])
        degenerate[i:j] |= size < tiny2
        np.less(area2, 0, out=cw[i:j])
    return cw, degenerate, up


def group_names(titles: list[str]) -> tuple[list[str], list[tuple[str, str]]]:
    """Unique names for the boundary groups' titles, in order: a title met again becomes TITLE_2, TITLE_3, ...
    (the first name not taken). Linear: each title remembers where its search for a free suffix stopped.

    Returns the names and the (title, new name) of every renamed group.
    """
    taken: set[str] = set()
    next_suffix: dict[str, int] = {}
    names, renamed = [], []
    for title in titles:
        name = title
        if title in taken:
            n = next_suffix.get(title, 2)
            while f"{title}_{n}" in taken:
                n += 1
            next_suffix[title] = n + 1
            name = f"{title}_{n}"
            renamed.append((title, name))
        taken.add(name)
        names.append(name)
    return names, renamed


def _renamed_note(path: str, renamed: list[tuple[str, str]]) -> str:
    """One line for all the renamed groups."""
    title = renamed[0][0]
    mine = [name for t, name in renamed if t == title]
    if len(renamed) == 1:
        return f"{path}: boundary group title {quote(title)} repeats; kept as {quote(mine[0])}"
    names = quote(mine[0]) if len(mine) == 1 else f"{quote(mine[0])} ... {quote(mine[-1])}"
    others = len({t for t, _ in renamed}) - 1
    more = f"; {others} other title(s) repeat too" if others else ""
    return (f"{path}: {len(renamed)} boundary groups repeat an earlier title and were renamed: {quote(title)} "
            f"repeats {len(mine)} time(s), kept as {names}{more}")


def build_mesh(r: GriReader, nodes, groups, elem_groups, periodic) -> Mesh:
    n_node = nodes.shape[0]
    every = np.concatenate([faces.ravel() for _, faces, _, _ in groups]) if groups else np.zeros(0, np.int64)
    if every.size and (every.min() < 1 or every.max() > n_node):  # one check for all the groups
        for title, faces, k0, _ in groups:
            _check_range(r, faces, k0, n_node, f"boundary face of group {quote(title)}")
    del every
    for elems, order, k0 in elem_groups:
        _check_range(r, elems, k0, n_node, f"order-{order} element")
    for _kind, pairs, k0 in periodic:
        _check_range(r, pairs, k0, n_node, "periodic node pair")

    # 0-based from here on (the parsed arrays are ours to change)
    for e, _, _ in elem_groups:
        e -= 1
    n_flipped = 0
    fixed = []
    scale = coordinate_scale(nodes)
    z = (nodes / scale).view(np.complex128).ravel()  # exact: a power of two
    tiny2 = 2 * np.finfo(np.float64).tiny / scale / scale  # twice the smallest normal area, in scaled units
    for e, q, k0 in elem_groups:
        if q == 1:
            rep = (e[:, 0] == e[:, 1]) | (e[:, 1] == e[:, 2]) | (e[:, 0] == e[:, 2])
        else:
            s_ = np.sort(e, axis=1)
            rep = (s_[:, 1:] == s_[:, :-1]).any(axis=1)
        if rep.any():
            i = first_true(rep)
            vals, counts = np.unique(e[i], return_counts=True)
            r.fail(k0 + i, f"element lists node {int(vals[counts > 1][0]) + 1} twice; expected distinct nodes")
        c = e if q == 1 else np.ascontiguousarray(e[:, list(corner_columns(q))])
        # Orientation: reorient clockwise elements, reject degenerate ones.
        cw, degenerate, up = _orientation(z, c, tiny2)
        if degenerate.any():
            i = first_true(degenerate)
            _, deg_alone, _ = _orientation(z, c[i : i + 1], 0.0)
            if deg_alone[0]:
                r.fail(k0 + i, f"element has zero area (corners {(c[i] + 1).tolist()}); expected a proper triangle")
            r.fail(k0 + i, f"element (corners {(c[i] + 1).tolist()}) has an area below the smallest float64 "
                           f"(coordinates of magnitude {scale:.1e}); expected an area float64 can represent")
        if cw.any():
            n_flipped += int(cw.sum())
            e[cw] = e[cw][:, reflect_permutation(q)]
            if q > 1:
                c[cw] = c[cw][:, [0, 2, 1]]
            up[cw] = ~up[cw][:, ::-1]  # corners (0, 2, 1): half-edges 2->1, 1->0, 0->2 reversed
        fixed.append((e, q, k0, c, cw, up))
    del z
    for e, q, k0, *_ in fixed:
        if q > 1:
            _check_curved(r, nodes, e, q, k0)
    if n_flipped:
        r.notes.append(f"{r.path}: {n_flipped} clockwise element(s) reoriented counter-clockwise")

    corners = fixed[0][3] if len(fixed) == 1 else np.concatenate([f[3] for f in fixed])
    group_start = np.cumsum([0] + [len(f[0]) for f in fixed])

    def where(elem: int) -> tuple[int, bool]:
        """Line index of an element, and whether the reader reoriented it."""
        g = int(np.searchsorted(group_start, elem, side="right") - 1)
        i = elem - int(group_start[g])
        return fixed[g][2] + i, bool(fixed[g][4][i])

    topo = edge_topology(corners, n_node)

    over = topo.edge_count > 2
    if over.any():
        edge = first_true(over)
        elems = np.flatnonzero(topo.he_edge == edge) // 3
        a, b = divmod(int(topo.keys[edge]), n_node)
        listed = ", ".join(str(x + 1) for x in elems[:6]) + (", ..." if elems.size > 6 else "")
        r.fail(where(int(elems[-1]))[0], f"edge ({a + 1}, {b + 1}) is shared by {elems.size} elements ({listed}); "
                                         "expected at most 2")
    _check_folds(r, topo, fixed[0][5] if len(fixed) == 1 else np.concatenate([f[5] for f in fixed]), where)

    def edge_nodes(elem: np.ndarray, j: np.ndarray, width: int) -> np.ndarray:
        """(K, width) nodes along edge j (corner j to j+1) of each element, -1 where its order is not width - 1."""
        out = np.full((elem.size, width), -1, dtype=np.int64)
        for g, (e, q, *_) in enumerate(fixed):
            sel = np.flatnonzero((elem >= group_start[g]) & (elem < group_start[g + 1])) if q == width - 1 else []
            if len(sel):
                out[sel] = e[(elem[sel] - group_start[g])[:, None], face_node_columns(q)[j[sel]]]
        return out

    for q in sorted({q for _, q, *_ in fixed if q > 1}):
        _check_shared_edge_nodes(r, topo, fixed, group_start, q, where)
    boundaries, ids = _boundary_groups(r, groups, topo, n_node, edge_nodes)
    claimed = np.zeros(topo.n_edges, dtype=bool)
    claimed[ids] = True

    periodic_nodes = np.zeros(n_node, dtype=bool)
    for _, pairs, _ in periodic:
        periodic_nodes[(pairs - 1).ravel()] = True
    missing = np.flatnonzero((topo.second < 0) & ~claimed)
    a, b = np.divmod(topo.keys[missing], n_node)
    on_periodic = periodic_nodes[a] & periodic_nodes[b]
    loose = missing[~on_periodic]
    if loose.size:
        _no_group(r, topo, where, loose, "in no boundary group; expected every boundary edge in a group")
    _check_periodic(r, nodes, periodic)
    periodic_edges = missing[on_periodic]  # to be paired as interior faces

    n_unused = unused_nodes(n_node, [f[0] for f in fixed])
    if n_unused:
        r.notes.append(f"{r.path}: {n_unused} node(s) are used by no element (kept)")

    elements = [f[0] for f in fixed]
    for a in [nodes, *elements]:
        a.flags.writeable = False  # handed over to the Mesh without another copy
    mesh = Mesh(nodes, elements[0] if len(elements) == 1 else elements, boundaries,
                [(kind, pairs - 1) for kind, pairs, _ in periodic])
    if periodic_edges.size:
        # Paired among all boundary edges, as connectivity pairs them: the partner may be listed in a group.
        one_sided = np.flatnonzero(topo.second < 0)
        _, _, unpaired = periodic_face_pairs(mesh, topo, one_sided, translated_only=True)
        alone = np.intersect1d(periodic_edges, unpaired)
        if alone.size:
            _no_group(r, topo, where, alone, "in no boundary group, and no Translational periodic group pairs it "
                                             "with one other such edge; expected every boundary edge in a group "
                                             "or paired by a translation (a Rotational group's faces belong in "
                                             "boundary groups)")
    mesh.cached("edges", lambda: topo)  # the same corners, so the edges found here serve connectivity() too
    mesh.cached("reoriented_elements", lambda: n_flipped)
    return mesh


def _check_curved(r: GriReader, nodes: np.ndarray, e: np.ndarray, q: int, k0: int) -> None:
    """Reject an order-q element whose det J is not certified positive everywhere (the Bernstein bound of
    :func:`airfoilmesh.highorder.jacobian_bounds`): its corners may be counter-clockwise while a moved edge or
    interior node turns part of it inside out, which no check of the corners sees."""
    from ..highorder import jacobian_bounds

    bounds = jacobian_bounds(nodes[e])
    bad = ~bounds.certified
    if bad.any():
        i = first_true(bad)
        what = ("is inverted inside: its Jacobian determinant is negative somewhere" if bounds.inverted[i] else
                "has a Jacobian determinant that cannot be certified positive everywhere")
        r.fail(k0 + i, f"order-{q} element {what} (certified lower bound {bounds.lower[i]:.3e}); expected a valid "
                       "curved element (det J > 0)")


def _no_group(r: GriReader, topo, where, edges: np.ndarray, problem: str):
    edge = int(edges[0])
    a, b = divmod(int(topo.keys[edge]), topo.n_nodes)
    elem = int(topo.first[edge] // 3)
    r.fail(where(elem)[0], f"edge ({a + 1}, {b + 1}) of element {elem + 1} is on the mesh boundary, {problem} "
                           f"({plural(edges.size, 'such edge')})")


def _check_folds(r: GriReader, topo, up: np.ndarray, where) -> None:
    """After reorientation the two elements of an interior edge must run along it in opposite directions
    (``up`` (M, 3): half-edge 3e+j runs to a higher node; a small array to gather from); the same direction
    puts both on one side of it: the mesh folds over itself (a node moved across an edge), though each element
    on its own is a proper counter-clockwise triangle."""
    up = up.ravel()
    for i, j in blocks(topo.n_edges, 4):
        second = topo.second[i:j]
        same = np.take(up, topo.first[i:j]) == np.take(up, second, mode="wrap")
        same &= second >= 0
        if same.any():
            edge = i + first_true(same)
            a, b = divmod(int(topo.keys[edge]), topo.n_nodes)
            e1, e2 = int(topo.first[edge] // 3), int(topo.second[edge] // 3)
            (k1, flip1), (k2, flip2) = where(e1), where(e2)
            blamed = k1 if flip1 and not flip2 else k2
            r.fail(blamed, f"elements {e1 + 1} (line {r.lines.number(k1)}) and {e2 + 1} (line "
                           f"{r.lines.number(k2)}) lie on the same side of their common edge ({a + 1}, {b + 1}), "
                           "so the mesh folds over itself; expected the two elements of an edge on its two sides")


def _check_shared_edge_nodes(r: GriReader, topo, fixed, group_start: np.ndarray, q: int, where) -> None:
    """The two order-q elements of an interior edge list the same nodes along it (each in its own direction, so
    one reversed): else their curved edges need not meet, and the mesh has a gap or an overlap there that no
    element's own check sees (a curved element next to one of another order is not compared). The corners agree
    by construction: only the q - 1 inner nodes are gathered, from each group's flat array."""
    cols = face_node_columns(q)[:, 1:-1]  # (3, q-1): the inner nodes of the edge from corner j to corner j+1

    def inner_nodes(h: np.ndarray) -> np.ndarray:
        out = np.full((h.size, q - 1), -1, dtype=np.int64)
        elem = h // 3
        for g, (e, order, *_) in enumerate(fixed):
            if order == q:
                sel = np.flatnonzero((elem >= group_start[g]) & (elem < group_start[g + 1]))
                out[sel] = np.take(e.reshape(-1), ((elem[sel] - group_start[g]) * e.shape[1])[:, None] +
                                   cols[h[sel] % 3])
        return out

    inner = np.flatnonzero(topo.second >= 0)
    for i, j in blocks(inner.size, 4):
        h1, h2 = topo.first[inner[i:j]], topo.second[inner[i:j]]
        a, b = inner_nodes(h1), inner_nodes(h2)[:, ::-1]
        bad = (a[:, 0] >= 0) & (b[:, 0] >= 0) & (a != b).any(axis=1)
        if bad.any():
            k = first_true(bad)
            (e1, j1), e2 = divmod(int(h1[k]), 3), int(h2[k]) // 3
            c = fixed[0][3] if len(fixed) == 1 else np.concatenate([f[3] for f in fixed])
            u, v = int(c[e1, j1]) + 1, int(c[e1, (j1 + 1) % 3]) + 1
            r.fail(where(e2)[0], f"elements {e1 + 1} (line {r.lines.number(where(e1)[0])}) and {e2 + 1} share the edge "
                                 f"({u}, {v}) but list other nodes along it ([{u}, {', '.join(map(str, a[k] + 1))}, "
                                 f"{v}] and [{u}, {', '.join(map(str, b[k] + 1))}, {v}]); expected the same edge nodes "
                                 "on both sides")


def _boundary_groups(r: GriReader, groups, topo, n_node: int, edge_nodes) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The groups' faces as corner pairs, checked all at once (each a boundary edge of the mesh, listed once),
    and the edge of every face. A face of q + 1 nodes on an element of order q must list the element's own
    nodes along that edge (``edge_nodes(elem, j, width)``), in order."""
    if not groups:
        return {}, np.zeros(0, dtype=np.int64)
    names, renamed = group_names([title for title, *_ in groups])
    if renamed:
        r.notes.append(_renamed_note(r.path, renamed))
    faces = []
    for _, f, _, width in groups:
        f = f - 1
        faces.append(_corner_pair(f, topo, n_node) if width > 2 else f)
    start = np.cumsum([0] + [len(f) for f in faces])
    every = np.concatenate(faces)
    ids = match_faces(topo, every, n_node)

    def fail(p: int, problem: str):
        g = int(np.searchsorted(start, p, side="right") - 1)
        title, _, k0, _ = groups[g]
        r.fail(k0 + p - int(start[g]), f"boundary face ({every[p, 0] + 1}, {every[p, 1] + 1}) of group "
                                       f"{quote(title)} {problem}")

    if (ids < 0).any():
        fail(first_true(ids < 0), "is not an edge of any element; expected an element edge")
    inner = topo.second[ids] >= 0
    if inner.any():
        fail(first_true(inner), "is an interior edge (it has elements on both sides); expected a mesh boundary edge")
    dup = _duplicates(ids)
    if dup.size:
        fail(int(dup[0]), "is listed twice; expected each boundary face once")
    for g, (_, f, _, width) in enumerate(groups):
        if width > 2:
            _check_face_nodes(r, f - 1, faces[g], ids[start[g] : start[g + 1]], topo, edge_nodes, groups[g])
    return dict(zip(names, faces)), ids


def _check_face_nodes(r: GriReader, listed: np.ndarray, pairs: np.ndarray, ids: np.ndarray, topo, edge_nodes,
                      group) -> None:
    """The nodes a face of q + 1 nodes lists between its corners are its element's along that edge (either
    direction); faces on elements of another order are left as read (their corners are what counts)."""
    h = topo.first[ids]
    along = edge_nodes(h // 3, h % 3, listed.shape[1])
    known = (along[:, 0] >= 0) & (pairs[:, 0] == listed[:, 0]) & (pairs[:, 1] == listed[:, -1])
    reverse = listed[:, 0] != along[:, 0]
    along = np.where(reverse[:, None], along[:, ::-1], along)
    bad = known & (along != listed).any(axis=1)
    if bad.any():
        i = first_true(bad)
        title, _, k0, _ = group
        r.fail(k0 + i, f"boundary face {(listed[i] + 1).tolist()} of group {quote(title)} lists node(s) between "
                       f"its corners that are not its element's along that edge ({(along[i] + 1).tolist()}); "
                       "expected the element's own edge nodes, in order")


def _check_periodic(r: GriReader, nodes: np.ndarray, periodic) -> None:
    """A node is not its own image, the pairs of a ``Translational`` group are one translation and those of a
    ``Rotational`` group one rotation (to 1e-6 of the domain size; the worst pair named)."""
    size = float(max(np.ptp(nodes[:, 0]), np.ptp(nodes[:, 1])))
    for kind, pairs, k0 in periodic:
        if pairs.size == 0:
            continue
        p = pairs - 1
        same = p[:, 0] == p[:, 1]
        if same.any():
            i = first_true(same)
            r.fail(k0 + i, f"periodic pair pairs node {p[i, 0] + 1} with itself; expected two different nodes")
        if kind.lower() == "rotational":
            miss = periodic_mismatch(nodes, kind, p)
            bad = miss > 1e-6 * size
            if bad.any():
                i = int(np.argmax(miss))
                r.fail(k0 + i, f"periodic pair ({p[i, 0] + 1}, {p[i, 1] + 1}) is {miss[i]:.6g} off the rotation "
                               "that fits the group's pairs best; expected one rotation for all the pairs of a "
                               "Rotational group (to 1e-6 of the domain size)")
            continue
        if kind.lower() != "translational":
            continue
        d = nodes[p[:, 0]] - nodes[p[:, 1]]
        many = len(d) > 2  # the median names the odd pair out; of two pairs, the second is named
        ref = np.median(d, axis=0) if many else d[0]
        bad = np.abs(d - ref).max(axis=1) > 1e-6 * size
        if bad.any():
            i = first_true(bad)
            against = ("the group's median offset is" if many else
                       f"the first pair's (line {r.lines.number(k0)}) is")
            r.fail(k0 + i, f"periodic pair ({p[i, 0] + 1}, {p[i, 1] + 1}) is offset by ({d[i, 0]:.6g}, "
                           f"{d[i, 1]:.6g}), {against} ({ref[0]:.6g}, {ref[1]:.6g}); expected one translation for "
                           "all the pairs of a Translational group (to 1e-6 of the domain size)")


def _duplicates(ids: np.ndarray) -> np.ndarray:
    """Positions of entries of ``ids`` that repeat an earlier entry, in order."""
    order = np.argsort(ids, kind="stable")
    s = ids[order]
    rep = np.zeros(ids.size, dtype=bool)
    rep[order[1:][s[1:] == s[:-1]]] = True
    return np.flatnonzero(rep)


def _corner_pair(faces: np.ndarray, topo, n_node: int) -> np.ndarray:
    """Corner node pair of faces that list more than two nodes: (first, last), or (first, second) where
    only that pair is a mesh edge (three-node faces written for order-1 elements)."""
    pair = faces[:, [0, -1]]
    alt = faces[:, [0, 1]]
    use_alt = (match_faces(topo, pair, n_node) < 0) & (match_faces(topo, alt, n_node) >= 0)
    return np.where(use_alt[:, None], alt, pair)
