"""The flow a solver case is set up for: Mach and Reynolds numbers, angle, reference lengths, turbulence model.

The ``[flow]`` table of a config (``airfoilmesh.config.parse_flow``) and the options of ``airfoilmesh case`` make a
:class:`Flow`; its keys and defaults are listed in docs/guide/case.md.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from ..errors import ConfigError, quote

__all__ = ["Flow", "MODELS", "WALL_TREATMENTS", "SPEED_OF_SOUND", "DEFAULT_REYNOLDS"]

#: The flow models by their ``model`` name, with SU2's SOLVER and KIND_TURB_MODEL for each (``euler`` is for SU2
#: only: simpleFoam is viscous).
MODELS = {"euler": ("EULER", "NONE"), "laminar": ("NAVIER_STOKES", "NONE"), "spalart-allmaras": ("RANS", "SA"),
          "k-omega-sst": ("RANS", "SST")}

#: ``wall``: ``auto`` picks from the estimated y+ of the wall cells (docs/guide/case.md, "Wall treatment").
WALL_TREATMENTS = ("auto", "low-re", "wall-function")

#: The speed of sound of the ISA sea-level atmosphere (288.15 K), m/s: the velocity is ``mach`` times it.
SPEED_OF_SOUND = 340.29

#: The Reynolds number when neither ``reynolds`` nor ``viscosity`` is given.
DEFAULT_REYNOLDS = 1.0e6


def _positive(name: str, value, integer: bool = False) -> None:
    kind = int if integer else (int, float)
    if isinstance(value, bool) or not isinstance(value, kind) or not math.isfinite(value) or value <= 0:
        what = "a whole number" if integer else "a number"
        raise ConfigError(f"{name} = {quote(value)}; expected {what} > 0")


@dataclass(frozen=True)
class Flow:
    """The flow conditions and reference values of a case (every value checked when it is made).

    Attributes
    ----------
    mach : float
        Free-stream Mach number (0.15); the velocity is ``mach * SPEED_OF_SOUND`` unless ``velocity`` is given.
    reynolds : float or None
        Reynolds number on ``chord``; None: 1e6, or from ``velocity * chord / viscosity`` when ``viscosity`` is given.
    velocity, viscosity : float or None
        Free-stream speed (mesh units per second) and kinematic viscosity; ``viscosity`` excludes ``reynolds``.
    alpha : float
        Angle of the free stream (an airfoil) or of the inflow (a passage) to the x axis, degrees (0).
    chord : float or None
        Reference length, mesh units; None: the chord of the largest wall (set by the case writer, else 1).
    depth : float
        Extrusion depth of the OpenFOAM mesh (1); the reference area is ``depth * chord``.
    model : str
        ``"laminar"``, ``"spalart-allmaras"`` (the default), ``"k-omega-sst"``, or ``"euler"`` (SU2 only).
    iterations : int
        Solver iterations at most (1000); OpenFOAM also stops when every residual is below 1e-6.
    wall : str
        Wall treatment of a turbulent case: ``"auto"`` (from the estimated y+), ``"low-re"`` or ``"wall-function"``.
    residual : float or None
        SIMPLE stops once every initial residual is below it (1e-6); None: every iteration is run (on fine meshes
        the residuals fall below 1e-6 while the forces still drift).
    """

    mach: float = 0.15
    reynolds: float | None = None
    velocity: float | None = None
    viscosity: float | None = None
    alpha: float = 0.0
    chord: float | None = None
    depth: float = 1.0
    model: str = "spalart-allmaras"
    iterations: int = 1000
    wall: str = "auto"
    residual: float | None = 1e-6

    def __post_init__(self):
        if self.model not in MODELS:
            raise ConfigError(f"model = {quote(self.model)}; expected one of {', '.join(MODELS)}")
        if self.wall not in WALL_TREATMENTS:
            raise ConfigError(f"wall = {quote(self.wall)}; expected one of {', '.join(WALL_TREATMENTS)}")
        for name in ("mach", "reynolds", "velocity", "viscosity", "chord", "depth"):
            value = getattr(self, name)
            if value is not None or name in ("mach", "depth"):
                _positive(name, value)
        _positive("iterations", self.iterations, integer=True)
        if self.residual is not None:
            _positive("residual", self.residual)
        a = self.alpha
        if isinstance(a, bool) or not isinstance(a, (int, float)) or not math.isfinite(a) or abs(a) > 180:
            raise ConfigError(f"alpha = {quote(a)}; expected an angle in degrees from -180 to 180")
        if self.reynolds is not None and self.viscosity is not None:
            raise ConfigError(f"reynolds = {self.reynolds:g} and viscosity = {self.viscosity:g}: expected one of them "
                              "(the other follows from the velocity and the chord)")

    def replace(self, **changes) -> Flow:
        """A copy with ``changes`` (checked as a new Flow)."""
        return dataclasses.replace(self, **changes)

    @property
    def speed(self) -> float:
        """The free-stream speed |U|: ``velocity``, else ``mach * SPEED_OF_SOUND``."""
        return float(self.velocity) if self.velocity is not None else self.mach * SPEED_OF_SOUND

    @property
    def length(self) -> float:
        """The reference length: ``chord``, or 1 while it is not set."""
        return float(self.chord) if self.chord is not None else 1.0

    @property
    def re(self) -> float:
        """The Reynolds number on the reference length."""
        if self.viscosity is not None:
            return self.speed * self.length / self.viscosity
        return float(self.reynolds) if self.reynolds is not None else DEFAULT_REYNOLDS

    @property
    def nu(self) -> float:
        """The kinematic viscosity: ``viscosity``, else ``speed * length / re``.

        Examples
        --------
        >>> f = Flow(reynolds=200, velocity=2.0, chord=0.5)
        >>> f.nu, f.re
        (0.005, 200.0)
        """
        return float(self.viscosity) if self.viscosity is not None else self.speed * self.length / self.re

    @property
    def turbulent(self) -> bool:
        """Whether the model is a RANS model (the walls then need a wall treatment)."""
        return self.model in ("spalart-allmaras", "k-omega-sst")
