"""VTK XML unstructured grids (``.vtu``) for ParaView, read and written by our own numpy code.

Triangles (Lagrange triangles when curved) and the boundary faces as line cells, quality measures as cell data,
group names and periodic pairs as field data, appended raw binary (docs/design/formats.md, ".vtu appended data").
A straight mesh's quads (:attr:`~airfoilmesh.Mesh.quads`) are VTK_QUAD cells unless ``triangles=True``; a file's
quads are read as two triangles paired in the mesh's quads.
"""

from __future__ import annotations

import base64
import os
import warnings
import zlib
from pathlib import Path
from xml.etree import ElementTree as ET
from xml.sax.saxutils import quoteattr

import numpy as np

from ..errors import quote
from ..mesh import Mesh, corner_columns
from .cells import Cells, interleaved, mesh_cells, paired_triangles
from .common import (
    BOUND_EXPECTED,
    FormatError,
    boundary_half_edges,
    checked_groups,
    counter_clockwise,
    face_node_columns,
    planar,
    sniff,
    unbounded_node,
    unused_nodes,
)
from .nodeorder import gri_from_recursive, line_order, recursive_from_gri, reflect_permutation
from .textio import atomic_write
from .textscan import parse_numbers

__all__ = ["read_vtu", "write_vtu", "vtu_bytes", "VTK_TRIANGLE", "VTK_LAGRANGE_TRIANGLE", "VTK_LINE",
           "VTK_LAGRANGE_CURVE", "VTK_QUAD"]

VTK_VERTEX, VTK_LINE, VTK_TRIANGLE, VTK_QUADRATIC_EDGE, VTK_QUADRATIC_TRIANGLE = 1, 3, 5, 21, 22
VTK_LAGRANGE_CURVE, VTK_LAGRANGE_TRIANGLE, VTK_QUAD = 68, 69, 9
_OTHER_CELLS = {7: "polygon", 8: "pixel", 23: "quadratic quadrilateral", 28: "biquadratic quad",
                70: "Lagrange quadrilateral", 10: "tetrahedron", 11: "voxel", 12: "hexahedron", 13: "wedge",
                14: "pyramid", 24: "quadratic tetrahedron", 25: "quadratic hexahedron", 71: "Lagrange tetrahedron",
                72: "Lagrange hexahedron", 73: "Lagrange wedge", 74: "Lagrange pyramid", 34: "biquadratic triangle"}
_DTYPES = {"Float32": "f4", "Float64": "f8", "Int8": "i1", "Int16": "i2", "Int32": "i4", "Int64": "i8",
           "UInt8": "u1", "UInt16": "u2", "UInt32": "u4", "UInt64": "u8"}
PERIODIC_PREFIX = "periodic:"
_CELL_KIND = np.zeros(256, dtype=np.int8)
_CELL_KIND[VTK_VERTEX] = 1
_CELL_KIND[[VTK_LINE, VTK_QUADRATIC_EDGE, VTK_LAGRANGE_CURVE]] = 2
_CELL_KIND[[VTK_TRIANGLE, VTK_QUADRATIC_TRIANGLE, VTK_LAGRANGE_TRIANGLE]] = 3
_CELL_KIND[VTK_QUAD] = 4


# =============================================================================================== writing
def _triangle_quality(nodes: np.ndarray, corners: np.ndarray) -> dict[str, np.ndarray]:
    """Area, smallest angle (degrees), aspect ratio R / (2r) and closure error of every corner triangle, in one
    pass block by block (the definitions of :mod:`airfoilmesh.mesh_quality`, without its whole-mesh temporaries).

    The smallest angle is the one opposite the shortest edge a: ``atan2(4A, b^2 + c^2 - a^2)``. The closure
    error is |sum of n l| over the element's faces with each face's unit normal and length computed as the
    connectivity computes them (coordinates scaled by a power of two): on a mesh without periodic faces each
    term is bit for bit :func:`airfoilmesh.verification.closure_error`'s, only added in another order.
    """
    from ..topology import coordinate_scale

    scale = coordinate_scale(nodes)
    x = np.ascontiguousarray(nodes[:, 0])
    y = np.ascontiguousarray(nodes[:, 1])
    m = corners.shape[0]
    out = {k: np.empty(m) for k in ("area", "min_angle", "aspect_ratio", "closure_error")}
    step = 1 << 15
    for i in range(0, m, step):
        c = corners[i : i + step]
        px = [np.take(x, c[:, k]) for k in range(3)]
        py = [np.take(y, c[:, k]) for k in range(3)]
        # squared length of the edge opposite corner k
        l2 = [(px[(k + 2) % 3] - px[(k + 1) % 3]) ** 2 + (py[(k + 2) % 3] - py[(k + 1) % 3]) ** 2 for k in range(3)]
        a2 = 0.5 * ((px[1] - px[0]) * (py[2] - py[0]) - (px[2] - px[0]) * (py[1] - py[0]))
        out["area"][i : i + step] = a2
        shortest = np.minimum(np.minimum(l2[0], l2[1]), l2[2])
        total = l2[0] + l2[1] + l2[2]
        sx = np.zeros(len(c))
        sy = np.zeros(len(c))
        with np.errstate(divide="ignore", invalid="ignore"):
            out["min_angle"][i : i + step] = np.degrees(np.arctan2(4.0 * np.abs(a2), total - 2.0 * shortest))
            ln = [np.sqrt(v) for v in l2]
            s = 0.5 * (ln[0] + ln[1] + ln[2])
            r = ln[0] * ln[1] * ln[2] * s / (8.0 * a2 * a2)
            for j in range(3):  # half-edge j: corner j to corner j+1
                dx = (px[(j + 1) % 3] - px[j]) / scale
                dy = (py[(j + 1) % 3] - py[j]) / scale
                length = np.hypot(dx, dy)
                scaled = length * scale
                sx += (dy / length) * scaled
                sy += -(dx / length) * scaled
        out["aspect_ratio"][i : i + step] = np.where(a2 != 0, r, np.inf)
        out["closure_error"][i : i + step] = np.hypot(sx, sy)
    return out


def _cell_data(mesh: Mesh) -> dict[str, np.ndarray]:
    """Per element: area, min angle, aspect ratio, closure error (curved groups: their curved area and closure)."""
    from ..highorder import curved_areas, curved_closure

    data = _triangle_quality(mesh.nodes, np.asarray(mesh.corners))
    start = 0
    for g, q in zip(mesh.element_groups, mesh.orders):
        if q > 1 and len(g):
            X = mesh.nodes[g]
            data["area"][start : start + len(g)] = curved_areas(X)
            sums, _ = curved_closure(X)
            data["closure_error"][start : start + len(g)] = np.hypot(sums[:, 0], sums[:, 1])
        start += len(g)
    return data


def _lines(mesh: Mesh) -> list[tuple[int, int, np.ndarray]]:
    """Boundary faces as line cells: (group number 1-based, VTK type, (K, k) point ids), per group and type; each
    runs with the domain on its left (its element's counter-clockwise direction), however it is stored."""
    starts = np.cumsum([0] + [len(g) for g in mesh.element_groups])
    order_of_elem = np.repeat(np.array(mesh.orders, dtype=np.int64), np.diff(starts))
    flat = np.asarray(mesh.corners).ravel()
    out = []
    half = boundary_half_edges(mesh) if mesh.boundaries else {}
    for b, name in enumerate(mesh.boundaries):
        h = half[name]
        elem, j = np.divmod(h, 3)
        q_of = order_of_elem[elem] if mesh.order > 1 else np.ones(len(h), dtype=np.int64)
        if not len(h):
            out.append((b + 1, VTK_LINE, np.zeros((0, 2), dtype=np.int64)))
        for q in sorted(set(q_of.tolist())):
            sel = np.flatnonzero(q_of == q) if mesh.order > 1 else slice(None)
            if q == 1:  # corner j to corner j + 1: the domain on the left
                hs = h[sel]
                out.append((b + 1, VTK_LINE, np.stack([flat[hs], flat[hs - hs % 3 + (hs % 3 + 1) % 3]], axis=1)))
                continue
            cols = face_node_columns(q)  # the edge nodes from corner j to corner j + 1
            pts = np.empty((sel.size, q + 1), dtype=np.int64)
            for g, (elems, order) in enumerate(zip(mesh.element_groups, mesh.orders)):
                if order == q:
                    mine = np.flatnonzero((elem[sel] >= starts[g]) & (elem[sel] < starts[g + 1]))
                    pts[mine] = elems[(elem[sel][mine] - starts[g])[:, None], cols[j[sel][mine]]]
            out.append((b + 1, VTK_LAGRANGE_CURVE, pts[:, line_order(q)]))
    return out


class _Appended:
    """The raw appended data block: each array is a UInt64 byte count and its bytes; offsets are recorded."""

    def __init__(self):
        self.parts: list[bytes | memoryview] = []
        self.offset = 0

    def add(self, a: np.ndarray) -> int:
        a = np.ascontiguousarray(a)
        if a.dtype.byteorder == ">":
            a = a.astype(a.dtype.newbyteorder("<"))
        at = self.offset
        data = memoryview(a).cast("B") if a.size else b""
        self.parts += [np.uint64(len(data)).tobytes(), data]
        self.offset += 8 + len(data)
        return at


def _array_tag(app: _Appended, name: str | None, a: np.ndarray, components: int = 1) -> str:
    vtk_type = {v: k for k, v in _DTYPES.items()}[np.dtype(a.dtype).str[1:]]
    name_attr = f" Name={quoteattr(name)}" if name is not None else ""
    comp = f' NumberOfComponents="{components}"' if components > 1 or name is None else ""
    tuples = f' NumberOfTuples="{len(a) // components if components > 1 else len(a)}"' if name is not None else ""
    return (f'<DataArray type="{vtk_type}"{name_attr}{comp}{tuples} format="appended" '
            f'offset="{app.add(a)}"/>')


def _quad_cells(mesh: Mesh, cells: Cells, cell_data: bool):
    """The element cells of a straight mesh with quads, in cell order: connectivity, offsets, types, element group,
    and the quality arrays of each cell (a quad's area the sum of its triangles', its other measures the worse of
    its two triangles')."""
    is_quad = cells.is_quad
    size = np.where(is_quad, 4, 3)
    offsets = np.cumsum(size)
    conn = np.empty(int(offsets[-1]) if len(offsets) else 0, dtype=np.int64)
    start = offsets - size
    conn[start[~is_quad][:, None] + np.arange(3)] = np.asarray(mesh.corners)[cells.triangles]
    conn[start[is_quad][:, None] + np.arange(4)] = cells.quad_nodes
    lead = np.empty(len(is_quad), dtype=np.int64)
    lead[~is_quad], lead[is_quad] = cells.triangles, cells.quads.min(axis=1)
    group = np.searchsorted(np.cumsum([len(g) for g in mesh.element_groups]), lead, side="right") + 1
    data = {}
    if cell_data:
        for name, values in _cell_data(mesh).items():
            out = np.empty(len(is_quad))
            out[~is_quad] = values[cells.triangles]
            two = values[cells.quads]
            out[is_quad] = (two.sum(axis=1) if name == "area" else two.min(axis=1) if name == "min_angle"
                            else two.max(axis=1))
            data[name] = out
    return conn, offsets, np.where(is_quad, VTK_QUAD, VTK_TRIANGLE).astype(np.uint8), group.astype(np.int32), data


def vtu_bytes(mesh: Mesh, cell_data: bool = True, triangles: bool = False) -> bytes:
    """The ``.vtu`` file of a mesh (see the module docstring); ``cell_data=False`` leaves out the quality arrays
    (the group arrays are always written); ``triangles=True`` writes each quad as its two triangles (a curved
    mesh's quads are always written as their curved triangles)."""
    n = mesh.n_nodes
    app = _Appended()
    conn_parts, offsets_parts, types_parts, egroup, bgroup = [], [], [], [], []
    end = 0
    cells = mesh_cells(mesh, triangles or mesh.order > 1)
    quad_data = None
    if len(cells.quads):
        conn, offsets, kinds, group, quad_data = _quad_cells(mesh, cells, cell_data)
        conn_parts.append(conn)
        offsets_parts.append(offsets)
        end = int(offsets[-1])
        types_parts.append(kinds)
        egroup.append(group)
    for g, (elems, q) in enumerate(zip(mesh.element_groups, mesh.orders) if quad_data is None else ()):
        k = elems.shape[1]
        conn_parts.append(elems if q == 1 else elems[:, recursive_from_gri(q)])
        offsets_parts.append(end + k * np.arange(1, len(elems) + 1, dtype=np.int64))
        end += k * len(elems)
        types_parts.append(np.full(len(elems), VTK_TRIANGLE if q == 1 else VTK_LAGRANGE_TRIANGLE, dtype=np.uint8))
        egroup.append(np.full(len(elems), g + 1, dtype=np.int32))
    m = len(cells.is_quad)
    lines = _lines(mesh)
    for b, vtk_type, pts in lines:
        k = pts.shape[1]
        conn_parts.append(pts)
        offsets_parts.append(end + k * np.arange(1, len(pts) + 1, dtype=np.int64))
        end += k * len(pts)
        types_parts.append(np.full(len(pts), vtk_type, dtype=np.uint8))
        bgroup.append(np.full(len(pts), b, dtype=np.int32))
    n_lines = sum(len(p) for _, _, p in lines)
    n_cells = m + n_lines

    # A 1-byte array first, the 1-byte types last: every other raw offset is odd, which meshio's reader of raw
    # appended data needs to keep the arrays apart (docs/design/formats.md, ".vtu appended data").
    field = [_array_tag(app, "airfoilmesh_vtu", np.array([1], dtype=np.uint8))]
    for b, name in enumerate(mesh.boundaries):
        field.append(_array_tag(app, name, np.array([b + 1, 1], dtype=np.int32)))
    for k, (kind, pairs) in enumerate(mesh.periodic):
        field.append(_array_tag(app, f"{PERIODIC_PREFIX}{k + 1}:{kind}", np.ascontiguousarray(pairs).ravel(), 2))
    xyz = np.zeros((n, 3))
    xyz[:, :2] = mesh.nodes
    points = _array_tag(app, None, xyz.ravel(), 3)
    cells = [_array_tag(app, "connectivity", np.concatenate([np.ravel(c) for c in conn_parts])),
             _array_tag(app, "offsets", np.concatenate(offsets_parts))]
    del conn_parts
    data = []
    if cell_data:
        nan = np.full(n_lines, np.nan)
        for name, values in (_cell_data(mesh) if quad_data is None else quad_data).items():
            data.append(_array_tag(app, name, np.concatenate([values, nan])))
    zeros_e, zeros_b = np.zeros(n_lines, dtype=np.int32), np.zeros(m, dtype=np.int32)
    data.append(_array_tag(app, "element_group", np.concatenate([*egroup, zeros_e])))
    data.append(_array_tag(app, "boundary_group", np.concatenate([zeros_b, *bgroup])))
    cells.append(_array_tag(app, "types", np.concatenate(types_parts)))  # last: 1 byte per cell (see above)
    head = "\n".join([
        '<?xml version="1.0"?>',
        '<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64">',
        "<UnstructuredGrid>",
        "<FieldData>", *field, "</FieldData>",
        f'<Piece NumberOfPoints="{n}" NumberOfCells="{n_cells}">',
        "<Points>", points, "</Points>",
        "<Cells>", *cells, "</Cells>",
        "<CellData>", *data, "</CellData>",
        "</Piece>",
        "</UnstructuredGrid>",
        '<AppendedData encoding="raw">',
        "_",
    ])
    return b"".join([head.encode("utf-8"), *app.parts, b"\n</AppendedData>\n</VTKFile>\n"])


def write_vtu(mesh: Mesh, path: str | os.PathLike, cell_data: bool = True, triangles: bool = False) -> Path:
    """Write a mesh as a ``.vtu`` file for ParaView, atomically; returns the path.

    Parameters
    ----------
    cell_data : bool
        Also write the quality arrays (area, min angle, aspect ratio, closure error).
    triangles : bool
        Write each quad of :attr:`~airfoilmesh.Mesh.quads` as its two triangles instead of one VTK_QUAD.
    """
    return atomic_write(path, vtu_bytes(mesh, cell_data, triangles))


# =============================================================================================== reading
class _Reader:
    """A file's XML tree and its arrays. ``data`` is the whole file, or, with ``file`` given, only its head up to
    the first byte of the appended data and ``stop``, the offset of ``</AppendedData>``: the raw arrays are then
    read from the file one by one, straight into their own arrays (no copy of the whole file, and the arrays
    the reader never asks for, such as the quality measures, are not read at all)."""

    def __init__(self, path: str, data: bytes, file=None, stop: int | None = None):
        self.path, self.data, self.file = path, data, None
        head = data[:512].lstrip(b"\xef\xbb\xbf").lstrip()
        if not head.startswith((b"<?xml", b"<VTKFile")):
            kind = sniff(data[:512])
            self.fail(f"found {'the start of ' + kind if kind else repr(head[:30])}; expected a VTK XML file "
                      "(<VTKFile type=\"UnstructuredGrid\" ...>)")
        at = data.find(b"<AppendedData")
        self.appended = None
        try:
            if at >= 0:
                tag_end = data.find(b">", at)
                tag = data[at : tag_end + 1]
                self.encoding = "base64" if b'"base64"' in tag else "raw"
                under = data.find(b"_", tag_end)
                if under < 0:
                    self.fail("<AppendedData> has no '_' before its data; expected VTK's appended layout")
                self.appended = (under + 1, data.rfind(b"</AppendedData>") if file is None else stop)
                root = ET.fromstring(data[:at] + b"</VTKFile>")
            else:
                root = ET.fromstring(data)
        except ET.ParseError as exc:
            self.fail(f"the XML is malformed ({exc}); expected a VTK XML file")
        if root.tag != "VTKFile" or root.get("type") != "UnstructuredGrid":
            self.fail(f"found <{root.tag} type={root.get('type')!r}>; expected <VTKFile type=\"UnstructuredGrid\">")
        self.root = root
        self.header = np.dtype(_DTYPES.get(root.get("header_type", "UInt32"), "u4"))
        self.big = root.get("byte_order", "LittleEndian") == "BigEndian"
        if self.big:
            self.header = self.header.newbyteorder(">")
        self.compressor = root.get("compressor")
        if self.compressor not in (None, "vtkZLibDataCompressor"):
            self.fail(f"found compressor {self.compressor!r}; expected none or vtkZLibDataCompressor")
        if file is not None:
            if self.appended is not None and self.encoding == "raw" and self.compressor is None:
                self.file = file
            else:  # inline, base64 or compressed arrays: read as a whole
                file.seek(0)
                self.data = file.read()
                if self.appended is not None:
                    self.appended = (self.appended[0], self.data.rfind(b"</AppendedData>"))

    def fail(self, message: str):
        raise FormatError(self.path, None, message)

    def count(self, el: ET.Element, name: str, default: str) -> int:
        """The whole, non-negative number an attribute holds."""
        text = el.get(name, default).strip()
        if not text.isdigit() or not text.isascii() or len(text) > 18:  # int64 holds it; int() refuses 4,300 digits
            self.fail(f"<{el.tag}> has {name}={quote(text)}; expected a whole number >= 0 (at most 18 digits)")
        return int(text)

    def array(self, el: ET.Element) -> np.ndarray:
        kind = el.get("type")
        if kind not in _DTYPES:
            self.fail(f"DataArray {quote(el.get('Name') or '')} has type {quote(kind or '')}; expected one of "
                      f"{', '.join(_DTYPES)}")
        dtype = np.dtype(_DTYPES[kind])
        if self.big:
            dtype = dtype.newbyteorder(">")
        fmt = el.get("format", "ascii")
        if fmt == "ascii":
            a = parse_numbers((el.text or "").encode("utf-8", "replace"), np.float64 if dtype.kind == "f" else np.int64)
            if a is None:
                self.fail(f"DataArray {quote(el.get('Name') or '')} holds something that is not a number")
            return a.astype(dtype)
        if fmt == "binary":
            return self._decode(base64.b64decode((el.text or "").strip()), dtype, b64=(el.text or "").strip())
        if fmt == "appended":
            if self.appended is None:
                self.fail(f"DataArray {el.get('Name')!r} is appended but the file has no <AppendedData>")
            start, stop = self.appended
            offset = self.count(el, "offset", "0")
            if self.encoding == "raw":
                return self._raw(start + offset, stop, dtype)
            text = self.data[start + offset : stop].strip()
            return self._decode(None, dtype, b64=text.decode("ascii"))
        self.fail(f"DataArray {quote(el.get('Name') or '')} has format {quote(fmt)}; expected ascii, binary or "
                  "appended")

    def _raw(self, pos: int, stop: int, dtype) -> np.ndarray:
        h = self.header.itemsize
        if self.compressor is None:
            if pos + h > stop:
                self.fail("an appended array runs past the end of <AppendedData>")
            head = self.data if self.file is None else self._read_at(pos, np.empty(h, np.uint8))
            size = int(np.frombuffer(head, self.header, 1, 0 if self.file else pos)[0])
            if pos + h + size > stop or size % dtype.itemsize:
                self.fail("an appended array runs past the end of <AppendedData>; expected a complete file")
            if self.file is not None:
                return self._read_at(pos + h, np.empty(size // dtype.itemsize, dtype))
            return np.frombuffer(self.data, dtype, size // dtype.itemsize, pos + h)
        blocks = int(np.frombuffer(self.data, self.header, 1, pos)[0])
        head = np.frombuffer(self.data, self.header, 3 + blocks, pos)
        at = pos + h * (3 + blocks)
        out = []
        for size in head[3:].tolist():
            out.append(zlib.decompress(self.data[at : at + size]))
            at += size
        return np.frombuffer(b"".join(out), dtype)

    def _read_at(self, pos: int, out: np.ndarray) -> np.ndarray:
        """``out`` filled with the file's bytes from ``pos`` on."""
        self.file.seek(pos)
        if self.file.readinto(memoryview(out).cast("B")) != out.nbytes:
            self.fail("an appended array runs past the end of the file; expected a complete file")
        return out

    def _decode(self, raw: bytes | None, dtype, b64: str) -> np.ndarray:
        h = self.header.itemsize
        try:
            if self.compressor is None:
                raw = base64.b64decode(b64) if raw is None else raw
                size = int(np.frombuffer(raw, self.header, 1, 0)[0])
                return np.frombuffer(raw, dtype, size // dtype.itemsize, h)
            # compressed: the header is encoded on its own, then the blocks
            first = base64.b64decode(b64[: 4 * -(-3 * h // 3)])
            blocks = int(np.frombuffer(first, self.header, 1, 0)[0])
            head_len = 4 * -(-(3 + blocks) * h // 3)
            head = np.frombuffer(base64.b64decode(b64[:head_len]), self.header, 3 + blocks, 0)
            body = base64.b64decode(b64[head_len:])
            out, at = [], 0
            for size in head[3:].tolist():
                out.append(zlib.decompress(body[at : at + size]))
                at += size
            return np.frombuffer(b"".join(out), dtype)
        except (ValueError, zlib.error, TypeError) as exc:
            self.fail(f"a binary DataArray cannot be decoded ({exc}); expected base64 data as VTK writes it")


def read_vtu(path: str | os.PathLike) -> Mesh:
    """Read a ``.vtu`` file (see the module docstring).

    Returns
    -------
    Mesh
        Points as nodes (z dropped; it must be one value), triangles as elements (groups by ``element_group`` if
        present, else by order), line cells as boundary groups.

    Raises
    ------
    FormatError
        For malformed XML or data, cells that are not triangles or lines, a 3D point set.
    """
    path = os.fspath(path)
    try:
        with open(path, "rb") as file:
            return _read(path, file)
    except OSError as exc:
        raise FormatError(path, None, f"cannot read the file: {exc.strerror or exc}") from None


_HEAD_CHUNK = 1 << 16
_READ_WHOLE_BELOW = 1 << 22
_HEAD_MAX = 1 << 22  # a longer head (inline arrays): read the file whole


def _head(file) -> tuple[bytes, int | None]:
    """The file's bytes up to the first byte of its appended data and the offset of ``</AppendedData>``; or
    the whole file and None (a small file, no appended data, or an end that is not ``</AppendedData>``
    followed by ``</VTKFile>``)."""
    size = os.fstat(file.fileno()).st_size
    if size < _READ_WHOLE_BELOW:
        return file.read(), None
    head = b""
    while len(head) < _HEAD_MAX:
        chunk = file.read(_HEAD_CHUNK)
        if not chunk:
            break
        head += chunk
        at = head.find(b"<AppendedData")
        tag_end = head.find(b">", at) if at >= 0 else -1
        under = head.find(b"_", tag_end) if tag_end >= 0 else -1
        if under >= 0:
            tail_at = max(under + 1, size - 4096)
            file.seek(tail_at)
            tail = file.read()
            end = tail.rfind(b"</AppendedData>")
            if end < 0 or tail[end:].split() != [b"</AppendedData>", b"</VTKFile>"]:
                break
            return head[: under + 1], tail_at + end
    file.seek(0)
    return file.read(), None


def _read(path: str, file) -> Mesh:
    data, stop = _head(file)
    r = _Reader(path, data, file if stop is not None else None, stop)
    grid = r.root.find("UnstructuredGrid")
    if grid is None:
        r.fail("no <UnstructuredGrid> element; expected one")
    names: dict[int, str] = {}
    periodic = []
    fd = grid.find("FieldData")
    if fd is not None:
        for el in fd.findall("DataArray"):
            name = el.get("Name", "")
            a = r.array(el)
            if name.startswith(PERIODIC_PREFIX) and name.count(":") >= 2:
                periodic.append((name.split(":", 2)[2], a.astype(np.int64).reshape(-1, 2)))
            elif a.size == 2 and int(a[1]) == 1:
                names[int(a[0])] = name
    pieces = grid.findall("Piece")
    if not pieces:
        r.fail("no <Piece> in <UnstructuredGrid>; expected one or more")
    pts, conn, offs, types, cdata = [], [], [], [], []
    base = 0
    for piece in pieces:
        p_el = piece.find("Points/DataArray")
        if p_el is None:
            r.fail("a <Piece> has no <Points>; expected its point coordinates")
        n_p = r.count(piece, "NumberOfPoints", "0")
        n_c = r.count(piece, "NumberOfCells", "0")
        comp = r.count(p_el, "NumberOfComponents", "3")
        xyz = r.array(p_el)
        if xyz.size != n_p * comp:
            r.fail(f"<Points> holds {xyz.size} values; expected NumberOfPoints x {comp} = {n_p * comp}")
        pts.append(xyz.reshape(n_p, comp))
        arrays = {el.get("Name"): el for el in piece.findall("Cells/DataArray")}
        for key in ("connectivity", "offsets", "types"):
            if key not in arrays:
                r.fail(f"<Cells> has no {key} array; expected connectivity, offsets and types")
        c, o, t = (r.array(arrays[k]) for k in ("connectivity", "offsets", "types"))
        if o.size != n_c or t.size != n_c:
            r.fail(f"<Cells> has {o.size} offsets and {t.size} types; expected NumberOfCells = {n_c} of each")
        c = c.astype(np.int64, copy=False)
        conn.append(c + base if base else c)
        offs.append(o.astype(np.int64, copy=False))
        types.append(t.astype(np.int64, copy=False))
        cd = {el.get("Name"): el for el in piece.findall("CellData/DataArray")}
        cdata.append({k: r.array(cd[k]) for k in ("element_group", "boundary_group", "gmsh:physical") if k in cd})
        base += n_p
    return _to_mesh(r, pts, conn, offs, types, cdata, names, periodic)


def _to_mesh(r: _Reader, pts, conn, offs, types, cdata, names, periodic) -> Mesh:
    path = r.path
    xyz = np.concatenate(pts) if len(pts) > 1 else pts[0]
    n = xyz.shape[0]
    nodes = np.ascontiguousarray(xyz[:, :2], dtype=np.float64)
    bad = unbounded_node(nodes)
    if bad is not None:
        r.fail("a point coordinate is not finite; expected finite numbers" if bad[1] else
               f"point {bad[0]} has the coordinates {nodes[bad[0]].tolist()}; {BOUND_EXPECTED}")
    # cells of every piece, each piece's offsets made global
    starts_all, sizes_all, conn_all, type_all, start = [], [], [], [], 0
    for c, o, t in zip(conn, offs, types):
        size = np.diff(o, prepend=0)
        if (size < 0).any() or (o.size and o[-1] > c.size):
            r.fail("the cell offsets decrease or pass the end of the connectivity; expected increasing end offsets")
        starts_all.append(o - size + start)
        sizes_all.append(size)
        type_all.append(t)
        start += c.size
        conn_all.append(c)

    def joined(parts):
        return parts[0] if len(parts) == 1 else np.concatenate(parts)

    cstart, size, ctype, flat = joined(starts_all), joined(sizes_all), joined(type_all), joined(conn_all)
    if flat.size and int(flat.view(np.uint64).max()) >= n:  # one pass: a negative index is a huge unsigned one
        r.fail(f"a cell refers to point {int(flat.min() if flat.min() < 0 else flat.max())}, outside 0..{n - 1}")
    egroup = _cell_array(cdata, "element_group", ctype.size)
    bgroup = _cell_array(cdata, "boundary_group", ctype.size)
    phys = _cell_array(cdata, "gmsh:physical", ctype.size)

    if ctype.size and (ctype.min() < 0 or ctype.max() > 255):
        r.fail(f"found cell type {int(ctype.max() if ctype.max() > 255 else ctype.min())}; expected VTK cell types")
    kind = _CELL_KIND[ctype]  # 0: other, 1: vertex, 2: line, 3: triangle, 4: quad
    other = kind == 0
    if other.any():
        t = int(ctype[np.flatnonzero(other)[0]])
        name = _OTHER_CELLS.get(t, f"cell type {t}")
        dim = "a 3D cell" if t in (10, 11, 12, 13, 14, 24, 25, 71, 72, 73, 74) else "not a triangle or 4-point quad"
        r.fail(f"found {int((ctype == t).sum())} {name} cell(s) (VTK type {t}, {dim}); expected triangles and quads "
               "(VTK type 9), with lines as boundaries")

    if xyz.shape[1] == 3 and n and not planar(xyz):
        r.fail(f"point z coordinates range over [{xyz[:, 2].min():.6g}, {xyz[:, 2].max():.6g}]; expected a planar "
               "mesh (all points at one z)")

    # triangles: element groups by element_group if given, else runs of one order; quads paired triangles
    tri = np.flatnonzero(kind == 3)
    quad = np.flatnonzero(kind == 4)
    if tri.size == 0 and quad.size == 0:
        r.fail("the file has no triangles; expected a 2D triangular mesh")
    notes: list[str] = []
    fixed, orders = _triangle_groups(r, nodes, tri, size, ctype, cstart, flat, egroup, notes) if tri.size else ([], [])
    quad_pairs = None
    if quad.size:
        bad = np.flatnonzero(size[quad] != 4)
        if bad.size:
            r.fail(f"cell {int(quad[bad[0]])} (a quad, VTK type 9) has {int(size[quad[bad[0]]])} points; expected 4")
        first, second = paired_triangles(path, nodes, flat[cstart[quad][:, None] + np.arange(4)], notes)
        if all(o == 1 for o in orders):  # straight: one group, the cells in file order
            tris = np.concatenate(fixed) if fixed else np.zeros((0, 3), dtype=np.int64)
            e, quad_pairs = interleaved(kind[kind >= 3] == 4, tris, first, second)
            fixed, orders = [e], [1]
        else:  # curved triangles: the quads' triangles a group of their own, after them
            at = sum(len(f) for f in fixed) + 2 * np.arange(quad.size)
            quad_pairs = np.stack([at, at + 1], axis=1)
            fixed.append(np.stack([first, second], axis=1).reshape(-1, 3))
            orders.append(1)
    corner_parts = [f if o == 1 else f[:, list(corner_columns(o))] for f, o in zip(fixed, orders)]
    corners = corner_parts[0] if len(corner_parts) == 1 else np.concatenate(corner_parts)

    # lines -> boundary groups
    lin = np.flatnonzero(kind == 2)
    short = lin[size[lin] < 2]
    if short.size:
        r.fail(f"line cell {int(short[0])} has {int(size[short[0]])} point(s); expected at least 2")
    ends = np.stack([flat[cstart[lin]], flat[cstart[lin] + 1]], axis=1) if lin.size else np.zeros((0, 2), np.int64)
    named: list[tuple[str, np.ndarray]] = []
    if bgroup is not None:
        tags = bgroup[lin]
        for t in sorted(set(names) | set(np.unique(tags).tolist()) - {0}):
            named.append((names.get(t, f"Group{t}"), ends[tags == t]))
        if (tags == 0).any():
            named.append(("Boundary", ends[tags == 0]))
    elif phys is not None and lin.size:
        tags = phys[lin]
        for t in np.unique(tags).tolist():
            named.append((names.get(t, f"Group{t}"), ends[tags == t]))
    elif lin.size:
        notes.append(f"{path}: the line cells carry no group (no boundary_group or gmsh:physical cell data); "
                     "all are in one group, Boundary")
        named.append(("Boundary", ends))
    boundaries = checked_groups(path, named, corners, n, notes, "line cell")
    n_unused = unused_nodes(n, fixed)
    if n_unused:
        notes.append(f"{path}: {n_unused} point(s) are used by no triangle (kept)")
    for kind, pairs in periodic:
        if pairs.size and (pairs.min() < 0 or pairs.max() >= n):
            r.fail(f"periodic pairs {quote(kind)} refer to a point outside 0..{n - 1}")
    for a in (nodes, *fixed):
        a.flags.writeable = False
    mesh = Mesh(nodes, fixed[0] if len(fixed) == 1 else fixed, boundaries, periodic, quad_pairs)
    for note in notes:
        warnings.warn(note, stacklevel=3)
    return mesh


def _triangle_groups(r: _Reader, nodes, tri, size, ctype, cstart, flat, egroup, notes: list[str]):
    """The triangle cells ``tri`` (0-based cell numbers) as element groups, counter-clockwise, and their orders."""
    path = r.path
    # the triangles first, as we write them: slices instead of gathers
    of_tri = slice(0, tri.size) if tri[-1] == tri.size - 1 else tri
    k = size[of_tri]
    if (k == 3).all():  # straight triangles: no square roots
        q = np.broadcast_to(np.int64(1), tri.size)  # read-only ones without allocating them
        bad = ctype[of_tri] == VTK_QUADRATIC_TRIANGLE
    else:
        q = np.rint((np.sqrt(8 * k + 1) - 3) / 2).astype(np.int64)
        bad = (q < 1) | ((q + 1) * (q + 2) // 2 != k) | ((ctype[of_tri] == VTK_TRIANGLE) & (k != 3)) | (
            (ctype[of_tri] == VTK_QUADRATIC_TRIANGLE) & (k != 6))
    if bad.any():
        i = int(tri[np.flatnonzero(bad)[0]])
        r.fail(f"cell {i} (a triangle, VTK type {int(ctype[i])}) has {int(size[i])} points; expected (q+1)(q+2)/2")
    g = egroup[of_tri] if egroup is not None else None
    if tri[-1] == tri.size - 1 and (q == q[0]).all() and (g is None or (g == g[0]).all()):
        bounds = np.array([0, tri.size])  # one order, the triangles first: one group (without a key to sort)
    else:
        key = (g if g is not None else np.zeros(tri.size, np.int64)) * 64 + q
        runs = np.flatnonzero(np.diff(key)) + 1
        bounds = np.concatenate([[0], runs, [tri.size]])
    elements, orders = [], []
    for a, b in zip(bounds[:-1], bounds[1:]):
        order = int(q[a])
        kk = (order + 1) * (order + 2) // 2
        first, last = int(cstart[tri[a]]), int(cstart[tri[b - 1]])
        if tri[b - 1] - tri[a] == b - a - 1 and last - first == kk * (b - a - 1):
            # consecutive cells of kk points each, starts increasing: no gap, a view of the connectivity
            e = flat[first : first + kk * (b - a)].reshape(b - a, kk)
        else:
            e = flat[cstart[tri[a:b]][:, None] + np.arange(kk)]
        elements.append(e if order == 1 else e[:, gri_from_recursive(order)])
        orders.append(order)
    fixed = []
    for e, order in zip(elements, orders):
        c = e if order == 1 else e[:, list(corner_columns(order))]
        fixed.append(counter_clockwise(path, nodes, e, np.ascontiguousarray(c), reflect_permutation(order), notes))
    return fixed, orders


def _cell_array(cdata: list[dict], name: str, total: int) -> np.ndarray | None:
    if not all(name in d for d in cdata):
        return None
    a = np.concatenate([d[name] for d in cdata]).astype(np.int64)
    return a if a.size == total else None
