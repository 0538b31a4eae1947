"""Command-line handler of ``airfoilmesh adapt``: one adaptation cycle through files.

``airfoilmesh adapt MESH --indicator FILE (--fraction F | --threshold T) [--faces] -o OUT [--omega W]`` reads
the mesh (any format convert reads), its history (``MESH.history``, checked against the mesh) and its geometry
sidecar, marks and refines, and writes OUT in the format its name says, ``OUT.history``, ``OUT.parents.txt`` and
(with curves) ``OUT.geom.json`` beside it. Every input is read and checked and every output made in memory
before anything is written (the mesh first); each file is written atomically.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from .common import add_input, add_output, checked_omega, curves_for, read_checked, write_mesh

log = logging.getLogger("airfoilmesh")


def _args_adapt(p: argparse.ArgumentParser) -> None:
    add_input(p, "the input mesh, any format convert reads (its history MESH.history is used if present)")
    p.add_argument("--indicator", type=Path, required=True, metavar="FILE",
                   help="error indicator: one value per element (a text column in element order, or .npy); with "
                        "--faces one value per face (I2E then B2E order) or 'n1 n2 value' lines per edge")
    how = p.add_mutually_exclusive_group(required=True)
    how.add_argument("--fraction", type=float, metavar="F",
                     help="refine the ceil(F x count) largest values, F in (0, 1]; ties to the lower index")
    how.add_argument("--threshold", type=float, metavar="T", help="refine where the indicator is greater than T")
    p.add_argument("--faces", action="store_true",
                   help="the indicator is per face: the elements on both sides of a marked face are refined")
    add_output(p, side="; OUT.history and OUT.parents.txt go beside it too")
    p.add_argument("--omega", type=float, default=0.1, metavar="W",
                   help="smoothing relaxation factor of the new interior nodes, in [0, 1] (default 0.1)")
    p.add_argument("--geometry", type=Path, metavar="FILE",
                   help="curves of the boundary groups: a .geom.json sidecar or a generate .toml config "
                        "(default: the sidecar beside the input mesh)")


def _cmd_adapt(args) -> int:
    from ..formats.textio import atomic_write, check_output_path
    from ..refine.adapt import adapt, check_fraction, read_indicator
    from ..refine.history import find_history, history_bytes, history_path, parent_map_text, parents_path

    if args.fraction is not None:
        check_fraction(args.fraction)
    omega = checked_omega(args.omega)
    out = args.output
    side = {"history": history_path(out), "parents": parents_path(out)}  # beside OUT, whatever its format
    for path in side.values():
        check_output_path(path)
    fmt, mesh = read_checked(args)
    history = find_history(args.mesh, mesh)
    curves = curves_for(args.mesh, args.geometry, mesh)
    indicator = read_indicator(args.indicator, mesh, faces=args.faces, mesh_name=str(args.mesh))
    result = adapt(mesh, indicator, fraction=args.fraction, threshold=args.threshold, history=history,
                   curves=curves, faces=args.faces, omega=omega)

    files = {side["history"]: history_bytes(result.history), side["parents"]: parent_map_text(result.parents)}
    written = write_mesh(result.mesh, out, curves, fmt, args.strict, args.triangles)  # first: it may refuse (--strict)
    for path, data in files.items():
        atomic_write(path, data)
    if result.n_marked == 0:
        print(f"threshold {args.threshold:g} marks no element (the largest indicator value is "
              f"{indicator.max():.6g}): {out} is {args.mesh} unchanged, every element its own parent")
        return 0
    r = result.refined
    what = f"fraction {args.fraction:g}" if args.fraction is not None else f"threshold {args.threshold:g}"
    by = "elements next to the marked faces" if args.faces else "elements"
    log.info("%d edges split, %d green elements", r.split_edges, r.n_green)
    print(f"{result.n_marked} {by} marked by {what}: {mesh.n_elements} -> {result.mesh.n_elements} elements, "
          f"{mesh.n_nodes} -> {result.mesh.n_nodes} nodes (cycle {result.history.cycles})")
    for path in [*written, *files]:
        print(f"wrote {path}")
    return 0


COMMANDS = {
    "adapt": (_args_adapt, _cmd_adapt, ("one adaptation cycle: refine where an error indicator is largest, "
                                        "write the mesh, its history and the parent map")),
}
