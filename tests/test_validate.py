"""airfoilmesh validate: the report's table and grid convergence from runs, its bad input, and one short real
simpleFoam run through the command (where OpenFOAM is installed; CI installs it)."""

from __future__ import annotations

import math

import pytest

from airfoilmesh.cases.gridconv import TMR_NACA0012_SA
from airfoilmesh.cli import main
from airfoilmesh.validate import Validation, ValidationRun, family_convergence, validation_table
from cases_support import one_error_line, require_openfoam


def runs_of(cl: list[float], cells=(1000, 4000, 16000), status="steady") -> list[ValidationRun]:
    return [ValidationRun(k, n, 10.0, c, 0.01 + 0.001 * c, 0.5 / 2**k, 1.0, 500, status, 1.0)
            for k, (n, c) in enumerate(zip(cells, cl))]


def test_second_order_values_give_order_two_and_the_limit():
    # Cl = 1.09 + 0.5 h^2 with h = cells^(-1/2): exactly second order
    cells = (1000, 4000, 16000)
    runs = runs_of([1.09 + 0.5 / n for n in cells], cells)
    conv = family_convergence(runs, [10.0], 3)[10.0]["Cl"]
    assert conv.order == pytest.approx(2.0, abs=1e-6) and conv.extrapolated == pytest.approx(1.09, abs=1e-9)
    table = validation_table(Validation("naca0012", 6e6, 0.15, tuple(runs), family_convergence(runs, [10.0], 3)))
    rows = [line for line in table.splitlines() if line.startswith("| ") and line[2].isdigit()]
    assert len(rows) == 3 + 2  # three runs, Cl and Cd convergence rows
    ref_cl, ref_cd = TMR_NACA0012_SA[10]["CFL3D"]
    assert f"| {ref_cl:.4f} | {ref_cd:.5f} |" in rows[0]
    assert "| 10 | Cl | 2.00 | 1.09000 |" in table


def test_a_failed_run_has_no_numbers_and_no_order():
    runs = runs_of([1.0, math.nan, 1.1])
    runs[1] = ValidationRun(1, 4000, 10.0, math.nan, math.nan, math.nan, math.nan, 19, "failed", 1.0)
    assert family_convergence(runs, [10.0], 3) == {}
    table = validation_table(Validation("naca0012", 6e6, 0.15, tuple(runs)))
    assert "| 1 | 4,000 | 10 | - | - |" in table and "19 (failed)" in table
    assert family_convergence(runs[:2], [10.0], 2) == {}  # two levels: no order
    drifting = runs_of([1.0, 1.05, 1.1])
    drifting[2] = ValidationRun(2, 16000, 10.0, 1.1, 0.011, 0.1, 0.2, 4000, "drifting: Cl 1.0e-02", 1.0)
    assert family_convergence(drifting, [10.0], 3) == {}  # an unfinished run is no level of the family


@pytest.mark.parametrize("argv,expected", [(["--levels", "0"], "levels = 0; expected 1 to 4"),
                                           (["--iterations", "0"], "--iterations 0; expected a whole number > 0")])
def test_bad_options_exit_2_writing_nothing(tmp_path, capsys, argv, expected):
    out = tmp_path / "v"
    assert main(["validate", "naca0012", "-o", str(out), *argv]) == 2
    assert expected in one_error_line(capsys) and not out.exists()


def test_a_short_real_run_through_the_command(tmp_path, capsys):
    require_openfoam()
    out = tmp_path / "v"
    assert main(["validate", "three-element", "-o", str(out), "--levels", "1", "--iterations", "20"]) == 0
    table = (out / "validation.md").read_text()
    row = next(line for line in table.splitlines() if line.startswith("| 0 |"))
    cells = int(row.split("|")[2].replace(",", ""))
    assert 1000 < cells < 3000 and "| 8 |" in row and "20 (drifting: Cl" in row and "over the last 20)" in row
    assert (out / "L0_a8" / "log.simpleFoam").is_file()


def test_the_figure_draws_each_level_the_limit_and_the_reference():
    from airfoilmesh.study.convergence import convergence_figure

    cells = (1000, 4000, 16000)
    runs = runs_of([1.09 + 0.5 / n for n in cells], cells)
    runs.append(ValidationRun(3, 64000, 10.0, math.nan, math.nan, math.nan, math.nan, 5, "failed", 1.0))
    fig = convergence_figure(runs, family_convergence(runs[:3], [10.0], 3), {10.0: (1.0909, 0.01231)}, None, "t")
    cl_ax, cd_ax = fig.axes
    levels, limit, reference = cl_ax.get_lines()
    assert list(levels.get_xdata()) == pytest.approx([n ** -0.5 for n in cells])  # the failed run left out
    assert list(levels.get_ydata()) == pytest.approx([r.cl for r in runs[:3]])
    assert limit.get_xdata()[0] == 0 and limit.get_ydata()[0] == pytest.approx(1.09, abs=1e-9)
    assert reference.get_ydata()[0] == pytest.approx(1.0909) and cd_ax.get_lines()[-1].get_ydata()[0] == 0.01231
    assert "order 2.00" in [t.get_text() for t in cl_ax.get_legend().get_texts()][1]
