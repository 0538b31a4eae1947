"""SU2 native meshes (``.su2``), read and written by our own code (docs/design/formats.md, "SU2").

SU2 holds straight triangles and quadrilaterals, every point used, and no periodic pairs: a writer that leaves
something out says so in one warning (``strict=True`` refuses instead). The quads of a mesh
(:attr:`~airfoilmesh.Mesh.quads`) are written as quadrilaterals (type 9) after the triangles, unless
``triangles=True``; a file's quadrilaterals are read as two triangles paired in the mesh's quads.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np

from ..errors import InputError, quote
from ..mesh import Mesh
from .cells import interleaved, mesh_cells, paired_triangles
from .common import (
    BOUND_EXPECTED,
    FormatError,
    boundary_half_edges,
    counter_clockwise,
    curved_loss,
    linear_mesh,
    read_bytes,
    safe_name,
    sniff,
    unbounded_node,
)
from .textio import atomic_write, format_floats, format_uints, join_columns, text_column
from .textscan import fixed_width_ints, parse_numbers, scan_lines

__all__ = ["read_su2", "write_su2", "su2_bytes", "strict_refusal"]

TRIANGLE, QUADRILATERAL, LINE = 5, 9, 3
_OTHER = {10: ("tetrahedron", 3), 12: ("hexahedron", 3), 13: ("prism", 3),
          14: ("pyramid", 3), 1: ("vertex", 0)}


# ---------------------------------------------------------------------------------------------- writing
def strict_refusal(order: int, periodic: bool) -> str | None:
    """What ``strict=True`` refuses in a mesh of geometric order ``order`` with (or without) periodic pairs, or
    None: SU2 holds neither curved elements nor periodic pairs.

    Examples
    --------
    >>> strict_refusal(1, False) is None, strict_refusal(1, True).split(" (")[0]
    (True, 'SU2 meshes hold no periodic pairs')
    """
    if order > 1:
        return curved_loss("SU2 holds straight triangles only", order)
    if periodic:
        return ("SU2 meshes hold no periodic pairs (SU2 sets periodicity in its config, MARKER_PERIODIC) and the "
                "mesh has some; without --strict the rest is written")
    return None


def su2_bytes(mesh: Mesh, strict: bool = False, notes: list[str] | None = None, triangles: bool = False) -> bytes:
    """The ``.su2`` text of a mesh (see the module docstring; ``triangles``: every element a triangle); what is left
    out is added to ``notes``.

    Raises
    ------
    InputError
        ``strict`` and what SU2 cannot hold (:func:`strict_refusal`).
    """
    refusal = strict_refusal(mesh.order, bool(mesh.periodic)) if strict else None
    if refusal:
        raise InputError(refusal)
    lin, _, lost = linear_mesh(mesh, "SU2")
    if notes is not None:
        notes += lost
        if mesh.periodic:
            notes.append(f"{sum(len(p) for _, p in mesh.periodic)} periodic node pair(s) not written (SU2 sets "
                         "periodicity in its config: MARKER_PERIODIC)")
    cells = mesh_cells(lin, triangles)
    elems = np.asarray(lin.corners)[cells.triangles]
    quads = cells.quad_nodes
    m, n = len(cells.is_quad), lin.n_nodes
    # the element and point indices are implied by the order (SU2's legacy trailing index is left out)
    out = [b"NDIME= 2\n", f"NELEM= {m}\n".encode()]
    if len(elems):
        out.append(join_columns([text_column(b"5", len(elems)), *(format_uints(elems[:, k]) for k in range(3))]))
    if len(quads):
        out.append(join_columns([text_column(b"9", len(quads)), *(format_uints(quads[:, k]) for k in range(4))]))
    out.append(f"NPOIN= {n}\n".encode())
    if n:
        out.append(join_columns([format_floats(lin.nodes[:, 0]), format_floats(lin.nodes[:, 1])]))
    names = _marker_names(list(lin.boundaries), notes)
    out.append(f"NMARK= {len(names)}\n".encode())
    if names:
        half = boundary_half_edges(lin)
        flat = np.asarray(lin.corners).ravel()
        for group, name in zip(lin.boundaries, names):
            h = half[group]
            out.append(f"MARKER_TAG= {name}\nMARKER_ELEMS= {len(h)}\n".encode())
            if len(h):
                e, j = np.divmod(h, 3)
                a = flat[h]
                b = flat[3 * e + (j + 1) % 3]  # domain on the left: corner j to corner j+1
                out.append(join_columns([text_column(b"3", len(h)),
                                         format_uints(a), format_uints(b)]))
    return b"".join(out)


def _marker_names(groups: list[str], notes: list[str] | None) -> list[str]:
    """Group names as SU2 marker tags: one token without ``=``; changed ones are noted."""
    out, changed = [], []
    for name in groups:
        tag = safe_name(name)
        while tag in out:
            tag += "_"
        if tag != name:
            changed.append(f"{name!r} -> {tag!r}")
        out.append(tag)
    if changed and notes is not None:
        notes.append(f"marker names made single tokens: {', '.join(changed)}")
    return out


def write_su2(mesh: Mesh, path: str | os.PathLike, strict: bool = False, triangles: bool = False) -> Path:
    """Write a mesh as an SU2 file, atomically; returns the path.

    Parameters
    ----------
    strict : bool
        Refuse curved elements and periodic pairs (InputError naming ``path``: :func:`strict_refusal`) instead of
        leaving them out with one warning.
    triangles : bool
        Write each quad of :attr:`~airfoilmesh.Mesh.quads` as its two triangles (type 5) instead of one
        quadrilateral (type 9).
    """
    notes: list[str] = []
    refusal = strict_refusal(mesh.order, bool(mesh.periodic)) if strict else None
    if refusal:
        raise InputError(f"{os.fspath(path)}: {refusal}")
    data = su2_bytes(mesh, False, notes, triangles)
    written = atomic_write(path, data)
    if notes:
        warnings.warn(f"{path}: " + "; ".join(notes), stacklevel=2)
    return written


# ---------------------------------------------------------------------------------------------- reading
_KEYS = (b"NDIME", b"NELEM", b"NPOIN", b"NMARK", b"MARKER_TAG", b"MARKER_ELEMS")


def _keywords(data: bytes) -> list[tuple[str, str, int, int]]:
    """(keyword, value text, offset of its line, offset after its line) of every keyword line, in file order.

    Found from the positions of ``=`` (one vectorised pass: numeric lines hold none; each line's first ``=``
    looked at once, so that a line of many is linear); a keyword counts where it starts its line (after blanks)
    and ``=`` follows it.
    """
    found = []
    buf = np.frombuffer(data, dtype=np.uint8)
    eqs = np.flatnonzero(buf == 61)
    if eqs.size == 0:
        return found
    newlines = np.flatnonzero(buf == 10)
    line_of = np.searchsorted(newlines, eqs)
    first = np.ones(eqs.size, dtype=bool)  # only the first '=' of a line can follow a keyword
    first[1:] = line_of[1:] != line_of[:-1]
    starts = np.where(line_of > 0, newlines[np.maximum(line_of - 1, 0)] + 1, 0) if newlines.size else 0 * eqs
    for line, eq in zip(starts[first].tolist(), eqs[first].tolist()):
        key = data[line:eq].strip()
        if key not in _KEYS:
            continue
        end = data.find(b"\n", eq)
        end = len(data) if end < 0 else end + 1
        found.append((key.decode(), data[eq + 1 : end].strip().decode("utf-8", "replace"), line, end))
    return found


class _File:
    def __init__(self, path: str, data: bytes):
        self.path, self.data = path, data
        self._newlines = None

    def line_no(self, offset: int) -> int:
        return self.data.count(b"\n", 0, offset) + 1

    def fail(self, offset: int | None, message: str):
        raise FormatError(self.path, None if offset is None else self.line_no(offset), message)

    def text_at(self, offset: int) -> str:
        e = self.data.find(b"\n", offset)
        return self.data[offset : e if e >= 0 else len(self.data)].strip().decode("utf-8", "replace")[:60]

    def block(self, key_end: int, region_end: int, n: int, dtype, what: str, widths: tuple[int, ...],
              at: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The n data lines after a keyword line (blank lines skipped), up to ``region_end`` (the next keyword):
        their start offsets, the position of each one's first value in the returned flat array, and the array.
        Each line must hold one of ``widths`` values; only blank and ``%`` lines may follow them."""
        if n == 0:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0, dtype=dtype)
        scan = scan_lines(self.data, key_end, region_end)
        starts, counts = scan.starts(), scan.counts
        data_lines = np.flatnonzero(counts > 0)
        lines = data_lines[:n]
        if lines.size < n:
            self.fail(at, f"{what}: {lines.size} lines follow where this line announces {n}; expected as many as "
                          "announced")
        for k in data_lines[n:]:
            if self.text_at(int(starts[k]))[:1] != "%":
                self.fail(int(starts[k]), f"found {self.text_at(int(starts[k]))!r} after the {n} lines announced "
                                          f"here; expected the next section (the count at line {self.line_no(at)} "
                                          "may be wrong)")
        c = counts[lines]
        bad = ~np.isin(c, widths)
        if bad.any():
            k = int(starts[lines[np.flatnonzero(bad)[0]]])
            self.fail(k, f"found {self.text_at(k)!r} ({int(c[np.flatnonzero(bad)[0]])} values); expected {what} with "
                         f"{' or '.join(map(str, widths))} values")
        first = np.zeros(n, dtype=np.int64)
        np.cumsum(c[:-1], out=first[1:])
        last = int(lines[-1])
        end = int(starts[last + 1]) if last + 1 < starts.size else region_end
        values = parse_numbers(self.data[int(starts[lines[0]]) : end], dtype, int(c.sum()))
        if values is None:
            for k in lines:  # only on failure: name the line
                s0 = int(starts[k])
                if parse_numbers(self.data[s0 : s0 + len(self.text_at(s0)) + 400].split(b"\n")[0], dtype,
                                 int(counts[k])) is None:
                    self.fail(s0, f"found {self.text_at(s0)!r}; expected {what} "
                                  f"({'numbers' if dtype == np.float64 else 'whole numbers'})")
            self.fail(at, f"{what}: expected numbers")
        return starts[lines], first, values


def read_su2(path: str | os.PathLike) -> Mesh:
    """Read a 2D SU2 mesh.

    Returns
    -------
    Mesh
        Nodes and triangles in file order (0-based; clockwise triangles are reoriented, with one warning), each
        quadrilateral two triangles in its place, paired in ``quads``; one boundary group per marker, named by its
        MARKER_TAG.

    Raises
    ------
    FormatError
        Naming the file and line: 3D meshes or elements, self-crossing quadrilaterals, counts that disagree with
        what follows, indices out of range, missing sections.
    """
    path = os.fspath(path)
    data = read_bytes(path)
    f = _File(path, data)
    keys = _keywords(data)
    if not keys or keys[0][0] != "NDIME":
        kind = sniff(data[:512])
        found = f"the start of {kind}" if kind else "no NDIME= line first"
        raise FormatError(path, 1, f"found {found}; expected an SU2 mesh, which starts with NDIME= (after % comments)")
    region_end = [k[2] for k in keys[1:]] + [len(data)]

    def count(i: int) -> int:
        key, value, at, _ = keys[i]
        tok = value.split()
        if not tok or not tok[0].isdigit() or len(tok[0]) > 12:
            f.fail(at, f"found {key}= {value[:40]!r}; expected a whole number")
        return int(tok[0])

    dim = count(0)
    if dim != 2:
        f.fail(keys[0][2], f"found NDIME= {dim}; expected 2 (airfoilmesh reads 2D meshes; a 3D mesh cannot become "
                           "a triangular 2D mesh)")
    where = {}
    markers = []
    for i, (key, value, at, _) in enumerate(keys):
        if key in ("NDIME", "NELEM", "NPOIN", "NMARK"):
            if key in where:
                f.fail(at, f"{key}= is given twice; expected one {key} section")
            where[key] = i
        elif key == "MARKER_TAG":
            markers.append([value, i, None])
        elif key == "MARKER_ELEMS":
            if not markers or markers[-1][2] is not None:
                f.fail(at, "MARKER_ELEMS= without its MARKER_TAG= before it; expected MARKER_TAG= name, then "
                           "MARKER_ELEMS= count")
            markers[-1][2] = i
    for key in ("NELEM", "NPOIN"):
        if key not in where:
            f.fail(None, f"no {key}= section; expected NDIME, NELEM, NPOIN and NMARK sections")

    # points
    i = where["NPOIN"]
    n = count(i)
    _, first, v = f.block(keys[i][3], region_end[i], n, np.float64, "node coordinates 'x y [index]'", (2, 3),
                          keys[i][2])
    if n and v.size == 2 * n:
        nodes = v.reshape(n, 2)
    else:
        nodes = np.stack([v[first], v[first + 1]], axis=1) if n else np.zeros((0, 2))
    bad = unbounded_node(nodes)
    if bad is not None:
        j, not_finite = bad
        f.fail(keys[i][2], f"node {j} (0-based) has a coordinate that is not finite; expected finite numbers"
               if not_finite else f"node {j} (0-based) has the coordinates {nodes[j].tolist()}; {BOUND_EXPECTED}")

    # elements: our own files are fixed-width columns, parsed without a per-number parse
    i = where["NELEM"]
    m = count(i)
    fast = (fixed_width_ints(data, keys[i][3], m) or _two_blocks(data, keys[i][3], region_end[i], m)) if m else None
    if fast is not None and fast[0].shape[1] in (4, 5, 6) and not data[fast[1] : region_end[i]].strip(b" \t\r\n%"):
        table = fast[0]
        etype, elems = table[:, 0], table[:, 1:]
        line_start = None
    else:
        line_start, first, v = f.block(keys[i][3], region_end[i], m, np.int64, "element lines 'type nodes... "
                                       "[index]'", tuple(range(2, 12)), keys[i][2])
        etype = v[first] if m else np.zeros(0, dtype=np.int64)
        elems = None

    def element_line(k: int) -> int | None:
        if line_start is not None:
            return int(line_start[k])
        width = data.find(b"\n", keys[i][3]) - keys[i][3] + 1
        return keys[i][3] + k * width

    is_quad = etype == QUADRILATERAL
    bad = np.flatnonzero((etype != TRIANGLE) & ~is_quad)
    if bad.size:
        t = int(etype[bad[0]])
        name, d = _OTHER.get(t, (f"element of type {t}", None))
        kind = "a 3D element" if d == 3 else "not a triangle or quadrilateral"
        f.fail(element_line(int(bad[0])), f"found a {name} (SU2 type {t}, {kind}); expected triangles (type 5) and "
                                          "quadrilaterals (type 9) in a 2D mesh")
    has_quads = bool(is_quad.any())
    at_tri = np.flatnonzero(~is_quad) if has_quads else None
    at_quad = np.flatnonzero(is_quad)
    if elems is None:
        c = np.diff(np.append(first, v.size))
        short = np.flatnonzero(c < np.where(is_quad, 5, 4))
        if short.size:
            f.fail(element_line(int(short[0])), "an element line has fewer nodes than its type; expected '5 a b c "
                                                "[index]' or '9 a b c d [index]'")
        rows = first if at_tri is None else first[at_tri]
        elems = np.stack([v[rows + 1], v[rows + 2], v[rows + 3]], axis=1) if m else np.zeros((0, 3), np.int64)
        quads = np.stack([v[first[at_quad] + k] for k in range(1, 5)], axis=1) if has_quads else None
    else:
        if has_quads and elems.shape[1] < 4:
            f.fail(element_line(int(at_quad[0])), "a quadrilateral line has fewer than 4 nodes; expected "
                                                  "'9 a b c d [index]'")
        quads = np.ascontiguousarray(elems[at_quad, :4]) if has_quads else None
        elems = np.ascontiguousarray(elems[:, :3] if at_tri is None else elems[at_tri, :3])
    tri_line = element_line if at_tri is None else (lambda k: element_line(int(at_tri[k])))
    _check_range(f, elems, tri_line, n, "element")
    notes: list[str] = []
    if len(elems):
        elems = counter_clockwise(path, nodes, elems, elems, np.array([0, 2, 1]), notes,
                                  lambda k: f.line_no(tri_line(k)))
    pairs = None
    if has_quads:
        quad_line = lambda k: element_line(int(at_quad[k]))  # noqa: E731
        _check_range(f, quads, quad_line, n, "element")
        a, b = paired_triangles(path, nodes, quads, notes, lambda k: f.line_no(quad_line(k)))
        elems, pairs = interleaved(is_quad, elems, a, b)

    # markers
    boundaries: dict[str, np.ndarray] = {}
    if "NMARK" in where:
        n_mark = count(where["NMARK"])
        if n_mark != len(markers):
            f.fail(keys[where["NMARK"]][2], f"NMARK= {n_mark} but the file has {len(markers)} MARKER_TAG= lines; "
                                            "expected as many markers as announced")
    elif markers:
        f.fail(keys[markers[0][1]][2], "MARKER_TAG= without NMARK= before it; expected NMARK= count first")
    for name, ti, ei in markers:
        if ei is None:
            f.fail(keys[ti][2], f"MARKER_TAG= {name[:40]!r} has no MARKER_ELEMS= after it")
        if not name or len(name.split()) != 1:
            f.fail(keys[ti][2], f"found MARKER_TAG= {name[:40]!r}; expected one name without spaces")
        k = count(ei)
        starts, first, v = f.block(keys[ei][3], region_end[ei], k, np.int64, "marker lines '3 a b'",
                                   (3, 4, 5, 6, 7), keys[ei][2])
        et = v[first] if k else np.zeros(0, dtype=np.int64)
        bad = np.flatnonzero(et != LINE)
        if bad.size:
            t = int(et[bad[0]])
            f.fail(int(starts[bad[0]]), f"found a boundary element of type {t} in marker {quote(name)}; expected lines "
                                        "(type 3) in a 2D mesh")
        c = np.diff(np.append(first, v.size))
        if (c != 3).any():
            f.fail(int(starts[np.flatnonzero(c != 3)[0]]), "found a marker line that is not '3 a b'; expected a "
                                                           "line of two nodes")
        faces = np.stack([v[first + 1], v[first + 2]], axis=1) if k else np.zeros((0, 2), dtype=np.int64)
        _check_range(f, faces, lambda r, s=starts: int(s[r]), n, f"marker {quote(name)}")
        if name in boundaries:
            f.fail(keys[ti][2], f"MARKER_TAG= {quote(name)} is given twice; expected distinct marker names")
        boundaries[name] = faces
    for a in (nodes, elems):
        a.flags.writeable = False  # handed to the Mesh without another copy
    mesh = Mesh(nodes, elems, boundaries, quads=pairs)
    for note in notes:
        warnings.warn(note, stacklevel=2)
    return mesh


def _two_blocks(data: bytes, start: int, end: int, m: int) -> tuple[np.ndarray, int] | None:
    """Our writer's element lines with quads: the triangle lines, then the quad lines, each block in fixed columns
    of its own width, as one (m, 5) table (a triangle's fifth column 0) and the offset after it; None otherwise."""
    buf = np.frombuffer(data, dtype=np.uint8, count=end - start, offset=start)
    ends = np.flatnonzero(buf == 10)[:m]
    if ends.size < m:
        return None
    widths = np.diff(ends, prepend=-1)
    t = int(np.argmax(widths != widths[0]))
    if t == 0:
        return None
    tri, quad = fixed_width_ints(data, start, t), fixed_width_ints(data, start + int(ends[t - 1]) + 1, m - t)
    if tri is None or quad is None or tri[0].shape[1] != 4 or quad[0].shape[1] != 5:
        return None
    table = np.zeros((m, 5), dtype=np.int64)
    table[:t, :4], table[t:] = tri[0], quad[0]
    return table, quad[1]


def _check_range(f: _File, idx: np.ndarray, line_of, n: int, what: str) -> None:
    if idx.size:
        lo, hi = int(idx.min()), int(idx.max())
        if lo < 0 or hi >= n:
            bad = (idx < 0) | (idx >= n)
            r = int(np.flatnonzero(bad.any(axis=1))[0])
            f.fail(line_of(r), f"{what} refers to node {int(idx[r][bad[r]][0])}, outside 0..{n - 1} (SU2 nodes are "
                               "0-based)")
