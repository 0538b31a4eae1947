"""Command-line handlers of ``airfoilmesh refine uniform|local|size``, ``smooth`` and ``quality``.

``refine size`` is in :mod:`.passage`. The output's name is checked first, then everything is read and checked,
and the new mesh made in memory, before anything is written; the mesh is written atomically in the format its name
says (:mod:`.common`) with, when its curves are known, a sidecar beside it.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
from pathlib import Path

from ..errors import InputError, quote
from .common import add_input, add_output, checked_omega, curves_for, read_checked, read_mesh, summary, write_mesh
from .passage import args_size, cmd_size

log = logging.getLogger("airfoilmesh")

MAX_ELEMENTS = 100_000_000  # refine uniform refuses to make more (about 8 GB); --levels 20 is a typo, not a job


# -------------------------------------------------------------------------------------------- helpers
def _read_marked(path: Path, n_elements: int):
    """1-based element indices, one per line (blank lines and ``#`` comments allowed) -> 0-based int64 array."""
    import numpy as np

    try:
        text = path.read_text()
    except OSError as exc:
        raise InputError(f"{path}: cannot read the marked elements: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a text file; expected 1-based element indices, one per line") from None
    out = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        token = line.split("#", 1)[0].strip()
        if not token:
            continue
        try:
            value = int(token)
        except ValueError:
            raise InputError(f"{path}:{lineno}: {quote(token)} is not an element index; expected one whole number "
                             "(1-based) per line") from None
        if not 1 <= value <= n_elements:
            raise InputError(f"{path}:{lineno}: element {value} is outside 1..{n_elements} (1-based; the mesh has "
                             f"{n_elements} elements)")
        out.append(value - 1)
    if not out:
        raise InputError(f"{path}: no element indices found; expected 1-based indices, one per line")
    return np.array(out, dtype=np.int64)


def _add_io(p: argparse.ArgumentParser) -> None:
    add_input(p)
    add_output(p)
    p.add_argument("--geometry", type=Path, metavar="FILE",
                   help="curves of the boundary groups: a .geom.json sidecar or a generate .toml config "
                        "(default: the sidecar beside the input mesh)")


# --------------------------------------------------------------------------------------------- refine
def _args_refine(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="refine_mode", metavar="MODE", required=True)
    u = sub.add_parser("uniform", help="every triangle into four, new boundary nodes onto their curves",
                       description="Uniform refinement: every triangle into four; new boundary nodes are "
                                   "projected onto their curves (the sidecar beside the mesh, or --geometry).")
    _add_io(u)
    u.add_argument("--levels", type=int, default=1, metavar="K", help="number of refinements (default 1)")
    u.set_defaults(refine_handler=_cmd_uniform)

    loc = sub.add_parser("local", help="red-green refinement inside circles or of listed elements, smoothed",
                         description="Local refinement: the elements whose centroid lies in a circle (--at) "
                                     "or that are listed (--marked) are split into four, the neighbours closed "
                                     "with green triangles, the new interior nodes smoothed with omega.")
    _add_io(loc)
    loc.add_argument("--at", nargs=3, type=float, action="append", metavar=("X", "Y", "R"), default=[],
                     help="refine the elements whose centroid is within R of (X, Y); repeatable")
    loc.add_argument("--marked", type=Path, metavar="FILE",
                     help="refine the elements listed in FILE: 1-based indices, one per line")
    loc.add_argument("--omega", type=float, default=0.1, metavar="W",
                     help="smoothing relaxation factor in [0, 1] (default 0.1)")
    loc.set_defaults(refine_handler=_cmd_local)

    size = sub.add_parser("size", help="split every edge longer than the sizing function h(d, x_b) until none is",
                          description="Sizing-function refinement: every edge longer than h at its midpoint is "
                                      "split (with its periodic partner), the new interior nodes smoothed, the new "
                                      "wall nodes put on their curves, until no edge is longer than h. The walls "
                                      "are the curved groups (the sidecar beside the mesh, or --geometry).")
    _add_io(size)
    args_size(size)
    size.set_defaults(refine_handler=cmd_size)


def _cmd_refine(args) -> int:
    return int(args.refine_handler(args))


def _cmd_uniform(args) -> int:
    from ..refine import refine_uniform

    if args.levels < 1:
        raise InputError(f"--levels {args.levels}: expected a whole number >= 1")
    fmt, mesh = read_checked(args)
    if mesh.n_elements * 4**args.levels > MAX_ELEMENTS:
        raise InputError(f"--levels {args.levels}: would make {mesh.n_elements * 4**args.levels:,} elements from "
                         f"{mesh.n_elements:,}; expected at most {MAX_ELEMENTS:,}")
    curves = curves_for(args.mesh, args.geometry, mesh)
    out = refine_uniform(mesh, curves=curves, levels=args.levels).mesh
    summary(mesh, out, write_mesh(out, args.output, curves, fmt, args.strict, args.triangles))
    return 0


def _cmd_local(args) -> int:
    from ..refine import elements_in_circles, refine_marked

    omega = checked_omega(args.omega)
    if not args.at and args.marked is None:
        raise InputError("refine local needs --at X Y R (repeatable) or --marked FILE")
    fmt, mesh = read_checked(args)
    marked, counts = elements_in_circles(mesh, args.at)
    for (x, y, r), n in zip(args.at, counts):
        if n == 0:
            raise InputError(f"--at {x:g} {y:g} {r:g}: no element centroid lies within {r:g} of ({x:g}, {y:g}); "
                             "move the spot or make it larger")
    if args.marked is not None:
        marked[_read_marked(args.marked, mesh.n_elements)] = True
    curves = curves_for(args.mesh, args.geometry, mesh)
    result = refine_marked(mesh, marked, omega=omega, curves=curves)
    log.info("%d elements marked, %d edges split, %d green elements", result.marked, result.split_edges,
             result.n_green)
    summary(mesh, result.mesh, write_mesh(result.mesh, args.output, curves, fmt, args.strict, args.triangles))
    return 0


# --------------------------------------------------------------------------------------------- smooth
def _args_smooth(p: argparse.ArgumentParser) -> None:
    _add_io(p)
    p.add_argument("--omega", type=float, required=True, metavar="W", help="relaxation factor in [0, 1]")
    p.add_argument("--iterations", type=int, default=1, metavar="K", help="number of sweeps (default 1)")
    p.add_argument("--slide", action="store_true",
                   help="let boundary nodes of curved groups slide along their curve (needs the geometry); "
                        "by default boundary nodes stay fixed")


def _cmd_smooth(args) -> int:
    from ..formats.sidecar import find_sidecar
    from ..refine.smooth import smooth

    omega = checked_omega(args.omega)
    if args.iterations < 0:
        raise InputError(f"--iterations {args.iterations}: expected a whole number >= 0")
    fmt, mesh = read_checked(args)
    if args.slide:
        curves = curves_for(args.mesh, args.geometry, mesh, warn=False)
        if not curves:
            raise InputError("--slide needs the curves of the boundary groups: a sidecar beside the mesh or "
                             "--geometry FILE")
    elif args.geometry is not None:
        curves = curves_for(args.mesh, args.geometry, mesh)
    else:
        curves = find_sidecar(args.mesh)  # only passed on to the output: boundary nodes stay fixed
    result = smooth(mesh, omega=omega, iterations=args.iterations, curves=curves if args.slide else None)
    written = write_mesh(result.mesh, args.output, curves, fmt, args.strict, args.triangles)
    print(f"smoothed {result.moved.size} nodes (omega = {omega:g}, {args.iterations} iteration(s)); "
          f"{result.guarded_nodes} move(s) reduced by the guard")
    for path in written:
        print(f"wrote {path}")
    return 0


# -------------------------------------------------------------------------------------------- quality
def _args_quality(p: argparse.ArgumentParser) -> None:
    add_input(p)
    p.add_argument("--plot", type=Path, metavar="FIG.png", help="also draw the histograms into FIG.png")
    p.add_argument("--json", action="store_true", help="print the numbers as JSON instead of the text report")
    p.add_argument("--layer-plot", type=Path, metavar="FIG.png",
                   help="a mesh with boundary layers (quads, from the sidecar beside a .gri): draw the first-cell "
                        "height along each wall against its target into FIG.png")
    target = p.add_mutually_exclusive_group()
    target.add_argument("--config", type=Path, metavar="FILE.toml",
                        help="the generate config the layer mesh was made with: each wall's target first height "
                             "and the growth ratio (default: the heights are only measured)")
    target.add_argument("--first-height", type=float, metavar="H", help="the target first-cell height of every wall")
    p.add_argument("--levels", type=int, default=0, metavar="K",
                   help="the mesh is the config's refined uniformly K times: the targets are halved K times (0)")


def _figure_path(option: str, path: Path | None) -> None:
    from ..formats.textio import check_output_path

    if path is None:
        return
    if path.suffix.lower() not in (".png", ".pdf", ".svg"):
        raise InputError(f"{option} {path}: expected a .png, .pdf or .svg file name")
    check_output_path(path)


def _layer_targets(args, mesh) -> tuple[dict | float | None, float | None]:
    """The target first height (per wall group, or one for all) and growth ratio of ``quality``'s layer report:
    from ``--config`` or ``--first-height``, halved ``--levels`` times; (None, None) when neither is given."""
    if args.levels < 0:
        raise InputError(f"--levels {args.levels}: expected a whole number >= 0")
    scale = 0.5 ** args.levels
    if args.first_height is not None:
        if not args.first_height > 0 or args.first_height == float("inf"):
            raise InputError(f"--first-height {args.first_height:g}: expected a finite height > 0")
        return args.first_height * scale, None
    if args.config is None:
        return None, None
    from ..config import load_config
    from ..generate.viscous import first_heights

    cfg = load_config(args.config)
    if not hasattr(cfg, "elements") or cfg.spec.boundary_layer is None:
        raise InputError(f"{args.config}: no [boundary_layer] table; expected the config the layer mesh was made "
                         "with")
    heights = {e.name: h * scale for e, h in zip(cfg.elements, first_heights(cfg.elements, cfg.spec))
               if h is not None and e.name in mesh.boundaries}
    if not heights:
        raise InputError(f"{args.config}: none of its layered elements is a boundary group of {args.mesh} "
                         f"({', '.join(mesh.boundaries)})")
    growths = {cfg.spec.layers_of(name).growth for name in heights}
    return heights, (growths.pop() if len(growths) == 1 else None)


def _finite(value):
    """``value`` with every NaN or infinite float replaced by None (strict JSON)."""
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _cmd_quality(args) -> int:
    from ..mesh_quality import layer_report, quality

    _figure_path("--plot", args.plot)
    _figure_path("--layer-plot", args.layer_plot)
    mesh = read_mesh(args.mesh, args.input_format)
    layered = len(mesh.quads) > 0
    if not layered and (args.layer_plot is not None or args.config is not None or args.first_height is not None):
        raise InputError(f"{args.mesh}: no boundary layers (no quads in the mesh or its sidecar); --layer-plot, "
                         "--config and --first-height apply to layer meshes")
    report = quality(mesh)
    layers = None
    if layered:
        target, growth = _layer_targets(args, mesh)
        layers = layer_report(mesh, target, growth=growth)
    if args.json:
        summary = report.summary()
        if layers is not None:
            summary["layers"] = layers.summary()
        print(json.dumps(_finite(summary), indent=2))
    else:
        print(f"mesh              {args.mesh}")
        print(report.format())
        if layers is not None:
            print("")
            print(layers.format())
    if args.plot is not None:
        from ..study.plot import quality_figure

        quality_figure(report, args.plot, title=f"{args.mesh.name}: {report.n_elements:,} elements")
        if not args.json:
            print(f"wrote {args.plot}")
    if args.layer_plot is not None:
        from ..study.plot import first_height_figure

        first_height_figure([(args.mesh.name, layers)], args.layer_plot,
                            title=f"{args.mesh.name}: first-cell height along the walls")
        if not args.json:
            print(f"wrote {args.layer_plot}")
    return 0


COMMANDS = {
    "refine": (_args_refine, _cmd_refine, "uniform, local (red-green) or sizing-function refinement, snapped to the "
                                          "curves"),
    "smooth": (_args_smooth, _cmd_smooth, "relaxation smoothing of the interior nodes, guarded against inversion"),
    "quality": (_args_quality, _cmd_quality, "angles, aspect ratios, neighbour area ratios and their histograms; "
                                             "on a layer mesh the first-cell heights and growth per wall"),
}
