"""`airfoilmesh run`: the whole study end to end on a small config, and its bad input."""

import os
import re

import numpy as np
import pytest
from matplotlib.image import imread

from airfoilmesh import read_gri, verify
from airfoilmesh.cli import main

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
