"""Figures of a recorded run (matplotlib, Agg backend: no display needed).

After the base step-response figure, each layer writes its figures (``Layer.figures`` in its
``layer.py``: ``figures(run, doc, out_dir) -> list[Path]``, empty if not applicable).
"""
from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from spacecraft_nodes.bag import RunData
from spacecraft_nodes.core.model import AXES
from spacecraft_nodes.layers import layers
from spacecraft_nodes.plot_style import save_figure

__all__ = ['step_response_figure', 'step_response_figures', 'write_plots']


def step_response_figure(run: RunData, control: dict, path: Path) -> Path | None:
    """Three stacked panels: true attitude per axis, its reference and the +/-2 % band."""
    truth = run.get('/plant/state_truth')
    if truth is None or len(truth) == 0:
        return None
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for ax, axis, col in zip(axes, AXES, ('phi', 'theta', 'psi')):
        y = np.rad2deg(truth.column(col))
        ax.plot(truth.stamp_s, y, label=f'{axis} angle (true)')
        m = control.get(axis, {})
        if 'reference_deg' in m:
            r, s = m['reference_deg'], abs(m['step_deg'])
            ax.axhline(r, color='k', lw=0.8, ls='--', label='reference')
            ax.axhspan(r - 0.02 * s, r + 0.02 * s, color='tab:green', alpha=0.15, label='±2 % band')
            if m.get('settling_s') is not None:
                ax.axvline(m['step_time_s'] + m['settling_s'], color='tab:green', lw=0.8)
            ax.set_title(f"{axis}: overshoot {m['overshoot_pct']:.2f} %, settling "
                         f"{m['settling_s'] if m['settling_s'] is None else round(m['settling_s'], 1)} s",
                         fontsize=9)
        ax.set_ylabel(f'{axis} [deg]')
        ax.grid(True, alpha=0.3)
        ax.legend(loc='lower right', fontsize=8)
    axes[-1].set_xlabel('time [s]')
    fig.suptitle(f"Closed-loop step response — {run.scenario.get('name', '')}")
    fig.tight_layout()
    return save_figure(fig, path)


def step_response_figures(run: RunData, doc: dict, out_dir: Path) -> list[Path]:
    if not any('step_deg' in m for m in doc.get('control', {}).values()):
        return []
    p = step_response_figure(run, doc['control'], out_dir / 'step_response.png')
    return [p] if p else []


def write_plots(run: RunData, doc: dict, out_dir: str | Path) -> list[Path]:
    """Write every figure that applies to this run into ``out_dir``; return their paths."""
    out_dir = Path(out_dir)
    written = step_response_figures(run, doc, out_dir)
    for layer in layers():
        if layer.figures is not None:
            written += layer.figures(run, doc, out_dir)
    return written
