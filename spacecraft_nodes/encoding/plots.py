"""Figures of the encoding layer (matplotlib, Agg; no pyplot global state).

* :func:`plot_sync` -- two panels: ``xi`` and ``xi_hat`` overlaid; ``|xi - xi_hat|`` on a log scale.
* :func:`plot_encoding_comparison` -- three panels, encoding off against on: residual (log) with
  ``mu``; the true attitude angle; the controller's (deceived) estimate of it.
* :func:`plot_attractor` -- the master's double scroll in 3-D and its ``(x, z)`` projection.
* :func:`plot_attack` -- one attacked run: ``u_a(t)`` on the target axis, the true and estimated
  target angle, the residual against ``mu``; the attack windows shaded.
* :func:`plot_epsilon_sweep`, :func:`plot_attack_magnitude_sweep` -- the sweeps.

Every function takes plain arrays or the plain sweep results, returns the
:class:`matplotlib.figure.Figure` and writes it when ``path`` is given.  Angles are plotted in
degrees (an edge).
"""
from __future__ import annotations


import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from spacecraft_nodes.encoding.core.encoding import DEFAULT_EPS
from spacecraft_nodes.encoding.core.sweep import AttackMagnitudeSweep, EpsilonSweep
from spacecraft_nodes.core.model import AXES
from spacecraft_nodes.plot_style import draw_zero_floor, log_values_with_zero_floor, save_figure

__all__ = ['plot_sync', 'plot_encoding_comparison', 'plot_attractor', 'plot_attack',
           'plot_epsilon_sweep', 'plot_attack_magnitude_sweep']

_TINY = 1e-300  # keeps exact zeros visible at the bottom of a log axis


def _figure(n_rows: int, height_in: float) -> Figure:
    fig = Figure(figsize=(8.0, height_in), layout='constrained')
    FigureCanvasAgg(fig)
    fig.subplots(n_rows, 1, sharex=n_rows > 1, squeeze=False)
    return fig


def _save(fig: Figure, path) -> Figure:
    if path is not None:
        save_figure(fig, path)
    return fig


def _log_floor(values: np.ndarray) -> np.ndarray:
    v = np.asarray(values, dtype=float)
    positive = v[v > 0]
    floor = positive.min() / 10 if positive.size else 1e-18
    return np.where(v > 0, v, max(floor, _TINY))


def plot_sync(t: ArrayLike, xi: ArrayLike, xi_hat: ArrayLike, path=None,
              threshold: float = 1e-2, t_mark_s: float = 0.3) -> Figure:
    """Master/slave synchronisation: overlay and log-scale error with the 1e-2 / 0.3 s marks."""
    t = np.asarray(t, dtype=float)
    xi = np.asarray(xi, dtype=float)
    xi_hat = np.asarray(xi_hat, dtype=float)
    fig = _figure(2, 6.0)
    top, bottom = fig.axes
    top.plot(t, xi, label=r'master $\xi$', lw=1.2)
    top.plot(t, xi_hat, '--', label=r'slave $\hat\xi$', lw=1.0)
    top.set_ylabel(r'$\xi$, $\hat\xi$')
    top.legend(loc='upper right')
    top.set_title('Chua master/slave synchronisation (Pecora-Carroll)')
    err = np.abs(xi - xi_hat)
    bottom.semilogy(t, _log_floor(err), lw=1.0, label=r'$|\xi - \hat\xi|$')
    bottom.axhline(threshold, color='k', ls=':', lw=0.8, label=f'{threshold:g}')
    bottom.axvline(t[0] + t_mark_s, color='r', ls=':', lw=0.8, label=f'{t_mark_s:g} s')
    bottom.set_ylabel(r'$|\xi - \hat\xi|$')
    bottom.set_xlabel('time (s)')
    bottom.legend(loc='upper right')
    return _save(fig, path)


def plot_encoding_comparison(t: ArrayLike, residual_off: ArrayLike, residual_on: ArrayLike,
                             mu: float, angle_off_rad: ArrayLike, angle_on_rad: ArrayLike,
                             estimate_off_rad: ArrayLike, estimate_on_rad: ArrayLike,
                             t_attack_s: float | None = None, axis_name: str = 'pitch',
                             path=None) -> Figure:
    """Encoding off vs on under the same stealthy attack (three panels).

    Residual ``||y - C x_hat||`` on a log scale with ``mu``; the true target angle; the deceived
    estimate of it.  Angles are given in rad and drawn in degrees.  Samples where a residual is
    exactly 0 (the encoded loop before the attack) are drawn on one labelled floor line below
    ``mu`` and below every positive residual
    (:func:`~spacecraft_nodes.plot_style.log_values_with_zero_floor`), never as a value.
    """
    t = np.asarray(t, dtype=float)
    fig = _figure(3, 8.0)
    ax_r, ax_x, ax_e = fig.axes
    (r_off, r_on, _), floor = log_values_with_zero_floor(residual_off, residual_on, [mu])
    ax_r.semilogy(t, r_off, label='encoding off (classical)', lw=1.0)
    ax_r.semilogy(t, r_on, label='encoding on', lw=1.0)
    draw_zero_floor(ax_r, floor)
    ax_r.axhline(mu, color='k', ls='--', lw=0.8, label=rf'$\mu$ = {mu:.1e}')
    ax_r.set_ylabel(r'$\|y - C\hat x\|$')
    ax_r.set_title('Perfectly stealthy attack: encoding off vs on')
    names = {'roll': r'\phi', 'pitch': r'\theta', 'yaw': r'\psi'}
    sym = names.get(axis_name, axis_name)
    ax_x.plot(t, np.rad2deg(angle_off_rad), label='encoding off', lw=1.0)
    ax_x.plot(t, np.rad2deg(angle_on_rad), '--', label='encoding on', lw=1.0)
    ax_x.set_ylabel(rf'true ${sym}$ (deg)')
    ax_e.plot(t, np.rad2deg(estimate_off_rad), label='encoding off', lw=1.0)
    ax_e.plot(t, np.rad2deg(estimate_on_rad), '--', label='encoding on', lw=1.0)
    ax_e.set_ylabel(rf'estimate $\hat{sym}$ (deg)')
    ax_e.set_xlabel('time (s)')
    for ax in fig.axes:
        if t_attack_s is not None:
            ax.axvline(t_attack_s, color='r', ls=':', lw=0.8)
        ax.legend(loc='best', fontsize='small')
    return _save(fig, path)


def plot_attractor(state: ArrayLike, path=None) -> Figure:
    """The master circuit's double-scroll attractor: ``(x, y, z)`` in 3-D and the ``(x, z)`` plane.

    ``state`` is ``(n, 3)`` (dimensionless circuit states, ``x = xi``).
    """
    state = np.asarray(state, dtype=float)
    fig = Figure(figsize=(10.0, 4.6), layout='constrained')
    FigureCanvasAgg(fig)
    ax3 = fig.add_subplot(1, 2, 1, projection='3d')
    ax2 = fig.add_subplot(1, 2, 2)
    x, y, z = state.T
    ax3.plot(x, y, z, lw=0.3)
    ax3.set_xlabel(r'$x = \xi$')
    ax3.set_ylabel('$y$')
    ax3.set_zlabel('$z$')
    ax3.set_title('Chua master circuit: double scroll')
    ax2.plot(x, z, lw=0.3)
    ax2.set_xlabel(r'$x = \xi$')
    ax2.set_ylabel('$z$')
    ax2.set_title(r'$(x, z)$ projection')
    return _save(fig, path)


def plot_attack(t_u: ArrayLike, u_a_n_m: ArrayLike, t: ArrayLike, angle_rad: ArrayLike,
                estimate_rad: ArrayLike, t_residual: ArrayLike | None,
                residual: ArrayLike | None, mu: float | None, windows, axis_name: str = 'pitch',
                path=None) -> Figure:
    """One attacked run in three panels, the attack windows ``[(start_s, end_s or None)]`` shaded.

    ``u_a(t)`` on the target axis (N m; it starts at ``r_a`` and decays as the attacker's copy
    self-stabilises); the true target angle against the controller's estimate (deg); the
    residual ``||y - C x_hat||`` on a log scale with ``mu``.
    """
    fig = _figure(3, 8.0)
    ax_u, ax_x, ax_r = fig.axes
    sym = {'roll': r'\phi', 'pitch': r'\theta', 'yaw': r'\psi'}.get(axis_name, axis_name)
    ax_u.plot(t_u, u_a_n_m, lw=1.0, label=f'$u_a$ ({axis_name})')
    ax_u.axhline(0.0, color='k', lw=0.5)
    ax_u.set_ylabel('$u_a$ (N m)')
    ax_u.set_title("Stealthy attack: the attacker's input, the deception, the residual")
    ax_x.plot(t, np.rad2deg(angle_rad), lw=1.0, label=rf'true ${sym}$')
    ax_x.plot(t, np.rad2deg(estimate_rad), '--', lw=1.0, label=rf'estimate $\hat{sym}$')
    ax_x.set_ylabel(f'{axis_name} (deg)')
    if residual is not None:
        ax_r.semilogy(t_residual, _log_floor(residual), lw=1.0, label=r'$\|y - C\hat x\|$')
    if mu is not None and mu > 0:
        ax_r.axhline(mu, color='k', ls='--', lw=0.8, label=rf'$\mu$ = {mu:.1e}')
    ax_r.set_ylabel('residual')
    ax_r.set_xlabel('time (s)')
    t_last = float(np.max(t)) if len(t) else 0.0
    for ax in fig.axes:
        for i, (start, end) in enumerate(windows):
            ax.axvspan(start, t_last if end is None else end, color='r', alpha=0.08,
                       label='attack' if i == 0 else None)
        ax.legend(loc='best', fontsize='small')
    return _save(fig, path)


def plot_epsilon_sweep(sweep: EpsilonSweep, path=None) -> Figure:
    """Peak residual and detection delay against ``eps`` (log ``eps``), with the guard boundary."""
    fig = _figure(2, 6.0)
    ax_p, ax_d = fig.axes
    eps = np.asarray(sweep.eps, dtype=float)
    keep = eps > 0
    ax_p.loglog(eps[keep], sweep.peak_residual[keep], 'o-', label='peak residual')
    ax_p.loglog(eps[keep], sweep.mu[keep], 'k--', lw=0.8, label=r'$\mu$')
    ax_p.set_ylabel(r'peak $\|y - C\hat x\|$')
    ax_p.set_title(r'Encoding-depth sweep ($\varepsilon$)')
    delay = np.asarray(sweep.detection_delay_s, dtype=float)
    detected = keep & np.isfinite(delay)
    ax_d.loglog(eps[detected], delay[detected], 'o-', label='detection delay')
    missed = keep & ~np.isfinite(delay)
    if np.any(missed):
        ax_d.plot(eps[missed], np.full(missed.sum(), sweep.fast_detection_s * 10), 'rx',
                  label='not detected')
    ax_d.axhline(sweep.fast_detection_s, color='k', ls=':', lw=0.8,
                 label=f'{sweep.fast_detection_s:g} s')
    ax_d.axhline(sweep.link_period_s, color='g', ls=':', lw=0.8, label='link period')
    ax_d.set_ylabel('detection delay (s)')
    ax_d.set_xlabel(r'$\varepsilon$')
    for ax in fig.axes:
        ax.axvline(sweep.eps_guard_free, color='r', ls='--', lw=0.8,
                   label=r'guard limit $0.5/|\xi|_{max}$')
        ax.axvline(DEFAULT_EPS, color='m', ls=':', lw=0.8, label=rf'default $\varepsilon$ = {DEFAULT_EPS:g}')
        ax.legend(loc='best', fontsize='small')
    return _save(fig, path)


def plot_attack_magnitude_sweep(sweep: AttackMagnitudeSweep, path=None) -> Figure:
    """Peak attitude deviation against ``r_a`` with the least-squares line and its R^2."""
    fig = _figure(1, 4.0)
    (ax,) = fig.axes
    r_a = np.asarray(sweep.r_a_n_m, dtype=float)
    dev_deg = np.rad2deg(sweep.peak_attitude_deviation_rad)
    ax.plot(r_a, dev_deg, 'o', label='peak deviation')
    grid = np.linspace(0.0, r_a.max(), 50)
    ax.plot(grid, np.rad2deg(sweep.slope_rad_per_n_m * grid + sweep.intercept_rad), '-',
            label=f'fit, $R^2$ = {sweep.r_squared:.6f}')
    axis = sweep.target_axis if isinstance(sweep.target_axis, str) else AXES[sweep.target_axis]
    ax.set_xlabel(r'$r_a$ (N m)')
    ax.set_ylabel(f'peak {axis} deviation (deg)')
    ax.set_title('Attack-magnitude sweep (encoding on)')
    ax.legend(loc='best')
    return _save(fig, path)
