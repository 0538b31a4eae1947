"""The text of an OpenFOAM v1912 simpleFoam case's dictionaries: ``system/``, ``constant/`` and the ``0/`` fields.

Every boundary condition names a patch group (``wall``, ``farfield``, ``inflow``, ``outflow``, ``cyclic``,
``empty``), which the case's ``boundary`` file gives each patch. The schemes and solver settings are the ones that
converged on airfoilmesh's meshes; why each was chosen, with the runs that showed it: docs/design/cases.md.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

from .flow import Flow

__all__ = ["foam_file", "control_dict", "fv_schemes", "fv_solution", "transport_properties",
           "turbulence_properties", "fields", "solved_fields", "OPENFOAM_VERSION", "TMR_NUTILDA_RATIO",
           "TURBULENCE_INTENSITY", "VISCOSITY_RATIO"]

#: The release the dictionaries are written for (Debian 12's ``openfoam`` package, the openfoam.com line).
OPENFOAM_VERSION = "v1912"

#: Free-stream nuTilda / nu of Spalart-Allmaras: 3, the NASA TMR's value (naca0012_val_sa.html).
TMR_NUTILDA_RATIO = 3.0
#: k-omega SST free stream: turbulence intensity (k = 1.5 (I U)^2) and eddy viscosity ratio nut / nu.
TURBULENCE_INTENSITY, VISCOSITY_RATIO = 0.001, 1.0

_BANNER = ("/*--------------------------------*- C++ -*----------------------------------*\\\n"
           f"  Written by airfoilmesh for OpenFOAM {OPENFOAM_VERSION} (openfoam.com); see docs/guide/case.md\n"
           "\\*---------------------------------------------------------------------------*/\n")


def foam_file(cls: str, location: str, obj: str, body: str) -> str:
    """A dictionary file: the banner, the ``FoamFile`` header, ``body``, the closing line."""
    head = ["FoamFile", "{", "    version     2.0;", "    format      ascii;", f"    class       {cls};",
            f'    location    "{location}";', f"    object      {obj};", "}", "// " + "* " * 37, "", ""]
    return _BANNER + "\n".join(head) + body.rstrip("\n") + "\n\n// " + "*" * 73 + " //\n"


def _vector(v: Sequence[float]) -> str:
    return "(" + " ".join(f"{0.0 if abs(x) < 1e-15 else x:.10g}" for x in v) + ")"


def _block(name: str, entries: Iterable[str], indent: str = "    ") -> list[str]:
    return [f"{indent}{name}", f"{indent}{{", *(f"{indent}    {e}" for e in entries), f"{indent}}}"]


def solved_fields(flow: Flow) -> list[str]:
    """The fields simpleFoam solves for the flow's model (the residuals it reports)."""
    extra = {"spalart-allmaras": ["nuTilda"], "k-omega-sst": ["k", "omega"]}.get(flow.model, [])
    return ["U", "p", *extra]


# ---------------------------------------------------------------------------------------------- system
def control_dict(flow: Flow, moment_point: Sequence[float], fluxes: Sequence[str] = ()) -> str:
    """``system/controlDict``: simpleFoam for ``flow.iterations`` steps, with forceCoeffs on the wall group (lift
    and drag directions from ``alpha``, moment about ``moment_point``, Aref = depth x chord), yPlus, the
    residuals and, per patch of ``fluxes``, the sum of phi through it."""
    a = math.radians(flow.alpha)
    n = flow.iterations
    body = ["application     simpleFoam;", "startFrom       latestTime;", "startTime       0;",
            "stopAt          endTime;", f"endTime         {n};", "deltaT          1;", "writeControl    timeStep;",
            f"writeInterval   {n};", "purgeWrite      0;", "writeFormat     ascii;", "writePrecision  8;",
            "writeCompression off;", "timeFormat      general;", "timePrecision   6;", "runTimeModifiable true;", "",
            "functions", "{"]
    body += _block("forceCoeffs", [
        "type            forceCoeffs;", 'libs            ("libforces.so");', "writeControl    timeStep;",
        "writeInterval   1;", "log             false;", "patches         (wall);     // the wall group",
        "rho             rhoInf;     // incompressible: p is kinematic", "rhoInf          1;",
        f"liftDir         {_vector((-math.sin(a), math.cos(a), 0.0))};",
        f"dragDir         {_vector((math.cos(a), math.sin(a), 0.0))};",
        f"CofR            {_vector((moment_point[0], moment_point[1], 0.0))};  // quarter chord of the reference",
        "pitchAxis       (0 0 -1);   // CmPitch positive nose up", f"magUInf         {flow.speed:.10g};",
        f"lRef            {flow.length:.10g};", f"Aref            {flow.depth * flow.length:.10g};  // depth x chord"])
    body += _block("yPlus", ["type            yPlus;", 'libs            ("libfieldFunctionObjects.so");',
                             "writeControl    writeTime;"])
    body += _block("residuals", ["type            solverInfo;", 'libs            ("libutilityFunctionObjects.so");',
                                 f"fields          ({' '.join(solved_fields(flow))});"])
    for patch in fluxes:
        body += _block(f"flux_{patch}", [
            "type            surfaceFieldValue;", 'libs            ("libfieldFunctionObjects.so");',
            "writeControl    timeStep;", "writeInterval   1;", "log             false;", "writeFields     false;",
            "regionType      patch;", f"name            {patch};", "operation       sum;", "fields          (phi);"])
    return foam_file("dictionary", "system", "controlDict", "\n".join(body + ["}"]))


def fv_schemes(flow: Flow) -> str:
    """``system/fvSchemes``: second order for U, first order (bounded upwind) for the turbulence variables."""
    turb = [f"div(phi,{f})      bounded Gauss upwind;" for f in solved_fields(flow)[2:]]
    body = _block("ddtSchemes", ["default         steadyState;"], "")
    body += _block("gradSchemes", ["default         Gauss linear;"], "")
    body += _block("divSchemes", ["default         none;", "div(phi,U)      bounded Gauss linearUpwind grad(U);",
                                  *turb, "div((nuEff*dev2(T(grad(U))))) Gauss linear;"], "")
    body += _block("laplacianSchemes", ["default         Gauss linear limited corrected 0.5;"], "")
    body += _block("interpolationSchemes", ["default         linear;"], "")
    body += _block("snGradSchemes", ["default         limited corrected 0.5;"], "")
    body += _block("wallDist", ["method          meshWave;"], "")
    return foam_file("dictionary", "system", "fvSchemes", "\n".join(body))


def fv_solution(flow: Flow) -> str:
    """``system/fvSolution``: GAMG for p, symmetric Gauss-Seidel for the rest, SIMPLEC, stopping once the
    residuals are below ``flow.residual`` (no stop when it is None)."""
    names = "|".join(["U", *solved_fields(flow)[2:]])
    solvers = _block("p", ["solver          GAMG;", "smoother        GaussSeidel;", "tolerance       1e-7;",
                           "relTol          0.05;"])
    solvers += _block(f'"({names})"', ["solver          smoothSolver;", "smoother        symGaussSeidel;",
                                       "nSweeps         2;", "tolerance       1e-8;", "relTol          0.1;"])
    body = ["solvers", "{", *solvers, "}"]
    stop = [] if flow.residual is None else ["residualControl", "{", f"    p               {flow.residual:g};",
                                             f'    "({names})"     {flow.residual:g};', "}"]
    body += _block("SIMPLE", ["nNonOrthogonalCorrectors 0;", "consistent      yes;", *stop], "")
    body += _block("relaxationFactors", ["equations", "{", "    U               0.9;", '    ".*"            0.7;',
                                         "}"], "")
    return foam_file("dictionary", "system", "fvSolution", "\n".join(body))


# -------------------------------------------------------------------------------------------- constant
def transport_properties(flow: Flow) -> str:
    """``constant/transportProperties``: Newtonian, nu = U c / Re."""
    body = ["transportModel  Newtonian;", "",
            f"nu              {flow.nu:.10g};   // U c / Re = {flow.speed:.6g} x {flow.length:.6g} / {flow.re:.6g}"]
    return foam_file("dictionary", "constant", "transportProperties", "\n".join(body))


def turbulence_properties(flow: Flow) -> str:
    """``constant/turbulenceProperties``: laminar, or RAS with the flow's model."""
    model = {"spalart-allmaras": "SpalartAllmaras", "k-omega-sst": "kOmegaSST"}.get(flow.model)
    if model is None:
        body = ["simulationType  laminar;"]
    else:
        body = ["simulationType  RAS;", "", *_block("RAS", [f"RASModel        {model};", "turbulence      on;",
                                                             "printCoeffs     on;"], "")]
    return foam_file("dictionary", "constant", "turbulenceProperties", "\n".join(body))


# ---------------------------------------------------------------------------------------------------- 0/
def _field(name: str, cls: str, dims: str, internal: str, conditions: dict[str, list[str]]) -> str:
    body = [f"dimensions      {dims};", "", f"internalField   {internal};", "", "boundaryField", "{"]
    for group, entries in conditions.items():
        body += _block(group, entries)
    return foam_file(cls, "0", name, "\n".join(body + ["}"]))


def fields(flow: Flow, groups: Iterable[str], treatment: str) -> dict[str, str]:
    """The ``0/`` files (name -> text) of the flow's model, a boundary condition for each patch group of
    ``groups`` (those the mesh has). Walls are no-slip, with the wall functions of ``treatment`` (``"low-re"``
    or ``"wall-function"``); the far field is a free stream at ``alpha``; an inflow a fixed velocity at ``alpha``
    and an outflow a fixed pressure."""
    present = set(groups)
    a = math.radians(flow.alpha)
    u = f"uniform {_vector((flow.speed * math.cos(a), flow.speed * math.sin(a), 0.0))}"

    def conditions(far, inflow, outflow, wall) -> dict[str, list[str]]:
        given = {"farfield": far, "inflow": inflow, "outflow": outflow, "wall": wall, "cyclic": ["type cyclic;"],
                 "empty": ["type empty;"]}
        return {g: given[g] for g in ("farfield", "inflow", "outflow", "wall", "cyclic", "empty") if g in present}

    out = {"U": _field("U", "volVectorField", "[0 1 -1 0 0 0 0]", u, conditions(
        ["type freestreamVelocity;", f"freestreamValue {u};"], ["type fixedValue;", f"value {u};"],
        ["type inletOutlet;", "inletValue uniform (0 0 0);", f"value {u};"], ["type noSlip;"])),
           "p": _field("p", "volScalarField", "[0 2 -2 0 0 0 0]", "uniform 0", conditions(
        ["type freestreamPressure;", "freestreamValue uniform 0;"], ["type zeroGradient;"],
        ["type fixedValue;", "value uniform 0;"], ["type zeroGradient;"]))}

    def scalar(name: str, dims: str, value: float, wall: list[str]) -> str:
        v = f"uniform {value:.10g}"
        return _field(name, "volScalarField", dims, v, conditions(
            ["type freestream;", f"freestreamValue {v};"], ["type fixedValue;", f"value {v};"],
            ["type inletOutlet;", f"inletValue {v};", f"value {v};"], wall))

    low_re = treatment == "low-re"
    nut_wall = ["type nutLowReWallFunction;" if low_re else "type nutUSpaldingWallFunction;", "value uniform 0;"]
    nu = flow.nu
    if flow.model == "spalart-allmaras":
        chi = TMR_NUTILDA_RATIO
        out["nuTilda"] = scalar("nuTilda", "[0 2 -1 0 0 0 0]", chi * nu, ["type fixedValue;", "value uniform 0;"])
        out["nut"] = scalar("nut", "[0 2 -1 0 0 0 0]", chi * nu * chi ** 3 / (chi ** 3 + 7.1 ** 3), nut_wall)
    elif flow.model == "k-omega-sst":
        k = 1.5 * (TURBULENCE_INTENSITY * flow.speed) ** 2
        omega = k / (VISCOSITY_RATIO * nu)
        k_wall = ["type fixedValue;", "value uniform 1e-12;"] if low_re else ["type kqRWallFunction;",
                                                                             f"value uniform {k:.10g};"]
        out["k"] = scalar("k", "[0 2 -2 0 0 0 0]", k, k_wall)
        out["omega"] = scalar("omega", "[0 0 -1 0 0 0 0]", omega, ["type omegaWallFunction;",
                                                                   f"value uniform {omega:.10g};"])
        out["nut"] = scalar("nut", "[0 2 -1 0 0 0 0]", VISCOSITY_RATIO * nu, nut_wall)
    return out
