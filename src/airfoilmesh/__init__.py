"""airfoilmesh: unstructured triangular meshes around single- and multi-element airfoils for 2D CFD."""

__version__ = "0.1.0"

from .errors import ConfigError, GeometryError, GriError, InputError, MeshError
from .mesh import Mesh

__all__ = [
    "__version__",
    "Mesh",
    "InputError",
    "MeshError",
    "GriError",
    "GeometryError",
    "ConfigError",
]
