"""Command-line handler of ``airfoilmesh case``: a solver case (OpenFOAM or SU2) from a mesh.

Same shape as :data:`airfoilmesh.cli.main.COMMANDS`. The flow comes from ``--config``'s ``[flow]`` table and the
options (which win); the output folder is checked before the mesh is read, and the case is built beside it and
renamed into place (docs/guide/case.md).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import TRIANGLES_HELP, with_sidecar_quads

#: The flow options: (option, Flow field, type, help).
FLOW_OPTIONS = (
    ("--mach", "mach", float, "free-stream Mach number (0.15); the velocity is mach x 340.29 m/s"),
    ("--reynolds", "reynolds", float, "Reynolds number on the chord (1e6)"),
    ("--velocity", "velocity", float, "free-stream speed, mesh units per second (instead of the Mach number's)"),
    ("--viscosity", "viscosity", float, "kinematic viscosity (instead of --reynolds: Re = U c / nu)"),
    ("--alpha", "alpha", float, "angle of attack, or a passage's inflow angle, degrees (0)"),
    ("--chord", "chord", float, "reference length, mesh units (the chord of the largest wall)"),
    ("--depth", "depth", float, "extrusion depth of the OpenFOAM mesh (1); reference area depth x chord"),
    ("--model", "model", str, "laminar, spalart-allmaras (the default), k-omega-sst, or euler (SU2)"),
    ("--iterations", "iterations", int, "solver iterations at most (1000)"),
    ("--wall", "wall", str, "wall treatment: auto (from the estimated y+), low-re or wall-function"),
)


def _args_case(p: argparse.ArgumentParser) -> None:
    p.add_argument("mesh", type=Path, metavar="MESH", help="the mesh (.gri, .msh, .su2, .vtu or an OpenFOAM case)")
    p.add_argument("--solver", choices=("openfoam", "su2"), default="openfoam",
                   help="openfoam (the default: a simpleFoam case for OpenFOAM v1912) or su2 (MESH.su2 and MESH.cfg)")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="DIR", help="the case folder to write")
    p.add_argument("--config", type=Path, metavar="FILE.toml", help="a TOML file with a [flow] table")
    p.add_argument("--walls", metavar="A,B", help="the wall groups, comma separated (default: the groups of the "
                                                  "geometry sidecar beside MESH, else those not named like a far "
                                                  "field, inflow or outflow)")
    p.add_argument("--force", action="store_true", help="write into an existing folder that is not a case")
    p.add_argument("--triangles", action="store_true", help=TRIANGLES_HELP)
    for option, name, kind, text in FLOW_OPTIONS:
        p.add_argument(option, type=kind, metavar=name.upper(), help=text)


def _cmd_case(args) -> int:
    from ..cases.flow import Flow
    from ..cases.writer import check_case_folder, write_case
    from ..config import load_flow
    from ..errors import ConfigError, InputError
    from ..formats.registry import read
    from ..formats.sidecar import find_sidecar

    check_case_folder(args.output, args.force)
    flow = load_flow(args.config) if args.config is not None else Flow()
    given = {name: getattr(args, option.lstrip("-")) for option, name, _, _ in FLOW_OPTIONS
             if getattr(args, option.lstrip("-")) is not None}
    if "viscosity" in given:
        given.setdefault("reynolds", None)  # the option replaces the config's Reynolds number
    if "reynolds" in given and given["reynolds"] is not None:
        given.setdefault("viscosity", None)
    try:
        flow = flow.replace(**given)
    except ConfigError as exc:
        raise ConfigError(f"{exc} (from the command line)") from None
    walls = None
    if args.walls is not None:
        walls = [w.strip() for w in args.walls.split(",") if w.strip()]
        if not walls:
            raise InputError(f"--walls {args.walls!r}: expected group names, comma separated")
    mesh = with_sidecar_quads(read(args.mesh), args.mesh)  # a .gri's layer quads are in its sidecar
    if args.triangles and len(mesh.quads):
        mesh = mesh.replace(quads=None)
    curves = None if args.mesh.is_dir() else find_sidecar(args.mesh)  # the walls' curves: the reference chord
    result = write_case(mesh, args.output, args.solver, flow=flow, walls=walls, curves=curves,
                        name=args.mesh.stem, force=args.force, source=str(args.mesh))
    print(result.summary())
    for path in result.files:
        print(f"wrote {path}")
    return 0


COMMANDS = {
    "case": (_args_case, _cmd_case, "a solver case from a mesh: an OpenFOAM case that runs as written (Allrun), or "
                                    "an SU2 configuration beside the .su2 mesh"),
}
