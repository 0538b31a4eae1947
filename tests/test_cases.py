"""Solver cases (issue 21): the flow, the roles of the groups, the OpenFOAM case's files, the case folder, the
``case`` command and ``run --case``, and every bad input (exit 2, one line, nothing written).

The real OpenFOAM runs the cases in tests/test_cases_openfoam.py; SU2's option names are checked in
tests/test_cases_su2.py.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re

import numpy as np
import pytest

from airfoilmesh import Mesh
from airfoilmesh.cases import Flow, assign_roles, is_case, write_case
from airfoilmesh.cases.foamdicts import fields
from airfoilmesh.cases.roles import reference, wall_treatment, wall_yplus
from airfoilmesh.cli import main
from airfoilmesh.config import StudySpec, load_flow, parse_config, parse_flow, preset_config
from airfoilmesh.errors import ConfigError, InputError
from airfoilmesh.formats.gri import write_gri
from airfoilmesh.formats.openfoam import load_polymesh, write_openfoam
from airfoilmesh.formats.sidecar import write_sidecar
from airfoilmesh.geometry.wall_units import skin_friction
from cases_support import one_error_line, passage_mesh, preset_mesh
from conftest import course_file, random_mesh

preset = pytest.fixture(scope="module", name="preset")(preset_mesh)
passage = pytest.fixture(scope="module", name="passage")(passage_mesh)


@pytest.fixture(scope="module")
def preset_file(tmp_path_factory, preset):
    folder = tmp_path_factory.mktemp("preset")
    mesh, curves = preset
    path = write_gri(mesh, folder / "coarse.gri")
    write_sidecar(path, curves)
    return path


def _entries(text: str, name: str) -> dict[str, str]:
    """The ``key value;`` entries of the dictionary ``name { ... }`` in an OpenFOAM file."""
    m = re.search(rf"^\s*{re.escape(name)}\s*\n\s*\{{(.*?)\n\s*\}}", text, flags=re.S | re.M)
    assert m, f"no {name} dictionary"
    return dict(re.findall(r"^\s*(\S+)\s+(.*?);\s*(?://.*)?$", m.group(1), flags=re.M))


# ---------------------------------------------------------------------------------------------------- the flow
def test_flow_defaults_and_derived_values():
    f = Flow()
    assert (f.mach, f.re, f.alpha, f.depth, f.model, f.iterations, f.wall) == (0.15, 1e6, 0.0, 1.0,
                                                                                "spalart-allmaras", 1000, "auto")
    assert f.speed == pytest.approx(0.15 * 340.29) and f.nu == pytest.approx(f.speed / 1e6)
    g = Flow(velocity=2.0, viscosity=1e-3, chord=0.5)  # Re from velocity, viscosity and reference length
    assert g.re == pytest.approx(1000.0) and g.nu == 1e-3


@pytest.mark.parametrize("changes, words", [
    ({"model": "k-epsilon"}, ["model = 'k-epsilon'", "laminar, spalart-allmaras, k-omega-sst"]),
    ({"reynolds": -200.0}, ["reynolds = -200.0", "> 0"]),
    ({"reynolds": 0}, ["reynolds = 0"]),
    ({"reynolds": 1e6, "viscosity": 1e-5}, ["expected one of them"]),
    ({"iterations": 2.5}, ["iterations = 2.5", "whole number"]),
    ({"alpha": float("nan")}, ["alpha = nan"]),
    ({"wall": "log-law"}, ["wall = 'log-law'", "auto, low-re, wall-function"]),
    ({"depth": -1.0}, ["depth = -1.0"]),
])
def test_bad_flow_values_are_config_errors_naming_the_key(changes, words):
    with pytest.raises(ConfigError) as info:
        Flow(**changes)
    for w in words:
        assert w in str(info.value)


def test_the_flow_table_of_a_config(tmp_path):
    f = parse_flow({"model": "laminar", "reynolds": 200, "alpha": 8.0, "iterations": 300, "chord": 1.0})
    assert (f.model, f.re, f.alpha, f.iterations) == ("laminar", 200.0, 8.0, 300)
    for table, words in (({"mach": "fast"}, ["flow.mach = 'fast'", "a number"]),
                         ({"reynold": 1e6}, ["unknown key flow.reynold", "reynolds"]),
                         ({"model": "kepsilon"}, ["flow.model = 'kepsilon'"]),
                         ({"reynolds": -1e6}, ["flow.reynolds = -1000000.0"])):
        with pytest.raises(ConfigError) as info:
            parse_flow(table)
        assert all(w in str(info.value) for w in words), info.value
    path = tmp_path / "flow.toml"
    path.write_text("[flow]\nmodel = 'k-omega-sst'\nalpha = 4\n")
    assert load_flow(path).model == "k-omega-sst"
    path.write_text("[mesh]\nelements = 100\n")
    with pytest.raises(ConfigError, match=r"flow.toml: no \[flow\] table"):
        load_flow(path)


def test_a_run_config_carries_its_flow_table():
    cfg = parse_config("[flow]\nmodel = 'laminar'\nreynolds = 500\n")
    assert cfg.flow.model == "laminar" and cfg.flow.re == 500
    assert preset_config().flow == Flow() and preset_config("passage").flow == Flow()
    with pytest.raises(ConfigError, match="flow.model"):
        parse_config("[passage]\n[flow]\nmodel = 'x'\n")


# ---------------------------------------------------------------------------------------------------- roles
def test_roles_of_the_preset_from_its_sidecar(preset):
    mesh, curves = preset
    roles = assign_roles(mesh, curves=curves)
    assert roles.walls == ("Slat", "Main", "Flap")
    assert roles.farfield == ("Bottom", "Right", "Left", "Top") and not roles.inflow and not roles.periodic
    assert assign_roles(mesh) == roles  # no sidecar: the far field's names
    assert assign_roles(mesh, walls=["Main"]).farfield == ("Bottom", "Right", "Left", "Top", "Slat", "Flap")


def test_a_circular_far_field_with_its_curve_is_no_wall():
    from airfoilmesh.config import preset_config
    from airfoilmesh.generate import generate

    cfg = preset_config("naca0012")
    gen = generate(cfg.elements, cfg.spec)
    assert set(gen.curves) == {"Airfoil", "Farfield"}  # the circle is a curve, to be snapped onto
    roles = assign_roles(gen.mesh, curves=gen.curves)
    assert roles.walls == ("Airfoil",) and roles.farfield == ("Farfield",)
    renamed = gen.mesh.replace(boundaries={"Wing": gen.mesh.boundaries["Airfoil"],
                                           "Outside": gen.mesh.boundaries["Farfield"]})
    curves = {"Wing": gen.curves["Airfoil"], "Outside": gen.curves["Farfield"]}
    assert assign_roles(renamed, curves=curves).walls == ("Wing",)  # by its extent: it spans the whole mesh
    assert reference(gen.mesh, roles.walls, gen.curves).chord == pytest.approx(1.0, abs=1e-6)


def test_roles_of_the_passage(passage):
    mesh, curves = passage
    roles = assign_roles(mesh, curves=curves, alpha=50.0)
    assert roles.walls == ("WallBottom", "WallTop") and not roles.farfield
    assert roles.inflow == ("Inflow",) and roles.outflow == ("Outflow",)
    assert set(roles.periodic) == {"PeriodicBottomInlet", "PeriodicTopInlet", "PeriodicBottomOutlet",
                                   "PeriodicTopOutlet"}
    renamed = Mesh(mesh.nodes, mesh.corners, {("A" if g == "Inflow" else "B" if g == "Outflow" else g): f
                                              for g, f in mesh.boundaries.items()}, list(mesh.periodic))
    r = assign_roles(renamed, curves=curves, alpha=0.0)  # unnamed ends: upstream of the blade is the inflow
    assert (r.inflow, r.outflow) == (("A",), ("B",))
    assert assign_roles(renamed, curves=curves, alpha=180.0).inflow == ("B",)


def test_no_wall_group_and_unknown_walls_are_refused(preset):
    square = Mesh([[0, 0], [1, 0], [0, 1], [1, 1]], [[0, 1, 2], [1, 3, 2]],
                  {"Bottom": [[0, 1]], "Right": [[1, 3]], "Top": [[3, 2]], "Left": [[2, 0]]})
    with pytest.raises(InputError, match="no wall group: the groups Bottom, Right, Top, Left"):
        assign_roles(square)
    with pytest.raises(InputError, match="wall group 'Wing' is not a boundary group"):
        assign_roles(preset[0], walls=["Wing"])
    with pytest.raises(InputError, match="the geometry names group 'Wing'"):
        assign_roles(square, curves={"Wing": None})


def test_reference_is_the_main_element_and_its_quarter_chord(preset, passage):
    mesh, curves = preset
    ref = reference(mesh, ("Slat", "Main", "Flap"), curves)
    assert ref.group == "Main" and ref.chord == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(ref.quarter_chord, [0.25, 0.0], atol=1e-12)
    nodes_only = reference(mesh, ("Slat", "Main", "Flap"))  # no curves: the wall nodes farthest apart
    assert nodes_only.group == "Main" and abs(nodes_only.chord - 1.0) < 2e-3
    blade = reference(passage[0], ("WallBottom", "WallTop"), passage[1])
    assert blade.chord == pytest.approx(23.48587, rel=1e-6)  # |TE - LE|, LE the outline point farthest from TE


def test_skin_friction_is_schlichtings_and_yplus_scales_with_the_first_cell(preset):
    assert skin_friction(1e6) == pytest.approx((2 * 6 - 0.65) ** -2.3)
    mesh, curves = preset
    walls = ("Slat", "Main", "Flap")
    base = wall_yplus(mesh, walls, Flow(reynolds=1e6, chord=1.0))
    assert len(base) == sum(len(mesh.boundaries[w]) for w in walls)
    # the prototype's runs: median 610 at Re 1e6 (OpenFOAM measured 301-479 per patch)
    assert 400 < np.median(base) < 900
    # the same flow on the mesh at half the size (chord 0.5, same Re and Mach): y and nu halve, y+ stays
    half = Mesh(0.5 * mesh.nodes, mesh.corners, dict(mesh.boundaries))
    np.testing.assert_allclose(wall_yplus(half, walls, Flow(reynolds=1e6, chord=0.5)), base, rtol=1e-12)
    # twice the Reynolds number on the same mesh: nu halves, u_tau drops with Cf
    twice = wall_yplus(mesh, walls, Flow(reynolds=2e6, chord=1.0))
    np.testing.assert_allclose(twice, 2 * base * math.sqrt(skin_friction(2e6) / skin_friction(1e6)), rtol=1e-12)
    assert wall_treatment(base) == "wall-function"
    assert wall_treatment(np.array([0.4, 0.8, 3.0])) == "low-re"
    assert wall_treatment(base, "low-re") == "low-re"


def test_yplus_of_a_quad_is_at_its_centre():
    # one quad (two triangles) of height 0.2 on a wall along y = 0: its centre is 0.1 above the wall
    nodes = [[0, 0], [1, 0], [1, 0.2], [0, 0.2]]
    mesh = Mesh(nodes, [[0, 1, 2], [0, 2, 3]], {"Wall": [[0, 1]], "Far": [[1, 2], [2, 3], [3, 0]]}, quads=[[0, 1]])
    tri = Mesh(nodes, [[0, 1, 2], [0, 2, 3]], {"Wall": [[0, 1]], "Far": [[1, 2], [2, 3], [3, 0]]})
    flow = Flow(reynolds=1e6, chord=1.0)
    scale = flow.speed * math.sqrt(skin_friction(1e6) / 2) / flow.nu
    assert wall_yplus(mesh, ["Wall"], flow) == pytest.approx([0.1 * scale])
    assert wall_yplus(tri, ["Wall"], flow) == pytest.approx([0.2 / 3 * scale])


# ------------------------------------------------------------------------------------------- the OpenFOAM case
@pytest.fixture(scope="module")
def airfoil_case(tmp_path_factory, preset):
    mesh, curves = preset
    folder = tmp_path_factory.mktemp("case") / "sa"
    return write_case(mesh, folder, flow=Flow(alpha=8.0, depth=0.1), curves=curves, source="coarse.gri")


def test_boundary_file_types_groups_and_empty_patches(airfoil_case):
    text = (airfoil_case.folder / "constant/polyMesh/boundary").read_text()
    for wall in ("Slat", "Main", "Flap"):
        e = _entries(text, wall)
        assert e["type"] == "wall" and e["inGroups"] == "List<word> 1(wall)"
    for far in ("Bottom", "Right", "Left", "Top"):
        e = _entries(text, far)
        assert e["type"] == "patch" and e["inGroups"] == "List<word> 1(farfield)"
    for side in ("front", "back"):
        assert _entries(text, side)["type"] == "empty"
    pm = load_polymesh(airfoil_case.folder / "constant/polyMesh")
    assert pm.points[:, 2].max() == pytest.approx(0.1)  # extruded by the flow's depth


def test_control_dict_forces_are_set_from_the_flow(airfoil_case):
    text = (airfoil_case.folder / "system/controlDict").read_text()
    e = _entries(text, "forceCoeffs")
    a = math.radians(8.0)
    lift = [float(v) for v in e["liftDir"].strip("()").split()]
    drag = [float(v) for v in e["dragDir"].strip("()").split()]
    np.testing.assert_allclose(lift, [-math.sin(a), math.cos(a), 0], atol=1e-9)
    np.testing.assert_allclose(drag, [math.cos(a), math.sin(a), 0], atol=1e-9)
    assert e["patches"] == "(wall)" and e["CofR"] == "(0.25 0 0)" and e["pitchAxis"] == "(0 0 -1)"
    assert float(e["Aref"]) == pytest.approx(0.1 * 1.0) and float(e["lRef"]) == pytest.approx(1.0)
    assert float(e["magUInf"]) == pytest.approx(0.15 * 340.29)
    assert _entries(text, "yPlus")["type"] == "yPlus"
    assert _entries(text, "residuals")["fields"] == "(U p nuTilda)"
    assert "flux_" not in text  # fluxes are the passage's


def test_residual_none_runs_every_iteration():
    from airfoilmesh.cases.foamdicts import fv_solution

    assert "residualControl" in fv_solution(Flow()) and "1e-06;" in fv_solution(Flow())
    assert "p               0.0001;" in fv_solution(Flow(residual=1e-4))
    assert "residualControl" not in fv_solution(Flow(residual=None))  # simpleFoam runs to endTime
    with pytest.raises(ConfigError, match="residual = 0"):
        Flow(residual=0)


def test_transport_properties_nu_from_reynolds(airfoil_case):
    text = (airfoil_case.folder / "constant/transportProperties").read_text()
    nu = float(re.search(r"^nu\s+(\S+);", text, flags=re.M).group(1))
    assert nu == pytest.approx(0.15 * 340.29 * 1.0 / 1e6)
    turb = (airfoil_case.folder / "constant/turbulenceProperties").read_text()
    assert "RASModel        SpalartAllmaras;" in turb


def test_fields_name_every_patch_group_and_the_free_stream_is_at_alpha(airfoil_case):
    folder = airfoil_case.folder
    assert sorted(p.name for p in (folder / "0").iterdir()) == ["U", "nuTilda", "nut", "p"]
    for name in ("U", "p", "nuTilda", "nut"):
        text = (folder / "0" / name).read_text()
        assert re.findall(r"^    (\w+)$", text, flags=re.M) == ["farfield", "wall", "empty"], name
    u = _entries((folder / "0/U").read_text(), "farfield")
    assert u["type"] == "freestreamVelocity"
    ux, uy, _ = (float(v) for v in u["freestreamValue"].removeprefix("uniform ").strip("()").split())
    assert math.degrees(math.atan2(uy, ux)) == pytest.approx(8.0)
    assert _entries((folder / "0/U").read_text(), "wall")["type"] == "noSlip"
    # y+ ~ 600 on the coarse mesh at Re 1e6: a wall function
    assert airfoil_case.treatment == "wall-function"
    assert _entries((folder / "0/nut").read_text(), "wall")["type"] == "nutUSpaldingWallFunction"
    nut_inf = float(_entries((folder / "0/nut").read_text(), "farfield")["freestreamValue"].split()[1])
    nu = airfoil_case.flow.nu
    assert nut_inf == pytest.approx(3 * nu * 27 / (27 + 7.1 ** 3))  # nuTilda = 3 nu (TMR), nut = nuTilda fv1


def test_low_re_and_sst_walls():
    flow = Flow(model="k-omega-sst", chord=1.0)
    low = fields(flow, ["farfield", "wall", "empty"], "low-re")
    wf = fields(flow, ["farfield", "wall", "empty"], "wall-function")
    assert sorted(low) == ["U", "k", "nut", "omega", "p"]
    assert _entries(low["nut"], "wall")["type"] == "nutLowReWallFunction"
    assert _entries(low["k"], "wall") == {"type": "fixedValue", "value": "uniform 1e-12"}
    assert _entries(wf["k"], "wall")["type"] == "kqRWallFunction"
    assert _entries(wf["omega"], "wall")["type"] == "omegaWallFunction"
    assert sorted(fields(Flow(model="laminar", chord=1.0), ["farfield", "wall", "empty"], "low-re")) == ["U", "p"]


def test_case_json_records_roles_flow_and_yplus(airfoil_case):
    info = json.loads((airfoil_case.folder / "case.json").read_text())
    assert info["format"] == "airfoilmesh-case" and info["solver"] == "openfoam" and info["openfoam"] == "v1912"
    assert info["roles"]["walls"] == ["Slat", "Main", "Flap"] and info["flow"]["alpha"] == 8.0
    assert info["reference"] == {"group": "Main", "chord": pytest.approx(1.0), "moment_point": [0.25, 0.0]}
    assert info["yplus"]["median"] == pytest.approx(float(np.median(airfoil_case.yplus)))
    assert is_case(airfoil_case.folder)
    allrun = airfoil_case.folder / "Allrun"
    assert allrun.stat().st_mode & 0o111 and "/usr/share/openfoam/etc/bashrc" in allrun.read_text()


def test_passage_case_has_inflow_outflow_cyclic_transforms_and_fluxes(passage, tmp_path):
    mesh, curves = passage
    r = write_case(mesh, tmp_path / "p", flow=Flow(model="laminar", reynolds=200, alpha=50.0, velocity=1.0),
                   curves=curves)
    text = (r.folder / "constant/polyMesh/boundary").read_text()
    for a, b, sign in (("PeriodicBottomInlet", "PeriodicTopInlet", 1), ("PeriodicBottomOutlet", "PeriodicTopOutlet",
                                                                         1)):
        ea, eb = _entries(text, a), _entries(text, b)
        assert ea["type"] == eb["type"] == "cyclic" and ea["neighbourPatch"] == b
        assert ea["transform"] == "translational"
        va = np.array([float(v) for v in ea["separationVector"].strip("()").split()])
        vb = np.array([float(v) for v in eb["separationVector"].strip("()").split()])
        np.testing.assert_allclose(va, [0, 18 * sign, 0], atol=1e-9)  # to the neighbour: the pitch upwards
        np.testing.assert_allclose(vb, -va)
    assert _entries(text, "Inflow")["inGroups"] == "List<word> 1(inflow)"
    assert _entries(text, "Outflow")["inGroups"] == "List<word> 1(outflow)"
    cd = (r.folder / "system/controlDict").read_text()
    assert set(re.findall(r"^    flux_(\w+)$", cd, flags=re.M)) == {
        "Inflow", "Outflow", "PeriodicBottomInlet", "PeriodicTopInlet", "PeriodicBottomOutlet", "PeriodicTopOutlet"}
    u = (r.folder / "0/U").read_text()
    assert re.findall(r"^    (\w+)$", u, flags=re.M) == ["inflow", "outflow", "wall", "cyclic", "empty"]
    assert _entries((r.folder / "0/p").read_text(), "outflow")["type"] == "fixedValue"


def test_the_writer_sets_patch_entries_and_refuses_wrong_ones(tmp_path):
    m = random_mesh(60, seed=3)
    path = write_openfoam(m, tmp_path / "c", patches={"Bottom": {"type": "wall"},
                                                      "Top": {"inGroups": ("farfield", "top"), "note": '"x"'}})
    text = (path / "boundary").read_text()
    assert _entries(text, "Bottom") | {"nFaces": 0, "startFace": 0} == {
        "type": "wall", "inGroups": "List<word> 1(wall)", "nFaces": 0, "startFace": 0}
    top = _entries(text, "Top")
    assert (top["type"], top["inGroups"], top["note"]) == ("patch", "List<word> 2(farfield top)", '"x"')
    assert "inGroups" not in _entries(text, "Left")  # not listed: as the writer gives it
    with pytest.raises(InputError, match="patch 'Wing': no such patch"):
        write_openfoam(m, tmp_path / "d", patches={"Wing": {"type": "wall"}})
    with pytest.raises(InputError, match="patch 'front' is empty: its type cannot become wall"):
        write_openfoam(m, tmp_path / "e", patches={"front": {"type": "wall"}})
    assert not (tmp_path / "d").exists() and not (tmp_path / "e").exists()


def test_a_group_named_like_another_roles_patch_group_is_refused(tmp_path):
    mesh = Mesh([[0, 0], [1, 0], [0, 1], [1, 1]], [[0, 1, 2], [1, 3, 2]],
                {"wall": [[0, 1]], "Right": [[1, 3]], "Top": [[3, 2]], "Wing": [[2, 0]]})
    with pytest.raises(InputError, match="'wall' is a farfield group"):
        write_case(mesh, tmp_path / "c", walls=["Wing"])
    assert list(tmp_path.iterdir()) == []


def test_euler_is_for_su2_only(preset, tmp_path):
    with pytest.raises(InputError, match="euler is for --solver su2"):
        write_case(preset[0], tmp_path / "c", flow=Flow(model="euler"), curves=preset[1])
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------------------------- the case folder
def test_an_existing_folder_that_is_no_case_is_refused_unless_forced(preset, tmp_path):
    mesh, curves = preset
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "notes.txt").write_text("mine")
    with pytest.raises(InputError, match="exists and is not an airfoilmesh case"):
        write_case(mesh, folder, curves=curves)
    assert sorted(p.name for p in folder.iterdir()) == ["notes.txt"]
    write_case(mesh, folder, curves=curves, force=True)
    assert (folder / "notes.txt").read_text() == "mine" and is_case(folder)  # the rest of the folder is left


def test_a_case_is_replaced_by_a_new_one(preset, tmp_path):
    mesh, curves = preset
    first = write_case(mesh, tmp_path / "c", flow=Flow(model="k-omega-sst"), curves=curves)
    assert (first.folder / "0/omega").exists()
    (first.folder / "0" / "stale").write_text("x")
    write_case(mesh, tmp_path / "c", flow=Flow(model="laminar"), curves=curves)
    assert sorted(p.name for p in (tmp_path / "c/0").iterdir()) == ["U", "p"]  # 0/ replaced whole
    assert [p.name for p in tmp_path.iterdir()] == ["c"]  # no temporary folder left


def test_a_failing_write_leaves_nothing(preset, tmp_path, monkeypatch):
    from airfoilmesh.cases import foamdicts

    def broken(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(foamdicts, "fv_solution", broken)
    with pytest.raises(RuntimeError, match="disk full"):
        write_case(preset[0], tmp_path / "c", curves=preset[1])
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------------------------------------- the command
def test_case_command_writes_an_openfoam_case(preset_file, tmp_path, capsys):
    out = tmp_path / "lam"
    assert main(["case", str(preset_file), "-o", str(out), "--model", "laminar", "--reynolds", "200",
                 "--alpha", "8", "--iterations", "400"]) == 0
    printed = capsys.readouterr().out
    assert "openfoam case" in printed and "walls Slat, Main, Flap" in printed and f"wrote {out}/Allrun" in printed
    info = json.loads((out / "case.json").read_text())
    assert info["flow"]["model"] == "laminar" and info["flow"]["reynolds"] == 200 and info["flow"]["alpha"] == 8
    assert "endTime         400;" in (out / "system/controlDict").read_text()


def test_case_command_options_win_over_the_config(preset_file, tmp_path, capsys):
    cfg = tmp_path / "flow.toml"
    cfg.write_text("[flow]\nmodel = 'laminar'\nreynolds = 200\nalpha = 4\n")
    out = tmp_path / "c"
    assert main(["case", str(preset_file), "-o", str(out), "--config", str(cfg), "--alpha", "6",
                 "--viscosity", "0.5", "--walls", "Main,Flap"]) == 0
    info = json.loads((out / "case.json").read_text())
    assert info["flow"]["alpha"] == 6 and info["flow"]["model"] == "laminar"
    assert info["flow"]["reynolds"] == pytest.approx(0.15 * 340.29 / 0.5)  # the viscosity replaced reynolds
    assert info["roles"]["walls"] == ["Main", "Flap"] and "Slat" in info["roles"]["farfield"]


@pytest.mark.parametrize("extra, words", [
    (["--model", "k-epsilon"], ["model = 'k-epsilon'", "expected one of"]),
    (["--reynolds", "-200"], ["reynolds = -200.0", "> 0"]),
    (["--walls", "Wing"], ["wall group 'Wing' is not a boundary group"]),
])
def test_case_command_bad_options_exit_2_and_write_nothing(preset_file, tmp_path, capsys, extra, words):
    out = tmp_path / "c"
    assert main(["case", str(preset_file), "-o", str(out), *extra]) == 2
    one_error_line(capsys, *words)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("table, words", [("model = 'k-epsilon'", ["flow.toml: flow.model = 'k-epsilon'"]),
                                          ("reynolds = -6e6", ["flow.toml: flow.reynolds = -6000000.0"])])
def test_case_command_bad_flow_table_exits_2(preset_file, tmp_path, capsys, table, words):
    cfg = tmp_path / "flow.toml"
    cfg.write_text(f"[flow]\n{table}\n")
    assert main(["case", str(preset_file), "-o", str(tmp_path / "c"), "--config", str(cfg)]) == 2
    one_error_line(capsys, *words)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["flow.toml"]


def test_case_command_mesh_without_a_wall_group_exits_2(tmp_path, capsys):
    assert main(["case", str(course_file("test.gri")), "-o", str(tmp_path / "c")]) == 2
    one_error_line(capsys, "test.gri: no wall group", "--walls")
    assert list(tmp_path.iterdir()) == []


def test_case_command_refuses_a_folder_that_is_no_case_unless_forced(preset_file, tmp_path, capsys):
    out = tmp_path / "results"
    out.mkdir()
    (out / "data.csv").write_text("1,2\n")
    assert main(["case", str(preset_file), "-o", str(out)]) == 2
    one_error_line(capsys, "results: the folder exists and is not an airfoilmesh case", "--force")
    assert sorted(p.name for p in out.iterdir()) == ["data.csv"]
    assert main(["case", str(preset_file), "-o", str(out), "--force"]) == 0
    assert (out / "data.csv").exists() and (out / "system/controlDict").exists()
    assert main(["case", str(preset_file), "-o", str(out)]) == 0  # now it is a case: replaced without --force


def test_case_command_reads_any_format(preset, tmp_path, capsys):
    from airfoilmesh.formats.registry import write

    write(preset[0], tmp_path / "coarse.msh")
    assert main(["case", str(tmp_path / "coarse.msh"), "-o", str(tmp_path / "c")]) == 0  # walls from the names
    assert json.loads((tmp_path / "c/case.json").read_text())["roles"]["walls"] == ["Slat", "Main", "Flap"]


# ------------------------------------------------------------------------------------------------ run --case
def test_run_with_case_writes_a_case_beside_each_mesh(tmp_path):
    from airfoilmesh.study import run_study

    cfg = parse_config("[mesh]\nelements = 700\n[flow]\nmodel = 'laminar'\nreynolds = 200\n")
    cfg = dataclasses.replace(cfg, study=StudySpec(uniform_levels=1, order=1, adapt_cycles=0, omega_compare=None))
    result = run_study(cfg, tmp_path, quiet=True, figures=False, case="openfoam")
    assert sorted(result.cases) == ["coarse", "local", "uniform1"]
    for name, case in result.cases.items():
        assert case.folder == tmp_path / f"{name}-openfoam" and is_case(case.folder)
        info = json.loads((case.folder / "case.json").read_text())
        assert info["mesh"] == f"{name}.gri" and info["flow"]["model"] == "laminar"
        n = len(load_polymesh(case.folder / "constant/polyMesh").owner)
        assert n > 0


def test_run_case_refuses_a_folder_in_the_way_before_any_work(tmp_path, capsys):
    (tmp_path / "coarse-openfoam").mkdir()
    (tmp_path / "coarse-openfoam" / "mine.txt").write_text("x")
    assert main(["run", "--case", "openfoam", "-o", str(tmp_path), "--quiet", "--no-figures"]) == 2
    one_error_line(capsys, "coarse-openfoam: the folder exists and is not an airfoilmesh case")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["coarse-openfoam"]


def test_the_passage_study_writes_its_cases_too(tmp_path):
    from airfoilmesh.config import PassageStudySpec
    from airfoilmesh.study.passage import run_passage_study

    cfg = dataclasses.replace(preset_config("passage"), study=PassageStudySpec(0))
    result = run_passage_study(cfg, tmp_path, quiet=True, figures=False, case="su2")
    assert sorted(result.cases) == ["coarse", "refined"]
    for name, case in result.cases.items():
        assert sorted(p.name for p in case.folder.iterdir()) == ["case.json", f"{name}.cfg", f"{name}.su2"]
        assert case.roles.inflow == ("Inflow",) and len(case.roles.periodic) == 4
