"""The plotting API in one namespace: the ``draw_*`` functions on an Axes and the ``*_figure`` functions.

These modules are the only ones that import matplotlib (its Agg backend, never pyplot); the CLI and the studies
import them when a figure is made. The code lives in :mod:`.edges` (which edges a view draws), :mod:`.layout`
(sizes in inches, ticks), :mod:`.canvas` and :mod:`.png` (the file), :mod:`.draw`, :mod:`.figures` and :mod:`.layerfig`.
"""

from .canvas import FORMATS, save_figure
from .draw import draw_airfoil_sampling, draw_mesh, draw_points, groups_in_view
from .edges import CURVED_EDGE_POINTS, check_window, curved_edges, visible_edges
from .figures import (
                      compare_figure,
                      field_figure,
                      grid_figure,
                      histogram_figure,
                      mesh_figure,
                      projection_figure,
                      quality_figure,
                      relabel,
                      sampling_figure,
)
from .layerfig import first_height_figure

__all__ = [
    "check_window",
    "visible_edges",
    "groups_in_view",
    "draw_mesh",
    "draw_points",
    "draw_airfoil_sampling",
    "mesh_figure",
    "compare_figure",
    "grid_figure",
    "sampling_figure",
    "histogram_figure",
    "quality_figure",
    "curved_edges",
    "field_figure",
    "projection_figure",
    "first_height_figure",
    "save_figure",
    "relabel",
    "FORMATS",
    "CURVED_EDGE_POINTS",
]
