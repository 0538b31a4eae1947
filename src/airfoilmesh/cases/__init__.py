"""Solver cases from a mesh: an OpenFOAM case that runs as written, an SU2 configuration beside the ``.su2`` mesh,
and reading what the solver wrote (forces, residuals, y+, fluxes) with the grid-convergence analysis.

``write_case(mesh, folder, "openfoam", flow=Flow(...))`` is the entry point (docs/guide/case.md); the modules:
docs/design/cases.md.
"""

from ..geometry.wall_units import skin_friction
from .flow import MODELS, Flow
from .gridconv import GridConvergence, grid_convergence
from .roles import Roles, assign_roles, reference, wall_yplus
from .writer import SOLVERS, CaseResult, check_case_folder, is_case, read_case_info, write_case, write_cases

__all__ = ["write_case", "write_cases", "CaseResult", "is_case", "check_case_folder", "read_case_info", "SOLVERS",
           "Flow", "MODELS", "Roles", "assign_roles", "reference", "wall_yplus", "skin_friction",
           "grid_convergence", "GridConvergence"]
