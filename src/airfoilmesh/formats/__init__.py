"""Mesh file formats (``.gri``), the geometry sidecar, and exact fast text with atomic writes.

The names are imported on first use (PEP 562): reading a ``.gri`` file must not pay for the sidecar's curves
(scipy).
"""

import importlib

_EXPORTS = {"read_gri": ".gri", "write_gri": ".gri", "gri_bytes": ".gri", "find_sidecar": ".sidecar",
            "read_sidecar": ".sidecar", "write_sidecar": ".sidecar", "sidecar_path": ".sidecar"}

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
