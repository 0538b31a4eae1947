"""Command-line handler of ``airfoilmesh curve``: a mesh made of order q, its walls on the true geometry.

Same shape as :data:`airfoilmesh.cli.main.COMMANDS`. The curves come from the sidecar beside the input, from
``--geometry`` (a sidecar or a generate config), or from ``--fit`` (splines through the mesh's own wall nodes,
with a warning). The output's name is checked first (a format of straight triangles only is refused with
``--strict`` before any curving); everything is read, curved and certified in memory before anything is written;
the mesh is written atomically in the format its name says, with a sidecar of the curves beside it.
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path

from ..errors import InputError, quote
from .common import add_input, add_output, check_output, curves_for, read_mesh, write_mesh

_ORDERS = ("1", "2", "3", "4")


def _args_curve(p: argparse.ArgumentParser) -> None:
    add_input(p, "the input mesh, any format convert reads (a curved one is curved again from its corners)")
    add_output(p)
    p.add_argument("-q", "--order", required=True, metavar="Q",
                   help="geometric order 1 to 4 (1 writes the straight mesh of the corners)")
    p.add_argument("--all", action="store_true",
                   help="write every element at order Q (default: the elements on curved groups at order Q, "
                        "then the others at order 1, as a DG solver's curved meshes have them)")
    source = p.add_mutually_exclusive_group()
    source.add_argument("--geometry", type=Path, metavar="FILE",
                        help="curves of the boundary groups: a .geom.json sidecar or a generate .toml config "
                             "(default: the sidecar beside the input mesh)")
    source.add_argument("--fit", action="store_true",
                        help="no geometry: fit a cubic spline through each curved group's own nodes (not the true "
                             "shape; the fitted curves are written to the output's sidecar)")


def _order(text: str) -> int:
    if text.strip() not in _ORDERS:
        raise InputError(f"-q {quote(text)}: expected the geometric order 1, 2, 3 or 4")
    return int(text)


def _geometry(args, mesh, q: int) -> dict:
    """The curves of the curved groups, from --fit, --geometry or the sidecar beside the mesh."""
    from ..curving import curved_groups, fit_curves
    from ..formats.sidecar import sidecar_path

    if args.fit:
        curves = fit_curves(mesh)
        if curves:
            warnings.warn(f"{args.mesh}: --fit: {', '.join(map(repr, curves))} curved on cubic splines through the "
                          "mesh's own nodes, not the true geometry", stacklevel=2)
        elif q > 1 and not args.all:
            raise InputError(f"{args.mesh}: --fit found no curved boundary group (all are straight), so there is "
                             f"nothing to curve; --all writes every element at order {q}")
        return curves
    curves = curves_for(args.mesh, args.geometry, mesh, warn=False)
    if curves is not None:
        if args.geometry is not None and args.geometry.suffix.lower() == ".toml":
            # A config describes airfoil elements; a curved group it does not name would be left straight.
            missing = [g for g in curved_groups(mesh) if g not in curves]
            if missing and q > 1:
                raise InputError(f"{args.geometry}: no curve for the curved group {missing[0]!r} of {args.mesh} "
                                 f"(the config's elements: {', '.join(curves) or 'none'}); expected one element "
                                 "per curved group, named as the group")
        return curves
    if q == 1:
        return {}
    curved = curved_groups(mesh)
    if curved:
        more = f" (and {len(curved) - 1} more)" if len(curved) > 1 else ""
        raise InputError(f"{args.mesh}: boundary group {curved[0]!r}{more} is curved but has no curve: no "
                         f"{sidecar_path(args.mesh).name} beside the mesh, no --geometry FILE, no --fit")
    if not args.all:
        raise InputError(f"{args.mesh}: no boundary group is curved, so there is nothing to curve; --all writes "
                         f"every element at order {q}")
    return {}


def _cmd_curve(args) -> int:
    from ..curving import curve

    q = _order(args.order)
    fmt = check_output(args.output, args.output_format, strict=args.strict, order=q)
    mesh = read_mesh(args.mesh, args.input_format)
    curves = _geometry(args, mesh, q)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            result = curve(mesh, q, curves=curves, scope="all" if args.all else "wall")
        except InputError as exc:
            raise InputError(f"{args.mesh}: {exc}") from None
    for w in caught:  # the library's warnings, each one line naming the file
        warnings.warn(f"{args.mesh}: {w.message}", stacklevel=1)
    out = result.mesh
    written = write_mesh(out, args.output, curves, fmt, args.strict, args.triangles)
    sizes = [len(g) for g in out.element_groups]
    groups = ", ".join(f"{n:,} of order {k}" for n, k in zip(sizes, out.orders))
    print(f"{out.n_elements:,} elements ({groups}), {mesh.n_nodes:,} -> {out.n_nodes:,} nodes")
    if q > 1:
        fixes = (f"{result.fixed} fixed by relaxing {result.relaxed} elements round them" if result.fixed
                 else "none needed a fix")
        print(f"{result.curved_elements.size:,} curved elements, det J > 0 certified in each; min scaled Jacobian "
              f"{result.min_scaled_jacobian:.3f}; {fixes}")
    for path in written:
        print(f"wrote {path}")
    return 0


COMMANDS = {
    "curve": (_args_curve, _cmd_curve, "make a mesh of order Q (2..4) with its wall edges on the true geometry"),
}
