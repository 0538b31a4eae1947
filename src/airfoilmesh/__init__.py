"""airfoilmesh: unstructured triangular meshes around single- and multi-element airfoils for 2D CFD.

The public names below are imported on first use (PEP 562), so that ``import airfoilmesh`` and the command
line start without numpy, scipy, Gmsh or matplotlib until a command needs them.
"""

from __future__ import annotations

import importlib
import sys
import types

__version__ = "0.1.0"

from .errors import ConfigError, GeometryError, GriError, InputError, MeshError  # noqa: E402 - light: no numpy

# public name -> the module that defines it
_EXPORTS = {
    "Mesh": ".mesh",
    "read_gri": ".formats.gri",
    "write_gri": ".formats.gri",
    "find_sidecar": ".formats.sidecar",
    "read_sidecar": ".formats.sidecar",
    "write_sidecar": ".formats.sidecar",
    "connectivity": ".topology",
    "Connectivity": ".topology",
    "closure_error": ".verify",
    "verify": ".verify",
    "VerifyReport": ".verify",
    "refine_uniform": ".refine",
    "refine_local": ".refine",
    "refine_marked": ".refine",
    "RefineResult": ".refine",
    "smooth": ".refine.smooth",
    "adapt": ".refine.adapt",
    "AdaptResult": ".refine.adapt",
    "transfer": ".refine.adapt",
    "transfer_nodal": ".refine.adapt",
    "read_indicator": ".refine.adapt",
    "find_history": ".refine.history",
    "read_history": ".refine.history",
    "write_history": ".refine.history",
    "read_parent_map": ".refine.history",
    "write_parent_map": ".refine.history",
    "quality": ".quality",
    "QualityReport": ".quality",
    "generate_preset": ".generate",
    "write_generated": ".generate",
    "MeshSpec": ".generate",
    "AirfoilElement": ".geometry",
    "BoundaryCurve": ".geometry",
    "CircleCurve": ".geometry",
    "naca4": ".geometry",
    "read_coordinates": ".geometry",
    "three_element": ".geometry",
    "curve": ".curving",
    "curve_result": ".curving",
    "CurveResult": ".curving",
    "fit_curves": ".curving",
    "curved_areas": ".highorder",
    "curved_closure": ".highorder",
    "face_quadrature": ".highorder",
    "FaceQuadrature": ".highorder",
    "jacobian_bounds": ".highorder",
    "JacobianBounds": ".highorder",
    "read": ".formats.registry",
    "write": ".formats.registry",
    "partition": ".partition",
    "course_passage": ".geometry.passage",
    "make_passage": ".geometry.passage",
    "read_blade": ".geometry.passage",
    "generate_passage": ".generate.passage",
    "write_passage": ".generate.passage",
    "Walls": ".sizing",
    "project_walls": ".sizing",
    "SizingFunction": ".sizing",
    "refine_size": ".refine.size",
    "refine_size_to": ".refine.size",
    "Partition": ".partition",
    "part_meshes": ".partition",
    "write_partition": ".partition",
}
_SUBPACKAGES = ("cli", "config", "errors", "formats", "generate", "geometry", "mesh", "refine", "study",
                "topology", "bench", "highorder", "curving", "sizing")

__all__ = ["__version__", *_EXPORTS, "InputError", "MeshError", "GriError", "GeometryError", "ConfigError"]


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is not None:
        value = getattr(importlib.import_module(module, __name__), name)
        globals()[name] = value
        return value
    if name in _SUBPACKAGES:
        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS) | set(_SUBPACKAGES))


class _Package(types.ModuleType):
    """The package module, whose functions ``quality`` and ``verify`` keep their names.

    Importing a submodule binds it on its package (``airfoilmesh.quality = <module>``); the modules
    ``quality`` and ``verify`` would then hide the functions of the same name, which are the public API.
    """

    def __setattr__(self, name, value):
        if isinstance(value, types.ModuleType) and name in _EXPORTS:
            return
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
