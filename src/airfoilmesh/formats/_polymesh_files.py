"""The files of an OpenFOAM ``polyMesh`` folder (``points``, ``faces``, ``owner``, ``neighbour``, ``boundary``):
the arrays they hold (:class:`PolyMesh`), written as ASCII text and read back (``.gz`` files too), every search
linear in the file (docs/design/formats.md, "OpenFOAM face order")."""

from __future__ import annotations

import gzip
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import quote
from .common import FormatError
from .textio import format_floats, format_uints, join_columns, text_column
from .textscan import MAX_TOKEN, long_token, parse_numbers, scan_lines

__all__ = ["Patch", "PolyMesh", "polymesh_files", "load_polymesh"]


@dataclass
class Patch:
    name: str
    type: str
    start: int
    n_faces: int
    extra: dict = field(default_factory=dict)


@dataclass
class PolyMesh:
    """An OpenFOAM polyMesh in arrays (0-based, OpenFOAM's own numbering).

    Attributes
    ----------
    points : (P, 3) float64
    faces : (F, 4) int64
        Point labels of each face; a triangle repeats its last point (``sizes`` says which).
    sizes : (F,) int64
        Points per face (3 or 4 here).
    owner : (F,) int64
    neighbour : (F_internal,) int64
    patches : list of Patch
    """

    points: np.ndarray
    faces: np.ndarray
    sizes: np.ndarray
    owner: np.ndarray
    neighbour: np.ndarray
    patches: list[Patch]

    @property
    def n_cells(self) -> int:
        return int(max(self.owner.max(initial=-1), self.neighbour.max(initial=-1))) + 1


# ================================================================================================ writing
_BANNER = (b"/*--------------------------------*- C++ -*----------------------------------*\\\n"
           b"  Written by airfoilmesh: a 2D mesh extruded one cell thick\n"
           b"\\*---------------------------------------------------------------------------*/\n")


def _header(cls: str, obj: str, note: str | None = None) -> bytes:
    lines = ["FoamFile", "{", "    version     2.0;", "    format      ascii;", f"    class       {cls};"]
    if note:
        lines.append(f'    note        "{note}";')
    lines += ['    location    "constant/polyMesh";', f"    object      {obj};", "}", "// " + "* " * 37, "", ""]
    return _BANNER + "\n".join(lines).encode()


def _label_list(a: np.ndarray) -> bytes:
    text = join_columns([format_uints(a)]) if a.size else b""
    return f"{a.size}\n(\n".encode() + text + b")\n"


def polymesh_files(pm: PolyMesh) -> dict[str, bytes]:
    """The ASCII text of each file of the polyMesh folder, by file name."""
    n_int = len(pm.neighbour)
    note = (f"nPoints:{len(pm.points)}  nCells:{pm.n_cells}  nFaces:{len(pm.faces)}  "
            f"nInternalFaces:{n_int}")
    p = len(pm.points)
    pts = join_columns([text_column(b"(", p), format_floats(pm.points[:, 0]), format_floats(pm.points[:, 1]),
                        format_floats(pm.points[:, 2]), text_column(b")", p)]) if p else b""
    parts = []
    for k in (4, 3):
        sel = np.flatnonzero(pm.sizes == k)
        if sel.size == 0:
            continue
        runs = np.flatnonzero(np.diff(sel) != 1)
        for a, b in zip(np.concatenate([[0], runs + 1]), np.concatenate([runs + 1, [sel.size]])):
            f = pm.faces[sel[a:b], :k]
            parts.append((int(sel[a]), join_columns([text_column(f"{k}(".encode(), len(f)),
                                                     *(format_uints(f[:, i]) for i in range(k)),
                                                     text_column(b")", len(f))])))
    faces = b"".join(t for _, t in sorted(parts))
    bnd = [f"{len(pm.patches)}", "("]
    for patch in pm.patches:
        bnd += [f"    {patch.name}", "    {", f"        type            {patch.type};"]
        extra = dict(patch.extra)
        groups = extra.pop("inGroups", (patch.type,) if patch.type in ("empty", "cyclic", "wall", "symmetryPlane")
                           else ())
        if isinstance(groups, str):  # as read from a boundary file
            bnd.append(f"        inGroups        {groups};")
        elif groups:
            bnd.append(f"        inGroups        List<word> {len(groups)}({' '.join(groups)});")
        bnd += [f"        nFaces          {patch.n_faces};", f"        startFace       {patch.start};"]
        bnd += [f"        {k:<15} {v};" for k, v in extra.items()]
        bnd.append("    }")
    bnd += [")", "", "// " + "*" * 73, ""]
    return {
        "points": _header("vectorField", "points") + f"{p}\n(\n".encode() + pts + b")\n",
        "faces": _header("faceList", "faces") + f"{len(pm.faces)}\n(\n".encode() + faces + b")\n",
        "owner": _header("labelList", "owner", note) + _label_list(pm.owner),
        "neighbour": _header("labelList", "neighbour", note) + _label_list(pm.neighbour),
        "boundary": _header("polyBoundaryMesh", "boundary") + "\n".join(bnd).encode(),
    }


# ================================================================================================ reading
_COMMENTS = re.compile(rb"/\*.*?(?:\*/|\Z)|//[^\n]*", re.DOTALL)
_HEADER = re.compile(rb"FoamFile\s*\{")
_LIST = re.compile(rb"\s*(\d+)\s*([({])")


def _read(folder: Path, name: str) -> tuple[Path, bytes]:
    path = folder / name
    try:
        if path.is_file():
            return path, path.read_bytes()
        gz = folder / f"{name}.gz"
        if gz.is_file():
            return gz, gzip.decompress(gz.read_bytes())
    except (OSError, EOFError, gzip.BadGzipFile) as exc:
        raise FormatError(path, None, f"cannot read the file: {getattr(exc, 'strerror', None) or exc}") from None
    raise FormatError(path, None, "missing; expected a polyMesh folder with points, faces, owner, neighbour and "
                                  "boundary")


def _body(path: Path, data: bytes, cls: str | None = None) -> bytes:
    """The content after the FoamFile header, comments removed; an error for a binary file. Every search is
    linear in the file (no pattern that rescans the text from each place it could start)."""
    at = data.find(b"FoamFile")
    m = _HEADER.match(data, at) if at >= 0 else None
    close = data.find(b"}", m.end()) if m is not None else -1
    if close < 0:
        raise FormatError(path, None, "no FoamFile header; expected an OpenFOAM file")
    head = data[m.end() : close]
    fmt = re.search(rb"format\s+(\w+)\s*;", head)
    if fmt is not None and fmt.group(1) != b"ascii":
        raise FormatError(path, None, f"format {fmt.group(1).decode()}; expected ascii (convert with "
                                      "foamFormatConvert, after setting writeFormat ascii)")
    if cls is not None:
        c = re.search(rb"class\s+(\w+)\s*;", head)
        if c is not None and c.group(1).decode() != cls:
            raise FormatError(path, None, f"class {c.group(1).decode()}; expected {cls}")
    return _COMMENTS.sub(b" ", data[close + 1 :])


def _count(path: Path, digits: bytes, what: str) -> int:
    """A count of at most 18 digits (int64 holds it; Python's int() refuses 4,300)."""
    if len(digits) > 18:
        raise FormatError(path, None, f"found a count of {len(digits)} digits ({quote(digits)}); expected the "
                                      f"{what} list's count")
    return int(digits)


def _list(path: Path, body: bytes, what: str) -> tuple[int, bytes, bool]:
    """The count, the text between the outer parentheses of ``N ( ... )`` (or the value of ``N{v}``, a uniform
    list, which OpenFOAM writes for labels that are all alike) and whether the list is uniform."""
    m = _LIST.match(body)
    if m is None:
        raise FormatError(path, None, f"found {quote(body.strip()[:40])}; expected the {what} list 'N ( ... )'")
    n = _count(path, m.group(1), what)
    if m.group(2) == b"{":
        close = body.find(b"}", m.end())
        if close < 0:
            raise FormatError(path, None, f"the uniform {what} list has no closing '}}'; expected 'N{{value}}'")
        return n, body[m.end() : close], True
    close = body.rfind(b")")
    if close < m.end():
        raise FormatError(path, None, f"the {what} list has no closing ')'; expected a complete list")
    return n, body[m.end() : close], False


def _numbers(path: Path, text: bytes, dtype, count: int, what: str) -> np.ndarray:
    a = parse_numbers(text.translate(bytes.maketrans(b"()", b"  ")), dtype, count)
    if a is None:
        kind = "labels" if dtype != np.float64 else "numbers"
        raise FormatError(path, None, f"the {what} list does not hold {count} {kind}; expected as many as its count")
    return a


def _labels(path: Path, body: bytes, what: str, most: int) -> np.ndarray:
    """A label list (uniform or not) of at most ``most`` labels."""
    n, text, uniform = _list(path, body, what)
    if n > most:
        raise FormatError(path, None, f"the {what} list announces {n} labels; expected at most {most}, one per face")
    if uniform:
        return np.full(n, _numbers(path, text, np.int64, 1, what)[0])
    return _numbers(path, text, np.int64, n, what)


def _faces(path: Path, text: bytes, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Faces ``k(p0 ... pk-1)``: (n, 4) padded by repeating the last point, and their sizes."""
    buf = np.frombuffer(text, dtype=np.uint8)
    digit = (buf >= 48) & (buf <= 57)
    last = np.flatnonzero(digit & ~np.append(digit[1:], False))
    after = buf[np.minimum(last + 1, max(buf.size - 1, 0))] if last.size else last
    is_count = after == 40  # a count is written against its '('
    flat = _numbers(path, text, np.int64, last.size, "faces")
    cpos = np.flatnonzero(is_count)
    if cpos.size != n:
        raise FormatError(path, None, f"found {cpos.size} faces; expected {n} as the list's count says")
    k = flat[cpos]
    if n and ((np.diff(np.append(cpos, flat.size)) - 1 != k).any()):
        raise FormatError(path, None, "a face lists a different number of points than its count; expected "
                                      "'k(p0 ... pk-1)'")
    if n and (k.max() > 4 or k.min() < 3):
        raise FormatError(path, None, f"found a face of {int(k.max() if k.max() > 4 else k.min())} points; expected "
                                      "triangles and quadrilaterals (a 2D mesh extruded one cell thick)")
    out = np.empty((n, 4), dtype=np.int64)
    for j in range(4):
        out[:, j] = flat[cpos + 1 + np.minimum(j, k - 1)]
    return out, k


def _boundary(path: Path, body: bytes) -> list[Patch]:
    """The patches ``name { key value; ... }``, found by their braces (no pattern that can rescan the text), every
    token first bounded (:data:`~.textscan.MAX_TOKEN`)."""
    n, text, uniform = _list(path, body, "boundary")
    long_at = scan_lines(text, max_token=MAX_TOKEN).long_token
    if long_at >= 0:
        raise FormatError(path, None, long_token(text, long_at, "patch names and entries"))
    opens = text.count(b"{")
    if uniform or opens != n or text.count(b"}") != n:
        raise FormatError(path, None, f"the boundary list announces {n} patches and holds {opens} "
                                      "'name { ... }' blocks; expected one block per patch")
    out, pos = [], 0
    for _ in range(n):
        a = text.find(b"{", pos)
        b = text.find(b"}", a)
        head = text[pos:a].split()
        if b < 0 or text.find(b"{", a + 1, b) >= 0 or len(head) != 1:
            raise FormatError(path, None, f"found {quote(text[pos : a + 1].strip())}; expected one patch name "
                                          "before each '{', each block closed before the next")
        name = head[0].decode("utf-8", "replace")
        entries = {}
        for item in text[a + 1 : b].split(b";")[:-1]:
            kv = item.split(None, 1)
            if kv:
                entries[kv[0].decode("utf-8", "replace")] = kv[1].strip().decode("utf-8", "replace") if len(kv) > 1 \
                    else ""
        for key in ("type", "startFace", "nFaces"):
            value = entries.get(key)
            if value is None or (key != "type" and not (value.isdigit() and value.isascii() and len(value) <= 18)):
                found = "no " + key if value is None else f"{key} {quote(value)}"
                raise FormatError(path, None, f"patch {quote(name)} has {found}; expected a type, and startFace "
                                              "and nFaces as whole numbers")
        out.append(Patch(name, entries.pop("type"), int(entries.pop("startFace")), int(entries.pop("nFaces")),
                         entries))
        pos = b + 1
    return out


def load_polymesh(folder: str | os.PathLike) -> PolyMesh:
    """Read the arrays of a polyMesh folder (ASCII; ``.gz`` files too)."""
    folder = Path(folder)
    path, data = _read(folder, "points")
    n, text, uniform = _list(path, _body(path, data), "points")
    if uniform:
        raise FormatError(path, None, "a uniform points list (all points alike); expected 'N ( (x y z) ... )'")
    points = _numbers(path, text, np.float64, 3 * n, "points").reshape(n, 3)
    path, data = _read(folder, "faces")
    body = _body(path, data)
    if b"faceCompactList" in data[:2000]:
        raise FormatError(path, None, "class faceCompactList; expected faceList (write the mesh in ascii)")
    nf, text, uniform = _list(path, body, "faces")
    if uniform:
        raise FormatError(path, None, "a uniform faces list (all faces alike); expected 'N ( k(p0 ... pk-1) ... )'")
    faces, sizes = _faces(path, text, nf)
    path, data = _read(folder, "owner")
    owner = _labels(path, _body(path, data), "owner", nf)
    path, data = _read(folder, "neighbour")
    neighbour = _labels(path, _body(path, data), "neighbour", nf)
    path, data = _read(folder, "boundary")
    patches = _boundary(path, _body(path, data))
    if len(owner) != nf:
        raise FormatError(folder / "owner", None, f"owner has {len(owner)} entries for {nf} faces; expected one "
                                                  "per face")
    return PolyMesh(points, faces, sizes, owner, neighbour, patches)
