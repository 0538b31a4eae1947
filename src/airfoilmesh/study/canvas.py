"""A figure's canvas and its file: an Agg figure without pyplot, written atomically as PNG, PDF or SVG."""

from __future__ import annotations

import io
import os
from pathlib import Path

import matplotlib as mpl
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..errors import InputError
from ..formats.textio import atomic_write
from .png import encode_png

__all__ = ["FORMATS", "DPI", "new_figure", "check_output", "finish", "figure_bytes", "render", "save_figure"]


#: File formats a figure can be written in, chosen by the path's suffix.
FORMATS = ("png", "pdf", "svg")
#: The figures' default resolution, dots per inch.
DPI = 150


def _format_of(path: str | os.PathLike) -> str:
    suffix = Path(path).suffix.lower().lstrip(".")
    if suffix not in FORMATS:
        raise InputError(f"figure file {os.fspath(path)!r}: unknown suffix {Path(path).suffix!r}; "
                         f"expected one of {', '.join('.' + f for f in FORMATS)}")
    return suffix


def new_figure(width: float, height: float, dpi: int) -> Figure:
    """A ``width`` x ``height`` inch Figure on its own Agg canvas (no pyplot, no global state); a dpi outside
    10..1200 raises InputError."""
    if not (isinstance(dpi, (int, np.integer)) and 10 <= dpi <= 1200):
        raise InputError(f"dpi {dpi!r}: expected an integer from 10 to 1200")
    fig = Figure(figsize=(width, height), dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def check_output(path: str | os.PathLike | None) -> None:
    """Raise InputError unless ``path`` (None passes) has a suffix of :data:`FORMATS` and an existing folder."""
    if path is None:
        return
    _format_of(path)
    parent = Path(path).parent
    if not parent.is_dir():
        raise InputError(f"figure file {os.fspath(path)!r}: the folder {os.fspath(parent)!r} does not exist")


def finish(fig: Figure, path: str | os.PathLike | None, dpi: int) -> Path | Figure:
    """``fig`` when ``path`` is None; else write it atomically, PNG through :func:`~.png.encode_png`, and
    return ``path``."""
    if path is None:
        return fig
    return atomic_write(path, figure_bytes(fig, _format_of(path), dpi))


def figure_bytes(fig: Figure, fmt: str, dpi: int | None = None) -> bytes:
    """The file of ``fig`` in ``fmt`` (one of :data:`FORMATS`) at ``dpi`` (default: the figure's), as bytes."""
    dpi = int(round(fig.dpi)) if dpi is None else dpi
    if fmt == "png":
        return encode_png(render(fig), dpi)
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=dpi)
    return buf.getvalue()


def render(fig: Figure) -> np.ndarray:
    """Draw ``fig`` on its Agg canvas as its PNG is drawn; its (h, w, 3) uint8 pixels (a view of the canvas)."""
    # Unhinted glyphs: at 150 dpi they look the same, and FreeType's autohinter was a tenth of a figure's CPU.
    with mpl.rc_context({"text.hinting": "no_hinting"}):
        fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3]


def save_figure(fig: Figure, path: str | os.PathLike, dpi: int = DPI) -> Path:
    """Write a figure returned unsaved by a ``*_figure`` function (``path=None``), atomically, as they do."""
    check_output(path)
    return finish(fig, path, dpi)
