"""The studies (the seed's three-element study) as scripts of public calls, and their figures.

:mod:`airfoilmesh.study.plot` is the only module that imports matplotlib; it is imported when a figure is made.
"""

from .seed import MESH_FILES, StudyResult, run_study

__all__ = ["run_study", "StudyResult", "MESH_FILES"]
