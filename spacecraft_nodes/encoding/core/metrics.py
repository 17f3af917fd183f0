"""Pure scoring of the encoding layer from recorded arrays (simulation results or bag data).

Every function takes plain arrays sampled on a common, increasing time vector ``t`` (s) and
returns plain floats / lists, so ``spacecraft analyze`` can apply them to bag data.

Definitions
-----------
sync error at ``t_eval``
    ``max |xi - xi_hat|`` over the samples in ``[t0 + t_eval, t0 + t_eval + window)`` with
    ``t0 = t[0]`` (the start of the record) and ``window = 0.05 s``; a short window rather than one
    sample because the error oscillates with the attractor (``sync_error_at_0_3s``:
    ``t_eval = 0.3 s``).
residual floor
    ``max(max r over [t_s - pre_window, t_s), eps64 * max ||y|| over the same samples)`` where
    ``t_s`` is the injection instant and ``eps64 = 2.22e-16`` the float64 resolution: a residual
    below the rounding of the measurements it is computed from is not resolvable, so the floor is
    never taken below it (and an exactly zero residual gives a finite jump).  Without ``y`` the
    resolution term uses ``|y| = 1``.
residual jump (decades)
    ``log10(max r over [t_s, t_s + post_window] / residual floor)``.
detection delay
    First alarm latch (rising edge) at or after ``t_s`` minus ``t_s``; ``None`` if none.  A latch
    before ``t_s`` is a false alarm, reported by :func:`false_alarm_times`.
"""
from __future__ import annotations

from typing import Mapping

import numpy as np
from numpy.typing import ArrayLike
from spacecraft_nodes.errors import MetricsError

__all__ = [
    'MetricsError', 'FLOAT64_RESOLUTION', 'sync_error_at', 'sync_error_at_0_3s',
    'residual_floor', 'residual_jump_decades', 'alarm_latch_times', 'detection_delay_s',
    'false_alarm_times', 'first_crossing_time', 'relative_trajectory_difference',
    'peak_deviation', 'encoding_summary',
]

FLOAT64_RESOLUTION = float(np.finfo(float).eps)
SYNC_WINDOW_S = 0.05
PRE_WINDOW_S = 0.5
POST_WINDOW_S = 0.5


def _time(t: ArrayLike) -> np.ndarray:
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size == 0:
        raise MetricsError(f'time must be a non-empty 1-D array, got shape {t.shape}')
    if np.any(np.diff(t) <= 0):
        raise MetricsError('time must be strictly increasing')
    return t


def _series(t: np.ndarray, v: ArrayLike, name: str) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    if v.shape[:1] != t.shape:
        raise MetricsError(f'{name} has {v.shape[:1]} samples, time has {t.shape[0]}')
    return v


def _window(t: np.ndarray, start: float, stop: float, name: str, closed: bool = False):
    mask = (t >= start) & ((t <= stop) if closed else (t < stop))
    if not np.any(mask):
        raise MetricsError(f'no samples in the {name} window [{start:g}, {stop:g}) s')
    return mask


def sync_error_at(t: ArrayLike, xi: ArrayLike, xi_hat: ArrayLike, t_eval_s: float,
                  window_s: float = SYNC_WINDOW_S) -> float:
    """``max |xi - xi_hat|`` over ``[t[0] + t_eval_s, t[0] + t_eval_s + window_s)``."""
    t = _time(t)
    err = np.abs(_series(t, xi, 'xi') - _series(t, xi_hat, 'xi_hat'))
    start = t[0] + t_eval_s
    return float(np.max(err[_window(t, start, start + window_s, 'sync')]))


def sync_error_at_0_3s(t: ArrayLike, xi: ArrayLike, xi_hat: ArrayLike,
                       window_s: float = SYNC_WINDOW_S) -> float:
    """Sync error 0.3 s after the start of the record (module docstring)."""
    return sync_error_at(t, xi, xi_hat, 0.3, window_s)


def residual_floor(t: ArrayLike, residual: ArrayLike, t_attack_s: float,
                   pre_window_s: float = PRE_WINDOW_S, y: ArrayLike | None = None) -> float:
    """Pre-injection residual floor, bounded below by the float64 resolution of ``y``."""
    t = _time(t)
    r = _series(t, residual, 'residual')
    mask = _window(t, t_attack_s - pre_window_s, t_attack_s, 'pre-injection')
    if y is None:
        scale = 1.0
    else:
        y = _series(t, y, 'y')
        scale = float(np.max(np.linalg.norm(y[mask].reshape(int(mask.sum()), -1), axis=1)))
    return float(max(np.max(r[mask]), FLOAT64_RESOLUTION * scale))


def residual_jump_decades(t: ArrayLike, residual: ArrayLike, t_attack_s: float,
                          pre_window_s: float = PRE_WINDOW_S,
                          post_window_s: float = POST_WINDOW_S,
                          y: ArrayLike | None = None) -> float:
    """``log10(peak residual in [t_s, t_s + post] / residual floor)`` (module docstring)."""
    t = _time(t)
    r = _series(t, residual, 'residual')
    floor = residual_floor(t, r, t_attack_s, pre_window_s, y)
    post = _window(t, t_attack_s, t_attack_s + post_window_s, 'post-injection', closed=True)
    peak = float(np.max(r[post]))
    if peak <= 0:
        return float('-inf')
    return float(np.log10(peak / floor))


def alarm_latch_times(t: ArrayLike, alarm: ArrayLike) -> list[float]:
    """Times of the rising edges of a boolean alarm record (an alarm high at ``t[0]`` counts)."""
    t = _time(t)
    a = np.asarray(alarm, dtype=bool)
    if a.shape != t.shape:
        raise MetricsError(f'alarm has shape {a.shape}, time has {t.shape}')
    rising = a & ~np.concatenate([[False], a[:-1]])
    return [float(v) for v in t[rising]]


def detection_delay_s(t: ArrayLike, alarm: ArrayLike, t_attack_s: float) -> float | None:
    """First latch at or after ``t_attack_s`` minus ``t_attack_s``; ``None`` if never latched."""
    latches = [v for v in alarm_latch_times(t, alarm) if v >= t_attack_s - 1e-9]
    return None if not latches else latches[0] - t_attack_s


def false_alarm_times(t: ArrayLike, alarm: ArrayLike, t_attack_s: float | None) -> list[float]:
    """Latches before the injection (all latches when there is no attack)."""
    latches = alarm_latch_times(t, alarm)
    if t_attack_s is None or not np.isfinite(t_attack_s):
        return latches
    return [v for v in latches if v < t_attack_s - 1e-9]


def first_crossing_time(t: ArrayLike, residual: ArrayLike, mu: float,
                        t_from_s: float = -np.inf) -> float | None:
    """First sample time ``>= t_from_s`` with ``residual > mu`` (``None`` if none)."""
    t = _time(t)
    r = _series(t, residual, 'residual')
    hit = np.flatnonzero((t >= t_from_s) & (r > mu))
    return None if hit.size == 0 else float(t[hit[0]])


def relative_trajectory_difference(x: ArrayLike, x_ref: ArrayLike) -> float:
    """``max |x - x_ref| / max |x_ref|`` over all samples and states (the zero-cost figure)."""
    x = np.asarray(x, dtype=float)
    x_ref = np.asarray(x_ref, dtype=float)
    if x.shape != x_ref.shape:
        raise MetricsError(f'trajectories differ in shape: {x.shape} vs {x_ref.shape}')
    scale = float(np.max(np.abs(x_ref)))
    if scale == 0:
        raise MetricsError('the reference trajectory is identically zero')
    return float(np.max(np.abs(x - x_ref)) / scale)


def peak_deviation(x: ArrayLike, x_ref: ArrayLike, index: int | None = None) -> float:
    """``max_t |x(t) - x_ref(t)|`` for state ``index`` (all states when ``None``)."""
    d = np.abs(np.asarray(x, dtype=float) - np.asarray(x_ref, dtype=float))
    if index is not None:
        d = d[..., index]
    return float(np.max(d))


def encoding_summary(t: ArrayLike, xi: ArrayLike, xi_hat: ArrayLike, residual: ArrayLike,
                     alarm: ArrayLike | Mapping[str, ArrayLike], t_attack_s: float | None = None,
                     y: ArrayLike | None = None, pre_window_s: float = PRE_WINDOW_S,
                     post_window_s: float = POST_WINDOW_S) -> dict:
    """The ``encoding`` block of ``analyze --json`` plus ``alarms``.

    ``alarm`` is one boolean record or a mapping ``name -> record``; ``alarms`` lists, per name,
    the latch times.  Attack-dependent entries are ``None`` when ``t_attack_s`` is ``None``.
    """
    t = _time(t)
    records = alarm if isinstance(alarm, Mapping) else {'residual': alarm}
    alarms = {name: alarm_latch_times(t, a) for name, a in records.items()}
    out = {'sync_error_at_0_3s': sync_error_at_0_3s(t, xi, xi_hat),
           'residual_jump_decades': None, 'detection_delay_s': None,
           'residual_floor': None}
    if t_attack_s is not None and np.isfinite(t_attack_s):
        out['residual_floor'] = residual_floor(t, residual, t_attack_s, pre_window_s, y)
        out['residual_jump_decades'] = residual_jump_decades(t, residual, t_attack_s,
                                                             pre_window_s, post_window_s, y)
        delays = [detection_delay_s(t, a, t_attack_s) for a in records.values()]
        delays = [d for d in delays if d is not None]
        out['detection_delay_s'] = min(delays) if delays else None
    return {'encoding': out, 'alarms': alarms}
