"""The ``secure_estimation`` section of ``spacecraft analyze``, its text and figures.

Everything is computed from the bag: the estimator's outputs (``/secure_estimator/*``), the
ground truth of the attacks the network applied (``/network/attack_truth``), the true state
(``/plant/state_truth``) and the received measurement (``/controller/measurement``).  The
scenario stored in the bag supplies only the suite (for ``C``), the sample time and the attack
budget ``M`` - never the attack schedule: attacked sensors and the attack window are read from
the ground-truth topic.

* Attacked sensors: every channel whose ``a_i(k)`` is non-zero in some sample;
  ``attack_start_s`` / ``attack_end_s``: the first and last sample with a non-zero ``a``.
* An *attack sample* is an estimator sample ``k`` with some ``a_i(k) != 0``; the sensors attacked
  at ``k`` are those with ``a_i(k) != 0`` (a zero offset is no attack, e.g. a sinusoid at its
  onset).  Consecutive attack samples with the same attacked set form an *attack episode*
  (several attacks one after the other give several episodes).
* ``decoded_correct_fraction``: share of the attack samples whose trusted subset ``sigma(k)``
  contains none of the sensors attacked at ``k`` (per episode with
  :func:`spacecraft_nodes.secure_estimation.core.metrics.decoded_correct_fraction`, weighted by its length).
* ``state_error_rms``: RMS of ``x_hat - x`` over the attack samples (without an attack: over the
  whole run), in deg for angles and deg/s for rates
  (:func:`~spacecraft_nodes.secure_estimation.core.metrics.state_error_rms`).
* ``residual_check`` (when ``/secure_estimator/residual_flags`` is recorded): the sensors the
  per-sensor residual checks flagged, against the sensors attacked at the same sample
  (:func:`residual_check_metrics`).

Field reference: ``docs/analysis.md``, section "secure_estimation".
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from spacecraft_nodes.analysis import json_number
from spacecraft_nodes.bag import RunData
from spacecraft_nodes.core.model import STATE_NAMES
from spacecraft_nodes.core.sensors import degree_unit
from spacecraft_nodes.secure_estimation.core.metrics import decoded_correct_fraction, state_error_rms

__all__ = ['secure_estimation_metrics', 'secure_estimation_text', 'secure_estimation_figures',
           'residual_check_metrics', 'DECODED_CORRECTLY_THRESHOLD', 'FIGURE_NAME']

DECODED_CORRECTLY_THRESHOLD = 0.99
"""``decoded_correctly`` is ``decoded_correct_fraction >= 0.99`` (the core sweep's verdict)."""
FIGURE_NAME = 'secure_estimation.png'


def _ticks(series, sample_time_s: float) -> np.ndarray:
    return np.rint(series.stamp_s / sample_time_s).astype(np.int64)


def _rows_at(series, ticks: np.ndarray, sample_time_s: float) -> np.ndarray:
    """Row index of ``series`` for every tick (first message of that stamp; -1 if none)."""
    own = _ticks(series, sample_time_s)
    first = {}
    for i, k in enumerate(own.tolist()):
        first.setdefault(k, i)
    return np.array([first.get(int(k), -1) for k in ticks], dtype=np.int64)


def _rms(v: np.ndarray) -> float:
    return float(math.sqrt(np.mean(np.square(v)))) if v.size else float('nan')


def _suite(run: RunData):
    from spacecraft_nodes.core.sensors import sensor_suite

    return sensor_suite((run.scenario.get('plant') or {}).get('sensors', 'six'))


def _excluded_from_name(name: str) -> tuple[int, ...]:
    return tuple(int(p) for p in name.split('_')[1:])


class _Data:
    """The estimator's samples aligned with the truth, the attacks and the measurement."""

    def __init__(self, run: RunData):
        sc = run.scenario
        self.Ts = float(sc.get('sample_time_s', 0.1))
        self.suite = _suite(run)
        est = run.get('/secure_estimator/state')
        trusted = run.get('/secure_estimator/trusted_subset')
        # only samples for which every estimator output was recorded (a run interrupted mid-tick
        # may end with a partial set)
        present = _rows_at(trusted, _ticks(est, self.Ts), self.Ts) >= 0
        for topic in ('/secure_estimator/scores', '/secure_estimator/suspected_sensors',
                      '/secure_estimator/residual_flags'):
            other = run.get(topic)
            if other is not None:
                present &= _rows_at(other, _ticks(est, self.Ts), self.Ts) >= 0
        self.t = est.stamp_s[present]
        self.ticks = _ticks(est, self.Ts)[present]
        self.x_hat = est.values[present][:, [est.columns.index(n) for n in STATE_NAMES]]
        self.trusted = trusted.values[_rows_at(trusted, self.ticks, self.Ts)] > 0.5
        self.names = tuple(trusted.columns)
        scores = run.get('/secure_estimator/scores')
        self.pi = scores.values[_rows_at(scores, self.ticks, self.Ts)] if scores is not None else None
        self.score_names = tuple(scores.columns) if scores is not None else ()
        flags = run.get('/secure_estimator/residual_flags')   # absent in older bags
        self.residual_flags = None if flags is None else \
            flags.values[_rows_at(flags, self.ticks, self.Ts)] > 0.5
        susp = run.get('/secure_estimator/suspected_sensors')
        self.suspected = susp.values[_rows_at(susp, self.ticks, self.Ts)] > 0.5 if susp is not None \
            else np.zeros_like(self.trusted)
        truth = run.get('/plant/state_truth')       # absent in a `spacecraft replay` bag
        self.x_true = np.full_like(self.x_hat, np.nan)
        self.keep = np.zeros(len(self.t), dtype=bool)
        if truth is not None and len(truth):
            rows = _rows_at(truth, self.ticks, self.Ts)
            self.keep = rows >= 0
            self.x_true[self.keep] = truth.values[rows[self.keep]][
                :, [truth.columns.index(n) for n in STATE_NAMES]]
        meas = run.get('/controller/measurement')
        self.y = np.full((len(self.t), len(self.names)), np.nan)
        if meas is not None and len(meas):
            r = _rows_at(meas, self.ticks, self.Ts)
            self.y[r >= 0] = meas.values[r[r >= 0]][:, :len(self.names)]
        att = run.get('/network/attack_truth')
        self.has_truth = att is not None and len(att) > 0
        self.a = np.zeros((len(self.t), len(self.names)))
        self.attacked = ()
        self.window = None
        if self.has_truth:
            nonzero = np.any(att.values != 0.0, axis=0)
            self.attacked = tuple(int(i) + 1 for i in np.flatnonzero(nonzero))
            active = np.any(att.values != 0.0, axis=1)
            if active.any():
                t_att = att.stamp_s[active]
                self.window = (float(t_att.min()), float(t_att.max()))
            r = _rows_at(att, self.ticks, self.Ts)
            self.a[r >= 0] = att.values[r[r >= 0]][:, :len(self.names)]


def _episodes(d: _Data, active: np.ndarray) -> list[dict]:
    """Maximal runs of consecutive estimator samples attacked on the same sensor set, each scored
    with :func:`~spacecraft_nodes.secure_estimation.core.metrics.decoded_correct_fraction`."""
    keys = [tuple(int(i) + 1 for i in np.flatnonzero(row)) for row in active]
    out = []
    k = 0
    while k < len(keys):
        if not keys[k]:
            k += 1
            continue
        j = k
        while j + 1 < len(keys) and keys[j + 1] == keys[k]:
            j += 1
        seg = slice(k, j + 1)
        t = d.t[seg]
        frac = decoded_correct_fraction(t, d.trusted[seg], keys[k], float(t[0]))
        clean = ~np.any(d.trusted[seg][:, [i - 1 for i in keys[k]]], axis=1)
        bad = np.flatnonzero(~clean)
        first = 0 if bad.size == 0 else int(bad[-1]) + 1
        out.append({'sensors': list(keys[k]), 'start_s': float(t[0]), 'end_s': float(t[-1]),
                    'samples': int(j - k + 1), 'decoded_correct_fraction': frac,
                    'isolation_delay_s': None if first >= len(t) else float(t[first] - t[0])})
        k = j + 1
    return out


def residual_check_metrics(t: np.ndarray, flags: np.ndarray, active: np.ndarray) -> dict:
    """The residual flags ``flags`` (K, N) against the attacked sensors ``active`` (K, N).

    ``detected_fraction``: share of the attack samples at which every sensor attacked at ``k``
    is flagged; ``clean_flag_samples``: samples with a flag on a sensor not attacked at ``k``
    (``..._before_attack``: those before the first attack sample); ``first_detection_s``: the
    first flag of an attacked sensor while it is attacked.
    """
    attacking = active.any(axis=1)
    wrong = np.any(flags & ~active, axis=1)
    first_attack = int(np.argmax(attacking)) if attacking.any() else len(t)
    hit = np.flatnonzero(np.any(flags & active, axis=1))
    n = flags.shape[1]
    out = {
        'flagged_sensors': [int(i) + 1 for i in np.flatnonzero(flags.any(axis=0))],
        'flagged_samples': int(flags.any(axis=1).sum()),
        'clean_flag_samples': int(wrong.sum()),
        'clean_flag_samples_before_attack': int(wrong[:first_attack].sum()),
        'first_detection_s': float(t[hit[0]]) if hit.size else None,
    }
    if attacking.any():
        idx = np.flatnonzero(attacking)
        out['detected_fraction'] = float(np.all(flags[idx] | ~active[idx], axis=1).mean())
        out['flagged_fraction_post_attack'] = {
            str(i + 1): float(flags[idx, i].mean()) for i in range(n) if flags[idx, i].any()}
    else:
        out['detected_fraction'] = None
        out['flagged_fraction_post_attack'] = {}
    return out


def _error_block(t, x_true, x_hat, mask) -> dict | None:
    ok = mask & np.all(np.isfinite(x_true), axis=1) & np.all(np.isfinite(x_hat), axis=1)
    if not ok.any():
        return None
    return state_error_rms(t[ok], x_true[ok], x_hat[ok]).to_dict()


def secure_estimation_metrics(run: RunData) -> dict | None:
    """The ``secure_estimation`` section, or ``None`` for a run without the secure estimator."""
    est = run.get('/secure_estimator/state')
    if est is None or len(est) == 0 or run.get('/secure_estimator/trusted_subset') is None:
        return None
    d = _Data(run)
    if len(d.t) == 0:
        return None
    suite = d.suite
    sc = run.scenario.get('secure_estimator') or {}
    n_sensors = len(d.names)
    level1 = [tuple(i for i in range(1, n_sensors + 1) if i not in _excluded_from_name(n))
              for n in d.score_names]
    out = {
        'suite': suite.name,
        'attacks_budget': sc.get('attacks'),
        'sensors': list(d.names),
        'samples': int(len(d.t)),
        'candidate_subsets': [list(S) for S in level1],
        'attack_truth_recorded': bool(d.has_truth),
        'attacked_sensors': list(d.attacked),
        'attacked_channels': [d.names[i - 1] for i in d.attacked],
        'attack_start_s': None if d.window is None else d.window[0],
        'attack_end_s': None if d.window is None else d.window[1],
    }
    active = d.a != 0.0                                   # (K, N): sensor attacked at sample k
    attacking = active.any(axis=1)
    out['attack_samples'] = int(attacking.sum())
    final = np.flatnonzero(~d.trusted[-1]) + 1
    out['excluded_sensors_final'] = [int(i) for i in final]
    if attacking.any():
        episodes = _episodes(d, active)
        out['attack_episodes'] = episodes
        frac = sum(e['decoded_correct_fraction'] * e['samples'] for e in episodes) / \
            sum(e['samples'] for e in episodes)
        out['decoded_correct_fraction'] = float(frac)
        out['decoded_correctly'] = bool(frac >= DECODED_CORRECTLY_THRESHOLD)
        delays = [e['isolation_delay_s'] for e in episodes]
        out['isolation_delay_s'] = None if any(v is None for v in delays) else max(delays)
        idx = np.flatnonzero(attacking)
        excl = ~d.trusted[idx]
        out['excluded_fraction_post_attack'] = {
            str(i + 1): float(excl[:, i].mean()) for i in range(n_sensors) if excl[:, i].any()}
        out['suspected_fraction_post_attack'] = {
            str(i + 1): float(d.suspected[idx, i].mean()) for i in range(n_sensors)
            if d.suspected[idx, i].any()}
        err_mask = attacking
        out['error_window'] = 'attack'
    else:
        out['attack_episodes'] = []
        out['decoded_correct_fraction'] = None
        out['decoded_correctly'] = None
        out['isolation_delay_s'] = None
        err_mask = np.ones(len(d.t), dtype=bool)
        out['error_window'] = 'run'
    out['state_error_rms'] = _error_block(d.t, d.x_true, d.x_hat, err_mask)
    # the controller's own state, C^+ y of the received sample, for comparison
    rows_ok = np.all(np.isfinite(d.y), axis=1)
    x_ls = np.full_like(d.x_hat, np.nan)
    x_ls[rows_ok] = d.y[rows_ok] @ np.linalg.pinv(suite.C).T
    out['least_squares_state_error_rms'] = _error_block(d.t, d.x_true, x_ls, err_mask)
    channels = []
    for i in d.attacked:
        row = suite.C[i - 1]
        unit = degree_unit(suite.units[i - 1])
        m = active[:, i - 1] & d.keep
        true_i, hat_i = d.x_true[m] @ row, d.x_hat[m] @ row
        a_i, y_i = d.a[m, i - 1], d.y[m, i - 1]
        att_rms = math.degrees(_rms(a_i))
        err_rms = math.degrees(_rms(hat_i - true_i))
        ok_y = np.isfinite(y_i)
        channels.append({
            'sensor': i, 'channel': d.names[i - 1], 'unit': unit,
            'attack_rms': json_number(att_rms),
            'estimate_error_rms': json_number(err_rms),
            'measurement_error_rms': json_number(math.degrees(_rms(y_i[ok_y] - true_i[ok_y]))),
            'attack_tracking_ratio': json_number(err_rms / att_rms) if att_rms > 0 else None,
        })
    out['attacked_channel_errors'] = channels
    out['mode'] = sc.get('mode', 'recursive')
    if d.residual_flags is not None:
        out['residual_check'] = residual_check_metrics(d.t, d.residual_flags, active)
    return out


def secure_estimation_text(doc: dict) -> list[str]:
    """Summary lines of the section (``analysis.TEXT_FORMATTERS``)."""
    s = doc.get('secure_estimation')
    if not s:
        return []
    mode = ', window mode' if s.get('mode') == 'window' else ''
    head = (f"secure estimation ({s['suite']}, M = {s['attacks_budget']}, {s['samples']} samples"
            f"{mode}): ")
    if not s['attacked_sensors']:
        lines = [head + ('no sensor attack in the ground truth' if s['attack_truth_recorded']
                         else 'no attack ground truth recorded')]
    else:
        who = ', '.join(f'{i} ({c})' for i, c in zip(s['attacked_sensors'], s['attacked_channels']))
        delay = s['isolation_delay_s']
        frac = s['decoded_correct_fraction']
        if frac is None:  # no attacked sample reached the estimator (e.g. refused on the link)
            lines = [head + f"attack on sensor {who} from {s['attack_start_s']:.1f} s: no attack "
                     f"sample reached the estimator"]
            return lines
        verdict = 'decoded correctly' if s['decoded_correctly'] else (
            'decoder FOOLED' if frac <= 1.0 - DECODED_CORRECTLY_THRESHOLD else
            'decoded correctly only in part')
        n_ep = len(s.get('attack_episodes') or ())
        onset = 'after onset' if n_ep <= 1 else f'after onset, worst of {n_ep} attack episodes'
        lines = [head + f"attack on sensor {who} from {s['attack_start_s']:.1f} s; the trusted "
                 f"subset excludes the attacked sensor in {100 * frac:.1f} % of "
                 f"{s['attack_samples']} attack samples -> {verdict}"
                 + ('' if delay is None else f' (isolated {delay:.1f} s {onset})')]
    e, ls = s.get('state_error_rms'), s.get('least_squares_state_error_rms')
    if e:
        where = 'after the attack' if s['error_window'] == 'attack' else 'over the run'
        lines.append(f"  x_hat error RMS {where}: {e['angles_deg']:.4f} deg (angles), "
                     f"{e['rates_deg_s']:.4f} deg/s (rates)"
                     + (f"; the controller's C+y: {ls['angles_deg']:.4f} deg, "
                        f"{ls['rates_deg_s']:.4f} deg/s" if ls else ''))
    rc = s.get('residual_check')
    if rc:
        flagged = ', '.join(map(str, rc['flagged_sensors'])) or 'none'
        det = rc['detected_fraction']
        lines.append(f"  residual checks: flagged sensors {flagged}"
                     + ('' if det is None else f"; every attacked sensor flagged in "
                        f"{100 * det:.1f} % of the attack samples")
                     + f"; {rc['clean_flag_samples']} samples flag a sensor not attacked then "
                       f"({rc['clean_flag_samples_before_attack']} before the attack)")
    for c in s.get('attacked_channel_errors', []):
        ratio = c['attack_tracking_ratio']
        verdict = '' if ratio is None else (' -> x_hat follows the attack' if ratio > 0.5
                                            else ' -> attack rejected')
        lines.append(f"  sensor {c['sensor']} {c['channel']}: attack RMS {c['attack_rms']:.4f} "
                     f"{c['unit']}, x_hat error on the channel {c['estimate_error_rms']:.4f} "
                     f"{c['unit']}" + ('' if ratio is None else f' (ratio {ratio:.3f})') + verdict)
    return lines


def secure_estimation_figures(run: RunData, doc: dict, out_dir: Path) -> list[Path]:
    """``secure_estimation.png`` (``plots.FIGURES``): level-1 scores on a log scale, the sensor(s)
    left out by ``sigma(k)`` against the attacked sensor, and true value, secure estimate and
    received measurement on the (first) attacked channel.  Only for runs with an attack."""
    from spacecraft_nodes.secure_estimation.plots import plot_decoder_case

    s = doc.get('secure_estimation')
    if not s or not s['attacked_sensors'] or s['attack_start_s'] is None:
        return []
    d = _Data(run)
    if d.pi is None:
        return []
    sensor = s['attacked_sensors'][0]
    row = d.suite.C[sensor - 1]
    m = d.keep
    n_excl = int(len(d.names) - d.trusted[0].sum())
    excluded = np.array([np.flatnonzero(~tr)[:n_excl] + 1 for tr in d.trusted[m]])
    labels = ['excl. ' + ','.join(map(str, _excluded_from_name(n))) for n in d.score_names]
    unit = degree_unit(d.suite.units[sensor - 1])
    # one decimal: 98.6 % must not read "99 %" beside a verdict drawn at 99 %
    verdict = ('attack rejected' if s['decoded_correctly'] else 'decoder fooled') + \
        f" ({100 * s['decoded_correct_fraction']:.1f} % of the attack samples decoded correctly;" \
        f" verdict threshold {100 * DECODED_CORRECTLY_THRESHOLD:g} %)"
    title = (f"{doc.get('scenario')} (suite '{d.suite.name}'): attack on sensor {sensor} "
             f"({d.names[sensor - 1]})\n{verdict}")
    path = plot_decoder_case(
        d.t[m], d.pi[m], labels, excluded, s['attacked_sensors'],
        np.degrees(d.x_true[m] @ row), np.degrees(d.x_hat[m] @ row),
        np.degrees(d.y[m, sensor - 1]), Path(out_dir) / FIGURE_NAME,
        n_sensors=len(d.names), attack_start_s=s['attack_start_s'],
        ambiguous=~d.suspected[m].any(axis=1),
        channel_label=f'sensor {sensor} {d.names[sensor - 1]}', unit=unit, title=title)
    return [path]
