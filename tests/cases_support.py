"""What the solver-case tests share: the meshes they write cases of (made once per session) and the check of a
command's one-line error, and the OpenFOAM the tests that run it need."""

from __future__ import annotations

import os
from functools import cache

import pytest


@cache
def _preset():
    from airfoilmesh.generate import generate_preset

    gen = generate_preset()
    return gen.mesh, dict(gen.curves)


@cache
def _passage():
    from airfoilmesh.generate.passage import generate_passage
    from airfoilmesh.geometry.passage import course_passage

    gen = generate_passage(course_passage())
    return gen.mesh, dict(gen.curves)


def preset_mesh():
    """(mesh, curves) of the three-element preset's coarse mesh (1,546 elements); the mesh is immutable."""
    mesh, curves = _preset()
    return mesh, dict(curves)


def passage_mesh():
    """(mesh, curves) of the course passage's coarse periodic mesh (1,259 elements)."""
    mesh, curves = _passage()
    return mesh, dict(curves)


def one_error_line(capsys, *parts) -> str:
    """The one stderr line of a command that failed on bad input, holding each of ``parts``."""
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("airfoilmesh: error: "), err
    for part in parts:
        assert part in lines[0], lines[0]
    return lines[0]


@cache
def _layered(first_height: float | None):
    import dataclasses

    from airfoilmesh.config import preset_config
    from airfoilmesh.generate import generate

    cfg = preset_config("naca0012")
    spec = cfg.spec
    if first_height is not None:
        (name, layers), = spec.boundary_layer
        layers = dataclasses.replace(layers, first_height=first_height, y_plus=None, reynolds=None)
        spec = dataclasses.replace(spec, boundary_layer=((name, layers),))
    gen = generate(cfg.elements, spec)
    return gen.mesh, dict(gen.curves)


def layered_mesh(first_height: float | None = None):
    """(mesh, curves) of the viscous NACA 0012 preset (y+ = 1 at Re = 6e6: a first height of 4.5e-6 chords, about
    18,000 elements of which 7,300 quads), or the same with another ``first_height`` (in chords)."""
    mesh, curves = _layered(first_height)
    return mesh, dict(curves)


def require_openfoam() -> None:
    """Skip the calling test where OpenFOAM is not installed, with how to install it; fail instead in CI
    (AIRFOILMESH_CI set), where .ci/run installs it."""
    from airfoilmesh.cases.foamrun import INSTALL_HINT, openfoam_bashrc

    if openfoam_bashrc() is None:
        if os.environ.get("AIRFOILMESH_CI"):
            pytest.fail("OpenFOAM is missing in CI (AIRFOILMESH_CI is set): .ci/run installs it with apt-get install "
                        "openfoam")
        pytest.skip(f"OpenFOAM not found; to run these tests install it ({INSTALL_HINT})")
