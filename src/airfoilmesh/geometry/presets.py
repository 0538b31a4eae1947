"""Named airfoil configurations."""

from __future__ import annotations

from collections.abc import Callable

from ..errors import GeometryError
from .naca import NACA_POINTS
from .placement import AirfoilElement

__all__ = ["three_element", "PRESETS", "preset", "THREE_ELEMENT"]

#: The seed's three-element airfoil: (name, NACA code, chord, leading edge, angle in degrees, + = TE down).
THREE_ELEMENT = (
    ("Slat", "8420", 0.20, (-0.19, -0.10), -35.0),
    ("Main", "2412", 1.00, (0.0, 0.0), 0.0),
    ("Flap", "4415", 0.25, (1.04, -0.02), 25.0),
)


def three_element(n: int = NACA_POINTS) -> list[AirfoilElement]:
    """The seed's three-element airfoil: slat, main element and flap.

    NACA 4-digit sections with the closed trailing edge and vertical thickness, whose curves pass within 1e-4
    chord of the seed's coordinate files (``docs/geometry.md``); each is a :class:`NacaCurve` through a dense
    section (``n`` points, joints at the leading edge and at x = p on both surfaces):

    ====  =========  =====  ==============  ===========================================
    name  section    chord  leading edge    rotation about the leading edge
    ====  =========  =====  ==============  ===========================================
    Slat  NACA 8420  0.20   (-0.19, -0.10)  35 deg counter-clockwise (``angle=-35``)
    Main  NACA 2412  1.00   (0, 0)          0
    Flap  NACA 4415  0.25   (1.04, -0.02)   25 deg clockwise (``angle=+25``)
    ====  =========  =====  ==============  ===========================================

    Parameters
    ----------
    n : int
        Points per element (default :data:`~airfoilmesh.geometry.naca.NACA_POINTS`; the seed's files have 201).

    Returns
    -------
    list of AirfoilElement
        ``[Slat, Main, Flap]``.
    """
    return [
        AirfoilElement.from_naca(name, code, chord, le, angle, n=n, closed_te=True, thickness="vertical")
        for name, code, chord, le, angle in THREE_ELEMENT
    ]


PRESETS: dict[str, Callable[[], list[AirfoilElement]]] = {"three-element": three_element}


def preset(name: str) -> list[AirfoilElement]:
    """The elements of a named preset (``"three-element"``).

    Raises
    ------
    GeometryError
        For an unknown name; the message lists the valid ones.
    """
    try:
        make = PRESETS[name]
    except (KeyError, TypeError):
        raise GeometryError(f"unknown geometry preset {name!r}; expected one of {sorted(PRESETS)}") from None
    return make()
