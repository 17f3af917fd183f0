"""Figures of the fault-diagnosis layer (matplotlib, Agg backend): data in, PNG/PDF file out.

* :func:`plot_inertia_sweep` — the robustness figure: step responses per inertia error (left),
  worst-case fault-free residual against the threshold ``mu`` (right).
* :func:`plot_fault_reconstruction` — the Scenario-1 figure: measured vs estimated signal (top),
  ``a_hat`` vs the injected fault (bottom).

Angles and rates are plotted in degrees (deg, deg/s); inputs are SI.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from numpy.typing import ArrayLike

from spacecraft_nodes.fault_diagnosis.core.robustness import InertiaSweepResult
from spacecraft_nodes.plot_style import diverging_colours, save_figure

__all__ = ['plot_inertia_sweep', 'plot_fault_reconstruction']


def plot_inertia_sweep(result: InertiaSweepResult, path: str | Path, axis: int = 1) -> Path:
    """Two-panel sweep figure; ``axis`` (0 roll, 1 pitch, 2 yaw) selects the step response shown.

    Right panel: per delta, the worst fault-free residual over ``mu`` (noisy run, detector
    statistic, and noise-free model error), with the alarm line at 1.
    """
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4))
    deltas = np.array([c.delta for c in result.cases])
    colours = diverging_colours(deltas)
    step = result.config.step_deg
    for case, colour in zip(result.cases, colours):
        nominal = case.delta == 0
        left.plot(case.time_s, np.degrees(case.angles[:, axis]), color=colour,
                  lw=2.0 if nominal else 1.1, zorder=3 if nominal else 2,
                  label=f'{100 * case.delta:+.0f} %')
    band = result.config.settling_band
    left.axhspan(step * (1 - band), step * (1 + band), color='0.85', zorder=0,
                 label=f'±{100 * band:.0f} %')
    left.set(xlabel='time (s)', ylabel=f'{("roll", "pitch", "yaw")[axis]} angle (deg)',
             title='Step responses, I_true = (1 + δ) I_nom')
    left.legend(fontsize=7, ncol=2, title='δ (black: design inertia)')
    def ratio(name):
        return np.array([np.max(getattr(c, name) / result.thresholds) for c in result.cases])

    right.plot(100 * deltas, ratio('worst_residual'), 'o-', label='with noise (detector statistic)')
    right.plot(100 * deltas, ratio('worst_residual_noise_free'), 's--',
               label='noise-free (model error)')
    right.axhline(1.0, color='red', lw=1.5, label='threshold μ')
    right.set(xlabel='inertia error δ (%)', ylabel='worst fault-free residual / μ',
              title='Worst-case residual vs μ', ylim=(0, 1.3))
    right.legend(fontsize=8)
    return save_figure(fig, path)


def plot_fault_reconstruction(time_s: ArrayLike, measured: ArrayLike, estimated: ArrayLike,
                              a_hat: ArrayLike, a_true: ArrayLike, path: str | Path, *,
                              channel_label: str = 'pitch rate', unit: str = 'deg/s',
                              truth: ArrayLike | None = None, title: str | None = None) -> Path:
    """Measured vs estimated signal of one channel (top) and ``a_hat`` vs the true fault (bottom).

    The true signal is drawn dashed on top of the estimate, so it stays visible where the two
    coincide.  ``title`` defaults to the channel's name.  Inputs are SI (rad/s or rad) and
    converted to degrees.
    """
    t = np.asarray(time_s, dtype=float)
    deg = np.degrees
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    top.plot(t, deg(np.asarray(measured)), color='0.65', lw=0.8, label='measured')
    top.plot(t, deg(np.asarray(estimated)), color='tab:blue', lw=2.2, alpha=0.8,
             label='UIO estimate')
    if truth is not None:
        top.plot(t, deg(np.asarray(truth)), color='k', lw=1.0, ls='--', zorder=4, label='true')
    top.set(ylabel=f'{channel_label} ({unit})', title='measurement, UIO estimate and truth')
    top.legend(fontsize=8, loc='upper left')
    bottom.plot(t, deg(np.asarray(a_hat)), color='tab:orange', lw=0.8, label='â (reconstructed)')
    bottom.plot(t, deg(np.asarray(a_true)), color='k', lw=1.2, ls='--', zorder=4,
                label='injected fault')
    bottom.set(xlabel='time (s)', ylabel=f'fault ({unit})', title='fault reconstruction')
    bottom.legend(fontsize=8, loc='upper left')
    fig.suptitle(title or f'Fault reconstruction on the {channel_label} channel')
    fig.tight_layout()
    return save_figure(fig, path)
