"""What curving and refinement both start from: a mesh's corner (order-1) mesh, its curves checked, a warm
start for projecting onto a curve, and the columns of layer quads standing on the walls with the profile by
which a wall's move decays up them (``docs/design/refinement.md``, "Layer meshes")."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import InputError
from .mesh import Mesh
from .topology import EdgeTopology, match_faces

__all__ = ["STACK_DECAY", "LayerColumns", "LinkPaths", "QuadEdges", "QuadLinks", "check_curves", "layer_columns",
           "quad_edges", "quad_links", "rough_parameters", "stack_weights", "straight_base", "wall_edge_ids",
           "wall_face_ends"]

STACK_DECAY = 0.5
"""A wall node's move is carried whole up its stack to (1 - STACK_DECAY) of the stack's height, then decays
linearly to nothing at its top (``docs/design/refinement.md``, "Moving a stack")."""

_SAMPLES = 4096  # samples of a curve for the warm start


def check_curves(mesh: Mesh, curves: Mapping[str, Any] | None) -> dict[str, Any]:
    """The curves of a mesh's boundary groups, checked: group name -> curve.

    Raises
    ------
    InputError
        If a curve names a group the mesh does not have, or is not a curve (no ``project``).

    Examples
    --------
    >>> from airfoilmesh import Mesh
    >>> from airfoilmesh.geometry import CircleCurve
    >>> mesh = Mesh(np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]), np.array([[0, 1, 2]]), {"wall": [[0, 1]]})
    >>> list(check_curves(mesh, {"wall": CircleCurve((0.0, 0.0), 1.0)}))
    ['wall']
    """
    if not curves:
        return {}
    unknown = [name for name in curves if name not in mesh.boundaries]
    if unknown:
        raise InputError(f"geometry given for {', '.join(map(repr, unknown))}, which the mesh has no boundary "
                         f"group of (its groups: {', '.join(mesh.boundaries)})")
    for name, curve in curves.items():
        if not callable(getattr(curve, "project", None)):
            raise InputError(f"the geometry of group {name!r} is a {type(curve).__name__}, not a curve")
    return dict(curves)


def straight_base(mesh: Mesh) -> tuple[Mesh, np.ndarray]:
    """The order-1 mesh of a mesh's corners, and the input node (N1,) int64 of each of its nodes (0-based).

    Nodes used by no corner are dropped, the others keep their order; boundary groups and periodic pairs are
    renumbered (a pair with a dropped node is dropped). The mesh itself when it is that already.
    """
    corners = mesh.corners
    used = np.zeros(mesh.n_nodes, dtype=bool)
    used[corners.ravel()] = True
    if used.all() and mesh.orders == (1,):
        return mesh, np.arange(mesh.n_nodes)
    keep = np.flatnonzero(used)
    new = np.full(mesh.n_nodes, -1, dtype=np.int64)
    new[keep] = np.arange(keep.size)
    periodic = [(kind, new[pairs[used[pairs].all(axis=1)]]) for kind, pairs in mesh.periodic]
    base = Mesh(mesh.nodes[keep], new[corners], {k: new[v] for k, v in mesh.boundaries.items()}, periodic,
                quads=mesh.quads)
    return base, keep


def rough_parameters(curve: Any, xy: np.ndarray) -> np.ndarray:
    """(K,) the parameter of the nearest of 4096 evenly spaced samples of ``curve`` to each point of ``xy``
    (K, 2): a warm start for ``curve.project``."""
    from scipy.spatial import cKDTree  # scipy loads on first use: the CLI starts without it

    t = np.linspace(0.0, curve.length, _SAMPLES, endpoint=False)
    return t[cKDTree(curve.evaluate(t)).query(xy)[1]]


# ------------------------------------------------------------------------------------------- layer columns
@dataclass(frozen=True)
class QuadEdges:
    """The edges of a mesh's quads (``Mesh.quads``, wall side first: ``Mesh.quad_nodes`` n0 -> n1 is the edge
    nearer the wall, n1 -> n2 and n3 -> n0 the stack edges; first triangle (n0, n1, n3), second (n1, n2, n3)).

    Attributes
    ----------
    nodes : (Q, 4) int64
        ``Mesh.quad_nodes``.
    edges : (Q, 5) int64
        Edge ids (:func:`~airfoilmesh.topology.mesh_edges`) of the bottom n0-n1, right n1-n2, top n2-n3 and
        left n3-n0 edges and of the diagonal n1-n3.
    corner : (Q, 2) int64
        The local corner of the first triangle at n0 and of the second at n2 (0-based).
    """

    nodes: np.ndarray
    edges: np.ndarray
    corner: np.ndarray


def quad_edges(mesh: Mesh, topo: EdgeTopology) -> QuadEdges:
    """The :class:`QuadEdges` of ``mesh`` (``topo`` its corners' edges), cached on the mesh."""

    def build():
        qn = mesh.quad_nodes
        e, f = mesh.quads[:, 0], mesh.quads[:, 1]
        c = mesh.corners
        corner = np.empty((e.size, 2), dtype=np.int64)
        for k, (t, at) in enumerate(((e, qn[:, 0]), (f, qn[:, 2]))):  # the first triangle from n0, the second n2
            ct = np.take(c, t, axis=0)
            np.add(ct[:, 1] == at, 2 * (ct[:, 2] == at), out=corner[:, k])
        ee = topo.elem_edges.ravel()
        i3, j3 = 3 * e, 3 * f
        i, j = corner[:, 0], corner[:, 1]
        # local face k is opposite corner k: bottom opposite n3, left opposite n1, diagonal opposite n0 (first
        # triangle); right opposite n3, top opposite n1 (second)
        edges = np.empty((e.size, 5), dtype=np.int64)
        for col, (base, k) in enumerate(((i3, i + 2), (j3, j + 1), (j3, j + 2), (i3, i + 1), (i3, i))):
            edges[:, col] = np.take(ee, base + k % 3)
        return QuadEdges(qn, edges, corner)

    return mesh.cached("quad_edges", build)


@dataclass(frozen=True)
class LinkPaths:
    """The unpaired triangles a column of quads passes through between two of its quads (or between its wall face
    and its first quad): each row one triangle, rows of the same quad above them in order from below.

    Attributes
    ----------
    quad, tri : (P,) int64
        The quad above the triangle, and the triangle (0-based element).
    entry, exit : (P,) int64
        The edge the column enters the triangle through (the first's: the lower quad's top edge or the wall face)
        and leaves it through (the last one's: the quad's bottom edge); each runs across the column.
    left, right, third : (P,) int64
        The entry edge's node on the column's left side (s = 0) and right side (s = 1), the triangle's third node.
    third_right : (P,) bool
        Whether the third node is on the right side.
    start : (Q + 1,) int64
        The rows of quad q are ``start[q]:start[q + 1]``.
    """

    quad: np.ndarray
    tri: np.ndarray
    entry: np.ndarray
    exit: np.ndarray
    left: np.ndarray
    right: np.ndarray
    third: np.ndarray
    third_right: np.ndarray
    start: np.ndarray

    def count(self, quads: np.ndarray) -> np.ndarray:
        """The number of triangles under each of ``quads``."""
        return self.start[quads + 1] - self.start[quads]


@dataclass(frozen=True)
class QuadLinks:
    """How the quads of a mesh stand on each other (see :class:`LayerColumns`).

    Attributes
    ----------
    above : (Q,) int64
        The quad standing on each quad's top edge (directly or through unpaired triangles), -1: none.
    paths : LinkPaths
        The triangles in between, and those between wall faces and the quads standing on them.
    pair_of : (M,) int64
        The quad of each element, -1: none.
    by_bottom : (E,) int64
        The quad whose bottom edge each edge is, -1: none.
    """

    above: np.ndarray
    paths: LinkPaths
    pair_of: np.ndarray
    by_bottom: np.ndarray


_MAX_LINK = 64  # triangles a column passes through between two quads, at most


def _stand_on(mesh: Mesh, topo: EdgeTopology, by_bottom: np.ndarray, pair_of: np.ndarray, edges: np.ndarray,
              below: np.ndarray, left: np.ndarray, right: np.ndarray):
    """The quad standing on each of ``edges`` (across a column: ``left`` -> ``right``; ``below`` the element under
    it, -1 for a wall face), directly (its bottom edge) or through unpaired triangles, each left through its edge
    across the column: a quad's bottom edge if it has one, else the more nearly parallel to the edge entered.
    Returns (K,) the quads (-1: none) and the triangles passed: (the start's row, then the other columns of
    :class:`LinkPaths` but ``quad`` and ``start``)."""
    q = by_bottom[edges].copy()
    act = np.flatnonzero(q < 0)
    e, frm, lf, rt = edges[act], below[act], left[act], right[act]
    x = mesh.nodes[:, 0] + 1j * mesh.nodes[:, 1]
    qn = mesh.quad_nodes
    rec = []
    for _ in range(_MAX_LINK):
        if not act.size:
            break
        two = topo.elems_of(e)
        t = np.where(two[:, 0] == frm, two[:, 1], two[:, 0])
        ok = t >= 0
        ok[ok] = pair_of[t[ok]] < 0
        act, e, lf, rt, t = act[ok], e[ok], lf[ok], rt[ok], t[ok]
        c = mesh.corners[t]
        third = np.where((c[:, 0] != lf) & (c[:, 0] != rt), c[:, 0],
                         np.where((c[:, 1] != lf) & (c[:, 1] != rt), c[:, 1], c[:, 2]))
        at_r = np.argmax(c == rt[:, None], axis=1)  # the face opposite a corner is the edge of the other two
        at_l = np.argmax(c == lf[:, None], axis=1)
        ea = topo.elem_edges[t, at_r]                # (left, third): the third node on the right
        eb = topo.elem_edges[t, at_l]                # (third, right): on the left
        qa, qb = by_bottom[ea], by_bottom[eb]
        u, va, vb = x[rt] - x[lf], x[third] - x[lf], x[rt] - x[third]
        cos_a = np.abs((u.conj() * va).real) / np.abs(va)
        cos_b = np.abs((u.conj() * vb).real) / np.abs(vb)
        take_a = (qa >= 0) | ((qb < 0) & (cos_a >= cos_b))
        out = np.where(take_a, ea, eb)
        rec.append((act, t, e, out, lf, rt, third, take_a))
        lf, rt = np.where(take_a, lf, third), np.where(take_a, third, rt)
        found = np.where(take_a, qa, qb)
        done = found >= 0
        good = done.copy()
        good[done] = (qn[found[done], 0] == lf[done]) & (qn[found[done], 1] == rt[done])  # wall side first
        q[act[good]] = found[good]
        act, e, frm, lf, rt = act[~done], out[~done], t[~done], lf[~done], rt[~done]
    if not rec:
        return q, tuple(np.zeros(0, dtype=dt) for dt in (np.int64,) * 7 + (bool,))
    cols = [np.concatenate(a) for a in zip(*rec)]
    keep = q[cols[0]] >= 0                           # the paths that reached a quad
    return q, tuple(a[keep] for a in cols)


def wall_face_ends(mesh: Mesh, topo: EdgeTopology, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The nodes (a, b) of one-sided edges, in the direction their element runs along them (the domain on the
    left: a quad standing on the face has n0 = a, n1 = b)."""
    h = topo.first[edges]
    c = mesh.corners.ravel()
    return c[h], c[3 * (h // 3) + (h % 3 + 1) % 3]


def quad_links(mesh: Mesh, topo: EdgeTopology) -> QuadLinks:
    """The :class:`QuadLinks` of ``mesh`` (``topo`` its corners' edges), cached on the mesh."""

    def build():
        qe = quad_edges(mesh, topo)
        nq = qe.edges.shape[0]
        pair_of = np.full(mesh.n_elements, -1, dtype=np.int64)
        pair_of[mesh.quads.ravel()] = np.repeat(np.arange(nq), 2)
        by_bottom = np.full(topo.n_edges, -1, dtype=np.int64)
        by_bottom[qe.edges[:, 0]] = np.arange(nq)
        above, up = _stand_on(mesh, topo, by_bottom, pair_of, qe.edges[:, 2], mesh.quads[:, 1], qe.nodes[:, 3],
                              qe.nodes[:, 2])
        walls = np.flatnonzero(topo.second < 0)      # wall faces with a quad on them through triangles
        a, b = wall_face_ends(mesh, topo, walls)
        first, on_wall = _stand_on(mesh, topo, by_bottom, pair_of, walls, np.full(walls.size, -1), a, b)
        quad = np.concatenate([above[up[0]], first[on_wall[0]]])  # the quad above each triangle
        order = np.argsort(quad, kind="stable")      # by quad; each quad's triangles stay in order from below
        cols = [np.concatenate([u, w])[order] for u, w in zip(up[1:], on_wall[1:])]
        quad = quad[order]
        paths = LinkPaths(quad, *cols, np.searchsorted(quad, np.arange(nq + 1)))
        return QuadLinks(above, paths, pair_of, by_bottom)

    return mesh.cached("quad_links", build)


@dataclass(frozen=True)
class LayerColumns:
    """Columns of quads standing on wall faces: each the quad whose bottom edge is the face, then the quad whose
    bottom edge is that one's top edge, and so on; a column also passes through unpaired triangles between two
    of its quads, or between the face and its first quad (what a refinement's transition leaves beside a
    refined column: :class:`LinkPaths`).

    Attributes
    ----------
    quad : (C, K) int64
        0-based quads (rows of ``Mesh.quads``) of each column from the wall up, -1 past its top.
    wall : (C,) int64
        Edge id of the wall face under each column.
    paths : LinkPaths
        The mesh's triangles between quads (``paths.count(quad)`` of them under each quad).
    """

    quad: np.ndarray
    wall: np.ndarray
    paths: LinkPaths

    @property
    def count(self) -> np.ndarray:
        """(C,) int64: the quads in each column."""
        return np.count_nonzero(self.quad >= 0, axis=1)

    def linked(self) -> np.ndarray:
        """(C, K) int64: the triangles under each quad of each column (0 past its top)."""
        return np.where(self.quad >= 0, self.paths.count(np.maximum(self.quad, 0)), 0)


def wall_edge_ids(mesh: Mesh, topo: EdgeTopology, groups) -> np.ndarray:
    """(K,) int64 sorted edge ids of the faces of the boundary groups ``groups`` that are edges of the mesh."""
    ids = [match_faces(topo, mesh.boundaries[g], mesh.n_nodes) for g in groups]
    ids = np.concatenate(ids) if ids else np.zeros(0, dtype=np.int64)
    return np.unique(ids[ids >= 0])


def layer_columns(mesh: Mesh, topo: EdgeTopology, walls: np.ndarray) -> LayerColumns:
    """The columns standing on the wall faces ``walls`` (edge ids), found with the quads' wall-side-first order
    (scatters over the quads, then one gather per level over the columns); a face that is no quad's bottom edge,
    nor the way through unpaired triangles to one, has no column."""
    links = quad_links(mesh, topo)
    walls = np.asarray(walls, dtype=np.int64)
    a, b = wall_face_ends(mesh, topo, walls)
    cur, _ = _stand_on(mesh, topo, links.by_bottom, links.pair_of, walls, np.full(walls.size, -1), a, b)
    keep = cur >= 0
    cur, walls = cur[keep], walls[keep]
    levels = []
    for _ in range(links.above.size + 1):  # a column is at most every quad (no quad stands on two)
        if not (cur >= 0).any():
            break
        levels.append(cur)
        cur = np.where(cur >= 0, links.above[np.maximum(cur, 0)], -1)
    quad = np.stack(levels, axis=1) if levels else np.zeros((walls.size, 0), dtype=np.int64)
    return LayerColumns(quad, walls, links.paths)


def stack_weights(z: np.ndarray, top: np.ndarray, move: np.ndarray, decay: float = STACK_DECAY) -> np.ndarray:
    """The fraction of a wall node's move taken by the nodes of its stack: 1 up to ``(1 - decay) top``, then
    linearly down to 0 at ``top``; the decaying part is never thinner than ``4 move`` (so no layer is squeezed by
    more than a quarter) nor than the stack.

    Parameters
    ----------
    z : (C, L) float64
        Heights of stack nodes above their wall node (0 for the wall node).
    top, move : (C,) float64
        Each stack's height and the length of its wall node's move.

    Examples
    --------
    >>> stack_weights(np.array([[0.0, 0.25, 0.5, 0.75, 1.0]]), np.array([1.0]), np.array([0.01])).tolist()
    [[1.0, 1.0, 1.0, 0.5, 0.0]]
    """
    zone = np.maximum(decay * top, np.minimum(top, 4.0 * move))
    with np.errstate(invalid="ignore", divide="ignore"):
        w = np.clip((top[:, None] - z) / zone[:, None], 0.0, 1.0)
    return np.where(zone[:, None] > 0, w, (z == 0).astype(np.float64))
