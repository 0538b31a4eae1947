"""Mesh file formats (``.gri``), the geometry sidecar, and exact fast text with atomic writes."""

from .gri import gri_bytes, read_gri, write_gri
from .sidecar import find_sidecar, read_sidecar, sidecar_path, write_sidecar

__all__ = ["read_gri", "write_gri", "gri_bytes", "find_sidecar", "read_sidecar", "write_sidecar", "sidecar_path"]
