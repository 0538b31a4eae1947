"""Layer meshes for the tests: thin structured layers (y+ ~ 1-like first heights) round a circle and round a
NACA 0012 with a sharp trailing edge (a fan of stacks there), steps where neighbouring stacks differ in count,
and an isotropic Delaunay rest by Gmsh out to a far-field polygon.

The layer cells are quads recorded as pairs of triangles (``Mesh.quads``) following the package's convention:
``quad_nodes`` start with the wall-side edge (n0 -> n1, the domain on its left, as the wall faces run), then
the stack edges n1 -> n2 and n3 -> n0; the first triangle is (n0, n1, n3), the second (n1, n2, n3).
Deterministic (no random numbers; Gmsh meshes the same points the same way) and small enough for tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from airfoilmesh import Mesh
from airfoilmesh.geometry import BoundaryCurve, CircleCurve, naca4_section
from airfoilmesh.topology import element_areas


@dataclass(frozen=True)
class LayerMesh:
    mesh: Mesh
    curves: dict
    h0: float            # first height
    wall: str = "Wall"


def _unit(v):
    n = np.hypot(v[..., 0], v[..., 1])
    return v / n[..., None]


def _stacks(wall: np.ndarray, h0: float, growth: float, ratio: float, fan_angle: float = 15.0,
            fan_threshold: float = 30.0, max_layers: int = 200):
    """Stacks of nodes off a counter-clockwise wall loop (domain outside): one per wall node, a fan of rays at
    convex corners turning more than ``fan_threshold`` degrees. Returns the nodes (K+1, S, 2), each stack's
    count and root, and whether the column from stack s to s+1 is a fan column."""
    w = len(wall)
    nxt = np.roll(np.arange(w), -1)
    e = wall[nxt] - wall
    n_out = _unit(np.stack([e[:, 1], -e[:, 0]], axis=1))            # outward normal of face (i, i+1)
    n_in = np.roll(n_out, 1, axis=0)                                  # of face (i-1, i)
    turn = np.arctan2(n_in[:, 0] * n_out[:, 1] - n_in[:, 1] * n_out[:, 0], (n_in * n_out).sum(axis=1))
    rays = np.where(turn > math.radians(fan_threshold), np.ceil(turn / math.radians(fan_angle)).astype(int) + 1, 1)
    root = np.repeat(np.arange(w), rays)
    j = np.arange(root.size) - np.repeat(np.cumsum(rays) - rays, rays)
    fan = rays[root] > 1
    phi = np.arctan2(n_in[root, 1], n_in[root, 0]) + np.where(fan, j / np.maximum(rays[root] - 1, 1), 0) * turn[root]
    bis = _unit(n_in + n_out)[root] / np.cos(0.5 * turn[root])[:, None]   # height h0 above both faces
    d = np.where(fan[:, None], np.stack([np.cos(phi), np.sin(phi)], axis=1), bis)
    face = np.hypot(*e.T)
    spacing = np.where(fan, np.minimum(face, np.roll(face, 1))[root], 0.5 * (face + np.roll(face, 1))[root])
    h = h0 * growth ** np.arange(max_layers)
    count = np.maximum(1, np.searchsorted(h, ratio * spacing))
    for _ in range(len(count)):                                       # neighbours differ by one layer at most
        lo = np.minimum(count, np.minimum(np.roll(count, 1), np.roll(count, -1)) + 1)
        if (lo == count).all():
            break
        count = lo
    z = np.concatenate([[0.0], np.cumsum(h[: count.max()])])
    X = wall[root][None] + z[:, None, None] * d[None]
    return X, count, root, fan & (root == np.roll(root, -1))


def _layer_cells(X: np.ndarray, count: np.ndarray, root: np.ndarray, fan_col: np.ndarray):
    """Node ids (wall nodes first, then stack nodes level by level), quads (wall side first), fan root triangles
    and step triangles, and the front (the stacks' tops in loop order)."""
    K1, S, _ = X.shape
    k = np.arange(K1)[:, None]
    used = (k >= 1) & (k <= count[None, :])
    n_wall = int(root.max()) + 1
    nid = np.full((K1, S), -1, dtype=np.int64)
    nid[0] = root                                                      # rays of a fan share their wall node
    nid[used] = n_wall + np.arange(int(used.sum()))
    first = np.searchsorted(root, np.arange(n_wall))
    nodes = np.concatenate([X[0, first], X[used]])
    s = np.arange(S)
    t = np.roll(s, -1)                                                 # the column from stack s to stack t
    L = np.minimum(count, count[t])
    kk, ss = np.nonzero((k[:-1] < L[None, :]) & ~((k[:-1] == 0) & fan_col[None, :]))
    tt = t[ss]
    quads = np.stack([nid[kk, tt], nid[kk, ss], nid[kk + 1, ss], nid[kk + 1, tt]], axis=1)
    fs = np.flatnonzero(fan_col)
    fan = np.stack([nid[0, fs], nid[1, fs], nid[1, t[fs]]], axis=1)
    js, sa = np.nonzero((k[:-1] >= L[None, :]) & (k[:-1] < count[None, :]))           # s taller
    steps_s = np.stack([nid[L[sa], t[sa]], nid[js, sa], nid[js + 1, sa]], axis=1)
    jt, sb = np.nonzero((k[:-1] >= L[None, :]) & (k[:-1] < count[t][None, :]))        # t taller
    steps_t = np.stack([nid[jt, t[sb]], nid[L[sb], sb], nid[jt + 1, t[sb]]], axis=1)
    front = nid[count, s]
    return nodes, quads, np.concatenate([fan, steps_s, steps_t]), front


def _rest(front_xy: np.ndarray, center, radius: float, n_far: int):
    """Gmsh's Delaunay triangles between the front polygon and a far-field polygon (no node added on either):
    nodes (front first, then far field, then interior) and triangles."""
    from airfoilmesh.generate.session import gmsh_session

    a = 2 * np.pi * np.arange(n_far) / n_far
    far = np.column_stack([center[0] + radius * np.cos(a), center[1] + radius * np.sin(a)])
    lines: list[str] = []
    with gmsh_session(lines) as (gmsh, _):
        geo = gmsh.model.geo
        loops, tag = [], 1
        for poly in (far, front_xy):
            seg = np.hypot(*(np.roll(poly, -1, axis=0) - poly).T)
            size = 0.5 * (seg + np.roll(seg, 1))
            t0 = tag
            for (x, y), lc in zip(poly.tolist(), size.tolist()):
                geo.addPoint(x, y, 0.0, lc, tag=tag)
                tag += 1
            for i in range(len(poly)):
                geo.addLine(t0 + i, t0 + (i + 1) % len(poly), tag=t0 + i)
                geo.mesh.setTransfiniteCurve(t0 + i, 2)
            loops.append(geo.addCurveLoop(list(range(t0, t0 + len(poly)))))
        geo.addPlaneSurface(loops, tag=1)
        geo.synchronize()
        gmsh.option.setNumber("Mesh.Algorithm", 5)  # Delaunay
        gmsh.model.mesh.generate(2)
        tags, xyz, _ = gmsh.model.mesh.getNodes()
        _, _, tri = gmsh.model.mesh.getElements(2, 1)
    order = np.argsort(tags)
    nodes = xyz.reshape(-1, 3)[order, :2]
    fixed = len(far) + len(front_xy)
    assert np.array_equal(tags[order][:fixed], np.arange(1, fixed + 1)), "Gmsh added nodes on a boundary"
    pos = np.empty(int(tags.max()) + 1, dtype=np.int64)
    pos[tags[order]] = np.arange(tags.size)
    tri = pos[np.asarray(tri[0], dtype=np.int64).reshape(-1, 3)]
    cw = element_areas(nodes, tri) < 0
    tri[cw] = tri[cw][:, ::-1]
    return nodes, tri, len(far)


def _assemble(wall_xy, curve, h0, growth, ratio, center, radius, n_far) -> LayerMesh:
    X, count, root, fan_col = _stacks(wall_xy, h0, growth, ratio)
    nodes, quads, tris, front = _layer_cells(X, count, root, fan_col)
    rest_x, rest_t, n_ff = _rest(nodes[front], center, radius, n_far)
    # The rest's nodes: far field (n_ff), front (the layer nodes ``front``), interior; renumber into ours.
    n = len(nodes)
    rid = np.concatenate([n + np.arange(n_ff), front, n + n_ff + np.arange(len(rest_x) - n_ff - len(front))])
    all_x = np.concatenate([nodes, rest_x[:n_ff], rest_x[n_ff + len(front):]])
    pairs = np.stack([quads[:, [0, 1, 3]], quads[:, [1, 2, 3]]], axis=1).reshape(-1, 3)
    elements = np.concatenate([pairs, tris, rid[rest_t]])
    w = len(wall_xy)
    wall = np.stack([(np.arange(w) + 1) % w, np.arange(w)], axis=1)   # domain (outside) on the left
    far = n + np.stack([np.arange(n_ff), (np.arange(n_ff) + 1) % n_ff], axis=1)
    mesh = Mesh(all_x, elements, {"Wall": wall, "Farfield": far}, quads=np.arange(2 * len(quads)).reshape(-1, 2))
    return LayerMesh(mesh, {"Wall": curve}, h0)


def circle_layers(n_wall: int = 96, h0: float = 5e-6, growth: float = 1.2, ratio: float = 0.5) -> LayerMesh:
    """Layers round the circle of radius 0.5 at the origin (``n_wall`` wall nodes), far field radius 5."""
    curve = CircleCurve((0.0, 0.0), 0.5)
    wall = curve.evaluate(np.arange(n_wall) * (curve.length / n_wall))
    return _assemble(wall, curve, h0, growth, ratio, (0.0, 0.0), 5.0, 24)


def naca_layers(le_spacing: float = 5e-3, max_spacing: float = 0.04, h0: float = 5e-6, growth: float = 1.2,
                ratio: float = 0.5) -> LayerMesh:
    """Layers round a NACA 0012 of unit chord (closed, sharp trailing edge with a fan of 12 stacks), wall
    spacing ``le_spacing`` at both edges growing to ``max_spacing`` at mid-chord, far field radius 6."""
    xy, joints = naca4_section("0012", n=1001)
    curve = BoundaryCurve(xy, joints)

    def spacing(p):
        x = np.clip(p[:, 0], 0.0, 1.0)
        return le_spacing + (max_spacing - le_spacing) * np.sin(np.pi * x) ** 2

    wall = curve.sample(spacing)
    return _assemble(wall, curve, h0, growth, ratio, (0.5, 0.0), 6.0, 32)
