"""The cases proven by the real OpenFOAM (issue 21 point 4): checkMesh on every kind of mesh, simpleFoam on the
coarse three-element airfoil and on the periodic passage, and the turbulent dictionaries read by simpleFoam.

OpenFOAM v1912 is Debian's ``openfoam`` package; ``.ci/run`` installs it and sets AIRFOILMESH_CI=1, and then
these tests fail instead of skipping when it is missing. Each run takes a few seconds (docs/guide/case.md).
"""

from __future__ import annotations

import numpy as np
import pytest

from airfoilmesh.cases import Flow, write_case
from airfoilmesh.cases.foamresults import checkmesh_failures, fluxes, force_coeffs, residuals, solver_log, yplus
from airfoilmesh.cases.foamrun import run_allrun, run_openfoam
from cases_support import layered_mesh, passage_mesh, preset_mesh, require_openfoam


@pytest.fixture(scope="module", autouse=True)
def openfoam():
    require_openfoam()


preset = pytest.fixture(scope="module", name="preset")(preset_mesh)


def _local(preset):
    from airfoilmesh.config import default_spots
    from airfoilmesh.geometry import three_element
    from airfoilmesh.refine import refine_local

    mesh, curves = preset
    spots = [(s.x, s.y, s.r) for s in default_spots(three_element())]
    return refine_local(mesh, spots, omega=0.1, curves=curves).mesh, curves


def _layered():
    """The viscous NACA 0012 preset's layers at a first height of 5e-5 chords: layer cells under checkMesh's
    aspect-ratio limit of 1000 (at y+ = 1 the preset's are above it: tests/test_formats_quads_checkmesh.py)."""
    return layered_mesh(5e-5)


KINDS = ["coarse", "local", "passage", "layered"]


@pytest.fixture(scope="module")
def meshes(preset):
    return {"coarse": lambda: preset, "local": lambda: _local(preset), "passage": passage_mesh, "layered": _layered}


@pytest.mark.parametrize("kind", KINDS)
def test_checkmesh_finds_nothing_wrong(meshes, kind, tmp_path):
    mesh, curves = meshes[kind]()
    case = write_case(mesh, tmp_path / kind, flow=Flow(model="laminar", reynolds=200), curves=curves).folder
    # -allGeometry's determinant, interpolation-weight and volume-ratio checks flag thin layer cells by design
    # (docs/design/formats.md, "Quads in the files"): the layered case runs every other check
    checks = ["-allTopology"] if kind == "layered" else ["-allGeometry", "-allTopology"]
    run = run_openfoam(case, ["checkMesh", *checks], log="log.checkMesh")
    log = (case / "log.checkMesh").read_text()
    assert run.returncode == 0, log[-2000:]
    assert checkmesh_failures(log) == [], log[-3000:]
    assert f"cells:            {mesh.n_elements - len(mesh.quads)}" in log
    if kind == "layered":
        assert f"hexahedra:     {len(mesh.quads)}" in log
    if kind == "passage":
        assert "Coupled point location match" in log and "OK." in log.split("Coupled point location match")[1][:80]


def _run(case):
    r = run_allrun(case)
    assert r.returncode == 0, r.stderr + (case / "log.simpleFoam").read_text()[-3000:]
    assert checkmesh_failures((case / "log.checkMesh").read_text()) == []
    return solver_log(case)


def test_simplefoam_laminar_on_the_coarse_airfoil_converges_with_the_lift_expected(preset, tmp_path):
    mesh, curves = preset
    case = write_case(mesh, tmp_path / "lam", flow=Flow(model="laminar", reynolds=200, alpha=8.0, iterations=500),
                      curves=curves).folder
    log = _run(case)
    assert log.converged and log.iterations < 500  # the prototype: 229 iterations
    res = residuals(case)
    for f in ("Ux", "Uy", "p"):
        assert res[f][-1] < 1e-5 * res[f][0], f  # residuals fall by 5 orders or more
    c = force_coeffs(case)
    cl, cd, cm = c["Cl"][-1], c["Cd"][-1], c["CmPitch"][-1]
    # Re 200, 8 deg on the three-element airfoil: the prototype measured Cl 1.070, Cd 0.4385, Cm -0.2065 (its
    # coarse and once-refined meshes agree to 3 %); positive lift below the inviscid slope, a nose-down flap moment
    assert 0.8 < cl < 1.4 and 0.3 < cd < 0.6 and cm < 0
    assert np.ptp(c["Cl"][-50:]) < 1e-4  # steady
    wall = yplus(case)
    assert set(wall) == {"Slat", "Main", "Flap"} and all(0 < v[2] < 2 for v in wall.values())


def test_simplefoam_laminar_through_the_passage_conserves_mass_through_the_cyclics(tmp_path):
    mesh, curves = passage_mesh()
    flow = Flow(model="laminar", reynolds=200, alpha=50.0, velocity=1.0, iterations=500)
    case = write_case(mesh, tmp_path / "p", flow=flow, curves=curves).folder
    log = _run(case)
    assert log.converged
    res = residuals(case)
    assert all(res[f][-1] < 1e-5 * res[f][0] for f in ("Ux", "Uy", "p"))
    q = fluxes(case)
    inflow, outflow = q["Inflow"], q["Outflow"]
    # pitch x U cos(alpha) x depth 1, to the 8 digits the function objects write
    assert inflow == pytest.approx(-18.0 * np.cos(np.radians(50.0)), rel=1e-7)
    assert abs(inflow + outflow) < 1e-6 * abs(inflow)  # what comes in goes out
    for a, b in (("PeriodicBottomInlet", "PeriodicTopInlet"), ("PeriodicBottomOutlet", "PeriodicTopOutlet")):
        assert abs(q[a] + q[b]) < 1e-6 * abs(q[a])  # a cyclic pair: out of one side, in through the other
        assert abs(q[a]) > 0.1 * abs(inflow)  # and the flow does cross them


@pytest.mark.parametrize("model, wall", [("spalart-allmaras", "wall-function"), ("spalart-allmaras", "low-re"),
                                         ("k-omega-sst", "wall-function"), ("k-omega-sst", "low-re")])
def test_simplefoam_reads_the_turbulent_cases(preset, tmp_path, model, wall):
    mesh, curves = preset
    case = write_case(mesh, tmp_path / "t", flow=Flow(model=model, alpha=8.0, wall=wall, iterations=20),
                      curves=curves).folder
    log = _run(case)
    assert log.iterations == 20
    res = residuals(case)
    assert all(np.isfinite(v).all() for v in res.values()) and res["p"][-1] < res["p"][0]
    assert np.isfinite(force_coeffs(case)["Cl"]).all()
