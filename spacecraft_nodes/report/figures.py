"""Figures only the report draws: the per-axis step responses and the sweep of ``lc``.

Both take plain arrays and write a PNG through :func:`spacecraft_nodes.plot_style.save_figure`.
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
from matplotlib.figure import Figure

from spacecraft_nodes.core.model import AXES
from spacecraft_nodes.plot_style import (axis_colours, draw_zero_floor,
                                         log_values_with_zero_floor, save_figure)

__all__ = ['plot_step_responses', 'plot_lc_sweep']


def plot_step_responses(time_s: np.ndarray, angles_rad: np.ndarray, step_deg: float,
                        step_time_s: float, metrics: Sequence, path: str | Path,
                        band: float = 0.02) -> Path:
    """The three axes' angles after a ``step_deg`` reference step, with the +/-``band`` band.

    ``metrics`` holds one :class:`~spacecraft_nodes.core.step_metrics.StepMetrics` per axis (its
    overshoot and settling time go in the legend).
    """
    fig = Figure(figsize=(8.0, 4.0), layout='constrained')
    ax = fig.subplots()
    t = np.asarray(time_s, dtype=float) - step_time_s
    after = t >= -2.0
    for j, (axis, colour) in enumerate(zip(AXES, axis_colours())):
        m = metrics[j]
        ax.plot(t[after], np.degrees(angles_rad[after, j]), color=colour, lw=2.2 - 0.6 * j,
                ls=('-', '--', ':')[j],
                label=f'{axis}: overshoot {m.overshoot_pct:.2f} %, settling {m.settling_s:.1f} s')
    ax.axhspan(step_deg * (1 - band), step_deg * (1 + band), color='0.85', zorder=0,
               label=f'±{100 * band:.0f} % band')
    ax.axhline(step_deg, color='k', lw=0.8, ls='--')
    ax.set(xlabel='time after the step (s)', ylabel='attitude angle (deg)',
           title=f'Closed-loop step response per axis, (ω_n, ζ) = (0.1, 0.8), {step_deg:g}° step')
    ax.legend(loc='lower right')
    return save_figure(fig, path)


def plot_lc_sweep(sweep: dict, path: str | Path) -> Path:
    """Synchronisation time (left) and final error (right) against the coupling gain ``lc``.

    ``sweep`` is :func:`spacecraft_nodes.report.measure.lc_sweep`'s result; the worst-case
    threshold ``alpha/7`` is drawn as a vertical line, ``lc`` values whose error did not stay
    below 1e-2 are marked at the top of the left panel, and a final error of exactly 0 lies on
    the right panel's labelled floor.
    """
    lc = np.asarray(sweep['lc'], dtype=float)
    fig = Figure(figsize=(11.0, 4.0), layout='constrained')
    left, right = fig.subplots(1, 2)
    top = sweep['duration_s']
    styles = {'pecora_carroll': ('o-', 'Pecora–Carroll drive + lc on x'),
              'x_only': ('s--', 'lc on x only')}
    finals, floor = log_values_with_zero_floor(*(sweep[key]['final_error'] for key in styles))
    for (key, (style, label)), final in zip(styles.items(), finals):
        t_sync = np.asarray(sweep[key]['sync_from_s'], dtype=float)
        ok = np.isfinite(t_sync)
        line, = left.plot(lc[ok], t_sync[ok], style, label=label)
        if np.any(~ok):
            left.plot(lc[~ok], np.full((~ok).sum(), top), 'x', color=line.get_color(), ms=9,
                      label=f'{label}: not below 1e-2 in {top:g} s')
        right.semilogy(lc, final, style, color=line.get_color(), label=label)
    draw_zero_floor(right, floor)
    for ax in (left, right):
        ax.axvline(sweep['threshold'], color='red', ls=':', lw=1.2,
                   label=f"worst-case threshold α/7 = {sweep['threshold']:.2f}")
        ax.axvline(8.0, color='0.4', ls='-.', lw=0.8, label='lc = 8 (shipped)')
        ax.set_xlabel('coupling gain lc (circuit units)')
        ax.legend(loc='best')
    left.set(ylabel='|ξ − ξ̂| below 1e-2 from (s)', ylim=(0, top * 1.08),
             title='Time to synchronise against lc')
    right.set(ylabel=f'|ξ − ξ̂| at {top:g} s',
              title='Final synchronisation error')
    return save_figure(fig, path)
