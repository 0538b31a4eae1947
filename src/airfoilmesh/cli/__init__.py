"""The ``airfoilmesh`` command line: a thin layer over the public functions (``main(argv) -> int``)."""

from .main import COMMANDS, build_parser, entry, main

__all__ = ["main", "entry", "build_parser", "COMMANDS"]
