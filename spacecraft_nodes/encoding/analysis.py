"""Analysis of the nonlinear-encoding layer, from the bag only.

Sections of ``spacecraft analyze --json`` (registered in :data:`spacecraft_nodes.analysis.SECTIONS`;
definitions in ``docs/analysis.md`` and :mod:`spacecraft_nodes.encoding.core.metrics`):

* ``encoding`` (:func:`encoding_section`, ``None`` for runs without the layer): synchronisation
  of the slave (``/plant/chua_sync`` against ``xi_hat`` of ``/controller/estimate``), the
  controller's residual around the injection of the stealthy attack (``/controller/residual``,
  the attack start from ``/network/stealthy_attack``), the detector's ``mu`` and detection delay
  (``/encoding_detector/alarm``), the guard activity, and the attack's effect (``encoding.attack``:
  the true target angle drifts, the deceived estimate does not).
* ``alarms`` (:func:`alarms_section`): for every recorded ``/<name>/alarm`` topic with an
  ``alarm`` channel, the times at which the alarm latched (rising edges), keyed by ``<name>``.

Every series is paired with the others by its ``header.stamp`` (sample time), never by position.
Two bags (encoded against unencoded) are compared by :mod:`spacecraft_nodes.encoding.compare`.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from spacecraft_nodes.analysis import json_number
from spacecraft_nodes.bag import RunData, Series
from spacecraft_nodes.encoding.core import metrics as em
from spacecraft_nodes.core.model import AXES

__all__ = ['encoding_section', 'alarms_section', 'encoding_text', 'encoding_figures',
           'paired', 'stamp_keys', 'attack_start_s', 'attack_windows', 'chua_state_from_xi']

_ANGLES = ('phi', 'theta', 'psi')
SYNC_THRESHOLD = 1e-2
SYNC_FIGURE_S = 2.0


def stamp_keys(series: Series) -> np.ndarray:
    """Integer microseconds of each sample's stamp (the pairing key; sample times are >= 1 us apart)."""
    return np.round(series.stamp_s * 1e6).astype(np.int64)


def paired(*series: Series):
    """``(t_s, [index arrays])`` of the stamps common to all ``series`` (first occurrence each)."""
    keys = [stamp_keys(s) for s in series]
    common = keys[0]
    for k in keys[1:]:
        common = np.intersect1d(common, k)
    common = np.unique(common)
    idx = []
    for k in keys:
        uniq, first = np.unique(k, return_index=True)
        idx.append(first[np.searchsorted(uniq, common)])
    return common * 1e-6, idx


def _nonempty(run: RunData, topic: str) -> Series | None:
    """The topic's series in stamp order, one sample per stamp (the first recorded), or None.

    Stamps may arrive out of order (link jitter) or twice (duplication); every metric here wants
    a strictly increasing sample time.
    """
    s = run.get(topic)
    if s is None or not len(s):
        return None
    keys = stamp_keys(s)
    if np.all(np.diff(keys) > 0):
        return s
    _, first = np.unique(keys, return_index=True)
    return Series(s.topic, s.stamp_s[first], s.log_s[first], s.values[first], s.columns)


def attack_start_s(run: RunData) -> float | None:
    """First sample at which the Lemma-1 attacker is active (``/network/stealthy_attack``)."""
    truth = _nonempty(run, '/network/stealthy_attack')
    if truth is None:
        return None
    active = np.flatnonzero(truth.column('active') > 0.5)
    return None if active.size == 0 else float(truth.stamp_s[active[0]])


def _first_time_always_below(t, err, level):
    """First ``t`` from which ``err <= level`` (strictly below for level 0: ``== 0``) holds to the end."""
    bad = np.flatnonzero(err > level)
    if bad.size == 0:
        return float(t[0])
    if bad[-1] == len(t) - 1:
        return None
    return float(t[bad[-1] + 1])


def _sync_block(run: RunData) -> dict | None:
    sync, est = _nonempty(run, '/plant/chua_sync'), _nonempty(run, '/controller/estimate')
    if sync is None or est is None or 'xi_hat' not in est.columns:
        return None
    t, (i, j) = paired(sync, est)
    if t.size == 0:
        return None
    xi, xi_hat = sync.column('xi')[i], est.column('xi_hat')[j]
    err = np.abs(xi - xi_hat)
    out = {'sync_error_at_0_3s': None, 'sync_error_at_1s': None,
           'sync_error_final': json_number(np.max(err[t >= t[-1] - em.SYNC_WINDOW_S])),
           'sync_below_1e_2_from_s': _first_time_always_below(t, err, SYNC_THRESHOLD),
           'sync_exact_from_s': _first_time_always_below(t, err, 0.0)}
    for key, at in (('sync_error_at_0_3s', 0.3), ('sync_error_at_1s', 1.0)):
        try:
            out[key] = json_number(em.sync_error_at(t, xi, xi_hat, at))
        except em.MetricsError:
            pass
    return out


def _alarm_record(run: RunData):
    alarm = _nonempty(run, '/encoding_detector/alarm')
    if alarm is None:
        return None
    return alarm


def _residual_block(run: RunData, t_attack: float | None) -> dict:
    res = _nonempty(run, '/controller/residual')
    out = {'mu': None, 'residual_max': None, 'residual_floor': None,
           'residual_peak_after_attack': None, 'residual_jump_decades': None,
           'residual_peak_over_mu_decades': None, 'detection_delay_s': None,
           'false_alarms_s': None}
    if res is None:
        return out
    t_r, r = res.stamp_s, res.column('residual')
    out['residual_max'] = json_number(np.max(r))
    alarm = _alarm_record(run)
    mu = None
    if alarm is not None:
        mus = alarm.column('mu')
        mus = mus[np.isfinite(mus)]
        mu = json_number(mus[-1]) if mus.size else None
        out['mu'] = mu
        out['false_alarms_s'] = em.false_alarm_times(alarm.stamp_s, alarm.column('alarm') > 0.5,
                                                     t_attack)
    if t_attack is None:
        return out
    meas = _nonempty(run, '/controller/measurement')
    if meas is not None:
        t, (i, j) = paired(res, meas)
        r_p, y = r[i], meas.values[j]
    else:
        t, r_p, y = t_r, r, None
    pre = min(em.PRE_WINDOW_S, t_attack - float(t[0]))
    if pre > 0:
        try:
            out['residual_floor'] = em.residual_floor(t, r_p, t_attack, pre, y)
            out['residual_jump_decades'] = json_number(em.residual_jump_decades(
                t, r_p, t_attack, pre, em.POST_WINDOW_S, y))
        except em.MetricsError:
            pass
    post = (t_r >= t_attack - 1e-9) & (t_r <= t_attack + em.POST_WINDOW_S + 1e-9)
    if post.any():
        peak = float(np.max(r[post]))
        out['residual_peak_after_attack'] = json_number(peak)
        if mu and peak > 0:
            out['residual_peak_over_mu_decades'] = json_number(math.log10(peak / mu))
    if alarm is not None:
        delay = em.detection_delay_s(alarm.stamp_s, alarm.column('alarm') > 0.5, t_attack)
        out['detection_delay_s'] = None if delay is None else round(float(delay), 9)  # stamps: ns
    return out


def _attack_block(run: RunData, t_attack: float) -> dict | None:
    truth = _nonempty(run, '/network/stealthy_attack')
    state = _nonempty(run, '/plant/state_truth')
    est = _nonempty(run, '/controller/estimate')
    if truth is None or state is None:
        return None
    k0 = int(np.flatnonzero(truth.column('active') > 0.5)[0])
    u_a0 = np.array([truth.column(c)[k0] for c in ('u_a_x', 'u_a_y', 'u_a_z')])
    axis = int(np.argmax(np.abs(u_a0)))
    angle = _ANGLES[axis]
    out = {'start_s': t_attack, 'target_axis': AXES[axis], 'r_a_n_m': json_number(u_a0[axis]),
           'injected_deviation_deg': json_number(np.rad2deg(np.max(np.abs(
               truth.column(f'x_a_{angle}')[k0:])))),
           'true_angle_change_deg': None, 'estimate_change_deg': None,
           'deception_gap_deg': None}
    post = state.stamp_s >= t_attack - 1e-9
    theta = state.column(angle)[post]
    out['true_angle_change_deg'] = json_number(np.rad2deg(theta[-1] - theta[0]))
    if est is not None:
        t, (i, j) = paired(state, est)
        keep = t >= t_attack - 1e-9
        th, th_hat = state.column(angle)[i][keep], est.column(angle)[j][keep]
        if th.size:
            out['estimate_change_deg'] = json_number(np.rad2deg(th_hat[-1] - th_hat[0]))
            out['deception_gap_deg'] = json_number(np.rad2deg(np.max(np.abs(th - th_hat))))
    return out


def _scenario_encoding(run: RunData) -> dict:
    s = run.scenario or {}
    enc = s.get('encoding') or {}
    return {'enabled': bool(enc.get('enabled', False)), 'eps': enc.get('eps'),
            'start_s': enc.get('start_s')}


def encoding_section(run: RunData) -> dict | None:
    """The ``encoding`` block (``None`` if the run has neither circuits nor the observer)."""
    sync = _sync_block(run)
    if sync is None and _nonempty(run, '/controller/residual') is None:
        return None
    t_attack = attack_start_s(run)
    out = _scenario_encoding(run)
    out.update(sync or {'sync_error_at_0_3s': None, 'sync_error_at_1s': None,
                        'sync_error_final': None, 'sync_below_1e_2_from_s': None,
                        'sync_exact_from_s': None})
    out['attack_start_s'] = t_attack
    out['attack_windows_s'] = [[start, end] for start, end in attack_windows(run)]
    out.update(_residual_block(run, t_attack))
    out['encoder_guard_count'] = run.counts.get('/controller/encoding_guard', 0)
    out['decoder_guard_count'] = run.counts.get('/plant/encoding_guard', 0)
    out['attack'] = _attack_block(run, t_attack) if t_attack is not None else None
    return out


def alarms_section(run: RunData) -> dict | None:
    """Latch times (s) of every recorded ``/<name>/alarm`` topic with an ``alarm`` channel."""
    out = {}
    for topic, series in sorted(run.series.items()):
        if not topic.endswith('/alarm') or 'alarm' not in series.columns or not len(series):
            continue
        name = topic.strip('/')[:-len('/alarm')] or topic
        series = _nonempty(run, topic)
        out[name] = em.alarm_latch_times(series.stamp_s, series.column('alarm') > 0.5)
    return out or None


def _fmt(v, spec='.2e'):
    return 'n/a' if v is None else format(v, spec)


def encoding_text(doc: dict) -> list[str]:
    """Summary lines for ``spacecraft analyze`` (text mode)."""
    enc = doc.get('encoding')
    lines = []
    if enc:
        state = f"eps {enc['eps']} from {enc['start_s']} s" if enc.get('enabled') else 'off'
        lines.append(f"encoding: {state}; sync |xi - xi_hat| {_fmt(enc['sync_error_at_0_3s'])} at "
                     f"0.3 s, < 1e-2 from {_fmt(enc['sync_below_1e_2_from_s'], '.3f')} s, exact from "
                     f"{_fmt(enc['sync_exact_from_s'], '.3f')} s; guard clips "
                     f"{enc['encoder_guard_count']}/{enc['decoder_guard_count']} (encoder/decoder)")
        a = enc.get('attack')
        if a:
            delay = enc['detection_delay_s']
            lines.append(
                f"stealthy attack at {a['start_s']:.3f} s ({a['target_axis']}, r_a {a['r_a_n_m']:g} N m): "
                f"residual jump {_fmt(enc['residual_jump_decades'], '.1f')} decades (peak "
                f"{_fmt(enc['residual_peak_after_attack'])}, mu {_fmt(enc['mu'])}), "
                + ('no alarm' if delay is None else f'alarm after {delay:.3f} s')
                + f"; true {a['target_axis']} {_fmt(a['true_angle_change_deg'], '+.3f')} deg, "
                  f"estimate {_fmt(a['estimate_change_deg'], '+.3f')} deg")
        elif enc.get('residual_max') is not None:
            fa = enc['false_alarms_s']
            alarms = ('no detector' if fa is None else 'no false alarm' if not fa
                      else f"false alarms at {', '.join(f'{v:.3f}' for v in fa)} s")
            lines.append(f"no attack: residual max {_fmt(enc['residual_max'])}, mu {_fmt(enc['mu'])}, "
                         f"{alarms}")
    for name, times in (doc.get('alarms') or {}).items():
        lines.append(f"alarm {name}: " + (', '.join(f'latched at {v:.3f} s' for v in times)
                                          if times else 'never latched'))
    return lines


def chua_state_from_xi(t_s: np.ndarray, xi: np.ndarray, params) -> np.ndarray:
    """The master's full state ``(x, y, z)`` at the samples ``t_s``, from ``xi = x`` alone.

    Inverts the circuit's first two equations (plant time, ``s`` = ``time_scale``)::

        x' = s alpha (y - x - g(x))   =>   y = x' / (s alpha) + x + g(x)
        y' = s (x - y + z)            =>   z = y' / s - x + y

    with ``g(x) = m1 x + (m0 - m1)(|x + Bp| - |x - Bp|) / 2`` and the derivatives by the
    fourth-order central difference ``(f[k-2] - 8 f[k-1] + 8 f[k+1] - f[k+2]) / (12 h)`` (second
    order at the two samples of each end, ``numpy.gradient``); a local reconstruction, so its error
    stays at the finite-difference level however long the run (it never integrates the chaotic
    circuit), largest where ``x`` crosses a breakpoint ``+-Bp`` (``g`` has a corner there).
    ``params`` is a :class:`~.core.chua.ChuaParameters`; ``t_s`` must be evenly spaced.
    """
    t_s, x = np.asarray(t_s, dtype=float), np.asarray(xi, dtype=float)
    s = float(params.time_scale)
    g = params.m1 * x + 0.5 * (params.m0 - params.m1) * (np.abs(x + params.bp) - np.abs(x - params.bp))
    y = _derivative(x, t_s) / (s * params.alpha) + x + g
    z = _derivative(y, t_s) / s - x + y
    return np.column_stack([x, y, z])


def _derivative(f: np.ndarray, t_s: np.ndarray) -> np.ndarray:
    """``df/dt`` on evenly spaced samples (see :func:`chua_state_from_xi`)."""
    d = np.gradient(f, t_s, edge_order=2)
    if len(f) >= 5:
        h = (t_s[-1] - t_s[0]) / (len(t_s) - 1)
        d[2:-2] = (f[:-4] - 8.0 * f[1:-3] + 8.0 * f[3:-1] - f[4:]) / (12.0 * h)
    return d


def _chua_parameters(run: RunData):
    """The run's circuit parameters (the scenario recorded in the bag), or None."""
    from spacecraft_nodes.encoding.core.chua import ChuaParameters
    from spacecraft_nodes.encoding.scenario import ChuaSpec

    raw = run.scenario.get('chua')
    if not isinstance(raw, dict):
        return None
    c = ChuaSpec.model_validate(raw)
    return ChuaParameters(alpha=c.alpha, beta=c.beta, m0=c.m0, m1=c.m1, bp=c.bp,
                          time_scale=c.time_scale)


def attack_windows(run: RunData) -> list[tuple[float, float | None]]:
    """``(start_s, end_s)`` of every stretch in which the Lemma-1 attacker was active
    (``end_s`` None: still active at the end of the recording)."""
    truth = _nonempty(run, '/network/stealthy_attack')
    if truth is None:
        return []
    active = truth.column('active') > 0.5
    edges = np.flatnonzero(np.diff(np.concatenate([[False], active, [False]]).astype(int)))
    t = truth.stamp_s
    return [(float(t[a]), float(t[b]) if b < len(t) else None)
            for a, b in zip(edges[::2], edges[1::2])]


def encoding_figures(run: RunData, doc: dict, out_dir: Path) -> list[Path]:
    """The layer's figures of one run:

    * ``encoding_sync.png``: xi and xi_hat overlaid, |xi - xi_hat| on a log scale (first 2 s,
      the acquisition: afterwards the error is exactly 0);
    * ``encoding_attractor.png``: the master's double scroll, ``(x, y, z)`` reconstructed from the
      recorded ``xi`` (:func:`chua_state_from_xi`), the whole run;
    * ``encoding_attack.png`` (runs with a stealthy attack): ``u_a(t)`` on the target axis (the
      attacker's self-stabilisation, ``u_a -> 0``), the true and estimated target angle and the
      residual against ``mu``, from shortly before the first attack to the end of the run.
    """
    from spacecraft_nodes.encoding.plots import plot_attack, plot_attractor, plot_sync

    out: list[Path] = []
    sync, est = _nonempty(run, '/plant/chua_sync'), _nonempty(run, '/controller/estimate')
    if sync is None:
        return out
    if est is not None and 'xi_hat' in est.columns:
        t, (i, j) = paired(sync, est)
        keep = t <= t[0] + SYNC_FIGURE_S
        path = Path(out_dir) / 'encoding_sync.png'
        plot_sync(t[keep], sync.column('xi')[i][keep], est.column('xi_hat')[j][keep], path=path)
        out.append(path)
    params = _chua_parameters(run)
    if params is not None and len(sync) >= 3:
        path = Path(out_dir) / 'encoding_attractor.png'
        plot_attractor(chua_state_from_xi(sync.stamp_s, sync.column('xi'), params), path=path)
        out.append(path)
    windows = attack_windows(run)
    truth, state = _nonempty(run, '/network/stealthy_attack'), _nonempty(run, '/plant/state_truth')
    if windows and est is not None and state is not None:
        axis = str(run.scenario.get('stealthy_attack', {}).get('target_axis') or 'pitch')
        k = AXES.index(axis) if axis in AXES else 1
        angle = _ANGLES[k]
        t0 = max(float(truth.stamp_s[0]), windows[0][0] - 0.2 * (truth.stamp_s[-1] - windows[0][0]))
        t, (i, j) = paired(state, est)
        keep = t >= t0 - 1e-9
        residual = _nonempty(run, '/controller/residual')
        alarm = _alarm_record(run)
        mu = float(alarm.column('mu')[-1]) if alarm is not None and len(alarm) else None
        tk = truth.stamp_s >= t0 - 1e-9
        path = Path(out_dir) / 'encoding_attack.png'
        plot_attack(truth.stamp_s[tk], truth.column(f'u_a_{"xyz"[k]}')[tk],
                    t[keep], state.column(angle)[i][keep], est.column(angle)[j][keep],
                    None if residual is None else residual.stamp_s[residual.stamp_s >= t0 - 1e-9],
                    None if residual is None else residual.column('residual')[residual.stamp_s >= t0 - 1e-9],
                    mu, windows, axis_name=axis, path=path)
        out.append(path)
    return out
