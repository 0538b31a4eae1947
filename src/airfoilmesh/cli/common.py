"""What the command modules share: the one rule for mesh files, the curves of a mesh's groups, the summary.

Every command reads a mesh in any format ``convert`` reads (:func:`read_mesh`: ``--from``, else the extension,
else the content) and writes the format its output name says (:func:`check_output` before any work, then
:func:`write_mesh`), the geometry sidecar ``NAME.geom.json`` beside it. Every command module declares
``COMMANDS``: name -> (add_args(parser), handler(args) -> exit status, help); :mod:`.main` registers them all.
"""

from __future__ import annotations

import argparse
import os
import warnings
from pathlib import Path

from ..errors import InputError

__all__ = ["add_input", "add_output", "read_mesh", "check_output", "check_order", "read_checked", "write_mesh",
           "side_path", "load_geometry", "curves_for", "checked_omega", "summary", "MESH_INPUT", "MESH_OUTPUT",
           "TRIANGLES_HELP", "with_sidecar_quads"]

MESH_INPUT = "a .gri, .msh, .su2 or .vtu file or an OpenFOAM case folder (any format convert reads)"
MESH_OUTPUT = ("the mesh to write, in the format its name says: .gri, .su2, .msh, .vtu, or an OpenFOAM case "
               "folder NAME/; NAME.geom.json (the curves) goes beside it")
TRIANGLES_HELP = ("write each boundary-layer quad as its two triangles (by default .msh, .su2, .vtu and OpenFOAM "
                  "write the quads as quadrilaterals, hexahedra in OpenFOAM; .gri always writes triangles)")
# What the sniffed first bytes of a file say (formats.common.sniff) -> the format that reads it.
_SNIFFED = {"a .gri file": "gri", "a Gmsh .msh file": "msh", "an SU2 file": "su2", "an XML file (VTK .vtu?)": "vtu"}


# ---------------------------------------------------------------------------------------------- options
def add_input(p: argparse.ArgumentParser, help: str = MESH_INPUT) -> None:
    """The input mesh and ``--from``, the option that forces its format."""
    p.add_argument("mesh", type=Path, help=help)
    p.add_argument("--from", dest="input_format", metavar="F",
                   help="the input's format: gri, msh, su2, vtu, openfoam (default: its extension, else its content)")


def add_output(p: argparse.ArgumentParser, default: str | None = None, side: str = "") -> None:
    """``-o OUT`` (kept as written: a trailing / names an OpenFOAM folder), ``--format``, ``--strict`` and
    ``--triangles``."""
    need = {"default": default} if default is not None else {"required": True}
    p.add_argument("-o", "--output", metavar="OUT", **need,
                   help=MESH_OUTPUT + side + (f" (default {default})" if default else ""))
    p.add_argument("--format", dest="output_format", metavar="F",
                   help="the output's format: gri, msh (Gmsh 4.1 ASCII), msh-binary, msh22, su2, vtu, openfoam "
                        "(default: from OUT's name)")
    p.add_argument("--strict", action="store_true",
                   help="refuse to write what the format cannot hold (curved elements in SU2 and OpenFOAM, periodic "
                        "pairs in SU2) instead of writing the rest with one warning")
    p.add_argument("--triangles", action="store_true", help=TRIANGLES_HELP)


# ---------------------------------------------------------------------------------------------- reading
def read_mesh(path: Path, format: str | None = None):
    """The mesh at ``path``: in the format ``format`` (``--from``), else its extension's, else its content's."""
    from ..formats.registry import format_of, read

    try:
        if format is None:
            try:
                format_of(path)
            except InputError:
                format = _content_format(Path(path))
                if format is None:
                    raise
        return with_sidecar_quads(read(path, format), Path(path))
    except InputError as exc:  # the registry names its own option; this command's is --from
        text = str(exc)
        if text.endswith("(or give --format)"):
            raise InputError(text.removesuffix("--format)") + "--from)") from None
        raise


def with_sidecar_quads(mesh, path: Path):
    """``mesh`` with the quads its sidecar lists (a ``.gri`` keeps its boundary layers' quads there)."""
    if len(mesh.quads) or not side_path(path, ".geom.json").is_file():  # the sidecar module loads scipy: only if needed
        return mesh
    from ..errors import MeshError
    from ..formats.sidecar import find_sidecar_quads, sidecar_path

    quads = find_sidecar_quads(path)
    if quads is None:
        return mesh
    try:
        return mesh.replace(quads=quads)
    except MeshError as exc:
        raise InputError(f"{sidecar_path(path)}: its quads are not {path}'s: {exc}") from None


def _content_format(path: Path) -> str | None:
    """The format a file of unknown extension holds, from its first bytes (None: no file, or none known)."""
    from ..formats.common import sniff

    if not path.is_file():
        return None
    with open(path, "rb") as f:
        return _SNIFFED.get(sniff(f.read(512)))


# ---------------------------------------------------------------------------------------------- writing
def side_path(out: str | os.PathLike, suffix: str) -> Path:
    """A file beside the output mesh: ``OUT.gri`` or the folder ``OUT/`` -> ``OUT<suffix>`` (``.geo``, ...)."""
    p = Path(out)
    return p.with_name(p.stem + suffix)


def check_output(out: str | os.PathLike, format: str | None = None, *, strict: bool = False, order: int = 1,
                 side: tuple = ()):
    """Fail now, before any work, if ``out`` cannot be written as a mesh; returns its Format.

    Refused: a name of no known format (listing the known ones), a path that cannot be written, the sidecar's or a
    ``side`` file's; with ``strict``, a format that holds straight triangles only for a mesh of ``order`` > 1.
    """
    from ..formats.registry import format_of
    from ..formats.sidecar import sidecar_path
    from ..formats.textio import check_output_folder, check_output_path

    fmt = format_of(out, format)
    if fmt.folder:
        check_output_folder(out)
    else:
        check_output_path(out)
    for path in (sidecar_path(out), *side):
        check_output_path(path)
    check_order(out, fmt, strict, order)
    return fmt


def check_order(out: str | os.PathLike, fmt, strict: bool, order: int) -> None:
    """With ``strict``, refuse a format of straight triangles only (``fmt.lossy``) for a mesh of ``order`` > 1."""
    if strict and fmt.lossy and order > 1:
        raise InputError(f"{out}: {fmt.name} holds straight triangles only and the mesh is of order {order}; "
                         "expected a format that holds curved elements (.gri, .msh, .vtu), or no --strict to write "
                         "the corners with one warning")


def read_checked(args):
    """A reading and writing command's output format (``-o``, ``--format``: checked before any work), then its
    input mesh (``mesh``, ``--from``), checked against that format (``--strict``)."""
    fmt = check_output(args.output, args.output_format)
    mesh = read_mesh(args.mesh, args.input_format)
    check_order(args.output, fmt, args.strict, mesh.order)
    return fmt, mesh


def write_mesh(mesh, out: str | os.PathLike, curves: dict | None, fmt=None, strict: bool = False,
               triangles: bool = False, **options) -> list[Path]:
    """Write ``mesh`` to ``out`` in ``fmt`` (default: the name's) and, with ``curves`` or quads, its sidecar beside it
    (``triangles``: the quads written as their two triangles; the sidecar, which a ``.gri`` of the same name
    shares, keeps the pairs, in the element order of the file written)."""
    from ..formats.registry import format_of
    from ..formats.sidecar import write_sidecar

    fmt = fmt or format_of(out)
    try:
        written = [fmt.write(mesh, out, strict=strict, triangles=triangles, **options)]
    except InputError as exc:  # a refusal of the writer's own (--strict): name the file
        if str(exc).startswith(os.fspath(out).rstrip("/" + os.sep)):
            raise
        raise InputError(f"{out}: {exc}") from None
    if curves or len(mesh.quads):
        written.append(write_sidecar(out, curves or {}, mesh.quads))
    return written


# ---------------------------------------------------------------------------------------------- geometry
def load_geometry(path: Path) -> dict:
    """Curves by group name from a geometry sidecar (``.geom.json``) or a generate config (``.toml``)."""
    if path.suffix.lower() == ".toml":
        try:
            from ..config import load_config
        except ImportError:
            raise InputError(f"{path}: reading the geometry from a .toml config needs airfoilmesh.config, "
                             "which this installation lacks; give the .geom.json sidecar instead") from None
        config = load_config(path)
        if hasattr(config, "passage"):  # a passage config: its two walls
            return dict(config.passage.walls)
        return {e.name: e.curve for e in config.elements}
    from ..formats.sidecar import read_sidecar

    return read_sidecar(path)


def curves_for(mesh_path: Path, geometry: Path | None, mesh, warn: bool = True) -> dict | None:
    """Curves for ``mesh``: from ``--geometry``, else the sidecar beside the mesh, else None (warned if ``warn``)."""
    from ..formats.sidecar import find_sidecar, sidecar_path
    from ..refine import check_curves

    if geometry is not None:
        curves = load_geometry(geometry)
        # A config may describe elements under the names the mesh uses; anything else is an error.
        try:
            return check_curves(mesh, curves)
        except InputError as exc:
            raise InputError(f"{geometry}: {exc}") from None
    curves = find_sidecar(mesh_path)
    if curves is None:
        if warn:
            warnings.warn(f"{mesh_path}: no geometry (no {sidecar_path(mesh_path).name} beside it, no --geometry): "
                          "new boundary nodes stay at the straight midpoints of their faces", stacklevel=2)
        return None
    try:
        return check_curves(mesh, curves)
    except InputError as exc:
        raise InputError(f"{sidecar_path(mesh_path)}: {exc}") from None


def checked_omega(value) -> float:
    """``--omega``: a relaxation factor in [0, 1] (``refine.smooth.check_omega``), the option named as typed."""
    from ..config import named_as
    from ..refine.smooth import check_omega

    try:
        return check_omega(value)
    except InputError as exc:
        raise named_as(exc, {"omega": "--omega"}) from None


def summary(before, after, written: list[Path]) -> None:
    """Print the element and node counts before and after, then each file written."""
    print(f"{before.n_elements} -> {after.n_elements} elements, {before.n_nodes} -> {after.n_nodes} nodes")
    for path in written:
        print(f"wrote {path}")
