"""What the two studies share: their outputs, the progress lines, the refinement and checking loops, the figure
workers and the end of the report.

The figures are drawn by worker processes (only they import matplotlib), started with the study so that they
import it while the meshes are made; docs/design/study.md explains the pool.
"""

from __future__ import annotations

import contextlib
import importlib
import logging
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Iterable, Iterator, Mapping
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import InputError, returning_errors
from ..formats.gri import read_gri, write_gri
from ..formats.sidecar import write_sidecar
from ..formats.textio import atomic_write
from ..mesh import Mesh
from ..mesh_quality import QualityReport, quality
from ..refine import refine_uniform
from ..verification import VerifyReport, verify

__all__ = ["StudyOutputs", "Progress", "Step", "FigureTask", "FigurePool", "FigureSpec", "worker_count", "numbered",
           "unnumbered",
           "quality_tasks", "report_end", "uniform_levels", "check_meshes", "warn_failed", "write_meshes",
           "read_back", "listed", "view_window"]

log = logging.getLogger(__name__)

#: A figure as a study lists it: ``(name, caption, plot function, its keyword arguments, elements drawn)``.
FigureSpec = tuple[str, str, str, dict[str, Any], int]


@dataclass
class StudyOutputs:
    """What a study made: its folder, mesh files and counts, checks, quality, figures, step timings, report."""

    folder: Path
    meshes: dict[str, Path] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)
    checks: dict[str, VerifyReport] = field(default_factory=dict)
    qualities: dict[str, QualityReport] = field(default_factory=dict)
    figures: list[tuple[Path, str]] = field(default_factory=list)
    timings: list[tuple[str, float]] = field(default_factory=list)
    report: Path | None = None


# ------------------------------------------------------------------------------------------ progress
@dataclass
class Step:
    """One step of a study; its ``name`` as it is at the step's end is the line printed."""

    name: str


class Progress:
    """One line per step: a rich spinner on a terminal, plain lines otherwise, nothing when quiet."""

    def __init__(self, total: int, quiet: bool):
        self.total, self.quiet, self.done = total, quiet, 0
        self.timings: list[tuple[str, float]] = []
        self._rich = None
        if not quiet and sys.stderr.isatty():
            with contextlib.suppress(ImportError):
                from rich.console import Console
                from rich.progress import BarColumn, Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

                self._rich = Progress(SpinnerColumn(), TextColumn("{task.description}"), BarColumn(),
                                      TextColumn("{task.completed}/{task.total}"), TimeElapsedColumn(),
                                      console=Console(stderr=True), transient=False)
                self._task = self._rich.add_task("study", total=total)

    def __enter__(self):
        if self._rich:
            self._rich.start()
        return self

    def __exit__(self, *exc):
        if self._rich:
            self._rich.stop()

    @contextlib.contextmanager
    def step(self, name: str) -> Iterator[Step]:
        """Time one step; the line printed at its end (and its timing) is the step's ``name`` as it is
        then, so a step can report what it reached (``step.name = f"... {count:,} elements"``)."""
        if self._rich:
            self._rich.update(self._task, description=name)
        t0 = time.perf_counter()
        current = Step(name)
        yield current
        dt = time.perf_counter() - t0
        name = current.name
        self.timings.append((name, dt))
        self.done += 1
        if self._rich:
            self._rich.update(self._task, advance=1)
            self._rich.console.print(f"  {name:<56} {dt:7.2f} s")
        elif not self.quiet:
            print(f"airfoilmesh: [{self.done}/{self.total}] {name:<56} {dt:7.2f} s", file=sys.stderr)


# ------------------------------------------------------------------------------- the shared steps
def uniform_levels(progress: Progress, mesh: Mesh, curves, levels: int) -> dict[str, Mesh]:
    """``uniform1`` .. ``uniformL``: ``mesh`` refined uniformly ``levels`` times, one progress step each."""
    out = {}
    for k in range(1, levels + 1):
        with progress.step(f"uniform refinement {k}") as step:
            mesh = refine_uniform(mesh, curves=curves).mesh
            out[f"uniform{k}"] = mesh
            step.name += f": {mesh.n_elements:,} elements"
    return out


def warn_failed(name: str, check: VerifyReport) -> None:
    """Log a warning with the report when the mesh ``name`` fails verification."""
    if not check.ok:
        log.warning("%s fails verification:\n%s", name, check.format())


def check_meshes(result: StudyOutputs, meshes: Mapping[str, Mesh]) -> None:
    """Verify every mesh and measure its quality into ``result.checks`` and ``result.qualities``."""
    for name, mesh in meshes.items():
        result.checks[name] = verify(mesh)
        result.qualities[name] = quality(mesh)
        warn_failed(name, result.checks[name])


def write_meshes(folder: Path, meshes: Mapping[str, Mesh], curves) -> None:
    """Write each mesh as ``folder / NAME.gri`` with its curves' sidecar (and its quads, on a layer mesh)."""
    for name, mesh in meshes.items():
        write_gri(mesh, folder / f"{name}.gri")
        write_sidecar(folder / f"{name}.gri", curves, mesh.quads)


def read_back(result: StudyOutputs, names: Iterable[str]) -> None:
    """Record each ``NAME.gri`` of the folder in ``result.meshes`` and its element count, read back from the
    file as written, in ``result.counts``."""
    for name in names:
        path = result.folder / f"{name}.gri"
        result.meshes[name] = path
        result.counts[name] = read_gri(path).n_elements


def listed(names: Iterable[str]) -> str:
    """``"Slat, Main and Flap"``: names joined as in a sentence."""
    names = list(names)
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


def view_window(x: float, y: float, half: float) -> tuple[float, float, float, float]:
    """The 4:3 view ``(x0, x1, y0, y1)`` centred on ``(x, y)``, ``half`` wide on each side."""
    return (float(x - half), float(x + half), float(y - 0.75 * half), float(y + 0.75 * half))


# ---------------------------------------------------------------------------------------------- figures
@dataclass(frozen=True)
class FigureTask:
    """One figure of a study: ``module.function(path=folder / file, **kwargs)``, run in a worker.

    ``cost`` (elements drawn) orders the work, largest first, so that the workers finish together.
    """

    file: str
    caption: str
    function: str
    kwargs: dict[str, Any]
    cost: int = 0
    module: str = "airfoilmesh.study.plot"


def numbered(figs: list[FigureSpec], module: str = FigureTask.module) -> list[FigureTask]:
    """The figures as tasks of ``module``'s functions, in order, their files numbered ``fig01_NAME.png``,
    ``fig02_...`` (with more digits past 99): the numbers never skip."""
    digits = max(2, len(str(len(figs))))
    return [FigureTask(f"fig{k:0{digits}d}_{name}.png", caption, function, kwargs, cost, module)
            for k, (name, caption, function, kwargs, cost) in enumerate(figs, 1)]


def unnumbered(figs: list[FigureSpec], module: str = FigureTask.module) -> list[FigureTask]:
    """The figures as tasks before they are numbered (files ``NAME.png``), to :meth:`FigurePool.submit` early;
    :func:`numbered` of the same specs gives the same tasks under their final names."""
    return [FigureTask(f"{name}.png", caption, function, kwargs, cost, module)
            for name, caption, function, kwargs, cost in figs]


def quality_tasks(meshes: dict[str, Mesh], qualities: dict[str, QualityReport]) -> list[FigureTask]:
    """The quality figure of each mesh (angles, aspect ratios, neighbour area ratios), ``quality_NAME.png``."""
    return [FigureTask(f"quality_{name}.png", f"Quality of the {name} mesh: angles, aspect ratios, neighbour "
                       "area ratios.", "quality_figure",
                       dict(report=qualities[name], title=f"Quality of the {name} mesh"), mesh.n_elements // 4)
            for name, mesh in meshes.items()]


def _render(task: FigureTask) -> bytes:
    """The file of ``task`` as bytes, drawn unsaved (``path=None``) and encoded in the format its file's suffix
    names; runs in a worker process (through :func:`~airfoilmesh.errors.returning_errors`)."""
    from .canvas import figure_bytes

    fig = getattr(importlib.import_module(task.module), task.function)(path=None, **task.kwargs)
    return figure_bytes(fig, Path(task.file).suffix.lstrip(".").lower())


def _key(task: FigureTask) -> tuple[str, str, int]:
    """What makes a task the one submitted before: its function and its very keyword arguments (the object)."""
    return task.module, task.function, id(task.kwargs)


def _import_plot() -> None:
    """Worker initializer: import matplotlib (through the plot module) and draw a small figure, so that the
    fonts are loaded and the text caches warm while the meshes are still being made."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's: it ends the workers
    plot = importlib.import_module("airfoilmesh.study.plot")
    mesh = Mesh([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], [[0, 1, 2]], {"Wall": [[0, 1], [1, 2], [2, 0]]})
    plot.mesh_figure(mesh, None, title="warm-up 0123456789", dpi=20).canvas.draw()


def _ready() -> bool:
    return True


def worker_count(workers: int | None) -> int:
    """The figure workers to start: ``workers``, or by default the number of CPUs, 2 to 4.

    Raises
    ------
    InputError
        If ``workers`` is not a positive integer.
    """
    if workers is None:
        return min(max(os.cpu_count() or 2, 2), 4)
    if not (isinstance(workers, int) and workers >= 1):
        raise InputError(f"workers {workers!r}: expected a positive integer")
    return workers


#: The figures step may take this long, plus :data:`_TIMEOUT_PER_ELEMENT` per element drawn, before it fails.
_TIMEOUT_BASE = 120.0
_TIMEOUT_PER_ELEMENT = 1e-4


class FigurePool:
    """The worker processes that draw the figures, started at once so they import matplotlib meanwhile.

    Forked on Linux when this process runs no other thread (fast, and a script that runs a study needs no
    ``if __name__ == "__main__"`` guard); spawned otherwise, since a fork copies the locks other threads may
    hold. ``workers=0`` starts nothing. :meth:`submit` starts figures as soon as their meshes exist, drawn into
    memory; :meth:`draw` waits for them and writes the files.
    """

    def __init__(self, workers: int):
        self._pool = None
        self._early: dict[tuple[str, str, int], tuple[FigureTask, Any]] = {}
        if workers:
            method = "fork" if sys.platform.startswith("linux") and threading.active_count() == 1 else "spawn"
            self._pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context(method),
                                             initializer=_import_plot)
            for _ in range(workers):  # a process is started per task submitted while none is idle
                self._pool.submit(_ready)

    def __enter__(self):
        return self

    def __exit__(self, exc_type, *exc):
        if self._pool is not None:
            if exc_type is not None:
                self._kill()
            self._pool.shutdown(wait=True, cancel_futures=True)

    def _kill(self) -> None:
        # ProcessPoolExecutor has no way to stop a running task (terminate_workers came in Python 3.14), and
        # shutdown() would wait for it: end the processes themselves.
        for process in list((getattr(self._pool, "_processes", None) or {}).values()):
            with contextlib.suppress(Exception):
                process.kill()

    def submit(self, tasks: Iterable[FigureTask]) -> None:
        """Start drawing ``tasks`` now (largest first), into memory: nothing is written until :meth:`draw` is
        given them (the same tasks, or tasks of the same function and keyword-argument object under their final
        file names). Does nothing without workers."""
        if self._pool is None:
            return
        for task in sorted(tasks, key=lambda t: -t.cost):
            self._early[_key(task)] = (task, self._pool.submit(returning_errors, _render, (task,)))

    def draw(self, tasks: list[FigureTask], folder: Path, timeout: float | None = None) -> list[tuple[Path, str]]:
        """Draw every task (those :meth:`submit` started are not drawn again) and write it into ``folder``,
        atomically; return ``(path, caption)`` in task order. Nothing is written unless every figure is drawn.

        ``timeout`` defaults to 120 s plus 0.1 ms per element drawn (the tasks' cost), counted from this call.

        Raises
        ------
        InputError, OSError
            As raised by a plot function in a worker (any other error comes back as a RuntimeError).
        RuntimeError
            If a worker process died.
        TimeoutError
            If the figures are not all drawn within ``timeout`` seconds.
        """
        if timeout is None:
            timeout = _TIMEOUT_BASE + _TIMEOUT_PER_ELEMENT * sum(t.cost for t in tasks)
        early = [self._early.pop(_key(t), (None, None))[1] for t in tasks]
        late = sorted((i for i, f in enumerate(early) if f is None), key=lambda i: -tasks[i].cost)
        for i in late:
            early[i] = self._pool.submit(returning_errors, _render, (tasks[i],))
        futures = {f: i for i, f in enumerate(early)}
        failed = None
        try:
            for future in as_completed(futures, timeout=timeout):
                ok, value = future.result()
                if not ok:
                    failed = (tasks[futures[future]], value)
                    break
        except TimeoutError:
            self._kill()
            late = [tasks[i].file for f, i in futures.items() if not f.done()]
            raise TimeoutError(f"figures: {', '.join(late)} not drawn within {timeout:g} s") from None
        except BrokenProcessPool as exc:
            raise RuntimeError(f"figures: a worker process died ({exc})") from None
        if failed is not None:
            task, error = failed
            if isinstance(error, (InputError, OSError)):
                raise error
            raise RuntimeError(f"figure {task.file}: {error}") from error
        return [(atomic_write(folder / t.file, f.result()[1]), t.caption) for t, f in zip(tasks, early)]


# ----------------------------------------------------------------------------------------------- report
def report_end(result: StudyOutputs, source: str) -> list[str]:
    """The end of a study's report: the figures with their captions, the time of each step, the config used."""
    lines = []
    if result.figures:
        lines += ["## Figures", ""]
        for path, caption in result.figures:
            rel = path.relative_to(result.folder).as_posix()
            lines += [f"![{caption}]({rel})", "", f"*{caption}*", ""]
    lines += ["## Time of each step", "", "| step | seconds |", "|---|---|"]
    lines += [f"| {name} | {dt:.2f} |" for name, dt in result.timings]
    total = sum(dt for _, dt in result.timings)
    return lines + [f"| total (before this report) | {total:.2f} |", "", "## Config used", "", "```toml",
                    source.rstrip(), "```", ""]
