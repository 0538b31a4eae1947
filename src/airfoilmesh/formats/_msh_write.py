"""Writing Gmsh ``.msh`` files: what a mesh becomes in Gmsh's terms (:class:`Layout`), and the files."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..mesh import Mesh, periodic_transform
from ._gmsh import DOMAIN_NAME, LINE_OF_ORDER, QUADRANGLE_TYPE, TRIANGLE_OF_ORDER
from ._msh_binary import msh41_binary, pieces, total_size
from .cells import mesh_cells
from .common import FormatError, boundary_half_edges, face_node_columns
from .nodeorder import line_order, recursive_from_gri
from .textio import atomic_write, atomic_write_parts, format_floats, format_uints, join_columns, text_column, uint_table

__all__ = ["Layout", "msh41_ascii", "msh22_ascii", "msh_bytes", "write_msh"]


def _affine(nodes: np.ndarray, kind: str, pairs: np.ndarray) -> list[float]:
    """Gmsh's 4x4 affine transform (row-major) taking each master node b onto its slave a (pairs a, b)."""
    rot, t = periodic_transform(nodes, kind, pairs)
    return [float(rot[0, 0]), float(rot[0, 1]), 0.0, float(t[0]), float(rot[1, 0]), float(rot[1, 1]), 0.0, float(t[1]),
            0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]


class Layout:
    """What a mesh becomes in Gmsh's terms: entities, element blocks, periodic links (shared by all versions).

    A straight mesh's quads (:attr:`~airfoilmesh.Mesh.quads`) are a block of quadrangles after the triangles of
    the surface entity of their lower element, unless ``triangles``; a curved mesh's stay curved triangles."""

    def __init__(self, mesh: Mesh, triangles: bool = False):
        self.mesh = mesh
        self.names = list(mesh.boundaries)
        n_groups = len(self.names)
        # element blocks: (dim, entity tag, gmsh type, (n, k) 0-based nodes in Gmsh order)
        blocks = []
        cells = mesh_cells(mesh, triangles or mesh.order > 1)
        bounds = np.cumsum([len(g) for g in mesh.element_groups])
        group_of_tri = np.searchsorted(bounds, cells.triangles, side="right")
        group_of_quad = np.searchsorted(bounds, cells.quads.min(axis=1), side="right")
        for g, (elems, q) in enumerate(zip(mesh.element_groups, mesh.orders)):
            if q not in TRIANGLE_OF_ORDER:
                raise FormatError("<mesh>", None, f"element group {g + 1} has order {q}; Gmsh .msh holds "
                                                  "triangles of order 1 to 10")
            if len(cells.quads):  # straight: the group's unpaired triangles, then its quads
                start = bounds[g] - len(elems)
                tri, quads = elems[cells.triangles[group_of_tri == g] - start], cells.quad_nodes[group_of_quad == g]
                blocks += [(2, g + 1, t, c) for t, c in ((TRIANGLE_OF_ORDER[1], tri), (QUADRANGLE_TYPE, quads))
                           if len(c)]
                continue
            blocks.append((2, g + 1, TRIANGLE_OF_ORDER[q], elems if q == 1 else elems[:, recursive_from_gri(q)]))
        # boundary lines at the order of their element, with the domain on their left (corner j to corner j+1 of
        # their element, however the face is stored)
        starts = np.cumsum([0] + [len(g) for g in mesh.element_groups])
        curved = mesh.order > 1
        order_of_elem = np.repeat(np.array(mesh.orders, dtype=np.int64), np.diff(starts)) if curved else None
        half = boundary_half_edges(mesh) if n_groups else {}
        flat = np.asarray(mesh.corners).ravel()
        self.curve_nodes = []
        for c, name in enumerate(self.names):
            h = half[name]
            straight = np.stack([flat[h], flat[h - h % 3 + (h % 3 + 1) % 3]], axis=1)
            if not curved:
                blocks.append((1, c + 1, LINE_OF_ORDER[1], straight))
                self.curve_nodes.append(straight.ravel())
                continue
            elem, j = np.divmod(h, 3)
            q_of = order_of_elem[elem]
            nodes_seen = [straight.ravel()]
            for q in sorted(set(q_of.tolist())) or [1]:
                sel = np.flatnonzero(q_of == q)
                if q == 1:
                    lines = straight[sel]
                else:
                    lines = _face_nodes(mesh, starts, elem[sel], j[sel], q)[:, line_order(q)]
                    nodes_seen.append(lines.ravel())
                blocks.append((1, c + 1, LINE_OF_ORDER[q], lines))
            self.curve_nodes.append(np.concatenate(nodes_seen))
        self.blocks = blocks
        self.every_node = np.arange(mesh.n_nodes)
        # periodic links: between the curves of two groups holding the slave and the master nodes, else
        # between two curve entities of their own (no elements, no physical)
        self.links = []
        extra = []
        sets = [np.unique(c) for c in self.curve_nodes]
        for _k, (kind, pairs) in enumerate(mesh.periodic):
            slave = master = None
            for c, s in enumerate(sets):
                if slave is None and np.isin(pairs[:, 0], s).all():
                    slave = c + 1
            for c, s in enumerate(sets):
                if master is None and c + 1 != slave and np.isin(pairs[:, 1], s).all():
                    master = c + 1
            if slave is None or master is None:
                slave = n_groups + len(extra) + 1
                master = slave + 1
                extra += [pairs[:, 0], pairs[:, 1]]
            self.links.append((1, slave, master, _affine(mesh.nodes, kind, pairs), pairs))
        self.extra_curves = extra
        self.n_elements = sum(len(b[3]) for b in blocks)

    def curves(self):
        """(tag, physical tags, nodes) of every curve entity."""
        for c, _name in enumerate(self.names):
            yield c + 1, [c + 1], self.curve_nodes[c]
        for i, nodes in enumerate(self.extra_curves):
            yield len(self.names) + i + 1, [], nodes

    def surfaces(self):
        """(tag, physical tags, nodes) of every surface entity; one element group's nodes are all the nodes
        used (a mask, not a gather of every element's nodes)."""
        groups = self.mesh.element_groups
        for g, elems in enumerate(groups):
            if len(groups) == 1:
                yield g + 1, [1], self.every_node
                continue
            used = np.zeros(self.mesh.n_nodes, dtype=bool)
            used[elems.ravel()] = True
            yield g + 1, [1], np.flatnonzero(used)

    def box(self, nodes: np.ndarray) -> list[float]:
        if nodes.size == 0:
            return [0.0] * 6
        every = nodes is self.every_node
        x, y = (self.mesh.nodes[:, c] if every else self.mesh.nodes[nodes, c] for c in (0, 1))
        # a column at a time: quicker than a min along axis 0 of the (N, 2) array
        return [float(x.min()), float(y.min()), 0.0, float(x.max()), float(y.max()), 0.0]

    def physical_names(self) -> bytes:
        lines = [f"{len(self.names) + 1}"]
        lines += [f'1 {c + 1} "{_quoted(name)}"' for c, name in enumerate(self.names)]
        lines.append(f'2 1 "{DOMAIN_NAME}"')
        return ("$PhysicalNames\n" + "\n".join(lines) + "\n$EndPhysicalNames\n").encode()


def _face_nodes(mesh: Mesh, starts: np.ndarray, elem: np.ndarray, j: np.ndarray, q: int) -> np.ndarray:
    """(K, q+1) nodes along the edge of half-edge j of elements ``elem`` of order q, corner j to corner j+1."""
    cols = face_node_columns(q)
    out = np.empty((elem.size, q + 1), dtype=np.int64)
    for g, (elems, order) in enumerate(zip(mesh.element_groups, mesh.orders)):
        if order == q:
            sel = np.flatnonzero((elem >= starts[g]) & (elem < starts[g + 1]))
            out[sel] = elems[(elem[sel] - starts[g])[:, None], cols[j[sel]]]
    return out


def _quoted(name: str) -> str:
    return name.replace('"', "'").replace("\n", " ")


def _floats_xyz(nodes: np.ndarray) -> bytes:
    """Lines ``x y 0`` at full precision."""
    n = nodes.shape[0]
    if n == 0:
        return b""
    return join_columns([format_floats(nodes[:, 0]).reshape(n, 24), format_floats(nodes[:, 1]).reshape(n, 24),
                         text_column(b"0", n)])


def msh41_ascii(lay: Layout) -> bytes:
    mesh = lay.mesh
    n = mesh.n_nodes
    out = [b"$MeshFormat\n4.1 0 8\n$EndMeshFormat\n", lay.physical_names()]
    curves = list(lay.curves())
    surfaces = list(lay.surfaces())
    ent = [f"0 {len(curves)} {len(surfaces)} 0"]
    for tag, phys, nodes in curves:
        box = " ".join(repr(v) for v in lay.box(nodes))
        ent.append(f"{tag} {box} {len(phys)} {' '.join(map(str, phys))}{' ' if phys else ''}0")
    for tag, phys, nodes in surfaces:
        box = " ".join(repr(v) for v in lay.box(nodes))
        ent.append(f"{tag} {box} {len(phys)} {' '.join(map(str, phys))} 0")
    out.append(("$Entities\n" + "\n".join(ent) + "\n$EndEntities\n").encode())
    out.append(f"$Nodes\n1 {n} {min(n, 1)} {n}\n2 1 0 {n}\n".encode())
    if n:
        out.append(uint_table(np.arange(1, n + 1)))
        out.append(_floats_xyz(mesh.nodes))
    out.append(b"$EndNodes\n")
    m = lay.n_elements
    out.append(f"$Elements\n{len(lay.blocks)} {m} {min(m, 1)} {m}\n".encode())
    tag = 1
    for dim, ent_tag, etype, conn in lay.blocks:
        out.append(f"{dim} {ent_tag} {etype} {len(conn)}\n".encode())
        if len(conn):
            out.append(uint_table(np.column_stack([np.arange(tag, tag + len(conn)), conn + 1])))
        tag += len(conn)
    out.append(b"$EndElements\n")
    if lay.links:
        per = [f"{len(lay.links)}"]
        out.append(b"$Periodic\n")
        for dim, slave, master, affine, pairs in lay.links:
            per.append(f"{dim} {slave} {master}")
            per.append("16 " + " ".join(repr(v) for v in affine))
            per.append(f"{len(pairs)}")
            out.append(("\n".join(per) + "\n").encode())
            per = []
            if len(pairs):
                out.append(uint_table(pairs + 1))
        out.append(b"$EndPeriodic\n")
    return b"".join(out)


def msh22_ascii(lay: Layout) -> bytes:
    mesh = lay.mesh
    n = mesh.n_nodes
    out = [b"$MeshFormat\n2.2 0 8\n$EndMeshFormat\n", lay.physical_names()]
    out.append(f"$Nodes\n{n}\n".encode())
    if n:
        out.append(join_columns([format_uints(np.arange(1, n + 1)), format_floats(mesh.nodes[:, 0]).reshape(n, 24),
                                 format_floats(mesh.nodes[:, 1]).reshape(n, 24), text_column(b"0", n)]))
    out.append(b"$EndNodes\n")
    out.append(f"$Elements\n{lay.n_elements}\n".encode())
    tag = 1
    for dim, ent_tag, etype, conn in lay.blocks:
        k = len(conn)
        if k:
            phys = 1 if dim == 2 else ent_tag  # physical tags: curves 1..G, the domain 1 (of dimension 2)
            head = np.empty((k, 5), dtype=np.int64)
            head[:, 0] = np.arange(tag, tag + k)
            head[:, 1:] = [etype, 2, phys, ent_tag]
            out.append(uint_table(np.column_stack([head, conn + 1])))
        tag += k
    out.append(b"$EndElements\n")
    if lay.links:
        out.append(f"$Periodic\n{len(lay.links)}\n".encode())
        for dim, slave, master, affine, pairs in lay.links:
            out.append(f"{dim} {slave} {master}\nAffine {' '.join(repr(v) for v in affine)}\n{len(pairs)}\n".encode())
            if len(pairs):
                out.append(uint_table(pairs + 1))
        out.append(b"$EndPeriodic\n")
    return b"".join(out)


def msh_bytes(mesh: Mesh, version: str = "4.1", binary: bool = False, triangles: bool = False) -> bytes:
    """The ``.msh`` file of a mesh.

    Parameters
    ----------
    mesh : Mesh
    version : {"4.1", "2.2"}
    binary : bool
        4.1 only: Gmsh's binary form (little-endian, 8-byte sizes).
    triangles : bool
        Write each quad of :attr:`~airfoilmesh.Mesh.quads` as its two triangles instead of one quadrangle (a curved
        mesh's quads are always written as their curved triangles).
    """
    lay = Layout(mesh, triangles)
    if version == "4.1":
        return b"".join(bytes(part) for part in pieces(msh41_binary(lay))) if binary else msh41_ascii(lay)
    if version == "2.2":
        if binary:
            raise ValueError("binary .msh is written in version 4.1 only")
        return msh22_ascii(lay)
    raise ValueError(f"msh version {version!r}; expected '4.1' or '2.2'")


def write_msh(mesh: Mesh, path: str | os.PathLike, version: str = "4.1", binary: bool = False,
              triangles: bool = False) -> Path:
    """Write a mesh as a Gmsh ``.msh`` file (4.1 ASCII by default), atomically; returns the path (``triangles``: as
    :func:`msh_bytes`)."""
    if version == "4.1" and binary:
        parts = msh41_binary(Layout(mesh, triangles))
        return atomic_write_parts(path, pieces(parts), total_size(parts))  # never joined into one copy
    return atomic_write(path, msh_bytes(mesh, version, binary, triangles))
