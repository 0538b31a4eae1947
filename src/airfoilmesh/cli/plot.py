"""The ``airfoilmesh plot`` subcommand: a figure of a mesh, or of two side by side, its axes in the unit of the
mesh's geometry (x/c with a sidecar, mm for a passage, plain x and y without a sidecar).

Matplotlib is imported only when the command runs (through :mod:`airfoilmesh.study.plot`), so the rest of the
command line starts without it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import InputError
from .common import add_input, read_mesh

__all__ = ["COMMANDS", "add_args", "handler"]


def add_args(p: argparse.ArgumentParser) -> None:
    """Declare the options of ``airfoilmesh plot``."""
    add_input(p)
    p.add_argument("-o", "--output", type=Path, required=True, metavar="FIG",
                   help="the image to write: .png, .pdf or .svg (written atomically)")
    p.add_argument("--window", type=float, nargs=4, metavar=("X0", "X1", "Y0", "Y1"),
                   help="show only this window (default: the whole mesh); x0 < x1, y0 < y1")
    p.add_argument("--groups", action=argparse.BooleanOptionalAction, default=False,
                   help="overlay the boundary groups in colour, with a legend")
    p.add_argument("--compare", type=Path, metavar="OTHER",
                   help="draw this second mesh (any format convert reads, --from too) beside the first, in the same "
                        "window")
    p.add_argument("--title", help="the figure title (default: describes what is shown)")
    p.add_argument("--dpi", type=int, default=150, help="resolution (default 150)")


def handler(args) -> int:
    """Run ``airfoilmesh plot``; return 0. Bad input raises :class:`~airfoilmesh.errors.InputError`."""
    from ..formats.sidecar import find_sidecar
    from ..formats.textio import check_output_path
    from ..study.plot import check_window, compare_figure, mesh_figure, relabel, save_figure
    from ..study.units import CHORDS, axis_unit

    window = None if args.window is None else check_window(args.window)
    suffix = args.output.suffix.lower()
    if suffix not in (".png", ".pdf", ".svg"):
        raise InputError(f"output {str(args.output)!r}: unknown suffix {args.output.suffix!r}; "
                         "expected .png, .pdf or .svg")
    check_output_path(args.output)  # before any drawing: a folder or a missing folder fails at once
    mesh = read_mesh(args.mesh, args.input_format)
    unit = axis_unit(mesh, find_sidecar(args.mesh))  # mm for a passage, chords with a sidecar, else plain x, y
    if args.compare is None:
        fig = mesh_figure(mesh, None, window=window, title=args.title, groups=args.groups, dpi=args.dpi)
    else:
        other = read_mesh(args.compare, args.input_format)
        a, b = args.mesh.name, args.compare.name
        if a == b:
            a, b = str(args.mesh), str(args.compare)
        fig = compare_figure([mesh, other], [a, b], None, window=window, title=args.title, groups=args.groups,
                             dpi=args.dpi)
    written = save_figure(fig if unit == CHORDS else relabel(fig, unit), args.output, dpi=args.dpi)
    print(written)
    return 0


COMMANDS = {
    "plot": (add_args, handler, "draw a mesh (or two side by side with --compare) to a PNG, PDF or SVG"),
}
