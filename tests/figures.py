"""Read back what a matplotlib figure shows: the data of each line, labels, titles."""
from __future__ import annotations

import numpy as np


def lines(ax) -> dict:
    """Lines of an axes with their label: ``{label: (x, y)}`` (unlabelled lines are left out)."""
    out = {}
    for line in ax.get_lines():
        label = line.get_label()
        if label and not label.startswith('_'):
            out[label] = (np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float))
    return out


def texts(fig) -> dict:
    """Titles and axis labels of every axes, and the figure's suptitle."""
    return {'suptitle': fig._suptitle.get_text() if fig._suptitle is not None else '',
            'titles': [ax.get_title() for ax in fig.axes],
            'xlabels': [ax.get_xlabel() for ax in fig.axes],
            'ylabels': [ax.get_ylabel() for ax in fig.axes]}
