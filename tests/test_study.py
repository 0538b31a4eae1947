"""`airfoilmesh run`: the whole study end to end on a small config, and its bad input."""

import multiprocessing
import os
import re
import subprocess
import sys
import time

import numpy as np
import pytest
from matplotlib.image import imread

from airfoilmesh import verify
from airfoilmesh.cli import main
from airfoilmesh.formats.gri import read_gri
from test_plot import group_colours, group_extents, readability

SMALL = """
[mesh]
elements = 700
[study]
uniform_levels = 2
omega = 0.1
omega_compare = 0.25
"""


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    folder = tmp_path_factory.mktemp("study")
    cfg = folder / "small.toml"
    cfg.write_text(SMALL)
    out = folder / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")  # a user's file: the study must leave it alone
    assert main(["run", str(cfg), "-o", str(out), "--quiet"]) == 0
    return out


def test_every_file_exists(study):
    names = set(os.listdir(study))
    for mesh in ("coarse", "local", "uniform1", "uniform2"):
        assert {f"{mesh}.gri", f"{mesh}.geom.json", f"quality_{mesh}.png"} <= names
    assert "uniform3.gri" not in names  # two levels asked for
    assert {"coarse.geo", "report.md", "fig01_sampling.png", "fig02_coarse.png", "fig03_coarse_airfoil.png",
            "fig04_omega.png", "fig09_uniform_whole.png", "fig10_uniform_airfoil.png"} <= names
    assert {f"fig{5 + i:02d}_local_{i + 1}.png" for i in range(4)} <= names
    assert {f"fig{11 + i:02d}_uniform_spot_{i + 1}.png" for i in range(4)} <= names
    assert {"coarse_q3.gri", "coarse_q3.geom.json", "local_q3.gri", "local_q3.geom.json", "fig15_curved.png"} <= names
    assert sorted(os.listdir(study / "coarse")) == ["Area.txt", "B2E.txt", "Bn.txt", "I2E.txt", "In.txt"]
    assert (study / "notes.txt").read_text() == "mine"


def test_table_1_matches_the_files_and_every_mesh_verifies(study):
    report = (study / "report.md").read_text()
    rows = re.findall(r"^\| (\w+) \| \[\w+\.gri\]\(\w+\.gri\) \| (\d+) \|", report, re.M)
    assert [r[0] for r in rows] == ["coarse", "local", "uniform1", "uniform2"]
    counts = {}
    for name, n in rows:
        mesh = read_gri(study / f"{name}.gri")
        assert mesh.n_elements == int(n)
        assert verify(mesh).ok
        counts[name] = mesh.n_elements
    assert counts["uniform1"] == 4 * counts["local"] and counts["uniform2"] == 16 * counts["local"]
    assert counts["local"] > counts["coarse"]
    assert abs(counts["coarse"] - 700) <= 0.03 * 700


def test_pngs_are_valid_images(study):
    for name in os.listdir(study):
        if name.endswith(".png"):
            data = (study / name).read_bytes()
            assert data[:8] == b"\x89PNG\r\n\x1a\n", name
            img = imread(study / name)
            assert img.shape[0] >= 300 and img.shape[1] >= 400, (name, img.shape)
            assert len(np.unique(img.reshape(-1, img.shape[-1])[::97], axis=0)) > 2, name


def test_report_links_only_to_files_that_exist(study):
    report = (study / "report.md").read_text()
    links = re.findall(r"\]\(([^)]+)\)", report)
    assert len(links) > 20
    for link in links:
        assert (study / link).exists(), link
    pngs = {n for n in os.listdir(study) if n.endswith(".png")}
    assert pngs == {link for link in links if link.endswith(".png")}  # every figure embedded
    assert "## Time of each step" in report and "```toml" in report and "elements = 700" in report


def test_curved_copies_verify_and_report_their_rows(study):
    """coarse_q3.gri and local_q3.gri: the coarse and local meshes of order 3 on the walls, verified, and their
    rows in the report are the numbers verify gives for the files."""
    from airfoilmesh.formats.sidecar import find_sidecar

    report = (study / "report.md").read_text()
    section = report.split("## Curved meshes (order 3)", 1)[1].split("\n## ", 1)[0]
    for name in ("coarse", "local"):
        straight, curved = read_gri(study / f"{name}.gri"), read_gri(study / f"{name}_q3.gri")
        assert curved.orders == (3, 1) and curved.n_elements == straight.n_elements
        assert np.array_equal(curved.nodes[:straight.n_nodes], straight.nodes)  # the same corners, first
        check = verify(curved, curves=find_sidecar(study / f"{name}_q3.gri"))
        assert check.ok and check.curved.wall is not None and check.curved.wall.ok
        row = re.search(rf"^\| \[{name}_q3\.gri\]\({name}_q3\.gri\) \| (\d+) \| (\d+) \| \d+ \| ([^|]+) \| ([^|]+) "
                        rf"\| ([^|]+) \| ([^|]+) \|.* \| yes \|$", section, re.M)
        assert row, section
        n, high, closure, relative, detj, scaled = row.groups()
        assert (int(n), int(high)) == (curved.n_elements, len(curved.element_groups[0]))
        assert float(closure) == pytest.approx(check.closure_max, rel=0.01)
        assert float(relative) <= 1e-14 and float(scaled) == pytest.approx(check.curved.min_scaled_jacobian, abs=1e-3)
        assert float(detj) == pytest.approx(check.curved.min_detj, rel=1e-3)


@pytest.mark.parametrize("order", [1, 2])
def test_study_order(tmp_path, order):
    cfg = tmp_path / "q.toml"
    cfg.write_text(SMALL + f"order = {order}\n")
    out = tmp_path / "out"
    assert main(["run", str(cfg), "-o", str(out), "--quiet", "--no-figures"]) == 0
    curved = sorted(n for n in os.listdir(out) if "_q" in n)
    if order == 1:
        assert curved == [] and "## Curved meshes" not in (out / "report.md").read_text()
    else:
        assert curved == ["coarse_q2.geom.json", "coarse_q2.gri", "local_q2.geom.json", "local_q2.gri"]
        assert read_gri(out / "local_q2.gri").orders == (2, 1)


def test_rerun_replaces_only_study_files(study, tmp_path):
    before = {n: (study / n).stat().st_mtime_ns for n in os.listdir(study)}
    cfg = tmp_path / "small.toml"
    cfg.write_text(SMALL)
    assert main(["run", str(cfg), "-o", str(study), "--quiet", "--no-figures"]) == 0
    after = set(os.listdir(study))
    assert after == set(before)
    assert (study / "notes.txt").stat().st_mtime_ns == before["notes.txt"]
    assert (study / "coarse.gri").stat().st_mtime_ns > before["coarse.gri"]


def test_bad_config_exit_2_nothing_written(tmp_path, capsys):
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[study]\nomgea = 0.1\n")
    out = tmp_path / "out"
    assert main(["run", str(cfg), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown key study.omgea" in err[0]
    assert not out.exists()


def test_wrong_type_names_key_and_type(tmp_path, capsys):
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[study]\nuniform_levels = 'three'\n")
    assert main(["run", str(cfg), "-o", str(tmp_path / "out")]) == 2
    assert "study.uniform_levels = 'three'; expected an integer" in capsys.readouterr().err


def test_spot_outside_the_mesh(tmp_path, capsys):
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[mesh]\nelements = 700\n[study]\nspots = [{ name = \"nowhere\", x = 500.0, y = 0.0, r = 0.1 }]\n")
    out = tmp_path / "out"
    assert main(["run", str(cfg), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "'nowhere'" in err and "(500, 0)" in err
    assert not out.exists()


# --------------------------------------------------------------------- the seed's numbers (issue 10, part 2)
SEED_TABLE_1 = {"coarse": 1554, "local": 2084, "uniform1": 8336, "uniform2": 33344, "uniform3": 133376}


@pytest.fixture(scope="module")
def seed_study(tmp_path_factory):
    """The default study, as `airfoilmesh run` makes it (figures left out), and its progress lines."""
    import contextlib
    import io

    out = tmp_path_factory.mktemp("seed_study") / "out"
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        assert main(["run", "-o", str(out), "--no-figures"]) == 0
    return out, err.getvalue()


def _counts(folder, names):
    return {name: read_gri(folder / f"{name}.gri").n_elements for name in names}


def test_default_study_reproduces_the_seeds_table_1(seed_study):
    folder, _ = seed_study
    counts = _counts(folder, SEED_TABLE_1)
    for name, theirs in SEED_TABLE_1.items():
        assert abs(counts[name] - theirs) <= 0.03 * theirs, (name, counts[name], theirs)
    assert not (folder / "uniform4.gri").exists()


def test_report_sets_the_seeds_column_beside_ours(seed_study):
    folder, _ = seed_study
    counts = _counts(folder, SEED_TABLE_1)
    report = (folder / "report.md").read_text()
    rows = re.findall(r"^\| (\w+) \| \[\w+\.gri\]\(\w+\.gri\) \| (\d+) \| (\d+) \| ([\d.]+) \(([-+][\d.]+)%\) \|",
                      report, re.M)
    assert [r[0] for r in rows] == list(SEED_TABLE_1)
    for name, ours, theirs, ratio, percent in rows:
        assert int(ours) == counts[name] and int(theirs) == SEED_TABLE_1[name]
        assert float(ratio) == pytest.approx(counts[name] / SEED_TABLE_1[name], abs=5e-4)
        assert float(percent) == pytest.approx(100 * (counts[name] / SEED_TABLE_1[name] - 1), abs=0.05)
    assert f"The coarse mesh has {counts['coarse']:,} elements (asked for 1,554" in report


def test_progress_gives_the_counts_reached(seed_study):
    folder, err = seed_study
    counts = _counts(folder, SEED_TABLE_1)
    lines = err.splitlines()
    expected = [f"coarse mesh with Gmsh: {counts['coarse']:,} elements",
                f"local refinement at 4 spots, omega = 0.1: {counts['local']:,} elements",
                *(f"uniform refinement {k}: {counts[f'uniform{k}']:,} elements" for k in (1, 2, 3)),
                "coarse and local meshes curved to order 3: " + " and ".join(
                    f"{len(read_gri(folder / f'{n}_q3.gri').element_groups[0]):,}" for n in ("coarse", "local"))
                + " elements of order 3",
                "adaptation: 3 cycles at the gaps: " + " -> ".join(
                    f"{read_gri(folder / f'adapt{k}.gri').n_elements:,}" for k in (1, 2, 3)) + " elements"]
    for i, text in enumerate(expected):
        assert f"[{i + 1}/10] {text} " in lines[i], (text, lines[i])
    report = (folder / "report.md").read_text()
    for text in expected:
        assert f"| {text} |" in report  # the time table names the same steps


def test_preset_still_resolves_the_geometry(seed_study):
    """Fewer cells in the spots, but a coarse mesh of good angles and several cells across each gap."""
    from airfoilmesh.formats.sidecar import read_sidecar

    folder, _ = seed_study
    coarse, local = read_gri(folder / "coarse.gri"), read_gri(folder / "local.gri")
    assert _min_angle(coarse) >= 25.0 and _min_angle(local) >= 12.0
    curves = read_sidecar(folder / "coarse.geom.json")
    for one, other in [("Slat", "Main"), ("Main", "Flap")]:
        a, b = _closest_approach(curves[one], curves[other])
        assert 0.02 < np.hypot(*(b - a)) < 0.05  # the preset's gaps: 0.029 and 0.045 chord
        assert _triangles_crossed(coarse, a, b) >= 5, (one, other)
        assert _triangles_crossed(local, a, b) >= 10, (one, other)


def _closest_approach(curve_a, curve_b):
    """The two points, one on each curve, closest to each other (to 1e-4)."""
    from scipy.spatial import cKDTree

    pa, pb = np.asarray(curve_a.sample(1e-4)), np.asarray(curve_b.sample(1e-4))
    d, k = cKDTree(pa).query(pb)
    j = int(np.argmin(d))
    return pa[k[j]], pb[j]


def _min_angle(mesh):
    p = mesh.nodes[mesh.corners]
    e = [p[:, (i + 1) % 3] - p[:, i] for i in range(3)]  # edge i from corner i to corner i+1
    cos = [-(e[i] * e[i - 1]).sum(axis=1) / np.hypot(*e[i].T) / np.hypot(*e[i - 1].T) for i in range(3)]
    return float(np.degrees(np.arccos(np.clip(cos, -1, 1))).min())


def _triangles_crossed(mesh, a, b, samples=4000):
    """Distinct triangles containing points of the segment a-b (strictly inside it)."""
    t = np.linspace(0.0, 1.0, samples)[1:-1, None]
    q = a * (1 - t) + b * t                                  # (S, 2)
    p = mesh.nodes[mesh.corners]                             # (M, 3, 2)
    near = np.hypot(*(p.mean(axis=1) - 0.5 * (a + b)).T) < 0.2
    p = p[near]
    inside = np.ones((len(q), len(p)), dtype=bool)
    for i in range(3):
        d = p[:, (i + 1) % 3] - p[:, i]
        rel = q[:, None, :] - p[None, :, i]
        inside &= d[None, :, 0] * rel[..., 1] - d[None, :, 1] * rel[..., 0] >= 0
    return int(inside.any(axis=0).sum())


def _spot_rows(report):
    """The smoothing table of the report: label -> (elements, max aspect, mean aspect, smallest angle)."""
    section = report.split("## Smoothing at", 1)[1].split("\n## ", 1)[0]
    rows = re.findall(r"^\| (coarse|ω = [^|]+?) \| (\d+) \| ([\d.]+) \| ([\d.]+) \| ([\d.]+)° \|$", section, re.M)
    return {r[0]: (int(r[1]), float(r[2]), float(r[3]), float(r[4])) for r in rows}, section


def _in_spot(mesh, x, y, r):
    """Aspect ratio R / 2r and smallest angle (degrees) of the elements whose centroid is within r of (x, y),
    computed here from edge lengths (circumradius abc / 4A, inradius A / s), apart from the package."""
    p = mesh.nodes[mesh.corners]
    inside = np.hypot(*(p.mean(axis=1) - (x, y)).T) < r
    p = p[inside]
    a, b, c = (np.hypot(*(p[:, (i + 1) % 3] - p[:, (i + 2) % 3]).T) for i in range(3))
    s = (a + b + c) / 2
    area = np.sqrt(s * (s - a) * (s - b) * (s - c))
    aspect = (a * b * c / (4 * area)) / (2 * area / s)
    angles = np.degrees(np.arccos(np.clip([(b**2 + c**2 - a**2) / (2 * b * c), (a**2 + c**2 - b**2) / (2 * a * c),
                                           (a**2 + b**2 - c**2) / (2 * a * b)], -1, 1)))
    return int(inside.sum()), aspect, float(angles.min())


def test_fig04_numbers_come_from_the_meshes(seed_study):
    from airfoilmesh import refine_local
    from airfoilmesh.formats.sidecar import read_sidecar

    folder, _ = seed_study
    rows, _ = _spot_rows((folder / "report.md").read_text())
    assert list(rows) == ["coarse", "ω = 0 (not smoothed)", "ω = 0.25", "ω = 0.1"]
    coarse = read_gri(folder / "coarse.gri")
    curves = read_sidecar(folder / "coarse.geom.json")
    spots = [(-0.19, -0.10, 0.04), (-0.013084795571100816, 0.007357643635104605, 0.06), (1.02, -0.01, 0.06),
             (1.2665769467591625, -0.12565456543517486, 0.04)]
    meshes = {"coarse": coarse, "ω = 0.1": read_gri(folder / "local.gri"),
              "ω = 0.25": refine_local(coarse, spots, omega=0.25, curves=curves).mesh,
              "ω = 0 (not smoothed)": refine_local(coarse, spots, omega=0.0, curves=curves).mesh}
    for label, mesh in meshes.items():
        n, aspect, smallest = _in_spot(mesh, *spots[0])
        assert rows[label][0] == n
        assert rows[label][1] == pytest.approx(aspect.max(), abs=6e-4), label
        assert rows[label][2] == pytest.approx(aspect.mean(), abs=6e-4), label
        assert rows[label][3] == pytest.approx(smallest, abs=6e-3), label
    assert rows["ω = 0.1"][0] > 2 * rows["coarse"][0]  # the spot was refined


def test_fig04_verdict_follows_the_numbers(seed_study):
    folder, _ = seed_study
    rows, section = _spot_rows((folder / "report.md").read_text())
    big, small = rows["ω = 0.25"], rows["ω = 0.1"]
    assert "highly anisotropic" in section  # the seed's claim is quoted
    marked = big[1] > 1.25 * small[1] or big[3] < small[3] - 5.0
    if marked:
        assert "ω = 0.25 is markedly more anisotropic than ω = 0.1" in section
    else:
        assert "ω = 0.25 is not markedly more anisotropic than ω = 0.1" in section
        assert "differs from the seed's" in section
    assert f"{big[1]:.3f} against {small[1]:.3f}" in section
    assert f"{big[3]:.2f}° against {small[3]:.2f}°" in section


def test_spot_quality_of_two_known_triangles():
    from airfoilmesh.config import Spot
    from airfoilmesh.mesh import Mesh
    from airfoilmesh.study.seed import spot_quality

    # a right isosceles triangle (centroid (1/3, 1/3)) and an equilateral one far from it
    h = np.sqrt(3) / 2
    nodes = np.array([[0, 0], [1, 0], [0, 1], [10, 0], [11, 0], [10.5, h]], dtype=float)
    mesh = Mesh(nodes, np.array([[0, 1, 2], [3, 4, 5]]), {})
    q = spot_quality(mesh, Spot("corner", 0.3, 0.3, 0.5), "test")
    assert q.elements == 1 and q.label == "test"
    assert q.max_aspect_ratio == pytest.approx(1 / (2 * (2 - np.sqrt(2)) / np.sqrt(2)), rel=1e-12)  # 1.2071
    assert q.min_angle == pytest.approx(45.0, rel=1e-12)
    both = spot_quality(mesh, Spot("all", 5.0, 0.3, 6.0), "test")
    assert both.elements == 2 and both.min_angle == pytest.approx(45.0, rel=1e-12)
    assert both.mean_aspect_ratio == pytest.approx((q.max_aspect_ratio + 1.0) / 2, rel=1e-12)
    from airfoilmesh.errors import InputError

    with pytest.raises(InputError, match="'nowhere' contains no element"):
        spot_quality(mesh, Spot("nowhere", 50.0, 50.0, 0.1), "test")


# ------------------------------------------------------------------------ a circle gets default spots
CIRCLE = """
[farfield]
half_width = 20.0
[mesh]
elements = 1500
[[element]]
name = "Cylinder"
circle = { center = [0.0, 0.0], radius = 0.5 }
[study]
uniform_levels = 1
"""


def test_circle_gets_default_spots_front_and_back(tmp_path, capsys):
    cfg = tmp_path / "circle.toml"
    cfg.write_text(CIRCLE)
    out = tmp_path / "out"
    assert main(["run", str(cfg), "-o", str(out), "--no-figures"]) == 0
    lines = [line for line in capsys.readouterr().err.splitlines() if "] adaptation:" in line]
    assert len(lines) == 1 and "] adaptation: 3 cycles at the front and back: " in lines[0]  # no gap on one body
    report = (out / "report.md").read_text()
    assert "## Adaptation: 3 cycles at the front and back" in report and "the gaps" not in report
    assert "| Cylinder front | -0.5 | 0 | 0.04 |" in report and "| Cylinder back | 0.5 | 0 | 0.04 |" in report
    coarse, local = read_gri(out / "coarse.gri"), read_gri(out / "local.gri")
    assert local.n_elements > coarse.n_elements and verify(local).ok
    # the old nodes stay where they were; the new ones are made near the two spots only
    np.testing.assert_array_equal(local.nodes[:coarse.n_nodes], coarse.nodes)
    new = local.nodes[coarse.n_nodes:]
    to_spot = np.minimum(np.hypot(new[:, 0] + 0.5, new[:, 1]), np.hypot(new[:, 0] - 0.5, new[:, 1]))
    assert len(new) > 0 and to_spot.max() < 0.2
    assert (to_spot < 0.1).sum() > 0 and (np.hypot(new[:, 0] + 0.5, new[:, 1]) < 0.1).any()
    assert "not set beside it" in report  # not the seed's geometry: no seed column


def test_default_spots_of_a_circle_and_of_a_mix():
    from airfoilmesh.config import default_spots
    from airfoilmesh.geometry import AirfoilElement, three_element

    circle = AirfoilElement.circle("Cyl", (2.0, 1.0), 0.25)
    spots = default_spots([circle])
    assert [(s.name, s.x, s.y, s.r) for s in spots] == [("Cyl front", 1.75, 1.0, pytest.approx(0.02)),
                                                        ("Cyl back", 2.25, 1.0, pytest.approx(0.02))]
    main_element = three_element()[1]  # chord 1, leading edge (0, 0), trailing edge (1, 0)
    spots = default_spots([main_element, AirfoilElement.circle("Cyl", (1.5, 0.0), 0.2)])
    assert [s.name for s in spots] == ["Main leading edge", "Main-Cyl gap", "Cyl back"]
    assert (spots[1].x, spots[1].y, spots[1].r) == (pytest.approx(1.15), pytest.approx(0.0), pytest.approx(0.06))
    assert (spots[2].x, spots[2].y) == (pytest.approx(1.7), pytest.approx(0.0))


# --------------------------------------------------------------------------------------------- figures
# What the study's figures show, built from the study's own files (``path=None`` returns a figure
# unsaved), and the worker processes that draw them.

TWO = """
[mesh]
elements = 700
[[element]]
name = "Front"
naca = "2412"
chord = 1.0
leading_edge = [0.0, 0.0]
angle = 0.0
[[element]]
name = "Rear"
naca = "0012"
chord = 0.35
leading_edge = [1.04, -0.04]
angle = 20.0
[study]
uniform_levels = 2
omega_compare = false
"""

FAR_FIELD = {"Bottom", "Right", "Top", "Left"}


@pytest.fixture(scope="module")
def two_element(tmp_path_factory):
    """The study of a two-element airfoil (three default spots, no omega comparison), run in a fresh process
    that reports whether it imported matplotlib itself."""
    folder = tmp_path_factory.mktemp("two")
    (folder / "two.toml").write_text(TWO)
    code = ("import sys; from airfoilmesh.config import load_config; from airfoilmesh.study import run_study; "
            f"run_study(load_config({str(folder / 'two.toml')!r}), {str(folder / 'out')!r}, quiet=True); "
            "print('matplotlib' in sys.modules)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "False", "the study's own process imported matplotlib"
    return folder / "out"


def study_figures(folder, config_text):
    """(task, Figure) of every figure of the study in ``folder``, rebuilt from the files it wrote."""
    from airfoilmesh.config import default_spots, parse_config
    from airfoilmesh.curving import curve
    from airfoilmesh.formats.sidecar import find_sidecar
    from airfoilmesh.mesh_quality import quality
    from airfoilmesh.refine import refine_local
    from airfoilmesh.study import plot, seed
    from airfoilmesh.study.adaptation import run_adaptation

    cfg = parse_config(config_text)
    levels = cfg.study.uniform_levels
    names = ["coarse", "local"] + [f"uniform{k}" for k in range(1, levels + 1)]
    meshes = {n: read_gri(folder / f"{n}.gri") for n in names}
    spots = cfg.study.spots or default_spots(cfg.elements)
    curves = find_sidecar(folder / "coarse.gri")
    compare = None
    if cfg.study.omega_compare is not None:
        compare = refine_local(meshes["coarse"], [(s.x, s.y, s.r) for s in spots], omega=cfg.study.omega_compare,
                               curves=curves).mesh
    curved = curve(meshes["coarse"], cfg.study.order, curves=curves) if cfg.study.order > 1 else None
    adaptation = None
    if cfg.study.adapt_cycles:
        adaptation = run_adaptation(meshes["coarse"], curves, cfg.elements, cfg.study.adapt_cycles,
                                    omega=cfg.study.omega)
    tasks = seed._figure_tasks(cfg, curves, meshes, compare, spots, cfg.study, levels,
                               {n: quality(m) for n, m in meshes.items()}, curved=curved, adaptation=adaptation)
    return cfg, spots, [(t, getattr(plot, t.function)(path=None, **t.kwargs)) for t in tasks]


@pytest.fixture(scope="module")
def small_figures(study):
    """The figures of the small three-element study (every kind the study draws), rebuilt unsaved."""
    return study_figures(study, SMALL)


def test_figures_are_numbered_without_holes(two_element):
    pngs = sorted(n for n in os.listdir(two_element) if n.startswith("fig"))
    assert pngs == ["fig01_sampling.png", "fig02_coarse.png", "fig03_coarse_airfoil.png", "fig04_local_1.png",
                    "fig05_local_2.png", "fig06_local_3.png", "fig07_uniform_whole.png",
                    "fig08_uniform_airfoil.png", "fig09_uniform_spot_1.png", "fig10_uniform_spot_2.png",
                    "fig11_uniform_spot_3.png", "fig12_curved.png", "fig13_adaptation.png"]
    report = (two_element / "report.md").read_text()
    assert re.findall(r"\]\((fig\d\d_\w+\.png)\)", report) == pngs  # embedded in that order


def test_figures_name_the_elements_shown(two_element, small_figures):
    _, _, figures = study_figures(two_element, TWO)
    by_file = {t.file: (t, fig) for t, fig in figures}
    task, fig = by_file["fig08_uniform_airfoil.png"]
    assert fig.texts[0].get_text() == "Uniform refinement near Front and Rear"
    assert "Front and Rear" in task.caption
    for t, fig in figures:
        words = " ".join([t.caption] + [x.get_text() for x in fig.texts] + [ax.get_title() for ax in fig.axes])
        assert not re.search(r"slat|flap", words, re.I), (t.file, words)
    _, _, preset = small_figures
    (fig10,) = [fig for t, fig in preset if t.file == "fig10_uniform_airfoil.png"]
    assert fig10.texts[0].get_text() == "Uniform refinement near Slat, Main and Flap"


def test_figure_titles_do_not_repeat_counts(small_figures):
    _, _, figures = small_figures
    for task, fig in figures:
        heading = " ".join(t.get_text() for t in fig.texts)
        for ax in fig.axes:
            numbers = [n.replace(",", "") for n in re.findall(r"\d[\d,]{2,}", heading + " " + ax.get_title())]
            assert len(numbers) == len(set(numbers)), (task.file, heading, ax.get_title())


def test_figures_draw_the_window_and_legend_the_groups_in_view(two_element):
    from airfoilmesh.study import plot

    _, spots, figures = study_figures(two_element, TWO)
    by_file = {t.file: (t, fig) for t, fig in figures}
    far_field = ["Bottom", "Right", "Left", "Top"]  # generate's order; the elements too small to see there
    _, fig = by_file["fig07_uniform_whole.png"]
    assert [t.get_text() for t in fig.legends[0].get_texts()] == far_field
    for i, spot in enumerate(spots, 1):
        window = (spot.x - 2.5 * spot.r, spot.x + 2.5 * spot.r, spot.y - 1.875 * spot.r, spot.y + 1.875 * spot.r)
        for name in (f"fig{3 + i:02d}_local_{i}.png", f"fig{8 + i:02d}_uniform_spot_{i}.png"):
            task, fig = by_file[name]
            (legend,) = fig.legends
            entries = [t.get_text() for t in legend.get_texts()]
            assert entries[-1] == "refinement circle" and entries[:-1], (name, entries)
            assert not FAR_FIELD & set(entries), (name, entries)
            for ax, mesh in zip(fig.axes, task.kwargs["meshes"]):
                assert ax.get_xlim() + ax.get_ylim() == pytest.approx(window)
                (edges,) = [c for c in ax.collections if c.get_gid() == "mesh-edges"]
                assert len(edges.get_segments()) == len(plot.visible_edges(mesh, window)) > 10  # not a bare window
    _, fig = by_file["fig03_coarse_airfoil.png"]
    assert [t.get_text() for t in fig.axes[0].get_legend().get_texts()] == ["Front", "Rear"]


# What each figure shows, read from its artists (issue 19): edges readable at every level, one colour per
# element, the refinement circles, the omega comparison's aspect ratios, legends of what is visible.
def mesh_axes(fig):
    """The visible axes of a figure that draw a mesh's edges."""
    return [ax for ax in fig.axes if ax.get_visible() and any(c.get_gid() == "mesh-edges" for c in ax.collections)]


def test_edges_are_readable_in_every_figure(small_figures):
    """In every panel the median edge is at least 3 times longer on screen than it is wide: at uniform level 2
    the slat-main gap is no black blob, level 3 of the airfoil close-up no grey moire."""
    _, _, figures = small_figures
    checked = 0
    for task, fig in figures:
        for k, ax in enumerate(mesh_axes(fig)):
            assert readability(ax) >= 3.0, (task.file, k)
            checked += 1
    assert checked >= 30


def test_one_colour_per_element_in_every_figure(small_figures):
    """Slat, Main and Flap (and each far-field side) keep their colour in every figure, the sampling figure
    (which draws no far field) included."""
    _, _, figures = small_figures
    seen: dict[str, set] = {}
    for _, fig in figures:
        for name, colour in group_colours(fig).items():
            seen.setdefault(name, set()).add(colour)
    assert {"Slat", "Main", "Flap", "Bottom", "Right", "Left", "Top"} <= set(seen)
    assert all(len(c) == 1 for c in seen.values()), seen
    assert len({next(iter(c)) for c in seen.values()}) == len(seen)  # and different groups differ
    sampling = group_colours(figures[0][1])
    assert set(sampling) == {"Slat", "Main", "Flap"}


def test_local_figures_draw_the_refinement_circles(small_figures):
    from matplotlib.patches import Circle

    _, spots, figures = small_figures
    circles = np.array(sorted((s.x, s.y, s.r) for s in spots))
    local = [f"local_{i}" for i in range(1, len(spots) + 1)] + [f"uniform_spot_{i}" for i in range(1, len(spots) + 1)]
    with_circles = 0
    for task, fig in figures:
        name = task.file[6:-4]
        for ax in mesh_axes(fig):
            drawn = np.array(sorted((*p.center, p.radius) for p in ax.patches if isinstance(p, Circle)))
            if name in local or name == "omega":
                np.testing.assert_allclose(drawn, circles, err_msg=task.file)
                with_circles += 1
            else:
                assert len(drawn) == 0, task.file
    assert with_circles == 2 + 4 * len(spots)


def test_omega_figure_colours_the_elements_by_aspect_ratio(small_figures):
    """fig04: both panels' elements coloured by their aspect ratio on one scale with a colour bar, and a caption
    that says what differs (the numbers of the report's smoothing table)."""
    from airfoilmesh.mesh_quality import aspect_ratios
    from airfoilmesh.study.seed import spot_quality

    _, spots, figures = small_figures
    ((task, fig),) = [(t, f) for t, f in figures if t.file == "fig04_omega.png"]
    panels = mesh_axes(fig)
    assert len(panels) == 2
    limits = []
    for ax, mesh in zip(panels, task.kwargs["meshes"]):
        (pc,) = [c for c in ax.collections if c.get_gid() == "element-values"]
        ids = pc.element_ids
        assert len(ids) > 50
        np.testing.assert_allclose(pc.get_array(), aspect_ratios(mesh.nodes, mesh.corners)[ids])
        limits.append(pc.get_clim())
    assert limits[0] == limits[1]  # one scale
    bar = [ax for ax in fig.axes if ax.get_ylabel() == "aspect ratio R / 2r"]
    assert len(bar) == 1
    big, small = (spot_quality(m, spots[0], "") for m in task.kwargs["meshes"])
    assert f"{big.max_aspect_ratio:.3f} with ω = 0.25 against {small.max_aspect_ratio:.3f} with ω = 0.1" in task.caption


def test_legends_list_only_what_is_visible(small_figures):
    """A group is drawn and listed only where its part in the window spans a few points (fig02, the whole mesh:
    the far field only, the airfoil a few pixels wide); every group listed is drawn."""
    from airfoilmesh.study.draw import MIN_GROUP_EXTENT

    _, _, figures = small_figures
    for task, fig in figures[1:]:
        legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
        listed = {t.get_text() for leg in legends for t in leg.get_texts()} - {"refinement circle"}
        drawn = set()
        for ax in mesh_axes(fig):
            for name, extent in group_extents(ax).items():
                assert extent >= MIN_GROUP_EXTENT * fig.dpi / 72 - 1.0, (task.file, name, extent)
                drawn.add(name)
        assert listed == drawn, task.file
    by_file = {t.file: fig for t, fig in figures}
    assert {t.get_text() for t in by_file["fig02_coarse.png"].axes[0].get_legend().get_texts()} == set(FAR_FIELD)
    assert [t.get_text() for t in by_file["fig03_coarse_airfoil.png"].axes[0].get_legend().get_texts()] == [
        "Slat", "Main", "Flap"]


def test_where_the_indicator_peaks_in_words():
    from airfoilmesh.geometry import AirfoilElement, three_element
    from airfoilmesh.study.adaptation import centre_sites

    assert centre_sites(three_element()) == "the gaps"
    assert centre_sites(three_element()[1:2]) == "the leading and trailing edges"
    assert centre_sites([AirfoilElement.circle("Cyl", (0.0, 0.0), 0.5)]) == "the front and back"


def test_report_times_the_figures_step(two_element):
    report = (two_element / "report.md").read_text()
    assert re.search(r"^\| figures \| \d+\.\d\d \|$", report, re.M)


def _hang(path):  # a figure that never finishes
    time.sleep(600)


def _crash(path):  # a worker process that dies
    os._exit(3)


class _Unpicklable(Exception):
    def __init__(self, a, b):
        super().__init__(f"{a} and {b}")


def _raise_unpicklable(path):
    raise _Unpicklable("one", "two")


def test_worker_errors_come_back_and_never_hang(tmp_path):
    from airfoilmesh import InputError, Mesh
    from airfoilmesh.study import runner

    tiny = Mesh([[0, 0], [1, 0], [0, 1]], [[0, 1, 2]], {"Wall": [[0, 1], [1, 2], [2, 0]]})
    ok = runner.FigureTask("ok.png", "", "mesh_figure", {"mesh": tiny})
    with runner.FigurePool(2) as pool:
        bad = runner.FigureTask("bad.png", "", "mesh_figure", {"mesh": tiny, "window": (1, 0, 0, 1)})
        with pytest.raises(InputError, match="x0"):
            pool.draw([ok, bad], tmp_path, timeout=120)
        with pytest.raises(RuntimeError, match="nowhere.png: .*no attribute 'nowhere'"):
            pool.draw([runner.FigureTask("nowhere.png", "", "nowhere", {})], tmp_path, timeout=120)
        with pytest.raises(RuntimeError, match="odd.png: _Unpicklable: one and two"):
            pool.draw([runner.FigureTask("odd.png", "", "_raise_unpicklable", {}, module=__name__)], tmp_path,
                      timeout=120)
        assert pool.draw([ok], tmp_path, timeout=120) == [(tmp_path / "ok.png", "")]
    assert imread(tmp_path / "ok.png").shape[1] == 1200
    start = time.monotonic()
    with pytest.raises(TimeoutError, match="hang.png not drawn within 3 s"):
        with runner.FigurePool(1) as pool:
            pool.draw([runner.FigureTask("hang.png", "", "_hang", {}, module=__name__)], tmp_path, timeout=3)
    with pytest.raises(RuntimeError, match="worker process died"):
        with runner.FigurePool(1) as pool:
            pool.draw([runner.FigureTask("crash.png", "", "_crash", {}, module=__name__)], tmp_path, timeout=120)
    assert time.monotonic() - start < 60
    assert multiprocessing.active_children() == []  # the hung worker was ended, not left behind
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ok.png"]


# ------------------------------------------------------------------ the adaptation example (issue 13, part 7)
def _adapt_rows(report):
    """The report's rows of the adaptation cycles: (cycle, file name, elements, marked, refined, share, min angle,
    verified)."""
    section = report.split("## Adaptation: ", 1)[1].split("\n## ", 1)[0]
    rows = re.findall(r"^\| \[(adapt\d)\.gri\]\(adapt\d\.gri\) \| (\d) \| (\d+) \| (\d+) \| (\d+) \(([\d.]+)%\) \| "
                      r"([\d.]+)° \|.*\| (yes|NO) \|$", section, re.M)
    return [(k, name, *rest) for name, k, *rest in rows]


def test_adaptation_files_chain_cycle_to_cycle(study):
    """adapt1..3.gri verify (wall nodes on the curves), each with its history (read back against its mesh: the
    fingerprint holds) and a parent map into the previous mesh that agrees with the history."""
    from airfoilmesh.formats.sidecar import find_sidecar
    from airfoilmesh.refine import read_history, read_parent_map

    previous = read_gri(study / "coarse.gri")
    first = previous.n_elements
    for k in (1, 2, 3):
        path = study / f"adapt{k}.gri"
        mesh = read_gri(path)
        check = verify(mesh, curves=find_sidecar(path))
        assert check.ok and check.wall is not None and check.wall.ok
        history = read_history(study / f"adapt{k}.history", mesh, path)
        assert history.cycles == k and history.previous_elements == previous.n_elements
        assert history.first_elements == first and history.n_families > 0
        parents = read_parent_map(study / f"adapt{k}.parents.txt")
        assert len(parents) == mesh.n_elements > previous.n_elements
        assert np.array_equal(parents.parent, history.parent)
        assert parents.parent.min() == 0 and parents.parent.max() == previous.n_elements - 1
        previous = mesh


def test_adaptation_is_what_the_adapt_command_makes(study, tmp_path):
    """The study is a script of public calls: the documented indicator, written to a file, fed to `airfoilmesh
    adapt` with the study's fraction, gives byte for byte the study's mesh, history and parent map, cycle after
    cycle (each cycle reading the history beside the study's previous mesh)."""
    from airfoilmesh.config import preset_config
    from airfoilmesh.study.adaptation import FRACTION, WIDTH, gap_centres, gap_indicator

    elements = preset_config().elements
    centres = gap_centres(elements)
    assert [c.name for c in centres] == ["Slat-Main gap", "Main-Flap gap"]
    s = WIDTH * max(float(np.ptp(e.points[:, 0])) for e in elements)
    source = study / "coarse.gri"
    for k in (1, 2, 3):
        mesh = read_gri(source)
        p = mesh.nodes[mesh.corners]
        centroid = p.mean(axis=1)
        u, v = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
        area = 0.5 * np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
        expected = np.sqrt(area) * sum(np.exp(-((centroid - (c.x, c.y)) ** 2).sum(axis=1) / s**2) for c in centres)
        values = gap_indicator(mesh, centres, s)
        assert values == pytest.approx(expected, rel=1e-12)
        np.save(tmp_path / f"ind{k}.npy", values)
        out = tmp_path / f"adapt{k}.gri"
        assert main(["adapt", str(source), "--indicator", str(tmp_path / f"ind{k}.npy"), "--fraction", str(FRACTION),
                     "-o", str(out)]) == 0
        for suffix in (".gri", ".history", ".parents.txt", ".geom.json"):
            name = f"adapt{k}{suffix}"
            assert (tmp_path / name).read_bytes() == (study / name).read_bytes(), name
        source = study / f"adapt{k}.gri"


def test_adaptation_report_rows_are_the_files(study):
    """A row per cycle: the elements of the file, ceil(0.1 x the previous count) marked, the elements replaced
    (those whose corners changed), the smallest angle, verified."""
    import math

    from airfoilmesh.mesh_quality import quality

    rows = _adapt_rows((study / "report.md").read_text())
    assert [r[:2] for r in rows] == [("1", "adapt1"), ("2", "adapt2"), ("3", "adapt3")]
    previous = read_gri(study / "coarse.gri")
    for _, name, elements, marked, refined, share, angle, ok in rows:
        mesh = read_gri(study / f"{name}.gri")
        m = previous.n_elements
        assert int(elements) == mesh.n_elements and int(marked) == math.ceil(0.1 * m)
        assert int(refined) == np.count_nonzero((mesh.corners[:m] != previous.corners).any(axis=1)) > int(marked)
        assert float(share) == pytest.approx(100 * int(refined) / m, abs=0.05)
        assert float(angle) == pytest.approx(quality(mesh).min_angle, abs=0.005) and ok == "yes"
        previous = mesh


def test_adaptation_figure_shows_the_start_and_the_three_meshes(study):
    """The figure: a panel per gap for the coarse mesh (cycle 0) and for each cycle, four panels a row."""
    from airfoilmesh.config import preset_config
    from airfoilmesh.study import plot
    from airfoilmesh.study.adaptation import WIDTH, adaptation_figure, run_adaptation

    assert imread(study / "fig16_adaptation.png").shape[1] == 2700  # four panels a row
    cfg = preset_config()
    coarse = read_gri(study / "coarse.gri")
    example = run_adaptation(coarse, None, cfg.elements, 3)
    name, caption, function, kwargs, _ = adaptation_figure(example)
    fig = getattr(plot, function)(path=None, **kwargs)
    assert name == "adaptation" and "Slat-Main gap and Main-Flap gap" in caption and "cycle 0" in caption
    assert len(fig.axes) == 8
    for i, (ax, mesh) in enumerate(zip(fig.axes, kwargs["meshes"])):
        k = i % 4
        assert mesh is ([example.start] + [c.mesh for c in example.cycles])[k]
        gap = example.centres[i // 4]
        assert ax.get_xlim() == pytest.approx((gap.x - 2.5 * WIDTH, gap.x + 2.5 * WIDTH))
        first = ax.get_title().splitlines()[0]
        assert first == f"{gap.name}: cycle {k}" + (" (coarse)" if k == 0 else "")
        assert f"{mesh.n_elements:,} elements" in ax.get_title()


def test_adaptation_refines_a_sensible_share_and_keeps_the_angles(seed_study):
    """On the preset, each cycle refines 10 to 25 % of its mesh, and the angles hold (>= 0.5 x the coarse mesh's
    smallest, issue 13 part 4)."""
    folder, _ = seed_study
    rows = _adapt_rows((folder / "report.md").read_text())
    assert len(rows) == 3
    coarse = _min_angle(read_gri(folder / "coarse.gri"))
    for row in rows:
        assert 10 <= float(row[5]) <= 25 and float(row[6]) >= 0.5 * coarse and row[7] == "yes"


def test_adapt_cycles_0_skips_the_example(tmp_path):
    cfg = tmp_path / "none.toml"
    cfg.write_text(SMALL + "order = 1\nadapt_cycles = 0\n")
    out = tmp_path / "out"
    assert main(["run", str(cfg), "-o", str(out), "--quiet", "--no-figures"]) == 0
    assert not [n for n in os.listdir(out) if n.startswith("adapt")]
    assert "## Adaptation" not in (out / "report.md").read_text()


def test_bad_adapt_cycles_exit_2(tmp_path, capsys):
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[study]\nadapt_cycles = 9\n")
    out = tmp_path / "out"
    assert main(["run", str(cfg), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "study.adapt_cycles = 9; expected 0..8" in err[0]
    assert not out.exists()
