"""The geometry sidecar: which boundary group of a mesh lies on which curve.

``generate`` writes ``NAME.geom.json`` beside ``NAME.gri``; refinement reads it to snap new boundary nodes onto
the true curves without the user describing the geometry again, and writes a new one beside its output.
Groups not listed (the far field) are straight.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path

from ..errors import GeometryError
from ..geometry import curve_from_dict
from .textio import atomic_write

__all__ = ["sidecar_path", "write_sidecar", "read_sidecar", "find_sidecar", "sidecar_bytes"]

FORMAT = "airfoilmesh-geometry"
VERSION = 1


def sidecar_path(gri_path: str | os.PathLike) -> Path:
    """``coarse.gri`` -> ``coarse.geom.json`` (in the same folder)."""
    p = Path(gri_path)
    return p.with_name(p.stem + ".geom.json")


def sidecar_bytes(curves: Mapping[str, object]) -> bytes:
    """The sidecar JSON of ``curves`` (group name -> BoundaryCurve or CircleCurve)."""
    doc = {"format": FORMAT, "version": VERSION,
           "groups": {name: curve.to_dict() for name, curve in curves.items()}}
    return (json.dumps(doc, indent=1) + "\n").encode()


def write_sidecar(gri_path: str | os.PathLike, curves: Mapping[str, object]) -> Path:
    """Write the sidecar of the mesh at ``gri_path`` atomically; returns its path."""
    return atomic_write(sidecar_path(gri_path), sidecar_bytes(curves))


def read_sidecar(path: str | os.PathLike) -> dict[str, object]:
    """Read a sidecar file: group name -> curve.

    Raises
    ------
    GeometryError
        If the file cannot be read or is not a geometry sidecar.
    """
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
    except OSError as exc:
        raise GeometryError(f"{path}: cannot read the geometry sidecar: {exc.strerror or exc}") from None
    except json.JSONDecodeError as exc:
        raise GeometryError(f"{path}:{exc.lineno}: not valid JSON ({exc.msg}); expected a geometry sidecar") from None
    except UnicodeDecodeError:
        raise GeometryError(f"{path}: not a text file; expected a geometry sidecar (JSON)") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT or not isinstance(doc.get("groups"), dict):
        raise GeometryError(f"{path}: not an airfoilmesh geometry sidecar (expected \"format\": \"{FORMAT}\")")
    try:
        return {str(name): curve_from_dict(d) for name, d in doc["groups"].items()}
    except (KeyError, TypeError, ValueError) as exc:
        raise GeometryError(f"{path}: bad curve in the geometry sidecar: {exc}") from None


def find_sidecar(gri_path: str | os.PathLike) -> dict[str, object] | None:
    """The curves of the sidecar beside ``gri_path``, or None when there is none."""
    p = sidecar_path(gri_path)
    return read_sidecar(p) if p.exists() else None
