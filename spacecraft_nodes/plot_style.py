"""The one plotting style and the one figure writer of every figure the project draws.

Every figure module (``plots.py`` and each layer's ``plots.py``, the link sweep) imports this
module, which selects the Agg backend (no display needed) and sets one style: light grids, small
legends and panel titles.  :func:`save_figure` writes every PNG at one resolution,
:data:`FIGURE_DPI`, with a tight bounding box, and releases pyplot's reference to the figure.

The colour and log-axis conventions every figure shares live here too:

* :func:`axis_colours` -- one colour per attitude axis (roll, pitch, yaw).
* :func:`diverging_colours` -- a signed sweep parameter (e.g. an inertia error ``delta``):
  negative values blue, positive red, darker with magnitude, zero black -- never the pale middle
  of a diverging colour map.
* :func:`log_values_with_zero_floor` and :func:`draw_zero_floor` -- exact zeros on a log axis:
  drawn on a labelled floor line ("exactly 0") below every positive value, not at a made-up
  value that looks like data.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use('Agg')
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

__all__ = ['FIGURE_DPI', 'STYLE', 'save_figure', 'axis_colours', 'diverging_colours',
           'log_values_with_zero_floor', 'draw_zero_floor']

FIGURE_DPI = 120
"""Resolution of every written figure (dots per inch)."""

STYLE = {
    'axes.grid': True,
    'grid.alpha': 0.3,
    'legend.fontsize': 8,
    'axes.titlesize': 9,
    'savefig.dpi': FIGURE_DPI,
}
"""matplotlib rc parameters shared by every figure."""

matplotlib.rcParams.update(STYLE)


def save_figure(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` to ``path`` (parent directories created) at :data:`FIGURE_DPI`; return it.

    Works for pyplot figures (closed afterwards, so sweeps do not accumulate open figures) and
    for plain :class:`~matplotlib.figure.Figure` objects (given an Agg canvas if they lack one).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if fig.canvas is None or not isinstance(fig.canvas, FigureCanvasAgg):
        FigureCanvasAgg(fig)
    fig.savefig(path, dpi=FIGURE_DPI, bbox_inches='tight')
    if getattr(fig.canvas, 'manager', None) is not None:
        import matplotlib.pyplot as plt

        plt.close(fig)
    return path


AXIS_COLOURS = ('tab:blue', 'tab:orange', 'tab:green')
"""Roll, pitch, yaw."""


def axis_colours() -> tuple[str, str, str]:
    """The colour of each attitude axis (roll, pitch, yaw), the same in every figure."""
    return AXIS_COLOURS


def diverging_colours(values) -> list:
    """One RGBA colour per value of a signed parameter: blue below 0, red above, black at 0.

    Lightness falls with ``|value| / max|value|`` from 0.45 to 1.0 of the colour map's extreme,
    so the smallest non-zero value is still clearly coloured.
    """
    import matplotlib.pyplot as plt

    v = np.asarray(values, dtype=float)
    scale = float(np.max(np.abs(v))) or 1.0
    out = []
    for x in v:
        if x == 0:
            out.append((0.0, 0.0, 0.0, 1.0))
            continue
        depth = 0.45 + 0.55 * abs(x) / scale
        cmap = plt.cm.Reds if x > 0 else plt.cm.Blues
        out.append(cmap(0.35 + 0.65 * depth))
    return out


def log_values_with_zero_floor(*series) -> tuple[list[np.ndarray], float]:
    """Put exact zeros of every series on one floor below all their positive values.

    Returns the series with zeros (and negatives) replaced by the floor, and the floor: a decade
    below the smallest positive value of all the series (1e-300 when there is none).  Draw it
    with :func:`draw_zero_floor`, so a reader sees where "exactly 0" lies.
    """
    arrays = [np.asarray(s, dtype=float) for s in series]
    positive = np.concatenate([a[a > 0] for a in arrays]) if arrays else np.array([])
    floor = 10.0 ** (np.floor(np.log10(positive.min())) - 1) if positive.size else 1e-300
    return [np.where(a > 0, a, floor) for a in arrays], float(floor)


def draw_zero_floor(ax, floor: float) -> None:
    """A labelled grey line at ``floor`` on a log axis: samples drawn on it are exactly 0."""
    ax.axhline(floor, color='0.5', lw=0.8, ls='-.', zorder=0)
    ax.annotate('exactly 0', xy=(1.0, floor), xycoords=('axes fraction', 'data'),
                xytext=(-4, 3), textcoords='offset points', ha='right', va='bottom',
                fontsize=7, color='0.35')
