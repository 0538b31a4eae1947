"""Verification: closure of every element (the seed's eq. 3), conformity and orientation."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from .mesh import Mesh
from .topology import connectivity, match_faces, mesh_edges

__all__ = ["closure_vectors", "closure_error", "verify", "VerifyReport", "CLOSURE_TOLERANCE"]

CLOSURE_TOLERANCE = 1e-14
"""The bar for closure: max |sum n l| / perimeter over the elements of a valid mesh."""


def closure_vectors(mesh: Mesh) -> tuple[np.ndarray, np.ndarray]:
    """Per element, the sum of outward normal times length over its faces, and its perimeter.

    The normals are the ones in the connectivity (In with its sign for the right element, Bn), so this
    checks the I2E/B2E/In/Bn/length tables, not just the node coordinates.

    Returns
    -------
    sums : (M, 2) float64
    perimeter : (M,) float64
    """
    c = connectivity(mesh)
    m = mesh.n_elements
    wi = c.In * c.Il[:, None]
    wb = c.Bn * c.Bl[:, None]
    sums = np.empty((m, 2))
    for d in range(2):
        sums[:, d] = (np.bincount(c.I2E[:, 0], wi[:, d], minlength=m)
                      - np.bincount(c.I2E[:, 2], wi[:, d], minlength=m)
                      + np.bincount(c.B2E[:, 0], wb[:, d], minlength=m))
    perimeter = (np.bincount(c.I2E[:, 0], c.Il, minlength=m) + np.bincount(c.I2E[:, 2], c.Il, minlength=m)
                 + np.bincount(c.B2E[:, 0], c.Bl, minlength=m))
    return sums, perimeter


def closure_error(mesh: Mesh) -> np.ndarray:
    """|sum over faces of n_outward * length| for every element (the seed's E_e, eq. 3).

    Returns
    -------
    (M,) float64 array; zero to machine precision on a valid mesh.
    """
    sums, _ = closure_vectors(mesh)
    return np.hypot(sums[:, 0], sums[:, 1])


@dataclass(frozen=True)
class VerifyReport:
    """What :func:`verify` found. ``ok`` is True when every check holds."""

    n_nodes: int
    n_elements: int
    n_interior_faces: int
    n_boundary_faces: int
    closure_max: float
    closure_mean: float
    closure_max_relative: float
    clockwise_elements: int
    min_area: float
    nonmanifold_edges: int
    ungrouped_boundary_edges: int
    faces_not_edges: int
    faces_on_interior_edges: int
    faces_in_several_groups: int
    hanging_nodes: int
    unused_nodes: int
    reoriented_elements: int = 0  # clockwise in the file the mesh was read from (Mesh.reoriented_elements)
    tolerance: float = CLOSURE_TOLERANCE

    @property
    def closed(self) -> bool:
        return self.closure_max_relative <= self.tolerance

    @property
    def conforming(self) -> bool:
        return (self.nonmanifold_edges == 0 and self.ungrouped_boundary_edges == 0 and self.faces_not_edges == 0
                and self.faces_on_interior_edges == 0 and self.faces_in_several_groups == 0
                and self.hanging_nodes == 0)

    @property
    def oriented(self) -> bool:
        return self.clockwise_elements == 0 and self.min_area > 0

    @property
    def ok(self) -> bool:
        return self.closed and self.conforming and self.oriented

    def to_dict(self) -> dict:
        d = asdict(self)
        d.update(closed=self.closed, conforming=self.conforming, oriented=self.oriented, ok=self.ok)
        return d

    def format(self) -> str:
        def mark(flag):
            return "ok" if flag else "FAILED"

        n = self.reoriented_elements
        reoriented = f" (reoriented {n} clockwise element{'s' if n != 1 else ''} when read)" if n else ""

        return "\n".join([
            f"nodes                {self.n_nodes}",
            f"elements             {self.n_elements}",
            f"faces                {self.n_interior_faces} interior, {self.n_boundary_faces} boundary",
            f"closure |sum n l|    max {self.closure_max:.3e}, mean {self.closure_mean:.3e}",
            f"  relative to perim. max {self.closure_max_relative:.3e} (bar {self.tolerance:.0e})"
            f"   {mark(self.closed)}",
            f"conformity           {self.nonmanifold_edges} edges in >2 elements, "
            f"{self.ungrouped_boundary_edges} boundary edges in no group, "
            f"{self.faces_not_edges} faces not mesh edges, {self.faces_on_interior_edges} faces on interior "
            f"edges, {self.faces_in_several_groups} faces in several groups, {self.hanging_nodes} hanging nodes"
            f"   {mark(self.conforming)}",
            f"orientation          {self.clockwise_elements} clockwise{reoriented}, smallest area "
            f"{self.min_area:.3e}   {mark(self.oriented)}",
            f"unused nodes         {self.unused_nodes}",
            f"verdict              {'PASS' if self.ok else 'FAIL'}",
        ])


def _hanging_nodes(nodes: np.ndarray, edges: np.ndarray) -> int:
    """Nodes of the given one-sided edges that lie inside another of those edges (a hanging node)."""
    if edges.size == 0:
        return 0
    from scipy.spatial import cKDTree

    a = nodes[edges[:, 0]]
    b = nodes[edges[:, 1]]
    mid = 0.5 * (a + b)
    half = 0.5 * np.hypot(*(b - a).T)
    cand = np.unique(edges.ravel())
    tree = cKDTree(mid)
    hits = tree.query_ball_point(nodes[cand], r=float(half.max()) * (1 + 1e-12))
    count = 0
    for v, near in zip(cand, hits):  # only ungrouped boundary edges: none on a valid mesh, few otherwise
        for e in near:
            if v in edges[e]:
                continue
            d = b[e] - a[e]
            t = np.dot(nodes[v] - a[e], d) / np.dot(d, d)
            w = nodes[v] - a[e]
            off = abs(d[0] * w[1] - d[1] * w[0]) / np.sqrt(np.dot(d, d))
            if 0 < t < 1 and off <= 1e-9 * np.sqrt(np.dot(d, d)):
                count += 1
                break
    return count


def verify(mesh: Mesh) -> VerifyReport:
    """Check a mesh: closure of every element, conformity, orientation. Raises nothing.

    Parameters
    ----------
    mesh : Mesh

    Returns
    -------
    VerifyReport
        ``ok`` is True when the max closure error relative to the element perimeter is at most
        :data:`CLOSURE_TOLERANCE`, every interior edge is shared by exactly two elements, every boundary edge
        is in exactly one group (no hanging node) and every element is counter-clockwise with positive area.
    """
    topo = mesh_edges(mesh)
    c = connectivity(mesh)
    sums, perimeter = closure_vectors(mesh)
    err = np.hypot(sums[:, 0], sums[:, 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = np.where(perimeter > 0, err / perimeter, np.inf)

    faces_not_edges = faces_on_interior = 0
    claimed = np.zeros(topo.n_edges, dtype=np.int64)
    for faces in mesh.boundaries.values():
        ids = match_faces(topo, faces, mesh.n_nodes)
        faces_not_edges += int((ids < 0).sum())
        ids = ids[ids >= 0]
        faces_on_interior += int((topo.second[ids] >= 0).sum())
        np.add.at(claimed, ids, 1)
    unmatched = c.unmatched

    used = np.zeros(mesh.n_nodes, dtype=bool)
    for g in mesh.element_groups:
        used[g.ravel()] = True
    area = c.area
    return VerifyReport(
        n_nodes=mesh.n_nodes,
        n_elements=mesh.n_elements,
        n_interior_faces=int(c.I2E.shape[0]),
        n_boundary_faces=int(c.B2E.shape[0]),
        closure_max=float(err.max()) if err.size else 0.0,
        closure_mean=float(err.mean()) if err.size else 0.0,
        closure_max_relative=float(rel.max()) if rel.size else 0.0,
        clockwise_elements=int((area < 0).sum()),
        min_area=float(area.min()) if area.size else 0.0,
        nonmanifold_edges=int((topo.edge_count > 2).sum()),
        ungrouped_boundary_edges=int(unmatched.size),
        faces_not_edges=faces_not_edges,
        faces_on_interior_edges=faces_on_interior,
        faces_in_several_groups=int((claimed > 1).sum()),
        hanging_nodes=_hanging_nodes(mesh.nodes, topo.nodes_of(unmatched)),
        unused_nodes=int((~used).sum()),
        reoriented_elements=mesh.reoriented_elements,
    )
