"""Shared fixtures: the seed's data (copies in tests/data, see its README) and random meshes."""

from __future__ import annotations

from math import pi
from pathlib import Path

import numpy as np
import pytest

from airfoilmesh import CircleCurve, Mesh

DATA = Path(__file__).resolve().parent / "data"
COURSE = DATA / "course"
BLADE = DATA / "blade"


def course_file(name: str) -> Path:
    """Path of a file of the seed's course data (``test.gri``, ``main.txt``, ...), carried in tests/data."""
    path = COURSE / name
    assert path.is_file(), f"{path} is missing: tests/data/course holds copies of ../shared/data/course"
    return path


@pytest.fixture
def test_gri() -> Path:
    return course_file("test.gri")


def write(tmp_path: Path, text: str | bytes, name: str = "m.gri") -> Path:
    """Write ``text`` (str or bytes) to ``tmp_path / name``; returns the path."""
    p = tmp_path / name
    p.write_bytes(text.encode() if isinstance(text, str) else text)
    return p


def random_mesh(n_points: int = 200, seed: int = 0, shuffle: bool = True) -> Mesh:
    """A Delaunay mesh of random points, boundary groups by the side the hull edge faces, shuffled order."""
    from scipy.spatial import Delaunay

    rng = np.random.default_rng(seed)
    pts = rng.random((n_points, 2))
    tri = Delaunay(pts).simplices.astype(np.int64)
    d1 = pts[tri[:, 1]] - pts[tri[:, 0]]
    d2 = pts[tri[:, 2]] - pts[tri[:, 0]]
    cw = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0] < 0
    tri[cw] = tri[cw][:, [0, 2, 1]]
    used = np.unique(tri)
    renum = np.full(n_points, -1)
    perm = rng.permutation(used.size) if shuffle else np.arange(used.size)
    renum[used] = perm
    nodes = np.empty((used.size, 2))
    nodes[perm] = pts[used]
    tri = renum[tri]
    if shuffle:
        tri = tri[rng.permutation(len(tri))]
        tri = np.roll(tri, rng.integers(0, 3), axis=1)  # any starting corner
    # boundary: one-sided edges, oriented with the domain on the left
    e = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    key = np.sort(e, axis=1)
    _, inv, cnt = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    b = e[cnt[inv.ravel()] == 1]
    d = nodes[b[:, 1]] - nodes[b[:, 0]]
    normal_angle = np.degrees(np.arctan2(-d[:, 0], d[:, 1]))  # outward normal (dy, -dx)
    side = np.select([(normal_angle > -135) & (normal_angle <= -45), (normal_angle > -45) & (normal_angle <= 45),
                      (normal_angle > 45) & (normal_angle <= 135)], [0, 1, 2], 3)
    names = ["Bottom", "Right", "Top", "Left"]
    groups = {names[s]: b[side == s] for s in range(4) if (side == s).any()}
    if shuffle:  # either direction in files
        groups = {k: np.where(rng.random(len(v))[:, None] < 0.5, v, v[:, ::-1]) for k, v in groups.items()}
    return Mesh(nodes, tri, groups)


@pytest.fixture
def rmesh() -> Mesh:
    return random_mesh(300, seed=1)


def circle_annulus(move=None, n_wall: int = 12, rings=(1.0, 1.5, 2.2, 3.2)) -> tuple[Mesh, CircleCurve]:
    """A coarse structured annulus around the unit circle (group 'Wall', 12 faces of 30 degrees by default;
    'Farfield' the outer ring) and its circle; ``move = (node, xy)`` moves one node.

    Node k*n_wall + j is node j of ring k; element 0 is (wall node 0, wall node 1, ring-1 node 0).
    """
    from airfoilmesh.topology import element_areas

    pts = []
    for k, r in enumerate(rings):
        a = 2 * pi * (np.arange(n_wall) + 0.5 * (k % 2)) / n_wall
        pts.append(r * np.column_stack([np.cos(a), np.sin(a)]))
    pts = np.concatenate(pts)
    tris, n = [], n_wall
    for k in range(len(rings) - 1):
        for j in range(n):
            a, b, c, d = k * n + j, k * n + (j + 1) % n, (k + 1) * n + j, (k + 1) * n + (j + 1) % n
            tris += [(a, b, c), (b, d, c)] if k % 2 == 0 else [(a, b, d), (a, d, c)]
    tri = np.array(tris)
    if move is not None:
        pts[move[0]] = move[1]
    cw = element_areas(pts, tri) < 0
    tri[cw] = tri[cw][:, [0, 2, 1]]
    assert (element_areas(pts, tri) > 0).all()
    wall = np.stack([np.arange(n), (np.arange(n) + 1) % n], 1)[:, ::-1]
    outer = (len(rings) - 1) * n + np.stack([np.arange(n), (np.arange(n) + 1) % n], 1)
    return Mesh(pts, tri, {"Wall": wall, "Farfield": outer}), CircleCurve((0.0, 0.0), 1.0)
