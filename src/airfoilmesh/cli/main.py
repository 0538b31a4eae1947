"""The ``airfoilmesh`` command line: a thin layer over the public functions.

Each subcommand has an ``_args_<name>(parser)`` that declares its options and a ``_cmd_<name>(args)``
handler returning the exit status. Bad input raises :class:`~airfoilmesh.errors.InputError`; ``main``
prints its one-line message to stderr and returns 2 (``--debug`` shows the traceback instead).
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import warnings
from pathlib import Path

from .. import __version__
from ..errors import InputError
from .adapt import COMMANDS as ADAPT_COMMANDS
from .case import COMMANDS as CASE_COMMANDS
from .common import add_input, add_output, check_order, check_output, curves_for, read_mesh, side_path, write_mesh
from .convert import COMMANDS as CONVERT_COMMANDS
from .curve import COMMANDS as CURVE_COMMANDS
from .partition import COMMANDS as PARTITION_COMMANDS
from .passage import COMMANDS as PASSAGE_COMMANDS
from .plot import COMMANDS as PLOT_COMMANDS
from .refine import COMMANDS as REFINE_COMMANDS
from .validate import COMMANDS as VALIDATE_COMMANDS

log = logging.getLogger("airfoilmesh")


# ------------------------------------------------------------------------------------------- commands
def _args_info(p: argparse.ArgumentParser) -> None:
    add_input(p)


def _cmd_info(args) -> int:
    mesh = read_mesh(args.mesh, args.input_format)
    lo = mesh.nodes.min(axis=0)
    hi = mesh.nodes.max(axis=0)
    print(f"mesh          {args.mesh}")
    print(f"nodes         {mesh.n_nodes}")
    print(f"elements      {mesh.n_elements}")
    for i, (g, q) in enumerate(zip(mesh.element_groups, mesh.orders)):
        print(f"  group {i + 1:<5} {len(g)} elements, order {q} (TriLagrange, {g.shape[1]} nodes each)")
    print(f"boundary      {len(mesh.boundaries)} groups, {sum(len(f) for f in mesh.boundaries.values())} faces")
    for i, (name, faces) in enumerate(mesh.boundaries.items()):
        print(f"  {i + 1:>3} {name:<20} {len(faces)} faces")
    for kind, pairs in mesh.periodic:
        print(f"periodic      {kind}: {len(pairs)} node pairs")
    print(f"bounding box  x [{lo[0]:.6g}, {hi[0]:.6g}]  y [{lo[1]:.6g}, {hi[1]:.6g}]")
    return 0


def _args_verify(p: argparse.ArgumentParser) -> None:
    add_input(p)
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--geometry", type=Path, metavar="FILE",
                   help="curves of the boundary groups (a .geom.json sidecar or a generate .toml config): the "
                        "wall-edge nodes are checked against them (a curved mesh uses the sidecar beside it "
                        "when this is not given)")


def _cmd_verify(args) -> int:
    from ..verification import verify

    mesh = read_mesh(args.mesh, args.input_format)
    curves = None
    if args.geometry is not None or mesh.order > 1:
        curves = curves_for(args.mesh, args.geometry, mesh, warn=False)
    report = verify(mesh, curves=curves)
    if args.json:
        print(json.dumps(report.to_dict(), indent=2))
    else:
        print(f"mesh                 {args.mesh}")
        print(report.format())
    return 0 if report.ok else 1


def _args_connectivity(p: argparse.ArgumentParser) -> None:
    add_input(p)
    p.add_argument("-o", "--output", type=Path, required=True, metavar="DIR",
                   help="folder for I2E.txt, B2E.txt, In.txt, Bn.txt, Area.txt (created if needed), and the .gri the "
                        "tables describe when the input is another format or had clockwise elements")
    p.add_argument("--periodic", choices=("interior", "boundary"), default="interior",
                   help="faces on periodic boundaries: one I2E row per periodic face pair (interior, the default) "
                        "or, when listed in boundary groups, B2E rows (boundary, the old tables)")


TABLES = ("I2E.txt", "B2E.txt", "In.txt", "Bn.txt", "Area.txt")
_TURNED = "reoriented counter-clockwise"  # the readers' note on clockwise elements


def _cmd_connectivity(args) -> int:
    """The tables; beside them DIR/NAME.gri, the mesh they describe, when the input is no .gri or the reader
    turned clockwise elements (its warning then says so): the tables always describe a file the user has."""
    from ..formats.gri import write_gri
    from ..formats.tables import write_connectivity_tables
    from ..formats.textio import check_output_folder, check_output_path
    from ..topology import connectivity

    folder = check_output_folder(args.output)
    described = folder / f"{args.mesh.stem}.gri"
    if folder.is_dir():
        for path in (*(folder / name for name in TABLES), described):
            check_output_path(path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        mesh = read_mesh(args.mesh, args.input_format)
    turned = mesh.reoriented_elements > 0 or any(_TURNED in str(w.message) for w in caught)
    if args.periodic == "interior":
        from ..verification import check_periodic

        check_periodic(mesh, str(args.mesh))  # unpaired periodic faces would be in neither table
    c = connectivity(mesh, periodic=args.periodic)
    written = write_connectivity_tables(c, args.output)
    if turned or args.mesh.suffix.lower() != ".gri":
        written.append(write_gri(mesh, described))
    for w in caught:
        text = str(w.message)
        if turned and _TURNED in text:
            text += f"; the tables describe the reoriented elements, written to {described}: use that file with them"
        warnings.warn(text, w.category, stacklevel=1)
    log.info("%d interior and %d boundary faces", len(c.I2E), len(c.B2E))
    for path in written:
        print(path)
    return 0


def _args_generate(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", type=Path, metavar="FILE.toml", help="geometry and mesh config (default: the preset)")
    p.add_argument("--elements", type=int, metavar="N", help="target element count (within 3 %%)")
    p.add_argument("--farfield", type=float, metavar="HALF_WIDTH", help="far-field square half width (chords)")
    p.add_argument("--algorithm", metavar="A",
                   help="Gmsh 2D algorithm, one that makes triangles, by number or name: 1 meshadapt, 2 automatic, "
                        "5 delaunay, 6 frontal-delaunay, 7 bamg (default: the config's [mesh] algorithm; the "
                        "preset's 5, the passage's 6)")
    p.add_argument("--order", metavar="Q",
                   help="geometric order 1 to 4 of the elements on the airfoil walls, their edge nodes on the "
                        "true curves (default: the config's [mesh] order, 1)")
    add_output(p, default="coarse.gri", side="; OUT.geo (the Gmsh script) too")
    p.add_argument("--print-config", action="store_true",
                   help="print the preset's config TOML (--preset NAME; default three-element) and exit")
    _add_preset(p)


def _add_preset(p: argparse.ArgumentParser) -> None:
    p.add_argument("--preset", choices=("three-element", "passage", "naca0012", "three-element-viscous"),
                   default=None,
                   help="the built-in config: three-element (slat, main element and flap; the default), passage "
                        "(a periodic turbine blade passage), naca0012 (the NASA TMR's NACA 0012 with boundary "
                        "layers of y+ = 1 at Re = 6e6, a circular far field 500 chords out) or "
                        "three-element-viscous (the three-element airfoil with layers of y+ = 1 at Re = 9e6)")


def _config(path: Path | None, preset: str | None):
    """The config of a command: the file, or the named preset (default: three-element)."""
    from ..config import load_config, preset_config

    if path is not None and preset is not None:
        raise InputError(f"--preset {preset} and a config file {path}: expected one of them")
    return load_config(path) if path is not None else preset_config(preset or "three-element")


def _options(args, fields: dict[str, str]) -> dict:
    """The spec fields (``fields``: option -> field) that ``--elements``, ``--algorithm``, ``--farfield`` change."""
    changes = {}
    if args.elements is not None:
        changes[fields["elements"]] = args.elements
    if args.algorithm is not None:
        changes[fields["algorithm"]] = int(args.algorithm) if args.algorithm.isdigit() else args.algorithm
    if args.farfield is not None:
        changes[fields["farfield"]] = args.farfield
    return changes


def _spec(make, changes: dict, options: dict[str, str]):
    """``make(**changes)``, each change tried alone first so that an error names the option that caused it."""
    from ..config import named_as
    from ..errors import ConfigError

    for field, value in changes.items():
        try:
            make(**{field: value})
        except ConfigError as exc:
            raise named_as(exc, options) from None
    return make(**changes)


_OPTIONS = {"elements": "--elements", "algorithm": "--algorithm", "farfield_half_width": "--farfield"}


def _cmd_generate(args) -> int:
    from ..config import preset_toml
    from ..formats.textio import atomic_write
    from ..generate import generate

    if args.print_config:
        if args.config is not None:
            raise InputError("--print-config prints a preset's config (--preset NAME), not a file's")
        sys.stdout.write(preset_toml(args.preset or "three-element"))
        return 0
    order = None if args.order is None else _order(args.order)
    geo = side_path(args.output, ".geo")
    fmt = check_output(args.output, args.output_format, side=(geo,))
    cfg = _config(args.config, args.preset)
    if hasattr(cfg, "passage"):
        return _generate_passage(args, cfg, order, fmt, geo)
    order = cfg.order if order is None else order
    check_order(args.output, fmt, args.strict, order)
    changes = _options(args, {"elements": "elements", "algorithm": "algorithm", "farfield": "farfield_half_width"})
    spec = _spec(cfg.spec.replace, changes, _OPTIONS) if changes else cfg.spec
    result = generate(cfg.elements, spec)
    asked = f"asked for {spec.elements:,} ± {spec.tolerance:.0%}" if spec.elements else "sizes as given"
    counts = (f"airfoilmesh: coarse mesh with Gmsh: {result.mesh.n_elements:,} elements, {result.mesh.n_nodes:,} "
              f"nodes ({asked})")
    if order > 1:
        result, curved = _curved(result, order)
        counts += "\n" + curved
    mesh, *sidecar = write_mesh(result.mesh, args.output, result.curves, fmt, args.strict, args.triangles)
    for path in (mesh, atomic_write(geo, result.geo), *sidecar):
        print(path)
    print(counts, file=sys.stderr)
    return 0


def _generate_passage(args, cfg, order: int | None, fmt, geo: Path) -> int:
    """``generate`` of a passage config: the periodic coarse mesh (airfoilmesh.generate.passage)."""
    import dataclasses

    from ..formats.textio import atomic_write
    from ..generate.passage import PassageMeshSpec, generate_passage
    from ..sizing import Walls

    if args.farfield is not None:
        raise InputError("--farfield: a passage has no far field (its inflow and outflow lines are [passage] "
                         "inflow and outflow)")
    if order not in (None, 1):
        raise InputError(f"--order {order}: generate curves airfoil configs only; curve a passage mesh afterwards "
                         "with airfoilmesh curve")
    changes = _options(args, {"elements": "elements", "algorithm": "algorithm"})
    base = dataclasses.asdict(cfg.spec)
    spec = _spec(lambda **c: PassageMeshSpec(**{**base, **c}), changes,
                 {f"mesh.{k}": v for k, v in _OPTIONS.items()}) if changes else cfg.spec
    sizing = None
    if spec.size == "sizing":
        sizing = cfg.sizing.function(Walls(cfg.passage.walls, cfg.passage.axial))
    result = generate_passage(cfg.passage, spec=spec, sizing=sizing)
    mesh, *sidecar = write_mesh(result.mesh, args.output, result.curves, fmt, args.strict, args.triangles)
    for path in (mesh, atomic_write(geo, result.geo), *sidecar):
        print(path)
    asked = f"asked for {spec.elements:,} ± {spec.tolerance:.0%}" if spec.elements else "sizes as given"
    pairs = ", ".join(str(len(p)) for _, p in result.mesh.periodic)
    print(f"airfoilmesh: passage mesh with Gmsh: {result.mesh.n_elements:,} elements, {result.mesh.n_nodes:,} nodes "
          f"({asked}, {spec.size} size); periodic node pairs {pairs}", file=sys.stderr)
    return 0


def _order(text: str) -> int:
    if text.strip() not in ("1", "2", "3", "4"):
        raise InputError(f"--order {text!r}: expected the geometric order 1, 2, 3 or 4")
    return int(text)


def _curved(result, order: int):
    """The generated mesh with its walls curved to ``order`` (airfoilmesh.curving), and a line saying so."""
    import dataclasses

    from ..curving import curve

    c = curve(result.mesh, order, curves=result.curves)
    fixes = f", {c.fixed} fixed by relaxing {c.relaxed} elements round them" if c.fixed else ""
    line = (f"airfoilmesh: walls curved to order {order}: {len(c.mesh.element_groups[0]):,} elements of order "
            f"{order}, {c.mesh.n_nodes:,} nodes; det J > 0 certified, min scaled Jacobian "
            f"{c.min_scaled_jacobian:.3f}{fixes}")
    return dataclasses.replace(result, mesh=c.mesh), line


def _args_run(p: argparse.ArgumentParser) -> None:
    p.add_argument("config", nargs="?", type=Path, metavar="CONFIG.toml",
                   help="generate config plus a [study] table (default: the built-in three-element airfoil; a "
                        "[passage] config runs the passage study, one with [boundary_layer] the viscous study)")
    p.add_argument("-o", "--output", type=Path, default=Path("airfoilmesh-study"), metavar="DIR",
                   help="output folder (default ./airfoilmesh-study)")
    p.add_argument("--quiet", action="store_true", help="print only errors")
    p.add_argument("--no-figures", action="store_true", help="skip the figures (meshes, tables, report only)")
    p.add_argument("--case", choices=("openfoam", "su2"), help="also a solver case beside each mesh, for the "
                                                               "config's [flow] (NAME-openfoam/, NAME-su2/)")
    _add_preset(p)


def _cmd_run(args) -> int:
    from ..formats.textio import check_output_folder

    check_output_folder(args.output)
    cfg = _config(args.config, args.preset)
    if hasattr(cfg, "passage"):
        from ..study.passage import run_passage_study as study
    elif cfg.spec.boundary_layer is not None:  # a layer mesh: the viscous study (run --preset naca0012)
        from ..study.viscous import run_viscous_study as study
    else:
        from ..study import run_study as study
    result = study(cfg, args.output, quiet=args.quiet, figures=not args.no_figures, case=args.case)
    if not args.quiet:
        print(result.report)
    failed = [name for name, check in result.checks.items() if not check.ok]
    if failed:
        print(f"airfoilmesh: error: verification failed for {', '.join(failed)} (see the report)", file=sys.stderr)
        return 1
    return 0


def _args_bench(p: argparse.ArgumentParser) -> None:
    p.add_argument("--sizes", type=int, nargs="+", metavar="N", help="element counts (default 16k .. 4M)")
    p.add_argument("--quick", action="store_true", help="small sizes only (16k, 64k), one run each")
    p.add_argument("--repeat", type=int, default=3, metavar="R", help="runs per measurement, best kept (3)")
    p.add_argument("--cap", type=float, default=60.0, metavar="S",
                   help="skip a peer at larger sizes once it takes longer than S seconds (60)")
    p.add_argument("--no-peers", action="store_true", help="time airfoilmesh only")
    p.add_argument("--no-memory", action="store_true", help="skip the peak-memory runs")
    p.add_argument("--json", type=Path, metavar="FILE", help="also write the results as JSON")
    p.add_argument("--system-malloc", action="store_true",
                   help="let glibc return freed memory to the system (by default the annulus's timing processes "
                        "keep it, so repeated runs do not measure first-touch page faults)")
    p.add_argument("--meshes", nargs="+", metavar="MESH", choices=("annulus", "grid-local", "grid-shuffled"),
                   help="annulus (ours and the peers), grid-local, grid-shuffled (ours; default: all three)")
    p.add_argument("--huge", action="store_true",
                   help="the grid meshes only, 64k to 16M elements, ours only, no peak-memory runs (opt-in: "
                        "about 10 GB of memory and an hour)")
    p.add_argument("--no-first-calls", action="store_true",
                   help="skip timing each operation's first call in a fresh process")


def _cmd_bench(args) -> int:
    from ..bench import DEFAULT_SIZES, HUGE_SIZES, MESHES, QUICK_SIZES, format_table, run_bench, to_json
    from ..formats.textio import atomic_write, check_output_path

    sizes = args.sizes or (HUGE_SIZES if args.huge else QUICK_SIZES if args.quick else DEFAULT_SIZES)
    meshes = args.meshes or (MESHES[1:] if args.huge else MESHES)
    if any(n < 100 for n in sizes) or args.repeat < 1:
        raise InputError("bench sizes must be >= 100 elements and --repeat >= 1")
    if not args.cap > 0:
        raise InputError(f"--cap {args.cap:g}: expected a number of seconds > 0")
    if args.json:
        check_output_path(args.json)
    result = run_bench(sizes, repeat=1 if args.quick else args.repeat, cap=args.cap,
                       memory=not (args.no_memory or args.huge), peers=not (args.no_peers or args.huge),
                       log=lambda line: print(f"airfoilmesh: bench: {line}", file=sys.stderr, flush=True),
                       keep_memory=not args.system_malloc, meshes=meshes, first_calls=not args.no_first_calls)
    print(format_table(result))
    if args.json:
        atomic_write(args.json, to_json(result))
    return 0


COMMANDS = {
    "bench": (_args_bench, _cmd_bench, "time airfoilmesh against scikit-fem, Gmsh and meshio on the same meshes"),
    "run": (_args_run, _cmd_run, "the three-element airfoil's whole study: coarse mesh, local and uniform "
                                 "refinement, figures, report (--preset passage: the blade passage's study; "
                                 "--preset naca0012 or a config with [boundary_layer]: the viscous study)"),
    "generate": (_args_generate, _cmd_generate, "coarse mesh with Gmsh around the preset or a config's airfoil, or "
                                                "of a periodic blade passage (--preset passage)"),
    "info": (_args_info, _cmd_info, "nodes, elements per group and order, boundary groups, bounding box"),
    "verify": (_args_verify, _cmd_verify, "closure, conformity, orientation (curved: det J, wall nodes, area); "
                                          "exit 1 if any check fails"),
    "connectivity": (_args_connectivity, _cmd_connectivity, "write the I2E, B2E, In, Bn, Area tables"),
    # the other modules' commands, in the order of the help
    **PLOT_COMMANDS,
    **REFINE_COMMANDS,
    **CURVE_COMMANDS,
    **ADAPT_COMMANDS,
    **CONVERT_COMMANDS,
    **PARTITION_COMMANDS,
    **PASSAGE_COMMANDS,
    **CASE_COMMANDS,
    **VALIDATE_COMMANDS,
}


# ---------------------------------------------------------------------------------------------- main
def _versions() -> str:
    """The versions of airfoilmesh, numpy and gmsh.

    Read from the installed metadata: importing numpy and Gmsh's shared library would cost more than the
    rest of the command.
    """
    from importlib import metadata

    def version(dist: str) -> str:
        try:
            return metadata.version(dist)
        except metadata.PackageNotFoundError:
            return "not installed"

    return f"airfoilmesh {__version__} (numpy {version('numpy')}, gmsh {version('gmsh')})"


class _VersionAction(argparse.Action):
    def __init__(self, option_strings, dest, **kwargs):
        super().__init__(option_strings, dest, nargs=0, help="print the versions of airfoilmesh, numpy, gmsh")

    def __call__(self, parser, namespace, values, option_string=None):
        print(_versions())
        parser.exit()


def _add_common_options(p: argparse.ArgumentParser, default) -> None:
    p.add_argument("-v", "--verbose", action="store_true", default=default, help="show progress and Gmsh's log")
    p.add_argument("--debug", action="store_true", default=default, help="show a traceback on errors")


class _SubcommandParser(argparse.ArgumentParser):
    """A subcommand's parser: it takes ``-v`` and ``--debug`` too, and so do its own subcommands.

    Their default is SUPPRESS, so that an option given before the subcommand is not reset by its parser.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        _add_common_options(self, argparse.SUPPRESS)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="airfoilmesh",
        description="Unstructured triangular meshes around single- and multi-element airfoils for 2D CFD.",
    )
    parser.add_argument("--version", action=_VersionAction)
    _add_common_options(parser, False)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_SubcommandParser)
    for name, (add_args, handler, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        add_args(p)
        p.set_defaults(handler=handler)
    return parser


class _Held:
    """The warnings of one command (``warnings`` and warning-level log lines), held until it ends: printed
    after it succeeds, left out of an error, which is then exactly one line of stderr (with their count)."""

    def __init__(self):
        self.lines: list[str] = []

    def warning(self, message, category, filename, lineno, file=None, line=None):
        self.lines.append(f"airfoilmesh: warning: {message}")

    def flush(self) -> None:
        for text in self.lines:
            print(text, file=sys.stderr)
        self.lines.clear()

    def error(self, message: str) -> None:
        n = len(self.lines)
        note = f" ({n} earlier warning{'s' if n > 1 else ''} not shown)" if n else ""
        print(f"airfoilmesh: error: {' '.join(message.splitlines())}{note}", file=sys.stderr)
        self.lines.clear()


class _LogHandler(logging.StreamHandler):
    """Progress (INFO and below) to stderr as it comes; warnings held with the others."""

    def __init__(self, stream, held: _Held):
        super().__init__(stream)
        self.held = held

    def emit(self, record):
        if record.levelno >= logging.WARNING:
            self.held.lines.append(self.format(record))
        else:
            super().emit(record)


def main(argv: list[str] | None = None) -> int:
    """Run the command line with ``argv`` (default ``sys.argv[1:]``); return the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    # Log to stderr for this call only, so that main() can run in-process (tests, notebooks) and leave
    # logging as it found it.
    held = _Held()
    handler = _LogHandler(sys.stderr, held)
    handler.setFormatter(logging.Formatter("airfoilmesh: %(message)s"))
    package_log = logging.getLogger("airfoilmesh")
    gmsh_log = logging.getLogger("airfoilmesh.generate")
    saved = (package_log.level, package_log.propagate, gmsh_log.level)
    package_log.addHandler(handler)
    package_log.propagate = False
    package_log.setLevel(logging.INFO if args.verbose else logging.WARNING)
    if args.verbose:
        gmsh_log.setLevel(logging.DEBUG)  # Gmsh's own log
    previous = warnings.showwarning
    warnings.showwarning = held.warning
    try:
        status = int(args.handler(args))
        held.flush()
        return status
    except InputError as exc:
        if args.debug:
            held.flush()
            raise
        held.error(str(exc))
        return 2
    except BrokenPipeError:  # e.g. piped into head: not an error of ours
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - keeps the interpreter's final flush quiet
        return 0
    except OSError as exc:
        if args.debug:
            held.flush()
            raise
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        held.error(f"{where}{exc.strerror or exc}")
        return 2
    except KeyboardInterrupt:
        print("airfoilmesh: interrupted", file=sys.stderr)
        return 130
    finally:
        warnings.showwarning = previous
        package_log.removeHandler(handler)
        package_log.setLevel(saved[0])
        package_log.propagate = saved[1]
        gmsh_log.setLevel(saved[2])


def entry() -> None:
    """Console-script entry point."""
    sys.exit(main())
