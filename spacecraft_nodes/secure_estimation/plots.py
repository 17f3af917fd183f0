"""Figures of the secure-state-estimation layer (matplotlib, Agg canvas, no pyplot state).

* :func:`plot_decoder_case` - the three-panel failure / success figure (report, "Failure case"):
  level-1 scores ``pi_S`` on a log scale; the sensor(s) left out by the decoded subset
  ``sigma(k)`` against the attacked sensor (red dashed); true value, secure estimate and received
  measurement on the attacked channel.
* :func:`plot_sse_bias_sweep` - decoded-correct fraction against bias magnitude, one line per
  (suite, sensor), rate attacks (deg/s) and angle attacks (deg) side by side.

Both take plain arrays and an output path, so they work on simulation results and on bag data;
:func:`plot_secure_loop_result` and :func:`plot_sweep_result` are thin adapters for
:mod:`.core.sse_sweep` results.
"""
from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import ArrayLike
from spacecraft_nodes.errors import PlotError
from spacecraft_nodes.plot_style import FIGURE_DPI, save_figure

__all__ = ['PlotError', 'plot_decoder_case', 'plot_sse_bias_sweep', 'plot_secure_loop_result',
           'plot_sweep_result', 'PI_FLOOR', 'FIGURE_DPI']

PI_FLOOR = 1e-12
"""Scores below this are drawn at this value so exact zeros show on the log axis."""


def plot_decoder_case(t_s: ArrayLike, pi: ArrayLike, subset_labels: Sequence[str],
                      excluded_sensors: ArrayLike, attacked_sensors: Sequence[int],
                      channel_true: ArrayLike, channel_estimate: ArrayLike,
                      channel_measured: ArrayLike, out_path: str | Path, *,
                      n_sensors: int | None = None, attack_start_s: float | None = None,
                      ambiguous: ArrayLike | None = None,
                      channel_label: str = 'attacked channel', unit: str = 'deg',
                      title: str | None = None, pi_floor: float = PI_FLOOR) -> Path:
    """Three-panel decoder figure.

    Parameters
    ----------
    t_s : array_like (K,)
        Sample times, s.
    pi : array_like (K, n_subsets)
        Level-1 scores ``pi_S(k)``.
    subset_labels : sequence of str
        Legend label of every ``S`` (e.g. ``'excl. 4'``).
    excluded_sensors : array_like (K,) or (K, M)
        1-based sensor(s) left out by ``sigma(k)``.
    attacked_sensors : sequence of int
        1-based attacked sensor(s), drawn as red dashed lines.
    channel_true, channel_estimate, channel_measured : array_like (K,)
        ``C_i x``, ``C_i x_hat`` and ``y_i`` on the attacked channel, already in ``unit``.
    out_path : str or Path
        Image file to write (format from the suffix, e.g. ``.png``).
    n_sensors : int, optional
        Range of the middle panel's axis (default: the largest sensor number shown).
    attack_start_s : float, optional
        Draws a vertical line at the onset.
    ambiguous : array_like (K,) of bool, optional
        Samples whose minimum score was a tie; their decoded subset is drawn as light grey dots.

    Returns
    -------
    Path of the written file.
    """
    t = np.asarray(t_s, dtype=float)
    P = np.atleast_2d(np.asarray(pi, dtype=float))
    ex = np.asarray(excluded_sensors)
    ex = ex.reshape(len(ex), -1) if ex.ndim <= 2 else ex
    traces = [np.asarray(v, dtype=float) for v in (channel_true, channel_estimate,
                                                   channel_measured)]
    if P.shape[0] != t.shape[0] or P.shape[1] != len(subset_labels):
        raise PlotError(f'pi must be (samples={t.shape[0]}, subsets={len(subset_labels)}), got '
                        f'{P.shape}')
    if ex.shape[0] != t.shape[0] or any(v.shape != t.shape for v in traces):
        raise PlotError('excluded_sensors and the channel traces need one value per sample time')
    fig = Figure(figsize=(9.0, 8.0), constrained_layout=True)
    ax1, ax2, ax3 = fig.subplots(3, 1, sharex=True)

    for j, label in enumerate(subset_labels):
        ax1.semilogy(t, np.maximum(P[:, j], pi_floor), lw=1.0, label=label)
    ax1.set_ylabel(r'$\pi_S$ (level-1 score)')
    ax1.legend(ncol=min(len(subset_labels), 5), fontsize='small', loc='upper left')

    tie = np.zeros(t.shape, dtype=bool) if ambiguous is None else np.asarray(ambiguous, bool)
    if tie.shape != t.shape:
        raise PlotError('ambiguous needs one flag per sample time')
    # one dot per sample, no connecting line: when sigma(k) switches every sample, a step line
    # fills the panel with vertical strokes; dots show which sensors are left out and when
    for m in range(ex.shape[1]):
        decided = np.where(tie, np.nan, ex[:, m].astype(float))     # ties drawn apart
        ax2.plot(t, decided, ls='none', marker='.', ms=3, color='tab:blue',
                 label=r'left out by $\sigma(k)$' if m == 0 else None)
        if tie.any():
            ax2.plot(t[tie], ex[tie, m], ls='none', marker='.', ms=2, color='0.7',
                     label=r'left out by $\sigma(k)$, tie' if m == 0 else None)
    for i, s in enumerate(attacked_sensors):
        ax2.axhline(s, color='red', ls='--', lw=1.2, label='attacked sensor' if i == 0 else None)
    top = n_sensors or int(max(np.max(ex), max(attacked_sensors, default=1)))
    # the share of (post-attack) samples that leave each sensor out, at the right edge
    window = t >= attack_start_s if attack_start_s is not None else np.ones(t.shape, bool)
    if window.any():
        for sensor in range(1, top + 1):
            share = float(np.mean(np.any(ex[window] == sensor, axis=1)))
            if share > 0:
                ax2.annotate(f'{100 * share:.0f} %', xy=(1.0, sensor), xycoords=('axes fraction', 'data'),
                             xytext=(3, 0), textcoords='offset points', va='center', fontsize=7,
                             color='tab:blue')
    ax2.set_ylim(0.5, top + 0.5)
    ax2.set_yticks(range(1, top + 1))
    ax2.set_ylabel('sensor left out')
    ax2.set_title('decoded subset σ(k): the sensor(s) it leaves out'
                  + (' (right: share of the attack samples)' if attack_start_s is not None else ''))
    ax2.legend(fontsize='small', loc='upper left')

    ax3.plot(t, traces[0], color='black', lw=1.8, label='true state')
    ax3.plot(t, traces[1], color='tab:green', lw=1.6, label=r'secure estimate $\hat x$')
    ax3.plot(t, traces[2], color='tab:red', lw=1.0, ls=':', label='measurement (attacked)')
    ax3.set_ylabel(f'{channel_label} ({unit})')
    ax3.set_xlabel('time (s)')
    ax3.legend(fontsize='small', loc='upper left')

    if attack_start_s is not None:
        for ax in (ax1, ax2, ax3):
            ax.axvline(attack_start_s, color='red', lw=0.8, alpha=0.5)
    if title:
        fig.suptitle(title)
    return save_figure(fig, out_path)


def plot_sse_bias_sweep(cases: Sequence[Mapping], out_path: str | Path, *,
                        title: str | None = 'Deterministic bias sweep') -> Path:
    """Decoded-correct fraction against bias magnitude (log x), rate and angle attacks apart.

    Parameters
    ----------
    cases : sequence of mappings
        Each with ``label`` (or ``suite``, ``sensor``, ``channel``), ``unit`` (``'deg/s'`` or
        ``'deg'``), ``magnitudes`` and ``fractions`` (arrays of equal length) - e.g.
        :meth:`.core.sse_sweep.SSESweepResult.cases`.
    out_path : str or Path
    """
    if not cases:
        raise PlotError('no sweep cases to plot')
    units = sorted({c['unit'] for c in cases}, reverse=True)   # deg/s first, then deg
    fig = Figure(figsize=(5.0 * len(units), 4.0), constrained_layout=True)
    axes = np.atleast_1d(fig.subplots(1, len(units), sharey=True))
    markers = 'osD^vP'
    for ax, unit in zip(axes, units):
        group = [c for c in cases if c['unit'] == unit]
        for j, c in enumerate(group):
            mags = np.asarray(c['magnitudes'], dtype=float)
            frac = np.asarray(c['fractions'], dtype=float)
            if mags.shape != frac.shape:
                raise PlotError('magnitudes and fractions must have the same length')
            label = c.get('label') or f"{c['suite']}: sensor {c['sensor']} ({c['channel']})"
            # shrinking open markers keep coinciding lines (all at 0 % or 100 %) visible
            ax.semilogx(mags, 100 * frac, marker=markers[j % len(markers)],
                        ms=11 - 2 * (j % 4), mfc='none', mew=1.5, label=label)
        ax.set_xlabel(f'bias magnitude ({unit})')
        ax.set_ylim(-5, 105)
        ax.grid(True, which='both', alpha=0.3)
        ax.legend(fontsize='small')
    axes[0].set_ylabel('post-attack samples decoded correctly (%)')
    if title:
        fig.suptitle(title)
    return save_figure(fig, out_path)


_DISPLAY = {'rad': ('deg', np.degrees), 'rad/s': ('deg/s', np.degrees)}


def plot_secure_loop_result(result, out_path: str | Path, sensor: int | None = None,
                            title: str | None = None) -> Path:
    """:func:`plot_decoder_case` for a :class:`.core.sse_sweep.SecureLoopResult`.

    ``sensor`` (1-based) picks the channel of the bottom panel (default: the first attacked).
    """
    if sensor is None:
        if not result.attacked_sensors:
            raise PlotError('the run has no attacked sensor; name the channel to plot')
        sensor = result.attacked_sensors[0]
    unit, convert = _DISPLAY.get(result.units[sensor - 1], (result.units[sensor - 1], np.asarray))
    truth, estimate, measured = (convert(v) for v in result.channel_traces(sensor))
    return plot_decoder_case(
        result.t_s, result.pi, result.subset_labels, result.excluded_sensors,
        result.attacked_sensors, truth, estimate, measured, out_path,
        n_sensors=len(result.channel_names), attack_start_s=result.attack_start_s,
        ambiguous=result.ambiguous,
        channel_label=f'sensor {sensor} {result.channel_names[sensor - 1]}', unit=unit,
        title=title or f"suite '{result.suite}': attack on sensor(s) "
                       f"{', '.join(map(str, result.attacked_sensors))}")


def plot_sweep_result(result, out_path: str | Path) -> Path:
    """:func:`plot_sse_bias_sweep` for a :class:`.core.sse_sweep.SSESweepResult`."""
    return plot_sse_bias_sweep(result.cases(), out_path)
