"""Command-line handlers of the passage work: ``airfoilmesh refine size`` and ``airfoilmesh project``.

Same shape as :data:`airfoilmesh.cli.main.COMMANDS` (``refine size`` is registered as a mode of ``refine`` in
:mod:`.refine`). Everything is read and checked and the result made in memory before anything is written, each
output atomically.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from ..errors import InputError
from .common import add_input, checked_omega, curves_for, read_checked, read_mesh, summary, write_mesh

log = logging.getLogger("airfoilmesh")


# ----------------------------------------------------------------------------------------------- refine size
#: Without a config, a target or a factor, refine size aims at this many times the input's elements.
DEFAULT_RATIO = 2


def args_size(p: argparse.ArgumentParser) -> None:
    """Options of ``refine size`` (after the input, ``-o`` and ``--geometry``)."""
    p.add_argument("--config", type=Path, metavar="FILE",
                   help="the sizing function: the [sizing] table of a config (a passage config, or any TOML file "
                        "with a [sizing] table); default: h(d, x_b) scaled to the mesh (its wall faces' median length "
                        "at the walls, its longest edge far away)")
    p.add_argument("--elements", type=int, metavar="N",
                   help="tune the sizing function's factor until the refined mesh has N elements (within 5 %%); "
                        f"default: the config's [sizing] elements; without a config or --factor, {DEFAULT_RATIO} x "
                        "the input's elements")
    p.add_argument("--factor", type=float, metavar="F",
                   help="the sizing function's factor, used as given (default: the config's, 1)")
    p.add_argument("--omega", type=float, metavar="W",
                   help="smoothing relaxation factor of each cycle, in [0, 1] (default: the config's, 0.3)")
    p.add_argument("--iterations", type=int, metavar="K",
                   help="smoothing sweeps per cycle (default: the config's, 3)")
    p.add_argument("--max-elements", type=int, metavar="N",
                   help="refuse a sizing function that would need more elements (default: the config's, 5,000,000)")


def cmd_size(args) -> int:
    """``refine size``; progress (a line per cycle, and per loop of the factor search) on stderr as it goes."""
    progress = logging.getLogger("airfoilmesh.refine.size")
    level = progress.level
    progress.setLevel(min(logging.INFO, progress.getEffectiveLevel()))
    try:
        return _size(args)
    finally:
        progress.setLevel(level)


def _size(args) -> int:
    from ..config import SizingSpec, load_sizing, named_as
    from ..refine.size import refine_size
    from ..sizing import SizingFunction, Walls
    from ..verification import check_periodic

    spec, axial = load_sizing(args.config) if args.config else (SizingSpec(), (1.0, 0.0))
    omega = checked_omega(spec.omega if args.omega is None else args.omega)
    iterations = spec.iterations if args.iterations is None else args.iterations
    if not 0 <= iterations <= 100:
        raise InputError(f"--iterations {iterations}: expected a whole number of smoothing sweeps from 0 to 100")
    cap = spec.max_elements if args.max_elements is None else args.max_elements
    if cap < 1:
        raise InputError(f"--max-elements {cap}: expected a whole number >= 1")
    target = spec.elements if args.elements is None else args.elements
    if target is not None and target < 1:
        raise InputError(f"--elements {target}: expected a whole number >= 1")
    params = dict(spec.params)
    if args.factor is not None:
        params["factor"] = args.factor
        try:
            SizingFunction(chord=1.0, factor=args.factor)
        except InputError as exc:
            raise named_as(exc, {"sizing.factor": "--factor"}) from None
    fmt, mesh = read_checked(args)
    check_periodic(mesh, str(args.mesh))
    curves = curves_for(args.mesh, args.geometry, mesh, warn=False)
    if not curves:
        raise InputError(f"{args.mesh}: refine size needs the wall curves (a sidecar beside the mesh, or --geometry "
                         "FILE): h is a function of the distance to the walls")
    walls = Walls(curves, axial)
    if args.config is not None:
        sizing = SizingFunction.for_walls(walls, **params)
    else:  # no config: h scaled to the mesh, and (without a factor or target) twice its elements
        sizing = SizingFunction.for_mesh(mesh, walls, **params)
        if target is None and args.factor is None:
            target = DEFAULT_RATIO * mesh.n_elements
    kw = dict(walls=walls, omega=omega, iterations=iterations, max_elements=cap)
    if target is None:
        result = refine_size(mesh, sizing, curves=curves, **kw)
    else:
        result = refine_size(mesh, sizing, elements=target, curves=curves, **kw)
    written = write_mesh(result.mesh, args.output, curves, fmt, args.strict, args.triangles)
    print(result.format())
    summary(mesh, result.mesh, written)
    return 0


# ---------------------------------------------------------------------------------------------------- project
def _args_project(p: argparse.ArgumentParser) -> None:
    add_input(p, "the mesh (any format convert reads): its curved groups are the walls (sidecar or --geometry)")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="OUT.txt",
                   help="one line per point: x y d x_closest y_closest x_b t wall (1-based group of the walls)")
    p.add_argument("--points", type=Path, metavar="FILE",
                   help="points to project, x y per line (default: every node of the mesh)")
    p.add_argument("--geometry", type=Path, metavar="FILE",
                   help="curves of the wall groups: a .geom.json sidecar or a config (default: the sidecar beside "
                        "the mesh)")
    p.add_argument("--axial", type=float, nargs=2, metavar=("AX", "AY"), default=(1.0, 0.0),
                   help="the direction x_b is measured along (default 1 0: x_b is the x of the closest point)")


def _read_points(path: Path):
    """(n, 2) float64 points of a file of ``x y`` lines (``#`` comments, blank lines allowed)."""
    from ..geometry.coordinates import content_lines, parse_points

    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise InputError(f"{path}: cannot read the points: {exc.strerror or exc}") from None
    records = content_lines(text)
    if not records:
        raise InputError(f"{path}: no points found; expected x y per line")
    return parse_points(str(path), records)[0]


def _cmd_project(args) -> int:
    import numpy as np

    from ..formats.textio import atomic_write, check_output_path
    from ..sizing import Walls, projection_table

    check_output_path(args.output)
    mesh = read_mesh(args.mesh, args.input_format)
    curves = curves_for(args.mesh, args.geometry, mesh, warn=False)
    if not curves:
        raise InputError(f"{args.mesh}: no wall curves (no sidecar beside the mesh, no --geometry); expected the "
                         "curves to project onto")
    points = _read_points(args.points) if args.points is not None else np.asarray(mesh.nodes)
    walls = Walls(curves, args.axial)
    proj = walls.project(points)
    atomic_write(args.output, projection_table(points, proj, walls.names))
    print(f"projected {len(points):,} points onto {', '.join(walls.names)}: wall distance "
          f"{proj.distance.min():.6g} to {proj.distance.max():.6g}")
    print(f"wrote {args.output}")
    return 0


COMMANDS = {
    "project": (_args_project, _cmd_project,
                "project points onto the walls: wall distance d, closest point, x_b (the sizing function's inputs)"),
}
