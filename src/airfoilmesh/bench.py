"""``airfoilmesh bench``: our operations against the libraries a user would pick instead, on the same meshes.

Annulus meshes around an exact circle with shuffled numbering (ours and the peers), and grid meshes numbered
locally (row by row, as Gmsh numbers) or at random (ours, for the cost's growth with size). Each size and side in
fresh processes, fresh mesh objects per repetition, the best of several runs, tracemalloc peaks; freed memory
kept in the annulus's timing processes unless ``keep_memory=False`` (``--system-malloc``), never in the grids';
each of our operations timed once more in a fresh process of its own with the system allocator (its first call,
as a user sees it); a progress line per operation. The method and the figures: docs/performance.md.
"""

from __future__ import annotations

import contextlib
import dataclasses
import gc
import importlib
import json
import math
import multiprocessing
import os
import platform
import queue as queue_module
import sys
import tempfile
import time
import tracemalloc
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._bench_peers import GRID_NUMBERINGS, WALL_RADIUS, Op, bench_mesh, format_ops, grid_mesh, peer_ops, scaled_note
from .errors import returning_errors
from .mesh import Mesh

__all__ = ["bench_mesh", "grid_mesh", "run_bench", "format_table", "DEFAULT_SIZES", "QUICK_SIZES", "HUGE_SIZES",
           "MESHES"]

DEFAULT_SIZES = (16_000, 64_000, 250_000, 1_000_000, 4_000_000)
QUICK_SIZES = (16_000, 64_000)
HUGE_SIZES = (64_000, 250_000, 1_000_000, 2_000_000, 4_000_000, 8_000_000, 16_000_000)
"""``--huge``: the grid meshes from 64k to 16M elements, where every cost must grow linearly."""
MESHES = ("annulus", *(f"grid-{k}" for k in GRID_NUMBERINGS))
"""The meshes: the annulus (ours and the peers) and the grid, numbered locally or at random (ours)."""


# ----------------------------------------------------------------------------------------- operations
def _ours_adapt(fresh: Callable[[], Mesh], curves: dict, tmp: Path) -> list[Op]:
    """The adaptation loop: one cycle (the 25 % of elements nearest the wall marked, by a smooth indicator: minus
    the centroid's distance to the wall circle, as a boundary-layer indicator would; the history updated),
    reading a one-value-per-element indicator file, writing the parent map, reading and checking a history."""
    from .formats.gri import write_gri
    from .formats.textio import float_table
    from .refine.adapt import adapt, read_indicator
    from .refine.history import find_history, write_history, write_parent_map

    m0 = fresh()
    c = m0.nodes[m0.corners].mean(axis=1)
    indicator = WALL_RADIUS - np.hypot(c[:, 0], c[:, 1])  # largest at the wall
    ind_file = tmp / "indicator.txt"
    ind_file.write_bytes(float_table(indicator))
    done = {}

    def cycle():  # made once, for the rows that time what comes after a cycle
        if not done:
            done["r"] = adapt(fresh(), indicator, fraction=0.25, curves=curves)
            write_gri(done["r"].mesh, tmp / "adapted.gri")
            write_history(tmp / "adapted.gri", done["r"].history)
        return done["r"]

    return [
        Op("adapt cycle 25%", "airfoilmesh", fresh, lambda m: adapt(m, indicator, fraction=0.25, curves=curves)),
        Op("indicator read", "airfoilmesh", fresh, lambda m: read_indicator(ind_file, m)),
        Op("parent map write", "airfoilmesh", lambda: cycle().parents,
           lambda p: write_parent_map(tmp / "adapted.parents.txt", p)),
        Op("history read", "airfoilmesh", lambda: cycle().mesh,
           lambda m: find_history(tmp / "adapted.gri", m)),
    ]


def _ours_curved_refinement(n_elements: int) -> list[Op]:
    """Uniform refinement of an order-3 annulus of a quarter of the size (so that the output has about N
    elements): its wall elements curved (docs/reference.md [R16]), and every element of order 3."""
    from .curving import curve
    from .refine import refine_uniform

    mesh, curves = bench_mesh(max(n_elements // 4, 16))
    ops = []
    for scope in ("wall", "all"):
        q3 = curve(mesh, 3, curves=curves, scope=scope).mesh
        nodes, groups, bnd = q3.nodes, [g.copy() for g in q3.element_groups], dict(q3.boundaries)

        def fresh(nodes=nodes, groups=groups, bnd=bnd):  # a new Mesh: nothing cached from a previous run
            return Mesh(nodes, groups if len(groups) > 1 else groups[0], bnd)

        ops.append(Op("uniform refinement q=3 (N/4 in)", f"airfoilmesh ({scope} q=3)", fresh,
                      lambda m: refine_uniform(m, curves=curves)))
    return ops


def _ours_curving(fresh: Callable[[], Mesh], curves: dict) -> list[Op]:
    """Curving to q = 3 (the wall elements, and every element as Gmsh's setOrder does) and certifying the
    curved elements (det J > 0 from the Bernstein coefficients); the notes give the certified min scaled
    Jacobian of the result."""
    from .curving import curve
    from .highorder import jacobian_bounds

    made = {}

    def curved(scope):  # the curved group's node coordinates, made once (not timed)
        if scope not in made:
            r = curve(fresh(), 3, curves=curves, scope=scope)
            made[scope] = r.mesh.nodes[r.mesh.element_groups[0]]
        return made[scope]

    return [
        Op("curve walls to q=3", "airfoilmesh", fresh, lambda m: curve(m, 3, curves=curves),
           note=lambda r: scaled_note(r.bounds)),
        Op("certify curved elements (walls q=3)", "airfoilmesh", lambda: curved("wall"), jacobian_bounds,
           note=scaled_note),
        Op("curve every element to q=3", "airfoilmesh", fresh, lambda m: curve(m, 3, curves=curves, scope="all"),
           note=lambda r: scaled_note(r.bounds)),
        Op("certify every element (q=3)", "airfoilmesh", lambda: curved("all"), jacobian_bounds, note=scaled_note),
    ]


def _ours_passage(n_elements: int) -> list[Op]:
    """The periodic blade passage (``--preset passage``, docs/reference.md [R15]): connectivity with the periodic
    faces as interior faces and uniform refinement of a passage of about N elements (Gmsh's coarse passage refined
    uniformly), the projection of N points onto its walls, and, at the small sizes only (it does not grow with
    N), the refine size loop from the preset coarse mesh to ~2,000 elements (factor search included).
    """
    from .config import PASSAGE_REFINED_ELEMENTS
    from .generate.passage import PassageMeshSpec, generate_passage
    from .geometry.passage import course_passage
    from .refine import refine_uniform
    from .refine.size import refine_size
    from .sizing import SizingFunction, Walls
    from .topology import connectivity

    passage = course_passage()
    levels = max(0, int(math.floor(math.log(max(n_elements, 1) / 1250, 4))))
    gen = generate_passage(passage, spec=PassageMeshSpec(elements=max(int(round(n_elements / 4**levels)), 1000)))
    curves = dict(gen.curves)
    big = refine_uniform(gen.mesh, curves=curves, levels=levels).mesh if levels else gen.mesh

    fresh = _copier(big)
    walls = Walls(curves, passage.axial)
    rng = np.random.default_rng(0)
    box = passage.boundary()
    points = rng.uniform(box.min(axis=0), box.max(axis=0), (n_elements, 2))
    ops = [Op("connectivity (periodic passage)", "airfoilmesh", fresh, connectivity, elements=big.n_elements),
           Op("uniform refinement (periodic passage)", "airfoilmesh (snapped)", fresh,
              lambda m: refine_uniform(m, curves=curves), elements=big.n_elements),
           Op("wall projection (N points, passage)", "airfoilmesh", lambda: points, walls.project,
              elements=n_elements)]
    if n_elements <= 20_000:
        coarse = generate_passage(passage).mesh
        sizing = SizingFunction.for_walls(walls)
        ops.append(Op(f"refine size loop to ~{PASSAGE_REFINED_ELEMENTS:,} (passage)", "airfoilmesh", _copier(coarse),
                      lambda m: refine_size(m, sizing, elements=PASSAGE_REFINED_ELEMENTS, curves=curves, walls=walls),
                      elements=coarse.n_elements,
                      note=lambda r: f"{r.counts[0]:,} -> {r.mesh.n_elements:,} in {r.cycles} cycles, "
                                     f"max length / h {r.max_ratio:.3f}"))
    return ops


def _copier(m: Mesh) -> Callable[[], Mesh]:
    """A maker of fresh copies of ``m`` (nothing cached on them), its quads included."""
    nodes, tri = m.nodes.copy(), m.elements.copy()
    groups = {k: v.copy() for k, v in m.boundaries.items()}
    pairs = [(k, v.copy()) for k, v in m.periodic]
    quads = m.quads.copy()
    return lambda: Mesh(nodes, tri, groups, pairs, quads=quads)


def _ours_layers(n_elements: int) -> list[Op]:
    """The viscous NACA 0012 preset's layer mesh refined uniformly to about N elements: its uniform refinement
    (N/4 in, walls snapped, the stacks moved with them, the quads kept) and its walls curved to q = 3 (the
    curvature carried up the layers, every moved element certified), beside the isotropic annulus's rows. And,
    at the small sizes only (it does not grow with N), the generation of the viscous presets (at most 2 s
    each): the TMR's NACA 0012 and the three-element airfoil with layers of y+ = 1."""
    from .config import preset_config
    from .curving import curve
    from .generate import generate
    from .refine import refine_uniform

    naca = generate(*(lambda c: (c.elements, c.spec))(preset_config("naca0012")))
    curves = dict(naca.curves)
    levels = max(0, int(round(math.log(max(n_elements, 1) / naca.mesh.n_elements, 4))))
    inner = refine_uniform(naca.mesh, curves=curves, levels=levels - 1).mesh if levels > 1 else naca.mesh
    outer = refine_uniform(inner, curves=curves).mesh if levels else naca.mesh
    ops = [Op("uniform refinement (layer mesh, N/4 in)", "airfoilmesh (snapped)", _copier(inner),
              lambda m: refine_uniform(m, curves=curves), elements=inner.n_elements,
              note=lambda r: f"{len(r.mesh.quads):,} quads"),
           Op("curve walls to q=3 (layer mesh)", "airfoilmesh", _copier(outer), lambda m: curve(m, 3, curves=curves),
              elements=outer.n_elements, note=lambda r: scaled_note(r.bounds))]
    if n_elements > 20_000:
        return ops
    for name, preset in (("generate NACA 0012 preset (layers, y+ 1)", "naca0012"),
                         ("generate three-element with layers (y+ 1)", "three-element-viscous")):
        cfg = preset_config(preset)
        made = generate(cfg.elements, cfg.spec).mesh
        ops.append(Op(name, "airfoilmesh (Gmsh)", lambda cfg=cfg: cfg, lambda c: generate(c.elements, c.spec),
                      elements=made.n_elements,
                      note=lambda r: f"{r.mesh.n_elements:,} elements, {len(r.mesh.quads):,} quads"))
    return ops


def _our_families(mesh: Mesh, curves: dict, marked: np.ndarray, tmp: Path) -> list[Callable[[], list[Op]]]:
    """Our operations on the annulus as families, each built when called (a family shares its inputs), so that
    a process timing one first call builds only that operation's family."""
    from .formats.gri import read_gri, write_gri
    from .partitioning import partition
    from .refine import refine_marked, refine_uniform
    from .topology import connectivity

    nodes, tri, groups = mesh.nodes.copy(), mesh.elements.copy(), {k: v.copy() for k, v in mesh.boundaries.items()}

    def fresh():
        return Mesh(nodes, tri, groups)

    gri = tmp / "bench.gri"

    def written():
        m = fresh()
        write_gri(m, gri)
        return gri

    return [
        lambda: [Op("uniform refinement", "airfoilmesh (snapped)", fresh, lambda m: refine_uniform(m, curves=curves)),
                 Op("uniform refinement", "airfoilmesh (straight)", fresh, lambda m: refine_uniform(m)),
                 Op("local refinement 10%", "airfoilmesh", fresh, lambda m: refine_marked(m, marked, omega=0.0))],
        lambda: _ours_curved_refinement(mesh.n_elements),
        lambda: _ours_curving(fresh, curves),
        lambda: [Op("connectivity", "airfoilmesh", fresh, connectivity),
                 Op("file write", "airfoilmesh .gri", fresh, lambda m: write_gri(m, gri)),
                 Op("file read", "airfoilmesh .gri", written, read_gri)],
        lambda: _ours_adapt(fresh, curves, tmp),
        lambda: _ours_passage(mesh.n_elements),
        lambda: _ours_layers(mesh.n_elements),
        lambda: _ours_formats(fresh, tmp),
        lambda: [Op(f"partition {PARTITION_PARTS} parts", "airfoilmesh", fresh,
                    lambda m: partition(m, PARTITION_PARTS))],
    ]


def _ours(mesh: Mesh, curves: dict, marked: np.ndarray, tmp: Path) -> list[Op]:
    """Our operations on the annulus, in the table's order."""
    return [op for family in _our_families(mesh, curves, marked, tmp) for op in family()]


def _grid_ops(mesh: Mesh, tmp: Path) -> list[Op]:
    """The operations timed on the grid meshes, where the cost of each must grow linearly with the size: the
    edges and connectivity, the .gri file both ways, uniform and local refinement (the 10 % of elements nearest
    the left side)."""
    from .formats.gri import read_gri, write_gri
    from .refine import refine_marked, refine_uniform
    from .topology import connectivity

    nodes, tri, groups = mesh.nodes, mesh.elements, dict(mesh.boundaries)
    x = nodes[mesh.corners].mean(axis=1)[:, 0]
    marked = np.argsort(x, kind="stable")[: mesh.n_elements // 10]

    def fresh():
        return Mesh(nodes, tri, groups)

    gri = tmp / "grid.gri"

    def written():
        write_gri(fresh(), gri)
        return gri

    return [Op("connectivity", "airfoilmesh", fresh, connectivity),
            Op("file write", "airfoilmesh .gri", fresh, lambda m: write_gri(m, gri)),
            Op("file read", "airfoilmesh .gri", written, read_gri),
            Op("uniform refinement", "airfoilmesh (straight)", fresh, lambda m: refine_uniform(m, None)),
            Op("local refinement 10%", "airfoilmesh", fresh, lambda m: refine_marked(m, marked, omega=0.0))]


def _families(n: int, side: str, tmp: Path) -> tuple[str, int, list[Callable[[], list[Op]]]]:
    """The mesh's name, its element count and the families of operations of one side at about ``n`` elements."""
    if side.startswith("grid-"):
        mesh = grid_mesh(n, side.removeprefix("grid-"))
        return side, mesh.n_elements, [lambda: _grid_ops(mesh, tmp)]
    mesh, curves = bench_mesh(n)
    m = mesh.n_elements
    centroid_r = np.hypot(*mesh.nodes[mesh.elements].mean(axis=1).T)
    marked = np.argsort(centroid_r, kind="stable")[: m // 10]  # the 10 % nearest the wall
    if side == "ours":
        return "annulus", m, _our_families(mesh, curves, marked, tmp)
    return "annulus", m, [lambda: peer_ops(mesh, curves, marked, tmp)]


PARTITION_PARTS = 64


def _ours_formats(fresh: Callable[[], Mesh], tmp: Path) -> list[Op]:
    ops = []
    for label, suffix, write, read, _ in format_ops():
        path = tmp / f"ours{suffix}"

        def written(write=write, path=path):
            write(fresh(), path)
            return path

        ops += [Op(f"write {label}", "airfoilmesh", fresh, lambda m, write=write, path=path: write(m, path)),
                Op(f"read {label}", "airfoilmesh", written, read)]
    return ops


# -------------------------------------------------------------------------------------------- timing
@dataclass
class Row:
    operation: str
    library: str
    elements: int
    seconds: float | None
    peak_bytes: int | None = None
    note: str = ""
    mesh: str = "annulus"
    first: float | None = None  # the first call in a fresh process with the system allocator, as a user sees it

    @property
    def ours(self) -> bool:
        return self.library.startswith("airfoilmesh")

    def progress(self, first: bool = False) -> str:
        """The progress line of this row once timed (``first``: once its first call is timed too)."""
        what = f"{self.elements:,} elements, {self.mesh}: {self.operation}, {self.library}"
        if first:
            return f"{what}: first call {self.first:.3f} s"
        return f"{what}: {self.note or 'not timed'}" if self.seconds is None else f"{what}: {self.seconds:.3f} s"


def _time(op: Op, repeat: int) -> float:
    best = math.inf
    for _ in range(repeat):
        inputs = op.setup()
        gc.collect()
        t0 = time.perf_counter()
        op.run(inputs)
        best = min(best, time.perf_counter() - t0)
        if op.teardown:
            op.teardown(inputs)
        del inputs
    return best


def _note(op: Op) -> str:
    """``op.note`` of the output of one more (untimed) run, or ""."""
    if op.note is None:
        return ""
    inputs = op.setup()
    try:
        return op.note(op.run(inputs))
    finally:
        if op.teardown:
            op.teardown(inputs)


def _peak(op: Op) -> int | None:
    if not op.memory:
        return None
    inputs = op.setup()
    gc.collect()
    tracemalloc.start()
    try:
        op.run(inputs)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
        if op.teardown:
            op.teardown(inputs)


@dataclass
class BenchResult:
    rows: list[Row] = field(default_factory=list)
    slopes: dict[str, float] = field(default_factory=dict)
    machine: str = ""
    date: str = ""
    slope_from: int = 50_000
    missing_peers: list[str] = field(default_factory=list)


# peer library -> the module it is imported as; all come with the bench extra
PEERS = {"scikit-fem": "skfem", "meshio": "meshio"}
INSTALL_PEERS = "pip install 'airfoilmesh[bench]' (from a source checkout: pip install '.[bench]')"


def missing_peers() -> list[str]:
    """The peer libraries that cannot be imported here: the ``bench`` extra is not (fully) installed."""
    missing = []
    for name, module in PEERS.items():
        try:
            importlib.import_module(module)
        except ImportError:
            missing.append(name)
    return missing


def missing_peers_note(missing: list[str]) -> str:
    """One line saying which peers are left out and how to install them."""
    return (f"peers not installed, left out of the comparison: {', '.join(missing)}; "
            f"install them with {INSTALL_PEERS}")


# glibc malloc settings of the child processes when freed memory is kept (see the module docstring)
KEEP_MEMORY_ENV = {"MALLOC_MMAP_MAX_": "0", "MALLOC_TRIM_THRESHOLD_": str(1 << 40)}


@contextlib.contextmanager
def _environ(extra: dict[str, str]):
    """``os.environ`` with ``extra`` set, for the processes started inside (spawn copies the environment)."""
    saved = {k: os.environ.get(k) for k in extra}
    os.environ.update(extra)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


_PROGRESS = None  # in a child process: the queue its progress lines go to


def _child_start(queue) -> None:
    """A child process's start: its progress lines go to ``queue``; its standard output to nothing, where the
    libraries timed print (meshio prints a blank line per .msh read): the parent's output is the table alone."""
    global _PROGRESS
    _PROGRESS = queue
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.close(devnull)
    sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - the child's stdout for its whole life


def _progress(line: str) -> None:
    if _PROGRESS is not None:
        _PROGRESS.put(line)


def _pool(ctx, env: dict[str, str], queue=None, fresh: bool = False):
    """A pool of one worker with ``env`` set (``fresh``: a new process for every task)."""
    with _environ(env):
        return ctx.Pool(1, initializer=_child_start, initargs=(queue,), maxtasksperchild=1 if fresh else None)


def _in_child(pool, fn: Callable, args: tuple, timeout: float | None, queue=None,
              log: Callable[[str], None] = lambda s: None):
    """``fn(*args)`` in ``pool``'s worker; its error is raised here; TimeoutError after ``timeout`` seconds. The
    progress lines the worker puts in ``queue`` are given to ``log`` as they come."""
    pending = pool.apply_async(returning_errors, (fn, args))
    start = time.perf_counter()
    while True:
        try:
            ok, value = pending.get(0.05 if queue is not None else timeout)
            break
        except multiprocessing.TimeoutError:
            if queue is None or (timeout is not None and time.perf_counter() - start > timeout):
                raise TimeoutError(f"bench: a worker process gave no answer within {timeout:g} s") from None
        _drain(queue, log)
    _drain(queue, log)
    if not ok:
        raise value
    return value


def _drain(queue, log: Callable[[str], None]) -> None:
    while queue is not None:
        try:
            log(queue.get_nowait())
        except queue_module.Empty:
            return


def run_bench(sizes=DEFAULT_SIZES, repeat: int = 3, cap: float = 60.0, memory: bool = True,
              peers: bool = True, log: Callable[[str], None] = lambda s: None,
              slope_from: int = 50_000, keep_memory: bool = True, timeout: float | None = None,
              meshes=MESHES, first_calls: bool = True) -> BenchResult:
    """Time every operation at every size; see the module docstring.

    Parameters
    ----------
    sizes : sequence of int
        Target element counts.
    repeat : int
        Runs per measurement (the best is kept); sizes of 1M and more use at most 2.
    cap : float
        A peer whose run takes longer than this (seconds) is skipped at the larger sizes.
    memory, peers, first_calls : bool
        Also measure the tracemalloc peak of each operation (one more run); time the peer libraries on the
        annulus (those not installed are named in ``missing_peers`` and warned about); time each of our
        operations once more in a fresh process with the system allocator.
    log : callable
        Given a progress line as each operation is timed.
    slope_from : int
        Smallest size that enters the log-log slopes (the issue's: from 64k up).
    keep_memory : bool
        Run the annulus's timing processes with :data:`KEEP_MEMORY_ENV` (the grids' always run without).
    timeout : float, optional
        Seconds one process may take before the run fails with a TimeoutError (None: no limit); an error in a
        child process is raised here.
    meshes : sequence of str
        Of :data:`MESHES`.
    """
    result = BenchResult(machine=f"{platform.machine()}, {platform.python_implementation()} "
                                 f"{platform.python_version()}, numpy {np.__version__}, "
                                 f"{'freed memory kept' if keep_memory else 'system malloc'} (annulus)",
                         date=time.strftime("%Y-%m-%d"))
    peers = peers and "annulus" in meshes
    if peers:
        result.missing_peers = missing_peers()
        if result.missing_peers:
            warnings.warn(missing_peers_note(result.missing_peers), stacklevel=2)
    unknown = sorted(set(meshes) - set(MESHES))
    if unknown:
        raise ValueError(f"unknown bench meshes {unknown}; expected some of {', '.join(MESHES)}")
    sides = (["ours", *(["peers"] if peers else [])] if "annulus" in meshes else []) + [
        k for k in MESHES[1:] if k in meshes]
    skipped: dict[tuple[str, str], int] = {}
    # Each size, and each side, runs in a fresh process: one library's memory churn (GBs at 4M elements) must not
    # slow the next one down.
    ctx = multiprocessing.get_context("spawn")
    queue = ctx.Queue()
    with tempfile.TemporaryDirectory(prefix="airfoilmesh-bench-") as tmpdir:
        for n in sizes:
            for side in sides:
                env = KEEP_MEMORY_ENV if keep_memory and not side.startswith("grid-") else {}
                with _pool(ctx, env, queue) as pool:
                    rows, where = _in_child(pool, _measure, (n, side, repeat, memory, dict(skipped), cap, tmpdir),
                                            timeout, queue, log)
                if first_calls and side != "peers":
                    with _pool(ctx, {}, queue, fresh=True) as pool:
                        for r, (f, k) in zip(rows, where):
                            if r.seconds is not None:
                                r.first = _in_child(pool, _first_call, (n, side, f, k, tmpdir), timeout, queue, log)
                                log(r.progress(first=True))
                for r in rows:
                    result.rows.append(r)
                    if r.seconds is not None and not r.ours and r.seconds > cap:
                        skipped[(r.operation, r.library)] = r.elements
    result.slopes = _slopes(result.rows, slope_from)
    result.slope_from = slope_from
    return result


def _measure(n: int, side: str, repeat: int, memory: bool, skipped: dict, cap: float,
             tmpdir: str) -> tuple[list[Row], list[tuple[int, int]]]:
    """Time one side ("ours", "peers" or a grid mesh) at one size; runs in a child process. Returns the rows and,
    for each, its family and place in it (:func:`_first_call` times it again from those)."""
    name, m, families = _families(n, side, Path(tmpdir))
    reps = repeat if m < 1_000_000 else min(repeat, 2)
    rows, where = [], []
    for f, family in enumerate(families):
        for k, op in enumerate(family()):
            key = (op.name, op.library)
            if key in skipped:
                row = Row(op.name, op.library, op.elements or m, None, None, f"skipped: over {cap:g} s at "
                          f"{skipped[key]:,}", name)
            else:
                seconds = _time(op, reps)
                row = Row(op.name, op.library, op.elements or m, seconds, _peak(op) if memory else None, _note(op),
                          name)
            rows.append(row)
            where.append((f, k))
            _progress(row.progress())
    return rows, where


def _first_call(n: int, side: str, family: int, index: int, tmpdir: str) -> float:
    """Seconds of one call of operation ``index`` of ``family`` of a side, the first of this process (which runs
    nothing else)."""
    _, _, families = _families(n, side, Path(tmpdir))
    op = families[family]()[index]
    inputs = op.setup()
    gc.collect()
    t0 = time.perf_counter()
    op.run(inputs)
    seconds = time.perf_counter() - t0
    if op.teardown:
        op.teardown(inputs)
    return seconds


def _series(r: Row) -> str:
    """The name of the series of our rows that ``r`` belongs to (one operation of one library on one mesh)."""
    return f"{r.operation} / {r.library}" + ("" if r.mesh == "annulus" else f" ({r.mesh})")


def _slopes(rows: list[Row], lo: int = 50_000) -> dict[str, float]:
    """Log-log slope of our time against N for each operation, over the sizes >= ``lo``."""
    out = {}
    for series in sorted({_series(r) for r in rows if r.ours}):
        pts = [(r.elements, r.seconds) for r in rows if r.ours and _series(r) == series and r.seconds
               and r.elements >= lo]
        if len({p[0] for p in pts}) >= 2:  # a row of one size at every N (the refine size loop) has no slope
            x, y = np.log([p[0] for p in pts]), np.log([p[1] for p in pts])
            out[series] = float(np.polyfit(x, y, 1)[0])
    return out


def _seconds(t: float | None) -> str:
    return "—" if t is None else f"{t:.3f}"


def format_table(result: BenchResult) -> str:
    """The result as Markdown: the annulus's table (time, first call, peak memory, the peer/ours ratio per
    operation and size), the grids' table (time and first call per element), the slopes, and for each grid
    series its time per element at the largest size against that at 1M."""
    annulus = [r for r in result.rows if r.mesh == "annulus"]
    grids = [r for r in result.rows if r.mesh != "annulus"]
    ours = {(r.operation, r.elements): r for r in annulus if r.library in (
        "airfoilmesh (snapped)", "airfoilmesh", "airfoilmesh .gri")}  # the row each peer is compared with
    lines = [f"Machine: {result.machine}; {result.date}."]
    if annulus or not grids:
        lines += ["", "| operation | elements | library | time (s) | first call (s) | peak memory | peer / ours |",
                  "|---|---:|---|---:|---:|---:|---:|"]
    for r in annulus:
        mem = "n/a" if r.peak_bytes is None else f"{r.peak_bytes / 2**20:.0f} MiB"
        ratio = ""
        base = ours.get((r.operation, r.elements))
        if not r.ours and base and base.seconds and r.seconds:
            ratio = f"{r.seconds / base.seconds:.1f}x"
        note = f" ({r.note})" if r.note else ""
        first = _seconds(r.first) if r.ours else ""
        lines.append(f"| {r.operation} | {r.elements:,} | {r.library}{note} | {_seconds(r.seconds)} | {first} | {mem} "
                     f"| {ratio} |")
    if grids:
        lines += ["", "The grid meshes, timed in processes with the system allocator:", "",
                  "| operation | mesh | elements | time (s) | first call (s) | µs per element | first call, µs per "
                  "element |", "|---|---|---:|---:|---:|---:|---:|"]
        for r in sorted(grids, key=lambda r: (r.mesh, r.operation, r.library, r.elements)):
            per = "—" if r.seconds is None else f"{1e6 * r.seconds / r.elements:.3f}"
            per_first = "—" if r.first is None else f"{1e6 * r.first / r.elements:.3f}"
            lines.append(f"| {r.operation}, {r.library} | {r.mesh} | {r.elements:,} | {_seconds(r.seconds)} | "
                         f"{_seconds(r.first)} | {per} | {per_first} |")
        lines += _linearity(grids)
    lines += ["", f"Log-log slope of our time against N (least squares over the sizes >= {result.slope_from:,}):", ""]
    lines += [f"- {k}: {v:.2f}" for k, v in result.slopes.items()]
    if not result.slopes:
        lines.append(f"- none: a slope needs two or more sizes >= {result.slope_from:,}")
    per_elem = [r for r in annulus if r.operation == "uniform refinement" and r.library == "airfoilmesh (snapped)"
                and r.peak_bytes]
    if per_elem:
        biggest = max(per_elem, key=lambda r: r.elements)
        lines += ["", f"Peak memory of uniform refinement at {biggest.elements:,} elements: "
                      f"{biggest.peak_bytes / (4 * biggest.elements):.0f} bytes per output element."]
    if result.missing_peers:
        lines += ["", f"Note: {missing_peers_note(result.missing_peers)}."]
    return "\n".join(lines)


def _linearity(grids: list[Row]) -> list[str]:
    """For each grid series measured at about 1M elements and above: the time per element at the largest size
    against that at 1M (1.0 is linear), warm and first call."""
    out = []
    for series in sorted({_series(r) for r in grids}):
        rows = sorted((r for r in grids if _series(r) == series and r.seconds), key=lambda r: r.elements)
        ref = min(rows, key=lambda r: abs(math.log(r.elements / 1e6)), default=None)
        if ref is None or rows[-1].elements <= 1.5 * ref.elements or not 0.7e6 < ref.elements < 1.5e6:
            continue
        big = rows[-1]

        def ratio(a, b, big=big, ref=ref):
            return "—" if a is None or b is None else f"{(a / big.elements) / (b / ref.elements):.2f}"

        out.append(f"- {series}: {ratio(big.seconds, ref.seconds)} warm, {ratio(big.first, ref.first)} first call")
    if out:
        out = ["", "Time per element at the largest size against that at 1M (1.00 is linear):", "", *out]
    return out


def to_json(result: BenchResult) -> str:
    return json.dumps({"machine": result.machine, "date": result.date, "slopes": result.slopes,
                       "missing_peers": result.missing_peers,
                       "rows": [dataclasses.asdict(r) for r in result.rows]}, indent=1)
