"""Meshes and comparisons shared by the format tests (test_formats_*.py, test_partition.py)."""

from __future__ import annotations

import numpy as np

from airfoilmesh import Mesh
from airfoilmesh.topology import mesh_edges


def square(n: int = 4, grouped: bool = True, shift=(0.0, 0.0)) -> Mesh:
    """The unit square in n x n cells cut in two, periodic left-right (Translational, right = image of left).

    ``grouped``: the periodic sides are the groups Right and Left (else only Bottom and Top are groups and the
    periodic edges pair through the periodic group alone).
    """
    x, y = np.meshgrid(np.linspace(0, 1, n + 1), np.linspace(0, 1, n + 1))
    nodes = np.column_stack([x.ravel() + shift[0], y.ravel() + shift[1]])
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    tri = np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)])
    bottom = np.stack([idx[0, :-1], idx[0, 1:]], 1)
    top = np.stack([idx[-1, 1:], idx[-1, :-1]], 1)
    left = np.stack([idx[1:, 0], idx[:-1, 0]], 1)
    right = np.stack([idx[:-1, -1], idx[1:, -1]], 1)
    groups = {"Bottom": bottom, "Right": right, "Top": top, "Left": left} if grouped else {"Bottom": bottom,
                                                                                        "Top": top}
    return Mesh(nodes, tri, groups, [("Translational", np.stack([idx[:, -1], idx[:, 0]], 1))])


def high_order(mesh: Mesh, q: int, bend: float = 0.05, seed: int = 0, split: int | None = None) -> Mesh:
    """An order-q version of an order-1 mesh: edge nodes shared by neighbours, interior nodes per element.

    Nodes of interior edges and interior nodes are moved by up to ``bend`` times the element's size at random
    (boundary edges stay straight), so the element maps are truly curved. ``split``: the first ``split``
    elements become an order-q group and the rest an order-1 group (as the course's curved meshes have).
    """
    rng = np.random.default_rng(seed)
    topo = mesh_edges(mesh)
    corners = np.asarray(mesh.corners)
    n, m = mesh.n_nodes, mesh.n_elements
    e = topo.edges
    t = np.arange(1, q) / q
    p0, p1 = mesh.nodes[e[:, 0]], mesh.nodes[e[:, 1]]
    edge_pts = p0[:, None, :] + t[None, :, None] * (p1 - p0)[:, None, :]  # (E, q-1, 2), from the smaller node
    # moves scaled by the smallest height of the elements around (random meshes have slivers)
    pc = mesh.nodes[corners]
    d1, d2 = pc[:, 1] - pc[:, 0], pc[:, 2] - pc[:, 0]
    area2 = np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])
    longest = np.max([np.hypot(*(pc[:, (k + 1) % 3] - pc[:, k]).T) for k in range(3)], axis=0)
    height = area2 / longest
    first, second = topo.first // 3, np.where(topo.second >= 0, topo.second // 3, topo.first // 3)
    size = np.minimum(height[first], height[second])
    inner = topo.second >= 0
    if split is not None:  # an edge next to a straight element stays straight, or the two would not meet
        inner &= (first < split) & (second < split)
    edge_pts[inner] += bend * size[inner, None, None] * rng.uniform(-1, 1, (int(inner.sum()), q - 1, 2))
    n_edge = topo.n_edges * (q - 1)
    n_int = (q - 1) * (q - 2) // 2
    lattice = [(i, j) for j in range(q + 1) for i in range(q + 1 - j)]
    elems = np.empty((m, len(lattice)), dtype=np.int64)
    interior_pts = []
    he = topo.he_edge.reshape(m, 3)
    c = corners
    x0 = mesh.nodes[c[:, 0]]
    d1 = mesh.nodes[c[:, 1]] - x0
    d2 = mesh.nodes[c[:, 2]] - x0
    h = height[:, None]
    k_int = 0
    for col, (i, j) in enumerate(lattice):
        if (i, j) == (0, 0):
            elems[:, col] = c[:, 0]
        elif (i, j) == (q, 0):
            elems[:, col] = c[:, 1]
        elif (i, j) == (0, q):
            elems[:, col] = c[:, 2]
        elif j == 0 or i + j == q or i == 0:
            # edge 0 -> 1 (half-edge 0) at step i; 1 -> 2 (half-edge 1) at step j; 2 -> 0 (half-edge 2) at q - j
            k, step = (0, i) if j == 0 else (1, j) if i + j == q else (2, q - j)
            a, b = c[:, k], c[:, (k + 1) % 3]
            along = np.where(a < b, step, q - step)  # edge nodes run from the smaller node
            elems[:, col] = n + he[:, k] * (q - 1) + along - 1
        else:
            pts = x0 + d1 * (i / q) + d2 * (j / q) + bend * h * rng.uniform(-1, 1, (m, 2))
            elems[:, col] = n + n_edge + k_int * m + np.arange(m)
            interior_pts.append(pts)
            k_int += 1
    assert k_int == n_int
    nodes = np.concatenate([mesh.nodes, edge_pts.reshape(-1, 2), *interior_pts]) if q > 1 else mesh.nodes
    if split is None:
        return Mesh(nodes, elems, dict(mesh.boundaries), list(mesh.periodic))
    groups = [elems[:split], elems[split:][:, [0, q, len(lattice) - 1]]]
    used = np.zeros(len(nodes), dtype=bool)  # the order-1 group's edge nodes are gone: renumber the rest
    for g in groups:
        used[g.ravel()] = True
    new = np.cumsum(used) - 1
    return Mesh(nodes[used], [new[g] for g in groups], {k: new[v] for k, v in mesh.boundaries.items()},
                [(k, new[p]) for k, p in mesh.periodic])


def domain_left(mesh: Mesh) -> Mesh:
    """The mesh with every boundary face turned to run with the domain on its left (corner j to corner j + 1 of its
    element), as the writers write them; curved faces keep their edge nodes, reversed with the face."""
    from airfoilmesh.formats.common import boundary_half_edges

    flat = np.asarray(mesh.corners).ravel()
    out = {}
    for name, h in boundary_half_edges(mesh).items():
        faces = mesh.boundaries[name]
        out[name] = np.where((faces[:, 0] == flat[h])[:, None], faces, faces[:, ::-1])
    return mesh.replace(boundaries=out)


def against_the_elements(mesh: Mesh) -> Mesh:
    """The mesh with every boundary face stored against its element's direction (the domain on its right)."""
    return domain_left(mesh).replace(boundaries={k: f[:, ::-1] for k, f in domain_left(mesh).boundaries.items()})


def face_sets(mesh: Mesh) -> dict[str, set]:
    """Each boundary group as a set of unordered corner pairs."""
    return {k: {frozenset(f) for f in v.tolist()} for k, v in mesh.boundaries.items()}


def assert_same_mesh(a: Mesh, b: Mesh, faces_exact: bool = True, periodic: str = "exact") -> None:
    """Same nodes (bit for bit), element groups and boundary groups (names in order; faces exactly, or as
    sets of unordered pairs); periodic groups exactly, as sets of pairs, or as sets of unordered pairs."""
    assert np.array_equal(a.nodes, b.nodes)
    assert len(a.element_groups) == len(b.element_groups)
    for x, y in zip(a.element_groups, b.element_groups):
        assert np.array_equal(x, y)
    assert list(a.boundaries) == list(b.boundaries)
    for k in a.boundaries:
        if faces_exact:
            assert np.array_equal(a.boundaries[k], b.boundaries[k]), k
        else:
            assert {frozenset(f) for f in a.boundaries[k].tolist()} == {frozenset(f) for f in
                                                                          b.boundaries[k].tolist()}, k
    if periodic == "exact":
        assert [(k, p.tolist()) for k, p in a.periodic] == [(k, p.tolist()) for k, p in b.periodic]
    elif periodic == "set":
        assert [(k, {tuple(x) for x in p.tolist()}) for k, p in a.periodic] == [
            (k, {tuple(x) for x in p.tolist()}) for k, p in b.periodic]
    elif periodic == "unordered":
        assert [(k, {frozenset(x) for x in p.tolist()}) for k, p in a.periodic] == [
            (k, {frozenset(x) for x in p.tolist()}) for k, p in b.periodic]
