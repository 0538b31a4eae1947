"""Command-line handler of ``airfoilmesh convert``: a mesh from one format into another.

Same shape as :data:`airfoilmesh.cli.main.COMMANDS`. The formats come from the extensions (``--from`` and
``--format`` force them); the output is checked before the input is read, the whole mesh is read before anything
is written, and the output is written atomically (an OpenFOAM case's polyMesh folder is renamed into place).
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

log = logging.getLogger("airfoilmesh")


def _args_convert(p: argparse.ArgumentParser) -> None:
    p.add_argument("input", type=Path, metavar="IN", help="the mesh to read (.gri, .msh, .su2, .vtu, or an OpenFOAM "
                                                           "case folder)")
    p.add_argument("output", metavar="OUT", help="the file to write (.gri, .msh, .su2, .vtu), or an OpenFOAM case "
                                                 "folder (an existing folder or a path ending in /)")
    p.add_argument("--format", metavar="F", help="output format: gri, msh (Gmsh 4.1 ASCII), msh-binary, msh22, su2, "
                                                 "vtu, openfoam (default: from OUT's extension)")
    p.add_argument("--from", dest="input_format", metavar="F", help="input format (default: from IN's extension)")
    p.add_argument("--strict", action="store_true",
                   help="refuse to write what the format cannot hold (curved elements in SU2 and OpenFOAM, periodic "
                        "pairs in SU2) instead of writing the rest with one warning")
    p.add_argument("--thickness", type=float, default=1.0, metavar="T",
                   help="OpenFOAM: extrusion depth of the one cell thick mesh (default 1)")


def _cmd_convert(args) -> int:
    from ..errors import InputError
    from ..formats.registry import format_of, read
    from ..formats.textio import check_output_folder, check_output_path

    out = format_of(args.output, args.format)
    target = Path(args.output)
    if out.folder:
        check_output_folder(target)
    else:
        check_output_path(target)
    if args.thickness != 1.0 and out.name != "openfoam":
        raise InputError(f"--thickness is for OpenFOAM output; {out.name} has none")
    mesh = read(args.input, args.input_format)
    log.info("read %s: %d nodes, %d elements", args.input, mesh.n_nodes, mesh.n_elements)
    options = {"strict": args.strict} if out.lossy or out.name == "gri" else {}
    if out.name == "openfoam":
        options["thickness"] = args.thickness
    written = out.write(mesh, target, **options)
    print(written)
    return 0


COMMANDS = {
    "convert": (_args_convert, _cmd_convert, "a mesh from one format into another (.gri, Gmsh .msh, SU2, VTK .vtu, "
                                             "OpenFOAM polyMesh)"),
}
