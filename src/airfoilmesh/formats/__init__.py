"""Mesh file formats (``.gri``, Gmsh ``.msh``, SU2, VTK ``.vtu``, OpenFOAM polyMesh) registered by extension
(``read``/``write``), the geometry sidecar, and exact fast text with atomic writes.

The names are imported on first use (PEP 562): reading a ``.gri`` file must not pay for the sidecar's curves
(scipy).
"""

import importlib

_EXPORTS = {"read_gri": ".gri", "write_gri": ".gri", "gri_bytes": ".gri", "find_sidecar": ".sidecar",
            "read_sidecar": ".sidecar", "write_sidecar": ".sidecar", "sidecar_path": ".sidecar",
            "read": ".registry", "write": ".registry", "check_writable": ".registry", "FORMATS": ".registry",
            "FormatError": ".common",
            "read_msh": ".msh", "write_msh": ".msh", "read_su2": ".su2", "write_su2": ".su2",
            "read_vtu": ".vtu", "write_vtu": ".vtu", "read_openfoam": ".openfoam", "write_openfoam": ".openfoam",
            "check_polymesh": ".openfoam"}

__all__ = list(_EXPORTS)


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
