"""airfoilmesh: unstructured triangular meshes around single- and multi-element airfoils for 2D CFD."""

__version__ = "0.1.0"

from .errors import ConfigError, GeometryError, GriError, InputError, MeshError
from .gri import read_gri, write_gri
from .mesh import Mesh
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
    "InputError",
    "MeshError",
    "GriError",
    "GeometryError",
    "ConfigError",
]
