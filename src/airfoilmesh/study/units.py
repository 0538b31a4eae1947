"""The length unit a mesh's figures name on their axes, from its geometry."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ..geometry.passage import PASSAGE_GROUPS
from ..mesh import Mesh

__all__ = ["PASSAGE_UNIT", "CHORDS", "axis_unit"]

#: The blade passage's length unit (docs/reference.md [R15]: the course's passage is in millimetres).
PASSAGE_UNIT = "mm"
#: The unit of an airfoil geometry: chords (axes x/c, y/c).
CHORDS = "c"


def axis_unit(mesh: Mesh, curves: Mapping[str, Any] | None) -> str | None:
    """The unit of a mesh's coordinates: :data:`PASSAGE_UNIT` for a passage (its boundary groups), :data:`CHORDS`
    for an airfoil mesh with its geometry (``curves``, from its sidecar), None (plain x, y) without geometry.

    Examples
    --------
    >>> square = Mesh([[0, 0], [1, 0], [1, 1]], [[0, 1, 2]], {"Wall": [[0, 1], [1, 2], [2, 0]]})
    >>> axis_unit(square, None), axis_unit(square, {"Wall": None})
    (None, 'c')
    """
    if curves is None:
        return None
    if set(mesh.boundaries) == set(PASSAGE_GROUPS):
        return PASSAGE_UNIT
    return CHORDS
