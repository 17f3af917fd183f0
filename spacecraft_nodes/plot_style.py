"""The one plotting style and the one figure writer of every figure the project draws.

Every figure module (``plots.py`` and each layer's ``plots.py``, the link sweep) imports this
module, which selects the Agg backend (no display needed) and sets one style: light grids, small
legends and panel titles.  :func:`save_figure` writes every PNG at one resolution,
:data:`FIGURE_DPI`, with a tight bounding box, and releases pyplot's reference to the figure.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use('Agg')
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

__all__ = ['FIGURE_DPI', 'STYLE', 'save_figure']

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
