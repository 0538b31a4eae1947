"""Command-line handler of ``airfoilmesh validate``: a preset's mesh family run with simpleFoam and SA against
published values (:mod:`airfoilmesh.validate`; docs/guide/validate.md).

Same shape as :data:`airfoilmesh.cli.main.COMMANDS`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..errors import InputError

__all__ = ["COMMANDS"]


def _args_validate(p: argparse.ArgumentParser) -> None:
    p.add_argument("case", choices=("naca0012", "three-element"),
                   help="naca0012 (the TMR's NACA 0012: Re 6e6, M 0.15, alpha 0, 10, 15) or three-element (Re 1e6, "
                        "alpha 8)")
    p.add_argument("-o", "--output", type=Path, default=Path("airfoilmesh-validate"), metavar="DIR",
                   help="the folder of the cases and of validation.md (default ./airfoilmesh-validate)")
    p.add_argument("--levels", type=int, default=3, help="mesh levels: the coarse mesh and its uniform refinements "
                                                         "(3; the observed order needs 3)")
    p.add_argument("--alpha", type=float, nargs="+", metavar="DEG", help="the angles of attack (the case's own)")
    p.add_argument("--iterations", type=int, default=4000, help="simpleFoam iterations at most per run (4000)")


def _cmd_validate(args) -> int:
    from ..cases.foamrun import INSTALL_HINT, openfoam_bashrc
    from ..formats.textio import check_output_folder
    from ..validate import validate

    if args.iterations < 1:
        raise InputError(f"--iterations {args.iterations}; expected a whole number > 0")
    check_output_folder(args.output)
    if openfoam_bashrc() is None:
        raise InputError(f"validate runs OpenFOAM's simpleFoam, which is not installed; {INSTALL_HINT}")
    validate(args.case, args.output, levels=args.levels, alphas=args.alpha, iterations=args.iterations,
             log=lambda line: print(f"airfoilmesh: validate: {line}", file=sys.stderr, flush=True))
    print(args.output / "validation.md")
    return 0


COMMANDS = {
    "validate": (_args_validate, _cmd_validate, "run a preset's mesh family with simpleFoam and Spalart-Allmaras "
                                                "against published values (naca0012: the NASA TMR's; minutes)"),
}
