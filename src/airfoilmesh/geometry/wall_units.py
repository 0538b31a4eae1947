"""Wall units: the first-cell height of a boundary layer from a target y+ (a flat-plate skin-friction correlation).

Why this correlation and its accuracy: ``docs/design/layers.md``.
"""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError

__all__ = ["skin_friction", "first_height", "first_height_table", "TABLE_REYNOLDS", "CHORD_REYNOLDS"]

#: The Reynolds numbers of the table that ``generate --print-config`` and docs/guide/generate.md show.
TABLE_REYNOLDS = (1e5, 5e5, 1e6, 3e6, 6e6, 9e6, 1.5e7, 3e7)
#: The short table of the README and of the NACA 0012 preset's config (the TMR's 6e6, the three-element's 9e6).
CHORD_REYNOLDS = (1e6, 3e6, 6e6, 9e6)


def skin_friction(reynolds):
    """Schlichting's turbulent flat-plate skin friction ``Cf = (2 log10 Re - 0.65) ** -2.3``.

    Parameters
    ----------
    reynolds : float or array_like
        Reynolds number(s) of the reference length, > 1 (the correlation holds for about 1e5 < Re < 1e9).

    Returns
    -------
    float or ndarray of float64, as ``reynolds``.

    Examples
    --------
    >>> round(float(skin_friction(6e6)), 5)
    0.00279
    """
    re = np.asarray(reynolds, dtype=np.float64)
    if not np.all(np.isfinite(re)) or np.any(re <= 1):
        raise ConfigError(f"reynolds = {reynolds!r}; expected a finite Reynolds number > 1")
    cf = (2.0 * np.log10(re) - 0.65) ** -2.3
    return float(cf) if cf.ndim == 0 else cf


def first_height(y_plus, reynolds, length=1.0):
    """The wall distance of the first node above the wall for a target ``y_plus``.

    With ``Cf`` of :func:`skin_friction`, the friction velocity is ``u_tau = U sqrt(Cf / 2)`` and, the viscosity
    being ``nu = U L / Re``, ``y = y+ nu / u_tau = y+ L / (Re sqrt(Cf / 2))``.

    Parameters
    ----------
    y_plus : float or array_like
        Target y+ of the first node, > 0 (1 for a wall-resolved RANS mesh).
    reynolds : float or array_like
        Reynolds number of ``length``, > 1.
    length : float
        The reference length of ``reynolds`` (the chord), in the geometry's units; the height is in them too.

    Examples
    --------
    >>> f"{first_height(1.0, 6e6):.3e}", f"{first_height(1.0, 9e6, length=2.0):.3e}"
    ('4.465e-06', '6.140e-06')
    """
    yp = np.asarray(y_plus, dtype=np.float64)
    if not np.all(np.isfinite(yp)) or np.any(yp <= 0):
        raise ConfigError(f"y_plus = {y_plus!r}; expected a finite number > 0")
    if not np.isfinite(length) or length <= 0:
        raise ConfigError(f"reference length {length!r}; expected a finite number > 0")
    re = np.asarray(reynolds, dtype=np.float64)
    y = yp * float(length) / (re * np.sqrt(np.asarray(skin_friction(re)) / 2.0))
    return float(y) if y.ndim == 0 else y


def first_height_table(reynolds=TABLE_REYNOLDS, y_plus: float = 1.0) -> list[tuple[float, float, float]]:
    """(Re, Cf, first height in reference lengths) rows for ``y_plus``: the table of the docs and the config.

    Examples
    --------
    >>> [f"{re:.0e} {h:.3g}" for re, _, h in first_height_table((1e6, 9e6))]
    ['1e+06 2.31e-05', '9e+06 3.07e-06']
    """
    return [(float(re), float(skin_friction(re)), float(first_height(y_plus, re))) for re in reynolds]
