"""Gmsh ``.msh`` files, 4.1 (ASCII and binary) and 2.2 (ASCII), read and written by our own numpy code.

``read_msh`` walks the sections and builds the Mesh; the writers are in :mod:`._msh_write` (what each Gmsh
entity holds, and the checks made: docs/design/formats.md, "Binary .msh").
"""

from __future__ import annotations

import os
import re
import struct
import warnings

import numpy as np

from ..errors import quote
from ..mesh import Mesh
from ._gmsh import LINE_TYPES, QUADRANGLE_TYPE, TRIANGLE_TYPES, Raw, Source
from ._msh_ascii import (
    elements22,
    elements41_ascii,
    entities_ascii,
    nodes22,
    nodes41_ascii,
    periodic22,
    periodic41_ascii,
    physical_names,
)
from ._msh_binary import BINARY_PARSERS, elements_binary, entities_binary, nodes_binary, periodic_binary
from ._msh_write import msh_bytes, write_msh
from .cells import paired_triangles
from .common import (
    BOUND_EXPECTED,
    FormatError,
    checked_groups,
    corner_view,
    counter_clockwise,
    planar,
    read_bytes,
    sniff,
    unbounded_node,
    unused_nodes,
)
from .nodeorder import gri_from_recursive, reflect_permutation

__all__ = ["read_msh", "write_msh", "msh_bytes", "TRIANGLE_TYPES", "LINE_TYPES"]

_SECTION = re.compile(rb"^\$(\w+)[ \t\r]*$", re.MULTILINE)


def _sections(src: Source, binary: bool) -> list[tuple[str, int, int]]:
    """(name, start of the body, end of the body) of each ``$Name ... $EndName`` section, in file order.

    In a binary file the sections with binary bodies are walked by their own sizes (a body may hold any
    byte), so only their start is found here; ``end`` is then -1 and the parser returns where it stopped.
    """
    out = []
    data = src.data
    pos = 0
    while True:
        m = _SECTION.search(data, pos)
        if m is None:
            break
        name = m.group(1).decode("ascii", "replace")
        if name.startswith("End"):
            src.fail(m.start(), f"found ${name} without its ${name[3:]}; expected $Name ... $EndName sections")
        body = m.end() + 1 if data[m.end() : m.end() + 1] == b"\n" else m.end()
        if binary and name in ("Nodes", "Elements", "Periodic", "Entities"):
            out.append((name, body, -1))
            end = BINARY_PARSERS[name](src, body, None)[1]
            close = re.compile(rb"\s*\$End" + name.encode() + rb"\b").match(data, end)
            if close is None:
                src.fail_binary(f"the binary ${name} section does not end with $End{name} where its sizes say; "
                                "expected a complete Gmsh 4.1 binary file")
            pos = close.end()
            continue
        close = data.find(b"\n$End" + name.encode(), body - 1)
        if close < 0:
            src.fail(m.start(), f"section ${name} has no $End{name}; expected a complete section")
        out.append((name, body, close + 1))
        pos = close + 5 + len(name)
    return out


def read_msh(path: str | os.PathLike) -> Mesh:
    """Read a Gmsh ``.msh`` file (4.1 ASCII or binary, 2.2 ASCII; Gmsh's own files included).

    Returns
    -------
    Mesh
        Nodes in file order, an element group per surface entity (0-based, counter-clockwise; each 4-node
        quadrangle two triangles after the entity's triangles, paired in ``quads``), boundary groups from the
        physical curves, periodic groups from ``$Periodic``.

    Raises
    ------
    FormatError
        Naming the file (and the line of an ASCII file) for anything the format does not allow or this project
        cannot hold (curved quadrangles, 3D elements).
    """
    path = os.fspath(path)
    data = read_bytes(path)
    src = Source(path, data)
    version, binary = _mesh_format(src)
    raw = Raw()
    notes: list[str] = []
    for name, start, end in _sections(src, binary):
        if name == "PhysicalNames":
            physical_names(src, start, end, raw)
        elif version == "4.1":
            if name == "Entities":
                (entities_binary if binary else entities_ascii)(src, start, end, raw)
            elif name == "Nodes":
                (nodes_binary if binary else nodes41_ascii)(src, start, end, raw)
            elif name == "Elements":
                (elements_binary if binary else elements41_ascii)(src, start, end, raw)
            elif name == "Periodic":
                (periodic_binary if binary else periodic41_ascii)(src, start, end, raw)
        else:
            if name == "Nodes":
                nodes22(src, start, end, raw)
            elif name == "Elements":
                elements22(src, start, end, raw)
            elif name == "Periodic":
                periodic22(src, start, end, raw)
    mesh = _build(src, raw, version, notes)
    for note in notes:
        warnings.warn(note, stacklevel=2)
    return mesh


def _mesh_format(src: Source) -> tuple[str, bool]:
    data = src.data
    head = data[:64].lstrip(b"\xef\xbb\xbf")
    if not head.lstrip().startswith(b"$MeshFormat"):
        kind = sniff(head)
        found = f"the start of {kind}" if kind else f"{head[:30]!r}"
        src.fail(0, f"found {found}; expected a Gmsh .msh file, which starts with $MeshFormat")
    m = re.match(rb"\s*\$MeshFormat[ \t\r]*\n[ \t]*(\S+)[ \t]+(\S+)[ \t]+(\S+)[ \t\r]*\n", data)
    if m is None:
        src.fail(0, "the $MeshFormat section is not 'version file-type data-size'; expected e.g. '4.1 0 8'")
    version, ftype, dsize = (t.decode("ascii", "replace") for t in m.groups())
    if ftype not in ("0", "1") or dsize not in ("4", "8"):
        src.fail(m.start(1), f"found file-type {quote(ftype)} and data-size {quote(dsize)}; expected 0 or 1, and 8")
    binary = ftype == "1"
    if version.startswith("2") and version in ("2", "2.0", "2.1", "2.2"):
        if binary:
            src.fail(m.start(1), f"found a binary version-{version} file; expected ASCII for version 2 (binary "
                                 "files are read in version 4.1: gmsh -save -format msh41 -bin)")
        return "2.2", False
    if version not in ("4.1",):
        src.fail(m.start(1), f"found .msh version {version}; expected 4.1 or 2.2 (re-save it with Gmsh: "
                             "gmsh FILE -save -format msh41)")
    if binary:
        if dsize != "8":
            src.fail(m.start(1), f"found data-size {dsize}; expected 8 (Gmsh's size_t)")
        one = data[m.end() : m.end() + 4]
        if one != struct.pack("<i", 1):
            src.fail_binary("the binary $MeshFormat does not hold the integer 1 in little-endian order; expected a "
                            "file written on a little-endian machine (x86, ARM)")
    return "4.1", binary


# ---------------------------------------------------------------------------------------------- to Mesh
def _build(src: Source, raw: Raw, version: str, notes: list[str]) -> Mesh:
    path = src.path
    if not raw.nodes_tags:
        raise FormatError(path, None, "the file has no $Nodes section; expected nodes and elements")
    tags = np.concatenate(raw.nodes_tags) if len(raw.nodes_tags) > 1 else raw.nodes_tags[0]
    xyz = np.concatenate(raw.nodes_xyz) if len(raw.nodes_xyz) > 1 else raw.nodes_xyz[0]
    n = tags.size
    lookup = _tag_lookup(path, tags)
    z = xyz[:, 2]
    if n and not planar(xyz):
        raise FormatError(path, None, f"node z coordinates range over [{z.min():.6g}, {z.max():.6g}]; expected a "
                                      "planar mesh (all nodes at one z)")
    nodes = np.ascontiguousarray(xyz[:, :2], dtype=np.float64)
    bad = unbounded_node(nodes)
    if bad is not None:
        i, not_finite = bad
        raise FormatError(path, None, f"node {int(tags[i])} has the coordinates {nodes[i].tolist()}; "
                                      f"{'expected finite numbers' if not_finite else BOUND_EXPECTED}")

    def index(a: np.ndarray, offset: int) -> np.ndarray:
        out = lookup(a)
        if out.size and out.min() < 0:
            bad = int(a.ravel()[int(np.flatnonzero(out.ravel() < 0)[0])])
            src.fail(offset, f"an element refers to node {bad}, which is not in $Nodes") if offset >= 0 else \
                src.fail_binary(f"an element refers to node {bad}, which is not in $Nodes")
        return out

    # element groups: a run of blocks of one surface entity and one type; its quadrangles go after its triangles
    groups: list[tuple[int, int, list[np.ndarray]]] = []
    quads_of: dict[int, list[np.ndarray]] = {}  # group number -> its quadrangles' blocks
    lines: list[tuple[int, int, np.ndarray, np.ndarray | None]] = []  # entity, q, nodes, physical per element
    phys22 = raw.element_physicals if version == "2.2" else [None] * len(raw.blocks)
    for (_dim, ent, etype, conn, offset), phys in zip(raw.blocks, phys22):
        if etype in TRIANGLE_TYPES:
            q = TRIANGLE_TYPES[etype]
            tri = index(conn, offset)
            if q > 1:
                tri = tri[:, gri_from_recursive(q)]
            if groups and groups[-1][:2] == (ent, q):
                groups[-1][2].append(tri)
            else:
                groups.append((ent, q, [tri]))
        elif etype == QUADRANGLE_TYPE:
            if not (groups and groups[-1][:2] == (ent, 1)):
                groups.append((ent, 1, []))
            quads_of.setdefault(len(groups) - 1, []).append(index(conn, offset))
        elif etype in LINE_TYPES:
            lines.append((ent, LINE_TYPES[etype], index(conn[:, :2], offset), phys))
    if not groups:
        raise FormatError(path, None, "the file has no triangles; expected a 2D triangular mesh")
    elements, pairs, start = [], [], 0
    for g, (_, q, parts) in enumerate(groups):
        e = (np.concatenate(parts) if len(parts) > 1 else parts[0]) if parts else np.zeros((0, 3), dtype=np.int64)
        e = counter_clockwise(path, nodes, e, np.ascontiguousarray(corner_view(e, q)), reflect_permutation(q), notes)
        if g in quads_of:
            quads = np.concatenate(quads_of[g])
            a, b = paired_triangles(path, nodes, quads, notes)
            at = start + len(e) + 2 * np.arange(len(quads))
            pairs.append(np.stack([at, at + 1], axis=1))
            e = np.concatenate([e, np.stack([a, b], axis=1).reshape(-1, 3)])
        elements.append(e)
        start += len(e)
    corner_parts = [corner_view(e, q) for e, (_, q, _) in zip(elements, groups)]
    corners = corner_parts[0] if len(corner_parts) == 1 else np.concatenate(corner_parts)
    boundaries = _boundary_groups(path, raw, version, lines, corners, n, notes)
    periodic = _periodic_groups(path, raw, lookup, notes)
    n_unused = unused_nodes(n, elements)
    if n_unused:
        notes.append(f"{path}: {n_unused} node(s) are used by no triangle (kept)")
    for a in (nodes, *elements):
        a.flags.writeable = False  # handed to the Mesh without another copy
    return Mesh(nodes, elements[0] if len(elements) == 1 else elements, boundaries, periodic,
                np.concatenate(pairs) if pairs else None)


def _tag_lookup(path: str, tags: np.ndarray):
    """A function from node tags to 0-based node indices (-1 for a tag that is not a node)."""
    n = tags.size
    if n and tags[0] == 1 and tags[-1] == n and (n < 2 or bool((np.diff(tags) == 1).all())):
        def contiguous(a):
            out = np.asarray(a).astype(np.int64)  # a copy: tags 1..n are indices 0..n-1
            out -= 1
            if out.size and (out.min() < 0 or out.max() >= n):
                out[(out < 0) | (out >= n)] = -1
            return out
        return contiguous
    order = np.argsort(tags, kind="stable")
    s = tags[order]
    dup = np.flatnonzero(s[1:] == s[:-1])
    if dup.size:
        raise FormatError(path, None, f"node tag {int(s[dup[0]])} is given twice in $Nodes; expected distinct tags")

    def sorted_lookup(a):
        a = np.asarray(a, dtype=np.int64)
        pos = np.minimum(np.searchsorted(s, a), max(n - 1, 0))
        return np.where(s[pos] == a, order[pos], -1) if n else np.full(a.shape, -1)
    return sorted_lookup


def _boundary_groups(path: str, raw: Raw, version: str, lines, corners: np.ndarray, n: int,
                     notes: list[str]) -> dict:
    """Physical curves -> groups (by physical tag); lines in none -> a group per curve entity."""
    by_tag: dict[int, list[np.ndarray]] = {}
    loose: dict[int, list[np.ndarray]] = {}
    for tag in sorted(t for (d, t) in raw.names if d == 1):
        by_tag[tag] = []
    if version == "4.1":
        for (d, _ent), phys in raw.entity_physicals.items():
            if d == 1:
                for p in phys:
                    by_tag.setdefault(abs(p), [])
    for ent, _q, pairs, phys in lines:
        if version == "4.1":
            tags = raw.entity_physicals.get((1, ent), [])
            if not tags:
                loose.setdefault(ent, []).append(pairs)
            for p in tags:
                by_tag.setdefault(abs(p), []).append(pairs)
        else:
            for p in np.unique(phys):
                sel = pairs[phys == p]
                if p == 0:
                    loose.setdefault(ent, []).append(sel)
                else:
                    by_tag.setdefault(int(p), []).append(sel)
    unnamed = [t for t in sorted(by_tag) if (1, t) not in raw.names]
    if unnamed:
        notes.append(f"{path}: physical curve(s) {', '.join(map(str, unnamed))} have no name in $PhysicalNames; "
                     f"named {', '.join(f'Group{t}' for t in unnamed)}")
    if loose:
        notes.append(f"{path}: line elements of curve(s) {', '.join(map(str, sorted(loose)))} are in no physical "
                     f"curve; grouped as {', '.join(f'Curve{t}' for t in sorted(loose))}")
    named = [(raw.names.get((1, t), f"Group{t}"), by_tag[t]) for t in sorted(by_tag)]
    named += [(f"Curve{t}", loose[t]) for t in sorted(loose)]
    empty = np.zeros((0, 2), dtype=np.int64)
    return checked_groups(path, [(name, np.concatenate(parts) if parts else empty) for name, parts in named], corners,
                          n, notes, "line element")


def _periodic_groups(path: str, raw: Raw, lookup, notes: list[str]) -> list:
    """Links with the same affine transform merge into one group; pairs of unknown nodes are dropped."""
    groups: list[tuple[tuple | None, str, list[np.ndarray]]] = []
    dropped = 0
    for affine, pairs in raw.links:
        idx = lookup(pairs)
        ok = (idx >= 0).all(axis=1) & (idx[:, 0] != idx[:, 1])
        dropped += int((~ok).sum())
        idx = idx[ok]
        key = None if affine is None else tuple(np.round(np.asarray(affine), 9).tolist())
        kind = "Translational"
        if affine is not None:
            rot = np.asarray(affine).reshape(4, 4)[:2, :2]
            if np.abs(rot - np.eye(2)).max() > 1e-9:
                kind = "Rotational"
        for gkey, _gkind, parts in groups:
            if gkey == key:
                parts.append(idx)
                break
        else:
            groups.append((key, kind, [idx]))
    if dropped:
        notes.append(f"{path}: {dropped} periodic node pair(s) left out (a node not in $Nodes, or paired with "
                     "itself)")
    out = []
    for _, kind, parts in groups:
        pairs = np.concatenate(parts) if len(parts) > 1 else parts[0]
        if len(parts) > 1 and len(pairs):
            _, first = np.unique(pairs, axis=0, return_index=True)
            pairs = pairs[np.sort(first)]
        out.append((kind, pairs))
    return out
