"""The layer quads proven by the real OpenFOAM (issue 20 point 7): a layered NACA 0012 written as a polyMesh
folder is read by checkMesh with its layers as hexahedra and a non-orthogonality far below 70 degrees; the same
mesh with ``triangles=True`` is not (the reason the writers carry quads: docs/design/formats.md).

OpenFOAM v1912 is Debian's ``openfoam`` package; ``.ci/run`` installs it and sets AIRFOILMESH_CI=1, and then these
tests fail instead of skipping when it is missing.
"""

from __future__ import annotations

import re

import pytest

import airfoilmesh as am
from airfoilmesh.cases.foamresults import checkmesh_failures
from airfoilmesh.cases.foamrun import run_openfoam
from cases_support import layered_mesh, require_openfoam

#: A first height (chords) whose layer cells stay under checkMesh's aspect-ratio limit of 1000 at the preset's
#: wall spacing (0.02 chords): y+ of about 11 at Re = 6e6.
COARSE_FIRST_HEIGHT = 5e-5


@pytest.fixture(scope="module", autouse=True)
def openfoam():
    require_openfoam()


_HEAD = "FoamFile { version 2.0; format ascii; class dictionary; object %s; }\n"
_SYSTEM = {
    "controlDict": "application checkMesh; startFrom startTime; startTime 0; stopAt endTime; endTime 1; deltaT 1; "
                   "writeControl timeStep; writeInterval 1;\n",
    "fvSchemes": "ddtSchemes {} gradSchemes {} divSchemes {} laplacianSchemes {} interpolationSchemes {} "
                 "snGradSchemes {}\n",
    "fvSolution": "",
}


def checkmesh(mesh, case, **options) -> str:
    """The log of checkMesh (its default checks) on ``mesh`` written as ``case/constant/polyMesh`` by the
    registry's writer, with the least ``system/`` checkMesh needs."""
    am.write(mesh, f"{case}/", **options)
    (case / "system").mkdir()
    for name, text in _SYSTEM.items():
        (case / "system" / name).write_text(_HEAD % name + text)
    run = run_openfoam(case, ["checkMesh"], log="log.checkMesh")
    log = (case / "log.checkMesh").read_text()
    assert run.returncode == 0, log[-2000:]
    return log


def figures(log: str) -> dict[str, float]:
    """The cells by type and the maximum non-orthogonality (degrees) a checkMesh log reports."""
    out = {k: int(v) for k, v in re.findall(r"^\s+(hexahedra|prisms|tetrahedra|polyhedra):\s+(\d+)", log, re.M)}
    out["non_orthogonality"] = float(re.search(r"Mesh non-orthogonality Max: (\S+)", log).group(1))
    return out


def test_a_layered_mesh_of_first_height_5e_5_is_checkmesh_clean_with_hexahedra(tmp_path):
    mesh, _ = layered_mesh(COARSE_FIRST_HEIGHT)
    log = checkmesh(mesh, tmp_path / "case")
    assert checkmesh_failures(log) == [], log[-3000:]
    got = figures(log)
    assert got["hexahedra"] == len(mesh.quads) > 3000
    assert got["prisms"] == mesh.n_elements - 2 * len(mesh.quads)
    assert got["non_orthogonality"] <= 70.0


def test_the_y_plus_1_preset_has_hexahedra_layers_and_low_non_orthogonality(tmp_path):
    mesh, _ = layered_mesh()
    log = checkmesh(mesh, tmp_path / "case")
    got = figures(log)
    assert got["hexahedra"] == len(mesh.quads) > 5000
    assert got["prisms"] == mesh.n_elements - 2 * len(mesh.quads)
    assert got["non_orthogonality"] <= 70.0, log[-3000:]
    # the one check it fails: cells of first height 4.5e-6 against a wall spacing up to 0.02 have an aspect ratio
    # above checkMesh's fixed limit of 1000, as every y+ = 1 mesh at that spacing has (docs/formats.md)
    assert [f for f in checkmesh_failures(log) if not f.startswith(("***High aspect ratio", "checkMesh did not"))] == []


def test_the_same_layers_split_into_triangles_are_severely_non_orthogonal(tmp_path):
    mesh, _ = layered_mesh(COARSE_FIRST_HEIGHT)
    got = figures(checkmesh(mesh, tmp_path / "case", triangles=True))
    assert got["hexahedra"] == 0 and got["prisms"] == mesh.n_elements
    assert got["non_orthogonality"] > 80.0  # the centres of a split quad's two triangles lie along the wall


def test_airfoilmesh_case_of_a_layered_gri_writes_hexahedra_checkmesh_passes(tmp_path, capsys):
    from airfoilmesh.cli import main
    from airfoilmesh.formats.sidecar import write_sidecar

    mesh, curves = layered_mesh(COARSE_FIRST_HEIGHT)
    gri = tmp_path / "layers.gri"
    am.write(mesh, gri)  # the triangles; the sidecar: the curves and the quads
    write_sidecar(gri, curves, mesh.quads)
    flow = ["--model", "laminar", "--reynolds", "200"]
    assert main(["case", str(gri), "-o", str(tmp_path / "case"), *flow]) == 0
    assert main(["case", str(gri), "-o", str(tmp_path / "tri"), "--triangles", *flow]) == 0
    capsys.readouterr()
    for name, hexahedra in (("case", len(mesh.quads)), ("tri", 0)):
        run = run_openfoam(tmp_path / name, ["checkMesh", "-allTopology"], log="log.checkMesh")
        log = (tmp_path / name / "log.checkMesh").read_text()
        assert run.returncode == 0, log[-2000:]
        assert figures(log)["hexahedra"] == hexahedra
        if hexahedra:
            assert checkmesh_failures(log) == [], log[-3000:]
            assert figures(log)["non_orthogonality"] <= 70.0
