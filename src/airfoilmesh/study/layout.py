"""The figures' layout in inches, computed from the texts they hold, and the ticks it relies on.

Matplotlib's constrained layout is not used (docs/design/study.md says why); the sizes are matplotlib's
defaults (font 10 pt, panel titles "small", the suptitle "large").
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib as mpl
import numpy as np
from matplotlib.artist import Artist
from matplotlib.figure import Figure
from matplotlib.font_manager import FontProperties
from matplotlib.path import Path as MplPath
from matplotlib.text import Text
from matplotlib.ticker import MaxNLocator, NullLocator
from matplotlib.transforms import IdentityTransform

from .edges import Window

__all__ = ["FittedTicks", "fitted_ticks", "tick_labels", "fitting_ticks", "ticks_inside", "label_width", "tick_size",
           "LINE", "font_points", "text_block", "x_band", "y_band", "x_label_width", "legend_height",
           "side_legend_width", "max_aspect", "place", "suptitle", "widened", "style_axes"]


# ------------------------------------------------------------------------------------------------ ticks
_STEPS = [1, 2, 2.5, 5, 10]


def fitting_ticks(vmin: float, vmax: float, length: float, size: float, horizontal: bool) -> np.ndarray:
    """Ticks at steps of 1, 2, 2.5 or 5 x 10^k over [vmin, vmax], as many as fit with a gap between labels.

    ``length`` is the axis length and ``size`` the tick-label font size, in points. Along x the widest
    label is estimated from the tick values (MaxNLocator's "auto" allows a tick per three font sizes,
    which labels such as "-0.275" overrun); along y a label takes one font size.
    """
    locator = MaxNLocator(nbins=1, steps=_STEPS)
    nbins = max(int(length // ((3.0 if horizontal else 2.0) * size)), 1)  # matplotlib's get_tick_space
    while True:
        locator.set_params(nbins=nbins)
        ticks = locator.tick_values(vmin, vmax)
        if len(ticks) < 2:
            return ticks
        step = float(ticks[1] - ticks[0])
        label = label_width(ticks_inside(ticks, vmin, vmax), step, size) if horizontal else size
        if step / (vmax - vmin) * length >= label + 0.6 * size:
            return ticks
        if nbins == 1:  # not even two labels fit (a very thin window): keep the middle one
            return ticks[[np.argmin(np.abs(ticks - 0.5 * (vmin + vmax)))]]
        nbins -= 1


def ticks_inside(ticks: np.ndarray, vmin: float, vmax: float) -> np.ndarray:
    """The ticks within [vmin, vmax] (with a slack of 1e-9 of its length for rounding)."""
    slack = 1e-9 * (vmax - vmin)
    return ticks[(ticks >= vmin - slack) & (ticks <= vmax + slack)]


def _ems(text: str) -> float:
    """A tick label's width in em (DejaVu Sans advances, as :func:`label_width` counts them)."""
    return 0.636 * sum(c.isdigit() for c in text) + 0.838 * text.count("\u2212") + 0.318 * text.count(".")


def label_width(ticks: np.ndarray, step: float, size: float) -> float:
    """Width in points of the widest of these tick labels as they are written (:func:`tick_labels`)."""
    if len(ticks) == 0:
        return size
    return size * max(_ems(s) for s in tick_labels(ticks, step))


def tick_size(axis_name: str) -> float:
    """The tick-label font size in points (rcParams ``xtick.labelsize`` / ``ytick.labelsize``)."""
    return FontProperties(size=mpl.rcParams[f"{axis_name}tick.labelsize"]).get_size_in_points()


def tick_labels(ticks: np.ndarray, step: float) -> list[str]:
    """Tick labels as ScalarFormatter writes them without an offset: the decimals the step needs, shared, and
    the minus sign U+2212."""
    decimals = next((d for d in range(12) if abs(round(step, d) - step) <= 1e-9 * abs(step)), 12)
    return [f"{t + 0.0:.{decimals}f}".replace("-", "\u2212") for t in np.round(ticks, decimals).tolist()]


class FittedTicks(Artist):
    """The ticks of an axes drawn as one path and a text per label, instead of matplotlib's Tick objects (five
    artists each, a third of a mesh figure's time), and the axis labels placed beside them.

    ``x`` and ``y``: ``"fit"`` for the ticks of :func:`fitting_ticks` at the axes' drawn length (recomputed at
    each draw, the window's aspect applied), or ``(values, labels)`` fixed. The axes keep no tick of their own.
    ``labels_x`` and ``labels_y`` say whether the labels are drawn (a shared axis draws only its marks);
    ``texts`` holds the labels of the last draw.
    """

    zorder = 1.4  # before the Axis (1.5), which draws the axis labels this places

    def __init__(self, ax, x: str | tuple = "fit", y: str | tuple = "fit"):
        super().__init__()
        self.spec = {"x": x, "y": y}
        self.labels_x = self.labels_y = True
        self.texts: list[Text] = []
        for axis in (ax.xaxis, ax.yaxis):
            axis.set_major_locator(NullLocator())
            axis.set_minor_locator(NullLocator())
        ax.xaxis.set_label_coords(0.5, -0.1)
        ax.yaxis.set_label_coords(-0.1, 0.5)
        self.set_clip_on(False)
        ax.add_artist(self)

    def locations(self, name: str) -> tuple[np.ndarray, list[str]]:
        """The ticks of axis ``name`` (``"x"`` or ``"y"``) in view at the axes' current size, and their labels."""
        ax = self.axes
        spec = self.spec[name]
        lo, hi = sorted(ax.get_xlim() if name == "x" else ax.get_ylim())
        if spec == "fit":
            box = ax.get_window_extent()
            length = (box.width if name == "x" else box.height) * 72.0 / ax.figure.dpi
            every = fitting_ticks(lo, hi, length, tick_size(name), name == "x")
            step = float(every[1] - every[0]) if len(every) > 1 else 10.0 ** np.floor(np.log10(hi - lo))
            ticks = ticks_inside(every, lo, hi)
            return ticks, tick_labels(ticks, step)
        values, labels = (np.asarray(spec[0], dtype=np.float64), list(spec[1]))
        keep = (values >= lo - 1e-9 * (hi - lo)) & (values <= hi + 1e-9 * (hi - lo))
        return values[keep], [lab for lab, k in zip(labels, keep) if k]

    def draw(self, renderer):
        if not self.get_visible():
            return
        ax, fig = self.axes, self.axes.figure
        box = ax.get_window_extent()
        pt = fig.dpi / 72.0
        size, pad, width = (mpl.rcParams[f"xtick.major.{k}"] for k in ("size", "pad", "width"))
        vertices, self.texts = [], []
        extents = {"x": box.y0, "y": box.x0}
        for name in ("x", "y"):
            ticks, labels = self.locations(name)
            if not len(ticks):
                continue
            if name == "x":
                at = ax.transData.transform(np.column_stack([ticks, np.full(len(ticks), ax.get_ylim()[0])]))[:, 0]
                vertices += [((u, box.y0), (u, box.y0 - size * pt)) for u in at]
            else:
                at = ax.transData.transform(np.column_stack([np.full(len(ticks), ax.get_xlim()[0]), ticks]))[:, 1]
                vertices += [((box.x0, v), (box.x0 - size * pt, v)) for v in at]
            if not (self.labels_x if name == "x" else self.labels_y):
                continue
            texts = []
            for u, label in zip(at, labels):
                t = (Text(u, box.y0 - (size + pad) * pt, label, ha="center", va="top", fontsize=tick_size("x"))
                     if name == "x" else
                     Text(box.x0 - (size + pad) * pt, u, label, ha="right", va="center", fontsize=tick_size("y")))
                t.set_transform(IdentityTransform())
                t.set_figure(fig)
                texts.append(t)
            # One label measured: x labels are one line of one height; the widest y label by its characters
            # (measuring each would lay out every label twice, once more than drawing needs).
            widest = max(texts, key=lambda t: _ems(t.get_text()))
            e = widest.get_window_extent(renderer)
            extents[name] = min(extents[name], e.y0 if name == "x" else e.x0)
            self.texts += texts
        if vertices:
            v = np.asarray(vertices, dtype=np.float64).reshape(-1, 2)
            codes = np.tile([MplPath.MOVETO, MplPath.LINETO], len(vertices))
            gc = renderer.new_gc()
            gc.set_linewidth(width)
            gc.set_foreground(mpl.rcParams["xtick.color"])
            gc.set_capstyle("butt")
            renderer.draw_path(gc, MplPath(v, codes), IdentityTransform())
            gc.restore()
        for t in self.texts:
            t.draw(renderer)
        labelpad = mpl.rcParams["axes.labelpad"] * pt
        below = min(extents["x"], box.y0 - size * pt) - labelpad
        left = min(extents["y"], box.x0 - size * pt) - labelpad
        ax.xaxis.set_label_coords(0.5, (below - box.y0) / box.height)
        ax.yaxis.set_label_coords((left - box.x0) / box.width, 0.5)
        self.stale = False


def fitted_ticks(ax) -> FittedTicks | None:
    """The :class:`FittedTicks` of an axes (None when it has matplotlib's own ticks)."""
    return next((a for a in ax.artists if isinstance(a, FittedTicks)), None)


# ----------------------------------------------------------------------------------------------- inches
#: Line height, in font sizes.
LINE = 1.2


def font_points(size: str | float) -> float:
    """A font size (points, or a name such as ``"small"``) in points."""
    return FontProperties(size=size).get_size_in_points()


def text_block(text: str | None, size: str | float, pad: float = 0.0) -> float:
    """Inches a (multi-line) text takes vertically, plus ``pad`` points."""
    if not text:
        return 0.0
    return ((text.count("\n") + 1) * LINE * font_points(size) + pad) / 72.0


def x_band() -> float:
    """Inches below an axes for its x tick labels and x label (ticks 3.5 pt, pads 3.5 + 4 pt)."""
    return (3.5 + 3.5 + LINE * tick_size("x") + 4.0 + LINE * font_points(mpl.rcParams["axes.labelsize"]) + 4.0) / 72


def _widest_label(spans: Sequence[tuple[float, float]], length: float, axis_name: str) -> float:
    """Points of the widest tick label of these (lo, hi) spans on an x or y axis ``length`` inches long."""
    size = tick_size(axis_name)
    widest = 0.0
    for lo, hi in spans:
        ticks = fitting_ticks(lo, hi, length * 72.0, size, axis_name == "x")
        step = float(ticks[1] - ticks[0]) if len(ticks) > 1 else 1.0
        widest = max(widest, label_width(ticks_inside(ticks, lo, hi), step, size))
    return widest


def y_band(windows: Sequence[Window], height: float) -> float:
    """Inches left of an axes ``height`` inches tall for the y tick labels of these windows and the y label."""
    widest = _widest_label([(y0, y1) for _, _, y0, y1 in windows], height, "y")
    return (3.5 + 3.5 + widest + 4.0 + LINE * font_points(mpl.rcParams["axes.labelsize"]) + 6.0) / 72


def x_label_width(windows: Sequence[Window], width: float) -> float:
    """Inches of the widest x tick label of these windows on an axes ``width`` inches wide."""
    return _widest_label([(x0, x1) for x0, x1, _, _ in windows], width, "x") / 72


def legend_height(entries: int, ncols: int, title: bool) -> float:
    """Inches a figure legend of ``entries`` in ``ncols`` columns takes below the panels (with a gap)."""
    if entries == 0:
        return 0.0
    rows = -(-entries // ncols)
    ems = 0.8 + (LINE + 0.5 if title else 0.0) + rows * LINE + (rows - 1) * 0.5  # borders, title, rows
    return (ems * font_points("small") + 10.0) / 72


def side_legend_width(labels: Sequence[str], title: str | None) -> float:
    """Inches an axes legend beside the axes takes (handle 2 em, pads, the longest text at ~0.6 em a char)."""
    chars = max([len(s) for s in labels] + [len(title or "") - 3])
    return ((3.6 + 0.6 * chars) * font_points("small") + 12.0) / 72


def max_aspect(windows: Sequence[Window]) -> float:
    """The largest height/width ratio of the windows (sets the panel height so little space is wasted)."""
    return max((w[3] - w[2]) / (w[1] - w[0]) for w in windows)


def place(fig: Figure, nrows: int, ncols: int, panel: tuple[float, float], left: float, top: float,
          wspace: float, hspace: float, share: bool = False) -> list:
    """Add ``nrows x ncols`` axes of ``panel`` (width, height) inches, the first ``left`` and ``top`` inches
    from the figure's left and top edges, ``wspace`` and ``hspace`` inches apart; row-major."""
    width, height = fig.get_size_inches()
    pw, ph = panel
    axes = []
    for r in range(nrows):
        for c in range(ncols):
            x = left + c * (pw + wspace)
            y = height - top - (r + 1) * ph - r * hspace
            first = axes[0] if share and axes else None
            ax = fig.add_axes((x / width, y / height, pw / width, ph / height), sharex=first, sharey=first)
            axes.append(ax)
    return axes


def suptitle(fig: Figure, text: str) -> None:
    """The figure's heading, its top 0.06 in below the figure's top edge."""
    fig.suptitle(text, y=1.0 - 0.06 / fig.get_figheight(), va="top")


def widened(fig: Figure, extra: float) -> tuple[float, float]:
    """Make ``fig`` ``extra`` inches wider on the right, its axes keeping their size and place in inches; return
    its new (width, height)."""
    w, h = fig.get_size_inches()
    boxes = [(ax, ax.get_position().bounds) for ax in fig.axes]
    fig.set_size_inches(w + extra, h)
    for ax, (x0, y0, bw, bh) in boxes:
        ax.set_position((x0 * w / (w + extra), y0, bw * w / (w + extra), bh))
    return w + extra, h


def style_axes(ax, window: Window) -> None:
    """Show exactly ``window`` at equal aspect (the box takes its shape), ticked by :class:`FittedTicks`, the
    axes labelled x/c and y/c."""
    x0, x1, y0, y1 = window
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal", adjustable="box")  # the window's limits stay exact; the box takes its shape
    if fitted_ticks(ax) is None:
        FittedTicks(ax)
    ax.set_xlabel("x/c")
    ax.set_ylabel("y/c")
