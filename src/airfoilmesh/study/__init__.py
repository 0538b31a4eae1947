"""The studies (``airfoilmesh run``) as scripts of public calls, and their figures.

:func:`run_study` is the three-element study (docs/reference.md [R1], [R10]-[R12]); :mod:`.passage` the blade
passage's ([R15]); :mod:`.viscous` that of a layer mesh (``run --preset naca0012``). The plotting modules
(:mod:`.plot` and those it gathers) are the only ones that import matplotlib, when a figure is made.
docs/design/study.md describes the first two.
"""

from .seed import MESH_FILES, StudyResult, run_study

__all__ = ["run_study", "StudyResult", "MESH_FILES"]
