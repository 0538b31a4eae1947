"""Element quality: angles, aspect ratio, area ratio between neighbours, and their histograms; for curved
(order > 1) elements the certified scaled Jacobian (min det J / max det J, :mod:`airfoilmesh.highorder`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .mesh import Mesh, as_mesh
from .topology import element_areas, mesh_edges

__all__ = ["quality", "QualityReport", "triangle_angles", "aspect_ratios", "neighbour_area_ratios",
           "layer_report", "LayerReport", "WallLayers", "layer_columns", "text_histogram", "plot_quality",
           "fitted_bins", "ANGLE_BINS", "ASPECT_BINS", "AREA_RATIO_BINS", "SCALED_JACOBIAN_BINS"]

ANGLE_BINS = np.arange(0.0, 181.0, 10.0)
"""Histogram bins of the angles in the text report, degrees (the plots fit theirs to the data, :func:`fitted_bins`)."""
ASPECT_BINS = np.array([1.0, 1.1, 1.25, 1.5, 2.0, 3.0, 5.0, 10.0, 100.0, np.inf])
"""Histogram bins of the aspect ratio (1 = equilateral)."""
AREA_RATIO_BINS = np.array([1.0, 1.25, 1.5, 2.0, 3.0, 5.0, 10.0, 100.0, np.inf])
"""Histogram bins of the largest area ratio to a neighbour."""
SCALED_JACOBIAN_BINS = np.array([-np.inf, 0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.99, 1.0])
"""Histogram bins of the certified scaled Jacobian of curved elements (below 0: not certified valid)."""


def _edge_lengths(nodes: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """(M, 3) length of local face i (opposite corner i)."""
    p = nodes[corners]  # (M, 3, 2)
    d = p[:, [2, 0, 1]] - p[:, [1, 2, 0]]
    return np.hypot(d[..., 0], d[..., 1])


def triangle_angles(nodes: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """Interior angle at each corner of each triangle, in degrees.

    Parameters
    ----------
    nodes : (N, 2) float64
    corners : (M, 3) int64, 0-based

    Returns
    -------
    (M, 3) float64: the angle at corner i (0-based); the three add up to 180 for a valid triangle.
    """
    p = nodes[corners]
    a = p[:, [1, 2, 0]] - p  # corner i -> corner i+1
    b = p[:, [2, 0, 1]] - p  # corner i -> corner i+2
    cross = np.abs(a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0])
    dot = a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]
    return np.degrees(np.arctan2(cross, dot))


def aspect_ratios(nodes: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """Aspect ratio R / (2 r) of each triangle: circumradius over twice the inradius.

    1 for an equilateral triangle, growing without bound as a triangle degenerates (inf at zero area).

    Parameters
    ----------
    nodes : (N, 2) float64
    corners : (M, 3) int64, 0-based

    Returns
    -------
    (M,) float64
    """
    length = _edge_lengths(nodes, corners)
    area = np.abs(element_areas(nodes, corners))
    s = 0.5 * length.sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        # R = abc / (4A), r = A / s  =>  R / (2r) = abc s / (8 A^2)
        ratio = length.prod(axis=1) * s / (8.0 * area * area)
    return np.where(area > 0, ratio, np.inf)


def neighbour_area_ratios(mesh: Mesh) -> np.ndarray:
    """Largest ratio (>= 1) between an element's area and the area of any element sharing an edge with it.

    Returns
    -------
    (M,) float64; 1 for an element without neighbours.
    """
    topo = mesh_edges(mesh)
    area = np.abs(element_areas(mesh.nodes, mesh.corners))
    ee = topo.elem_edges  # (M, 3)
    nb = topo.edge_elems[ee]  # (M, 3, 2)
    me = np.arange(mesh.n_elements)[:, None]
    other = np.where(nb[..., 0] == me, nb[..., 1], nb[..., 0])
    has = other >= 0
    a_other = area[np.maximum(other, 0)]
    a_me = area[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.maximum(a_other / a_me, a_me / a_other)
    r = np.where(has, r, 1.0)
    return r.max(axis=1) if r.size else np.ones(0)


@dataclass(frozen=True, eq=False)
class QualityReport:
    """Quality of a mesh's corner triangles.

    Attributes
    ----------
    min_angle, median_angle, max_angle : float
        Over all corners of all elements, degrees.
    max_aspect_ratio : float
        Largest R / (2 r) (1 = equilateral).
    max_area_ratio : float
        Largest area ratio between two elements sharing an edge (>= 1).
    angles : (M, 3) float64
        Angle at each corner, degrees.
    aspect : (M,) float64
        Aspect ratio of each element.
    area_ratio : (M,) float64
        Largest area ratio of each element to a neighbour.
    scaled_jacobian : (K,) float64 or None
        The certified lower bound of min det J / max det J of each element of order > 1 (1 for one whose nodes
        are straight), in element order; None on a straight mesh.
    curved_elements : (K,) int64 or None
        The 0-based elements ``scaled_jacobian`` is of.
    """

    min_angle: float
    median_angle: float
    max_angle: float
    max_aspect_ratio: float
    max_area_ratio: float
    angles: np.ndarray
    aspect: np.ndarray
    area_ratio: np.ndarray
    scaled_jacobian: np.ndarray | None = None
    curved_elements: np.ndarray | None = None

    @property
    def min_scaled_jacobian(self) -> float | None:
        """The smallest certified scaled Jacobian of the curved elements (None on a straight mesh)."""
        if self.scaled_jacobian is None:
            return None
        return float(self.scaled_jacobian.min()) if self.scaled_jacobian.size else float("nan")

    @property
    def n_elements(self) -> int:
        return int(self.aspect.shape[0])

    def summary(self) -> dict:
        """The scalar numbers, as a dict (JSON-friendly)."""
        d = {"elements": self.n_elements, "min_angle": self.min_angle, "median_angle": self.median_angle,
             "max_angle": self.max_angle, "max_aspect_ratio": self.max_aspect_ratio,
             "max_area_ratio": self.max_area_ratio}
        if self.scaled_jacobian is not None:  # a straight mesh's summary is as it always was
            d.update(curved_elements=int(self.scaled_jacobian.size), min_scaled_jacobian=self.min_scaled_jacobian,
                     scaled_jacobian_histogram=_counts(self.scaled_jacobian, SCALED_JACOBIAN_BINS))
        return d

    def format(self, width: int = 40) -> str:
        """The numbers and a text histogram of each measure, for a terminal."""
        lines = [
            f"elements          {self.n_elements}",
            f"angle (degrees)   min {self.min_angle:.3f}  median {self.median_angle:.3f}  max {self.max_angle:.3f}",
            f"aspect ratio      max {self.max_aspect_ratio:.4g}   (R / 2r, 1 = equilateral)",
            f"area ratio        max {self.max_area_ratio:.4g}   (largest between neighbours)",
            "",
            "angles (all corners)",
            text_histogram(self.angles.ravel(), ANGLE_BINS, width=width, fmt="{:.0f}"),
            "",
            "aspect ratio",
            text_histogram(self.aspect, ASPECT_BINS, width=width, fmt="{:g}"),
            "",
            "area ratio to the largest-differing neighbour",
            text_histogram(self.area_ratio, AREA_RATIO_BINS, width=width, fmt="{:g}"),
        ]
        if self.scaled_jacobian is not None:
            lines[4:4] = [f"scaled Jacobian   min {self.min_scaled_jacobian:.4f} over {self.scaled_jacobian.size} "
                          "curved elements   (min det J / max det J, certified; 1 = straight)"]
            lines += ["", "scaled Jacobian (curved elements)",
                      text_histogram(self.scaled_jacobian, SCALED_JACOBIAN_BINS, width=width, fmt="{:g}")]
        return "\n".join(lines)


def quality(mesh: Mesh) -> QualityReport:
    """Angles, aspect ratios and neighbour area ratios of a mesh (its corner triangles); on a curved mesh also
    the certified scaled Jacobian of its elements of order > 1.

    Parameters
    ----------
    mesh : Mesh

    Returns
    -------
    QualityReport

    Examples
    --------
    >>> from airfoilmesh import Mesh
    >>> square = Mesh([[0, 0], [1, 0], [1, 1], [0, 1]], [[0, 1, 2], [0, 2, 3]],
    ...               {"Bottom": [[0, 1]], "Right": [[1, 2]], "Top": [[2, 3]], "Left": [[3, 0]]})
    >>> q = quality(square)
    >>> round(q.min_angle, 6), round(q.max_angle, 6), round(q.max_aspect_ratio, 4)
    (45.0, 90.0, 1.2071)
    """
    mesh = as_mesh(mesh, "quality")
    nodes, corners = mesh.nodes, mesh.corners
    angles = triangle_angles(nodes, corners)
    aspect = aspect_ratios(nodes, corners)
    ratio = neighbour_area_ratios(mesh)
    empty = corners.shape[0] == 0
    scaled = curved = None
    if mesh.order > 1:
        from .highorder import jacobian_bounds

        starts = np.concatenate([[0], np.cumsum([len(g) for g in mesh.element_groups])])
        high = [i for i, q in enumerate(mesh.orders) if q > 1]
        curved = np.concatenate([np.arange(starts[i], starts[i + 1]) for i in high])
        scaled = np.concatenate([jacobian_bounds(nodes[mesh.element_groups[i]]).scaled for i in high])
    return QualityReport(
        min_angle=float(angles.min()) if not empty else float("nan"),
        median_angle=float(np.median(angles)) if not empty else float("nan"),
        max_angle=float(angles.max()) if not empty else float("nan"),
        max_aspect_ratio=float(aspect.max()) if not empty else float("nan"),
        max_area_ratio=float(ratio.max()) if not empty else float("nan"),
        angles=angles,
        aspect=aspect,
        area_ratio=ratio,
        scaled_jacobian=scaled,
        curved_elements=curved,
    )


# ------------------------------------------------------------------------------------- boundary layers
def layer_columns(mesh: Mesh, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The columns of quads standing on boundary faces: the quad on the face, the quad across its opposite edge...

    Found from the quads alone (:attr:`Mesh.quad_nodes`, any corner order): it holds for any mesh with quads.

    Parameters
    ----------
    mesh : Mesh
    faces : (F, 2) int64
        0-based node pairs.

    Returns
    -------
    quad : (F, K) int64
        The 0-based quad (row of ``mesh.quads``) at level k of the column on face f, -1 above its top.
    bottom : (F, K) int64
        The local edge (0..3) of that quad that faces the wall (edge j runs from corner j to corner j + 1).

    Examples
    --------
    >>> from airfoilmesh import Mesh
    >>> strip = Mesh([[0, 0], [1, 0], [1, 0.1], [0, 0.1], [1, 0.25], [0, 0.25]],
    ...              [[0, 1, 3], [1, 2, 3], [3, 2, 5], [2, 4, 5]], quads=[[0, 1], [2, 3]])
    >>> quad, bottom = layer_columns(strip, [[0, 1]])
    >>> quad.tolist(), bottom.tolist()
    ([[0, 1]], [[0, 0]])
    """
    Q = mesh.quad_nodes
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 2)
    if not len(Q) or not len(faces):
        return np.full((len(faces), 0), -1, dtype=np.int64), np.full((len(faces), 0), -1, dtype=np.int64)
    n = np.int64(mesh.n_nodes)
    a, b = Q.ravel(), np.roll(Q, -1, axis=1).ravel()
    key = np.minimum(a, b) * n + np.maximum(a, b)  # edge j of quad q at 4q + j
    order = np.argsort(key, kind="stable")
    skey = key[order]

    def across(u, v, q):
        """(quad, local edge) of the quad other than q that has edge (u, v); (-1, -1) where none."""
        k = np.minimum(u, v) * n + np.maximum(u, v)
        pos = np.searchsorted(skey, k)
        out_q = np.full(len(k), -1, dtype=np.int64)
        out_j = np.full(len(k), -1, dtype=np.int64)
        for step in (0, 1):  # an edge is in at most two quads
            p = np.minimum(pos + step, len(skey) - 1)
            hit = (skey[p] == k) & (order[p] // 4 != q) & (out_q < 0)
            out_q[hit], out_j[hit] = order[p][hit] // 4, order[p][hit] % 4
        return out_q, out_j

    q, j = across(faces[:, 0], faces[:, 1], np.full(len(faces), -1))
    quads, bottoms = [], []
    while (q >= 0).any():
        quads.append(q)
        bottoms.append(j)
        live = q >= 0
        qq, jj = q[live], j[live]
        nq, nj = across(Q[qq, (jj + 2) % 4], Q[qq, (jj + 3) % 4], qq)
        q = np.full(len(faces), -1, dtype=np.int64)
        j = q.copy()
        q[live], j[live] = nq, nj
    if not quads:
        return np.full((len(faces), 0), -1, dtype=np.int64), np.full((len(faces), 0), -1, dtype=np.int64)
    return np.stack(quads, axis=1), np.stack(bottoms, axis=1)


def _cell_heights(nodes: np.ndarray, Q: np.ndarray, quad: np.ndarray, bottom: np.ndarray):
    """(F, K) wall-normal height of each column cell (the mean distance of its top edge's two corners from its
    bottom edge's line) and its width (the mean length of the two edges); NaN above a column's top."""
    live = quad >= 0
    rows = Q[np.maximum(quad, 0)]                             # (F, K, 4)
    j = np.maximum(bottom, 0)[..., None]
    b0, b1, t0, t1 = (nodes[np.take_along_axis(rows, (j + i) % 4, axis=2)[..., 0]] for i in range(4))
    u = b1 - b0
    base = np.hypot(u[..., 0], u[..., 1])

    def dist(p):
        v = p - b0
        return np.abs(u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]) / np.where(base > 0, base, 1.0)

    height = 0.5 * (dist(t0) + dist(t1))
    width = 0.5 * (base + np.hypot(*(t1 - t0).transpose(2, 0, 1)))
    return np.where(live, height, np.nan), np.where(live, width, np.nan)


@dataclass(frozen=True, eq=False)
class WallLayers:
    """The boundary layers on one wall group, measured (:func:`layer_report`).

    Attributes
    ----------
    target : float or None
        The first-cell height asked for (None: not known, the heights are only measured).
    first_height : (F,) float64
        The measured first-cell height on each face of the group (NaN where no quad stands on it).
    layers : (F,) int64
        The quads in each face's column.
    growth : (G,) float64
        The ratio of the heights of every two consecutive cells of the group's columns.
    max_angle, max_aspect : float
        The largest angle of the columns' triangles (degrees), the largest width / height of their quads.
    midpoints : (F, 2) float64 or None
        The faces' midpoints, where the first heights are plotted along the wall.
    upper : (F,) bool or None
        Whether the domain lies above the face (its left normal points up: an airfoil's upper side).
    """

    target: float | None
    first_height: np.ndarray
    layers: np.ndarray
    growth: np.ndarray
    max_angle: float
    max_aspect: float
    midpoints: np.ndarray | None = None
    upper: np.ndarray | None = None

    @property
    def relative_error(self) -> np.ndarray:
        """(F,) first height / target - 1 (NaN without a target)."""
        if self.target is None:
            return np.full(self.first_height.shape, np.nan)
        return self.first_height / self.target - 1

    def within(self, tolerance: float) -> float:
        """The fraction of the group's faces whose first height is within ``tolerance`` of the target."""
        err = self.relative_error
        return float(np.mean(np.abs(err) <= tolerance)) if err.size and self.target is not None else float("nan")

    def stats(self) -> dict:
        """min / median / max first height, the shares within 5 and 10 %, layers, growth, as a dict."""
        h, g = self.first_height, self.growth

        def pick(f, x):
            return float(f(x)) if np.isfinite(x).any() else float("nan")

        return {"faces": int(h.size), "faces_without_layers": int(np.isnan(h).sum()), "target": self.target,
                "first_min": pick(np.nanmin, h), "first_median": pick(np.nanmedian, h),
                "first_max": pick(np.nanmax, h), "within_5": self.within(0.05), "within_10": self.within(0.10),
                "layers_min": int(self.layers.min()) if h.size else 0,
                "layers_max": int(self.layers.max()) if h.size else 0,
                "growth_min": pick(np.min, g), "growth_median": pick(np.median, g), "growth_max": pick(np.max, g),
                "max_angle": self.max_angle, "max_aspect": self.max_aspect}


@dataclass(frozen=True, eq=False)
class LayerReport:
    """The boundary layers of a mesh, measured on its quads (:func:`layer_report`).

    Attributes
    ----------
    walls : mapping of str to WallLayers
        Per wall group, in the mesh's group order.
    growth : float or None
        The growth ratio asked for (None: not checked).
    max_angle, max_angle_quads : float
        The largest angle of all elements, and of the paired triangles, degrees.
    inverted : int
        Elements whose corners run clockwise or coincide.
    quads : int
        Quads of the mesh.
    """

    walls: dict
    growth: float | None
    max_angle: float
    max_angle_quads: float
    inverted: int
    quads: int

    def growth_within(self, tolerance: float) -> float:
        """The fraction of consecutive-layer ratios within ``tolerance`` of :attr:`growth` (all walls)."""
        g = np.concatenate([w.growth for w in self.walls.values()]) if self.walls else np.zeros(0)
        return float(np.mean(np.abs(g / self.growth - 1) <= tolerance)) if g.size and self.growth else float("nan")

    def format(self) -> str:
        """A table for a terminal: per wall group the first heights against the target, layers, growth, angle."""
        lines = [f"boundary layers   {self.quads} quads; largest angle {self.max_angle:.1f} (quads' triangles "
                 f"{self.max_angle_quads:.1f}); {self.inverted} inverted"]
        for name, w in self.walls.items():
            s = w.stats()
            target = ("no target given" if w.target is None else
                      f"target {w.target:.4g}, median {s['first_median'] / w.target - 1:+.2%}; {s['within_5']:.0%} "
                      f"of {s['faces']} faces within 5 %, {s['within_10']:.0%} within 10 %")
            lines += [f"  {name}",
                      f"    first height    min {s['first_min']:.4g}  median {s['first_median']:.4g}  max "
                      f"{s['first_max']:.4g}   ({target})",
                      f"    growth ratio    min {s['growth_min']:.4g}  median {s['growth_median']:.4g}  max "
                      f"{s['growth_max']:.4g}   (layers per column {s['layers_min']}-{s['layers_max']})",
                      f"    largest angle   {w.max_angle:.1f} degrees; aspect ratio (width / height) max "
                      f"{w.max_aspect:.4g}"]
        if self.growth is not None:
            lines.append(f"  growth within 5 % of {self.growth:g}: {self.growth_within(0.05):.1%} of the layer pairs")
        return "\n".join(lines)

    def summary(self) -> dict:
        """The numbers of :meth:`format` as a dict (JSON-friendly): per wall group :meth:`WallLayers.stats`."""
        return {"quads": self.quads, "max_angle": self.max_angle, "max_angle_quads": self.max_angle_quads,
                "inverted": self.inverted, "growth": self.growth,
                "growth_within_5": self.growth_within(0.05) if self.growth is not None else None,
                "walls": {name: w.stats() for name, w in self.walls.items()}}


def layer_report(mesh: Mesh, target=None, groups=None, growth: float | None = None) -> LayerReport:
    """First-cell heights and growth of a mesh's boundary layers, measured on its quads; angles and aspect ratios.

    Parameters
    ----------
    mesh : Mesh
        A mesh with quads (:attr:`Mesh.quads`), e.g. from ``generate`` with ``boundary_layer``.
    target : float or mapping of str to float, optional
        The first-cell height asked for, or one per group (a group not in the mapping, or None: only measured).
    groups : sequence of str, optional
        The wall groups to measure; default: every boundary group a quad stands on.
    growth : float, optional
        The growth ratio asked for (for :meth:`LayerReport.growth_within`).

    Examples
    --------
    >>> from airfoilmesh import Mesh
    >>> strip = Mesh([[0, 0], [1, 0], [1, 0.1], [0, 0.1], [1, 0.25], [0, 0.25]],
    ...              [[0, 1, 3], [1, 2, 3], [3, 2, 5], [2, 4, 5]], {"wall": [[0, 1]]}, quads=[[0, 1], [2, 3]])
    >>> report = layer_report(strip, 0.1)
    >>> w = report.walls["wall"]
    >>> w.first_height.tolist(), w.layers.tolist(), w.growth.round(6).tolist(), report.inverted
    ([0.1], [2], [1.5], 0)
    """
    mesh = as_mesh(mesh, "layer_report")
    angles = triangle_angles(mesh.nodes, mesh.corners).max(axis=1)
    paired = mesh.quads.ravel()
    if groups is None:
        groups = [g for g, f in mesh.boundaries.items() if layer_columns(mesh, f)[0].size]
    walls = {}
    for g in groups:
        quad, bottom = layer_columns(mesh, mesh.boundaries[g])
        h, width = _cell_heights(mesh.nodes, mesh.quad_nodes, quad, bottom)
        ratio = h[:, 1:] / h[:, :-1]
        cells = quad[quad >= 0]
        t = target.get(g) if isinstance(target, dict) or hasattr(target, "keys") else target
        faces = mesh.boundaries[g]
        a, b = mesh.nodes[faces[:, 0]], mesh.nodes[faces[:, 1]]
        walls[g] = WallLayers(
            target=None if t is None else float(t),
            first_height=h[:, 0] if h.shape[1] else np.full(len(quad), np.nan),
            layers=(quad >= 0).sum(axis=1), growth=ratio[np.isfinite(ratio)],
            max_angle=float(angles[mesh.quads[cells].ravel()].max()) if cells.size else float("nan"),
            max_aspect=float(np.nanmax(width / h)) if cells.size else float("nan"),
            midpoints=0.5 * (a + b), upper=b[:, 0] > a[:, 0])
    area = element_areas(mesh.nodes, mesh.corners)
    return LayerReport(walls, None if growth is None else float(growth),
                       float(angles.max()) if angles.size else float("nan"),
                       float(angles[paired].max()) if paired.size else float("nan"),
                       int((area <= 0).sum()), len(mesh.quads))


def _counts(values: np.ndarray, bins: np.ndarray) -> list[dict]:
    """``[{"from": lo, "to": hi, "count": n}, ...]``: the bins of :func:`text_histogram`, for JSON."""
    idx = np.clip(np.searchsorted(bins, np.minimum(values, bins[-1]), side="right") - 1, 0, len(bins) - 2)
    counts = np.bincount(idx, minlength=len(bins) - 1)
    return [{"from": float(lo) if np.isfinite(lo) else None, "to": float(hi), "count": int(c)}
            for lo, hi, c in zip(bins[:-1], bins[1:], counts)]


def text_histogram(values: np.ndarray, bins: np.ndarray, width: int = 40, fmt: str = "{:g}") -> str:
    """A histogram as text lines ``[lo, hi)  count  ####``; the last bin includes its upper edge.

    Parameters
    ----------
    values : (K,) float
    bins : (B + 1,) increasing bin edges (the last may be inf)
    width : int
        Characters of the longest bar.
    """
    values = np.asarray(values, dtype=np.float64).ravel()
    bins = np.asarray(bins, dtype=np.float64)
    finite_top = bins[-1] if np.isfinite(bins[-1]) else np.inf
    clipped = np.minimum(values, finite_top)
    idx = np.searchsorted(bins, clipped, side="right") - 1
    idx = np.clip(idx, 0, len(bins) - 2)
    counts = np.bincount(idx, minlength=len(bins) - 1)
    top = max(int(counts.max()) if counts.size else 0, 1)
    labels = [f"[{fmt.format(lo)}, {fmt.format(hi) if np.isfinite(hi) else 'inf'})"
              for lo, hi in zip(bins[:-1], bins[1:])]
    lw = max(len(s) for s in labels)
    cw = max(len(str(int(c))) for c in counts)
    rows = []
    for label, c in zip(labels, counts):
        bar = "#" * int(round(width * c / top))
        if c and not bar:
            bar = "."
        rows.append(f"  {label:<{lw}}  {int(c):>{cw}}  {bar}")
    return "\n".join(rows)


def fitted_bins(values: np.ndarray, log: bool = False, count: int = 30) -> np.ndarray:
    """Histogram bin edges fitted to the finite ``values``: 20 to 40 bins of a round width (1, 2, 2.5 or 5 x 10^k)
    over the values' range rounded out to that width, or with ``log`` ``count`` bins of one ratio from the
    smallest value to the largest (ratios >= 1). Constant or no values: one bin around them.

    Examples
    --------
    >>> bins = fitted_bins(np.array([23.9, 117.3]))  # angles in degrees: 38 bins of 2.5
    >>> float(bins[0]), float(bins[-1]), len(bins) - 1
    (22.5, 117.5, 38)
    """
    v = np.asarray(values, dtype=np.float64).ravel()
    v = v[np.isfinite(v)]
    lo, hi = (float(v.min()), float(v.max())) if v.size else (1.0, 1.0)
    if log:
        lo = max(lo, 1e-300)
        hi = max(hi, lo * (1.0 + 1e-9))
        return np.geomspace(lo, hi * (1.0 + 1e-9), count + 1)
    if hi <= lo:
        return np.array([lo - 0.5, hi + 0.5])
    span = hi - lo
    for width in (m * 10.0 ** k for k in range(int(np.floor(np.log10(span))) - 2, 400) for m in (1, 2, 2.5, 5)):
        a, b = np.floor(lo / width) * width, np.ceil(hi / width) * width
        if (b - a) / width <= 40:
            n = max(int(round((b - a) / width)), 1)
            return np.linspace(min(a, lo), max(b, hi), n + 1)  # the rounding never drops an end value
    return np.linspace(lo, hi, 31)  # not reached: a width of 10^k beyond the span always fits


def plot_quality(report: QualityReport, axes=None):
    """Histograms of the angles, aspect ratios and area ratios on three matplotlib axes, and on a curved mesh
    the certified scaled Jacobian of its curved elements on a fourth; bins fitted to the data
    (:func:`fitted_bins`), the ratios on log axes marked "(log scale)", every tick labelled.

    Parameters
    ----------
    report : QualityReport
    axes : sequence of 3 (4 for a curved mesh) matplotlib Axes, optional
        Where to draw; a new Agg figure with those axes is made when omitted.

    Returns
    -------
    The axes (their ``.figure`` can be saved); each histogram is a StepPatch (``get_data()``: counts, bin edges).
    """
    curved = report.scaled_jacobian is not None
    if axes is None:
        from matplotlib.figure import Figure  # no pyplot: no GUI backend, nothing global

        fig = Figure(figsize=(16 if curved else 12, 3.6), layout="constrained")
        axes = fig.subplots(1, 4 if curved else 3)
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullLocator

    def log_ticks(ax, lo, top):
        span = np.log(top / lo) if top > lo else 1.0
        ticks = []
        for v in (1, 1.05, 1.1, 1.2, 1.25, 1.5, 1.75, 2, 2.5, 3, 4, 5, 7.5, 10, 15, 20, 30, 50, 100, 200, 500, 1e3,
                  1e4, 1e5, 1e6):
            # at least a sixth of the axis apart, so that the labels do not run together
            if lo / 1.0001 <= v <= top * 1.0001 and (not ticks or np.log(v / ticks[-1]) >= span / 6):
                ticks.append(v)
        if len(ticks) < 2:  # a narrow range: label its ends
            ticks = [float(f"{lo:.3g}"), float(f"{top:.3g}")]
        ax.xaxis.set_major_locator(FixedLocator(ticks))
        ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))

    def histogram(ax, values, bins, color, xlabel, ylabel, title):
        counts, edges = np.histogram(values[np.isfinite(values)], bins=bins)
        ax.stairs(counts, edges, fill=True, color=color)
        ax.set_xlim(edges[0], edges[-1])
        ax.set_ylim(0, max(int(counts.max(initial=0)), 1) * 1.05)
        ax.xaxis.set_minor_locator(NullLocator())  # no tick without a label
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.set_title(title, y=1.0)

    ax_a, ax_r, ax_q = axes[:3]
    angles = report.angles.ravel()
    histogram(ax_a, angles, fitted_bins(angles), "tab:blue", "angle (degrees)", "corners",
              f"angles: min {report.min_angle:.1f}, max {report.max_angle:.1f}")
    for ax, values, color, xlabel, title in (
            (ax_r, report.aspect, "tab:orange", "aspect ratio R / 2r",
             f"aspect ratio: max {report.max_aspect_ratio:.3g}"),
            (ax_q, report.area_ratio, "tab:green", "largest neighbour area ratio",
             f"area ratio: max {report.max_area_ratio:.3g}")):
        bins = fitted_bins(np.maximum(values, 1.0), log=True)  # ratios >= 1, on log-spaced bins
        ax.set_xscale("log")
        histogram(ax, values, bins, color, f"{xlabel} (log scale)", "elements", title)
        log_ticks(ax, bins[0], bins[-1])
        ax.xaxis.set_minor_locator(NullLocator())
    if curved and len(axes) > 3:
        ax_j = axes[3]
        sj = report.scaled_jacobian
        histogram(ax_j, sj, fitted_bins(sj), "tab:purple", "scaled Jacobian min det J / max det J",
                  "curved elements", f"scaled Jacobian: min {report.min_scaled_jacobian:.3g}")
    return axes
