"""Reading and writing ``.gri`` mesh files (see the format notes in the README).

Reading is fast on large files: line boundaries are found with numpy, each numeric block is parsed in one
call, and only a block that fails is re-read line by line to say exactly which line is wrong and why.
"""

from __future__ import annotations

import logging
import os
import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import GriError
from ..mesh import Mesh, corner_columns
from .textio import atomic_write, float_table, int_table
from ..topology import _blocks, edge_topology, match_faces

__all__ = ["read_gri", "write_gri", "gri_bytes", "reflect_permutation"]

log = logging.getLogger(__name__)

BASES = ("TriLagrange",)
_BLANK_LINE = re.compile(rb"\n[ \t\r\f\v]*\n")


def reflect_permutation(q: int) -> np.ndarray:
    """Node permutation that swaps the reference coordinates (xi, eta) of a TriLagrange element of order q.

    Applied to a clockwise element it gives the same element counter-clockwise (corners 2 and 3 swap).
    """
    index = {}
    k = 0
    for j in range(q + 1):
        for i in range(q + 1 - j):
            index[(i, j)] = k
            k += 1
    return np.array([index[(j, i)] for j in range(q + 1) for i in range(q + 1 - j)], dtype=np.int64)


class _Lines:
    """The non-blank lines of a file as byte offsets, with their 1-based line numbers."""

    _CHUNK = 1 << 24  # bytes scanned for newlines at a time (no file-sized temporary)

    def __init__(self, data: bytes):
        self.data = data
        buf = np.frombuffer(data, dtype=np.uint8)
        nl = np.concatenate([np.flatnonzero(buf[i : i + self._CHUNK] == 10) + i
                             for i in range(0, max(buf.size, 1), self._CHUNK)])
        self.last_line = int(nl.size + 1)
        n = nl.size if data.endswith(b"\n") else nl.size + 1  # a final newline ends the last line
        starts = np.empty(n, dtype=np.int64)
        ends = np.empty(n, dtype=np.int64)
        if n:
            starts[0] = 0
            starts[1:] = nl[: n - 1] + 1
            ends[: nl.size] = nl[:n]
            ends[nl.size :] = len(data)
        numbers = None  # line k is line k + 1 while no blank line is dropped
        first = data[: ends[0]] if n else b""
        last = data[starts[-1] : ends[-1]] if n else b""
        if not first.strip() or not last.strip() or _BLANK_LINE.search(data) is not None:
            space = np.isin(buf, np.frombuffer(b" \t\r\n\f\v", dtype=np.uint8))
            line_of_byte = np.searchsorted(nl, np.arange(buf.size), side="left")
            keep = np.zeros(n + 1, dtype=bool)
            keep[line_of_byte[~space]] = True
            keep = keep[:n]
            numbers = np.flatnonzero(keep) + 1
            starts, ends = starts[keep], ends[keep]
        self.starts, self.ends, self.numbers = starts, ends, numbers
        self.n = starts.size

    def tokens(self, k: int) -> list[bytes]:
        return self.data[self.starts[k] : self.ends[k]].split()

    def text(self, k: int) -> str:
        return self.data[self.starts[k] : self.ends[k]].decode(errors="replace").strip()

    def span(self, k: int, n: int) -> bytes:
        return self.data[self.starts[k] : self.ends[k + n - 1]]

    def number(self, k: int) -> int:
        if k >= self.n:
            return self.last_line
        return k + 1 if self.numbers is None else int(self.numbers[k])


@dataclass
class _Reader:
    path: str
    lines: _Lines
    pos: int = 0

    def fail(self, k: int | None, message: str):
        line = self.lines.number(k) if k is not None else None
        raise GriError(self.path, line, message)

    def header(self, what: str, expected: str, minimum: int) -> tuple[int, list[bytes]]:
        k = self.pos
        if k >= self.lines.n:
            self.fail(k, f"file ends where the {what} was expected ({expected})")
        toks = self.lines.tokens(k)
        if len(toks) < minimum:
            self.fail(k, f"found {self.lines.text(k)!r}, expected the {what} ({expected})")
        self.pos += 1
        return k, toks

    def integer(self, k: int, tok: bytes, what: str, expected: str, low: int = 0) -> int:
        try:
            value = int(tok)
        except ValueError:
            self.fail(k, f"found {tok.decode(errors='replace')!r} where {what} belongs; expected {expected}")
        if value < low:
            self.fail(k, f"found {what} = {value}; expected {expected}")
        return value

    def block(self, n: int, width: int, dtype, what: str, at_least: bool = False) -> np.ndarray:
        """Parse the next n lines of ``width`` numbers each (extra tokens allowed when ``at_least``)."""
        k0 = self.pos
        if n == 0:
            return np.zeros((0, width), dtype=dtype)
        if k0 + n > self.lines.n:
            self.fail(self.lines.n, f"file ends after {self.lines.n - k0} of the {n} {what} lines")
        text = self.lines.span(k0, n)
        values = None
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            try:
                values = np.fromstring(text, dtype=dtype, sep=" ")
            except (ValueError, DeprecationWarning):
                values = None
        if values is None or values.size != n * width:
            values = self._slow_block(k0, n, width, dtype, what, at_least)
        self.pos += n
        return values.reshape(n, width)

    def _slow_block(self, k0, n, width, dtype, what, at_least) -> np.ndarray:
        kind = "an integer" if dtype is np.int64 else "a number"
        rows = []
        for k in range(k0, k0 + n):
            toks = self.lines.tokens(k)
            if len(toks) < width or (len(toks) > width and not at_least):
                self.fail(k, f"found {len(toks)} values ({self.lines.text(k)!r}) on a {what} line; "
                             f"expected {width} (this is line {k - k0 + 1} of the {n} {what} lines "
                             "the header announces)")
            row = []
            for t in toks[:width]:
                try:
                    row.append(int(t) if dtype is np.int64 else float(t))
                except ValueError:
                    self.fail(k, f"found {t.decode(errors='replace')!r} on a {what} line; expected {kind}")
            rows.append(row)
        return np.array(rows, dtype=dtype)

    def line_of_row(self, k0: int, row: int) -> int:
        return self.lines.number(k0 + row)


def _first(mask: np.ndarray) -> int:
    return int(np.flatnonzero(mask)[0])


def read_gri(path: str | os.PathLike) -> Mesh:
    """Read a ``.gri`` mesh file.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    Mesh
        0-based indices, counter-clockwise elements (clockwise ones are reoriented with one warning).

    Raises
    ------
    GriError
        Naming the file, the line, what was found and what was expected, for any malformed input.
    """
    path = os.fspath(path)
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise GriError(path, None, f"cannot read the file: {exc.strerror or exc}") from None
    lines = _Lines(data)
    if lines.n == 0:
        raise GriError(path, 1, "the file is empty; expected the header 'nNode nElemTot Dim'")
    r = _Reader(path, lines)

    # Header
    k, toks = r.header("header", "'nNode nElemTot Dim'", 2)
    n_node = r.integer(k, toks[0], "nNode", "a positive integer", 1)
    n_elem_tot = r.integer(k, toks[1], "nElemTot", "a positive integer", 1)
    if len(toks) >= 3:
        dim = r.integer(k, toks[2], "Dim", "2")
        if dim != 2:
            r.fail(k, f"found Dim = {dim}; expected 2 (this reader handles 2D meshes)")
    if len(toks) > 3:
        r.fail(k, f"found {lines.text(k)!r}; expected the header 'nNode nElemTot Dim'")

    # Nodes
    node_line0 = r.pos
    nodes = r.block(n_node, 2, np.float64, "node coordinate", at_least=True)
    bad = ~np.isfinite(nodes).all(axis=1)
    if bad.any():
        i = _first(bad)
        r.fail(node_line0 + i, f"node {i + 1} has coordinates {nodes[i].tolist()}; expected finite numbers")

    # Boundary groups
    k, toks = r.header("number of boundary groups", "'nBGroup'", 1)
    n_bgroup = r.integer(k, toks[0], "nBGroup", "a non-negative integer")
    if len(toks) > 1:
        r.fail(k, f"found {lines.text(k)!r}; expected the number of boundary groups 'nBGroup' "
                  f"(does nNode = {n_node} match the node lines?)")
    groups: list[tuple[str, np.ndarray, int, int]] = []  # name, faces, first line index, nf
    for g in range(n_bgroup):
        k, toks = r.header(f"header of boundary group {g + 1}", "'nBFace nf Title'", 1)
        n_face = r.integer(k, toks[0], "nBFace", "a non-negative integer")
        if len(toks) == 2 and not toks[1].lstrip(b"+-").isdigit():
            toks = [toks[0], b"2", toks[1]]  # 'nBFace Title': nf left out, the title given
        nf = r.integer(k, toks[1], "nf", "the number of nodes per face (2)", 1) if len(toks) >= 2 else 2
        title = toks[2].decode(errors="replace") if len(toks) >= 3 else f"BoundaryGroup{g + 1}"
        if len(toks) > 3:
            r.fail(k, f"found {lines.text(k)!r}; expected 'nBFace nf Title' with a one-word title")
        k0 = r.pos
        width = nf
        if nf == 1 and k0 < lines.n and len(lines.tokens(k0)) == 2:
            width = 2  # real files write nf = 1 on two-node faces; the intent is unambiguous
        faces = r.block(n_face, width, np.int64, f"boundary face of group {title!r}")
        if width < 2:
            r.fail(k, f"found nf = {nf}; expected 2 nodes per boundary face")
        groups.append((title, faces, k0, width))

    # Element groups, until nElemTot elements are read
    elem_groups: list[tuple[np.ndarray, int, int]] = []  # elements, order, first line index
    n_read = 0
    while n_read < n_elem_tot:
        k, toks = r.header(
            f"header of an element group ({n_read} of nElemTot = {n_elem_tot} elements read)",
            "'nElem Order Basis'", 1)
        n_elem = r.integer(k, toks[0], "nElem", "a positive integer", 1)
        if len(toks) == 2 and toks[1].decode(errors="replace") in BASES + ("QuadLagrange",):
            toks = [toks[0], b"1", toks[1]]  # 'nElem Basis': the order left out
        order = r.integer(k, toks[1], "Order", "a positive integer", 1) if len(toks) >= 2 else 1
        basis = toks[2].decode(errors="replace") if len(toks) >= 3 else "TriLagrange"
        if basis not in BASES:
            hint = " (quadrilateral meshes are not supported)" if basis == "QuadLagrange" else ""
            r.fail(k, f"found basis {basis!r}{hint}; expected one of {', '.join(BASES)}")
        if n_read + n_elem > n_elem_tot:
            r.fail(k, f"element group of {n_elem} elements would exceed nElemTot = {n_elem_tot} "
                      f"({n_read} already read)")
        nper = (order + 1) * (order + 2) // 2
        k0 = r.pos
        elems = r.block(n_elem, nper, np.int64, f"order-{order} element ({nper} nodes)")
        elem_groups.append((elems, order, k0))
        n_read += n_elem

    # Optional periodic tail
    periodic: list[tuple[str, np.ndarray, int]] = []
    if r.pos < lines.n:
        k, toks = r.header("periodic section", "'N PeriodicGroup'", 1)
        if len(toks) < 2 or toks[1].lower() != b"periodicgroup":
            r.fail(k, f"found {lines.text(k)!r} after the last of nElemTot = {n_elem_tot} elements; expected "
                      f"the end of the file or 'N PeriodicGroup' (does nElemTot match the element lines?)")
        n_pgroup = r.integer(k, toks[0], "the number of periodic groups", "a non-negative integer")
        for _ in range(n_pgroup):
            k, toks = r.header("header of a periodic group", "'nPair Type'", 1)
            n_pair = r.integer(k, toks[0], "nPair", "a non-negative integer")
            kind = toks[1].decode(errors="replace") if len(toks) >= 2 else "Translational"
            k0 = r.pos
            pairs = r.block(n_pair, 2, np.int64, "periodic node pair")
            periodic.append((kind, pairs, k0))
        if r.pos < lines.n:
            r.fail(r.pos, f"found {lines.text(r.pos)!r} after the periodic section; expected the end of the file")

    return _build_mesh(r, nodes, groups, elem_groups, periodic)


def _check_range(r: _Reader, arr: np.ndarray, k0: int, n_node: int, what: str) -> None:
    if arr.size == 0 or (arr.min() >= 1 and arr.max() <= n_node):
        return
    bad = (arr < 1) | (arr > n_node)
    row = _first(bad.any(axis=1))
    value = int(arr[row][bad[row]][0])
    r.fail(k0 + row, f"{what} refers to node {value}; expected 1..nNode = {n_node}")


def _orientation(x: np.ndarray, y: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Which corner triangles ``c`` are clockwise, and which degenerate (area tiny against the size), block by
    block (no mesh-sized float temporaries)."""
    cw = np.empty(c.shape[0], dtype=bool)
    degenerate = np.empty(c.shape[0], dtype=bool)
    for i, j in _blocks(c.shape[0]):
        ct = c[i:j].T
        xc = np.take(x, ct)
        yc = np.take(y, ct)
        dx1, dy1 = xc[1] - xc[0], yc[1] - yc[0]
        dx2, dy2 = xc[2] - xc[0], yc[2] - yc[0]
        area2 = dx1 * dy2 - dy1 * dx2
        size2 = np.maximum(dx1 * dx1 + dy1 * dy1, dx2 * dx2 + dy2 * dy2)
        np.less_equal(np.abs(area2), 1e-13 * size2, out=degenerate[i:j])
        np.less(area2, 0, out=cw[i:j])
    return cw, degenerate


def _build_mesh(r: _Reader, nodes, groups, elem_groups, periodic) -> Mesh:
    n_node = nodes.shape[0]
    for elems, order, k0 in elem_groups:
        _check_range(r, elems, k0, n_node, "element")
    for title, faces, k0, _ in groups:
        _check_range(r, faces, k0, n_node, f"boundary face of group {title!r}")
    for kind, pairs, k0 in periodic:
        _check_range(r, pairs, k0, n_node, "periodic pair")

    # 0-based from here on (the parsed arrays are ours to change)
    for e, _, _ in elem_groups:
        e -= 1
    n_flipped = 0
    fixed = []
    x = np.ascontiguousarray(nodes[:, 0])
    y = np.ascontiguousarray(nodes[:, 1])
    for e, q, k0 in elem_groups:
        if q == 1:
            rep = (e[:, 0] == e[:, 1]) | (e[:, 1] == e[:, 2]) | (e[:, 0] == e[:, 2])
        else:
            s_ = np.sort(e, axis=1)
            rep = (s_[:, 1:] == s_[:, :-1]).any(axis=1)
        if rep.any():
            i = _first(rep)
            vals, counts = np.unique(e[i], return_counts=True)
            r.fail(k0 + i, f"element lists node {int(vals[counts > 1][0]) + 1} twice; expected distinct nodes")
        c = e if q == 1 else np.ascontiguousarray(e[:, list(corner_columns(q))])
        # Orientation: reorient clockwise elements, reject degenerate ones.
        cw, degenerate = _orientation(x, y, c)
        if degenerate.any():
            i = _first(degenerate)
            r.fail(k0 + i, f"element has zero area (corners {(c[i] + 1).tolist()}); expected a proper triangle")
        if cw.any():
            n_flipped += int(cw.sum())
            e[cw] = e[cw][:, reflect_permutation(q)]
            if q > 1:
                c[cw] = c[cw][:, [0, 2, 1]]
        fixed.append((e, q, k0, c))
    if n_flipped:
        warnings.warn(f"{r.path}: {n_flipped} clockwise element(s) reoriented counter-clockwise", stacklevel=3)

    corners = fixed[0][3] if len(fixed) == 1 else np.concatenate([c for *_, c in fixed])
    group_start = np.cumsum([0] + [len(e) for e, *_ in fixed])

    def line_of_elem(elem: int) -> int:
        g = int(np.searchsorted(group_start, elem, side="right") - 1)
        return fixed[g][2] + elem - int(group_start[g])

    topo = edge_topology(corners, n_node)

    over = topo.edge_count > 2
    if over.any():
        edge = _first(over)
        h = topo.he_edge
        elems = np.flatnonzero(h == edge) // 3
        a, b = divmod(int(topo.keys[edge]), n_node)
        r.fail(line_of_elem(int(elems[-1])), f"edge ({a + 1}, {b + 1}) is shared by {elems.size} elements "
                                        f"({', '.join(str(x + 1) for x in elems)}); expected at most 2")

    boundaries: dict[str, np.ndarray] = {}
    seen_edge = np.full(topo.n_edges, -1, dtype=np.int64)  # line index of the face that claimed the edge
    one_sided = topo.second < 0
    for title, faces, k0, width in groups:
        faces = faces - 1
        if width > 2:
            faces = _corner_pair(faces, topo, n_node)
        ids = match_faces(topo, faces, n_node)
        if (ids < 0).any():
            i = _first(ids < 0)
            r.fail(k0 + i, f"boundary face ({faces[i, 0] + 1}, {faces[i, 1] + 1}) of group {title!r} is not an "
                           "edge of any element; expected an element edge")
        inner = ~one_sided[ids]
        if inner.any():
            i = _first(inner)
            r.fail(k0 + i, f"boundary face ({faces[i, 0] + 1}, {faces[i, 1] + 1}) of group {title!r} is an "
                           "interior edge (it has elements on both sides); expected a mesh boundary edge")
        dup = seen_edge[ids] >= 0
        dup[_duplicates(ids)] = True
        if dup.any():
            i = _first(dup)
            r.fail(k0 + i, f"boundary face ({faces[i, 0] + 1}, {faces[i, 1] + 1}) is listed twice; "
                           "expected each boundary face once")
        seen_edge[ids] = k0 + np.arange(ids.size)
        name = title
        if name in boundaries:
            n = 2
            while f"{title}_{n}" in boundaries:
                n += 1
            name = f"{title}_{n}"
            warnings.warn(f"{r.path}: boundary group title {title!r} repeats; kept as {name!r}", stacklevel=3)
        boundaries[name] = faces

    periodic_nodes = np.zeros(n_node, dtype=bool)
    for _, pairs, _ in periodic:
        periodic_nodes[(pairs - 1).ravel()] = True
    missing = one_sided & (seen_edge < 0)
    if missing.any():
        a, b = np.divmod(topo.keys[missing], n_node)
        missing_idx = np.flatnonzero(missing)[~(periodic_nodes[a] & periodic_nodes[b])]
        if missing_idx.size:
            edge = int(missing_idx[0])
            a, b = divmod(int(topo.keys[edge]), n_node)
            elem = int(topo.first[edge] // 3)
            r.fail(line_of_elem(elem), f"edge ({a + 1}, {b + 1}) of element {elem + 1} is on the mesh boundary "
                                       f"but in no boundary group; expected every boundary edge in a group "
                                       f"({missing_idx.size} such edge(s))")

    used = np.zeros(n_node, dtype=bool)
    for e, *_ in fixed:
        used[e.ravel()] = True
    n_unused = int((~used).sum())
    if n_unused:
        warnings.warn(f"{r.path}: {n_unused} node(s) are used by no element (kept)", stacklevel=3)

    elements = [e for e, *_ in fixed]
    for a in [nodes, *elements]:
        a.flags.writeable = False  # handed over to the Mesh without another copy
    mesh = Mesh(nodes, elements[0] if len(elements) == 1 else elements, boundaries,
                [(kind, pairs - 1) for kind, pairs, _ in periodic])
    mesh._cache["edges"] = topo  # the same corners, so the edges found here serve connectivity() too
    return mesh


def _duplicates(ids: np.ndarray) -> np.ndarray:
    """Positions of entries of ``ids`` that repeat an earlier entry."""
    order = np.argsort(ids, kind="stable")
    s = ids[order]
    rep = np.zeros(ids.size, dtype=bool)
    rep[order[1:][s[1:] == s[:-1]]] = True
    return np.flatnonzero(rep)


def _corner_pair(faces: np.ndarray, topo, n_node: int) -> np.ndarray:
    """Corner node pair of faces that list more than two nodes: (first, last), or (first, second) where
    only that pair is a mesh edge (three-node faces written for order-1 elements)."""
    pair = faces[:, [0, -1]]
    alt = faces[:, [0, 1]]
    use_alt = (match_faces(topo, pair, n_node) < 0) & (match_faces(topo, alt, n_node) >= 0)
    return np.where(use_alt[:, None], alt, pair)


# ---------------------------------------------------------------------------------------------- writing
def _oriented_faces(mesh: Mesh) -> dict[str, np.ndarray]:
    """Boundary faces turned so that the domain is on their left (the element's counter-clockwise order)."""
    from ..topology import mesh_edges

    topo = mesh_edges(mesh)
    cflat = mesh.corners.ravel()
    out = {}
    for name, faces in mesh.boundaries.items():
        ids = match_faces(topo, faces, mesh.n_nodes)
        h = topo.first[np.maximum(ids, 0)]
        start = cflat[h]
        ok = (ids < 0) | (start == faces[:, 0])
        out[name] = np.where(ok[:, None], faces, faces[:, ::-1])
    return out


def gri_bytes(mesh: Mesh) -> bytes:
    """The ``.gri`` text of a mesh (1-based; floats with 17 significant digits, which read back exactly)."""
    parts = [f"{mesh.n_nodes} {mesh.n_elements} 2\n".encode(), float_table(mesh.nodes)]
    faces = _oriented_faces(mesh)
    parts.append(f"{len(faces)}\n".encode())
    for name, f in faces.items():
        title = re.sub(r"\s+", "_", name)
        parts.append(f"{len(f)} 2 {title}\n".encode())
        parts.append(int_table(f + 1))
    for e, q in zip(mesh.element_groups, mesh.orders):
        parts.append(f"{len(e)} {q} TriLagrange\n".encode())
        parts.append(int_table(e + 1))
    if mesh.periodic:
        parts.append(f"{len(mesh.periodic)} PeriodicGroup\n".encode())
        for kind, pairs in mesh.periodic:
            parts.append(f"{len(pairs)} {kind}\n".encode())
            parts.append(int_table(pairs + 1))
    return b"".join(parts)


def write_gri(mesh: Mesh, path: str | os.PathLike) -> Path:
    """Write a mesh as a ``.gri`` file, atomically (a temporary file renamed into place).

    Boundary faces are written with the domain on their left. Returns the path written.
    """
    return atomic_write(path, gri_bytes(mesh))
