"""Unstructured triangular meshes around airfoil elements, made with Gmsh.

The domain is a square far field (``±farfield_half_width``) with one hole per airfoil element. Each airfoil
boundary is its curve (:class:`~airfoilmesh.geometry.BoundaryCurve` or ``CircleCurve``) sampled at the
spacing the mesh wants at the wall: ``wall_size``, finer in the gaps between elements (``gap_size``) and
where the wall turns (at most ``wall_angle`` per span), changing smoothly along the wall. Every sampled span
is its own Gmsh line with a transfinite count of 2 nodes, so Gmsh adds no node on an airfoil and every
airfoil boundary node is a point of its curve. The cell size in the domain is one background field, the
minimum of:

* per class of similar wall spacing s, a ``Threshold`` on a ``Distance`` from those wall points: s at the
  wall, growing by ``growth`` per unit distance up to ``farfield_size``;
* a ``Box`` around the airfoil: ``box_size`` inside, growing at the same rate outside (its ``Thickness``);
* one ``Ball`` per gap between elements (the slat and flap gaps of the preset): ``gap_size`` inside its
  ``Radius``, growing at the same rate outside.

All grow at the same rate, so their minimum is continuous and the cells grade smoothly from the wall to the
far field. A target element count is met by scaling every size with one factor (Gmsh's
``Mesh.MeshSizeFactor`` for the field, the same factor for the wall sampling): the count goes as about
``factor**-2``, so a coarse mesh predicts the factor and one or two corrections land within the tolerance.
Very large targets (``split_above``) are meshed at a quarter (or sixteenth ...) of the count and split
uniformly, the new airfoil nodes moved onto their curves.

The whole Gmsh session lives in :func:`_gmsh_session`; Gmsh's 1-based tags become 0-based indices only in
:func:`_zero_based`. :attr:`GenerateResult.geo` is the same model as a Gmsh ``.geo`` script, to open in the
Gmsh GUI (:func:`_geo_script`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import math
import numbers
import os
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from .errors import ConfigError, GeometryError, InputError
from .mesh import Mesh

__all__ = [
    "MeshSpec",
    "GenerateResult",
    "generate",
    "generate_preset",
    "write_generated",
    "minimum_elements",
    "FARFIELD_GROUPS",
    "ALGORITHMS",
    "PRESET_ELEMENTS",
]

logger = logging.getLogger(__name__)

#: Names of the far-field boundary groups, in the seed's order (its B2E numbers them -1 .. -4).
FARFIELD_GROUPS = ("Bottom", "Right", "Left", "Top")

#: Gmsh 2D meshing algorithms that make triangles (``Mesh.Algorithm``), by name.
ALGORITHMS = MappingProxyType({
    "meshadapt": 1,
    "automatic": 2,
    "delaunay": 5,
    "frontal-delaunay": 6,
    "bamg": 7,
    "frontal-delaunay-quads": 8,
})

#: The seed's coarse mesh: 1,554 triangles.
PRESET_ELEMENTS = 1554

#: Fewest points any airfoil element is sampled with, however coarse the mesh (keeps the shape recognisable).
MIN_WALL_POINTS = 12

#: Largest target accepted (some 8 GB of memory: about 400 bytes per triangle).
MAX_ELEMENTS = 20_000_000

_MAX_STEPS = 14  # meshes tried by the element-count search before giving up


# ------------------------------------------------------------------------------------------------ spec
def _number(name: str, value: Any, *, positive: bool = True, allow_zero: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise ConfigError(f"{name} must be a finite number, got {value!r}")
    value = float(value)
    if positive and (value < 0 or (value == 0 and not allow_zero)):
        raise ConfigError(f"{name} must be {'>= 0' if allow_zero else '> 0'}, got {value!r}")
    return value


@dataclass(frozen=True)
class MeshSpec:
    """What mesh to make: far field, target count, sizes, algorithm.

    Lengths are in the units of the geometry: chords of the main element when it has chord 1 (the preset and
    normalised coordinate files). Invalid values raise :class:`~airfoilmesh.errors.ConfigError` on
    construction; lists (e.g. from a TOML file) are accepted where tuples are shown.

    Parameters
    ----------
    farfield_half_width : float
        The far field is the square ``[-h, h] x [-h, h]`` centred on the origin.
    elements : int or None
        Target element (triangle) count; all sizes are scaled by one factor until the count is within
        ``tolerance`` of it. None meshes with the sizes as given (factor 1).
    tolerance : float
        Relative tolerance on the element count (0.03 = ±3 %).
    wall_size : float
        Cell size at the airfoil walls: the spacing the airfoil curves are sampled at.
    box : (xmin, xmax, ymin, ymax) or None
        The box of the ``Box`` size field; None = the bounding box of the elements grown by ``box_margin``
        on each side (clipped to the far field).
    box_margin : float
        Margin of the automatic box.
    box_size : float
        Cell size inside the box (``Box`` field ``VIn``).
    gap_size : float
        Cell size in the gaps between elements (``Ball`` field ``VIn``), also the wall spacing there.
    gap_radius : float
        Radius of each automatic gap ball (``Ball`` field ``Radius``).
    gaps : sequence of (x, y, radius) or None
        Refined gap balls. None = automatic: one ball at the midpoint of the closest approach of every pair
        of elements that come closer than ``2 * gap_radius`` (for the preset: slat trailing edge to main
        leading edge, and main trailing edge to flap leading edge). An empty sequence turns them off.
    wall_angle : float
        Largest turn of the wall across one span, in degrees: the spacing is at most ``wall_angle`` (in
        radians) times the local radius of curvature, so leading edges get finer spans. 0 turns it off.
    farfield_size : float
        Largest cell size, reached far from the airfoil (``SizeMax``/``VOut`` of every field).
    growth : float
        Increase of the cell size per unit distance away from the wall, the box and the gaps
        (``DistMax`` of the ``Threshold`` and ``Thickness`` of ``Box``/``Ball`` follow from it).
    algorithm : int or str
        Gmsh ``Mesh.Algorithm``: 5 = Delaunay (the seed's), 6 = Frontal-Delaunay, 1 = MeshAdapt,
        2 = automatic, 7 = BAMG, 8 = Frontal-Delaunay for quads; or its name in :data:`ALGORITHMS`.
    smoothing : int
        Gmsh ``Mesh.Smoothing``: Laplacian smoothing steps after meshing (1 is Gmsh's default; 0 is about
        twice as fast for very large meshes, at a small cost in quality).
    split_above : int or None
        Targets above this count are meshed by Gmsh at ``elements / 4**k`` (the smallest k that brings it
        to ``split_above`` or less) and then split uniformly k times (``gmsh.model.mesh.refine``: every
        triangle into 4), the new airfoil boundary nodes moved onto their curves. A split mesh keeps the
        quality of the Gmsh mesh and is made several times faster than meshing the full count directly.
        None always meshes the full count with Gmsh.
    seed : int
        Gmsh ``Mesh.RandomSeed``; with one thread, equal inputs give byte-identical meshes.
    """

    farfield_half_width: float = 100.0
    elements: int | None = PRESET_ELEMENTS
    tolerance: float = 0.03
    wall_size: float = 0.04
    box: tuple[float, float, float, float] | None = None
    box_margin: float = 0.25
    box_size: float = 0.16
    gap_size: float = 0.016
    gap_radius: float = 0.06
    gaps: tuple[tuple[float, float, float], ...] | None = None
    wall_angle: float = 20.0
    farfield_size: float = 50.0
    growth: float = 0.5
    algorithm: int | str = 5
    smoothing: int = 1
    split_above: int | None = 300_000
    seed: int = 1

    def __post_init__(self):
        def put(name, value):
            object.__setattr__(self, name, value)

        for name in ("farfield_half_width", "wall_size", "box_size", "gap_size", "gap_radius",
                     "farfield_size", "growth"):
            put(name, _number(name, getattr(self, name)))
        put("box_margin", _number("box_margin", self.box_margin, allow_zero=True))
        put("wall_angle", _number("wall_angle", self.wall_angle, allow_zero=True))
        if self.wall_angle > 90:
            raise ConfigError(f"wall_angle is the largest turn per wall span in degrees, <= 90; got "
                              f"{self.wall_angle}")

        n = self.elements
        if n is not None:
            if isinstance(n, bool) or not isinstance(n, numbers.Integral):
                raise ConfigError(f"elements must be a whole number of triangles or None, got {n!r}")
            if not 1 <= n <= MAX_ELEMENTS:
                raise ConfigError(f"elements must be between 1 and {MAX_ELEMENTS:,}, got {n}")
            put("elements", int(n))

        tol = _number("tolerance", self.tolerance)
        if tol >= 0.5:
            raise ConfigError(f"tolerance is relative (0.03 = 3 %) and must be < 0.5, got {tol}")
        put("tolerance", tol)

        if self.box is not None:
            box = self.box
            if isinstance(box, (str, bytes)) or not isinstance(box, Sequence) or len(box) != 4:
                raise ConfigError(f"box must be (xmin, xmax, ymin, ymax), got {box!r}")
            box = tuple(_number(f"box[{i}]", v, positive=False) for i, v in enumerate(box))
            if not (box[0] < box[1] and box[2] < box[3]):
                raise ConfigError(f"box must have xmin < xmax and ymin < ymax, got {box}")
            put("box", box)

        if self.gaps is not None:
            if isinstance(self.gaps, (str, bytes)) or not isinstance(self.gaps, Sequence):
                raise ConfigError(f"gaps must be a sequence of (x, y, radius) or None, got {self.gaps!r}")
            gaps = []
            for i, g in enumerate(self.gaps):
                if isinstance(g, (str, bytes)) or not isinstance(g, Sequence) or len(g) != 3:
                    raise ConfigError(f"gaps[{i}] must be (x, y, radius), got {g!r}")
                gaps.append((_number(f"gaps[{i}].x", g[0], positive=False),
                             _number(f"gaps[{i}].y", g[1], positive=False),
                             _number(f"gaps[{i}].radius", g[2])))
            put("gaps", tuple(gaps))

        alg = self.algorithm
        if isinstance(alg, str):
            if alg.lower() not in ALGORITHMS:
                raise ConfigError(f"unknown algorithm {alg!r}; choose one of {', '.join(ALGORITHMS)}")
            alg = ALGORITHMS[alg.lower()]
        if isinstance(alg, bool) or not isinstance(alg, numbers.Integral) or alg not in ALGORITHMS.values():
            choices = ", ".join(f"{v} ({k})" for k, v in ALGORITHMS.items())
            raise ConfigError(f"algorithm must be one of {choices}, got {self.algorithm!r}")
        put("algorithm", int(alg))

        sm = self.smoothing
        if isinstance(sm, bool) or not isinstance(sm, numbers.Integral) or not 0 <= sm <= 100:
            raise ConfigError(f"smoothing must be a whole number of Gmsh smoothing steps, 0..100; got {sm!r}")
        put("smoothing", int(sm))

        if self.split_above is not None:
            sa = self.split_above
            if isinstance(sa, bool) or not isinstance(sa, numbers.Integral) or sa < 1000:
                raise ConfigError(f"split_above must be a whole number >= 1000 or None, got {sa!r}")
            put("split_above", int(sa))

        if isinstance(self.seed, bool) or not isinstance(self.seed, numbers.Integral) or self.seed < 0:
            raise ConfigError(f"seed must be a non-negative integer, got {self.seed!r}")
        put("seed", int(self.seed))

    def replace(self, **changes) -> MeshSpec:
        """A copy with some fields changed; an unknown field is a :class:`ConfigError`."""
        _check_fields(changes)
        return dataclasses.replace(self, **changes)


def _check_fields(changes: Mapping[str, Any]) -> None:
    known = [f.name for f in dataclasses.fields(MeshSpec)]
    unknown = sorted(set(changes) - set(known))
    if unknown:
        raise ConfigError(f"unknown mesh option(s) {', '.join(unknown)}; valid options: {', '.join(known)}")


@dataclass(frozen=True)
class GenerateResult:
    """What :func:`generate` returns.

    Attributes
    ----------
    mesh : Mesh
        The triangles, counter-clockwise, nodes 0-based and compact; boundary groups ``Bottom``, ``Right``,
        ``Left``, ``Top`` then one per airfoil element (its name), faces with the domain on their left.
    curves : mapping of str to curve
        Airfoil group name -> the element's curve (``BoundaryCurve``/``CircleCurve``), for snapping later.
    geo : str
        The Gmsh ``.geo`` script of the final model (built-in kernel: points, lines, curve loops, the plane
        surface, physical curves named as the groups, the size fields, the meshing options): open it in
        Gmsh and mesh 2D to get the same mesh (before any split).
    log : tuple of str
        Gmsh's log messages of the whole session (also sent to the ``airfoilmesh.generate`` logger at DEBUG).
    size_factor : float
        The factor all sizes were scaled by (1.0 when no target was given).
    history : tuple of (float, int)
        Every (size factor, element count) meshed by Gmsh during the count search, in order (counts
        before splitting).
    splits : int
        How many times the Gmsh mesh was split uniformly (see ``MeshSpec.split_above``); the final count
        is ``4**splits`` times the last count of ``history``.
    spec : MeshSpec
        The spec used.
    """

    mesh: Mesh
    curves: Mapping[str, Any]
    geo: str
    log: tuple[str, ...]
    size_factor: float
    history: tuple[tuple[float, int], ...]
    splits: int
    spec: MeshSpec


# ------------------------------------------------------------------------------------------ the model
@dataclass(frozen=True)
class _Field:
    kind: str                      # Gmsh field type
    params: tuple[tuple[str, Any], ...]  # (option, number or tuple of numbers), in writing order


@dataclass(frozen=True)
class _Model:
    """Everything Gmsh is told, in one place: both the API build and the .geo script read it.

    Tags (1-based, Gmsh's): far-field corners are points 1-4 (counter-clockwise from (-h, -h)), its sides
    lines 1-4 (bottom, right, top, left); then each airfoil's points and lines in sample order, line i from
    point i to point i+1 (closing back to the first). Curve loop 1 is the far field, loop k+1 airfoil k.
    """

    half_width: float
    names: tuple[str, ...]
    polygons: tuple[np.ndarray, ...]   # (m_k, 2) sampled airfoil points, first = trailing edge
    fields: tuple[_Field, ...]         # Field[i] is fields[i - 1]; the last one is the background field
    options: tuple[tuple[str, float], ...]

    @property
    def first_tags(self) -> tuple[int, ...]:
        """Tag of the first point (= first line) of each airfoil; one more entry, one past the end."""
        starts = [5]
        for p in self.polygons:
            starts.append(starts[-1] + len(p))
        return tuple(starts)

    def groups(self) -> list[tuple[str, list[int]]]:
        """(name, line tags) of every boundary group, in group order."""
        out = [("Bottom", [1]), ("Right", [2]), ("Left", [4]), ("Top", [3])]
        s = self.first_tags
        out += [(name, list(range(s[k], s[k + 1]))) for k, name in enumerate(self.names)]
        return out


def _box_value(xy: np.ndarray, box, v_in: float, v_out: float, growth: float) -> np.ndarray:
    dx = np.maximum(np.maximum(box[0] - xy[:, 0], xy[:, 0] - box[1]), 0.0)
    dy = np.maximum(np.maximum(box[2] - xy[:, 1], xy[:, 1] - box[3]), 0.0)
    return np.minimum(v_in + growth * np.hypot(dx, dy), v_out)


def _wall_size_at(xy: np.ndarray, spec: MeshSpec, box, gaps) -> np.ndarray:
    """Wall size from the box and gap fields (before curvature and the size factor) at points ``xy``."""
    h = np.full(len(xy), min(spec.wall_size, spec.farfield_size))
    h = np.minimum(h, _box_value(xy, box, spec.box_size, spec.farfield_size, spec.growth))
    for x, y, r in gaps:
        d = np.maximum(np.hypot(xy[:, 0] - x, xy[:, 1] - y) - r, 0.0)
        h = np.minimum(h, np.minimum(spec.gap_size + spec.growth * d, spec.farfield_size))
    return h


def _lipschitz_along(s: np.ndarray, arc: np.ndarray, length: float, rate: float) -> np.ndarray:
    """Largest sizes <= ``s`` that change by at most ``rate`` per unit arc length round a closed curve."""
    a = np.concatenate([arc - length, arc, arc + length])
    v = np.tile(s, 3)
    fwd = rate * a + np.minimum.accumulate(v - rate * a)
    bwd = -rate * a + np.minimum.accumulate((v + rate * a)[::-1])[::-1]
    return np.minimum(fwd, bwd)[len(s):2 * len(s)]


class _WallTable:
    """The wanted wall spacing (before the size factor) at dense points of one curve."""

    def __init__(self, xy: np.ndarray, size: np.ndarray, cap: float):
        from scipy.spatial import cKDTree

        self.xy = xy          # (k, 2) dense points on the curve
        self.size = size      # (k,) wanted spacing there
        self.cap = cap        # largest spacing, whatever the factor: perimeter / MIN_WALL_POINTS
        self._tree = cKDTree(xy)

    def at(self, xy: np.ndarray) -> np.ndarray:
        """Spacing at points on (or next to) the curve: that of the nearest dense point."""
        return self.size[self._tree.query(np.asarray(xy, dtype=float).reshape(-1, 2))[1]]


def _wall_table(element, spec: MeshSpec, box, gaps) -> _WallTable:
    """Wall spacing of one element: wall, box and gap sizes, ``wall_angle`` of turning per span at most
    (curvature), changing along the wall by at most ``growth`` per unit length."""
    fine = np.asarray(element.curve.sample(min(spec.wall_size, spec.gap_size) / 8), dtype=float)
    seg = np.roll(fine, -1, axis=0) - fine
    seg_len = np.hypot(*seg.T)
    arc = np.concatenate([[0.0], np.cumsum(seg_len)[:-1]])
    length = float(seg_len.sum())
    size = _wall_size_at(fine, spec, box, gaps)
    if spec.wall_angle > 0:
        prev = np.roll(seg, 1, axis=0)
        turn = np.abs(np.arctan2(prev[:, 0] * seg[:, 1] - prev[:, 1] * seg[:, 0], (prev * seg).sum(axis=1)))
        kappa = turn / (0.5 * (seg_len + np.roll(seg_len, 1)))
        # A corner (a trailing edge: a turn of more than 45 degrees between dense spans) is no curvature;
        # it takes the curvature of its neighbours.
        corner = turn > np.pi / 4
        kappa[corner] = 0.0
        kappa[corner] = np.maximum(np.roll(kappa, 1), np.roll(kappa, -1))[corner]
        with np.errstate(divide="ignore"):
            size = np.minimum(size, np.radians(spec.wall_angle) / kappa)
    size = _lipschitz_along(size, arc, length, spec.growth)
    return _WallTable(fine, size, length / MIN_WALL_POINTS)


def _auto_box(elements, spec: MeshSpec) -> tuple[float, float, float, float]:
    if spec.box is not None:
        return spec.box
    pts = np.vstack([np.asarray(e.points, dtype=float) for e in elements])
    lo, hi = pts.min(axis=0) - spec.box_margin, pts.max(axis=0) + spec.box_margin
    h = spec.farfield_half_width
    return (max(lo[0], -h), min(hi[0], h), max(lo[1], -h), min(hi[1], h))


def _auto_gaps(elements, spec: MeshSpec) -> tuple[tuple[float, float, float], ...]:
    """Gap balls: the midpoint of the closest approach of each pair of elements closer than 2 radii."""
    if spec.gaps is not None:
        return spec.gaps
    from scipy.spatial import cKDTree

    fine = [np.asarray(e.curve.sample(spec.gap_size / 2), dtype=float) for e in elements]
    gaps = []
    for i in range(len(fine)):
        tree = cKDTree(fine[i])
        for j in range(i + 1, len(fine)):
            d, k = tree.query(fine[j])
            b = int(np.argmin(d))
            if d[b] < 2 * spec.gap_radius:
                mid = (fine[i][k[b]] + fine[j][b]) / 2
                gaps.append((float(mid[0]), float(mid[1]), spec.gap_radius))
    return tuple(gaps)


#: Ratio between the wall sizes of neighbouring Distance/Threshold pairs (see :func:`_model`).
_SIZE_CLASS_RATIO = 1.5


def _model(elements, tables: Sequence[_WallTable], spec: MeshSpec, box, gaps, factor: float) -> _Model:
    """Sample the curves and set up fields and options for one size factor."""
    polygons, sizes = [], []
    for e, table in zip(elements, tables):

        def spacing(xy, table=table):
            return np.minimum(factor * table.at(xy), table.cap)

        p = np.ascontiguousarray(np.asarray(e.curve.sample(spacing), dtype=np.float64))
        if p.ndim != 2 or p.shape[1] != 2 or len(p) < 3:
            raise GeometryError(f"curve of element {e.name!r} sampled to {p.shape}, expected (m >= 3, 2)")
        polygons.append(p)
        sizes.append(np.minimum(table.at(p), table.cap / factor))  # before the factor, like the fields

    starts = [5]
    for p in polygons:
        starts.append(starts[-1] + len(p))
    tags = np.arange(starts[0], starts[-1])
    sizes = np.concatenate(sizes)
    g, big = spec.growth, spec.farfield_size

    # The cell size away from the wall is the wall spacing s(p) of the nearest-ish wall point p grown by
    # `growth` per unit distance: min over p of s(p) + growth * |x - p|. Gmsh's Threshold on a Distance
    # gives that for one s; the wall points are grouped into classes of similar spacing (ratio 1.5), one
    # Distance + Threshold per class with SizeMin = the smallest spacing of the class.
    fields: list[_Field] = []
    thresholds = []
    cls = np.floor(np.log(sizes.max() / sizes) / math.log(_SIZE_CLASS_RATIO) + 1e-9).astype(int)
    for c in np.unique(cls):
        members = cls == c
        smin = float(sizes[members].min())
        fields.append(_Field("Distance", (("PointsList", tuple(int(t) for t in tags[members])),)))
        fields.append(_Field("Threshold", (("InField", len(fields)), ("SizeMin", smin), ("SizeMax", big),
                                           ("DistMin", 0.0), ("DistMax", max(big - smin, 0.0) / g))))
        thresholds.append(len(fields))
    # The seed's box around the airfoil; Thickness makes it grow at the same rate outside.
    fields.append(_Field("Box", (("VIn", spec.box_size), ("VOut", big), ("XMin", box[0]), ("XMax", box[1]),
                                 ("YMin", box[2]), ("YMax", box[3]), ("ZMin", -1.0), ("ZMax", 1.0),
                                 ("Thickness", max(big - spec.box_size, 0.0) / g))))
    thresholds.append(len(fields))
    # The gaps between elements, likewise.
    for x, y, r in gaps:
        fields.append(_Field("Ball", (("VIn", spec.gap_size), ("VOut", big), ("Radius", r),
                                      ("Thickness", max(big - spec.gap_size, 0.0) / g),
                                      ("XCenter", x), ("YCenter", y), ("ZCenter", 0.0))))
        thresholds.append(len(fields))
    fields.append(_Field("Min", (("FieldsList", tuple(thresholds)),)))

    options = (
        ("Mesh.Algorithm", float(spec.algorithm)),
        ("Mesh.MeshSizeFactor", float(factor)),
        # Sizes come from the background field only: not from point sizes, not extended from the
        # boundary (the airfoil spans are fixed by the transfinite lines), not from curvature.
        ("Mesh.MeshSizeFromPoints", 0.0),
        ("Mesh.MeshSizeExtendFromBoundary", 0.0),
        ("Mesh.MeshSizeFromCurvature", 0.0),
        # One thread and a fixed seed: the same inputs give the same mesh, node for node.
        ("General.NumThreads", 1.0),
        ("Mesh.MaxNumThreads1D", 1.0),
        ("Mesh.MaxNumThreads2D", 1.0),
        ("Mesh.RandomSeed", float(spec.seed)),
        ("Mesh.Smoothing", float(spec.smoothing)),
    )
    return _Model(spec.farfield_half_width, tuple(e.name for e in elements), tuple(polygons),
                  tuple(fields), options)


# ---------------------------------------------------------------------------------------- .geo text
def _fmt(v: float) -> str:
    return repr(float(v))  # shortest text that reads back as the same double


def _ranges(tags: Sequence[int]) -> str:
    """Gmsh list text, consecutive runs written as a:b."""
    out, i = [], 0
    tags = list(tags)
    while i < len(tags):
        j = i
        while j + 1 < len(tags) and tags[j + 1] == tags[j] + 1:
            j += 1
        out.append(f"{tags[i]}:{tags[j]}" if j > i + 1 else ", ".join(map(str, tags[i:j + 1])))
        i = j + 1
    return "{" + ", ".join(out) + "}"


def _geo_script(model: _Model, splits: int = 0) -> str:
    """The Gmsh ``.geo`` script of a model (built-in kernel): open it in Gmsh and mesh 2D.

    Deterministic: equal models give equal text. Coordinates are written with ``repr`` so the points read
    back bit for bit.
    """
    h = model.half_width
    s = model.first_tags
    lines = [
        "// Made by airfoilmesh: far field, airfoil elements sampled at the wall size, box and gap size",
        "// fields. Open in Gmsh and mesh in 2D (Mesh > 2D, or `gmsh -2 file.geo`).",
        'SetFactory("Built-in");',
        "",
        f"h = {_fmt(h)};  // far-field half width",
        "Point(1) = {-h, -h, 0};",
        "Point(2) = {h, -h, 0};",
        "Point(3) = {h, h, 0};",
        "Point(4) = {-h, h, 0};",
        "Line(1) = {1, 2};  // Bottom",
        "Line(2) = {2, 3};  // Right",
        "Line(3) = {3, 4};  // Top",
        "Line(4) = {4, 1};  // Left",
        "Curve Loop(1) = {1, 2, 3, 4};",
    ]
    for k, (name, poly) in enumerate(zip(model.names, model.polygons)):
        a, b = s[k], s[k + 1]
        lines += ["", f"// {name}: {len(poly)} points on its curve, first = trailing edge"]
        lines += [f"Point({a + i}) = {{{_fmt(x)}, {_fmt(y)}, 0}};" for i, (x, y) in enumerate(poly)]
        lines += [f"Line({t}) = {{{t}, {t + 1 if t + 1 < b else a}}};" for t in range(a, b)]
        lines.append(f"Curve Loop({k + 2}) = {_ranges(range(a, b))};")
        lines.append(f"Transfinite Curve {_ranges(range(a, b))} = 2;  // no node added between samples")
    lines += ["", f"Plane Surface(1) = {_ranges(range(1, len(model.polygons) + 2))};", ""]
    for i, (name, tags) in enumerate(model.groups(), start=1):
        lines.append(f'Physical Curve("{name}", {i}) = {_ranges(tags)};')
    lines.append(f'Physical Surface("Domain", {len(model.groups()) + 1}) = {{1}};')
    lines.append("")
    for i, f in enumerate(model.fields, start=1):
        lines.append(f"Field[{i}] = {f.kind};")
        for key, val in f.params:
            text = _ranges(val) if isinstance(val, tuple) else (str(val) if key == "InField" else _fmt(val))
            lines.append(f"Field[{i}].{key} = {text};")
    lines.append(f"Background Field = {len(model.fields)};")
    lines.append("")
    for key, val in model.options:
        whole = float(val).is_integer() and key != "Mesh.MeshSizeFactor"
        lines.append(f"{key} = {int(val) if whole else _fmt(val)};")
    if splits:
        lines.append(f"// airfoilmesh then split this mesh uniformly {splits} time(s) (Mesh > Refine by")
        lines.append("// splitting) and moved the new airfoil nodes onto the curves.")
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------------ Gmsh session
class _Log:
    """Gmsh's log messages, in order, with airfoilmesh's own notes between them."""

    def __init__(self, gmsh, lines: list[str]):
        self._gmsh, self._seen, self.lines = gmsh, 0, lines

    def drain(self) -> None:
        """Move the messages Gmsh logged since the last call into ``lines``."""
        messages = self._gmsh.logger.get()
        self.lines.extend(messages[self._seen:])
        self._seen = len(messages)

    def note(self, text: str) -> None:
        self.drain()
        self.lines.append(f"airfoilmesh: {text}")


@contextlib.contextmanager
def _gmsh_session(lines: list[str]) -> Iterator[tuple[Any, _Log]]:
    """Open a Gmsh session, quiet, with its log captured into ``lines``; always finalized on exit.

    Yields the ``gmsh`` module and the :class:`_Log`. A Gmsh error (the API raises a bare ``Exception``)
    is re-raised as :class:`GeometryError` with the last log lines.
    """
    import gmsh  # imported here: the rest of the package does not need it

    if gmsh.isInitialized():
        raise RuntimeError("a Gmsh session is already open in this process; finalize it before generate()")
    # No config files (the same inputs mesh the same everywhere), no SIGINT handler change.
    gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)  # quiet: the log goes to `lines` instead
        gmsh.logger.start()
        log = _Log(gmsh, lines)
        try:
            yield gmsh, log
        except Exception as exc:
            if type(exc) is Exception:  # what the Gmsh API raises
                log.drain()
                tail = "; ".join(lines[-3:])
                more = f" ({tail})" if tail else ""
                raise GeometryError(f"Gmsh could not mesh the domain: {exc}{more}") from exc
            raise
        finally:
            log.drain()
            gmsh.logger.stop()
    finally:
        gmsh.finalize()


def _build(gmsh, model: _Model) -> None:
    """Create ``model`` in the (open, empty) Gmsh session."""
    geo = gmsh.model.geo
    h = model.half_width
    for tag, (x, y) in enumerate([(-h, -h), (h, -h), (h, h), (-h, h)], start=1):
        geo.addPoint(x, y, 0.0, tag=tag)
    for tag in range(1, 5):
        geo.addLine(tag, tag % 4 + 1, tag=tag)
    geo.addCurveLoop([1, 2, 3, 4], tag=1)
    s = model.first_tags
    for k, poly in enumerate(model.polygons):
        a, b = s[k], s[k + 1]
        for i, (x, y) in enumerate(poly.tolist()):
            geo.addPoint(x, y, 0.0, tag=a + i)
        for t in range(a, b):
            geo.addLine(t, t + 1 if t + 1 < b else a, tag=t)
            geo.mesh.setTransfiniteCurve(t, 2)
        geo.addCurveLoop(list(range(a, b)), tag=k + 2)
    geo.addPlaneSurface(list(range(1, len(model.polygons) + 2)), tag=1)
    geo.synchronize()
    for i, (name, tags) in enumerate(model.groups(), start=1):
        gmsh.model.addPhysicalGroup(1, tags, tag=i, name=name)
    gmsh.model.addPhysicalGroup(2, [1], tag=len(model.groups()) + 1, name="Domain")

    field = gmsh.model.mesh.field
    for i, f in enumerate(model.fields, start=1):
        field.add(f.kind, i)
        for key, val in f.params:
            if isinstance(val, tuple):
                field.setNumbers(i, key, list(val))
            else:
                field.setNumber(i, key, val)
    field.setAsBackgroundMesh(len(model.fields))
    for key, val in model.options:
        gmsh.option.setNumber(key, val)


def _zero_based(node_tags: np.ndarray, coords: np.ndarray, triangles: np.ndarray,
                faces: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """The one place where Gmsh's 1-based node tags become 0-based indices.

    Parameters
    ----------
    node_tags : (N,) Gmsh node tags (1-based, any order) with ``coords`` (N, 3) their coordinates.
    triangles : (M, 3) Gmsh node tags of each triangle.
    faces : group name -> (K, 2) Gmsh node tags.

    Returns
    -------
    nodes (n, 2) float64 of the nodes used by triangles, in increasing tag order; triangles (M, 3) and faces
    (K, 2) as 0-based int64 indices into ``nodes``.
    """
    used = np.unique(triangles)
    order = np.argsort(node_tags, kind="stable")
    where = order[np.searchsorted(node_tags, used, sorter=order)]
    if not np.array_equal(node_tags[where], used):
        raise RuntimeError("Gmsh returned triangles referring to unknown nodes")
    nodes = np.ascontiguousarray(coords[where, :2], dtype=np.float64)

    def index(tags):
        i = np.searchsorted(used, tags)
        if tags.size and (i.max() >= len(used) or not np.array_equal(used[i], tags)):
            raise RuntimeError("Gmsh returned a boundary face on a node of no triangle")
        return i.astype(np.int64)

    return nodes, index(triangles), {name: index(f) for name, f in faces.items()}


def _mesh_arrays(gmsh, model: _Model) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """Read the 2D mesh out of Gmsh: 0-based nodes, triangles and boundary faces (not yet oriented)."""
    node_tags, coords, _ = gmsh.model.mesh.getNodes()
    node_tags = np.asarray(node_tags, dtype=np.int64)
    coords = np.asarray(coords, dtype=np.float64).reshape(-1, 3)
    types = gmsh.model.mesh.getElementTypes(2)
    if list(types) != [2]:
        raise GeometryError(f"Gmsh made 2D elements of types {list(types)}, expected only 3-node triangles")
    _, tri = gmsh.model.mesh.getElementsByType(2)
    tri = np.asarray(tri, dtype=np.int64).reshape(-1, 3)
    faces = {}
    for name, tags in model.groups():
        parts = [np.asarray(gmsh.model.mesh.getElementsByType(1, t)[1], dtype=np.int64) for t in tags]
        faces[name] = np.concatenate(parts).reshape(-1, 2)
    return _zero_based(node_tags, coords, tri, faces)


def _oriented(nodes: np.ndarray, tri: np.ndarray, faces: dict[str, np.ndarray], h: float):
    """Counter-clockwise triangles, faces with the domain on their left, far-field nodes on the square."""
    p = nodes
    a, b, c = p[tri[:, 0]], p[tri[:, 1]], p[tri[:, 2]]
    area2 = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    tri = tri.copy()
    flip = area2 < 0
    tri[flip] = tri[flip][:, [0, 2, 1]]
    if not (area2 != 0).all():
        raise GeometryError(f"Gmsh made {int((area2 == 0).sum())} degenerate (zero-area) triangles")

    n = len(p)
    directed = np.sort(np.concatenate([tri[:, 0] * n + tri[:, 1], tri[:, 1] * n + tri[:, 2],
                                       tri[:, 2] * n + tri[:, 0]]))

    def has(keys):
        i = np.minimum(np.searchsorted(directed, keys), len(directed) - 1)
        return directed[i] == keys

    out = {}
    for name, f in faces.items():
        forward = has(f[:, 0] * n + f[:, 1])
        backward = has(f[:, 1] * n + f[:, 0])
        if not (forward ^ backward).all():
            raise GeometryError(f"boundary {name!r} has faces that are not the edge of exactly one triangle")
        f = np.where(forward[:, None], f, f[:, ::-1])
        if not forward.any():
            f = f[::-1]  # the whole group was reversed: keep it a chain in traversal order
        out[name] = np.ascontiguousarray(f)

    nodes = nodes.copy()
    for name, axis, value in (("Bottom", 1, -h), ("Right", 0, h), ("Left", 0, -h), ("Top", 1, h)):
        nodes[out[name].ravel(), axis] = value  # straight sides: exact, whatever Gmsh's parametrisation did
    return nodes, tri, out


# ------------------------------------------------------------------------------------- validation
def minimum_elements(n_airfoils: int) -> int:
    """A lower bound on the element count of any mesh :func:`generate` can make with ``n_airfoils`` holes.

    Each airfoil has at least :data:`MIN_WALL_POINTS` boundary nodes and the square 4; a triangulation of a
    polygon with ``H`` holes and ``V`` boundary nodes (and none inside) has ``V + 2H - 2`` triangles.
    """
    return n_airfoils * MIN_WALL_POINTS + 4 + 2 * n_airfoils - 2


def _validate(elements: Sequence[Any], spec: MeshSpec) -> None:
    """Every check that can be made before Gmsh runs."""
    from .geometry import check_elements

    if not elements:
        raise InputError("generate() needs at least one airfoil element")
    seen = set()
    for e in elements:
        for attr in ("name", "points", "curve"):
            if not hasattr(e, attr):
                raise InputError(f"{e!r} is not an AirfoilElement (no {attr!r})")
        name = e.name
        if not isinstance(name, str) or not name or any(ch.isspace() for ch in name) or '"' in name:
            raise InputError(f"element name {name!r} must be one token (no spaces or quotes): it names a "
                             "boundary group in .gri and .geo files")
        if name in FARFIELD_GROUPS:
            raise InputError(f"element name {name!r} is taken by a far-field group "
                             f"({', '.join(FARFIELD_GROUPS)})")
        if name in seen:
            raise InputError(f"two elements are named {name!r}; boundary group names must be unique")
        seen.add(name)

    check_elements(list(elements), farfield_half_width=spec.farfield_half_width)

    h = spec.farfield_half_width
    if spec.box is not None:
        x0, x1, y0, y1 = spec.box
        if x0 < -h or x1 > h or y0 < -h or y1 > h:
            raise ConfigError(f"box {spec.box} does not fit inside the far field [-{h}, {h}]^2")
    for x, y, r in spec.gaps or ():
        if abs(x) >= h or abs(y) >= h:
            raise ConfigError(f"gap centre ({x}, {y}) is outside the far field [-{h}, {h}]^2")

    if spec.elements is not None:
        low = minimum_elements(len(elements))
        if spec.elements < low:
            raise InputError(
                f"a target of {spec.elements} elements is impossible for {len(elements)} airfoil element(s): "
                f"any mesh has at least {low} triangles ({MIN_WALL_POINTS} nodes per airfoil, 4 far-field "
                "corners); ask for more elements or use elements=None"
            )


# ----------------------------------------------------------------------------------- count search
def _search(count_at: Callable[[float], int], target: int, tolerance: float) -> list[tuple[float, int]]:
    """Size factors tried until the count is within ``tolerance`` of ``target``; returns the history.

    The count goes as ``factor**-p`` with p close to 2 (a 2D mesh of a scaled size field), so the factor
    is corrected in log-log space, the exponent re-estimated from the last two meshes (a secant step) and
    kept inside the bracket found so far (bisection in log when the secant leaves it). A big jump in count
    goes through an intermediate count first, so the exponent is measured before the expensive mesh.
    The last entry is the one that met the tolerance, or the caller raises.
    """
    history: list[tuple[float, int]] = []
    lo = hi = None  # lo: a factor whose count is above target (too fine); hi: below target (too coarse)
    f = 1.0
    p = 2.0
    for _ in range(_MAX_STEPS):
        n = count_at(f)
        history.append((f, n))
        if abs(n - target) <= tolerance * target:
            break
        if n > target:
            lo = f if lo is None else max(lo, f)
        else:
            hi = f if hi is None else min(hi, f)
        if len(history) >= 2:
            (f0, n0), (f1, n1) = history[-2], history[-1]
            if f0 != f1 and n0 != n1 and n0 > 0 and n1 > 0:
                p = min(max(-math.log(n1 / n0) / math.log(f1 / f0), 0.5), 3.0)
        goal = target
        if n < target / 40:  # far too coarse: stop at an affordable intermediate count first
            goal = min(target, max(40 * n, 20_000))
        f_new = f * (max(n, 1) / goal) ** (1.0 / p)
        if lo is not None and hi is not None:
            if not lo < f_new < hi:
                f_new = math.sqrt(lo * hi)
            if hi / lo < 1 + 1e-6:
                break
        f = f_new
    return history


# ------------------------------------------------------------------------------------------ generate
def generate(elements: Sequence[Any], spec: MeshSpec = MeshSpec()) -> GenerateResult:
    """Mesh the domain around airfoil elements with Gmsh.

    Parameters
    ----------
    elements : sequence of AirfoilElement
        The airfoil elements, each with a unique one-token ``name`` (its boundary group) and a ``curve``
        that can ``sample(spacing)`` and ``project(points)``. Their groups follow the four far-field groups,
        in this order.
    spec : MeshSpec
        Far field, target element count, sizes, algorithm.

    Returns
    -------
    GenerateResult
        The mesh (nodes (N, 2) float64; elements (M, 3) int64 0-based, counter-clockwise; boundary groups
        Bottom, Right, Left, Top, then the elements' names, as (K, 2) 0-based node pairs with the domain on
        the left), the curves by group name, the ``.geo`` script, the Gmsh log and the size factor.

    Raises
    ------
    GeometryError
        Overlapping elements, an element crossing the far field, or a domain Gmsh cannot mesh.
    InputError
        A target count that cannot be met (raised before Gmsh runs when it can be predicted).
    ConfigError
        A box or gap outside the far field.
    """
    if not isinstance(spec, MeshSpec):
        raise InputError(f"spec must be a MeshSpec, got {type(spec).__name__}")
    if isinstance(elements, (str, bytes, Mapping)) or not isinstance(elements, Iterable):
        raise InputError(f"elements must be a list of AirfoilElement, got {type(elements).__name__}")
    elements = list(elements)
    _validate(elements, spec)
    box = _auto_box(elements, spec)
    gaps = _auto_gaps(elements, spec)
    tables = [_wall_table(e, spec, box, gaps) for e in elements]

    splits = _splits(spec)
    log: list[str] = []
    state: dict[str, Any] = {}
    with _gmsh_session(log) as (gmsh, session_log):

        def count_at(factor: float) -> int:
            model = _model(elements, tables, spec, box, gaps, factor)
            gmsh.clear()
            _build(gmsh, model)
            gmsh.model.mesh.generate(2)
            state["model"], state["factor"] = model, factor
            n = len(gmsh.model.mesh.getElementsByType(2)[0])
            session_log.note(f"size factor {factor:.6g}: {n} triangles")
            return n

        if spec.elements is None:
            history = [(1.0, count_at(1.0))]
        else:
            goal = spec.elements / 4**splits
            history = _search(count_at, goal, spec.tolerance)
            f, n = history[-1]
            if abs(n - goal) > spec.tolerance * goal:
                best = min(history, key=lambda fn: abs(fn[1] - goal))
                raise InputError(
                    f"could not make {spec.elements} elements to within {spec.tolerance:.0%}: the closest "
                    f"was {best[1] * 4**splits} (size factor {best[0]:.4g}) after {len(history)} meshes; "
                    "ask for a different count, change the sizes, or use elements=None"
                )
        for _ in range(splits):
            gmsh.model.mesh.refine()  # each triangle into 4, each boundary span into 2
            session_log.note("split every triangle into 4")
        model = state["model"]
        nodes, tri, faces = _mesh_arrays(gmsh, model)

    log = _quiet(log)
    for line in log:
        logger.debug("gmsh: %s", line)
    nodes, tri, faces = _oriented(nodes, tri, faces, spec.farfield_half_width)
    if splits:
        nodes = _snapped(nodes, tri, faces, elements)
    mesh = Mesh(nodes, tri, faces)
    return GenerateResult(
        mesh=mesh,
        curves=MappingProxyType({e.name: e.curve for e in elements}),
        geo=_geo_script(model, splits),
        log=tuple(log),
        size_factor=float(state["factor"]),
        history=tuple((float(f), int(n)) for f, n in history),
        splits=splits,
        spec=spec,
    )


def _splits(spec: MeshSpec) -> int:
    """How many times the Gmsh mesh is split uniformly to reach the target (see ``MeshSpec.split_above``)."""
    if spec.elements is None or spec.split_above is None:
        return 0
    k = 0
    while spec.elements / 4**k > spec.split_above:
        k += 1
    return k


def _quiet(log: list[str]) -> list[str]:
    """Gmsh's log without its one-line-per-curve and progress messages (thousands for a fine mesh)."""
    keep = [line for line in log if not line.startswith(("Progress:", "Info: Meshing curve"))]
    dropped = len(log) - len(keep)
    if dropped:
        keep.append(f"airfoilmesh: {dropped} per-curve and progress lines of the Gmsh log left out")
    return keep


def _snapped(nodes: np.ndarray, tri: np.ndarray, faces: Mapping[str, np.ndarray], elements) -> np.ndarray:
    """Nodes with the airfoil boundary nodes added by splitting moved onto their curves.

    Raises GeometryError if that turns a triangle over (it cannot for spans finer than the wall curvature).
    """
    nodes = nodes.copy()
    for e in elements:
        idx = np.unique(faces[e.name])
        closest, _, dist = e.curve.project(nodes[idx])
        moved = dist > 0
        nodes[idx[moved]] = closest[moved]
    p = nodes[tri]
    area2 = ((p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
             - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0]))
    if not (area2 > 0).all():
        bad = int((area2 <= 0).sum())
        raise GeometryError(f"moving the split boundary nodes onto the curves turned {bad} triangles over; "
                            "use a finer wall_size or split_above=None")
    return nodes


def generate_preset(**overrides: Any) -> GenerateResult:
    """Mesh the seed's three-element airfoil (slat, main, flap) with the default spec.

    Parameters
    ----------
    **overrides
        :class:`MeshSpec` fields to change, e.g. ``elements=5000``; an unknown name is a ConfigError.
    """
    from .geometry import three_element

    _check_fields(overrides)
    return generate(three_element(), MeshSpec(**overrides))


def write_generated(result: GenerateResult, gri_path: str | os.PathLike) -> list[Path]:
    """Write a generated mesh: ``OUT.gri``, the Gmsh script ``OUT.geo`` and the sidecar ``OUT.geom.json``.

    Each file is written atomically. The sidecar records which boundary group lies on which curve, so that
    refinement can snap new boundary nodes without the geometry being given again.

    Returns
    -------
    list of Path
        The files written: .gri, .geo, .geom.json.
    """
    from .gri import write_gri
    from .sidecar import write_sidecar
    from .textio import atomic_write

    gri = Path(gri_path)
    return [
        write_gri(result.mesh, gri),
        atomic_write(gri.with_suffix(".geo"), result.geo),
        write_sidecar(gri, result.curves),
    ]
