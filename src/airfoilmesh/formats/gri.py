"""``.gri`` mesh files (docs/reference.md [R14]): the reader's grammar of the sections, and the writer.

The reader checks the structure the format defines before it parses a block in one numpy call, and the mesh
the file describes before it returns it (docs/design/formats.md, "Reading").
"""

from __future__ import annotations

import os
import re
import warnings
from pathlib import Path

import numpy as np

from ..errors import GriError, quote
from ..mesh import Mesh
from ..topology import match_faces
from ._gri_checks import build_mesh
from ._gri_lines import INTEGER, GriLines, GriReader
from .common import BOUND_EXPECTED, MAX_COORDINATE, face_edges, read_bytes, unbounded_node
from .nodeorder import reflect_permutation
from .textio import atomic_write_parts, float_table, int_table

__all__ = ["read_gri", "write_gri", "gri_bytes", "reflect_permutation", "MAX_ORDER", "MAX_COORDINATE"]

BASES = ("TriLagrange",)
MAX_ORDER = 32
"""Highest element order read (561 nodes per element); a boundary face lists at most MAX_ORDER + 1 nodes."""
_BOM = b"\xef\xbb\xbf"


def read_gri(path: str | os.PathLike) -> Mesh:
    """Read a ``.gri`` mesh file (docs/reference.md [R14]; the variants read: docs/formats.md). A UTF-8
    byte-order mark before the first line is read as blanks (Windows editors write one).

    Returns
    -------
    Mesh
        0-based, counter-clockwise elements (clockwise ones are reoriented with one warning, and counted in
        ``Mesh.reoriented_elements``).

    Raises
    ------
    GriError
        Naming the file, the line, what was found and what was expected (a token of more than
        :data:`~airfoilmesh.formats.textscan.MAX_TOKEN` characters included). Warnings (reoriented elements,
        unused nodes, repeated titles) are issued only for a file that is read.

    Examples
    --------
    >>> import tempfile
    >>> from airfoilmesh import Mesh
    >>> square = Mesh([[0.0, 0], [1, 0], [1, 1], [0, 1]], [[0, 1, 2], [0, 2, 3]],
    ...               {"Wall": [[0, 1], [1, 2], [2, 3], [3, 0]]})
    >>> mesh = read_gri(write_gri(square, tempfile.mkdtemp() + "/square.gri"))
    >>> mesh.n_elements, list(mesh.boundaries), mesh.elements.tolist()
    (2, ['Wall'], [[0, 1, 2], [0, 2, 3]])
    """
    path = os.fspath(path)
    data = read_bytes(path, GriError)
    if data.startswith(_BOM):
        data = b"   " + data[3:]
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        r = GriReader(path, GriLines(path, data))
        sections = _read_sections(r)
    mesh = build_mesh(r, *sections)
    for note in r.notes:
        warnings.warn(note, stacklevel=2)
    return mesh


def _read_sections(r: GriReader):
    lines = r.lines
    if lines.n == 0:
        raise GriError(r.path, 1, "the file is empty; expected the header 'nNode nElemTot Dim'")

    # Header
    k, toks = r.header("header", "'nNode nElemTot Dim'", 2, 3)
    n_node = r.integer(k, toks[0], "nNode", "a positive integer", 1)
    n_elem_tot = r.integer(k, toks[1], "nElemTot", "a positive integer", 1)
    if len(toks) == 3:
        dim = r.integer(k, toks[2], "Dim", "2")
        if dim != 2:
            r.fail(k, f"found Dim = {dim}; expected 2 (this reader handles 2D meshes)")

    # Nodes
    node_line0 = r.pos
    nodes = r.block(n_node, 2, np.float64, "node coordinate", k, "nNode", extra_ok=True)
    bad = unbounded_node(nodes)
    if bad is not None:
        i, not_finite = bad
        xy = f"({nodes[i, 0]:.17g}, {nodes[i, 1]:.17g})"
        r.fail(node_line0 + i, f"node {i + 1} has coordinates {xy}; "
                               f"{'expected finite numbers' if not_finite else BOUND_EXPECTED}")

    # Boundary groups
    k, toks = r.header("number of boundary groups", "'nBGroup'", 1, 1)
    n_bgroup = r.integer(k, toks[0], "nBGroup", "a non-negative integer")
    groups: list[tuple[str, np.ndarray, int, int]] = []  # title, faces, first line index, nodes per face
    for g in range(n_bgroup):
        k, toks = r.header(f"header of boundary group {g + 1}", "'nBFace nf Title', a one-word title", 1, 3)
        n_face = r.integer(k, toks[0], "nBFace", "a non-negative integer")
        if len(toks) == 2 and INTEGER.fullmatch(toks[1]) is None:
            toks = [toks[0], b"2", toks[1]]  # 'nBFace Title': nf left out, the title given
        nf = 2
        if len(toks) >= 2:
            nf = r.integer(k, toks[1], "nf", f"the number of nodes per face, 2 (at most {MAX_ORDER + 1})", 1,
                           MAX_ORDER + 1)
        title = toks[2].decode("utf-8", "replace") if len(toks) == 3 else f"BoundaryGroup{g + 1}"
        k0 = r.pos
        width = nf
        if nf == 1:
            if n_face and k0 < lines.n and lines.counts[k0] != 2:
                r.fail(k, "found nf = 1; expected 2 nodes per boundary face")
            width = 2  # real files write nf = 1 on two-node faces; the intent is unambiguous
        faces = r.block(n_face, width, np.int64, "boundary face", k, "nBFace and nf")
        groups.append((title, faces, k0, width))

    # Element groups, until nElemTot elements are read
    elem_groups: list[tuple[np.ndarray, int, int]] = []  # elements, order, first line index
    n_read = 0
    while n_read < n_elem_tot:
        k, toks = r.header(f"header of an element group ({n_read} of nElemTot = {n_elem_tot} elements read)",
                           "'nElem Order Basis'", 1, 3)
        n_elem = r.integer(k, toks[0], "nElem", "a positive integer", 1)
        if len(toks) == 2 and toks[1].decode(errors="replace") in BASES + ("QuadLagrange",):
            toks = [toks[0], b"1", toks[1]]  # 'nElem Basis': the order left out
        order = 1
        if len(toks) >= 2:
            order = r.integer(k, toks[1], "Order", f"a positive integer (at most {MAX_ORDER})", 1, MAX_ORDER)
        basis = toks[2].decode("utf-8", "replace") if len(toks) == 3 else "TriLagrange"
        if basis not in BASES:
            hint = " (quadrilateral meshes are not supported)" if basis == "QuadLagrange" else ""
            r.fail(k, f"found basis {quote(basis)}{hint}; expected one of {', '.join(BASES)}")
        if n_read + n_elem > n_elem_tot:
            r.fail(k, f"element group of {n_elem} elements would exceed nElemTot = {n_elem_tot} "
                      f"({n_read} already read)")
        nper = (order + 1) * (order + 2) // 2
        k0 = r.pos
        elems = r.block(n_elem, nper, np.int64, f"order-{order} element", k, "nElem and Order")
        elem_groups.append((elems, order, k0))
        n_read += n_elem

    # Optional periodic tail
    periodic: list[tuple[str, np.ndarray, int]] = []  # type, pairs, first line index
    if r.pos < lines.n:
        k = r.pos
        toks = lines.tokens(k) if lines.counts[k] == 2 else []
        if len(toks) != 2 or toks[1].lower() != b"periodicgroup":
            r.fail_at(k, f"found {r.quote_line(k)} after the last of nElemTot = {n_elem_tot} elements; expected the "
                         "end of the file or 'N PeriodicGroup' (does nElemTot match the element lines?)",
                      "the end of the file")
        r.pos += 1
        n_pgroup = r.integer(k, toks[0], "the number of periodic groups", "a non-negative integer")
        for _ in range(n_pgroup):
            k, toks = r.header("header of a periodic group", "'nPair Type'", 1, 2)
            n_pair = r.integer(k, toks[0], "nPair", "a non-negative integer")
            kind = toks[1].decode("utf-8", "replace") if len(toks) == 2 else "Translational"
            k0 = r.pos
            pairs = r.block(n_pair, 2, np.int64, "periodic node pair", k, "nPair")
            periodic.append((kind, pairs, k0))
        if r.pos < lines.n:
            r.fail_at(r.pos, f"found {r.quote_line(r.pos)} after the periodic section; expected the end of the file",
                      "the end of the file")
    return nodes, groups, elem_groups, periodic


# ---------------------------------------------------------------------------------------------- writing
def _oriented_faces(mesh: Mesh) -> dict[str, np.ndarray]:
    """Boundary faces turned so that the domain is on their left (the element's counter-clockwise order).

    The half-edge of each face is looked up among the faces alone (:func:`face_edges`: no edge topology of the
    whole mesh); a face on an edge of two elements (an interior edge listed in a group) takes its edge's first
    half-edge, from the mesh's edges, as connectivity lists it.
    """
    from ..topology import mesh_edges

    if not mesh.boundaries:
        return {}
    faces = np.concatenate(list(mesh.boundaries.values()))
    corners = np.asarray(mesh.corners)
    uses, h = face_edges(corners, faces, mesh.n_nodes)
    shared = np.flatnonzero(uses > 1)
    if shared.size:
        h[shared] = mesh_edges(mesh).first[match_faces(mesh_edges(mesh), faces[shared], mesh.n_nodes)]
    ok = (h < 0) | (np.take(corners.ravel(), np.maximum(h, 0)) == faces[:, 0])
    turned = np.where(ok[:, None], faces, faces[:, ::-1])
    ends = np.cumsum([len(f) for f in mesh.boundaries.values()])
    return dict(zip(mesh.boundaries, np.split(turned, ends[:-1])))


def gri_bytes(mesh: Mesh) -> bytes:
    """The ``.gri`` text of a mesh (docs/reference.md [R14]): 1-based, floats with 17 significant digits (they
    read back exactly), boundary faces with the domain on their left.

    Examples
    --------
    >>> import numpy as np
    >>> from airfoilmesh import Mesh
    >>> tri = Mesh(np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]), np.array([[0, 1, 2]]),
    ...            {"Wall": np.array([[1, 0], [1, 2], [2, 0]])})
    >>> lines = gri_bytes(tri).decode().splitlines()
    >>> lines[0], lines[2].split()
    ('3 1 2', ['1.0000000000000000e+00', '0.0000000000000000e+00'])
    >>> print(*lines[4:], sep="\\n")
    1
    3 2 Wall
    1 2
    2 3
    3 1
    1 1 TriLagrange
    1 2 3
    """
    return b"".join(_gri_parts(mesh))


def _gri_parts(mesh: Mesh) -> list[bytes]:
    """The ``.gri`` text of a mesh in pieces, written one after the other (never joined into one copy)."""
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
    return parts


def write_gri(mesh: Mesh, path: str | os.PathLike) -> Path:
    """Write a mesh as a ``.gri`` file (:func:`gri_bytes`), atomically (a temporary file renamed into place);
    returns the path written.

    Examples
    --------
    >>> import tempfile
    >>> from airfoilmesh import Mesh
    >>> square = Mesh([[0.0, 0], [1, 0], [1, 1], [0, 1]], [[0, 1, 2], [0, 2, 3]],
    ...               {"Wall": [[0, 1], [1, 2], [2, 3], [3, 0]]})
    >>> path = write_gri(square, tempfile.mkdtemp() + "/square.gri")
    >>> path.name, path.read_text().splitlines()[0]
    ('square.gri', '4 2 2')
    """
    return atomic_write_parts(path, _gri_parts(mesh))
