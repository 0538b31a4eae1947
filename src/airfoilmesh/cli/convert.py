"""Command-line handler of ``airfoilmesh convert``: a mesh from one format into another.

Same shape as :data:`airfoilmesh.cli.main.COMMANDS`. The formats come from the names (``--from`` and ``--format``
force them; an input of unknown extension is read by its content); the output is checked before the input is read,
the whole mesh is read before anything is written, and the output is written atomically (an OpenFOAM case's
polyMesh folder is renamed into place), with the input's sidecar, if any, beside it.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from .common import TRIANGLES_HELP, check_output, read_mesh, write_mesh

log = logging.getLogger("airfoilmesh")


def _args_convert(p: argparse.ArgumentParser) -> None:
    p.add_argument("input", type=Path, metavar="IN", help="the mesh to read (.gri, .msh, .su2, .vtu, or an OpenFOAM "
                                                           "case folder)")
    p.add_argument("output", metavar="OUT", help="the file to write (.gri, .msh, .su2, .vtu), or an OpenFOAM case "
                                                 "folder (an existing folder or a path ending in /)")
    p.add_argument("--format", metavar="F", help="output format: gri, msh (Gmsh 4.1 ASCII), msh-binary, msh22, su2, "
                                                 "vtu, openfoam (default: from OUT's extension)")
    p.add_argument("--from", dest="input_format", metavar="F",
                   help="input format (default: from IN's extension, else its content)")
    p.add_argument("--strict", action="store_true",
                   help="refuse to write what the format cannot hold (curved elements in SU2 and OpenFOAM, periodic "
                        "pairs in SU2) instead of writing the rest with one warning")
    p.add_argument("--triangles", action="store_true", help=TRIANGLES_HELP)
    p.add_argument("--thickness", type=float, default=1.0, metavar="T",
                   help="OpenFOAM: extrusion depth of the one cell thick mesh (default 1)")


def _cmd_convert(args) -> int:
    from ..errors import InputError
    from ..formats.sidecar import find_sidecar

    out = check_output(args.output, args.format)
    if args.thickness != 1.0 and out.name != "openfoam":
        raise InputError(f"--thickness is for OpenFOAM output; {out.name} has none")
    mesh = read_mesh(args.input, args.input_format)
    curves = find_sidecar(args.input)  # the curves go with the mesh: beside the output too
    log.info("read %s: %d nodes, %d elements", args.input, mesh.n_nodes, mesh.n_elements)
    options = {"thickness": args.thickness} if out.name == "openfoam" else {}
    written = write_mesh(mesh, args.output, curves, out, args.strict, args.triangles, **options)
    print(*written, sep="\n")
    return 0


COMMANDS = {
    "convert": (_args_convert, _cmd_convert, "a mesh from one format into another (.gri, Gmsh .msh, SU2, VTK .vtu, "
                                             "OpenFOAM polyMesh)"),
}
