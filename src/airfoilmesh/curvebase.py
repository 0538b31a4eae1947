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

__all__ = ["STACK_DECAY", "LayerColumns", "QuadEdges", "QuadLinks", "check_curves", "layer_columns", "quad_edges",
           "quad_links", "rough_parameters", "stack_weights", "straight_base", "wall_edge_ids"]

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
            corner[:, k] = np.where(ct[:, 0] == at, 0, np.where(ct[:, 1] == at, 1, 2))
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
class LayerColumns:
    """Columns of quads standing on wall faces: each the quad whose bottom edge is the face, then the quad whose
    bottom edge is that one's top edge, and so on; a column also passes through an unpaired triangle between
    two of its quads (or between the face and its first quad) that has the lower one's top edge and the upper
    one's bottom edge as edges (what a refinement's transition leaves beside a refined column).

    Attributes
    ----------
    quad : (C, K) int64
        0-based quads (rows of ``Mesh.quads``) of each column from the wall up, -1 past its top.
    link : (C, K) int64
        The unpaired triangle below each quad (0-based element) through which the column reaches it, or -1.
    wall : (C,) int64
        Edge id of the wall face under each column.
    """

    quad: np.ndarray
    link: np.ndarray
    wall: np.ndarray

    @property
    def count(self) -> np.ndarray:
        """(C,) int64: the quads in each column."""
        return np.count_nonzero(self.quad >= 0, axis=1)


def wall_edge_ids(mesh: Mesh, topo: EdgeTopology, groups) -> np.ndarray:
    """(K,) int64 sorted edge ids of the faces of the boundary groups ``groups`` that are edges of the mesh."""
    ids = [match_faces(topo, mesh.boundaries[g], mesh.n_nodes) for g in groups]
    ids = np.concatenate(ids) if ids else np.zeros(0, dtype=np.int64)
    return np.unique(ids[ids >= 0])


@dataclass(frozen=True)
class QuadLinks:
    """How the quads of a mesh stand on each other (see :class:`LayerColumns`).

    Attributes
    ----------
    above : (Q,) int64
        The quad standing on each quad's top edge (directly or through an unpaired triangle), -1: none.
    link : (Q,) int64
        The unpaired triangle through which each quad stands on the quad (or wall face) below it, -1: none.
    pair_of : (M,) int64
        The quad of each element, -1: none.
    by_bottom : (E,) int64
        The quad whose bottom edge each edge is, -1: none.
    """

    above: np.ndarray
    link: np.ndarray
    pair_of: np.ndarray
    by_bottom: np.ndarray

    def stand_on(self, topo: EdgeTopology, edges: np.ndarray, below: np.ndarray):
        """The quad standing on each of ``edges`` and the unpaired triangle it does so through (-1: none, or the
        edge is the quad's bottom edge); ``below``: the element under each edge (-1: a wall face)."""
        by_bottom = self.by_bottom
        q = by_bottom[edges]
        two = topo.elems_of(edges)
        t = np.where(two[:, 0] == below, two[:, 1], two[:, 0])
        via = (q < 0) & (t >= 0)
        via[via] = self.pair_of[t[via]] < 0
        link = np.full(edges.size, -1, dtype=np.int64)
        r = np.flatnonzero(via)
        if r.size:
            up = np.max(by_bottom[topo.elem_edges[t[r]]], axis=1)  # a triangle is under one quad at most
            q[r] = up
            link[r[up >= 0]] = t[r[up >= 0]]
        return q, link


def quad_links(mesh: Mesh, topo: EdgeTopology) -> QuadLinks:
    """The :class:`QuadLinks` of ``mesh`` (``topo`` its corners' edges), cached on the mesh."""

    def build():
        qe = quad_edges(mesh, topo)
        nq = qe.edges.shape[0]
        pair_of = np.full(mesh.n_elements, -1, dtype=np.int64)
        pair_of[mesh.quads.ravel()] = np.repeat(np.arange(nq), 2)
        by_bottom = np.full(topo.n_edges, -1, dtype=np.int64)
        by_bottom[qe.edges[:, 0]] = np.arange(nq)
        none = np.zeros(0, dtype=np.int64)
        links = QuadLinks(none, none, pair_of, by_bottom)  # what stand_on needs
        above, via = links.stand_on(topo, qe.edges[:, 2], mesh.quads[:, 1])
        link = np.full(nq, -1, dtype=np.int64)
        link[above[via >= 0]] = via[via >= 0]
        walls = np.flatnonzero(topo.second < 0)  # a quad on a wall face through a triangle
        q, t = links.stand_on(topo, walls, np.full(walls.size, -1))
        link[q[t >= 0]] = t[t >= 0]
        return QuadLinks(above, link, pair_of, by_bottom)

    return mesh.cached("quad_links", build)


def layer_columns(mesh: Mesh, topo: EdgeTopology, walls: np.ndarray) -> LayerColumns:
    """The columns standing on the wall faces ``walls`` (edge ids), found with the quads' wall-side-first order
    (scatters over the quads, then one gather per level over the columns); a face that is no quad's bottom edge,
    nor an edge of an unpaired triangle that is under a quad, has no column."""
    qe = quad_edges(mesh, topo)
    links = quad_links(mesh, topo)
    walls = np.asarray(walls, dtype=np.int64)
    cur, _ = links.stand_on(topo, walls, np.full(walls.size, -1))
    keep = cur >= 0
    cur, walls = cur[keep], walls[keep]
    levels = []
    for _ in range(qe.edges.shape[0] + 1):  # a column is at most every quad (no quad stands on two)
        if not (cur >= 0).any():
            break
        levels.append(cur)
        cur = np.where(cur >= 0, links.above[np.maximum(cur, 0)], -1)
    quad = np.stack(levels, axis=1) if levels else np.zeros((walls.size, 0), dtype=np.int64)
    link = np.where(quad >= 0, links.link[np.maximum(quad, 0)], -1)
    return LayerColumns(quad, link, walls)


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
