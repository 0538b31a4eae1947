"""Gmsh's vocabulary for the ``.msh`` modules: element types, the bytes of a file being read and what it holds."""

from __future__ import annotations

import numpy as np

from .common import FormatError

__all__ = ["TRIANGLE_TYPES", "LINE_TYPES", "POINT_TYPE", "QUADRANGLE_TYPE", "TRIANGLE_OF_ORDER", "LINE_OF_ORDER",
           "OTHER_TYPES", "DOMAIN_NAME", "MAX_TAG", "nodes_per_element", "dim_of", "unsupported", "Source", "Raw"]

TRIANGLE_TYPES = {2: 1, 9: 2, 21: 3, 23: 4, 25: 5, 42: 6, 43: 7, 44: 8, 45: 9, 46: 10}
"""Gmsh element type -> order of the complete Lagrange triangles."""
LINE_TYPES = {1: 1, 8: 2, 26: 3, 27: 4, 28: 5, 62: 6, 63: 7, 64: 8, 65: 9, 66: 10}
"""Gmsh element type -> order of the lines."""
POINT_TYPE = 15
QUADRANGLE_TYPE = 3
"""The 4-node quadrangle: read as two triangles paired in the mesh's quads, written for each of them."""
TRIANGLE_OF_ORDER = {q: t for t, q in TRIANGLE_TYPES.items()}
LINE_OF_ORDER = {q: t for t, q in LINE_TYPES.items()}
# Element types this project cannot hold: name and node count, for the message (and to step over them)
OTHER_TYPES = {10: ("quadrangle", 9), 16: ("quadrangle", 8), 4: ("tetrahedron", 4),
                5: ("hexahedron", 8), 6: ("prism", 6), 7: ("pyramid", 5), 11: ("tetrahedron", 10),
                12: ("hexahedron", 27), 13: ("prism", 18), 14: ("pyramid", 14), 17: ("hexahedron", 20),
                18: ("prism", 15), 19: ("pyramid", 13), 20: ("incomplete triangle", 9),
                22: ("incomplete triangle", 12), 24: ("incomplete triangle", 15)}
DOMAIN_NAME = "Domain"
MAX_TAG = 1 << 62


def nodes_per_element(t: int) -> int | None:
    if t in TRIANGLE_TYPES:
        q = TRIANGLE_TYPES[t]
        return (q + 1) * (q + 2) // 2
    if t in LINE_TYPES:
        return LINE_TYPES[t] + 1
    if t == POINT_TYPE:
        return 1
    if t == QUADRANGLE_TYPE:
        return 4
    if t in OTHER_TYPES:
        return OTHER_TYPES[t][1]
    return None


def unsupported(path, line, t: int, count: int) -> FormatError:
    if t in OTHER_TYPES:
        name = OTHER_TYPES[t][0]
        dim = "a 3D element" if name in ("tetrahedron", "hexahedron", "prism", "pyramid") else "a 2D element"
        return FormatError(path, line, f"found {count} {name} element(s) (Gmsh type {t}, {dim}); expected triangles "
                                       "and 4-node quadrangles (airfoilmesh meshes are triangular, a quadrangle two "
                                       "paired triangles; lines and points are read as boundaries)")
    return FormatError(path, line, f"found element type {t}, which this reader does not know; expected triangles "
                                   "(types 2, 9, 21, 23, 25, 42-46), 4-node quadrangles (type 3), lines or points")


def dim_of(t: int) -> int:
    return 2 if t in TRIANGLE_TYPES or t == QUADRANGLE_TYPE else 1 if t in LINE_TYPES else 0


class Source:
    """The bytes of a file, with what a message needs: the line of an offset."""

    def __init__(self, path: str, data: bytes):
        self.path = path
        self.data = data
        self.buf = np.frombuffer(data, dtype=np.uint8)

    def line_of(self, offset: int) -> int:
        return int(np.count_nonzero(self.buf[:offset] == 10)) + 1

    def fail(self, offset: int | None, message: str):
        raise FormatError(self.path, None if offset is None else self.line_of(offset), message)

    def fail_binary(self, message: str):
        raise FormatError(self.path, None, message)


class Raw:
    """What a file holds, in Gmsh's terms, before it becomes a Mesh."""

    def __init__(self):
        self.nodes_tags: list[np.ndarray] = []
        self.nodes_xyz: list[np.ndarray] = []
        self.blocks: list[tuple[int, int, int, np.ndarray, int]] = []  # dim, entity, type, (n, k) tags, offset
        self.names: dict[tuple[int, int], str] = {}
        self.entity_physicals: dict[tuple[int, int], list[int]] = {}
        self.links: list[tuple[list[float] | None, np.ndarray]] = []
        self.element_physicals: list[np.ndarray | None] = []  # 2.2: physical tag per element of each block
