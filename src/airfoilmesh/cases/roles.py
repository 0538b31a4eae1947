"""What each boundary group of a mesh is to a solver (wall, far field, inflow, outflow, periodic), the reference
element's chord and quarter chord, and the y+ of the wall cells estimated from a flat-plate correlation.

How the roles are found and why: docs/guide/case.md ("Walls and the other groups").
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, quote
from ..geometry.placement import leading_edge_index, trailing_edge
from ..geometry.wall_units import skin_friction
from ..mesh import Mesh
from ..topology import element_areas, match_faces, mesh_edges
from .flow import Flow

__all__ = ["Roles", "assign_roles", "Reference", "reference", "wall_yplus", "wall_treatment",
           "LOW_RE_YPLUS", "FARFIELD_NAMES", "INFLOW_NAMES", "OUTFLOW_NAMES"]

#: Group names (lower case, ``_`` and ``-`` dropped) taken for the far field, the inflow and the outflow.
FARFIELD_NAMES = ("farfield", "far", "freestream", "bottom", "top", "left", "right", "outer", "boundary")
INFLOW_NAMES = ("inflow", "inlet")
OUTFLOW_NAMES = ("outflow", "outlet")

#: The estimated median y+ of the wall cells' centres below which ``wall = "auto"`` picks the low-Re treatment.
LOW_RE_YPLUS = 2.0


def _word(name: str) -> str:
    return re.sub(r"[_\-\s]", "", name.lower())


@dataclass(frozen=True)
class Roles:
    """Boundary group names by role, each tuple in the mesh's group order.

    ``periodic`` groups are those whose every face is one side of a periodic pair; a mesh with them is a passage,
    whose other non-wall groups are its ``inflow`` and ``outflow`` (there is no ``farfield`` then).
    """

    walls: tuple[str, ...]
    farfield: tuple[str, ...] = ()
    inflow: tuple[str, ...] = ()
    outflow: tuple[str, ...] = ()
    periodic: tuple[str, ...] = ()

    def role_of(self, group: str) -> str:
        """``"wall"``, ``"farfield"``, ``"inflow"``, ``"outflow"`` or ``"periodic"``."""
        for role in ("walls", "farfield", "inflow", "outflow", "periodic"):
            if group in getattr(self, role):
                return "wall" if role == "walls" else role
        raise KeyError(group)

    def to_dict(self) -> dict[str, list[str]]:
        return {k: list(getattr(self, k)) for k in ("walls", "farfield", "inflow", "outflow", "periodic")}


def _periodic_groups(mesh: Mesh) -> set[str]:
    """The groups whose every face has both ends in one periodic group's pairs."""
    out = set()
    for _, pairs in mesh.periodic:
        paired = np.zeros(mesh.n_nodes, dtype=bool)
        paired[np.asarray(pairs).ravel()] = True
        out |= {g for g, f in mesh.boundaries.items() if len(f) and paired[np.asarray(f)].all()}
    return out


def _outer(mesh: Mesh, group: str) -> bool:
    """Whether ``group`` is the domain's outer boundary (named like a far field, inflow or outflow, or spanning the
    mesh's bounding box, as a circular far field's curve does): never a wall, even with a curve."""
    if _word(group) in FARFIELD_NAMES + INFLOW_NAMES + OUTFLOW_NAMES:
        return True
    pts = mesh.nodes[np.unique(mesh.boundaries[group])]
    lo, hi = mesh.nodes.min(axis=0), mesh.nodes.max(axis=0)
    tol = 1e-9 * float(np.max(hi - lo))
    return bool(np.all(np.abs(pts.min(axis=0) - lo) <= tol) and np.all(np.abs(pts.max(axis=0) - hi) <= tol))


def assign_roles(mesh: Mesh, walls: Iterable[str] | None = None, curves: Mapping | None = None,
                 alpha: float = 0.0, where: str = "") -> Roles:
    """The role of every boundary group of ``mesh``.

    The walls are ``walls`` when given, else the groups of ``curves`` (the geometry sidecar's) but the outer
    boundary (a circular far field has a curve too), else the groups that are neither periodic nor named like a
    far field, an inflow or an outflow (:data:`FARFIELD_NAMES`, ...). Of the
    rest, a group named like an inflow or outflow is one; in a mesh with periodic groups the others are the inflow
    when upstream of the walls (along ``alpha``, degrees) and the outflow otherwise; else they are far field.

    Raises
    ------
    InputError
        A named wall that is no group, or no wall group at all (``where`` starts the message, e.g. the mesh file).
    """
    groups = list(mesh.boundaries)
    periodic = _periodic_groups(mesh)
    if walls is not None:
        chosen = list(walls)
        unknown = [w for w in chosen if w not in mesh.boundaries]
        if unknown:
            raise InputError(f"{where}wall group {quote(unknown[0])} is not a boundary group of the mesh; expected "
                             f"some of {', '.join(groups)}")
    elif curves:
        unknown = [g for g in curves if g not in mesh.boundaries]
        if unknown:
            raise InputError(f"{where}the geometry names group {quote(unknown[0])}, which the mesh does not have "
                             f"(its groups: {', '.join(groups)}); expected the sidecar of this mesh")
        chosen = [g for g in curves if not _outer(mesh, g)]
    else:
        outer = FARFIELD_NAMES + INFLOW_NAMES + OUTFLOW_NAMES
        chosen = [g for g in groups if g not in periodic and _word(g) not in outer]
    if not chosen:
        raise InputError(f"{where}no wall group: the groups {', '.join(groups) or '(none)'} are far field, inflow, "
                         "outflow or periodic; expected a geometry sidecar beside the mesh or the walls named "
                         "(--walls A,B)")
    wall_set = set(chosen)
    rest = [g for g in groups if g not in wall_set and g not in periodic]
    inflow = [g for g in rest if _word(g) in INFLOW_NAMES]
    outflow = [g for g in rest if _word(g) in OUTFLOW_NAMES]
    others = [g for g in rest if g not in inflow and g not in outflow]
    farfield: list[str] = []
    if periodic:
        d = np.array([math.cos(math.radians(alpha)), math.sin(math.radians(alpha))])
        centre = mesh.nodes[np.unique(np.concatenate([mesh.boundaries[w].ravel() for w in chosen]))].mean(axis=0)
        for g in others:
            upstream = (mesh.nodes[np.unique(mesh.boundaries[g])].mean(axis=0) - centre) @ d < 0
            (inflow if upstream else outflow).append(g)
    else:
        farfield = others
    order = {g: i for i, g in enumerate(groups)}

    def ordered(names) -> tuple[str, ...]:
        return tuple(sorted(names, key=order.__getitem__))

    return Roles(ordered(chosen), ordered(farfield), ordered(inflow), ordered(outflow), ordered(periodic))


# -------------------------------------------------------------------------------------------- reference
@dataclass(frozen=True)
class Reference:
    """The reference element: its group, chord, leading and trailing edges (2,), and the moment point (2,)."""

    group: str
    chord: float
    leading_edge: np.ndarray
    trailing_edge: np.ndarray

    @property
    def quarter_chord(self) -> np.ndarray:
        """The moment reference point: a quarter of the chord behind the leading edge."""
        return self.leading_edge + 0.25 * (self.trailing_edge - self.leading_edge)


def _diameter(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The two points farthest apart (upstream one first), among the convex hull's vertices."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        p = points[ConvexHull(points).vertices]
    except (QhullError, ValueError):  # fewer than three points, or all on one line
        p = points
    d = ((p[:, None, :] - p[None, :, :]) ** 2).sum(axis=2)
    i, j = np.unravel_index(int(np.argmax(d)), d.shape)
    a, b = p[i], p[j]
    return (a, b) if a[0] <= b[0] else (b, a)


def reference(mesh: Mesh, walls: Iterable[str], curves: Mapping | None = None) -> Reference:
    """The wall of the largest chord: from its curve's points (leading edge the point farthest from the trailing
    edge, docs/reference.md [R13]'s convention) when ``curves`` has it, else the two of its nodes farthest apart.

    Examples
    --------
    >>> m = Mesh([[0.0, 0.0], [2.0, 0.0], [1.0, 1.0]], [[0, 1, 2]], {"Plate": [[0, 1]], "Far": [[1, 2], [2, 0]]})
    >>> ref = reference(m, ["Plate"])
    >>> ref.chord, ref.quarter_chord.tolist()
    (2.0, [0.5, 0.0])
    """
    best = None
    for g in walls:
        curve = (curves or {}).get(g)
        if curve is not None:
            pts = np.asarray(curve.points, dtype=np.float64)
            te = trailing_edge(pts)
            le = pts[leading_edge_index(pts)]
        else:
            le, te = _diameter(mesh.nodes[np.unique(mesh.boundaries[g])])
        chord = float(np.hypot(*(te - le)))
        if best is None or chord > best.chord:
            best = Reference(g, chord, np.array(le, dtype=np.float64), np.array(te, dtype=np.float64))
    if best is None or best.chord == 0:
        raise InputError("the walls have no extent; expected a wall group of two nodes or more")
    return best


# ---------------------------------------------------------------------------------------------- y+
def _cell_centres(mesh: Mesh) -> np.ndarray:
    """(M, 2) centroid of each element's cell: its triangle, or the quad it is half of (area-weighted)."""
    corners = np.asarray(mesh.corners)
    c = mesh.nodes[corners].mean(axis=1)
    quads = np.asarray(mesh.quads)
    if len(quads):
        a = np.abs(element_areas(mesh.nodes, corners[quads.ravel()])).reshape(-1, 2)
        both = (a[:, :1] * c[quads[:, 0]] + a[:, 1:] * c[quads[:, 1]]) / a.sum(axis=1, keepdims=True)
        c[quads[:, 0]] = c[quads[:, 1]] = both
    return c


def wall_yplus(mesh: Mesh, walls: Iterable[str], flow: Flow) -> np.ndarray:
    """Estimated y+ of the centre of each wall cell, for the faces of ``walls`` in their order.

    ``y+ = y u_tau / nu`` with ``y`` the distance of the cell's centre from its wall face and the friction
    velocity ``u_tau = U sqrt(Cf / 2)`` of :func:`skin_friction` at the flow's Reynolds number. OpenFOAM's yPlus
    reports the same quantity; it measured within a factor 2 of this on the three-element airfoil and the blade.
    """
    topo = mesh_edges(mesh)
    centres = _cell_centres(mesh)
    ys = []
    for g in walls:
        faces = np.asarray(mesh.boundaries[g])
        if not len(faces):
            continue
        edge = match_faces(topo, faces, mesh.n_nodes)
        if (edge < 0).any():
            bad = faces[int(np.argmax(edge < 0))].tolist()
            raise InputError(f"wall group {quote(g)}: face {bad} (0-based nodes) is no edge of an element; expected "
                             "faces of the mesh (airfoilmesh verify checks them)")
        elem = topo.first[edge] // 3
        a, b = mesh.nodes[faces[:, 0]], mesh.nodes[faces[:, 1]]
        t = b - a
        d = centres[elem] - a
        ys.append(np.abs(t[:, 0] * d[:, 1] - t[:, 1] * d[:, 0]) / np.hypot(t[:, 0], t[:, 1]))
    y = np.concatenate(ys) if ys else np.zeros(0)
    u_tau = flow.speed * math.sqrt(skin_friction(flow.re) / 2.0)
    return y * u_tau / flow.nu


def wall_treatment(yplus: np.ndarray, setting: str = "auto") -> str:
    """``"low-re"`` or ``"wall-function"``: ``setting`` itself, or for ``"auto"`` low-Re when the median of
    ``yplus`` is below :data:`LOW_RE_YPLUS`."""
    if setting != "auto":
        return setting
    return "low-re" if len(yplus) and float(np.median(yplus)) < LOW_RE_YPLUS else "wall-function"
