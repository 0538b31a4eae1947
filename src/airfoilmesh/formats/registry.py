"""``read(path)`` and ``write(mesh, path)``: one reader and writer per format, chosen by the extension.

``format=`` forces one; a file whose content is another known format than its extension says is named as such,
and a file of an unknown extension is read by its content. An OpenFOAM case is a folder: a path with no extension
that is an existing folder or ends with a path separator, or any path with ``format="openfoam"``.
:func:`check_writable` refuses an output name (and a ``strict`` loss) before any work (docs/design/formats.md,
"The registry is a table").
"""

from __future__ import annotations

import importlib
import os
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import InputError
from .common import sniff

__all__ = ["read", "write", "check_writable", "Format", "FORMATS", "format_of", "sniff", "known_formats",
           "register_format"]


@dataclass(frozen=True)
class Format:
    """A file format: its name, extensions, and where its reader and writer live (``module:function``)."""

    name: str
    extensions: tuple[str, ...]
    description: str
    reader: str
    writer: str
    write_options: dict = field(default_factory=dict)
    folder: bool = False
    lossy: bool = False  # holds straight triangles only: curved elements keep only their corners
    refusal: str | None = None  # "module:function" (order, periodic) -> what strict=True refuses, or None
    content: str | None = None  # what common.sniff calls a file of this format

    def _load(self, spec: str):
        module, func = spec.split(":")
        return getattr(importlib.import_module(module, __package__), func)

    def read(self, path):
        from ..errors import FileInputError, MeshError

        try:
            return self._load(self.reader)(path)
        except MeshError as exc:  # what the Mesh refuses, a reader did not check first: still name the file
            raise FileInputError(os.fspath(path), None, str(exc)) from None

    def write(self, mesh, path, **options):
        if not self.lossy:
            options.pop("strict", None)  # a format that holds every mesh has nothing to refuse
        if options.pop("triangles", False) and len(mesh.quads):
            mesh = mesh.replace(quads=None)  # every format writes the triangles of a mesh without quads
        return self._load(self.writer)(mesh, path, **{**self.write_options, **options})

    def strict_refusal(self, order: int, periodic: bool = False) -> str | None:
        """What ``strict=True`` refuses in a mesh of geometric order ``order`` (with periodic pairs or not)."""
        return self._load(self.refusal)(order, periodic) if self.refusal else None


FORMATS: dict[str, Format] = {}


def register_format(fmt: Format) -> None:
    """Add a format (its name must be new; an extension goes to the first format registered with it)."""
    if fmt.name in FORMATS:
        raise ValueError(f"format {fmt.name!r} is registered already")
    FORMATS[fmt.name] = fmt


_MSH = "a Gmsh .msh file"
for _fmt in (
    Format("gri", (".gri",), "the .gri of docs/reference.md [R14]", ".gri:read_gri", ".gri:write_gri",
           content="a .gri file"),
    Format("msh", (".msh",), "Gmsh 4.1 ASCII", ".msh:read_msh", ".msh:write_msh", {"version": "4.1"}, content=_MSH),
    Format("msh-binary", (), "Gmsh 4.1 binary", ".msh:read_msh", ".msh:write_msh",
           {"version": "4.1", "binary": True}, content=_MSH),
    Format("msh22", (), "Gmsh 2.2 ASCII", ".msh:read_msh", ".msh:write_msh", {"version": "2.2"}, content=_MSH),
    Format("su2", (".su2",), "SU2 native mesh", ".su2:read_su2", ".su2:write_su2", lossy=True,
           refusal=".su2:strict_refusal", content="an SU2 file"),
    Format("vtu", (".vtu",), "VTK XML unstructured grid (ParaView)", ".vtu:read_vtu", ".vtu:write_vtu",
           content="an XML file (VTK .vtu?)"),
    Format("openfoam", (), "OpenFOAM polyMesh case folder", ".openfoam:read_openfoam", ".openfoam:write_openfoam",
           folder=True, lossy=True, refusal=".openfoam:strict_refusal"),
):
    register_format(_fmt)


def known_formats() -> str:
    """The known formats and extensions, for messages."""
    parts = []
    for f in FORMATS.values():
        ext = "/".join(f.extensions) if f.extensions else (
            "a folder: an existing one or a path ending in /" if f.folder else "--format only")
        parts.append(f"{f.name} ({ext})")
    return ", ".join(parts)


def format_of(path: str | os.PathLike, format: str | None = None) -> Format:
    """The format of ``path``: ``format`` if given, else by extension (see the module docstring).

    Raises
    ------
    InputError
        An unknown format name or extension, listing the known ones.
    """
    if format is not None:
        fmt = FORMATS.get(format.lower())
        if fmt is None:
            raise InputError(f"--format {format!r} is not a known format; expected one of: {known_formats()}")
        return fmt
    text = os.fspath(path)
    p = Path(text)
    suffix = p.suffix.lower()
    for fmt in FORMATS.values():
        if suffix and suffix in fmt.extensions:
            return fmt
    if not suffix and (p.is_dir() or text.endswith(("/", os.sep)) or p.name == "polyMesh"):
        return FORMATS["openfoam"]
    raise InputError(_unknown(text))


def _unknown(text: str, content: bool = False) -> str:
    """The message for a name of no known extension (``content``: nor a content of a known format)."""
    suffix = Path(text).suffix
    what = f"extension {suffix!r}" if suffix else "no extension"
    also = " and its content is none of them either" if content else ""
    return f"{text}: {what} is not a known mesh format{also}; expected one of: {known_formats()} (or give --format)"


def _head(path: Path) -> bytes:
    with open(path, "rb") as f:
        return f.read(512)


def _check_content(path: Path, fmt: Format) -> None:
    """Raise if the file's first bytes are another known format than ``fmt`` (the user gave a wrong extension)."""
    if fmt.folder or fmt.content is None or not path.is_file():
        return
    kind = sniff(_head(path))
    if kind is not None and kind != fmt.content:
        raise InputError(f"{path}: the content is {kind}, not {fmt.content.split(' (')[0]} as its extension says; "
                         "expected a file of the format its extension names (or give --format)")


def _by_content(path: Path) -> Format | None:
    """The first format whose content the file's first bytes look like (None: none, or no such file)."""
    if not path.is_file():
        return None
    kind = sniff(_head(path))
    return next((f for f in FORMATS.values() if kind is not None and f.content == kind), None)


def read(path: str | os.PathLike, format: str | None = None):
    """Read a mesh (a Mesh) in any known format, chosen by extension (or ``format``).

    Parameters
    ----------
    path : str or os.PathLike
        A file, or an OpenFOAM case folder. A file of an unknown extension (or none) is read by its content.
    format : str, optional
        A name of :data:`FORMATS`: ``gri``, ``msh``, ``msh-binary``, ``msh22`` (the three Gmsh names read alike:
        the file says which it is), ``su2``, ``vtu``, ``openfoam``.

    Raises
    ------
    InputError
        Unknown format (a name, or an unknown extension and content), content of another format than the
        extension, or a malformed file (naming the file and line).

    Examples
    --------
    >>> import tempfile
    >>> from airfoilmesh import Mesh
    >>> square = Mesh([[0.0, 0], [1, 0], [1, 1], [0, 1]], [[0, 1, 2], [0, 2, 3]],
    ...               {"Wall": [[0, 1], [1, 2], [2, 3], [3, 0]]})
    >>> folder = tempfile.mkdtemp()
    >>> [read(write(square, f"{folder}/{name}")).n_elements for name in ("a.msh", "a.su2", "a.vtu", "case/")]
    [2, 2, 2, 2]
    """
    try:
        fmt = format_of(path, format)
    except InputError:
        if format is not None or not Path(path).is_file():
            raise
        fmt = _by_content(Path(path))
        if fmt is None:
            raise InputError(_unknown(os.fspath(path), content=True)) from None
    else:
        if format is None:
            _check_content(Path(path), fmt)
    return fmt.read(path)


def write(mesh, path: str | os.PathLike, format: str | None = None, *, strict: bool = False,
          triangles: bool = False) -> Path:
    """Write a mesh in any known format, chosen by extension (or ``format``), atomically; returns the file (or
    folder) written.

    Parameters
    ----------
    path : str or os.PathLike
        A file, or the OpenFOAM case folder (``path/constant/polyMesh`` is written).
    format : str, optional
        See :func:`read`; ``.msh`` is written as Gmsh 4.1 ASCII unless ``msh-binary`` or ``msh22`` is given.
    strict : bool
        Refuse (InputError) to write what the format cannot hold exactly (curved elements and periodic pairs
        in SU2, curved elements in OpenFOAM) instead of writing the rest with one warning.
    triangles : bool
        Write each quad of :attr:`~airfoilmesh.Mesh.quads` as two triangles (by default ``.msh``, ``.su2``,
        ``.vtu`` write quadrilaterals, OpenFOAM hexahedra; ``.gri`` always triangles).

    Examples
    --------
    >>> import tempfile
    >>> from airfoilmesh import Mesh
    >>> square = Mesh([[0.0, 0], [1, 0], [1, 1], [0, 1]], [[0, 1, 2], [0, 2, 3]],
    ...               {"Wall": [[0, 1], [1, 2], [2, 3], [3, 0]]})
    >>> folder = tempfile.mkdtemp()
    >>> write(square, f"{folder}/case/").relative_to(folder).as_posix()
    'case/constant/polyMesh'
    """
    return format_of(path, format).write(mesh, path, strict=strict, triangles=triangles)


def check_writable(path: str | os.PathLike, format: str | None = None, mesh_order: int | None = None,
                   strict: bool = False, periodic: bool = False) -> Format:
    """Refuse at once what :func:`write` would refuse for ``path``, before a command does any work: an unknown
    format or extension, an output folder that does not exist (or a file where a folder belongs), and, with
    ``strict`` and the mesh's geometric order ``mesh_order`` known (and ``periodic``, whether it has periodic pairs),
    what the format cannot hold (SU2 and a curved mesh). Nothing is written; returns the format.

    Raises
    ------
    InputError
        The format or extension is not known (the message lists the known ones), or ``strict`` and a loss, the
        message naming ``path``.
    OSError
        Where ``path`` points (as :func:`~airfoilmesh.formats.textio.check_output_path` raises it).

    Examples
    --------
    >>> import tempfile
    >>> folder = tempfile.mkdtemp()
    >>> check_writable(f"{folder}/out.su2", mesh_order=1, strict=True).name
    'su2'
    >>> check_writable(f"{folder}/q3.su2", mesh_order=3, strict=True)
    Traceback (most recent call last):
    ...
    airfoilmesh.errors.InputError: .../q3.su2: SU2 holds straight triangles only and the mesh has curved ...
    """
    from .textio import check_output_folder, check_output_path

    fmt = format_of(path, format)
    if fmt.folder:
        check_output_folder(path)
    else:
        check_output_path(path)
    refusal = fmt.strict_refusal(mesh_order, periodic) if strict and mesh_order is not None else None
    if refusal:
        raise InputError(f"{os.fspath(path)}: {refusal}")
    return fmt
