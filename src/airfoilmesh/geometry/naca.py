"""NACA 4-digit sections."""

from __future__ import annotations

import re

import numpy as np

from ..errors import GeometryError, quote

__all__ = ["naca4", "parse_naca4"]

# Thickness polynomial coefficients a0..a4 of yt = 5 t (a0 sqrt(x) + a1 x + a2 x^2 + a3 x^3 + a4 x^4).
_OPEN_TE = (0.2969, -0.1260, -0.3516, 0.2843, -0.1015)
# The closed form changes only the last coefficient, so that yt(1) = 0 (to the printed digits).
_CLOSED_TE = (0.2969, -0.1260, -0.3516, 0.2843, -0.1036)

_CODE = re.compile(r"^\s*(?:naca)?[\s_-]*(\d{4})\s*$", re.IGNORECASE)


def parse_naca4(code: str) -> tuple[float, float, float]:
    """Split a NACA 4-digit code into (max camber m, its position p, thickness t), each as a chord fraction.

    Parameters
    ----------
    code : str
        ``"2412"``, ``"NACA 2412"`` or ``"naca2412"``.

    Raises
    ------
    GeometryError
        If the code is not four digits, has zero thickness, or has camber without a camber position.
    """
    match = _CODE.match(code) if isinstance(code, str) else None
    if match is None:
        raise GeometryError(f"NACA code {quote(code)}: expected four digits such as '2412' or 'NACA 2412'")
    digits = match.group(1)
    m, p, t = int(digits[0]) / 100, int(digits[1]) / 10, int(digits[2:]) / 100
    if t == 0:
        raise GeometryError(f"NACA code {quote(code)}: thickness digits '00' give no section; expected 01..99")
    if m > 0 and p == 0:
        raise GeometryError(
            f"NACA code {quote(code)}: camber {digits[0]} with camber position 0; expected a position digit 1..9"
        )
    return m, p, t


def _thickness(x: np.ndarray, t: float, closed_te: bool) -> np.ndarray:
    a0, a1, a2, a3, a4 = _CLOSED_TE if closed_te else _OPEN_TE
    return 5 * t * (a0 * np.sqrt(x) + x * (a1 + x * (a2 + x * (a3 + x * a4))))


def _camber(x: np.ndarray, m: float, p: float) -> tuple[np.ndarray, np.ndarray]:
    """Camber line yc(x) and its slope dyc/dx."""
    if m == 0:
        return np.zeros_like(x), np.zeros_like(x)
    front = x < p
    w = np.where(front, 1 / p**2, 1 / (1 - p) ** 2)
    yc = m * w * np.where(front, 2 * p * x - x**2, (1 - 2 * p) + 2 * p * x - x**2)
    slope = 2 * m * w * (p - x)
    return yc, slope


def naca4(code: str, n: int = 201, closed_te: bool = True, thickness: str = "vertical") -> np.ndarray:
    """Coordinates of a NACA 4-digit section of unit chord.

    Parameters
    ----------
    code : str
        The four digits, e.g. ``"2412"`` (``"NACA 2412"`` also accepted).
    n : int
        Number of points in total (>= 5). For odd ``n`` the leading edge is exactly one point.
    closed_te : bool
        Use the closed trailing-edge thickness polynomial (last coefficient -0.1036); the first and last
        points are then the same trailing-edge point. With ``False`` the classic -0.1015 gives a blunt
        trailing edge whose two corners are the first and last points.
    thickness : {"vertical", "normal"}
        Add the thickness vertically, ``y = yc +- yt`` at the same x, or along the camber-line normal.

    Returns
    -------
    (n, 2) ndarray of float64
        Leading edge at the origin, chord along +x, ordered trailing edge -> upper surface -> leading edge
        -> lower surface -> trailing edge (counter-clockwise), cosine spacing in x.

    Raises
    ------
    GeometryError
        For a bad code, ``n`` or ``thickness``.
    """
    m, p, t = parse_naca4(code)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 5:
        raise GeometryError(f"NACA {code}: n = {n!r} points; expected an integer >= 5")
    if thickness not in ("vertical", "normal"):
        raise GeometryError(f"NACA {code}: thickness = {thickness!r}; expected 'vertical' or 'normal'")
    # One angle around the whole outline: theta in [0, pi] is the upper surface TE -> LE, (pi, 2 pi] the
    # lower one LE -> TE; x = (1 + cos theta) / 2 is cosine spacing on both and puts theta = pi (the LE)
    # on a point exactly when n is odd.
    theta = np.linspace(0.0, 2 * np.pi, int(n))
    x = 0.5 * (1 + np.cos(theta))
    x[(n + 1) // 2 :] = x[: n // 2][::-1]  # the lower surface at exactly the upper surface's x
    x[0] = x[-1] = 1.0
    if n % 2 == 1:
        x[n // 2] = 0.0
    side = np.where(theta <= np.pi, 1.0, -1.0)
    yt = _thickness(x, t, closed_te)
    yc, slope = _camber(x, m, p)
    if thickness == "vertical":
        xy = np.column_stack([x, yc + side * yt])
    else:
        phi = np.arctan(slope)
        xy = np.column_stack([x - side * yt * np.sin(phi), yc + side * yt * np.cos(phi)])
    if closed_te:
        # yt(1) is ~1e-17 rather than 0 in floating point: make the corner one point.
        xy[0] = xy[-1] = (1.0, 0.0)
    return xy
