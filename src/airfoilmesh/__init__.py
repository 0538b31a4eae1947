"""airfoilmesh: unstructured triangular meshes around single- and multi-element airfoils for 2D CFD."""

__version__ = "0.1.0"

from .errors import ConfigError, GeometryError, GriError, InputError, MeshError
from .formats.gri import read_gri, write_gri
from .mesh import Mesh
from .geometry import AirfoilElement, BoundaryCurve, CircleCurve, naca4, read_coordinates, three_element
from .quality import QualityReport, quality
from .refine import RefineResult, refine_local, refine_marked, refine_uniform
from .refine.smooth import smooth
from .topology import Connectivity, connectivity
from .verify import VerifyReport, closure_error, verify

__all__ = [
    "__version__",
    "Mesh",
    "read_gri",
    "write_gri",
    "connectivity",
    "Connectivity",
    "closure_error",
    "verify",
    "VerifyReport",
    "refine_uniform",
    "refine_local",
    "refine_marked",
    "RefineResult",
    "smooth",
    "quality",
    "QualityReport",
    "AirfoilElement",
    "BoundaryCurve",
    "CircleCurve",
    "naca4",
    "read_coordinates",
    "three_element",
    "InputError",
    "MeshError",
    "GriError",
    "GeometryError",
    "ConfigError",
]
