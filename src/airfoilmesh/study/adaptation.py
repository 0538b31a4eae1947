"""The three-element study's adaptation example: cycles of :func:`~airfoilmesh.refine.adapt` from the coarse mesh,
driven by an analytic indicator peaked at the gaps between the elements (docs/reference.md [R16]).

A script of public calls; ``airfoilmesh adapt`` fed the same indicator writes the same files. The indicator and
why it is so: docs/design/study.md.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..config import Spot, default_spots
from ..formats.gri import write_gri
from ..formats.sidecar import write_sidecar
from ..geometry import AirfoilElement
from ..mesh import Mesh
from ..mesh_quality import triangle_angles
from ..refine import AdaptResult, adapt, write_history, write_parent_map
from ..refine.history import parents_path
from ..topology import element_areas
from ..verification import VerifyReport, verify
from .runner import FigureSpec, listed, view_window

__all__ = ["gap_centres", "centre_sites", "gap_indicator", "run_adaptation", "write_adaptation", "adaptation_section",
           "adaptation_figure", "Adaptation", "AdaptationCycle", "FRACTION", "WIDTH"]

#: The share of elements each cycle marks (``adapt(..., fraction=FRACTION)``); the closure refines a few more.
FRACTION = 0.1
#: The width s of the indicator's Gaussians, in chords c (the radius of the default gap spots).
WIDTH = 0.06


@dataclass(frozen=True, eq=False)
class AdaptationCycle:
    """One cycle of the example.

    Attributes
    ----------
    name : str
        ``"adapt1"``, ``"adapt2"``, ...: the file name of its mesh, without ``.gri``.
    result : AdaptResult
        ``mesh, parents, history`` and what was marked.
    refined : int
        Elements of the cycle's input mesh that were replaced (marked, or split by the closure).
    check : VerifyReport
        The verification of the mesh (with the curves: new wall nodes on their curves).
    min_angle : float
        The smallest angle of the mesh, degrees.
    """

    name: str
    result: AdaptResult
    refined: int
    check: VerifyReport
    min_angle: float

    @property
    def mesh(self) -> Mesh:
        return self.result.mesh


@dataclass(frozen=True, eq=False)
class Adaptation:
    """The example: where its indicator peaks, how wide (s = ``width``, in the mesh's unit; ``chord`` is c), the
    share marked, the input and the cycles."""

    centres: tuple[Spot, ...]
    width: float
    chord: float
    fraction: float
    start: Mesh
    cycles: tuple[AdaptationCycle, ...]

    @property
    def start_angle(self) -> float:
        """The smallest angle of the starting (coarse) mesh, degrees."""
        return float(triangle_angles(self.start.nodes, self.start.corners).min())


def gap_centres(elements: Sequence[AirfoilElement]) -> tuple[Spot, ...]:
    """Where the indicator peaks: the gap between each pair of consecutive elements, placed and named as the
    default refinement spots place them (midway between one element's trailing edge and the next one's leading
    edge, :func:`~airfoilmesh.config.default_spots`); a single element has no gap, and its leading and trailing
    edges (a circle's front and back) stand in."""
    spots = default_spots(elements)
    return spots[1:-1] if len(spots) > 2 else spots


def centre_sites(elements: Sequence[AirfoilElement]) -> str:
    """Where the indicator peaks, in words: ``"the gaps"``, or for one element its two ends, ``"the leading and
    trailing edges"`` (a circle's ``"the front and back"``).

    Examples
    --------
    >>> from airfoilmesh.geometry import three_element
    >>> centre_sites(three_element()), centre_sites(three_element()[1:2])
    ('the gaps', 'the leading and trailing edges')
    """
    if len(elements) > 1:
        return "the gaps"
    prefix = len(elements[0].name) + 1
    a, b = (s.name[prefix:] for s in gap_centres(elements))
    if a.endswith(" edge") and b.endswith(" edge"):
        return f"the {a[:-5]} and {b[:-5]} edges"
    return f"the {a} and {b}"


def gap_indicator(mesh: Mesh, centres: Sequence[Spot], width: float) -> np.ndarray:
    """The example's indicator ``e_K = sqrt(|K|) sum_g exp(-|x_K - x_g|^2 / s^2)``, x_K the centroid of element K.

    Parameters
    ----------
    mesh : Mesh
    centres : sequence of Spot
        The centres x_g (their radius is not used).
    width : float
        s, in the mesh's length unit.

    Returns
    -------
    (M,) float64
        One value per element (finite, >= 0).
    """
    centroid = mesh.nodes[mesh.corners].mean(axis=1)  # (M, 2)
    area = np.abs(element_areas(mesh.nodes, mesh.corners))
    peaks = np.zeros(mesh.n_elements)
    for g in centres:
        d2 = (centroid[:, 0] - g.x) ** 2 + (centroid[:, 1] - g.y) ** 2
        peaks += np.exp(-d2 / width**2)
    return np.sqrt(area) * peaks


def _chord(elements: Sequence[AirfoilElement]) -> float:
    return max(float(np.ptp(e.points[:, 0])) for e in elements)


def run_adaptation(mesh: Mesh, curves: Mapping[str, Any] | None, elements: Sequence[AirfoilElement], cycles: int,
                   fraction: float = FRACTION, width: float = WIDTH, omega: float = 0.1) -> Adaptation:
    """Run the example's cycles in memory, each verified.

    Parameters
    ----------
    mesh : Mesh
        The starting mesh (the study's coarse mesh: no refinement history behind it).
    curves : mapping of str to curve, optional
        Boundary group name -> curve (new wall nodes go on their curves).
    elements : sequence of AirfoilElement
        The geometry: the indicator's centres (:func:`gap_centres`) and its chord c.
    cycles : int
        Number of cycles (0: none).
    fraction, width, omega : float
        The share each cycle marks, s of the indicator in chords, smoothing of the new interior nodes.

    Returns
    -------
    Adaptation
    """
    centres = gap_centres(elements)
    c = _chord(elements)
    s = width * c
    out, history, current = [], None, mesh
    for k in range(1, cycles + 1):
        r = adapt(current, gap_indicator(current, centres, s), fraction=fraction, history=history, curves=curves,
                  omega=omega)
        m = current.n_elements
        refined = int(np.count_nonzero((r.mesh.corners[:m] != current.corners).any(axis=1)))
        angle = float(triangle_angles(r.mesh.nodes, r.mesh.corners).min())
        out.append(AdaptationCycle(f"adapt{k}", r, refined, verify(r.mesh, curves=curves), angle))
        current, history = r.mesh, r.history
    return Adaptation(tuple(centres), s, c, fraction, mesh, tuple(out))


def write_adaptation(example: Adaptation, folder: str | Path, curves: Mapping[str, Any] | None) -> dict[str, Path]:
    """Write every cycle's ``NAME.gri``, ``NAME.history``, ``NAME.parents.txt`` (and with curves the sidecar
    ``NAME.geom.json``) into ``folder``; returns the mesh files by name."""
    folder = Path(folder)
    paths = {}
    for c in example.cycles:
        path = folder / f"{c.name}.gri"
        write_gri(c.mesh, path)
        write_history(path, c.result.history)
        write_parent_map(parents_path(path), c.result.parents)
        if curves:
            write_sidecar(path, curves)
        paths[c.name] = path
    return paths


def adaptation_figure(example: Adaptation, start: str = "coarse", sites: str = "the gaps") -> FigureSpec:
    """The figure of the meshes, one column for the starting mesh (cycle 0, named ``start``) and one per cycle,
    one row per centre, as the study queues its figures: ``(name, caption, plot function, its keyword arguments,
    elements drawn)``; ``sites`` says where the centres are (:func:`centre_sites`)."""
    meshes, labels, windows = [], [], []
    for spot in example.centres:
        window = view_window(spot.x, spot.y, 2.5 * example.width)
        for k, mesh in enumerate([example.start] + [c.mesh for c in example.cycles]):
            meshes.append(mesh)
            labels.append(f"{spot.name}: cycle {k}" + (f" ({start})" if k == 0 else ""))
            windows.append(window)
    n = len(example.cycles)
    where = listed(s.name for s in example.centres)
    caption = (f"The {start} mesh (cycle 0) and the {n} adaptation cycle{'s' if n > 1 else ''} "
               f"({', '.join(c.name + '.gri' for c in example.cycles)}) at {where}: each refines the "
               f"{example.fraction:.0%} of elements with the largest indicator (Gaussians at {sites} times the "
               "element size) and the closure around them.")
    kwargs = dict(meshes=meshes, labels=labels, window=windows, ncols=n + 1, title=f"Adaptation at {where}")
    return "adaptation", caption, "grid_figure", kwargs, sum(m.n_elements for m in meshes)


def adaptation_section(example: Adaptation, figure: str | None = None, start: str = "coarse",
                       sites: str = "the gaps") -> list[str]:
    """The report's section: the indicator, and a row per cycle (elements, marked, refined, angles, checks).

    ``figure`` is the file name of the figure when it was drawn; ``start`` names the starting mesh, ``sites``
    where the indicator peaks (:func:`centre_sites`)."""
    cycles = example.cycles
    n = len(cycles)
    centres = ", ".join(f"{s.name} ({s.x:.4g}, {s.y:.4g})" for s in example.centres)
    shown = f" (figure `{figure}` below)" if figure else ""
    plural = "s" if n > 1 else ""
    lines = [f"## Adaptation: {n} cycle{plural} at {sites}", "",
             f"The adaptation loop (`airfoilmesh adapt`) run {n} time{plural} from the {start} mesh{shown}, each "
             "cycle with the refinement history of the previous one. The indicator, a smooth analytic stand-in for "
             "a solver's, is e_K = sqrt(|K|) Σ_g exp(−|x_K − x_g|² / s²) at the centroid x_K of each element K (|K| "
             f"its area), with the centres x_g at {sites}, {centres}, and s = {example.width / example.chord:g} c (c = "
             f"{example.chord:.4g}, the largest element's extent in x); the factor sqrt(|K|), the element's size, "
             "makes it fall where the mesh is refined, as an error indicator does, so the refinement spreads out "
             f"from {sites}. Each cycle marks the {example.fraction:.0%} of elements with the largest e_K "
             f"(`fraction = {example.fraction:g}`); the red-green closure refines some more. `adaptK.history` is the "
             "history the next cycle reads, `adaptK.parents.txt` the parent of every element in the previous mesh "
             f"({start}.gri for the first) with its reference coordinates.", "",
             "| file | cycle | elements | marked | refined (marked and closure) | min angle | max closure / "
             "perimeter | conforming | oriented | new wall nodes: max distance | verified |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    prev = example.start.n_elements
    for k, c in enumerate(cycles, 1):
        v = c.check
        wall = "not checked" if v.wall is None else f"{v.wall.max_distance:.1e}"
        lines.append(f"| [{c.name}.gri]({c.name}.gri) | {k} | {c.mesh.n_elements} | {c.result.n_marked} | "
                     f"{c.refined} ({c.refined / prev:.1%}) | {c.min_angle:.2f}° | {v.closure_max_relative:.2e} | "
                     f"{'yes' if v.conforming else 'NO'} | {'yes' if v.oriented else 'NO'} | {wall} | "
                     f"{'yes' if v.ok else 'NO'} |")
        prev = c.mesh.n_elements
    worst = min(c.min_angle for c in cycles)
    lines += ["", f"The smallest angle after the cycles is {worst:.2f}°, against {example.start_angle:.2f}° in the "
              f"{start} mesh ({worst / example.start_angle:.2f} of it)."]
    return lines

