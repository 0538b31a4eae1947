"""Connectivity: the seed's tables on test.gri, and agreement with a slow, obviously-correct version."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from airfoilmesh import Mesh, connectivity
from airfoilmesh.formats.gri import read_gri
from airfoilmesh.formats.tables import connectivity_tables
from airfoilmesh.topology import edge_topology, match_faces
from conftest import random_mesh
from test_verify import square_grid


def test_seed_equations_5_to_9(test_gri):
    c = connectivity(read_gri(test_gri))
    np.testing.assert_array_equal(c.I2E + 1, [[1, 1, 2, 2]])                                      # eq. 5
    b2e = np.column_stack([c.B2E[:, :2] + 1, -(c.B2E[:, 2] + 1)])
    np.testing.assert_array_equal(b2e, [[1, 3, -1], [1, 2, -4], [2, 3, -2], [2, 1, -3]])           # eq. 6
    np.testing.assert_allclose(c.In, [[0.7071, 0.7071]], atol=1e-4)                                # eq. 7
    np.testing.assert_allclose(c.Bn, [[0, -1], [-1, 0], [1, 0], [0, 1]], atol=1e-15)               # eq. 8
    np.testing.assert_allclose(c.area, [0.5, 0.5], rtol=1e-15)                                     # eq. 9
    np.testing.assert_allclose(c.face_length.interior, [np.sqrt(2)])
    np.testing.assert_allclose(c.face_length.boundary, [1, 1, 1, 1])
    assert c.group_names == ("Bottom", "Right", "Top", "Left")


def test_seed_tables_text(test_gri):
    t = connectivity_tables(connectivity(read_gri(test_gri)))
    assert t["I2E.txt"].split() == b"1 1 2 2".split()
    assert [r.split() for r in t["B2E.txt"].decode().splitlines()] == [
        ["1", "3", "-1"], ["1", "2", "-4"], ["2", "3", "-2"], ["2", "1", "-3"]]
    bn = np.array(t["Bn.txt"].split(), dtype=float).reshape(-1, 2)
    np.testing.assert_array_equal(bn, [[0, -1], [-1, 0], [1, 0], [0, 1]])
    assert b"-0.0" not in t["Bn.txt"]  # zeros are written as 0, as in the seed
    np.testing.assert_allclose(np.array(t["In.txt"].split(), dtype=float), [np.sqrt(0.5)] * 2, rtol=2e-16)
    assert np.array(t["Area.txt"].split(), dtype=float).tolist() == [0.5, 0.5]


def slow_connectivity(mesh: Mesh):
    """The seed's loop, written plainly: a dict of edges, faces in the order (n1n2), (n2n3), (n3n1)."""
    nodes, tri = mesh.nodes, mesh.corners
    group_of = {}
    for g, faces in enumerate(mesh.boundaries.values()):
        for a, b in faces:
            group_of[frozenset((int(a), int(b)))] = g
    seen = {}
    order = []
    for e, t in enumerate(tri):
        for j in range(3):
            a, b = int(t[j]), int(t[(j + 1) % 3])
            face = (j + 2) % 3
            key = frozenset((a, b))
            if key in seen:
                seen[key].append((e, face))
            else:
                seen[key] = [(e, face)]
                order.append(key)
    i2e, b2e, i_n, b_n = [], [], [], []
    for key in order:
        uses = seen[key]
        (e, f) = uses[0]
        t = tri[e]
        a, b = nodes[t[(f + 1) % 3]], nodes[t[(f + 2) % 3]]
        length = np.hypot(*(b - a))
        n = np.array([b[1] - a[1], a[0] - b[0]]) / length
        if len(uses) == 2:
            (e2, f2) = uses[1]
            i2e.append((e, f, e2, f2))
            i_n.append(n)
        else:
            b2e.append((e, f, group_of[key]))
            b_n.append(n)
    area = []
    for t in tri:
        (x0, y0), (x1, y1), (x2, y2) = nodes[t[0]], nodes[t[1]], nodes[t[2]]
        area.append(0.5 * ((x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0)))
    return np.array(i2e), np.array(b2e), np.array(i_n), np.array(b_n), np.array(area)


@settings(max_examples=25, deadline=None)
@given(n=st.integers(4, 400), seed=st.integers(0, 10_000))
def test_against_slow_implementation(n, seed):
    mesh = random_mesh(n, seed=seed)
    c = connectivity(mesh)
    i2e, b2e, i_n, b_n, area = slow_connectivity(mesh)
    np.testing.assert_array_equal(c.I2E, i2e.reshape(-1, 4))
    np.testing.assert_array_equal(c.B2E, b2e.reshape(-1, 3))
    np.testing.assert_allclose(c.In, i_n.reshape(-1, 2), atol=1e-15)
    np.testing.assert_allclose(c.Bn, b_n.reshape(-1, 2), atol=1e-15)
    np.testing.assert_allclose(c.area, area, rtol=1e-12)
    assert (c.I2E[:, 0] < c.I2E[:, 2]).all()
    assert np.allclose(np.hypot(*c.In.T), 1) and np.allclose(np.hypot(*c.Bn.T), 1)


def exact_connectivity(mesh: Mesh) -> dict:
    """Every array of :func:`connectivity` for a mesh without periodic groups, face by face in plain Python:
    faces in the order the element loop meets them, numpy scalars for the arithmetic so that each operation
    rounds as the vectorised code's does (coordinates divided by the power of two ``coordinate_scale``)."""
    from airfoilmesh.topology import FACE_OF_HALF_EDGE, coordinate_scale

    tri, n = mesh.corners, mesh.n_nodes
    topo = slow_edge_topology(tri, n)
    edge_of = {int(k): e for e, k in enumerate(topo["keys"])}
    group = {}
    for g, faces in enumerate(mesh.boundaries.values()):
        for a, b in faces:
            e = edge_of.get(int(min(a, b)) * n + int(max(a, b)))
            if e is not None:
                group[e] = g
    s = np.float64(coordinate_scale(mesh.nodes))
    xy = [(np.float64(x) / s, np.float64(y) / s) for x, y in mesh.nodes]

    def vector(h):
        e, j = divmod(h, 3)
        (xa, ya), (xb, yb) = xy[tri[e, j]], xy[tri[e, (j + 1) % 3]]
        return xb - xa, yb - ya

    def normal(h):
        dx, dy = vector(h)
        length = np.hypot(dx, dy)
        return [dy / length + 0.0, -(dx / length) + 0.0], length * s if s != 1 else length

    out = {k: [] for k in ("I2E", "B2E", "In", "Bn", "Il", "Bl", "I2Edge", "B2Edge")}
    for h in range(tri.size):
        e = int(topo["he_edge"][h])
        if topo["first"][e] != h:
            continue
        side = (h // 3, int(FACE_OF_HALF_EDGE[h % 3]))
        nrm, length = normal(h)
        h2 = int(topo["second"][e])
        if h2 >= 0:
            out["I2E"].append((*side, h2 // 3, int(FACE_OF_HALF_EDGE[h2 % 3])))
            out["In"].append(nrm)
            out["Il"].append(length)
            out["I2Edge"].append(e)
        elif e in group:
            out["B2E"].append((*side, group[e]))
            out["Bn"].append(nrm)
            out["Bl"].append(length)
            out["B2Edge"].append(e)
    area = []
    for e in range(tri.shape[0]):
        (x0, y0), (x1, y1), (x2, y2) = xy[tri[e, 0]], xy[tri[e, 1]], xy[tri[e, 2]]
        a = ((y1 - y0) * (x0 - x2) - (x1 - x0) * (y0 - y2)) * 0.5
        area.append(a * s * s if s != 1 else a)
    shapes = {"I2E": (-1, 4), "B2E": (-1, 3), "In": (-1, 2), "Bn": (-1, 2)}
    res = {k: np.array(v, dtype=np.int64 if k in ("I2E", "B2E", "I2Edge", "B2Edge") else np.float64).reshape(
        shapes.get(k, (-1,))) for k, v in out.items()}
    res["area"] = np.array(area)
    res["unmatched"] = np.array([e for e in range(len(topo["keys"])) if topo["second"][e] < 0 and e not in group],
                                dtype=np.int64)
    res.update({f"topology.{k}": v for k, v in topo.items()})
    return res


@settings(max_examples=40, deadline=None)
@given(n=st.integers(3, 300), seed=st.integers(0, 10_000), scale=st.sampled_from([1.0, 0.75, 2.0**40, 3e-9, 1e5]),
       drop=st.integers(0, 3), grid=st.booleans())
def test_every_array_against_a_face_by_face_implementation(n, seed, scale, drop, grid):
    # bit for bit, every array: the tables, normals, lengths, areas, the faces' edges, the unmatched edges and the
    # edge topology; on shuffled random meshes and square grids (faces along the axes: zero components) with
    # groups (``drop`` of them left out: unmatched edges)
    base = square_grid(2 + n % 9, seed=seed) if grid else random_mesh(n, seed=seed)
    groups = dict(list(base.boundaries.items())[drop:])
    mesh = Mesh(base.nodes * scale, base.elements, groups)
    c = connectivity(mesh)
    for name, expect in exact_connectivity(mesh).items():
        got = getattr(c.topology, name.split(".")[1]) if name.startswith("topology.") else getattr(c, name)
        assert got.dtype == expect.dtype and got.shape == expect.shape, name
        np.testing.assert_array_equal(got.view(np.int64), expect.view(np.int64), err_msg=name)  # -0.0 != 0.0


def test_interior_normal_points_from_left_to_right(rmesh):
    c = connectivity(rmesh)
    cent = rmesh.nodes[rmesh.corners].mean(axis=1)
    d = cent[c.I2E[:, 2]] - cent[c.I2E[:, 0]]
    assert (np.einsum("ij,ij->i", d, c.In) > 0).all()


def test_boundary_normal_points_outward(rmesh):
    c = connectivity(rmesh)
    cent = rmesh.nodes[rmesh.corners].mean(axis=1)
    tri = rmesh.corners
    e, f = c.B2E[:, 0], c.B2E[:, 1]
    mid = 0.5 * (rmesh.nodes[tri[e, (f + 1) % 3]] + rmesh.nodes[tri[e, (f + 2) % 3]])
    assert (np.einsum("ij,ij->i", mid - cent[e], c.Bn) > 0).all()


def test_edges_and_lookup(rmesh):
    topo = edge_topology(rmesh.corners, rmesh.n_nodes)
    m = rmesh.n_elements
    # Euler: E = (3M + boundary edges) / 2
    n_b = int((topo.second < 0).sum())
    assert topo.n_edges == (3 * m + n_b) // 2
    # each element's face i is the edge of its corners i+1, i+2
    t = rmesh.corners
    for i in range(3):
        pair = np.sort(t[:, [(i + 1) % 3, (i + 2) % 3]], axis=1)
        np.testing.assert_array_equal(topo.edges[topo.elem_edges[:, i]], pair)
    ids = match_faces(topo, topo.edges[::-1, ::-1], rmesh.n_nodes)
    np.testing.assert_array_equal(ids, np.arange(topo.n_edges)[::-1])
    assert match_faces(topo, [[0, 0]], rmesh.n_nodes)[0] == -1


def test_large_node_count_uses_two_pass_sort():
    # keys too wide to pack with the half-edge index: the other packings must give the same answer
    mesh = random_mesh(50, seed=3)
    big = 2**31
    topo_small = edge_topology(mesh.corners, mesh.n_nodes)
    topo_big = edge_topology(mesh.corners, big)
    np.testing.assert_array_equal(topo_small.edges, topo_big.edges)
    np.testing.assert_array_equal(topo_small.elem_edges, topo_big.elem_edges)


def _array_pairs(lo, hi, block=997):
    """A pass over given node pairs, in blocks of ``block`` (as the mesh's corners give them)."""
    def pairs():
        for i in range(0, lo.size, block):
            yield i, lo[i : i + block].copy(), hi[i : i + block].copy()
    return pairs


def _packing(n: int, n_nodes: int, lo, hi) -> str:
    """Which of the three sorts ``sorted_half_edges`` takes for these pairs."""
    from airfoilmesh._edge_sort import _bits

    idx = _bits(n - 1)
    if _bits(n_nodes * n_nodes - 1) + idx <= 63:
        return "key"
    return "delta" if _bits(n_nodes - 1) + _bits(int((hi - lo).max(initial=0))) + idx <= 63 else "parts"


@pytest.mark.parametrize("n_nodes, spread, packing", [
    (1000, None, "key"), (2**21, None, "key"), (2**24, 40, "key"), (2**24 + 5, None, "parts"),
    (2**27, 2**12, "delta"), (2**31, 7, "delta"), (2**31, None, "parts"), (3 * 2**30, None, "parts")])
def test_sorted_half_edges_match_lexsort(n_nodes, spread, packing):
    # each packing (the key with the index; lo with hi - lo; a sort per part of the node range) sorts as a
    # lexsort of (lo, hi, index) does
    from airfoilmesh._edge_sort import sorted_half_edges

    rng = np.random.default_rng(n_nodes % 1000 + (spread or 0))
    n = 20_000
    a = rng.integers(0, n_nodes - (spread or 0), n)
    b = a + rng.integers(0, spread + 1, n) if spread else rng.integers(0, n_nodes, n)
    a[::7] = a[1::7][: a[::7].size] if a[1::7].size >= a[::7].size else a[::7]  # some repeated pairs
    b[::7] = b[1::7][: b[::7].size] if b[1::7].size >= b[::7].size else b[::7]
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    if n_nodes >= 3 * 2**30:
        lo, hi = lo % 2**31, hi % 2**31  # lo * N + hi must fit an int64
        lo, hi = np.minimum(lo, hi), np.maximum(lo, hi)
    assert _packing(n, n_nodes, lo, hi) == packing
    keys, order = sorted_half_edges(_array_pairs(lo, hi), n, n_nodes)
    expect = np.lexsort((np.arange(n), hi, lo))
    np.testing.assert_array_equal(order, expect)
    np.testing.assert_array_equal(keys, lo[expect] * n_nodes + hi[expect])


def test_sort_by_parts_sorts_a_part_too_large_to_pack(monkeypatch):
    # one part for the whole node range: its keys and places no longer fit 63 bits, and it is sorted exactly
    import airfoilmesh._edge_sort as edge_sort

    monkeypatch.setattr(edge_sort, "_PARTS", 1)
    rng = np.random.default_rng(4)
    a, b = rng.integers(0, 2**31, (2, 5000))
    a[::3] = a[1::3]
    b[::3] = b[1::3]
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    assert _packing(lo.size, 2**31, lo, hi) == "parts"
    keys, order = edge_sort.sorted_half_edges(_array_pairs(lo, hi), lo.size, 2**31)
    expect = np.lexsort((np.arange(lo.size), hi, lo))
    np.testing.assert_array_equal(order, expect)
    np.testing.assert_array_equal(keys, lo[expect] * 2**31 + hi[expect])


def slow_edge_topology(corners: np.ndarray, n_nodes: int) -> dict:
    """The edge topology by a dict of node pairs, half-edge by half-edge."""
    uses: dict[int, list[int]] = {}
    for h, (a, b) in enumerate(zip(corners.ravel(), np.roll(corners, -1, axis=1).ravel())):
        uses.setdefault(int(min(a, b)) * n_nodes + int(max(a, b)), []).append(h)
    keys = sorted(uses)
    he_edge = np.empty(corners.size, dtype=np.int64)
    for e, k in enumerate(keys):
        he_edge[uses[k]] = e
    return {"keys": np.array(keys, dtype=np.int64).reshape(-1), "he_edge": he_edge,
            "first": np.array([uses[k][0] for k in keys], dtype=np.int64).reshape(-1),
            "second": np.array([uses[k][1] if len(uses[k]) > 1 else -1 for k in keys], dtype=np.int64).reshape(-1),
            "edge_count": np.array([len(uses[k]) for k in keys], dtype=np.int64).reshape(-1)}


@settings(max_examples=60, deadline=None)
@given(m=st.integers(0, 60), n_nodes=st.sampled_from([3, 5, 40, 2**20, 2**31 - 1, 2**31]),
       local=st.booleans(), seed=st.integers(0, 2**32 - 1))
def test_edge_topology_against_a_dict(m, n_nodes, local, seed):
    # any corners (repeated nodes, edges of three or more elements), any node count: every array as a dict
    # of node pairs gives it, bit for bit, whichever packing the sort takes
    rng = np.random.default_rng(seed)
    if local:  # nodes numbered near each other: the packing of lo with hi - lo
        corners = rng.integers(0, 6, (m, 3)) + rng.integers(0, n_nodes - 6, (m, 1)) if n_nodes > 6 else \
            rng.integers(0, n_nodes, (m, 3))
    else:
        corners = rng.integers(0, min(n_nodes, 4 + m), (m, 3)) * (n_nodes // min(n_nodes, 4 + m))
    corners = corners.astype(np.int64)
    topo = edge_topology(corners, n_nodes)
    for name, expect in slow_edge_topology(corners, n_nodes).items():
        np.testing.assert_array_equal(getattr(topo, name), expect, err_msg=name)


def test_connectivity_is_cached_and_readonly(rmesh):
    c = connectivity(rmesh)
    assert connectivity(rmesh) is c
    with pytest.raises(ValueError, match="read-only"):
        c.I2E[0, 0] = 5
    with pytest.raises(ValueError, match="read-only"):
        rmesh.nodes[0, 0] = 1.0


@pytest.mark.parametrize("block", [1, 7, 64])
def test_blockwise_passes_match_one_block(monkeypatch, block):
    # the passes over elements and faces run block by block: any block size gives the same arrays, bit for bit
    import airfoilmesh.topology as topology
    from airfoilmesh.bench import bench_mesh
    from airfoilmesh.topology import element_areas

    mesh, _ = bench_mesh(3000, seed=block)
    nodes, tri, groups = mesh.nodes, mesh.elements, mesh.boundaries
    whole = connectivity(Mesh(nodes, tri, groups))
    monkeypatch.setattr(topology, "_BLOCK", block)
    parts = connectivity(Mesh(nodes, tri, groups))
    for name in ("I2E", "B2E", "In", "Bn", "Il", "Bl", "area", "I2Edge", "B2Edge"):
        np.testing.assert_array_equal(getattr(parts, name), getattr(whole, name), err_msg=name)
    np.testing.assert_array_equal(parts.topology.he_edge, whole.topology.he_edge)
    np.testing.assert_array_equal(whole.area, element_areas(nodes, mesh.corners))  # the same bits


def test_nodes_and_elems_of_some_edges(rmesh):
    topo = edge_topology(rmesh.corners, rmesh.n_nodes)
    ids = np.array([0, 3, topo.n_edges - 1, 3])
    np.testing.assert_array_equal(topo.nodes_of(ids), topo.edges[ids])
    np.testing.assert_array_equal(topo.elems_of(ids), topo.edge_elems[ids])
    assert topo.nodes_of(ids[:0]).shape == (0, 2) and topo.elems_of(ids[:0]).shape == (0, 2)


# ----------------------------------------------------------------------------------------- periodic faces
def _face_nodes(mesh: Mesh, elem: np.ndarray, face: np.ndarray) -> np.ndarray:
    """(K, 2, 2) coordinates of local face ``face`` (opposite corner ``face``) of elements ``elem``."""
    t = mesh.corners[elem]
    k = np.arange(len(elem))
    return mesh.nodes[np.stack([t[k, (face + 1) % 3], t[k, (face + 2) % 3]], axis=1)]


@pytest.mark.parametrize("n, seed", [(3, None), (4, 7), (7, 8)])
def test_torus_every_periodic_face_is_one_i2e_row(n, seed):
    from test_verify import square_grid

    mesh = square_grid(n, x_periodic=True, y_periodic=True, seed=seed)
    c = connectivity(mesh)
    m = mesh.n_elements
    assert c.B2E.shape == (0, 3) and c.unmatched.size == 0
    # every (element, face) in exactly one I2E row
    sides = np.concatenate([3 * c.I2E[:, 0] + c.I2E[:, 1], 3 * c.I2E[:, 2] + c.I2E[:, 3]])
    np.testing.assert_array_equal(np.sort(sides), np.arange(3 * m))
    assert (c.I2E[:, 0] < c.I2E[:, 2]).all()
    # the rows across the periodic sides: n in x (x = 0 against x = 1), n in y, each joining a face to its image
    a = _face_nodes(mesh, c.I2E[:, 0], c.I2E[:, 1])
    b = _face_nodes(mesh, c.I2E[:, 2], c.I2E[:, 3])
    mid_a, mid_b = a.mean(axis=1), b.mean(axis=1)
    across = np.flatnonzero((np.abs(mid_a - mid_b) > 1e-12).any(axis=1))
    assert across.size == 2 * n
    offset = np.abs(mid_a[across] - mid_b[across])
    np.testing.assert_array_equal(np.sort(offset.max(axis=1)), np.ones(2 * n))  # translated by one period
    np.testing.assert_array_equal(offset.min(axis=1), 0.0)  # along one axis only
    # ordinary interior faces: the two sides are the same segment, run in opposite directions
    same = np.setdiff1d(np.arange(len(c.I2E)), across)
    np.testing.assert_array_equal(a[same], b[same][:, ::-1])
    # a periodic row is a side face of length h, normal to its side
    np.testing.assert_allclose(c.Il[across], 1 / n, rtol=1e-15)
    np.testing.assert_array_equal(np.abs(c.In[across]).sum(axis=1), 1.0)
    sums = np.zeros((m, 2))
    np.add.at(sums, c.I2E[:, 0], c.In * c.Il[:, None])
    np.add.at(sums, c.I2E[:, 2], -c.In * c.Il[:, None])
    assert np.abs(sums).max() <= 1e-15  # closure of every element


def test_periodic_group_listed_twice_gives_each_face_once():
    from test_verify import square_grid

    base = square_grid(4, x_periodic=True, y_periodic=True)
    twice = Mesh(base.nodes, base.elements, {}, list(base.periodic) + list(base.periodic[:1]))
    c, c0 = connectivity(twice), connectivity(base)
    np.testing.assert_array_equal(c.I2E, c0.I2E)
    assert c.unmatched.size == 0


def test_ambiguous_periodic_faces_are_left_unmatched():
    # a second group pairs the left side with the right side upside down: each left face now has two
    # images, so neither is trusted and verify reports the faces as ungrouped
    from airfoilmesh import verify
    from test_verify import square_grid

    base = square_grid(4, x_periodic=True)
    (kind, pairs), = [p for p in base.periodic]
    mirrored = np.stack([pairs[:, 0], pairs[::-1, 1]], axis=1)
    mesh = Mesh(base.nodes, base.elements, base.boundaries, [(kind, pairs), (kind, mirrored)])
    c = connectivity(mesh)
    assert c.unmatched.size == 8 and len(c.I2E) == len(connectivity(base).I2E) - 4
    sides = np.concatenate([3 * c.I2E[:, 0] + c.I2E[:, 1], 3 * c.I2E[:, 2] + c.I2E[:, 3]])
    assert np.unique(sides).size == sides.size  # no face in two rows
    rep = verify(mesh)
    assert not rep.conforming and rep.ungrouped_boundary_edges == 8
