"""The ``fault_diagnosis`` section of ``spacecraft analyze``, its text and figures.

Everything is computed from the bag: the injected faults from their ground truth
(``/plant/fault_truth``: ``a(k)`` and the active flags per channel - never from the scenario's
schedule, so live faults count too), the reconstruction ``a_hat`` (``/uio/fault_estimate``), the
residual (``/uio/residual``), the detector's events (``/detector/events``) and thresholds
(``/detector/thresholds``).  The scenario stored in the bag supplies only the suite, the noise
model ``sigma_i`` and the detector parameters.  Scores per faulty channel come from
:func:`spacecraft_nodes.fault_diagnosis.core.metrics.score_faults` on the UIO's samples, with the default
lock tolerance ``3 sigma_i`` held for 3 samples:

* ``detection_delay_s``: first ``alarm`` event on the channel at or after the onset, minus the
  onset (None: missed);
* ``reconstruction_delay_samples``: samples from the onset until ``|a_hat - a| <= 3 sigma`` for 3
  consecutive samples (None: never locks);
* ``reconstruction_rmse``: RMS of ``a_hat - a`` from the lock on (degree-based unit of the
  channel); ``rmse_over_noise_sigma`` divides it by the channel's noise std (1.0 = the noise floor);
* ``isolated``: detected, and no other channel alarmed while the fault was active;
* ``false_alarms``: alarm events on channels without an active fault (within 1 s grace).

``worst_residual_over_mu`` is the largest value, over the channels and the fault-free samples
(no fault active on any channel, none in the preceding second), of the statistic the detector
thresholds - ``min`` of ``|r|`` over ``confirm_samples`` consecutive samples - divided by ``mu``:
below 1 means no alarm.  ``residual_max_over_mu`` gives the single-sample ``max |r| / mu`` per
channel over the same samples.  Samples before the first ground-truth message (the truth of a run
without scheduled faults starts with the first live fault) are fault-free by construction; a bag
with no ground truth at all (no ``/plant/fault_truth``; ``spacecraft replay`` re-publishes it) is not scored -
``faulty_channels``, ``injected``, ``false_alarms`` and the residual ratios are ``null``, the
detector's ``alarm_events`` are still listed.

Field reference: ``docs/analysis.md``, section "fault_diagnosis".
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from spacecraft_nodes.analysis import json_number
from spacecraft_nodes.bag import RunData
from spacecraft_nodes.core.detector import confirmed_residual
from spacecraft_nodes.fault_diagnosis.core.metrics import GRACE_S, degree_unit, score_faults
from spacecraft_nodes.core.model import STATE_NAMES

__all__ = ['fault_diagnosis_section', 'fault_diagnosis_text', 'fault_diagnosis_figures',
           'read_string_topic', 'detector_events', 'CHANNEL_LABELS']

CHANNEL_LABELS = {'gyro_p': 'roll rate', 'gyro_q': 'pitch rate', 'gyro_r': 'yaw rate',
                  'angle_phi': 'roll angle', 'angle_theta': 'pitch angle', 'angle_psi': 'yaw angle'}
UIO_SOURCE = 'uio'


def _nonempty(run: RunData, topic: str):
    s = run.get(topic)
    return s if s is not None and len(s) else None


def read_string_topic(path, topic: str) -> list[tuple[int, str]]:
    """``(log time ns, data)`` of every ``std_msgs/String`` message on ``topic`` in the bag."""
    path = Path(path)
    if not (path / 'metadata.yaml').is_file():
        return []
    from rosbags.typesys import get_typestore

    from spacecraft_nodes.bag import bag_messages
    from spacecraft_nodes.run.recorder import TYPESTORE

    deserialize = get_typestore(TYPESTORE).deserialize_cdr
    out = []
    for _, t_ns, raw in bag_messages(path, [topic]):
        out.append((int(t_ns), deserialize(raw, 'std_msgs/msg/String').data))
    return out


def detector_events(run: RunData) -> list[dict]:
    """The detector's events (``/detector/events``), in recorded order."""
    cached = getattr(run, '_detector_events', None)
    if cached is not None:
        return cached
    events = []
    from spacecraft_nodes.graph.contract import resolve_name

    for _, text in read_string_topic(run.path, resolve_name('/detector/events', getattr(run, 'namespace', '/'))):
        try:
            ev = json.loads(text)
        except ValueError:
            continue
        if isinstance(ev, dict) and {'t_s', 'kind', 'channel'} <= set(ev):
            events.append(ev)
    run._detector_events = events
    return events


def _suite(run: RunData):
    from spacecraft_nodes.core.sensors import sensor_suite

    return sensor_suite((run.scenario.get('plant') or {}).get('sensors', 'six'))


def _noise_sigma(run: RunData, suite) -> np.ndarray:
    from spacecraft_nodes.core.noise import channel_sigmas

    noise = run.scenario.get('noise') or {}
    return channel_sigmas(suite, math.radians(float(noise.get('gyro_sigma_deg_s', 0.05))),
                          math.radians(float(noise.get('angle_sigma_deg', 0.01))))


def _ticks(stamp_s: np.ndarray, Ts: float) -> np.ndarray:
    return np.rint(np.asarray(stamp_s) / Ts).astype(np.int64)


def _rows_at(series, ticks, Ts) -> np.ndarray:
    first = {}
    for i, k in enumerate(_ticks(series.stamp_s, Ts).tolist()):
        first.setdefault(k, i)
    return np.array([first.get(int(k), -1) for k in ticks], dtype=np.int64)


def _truth_at(truth, names, ticks, Ts):
    """``(a, active)`` per tick and channel; zero / inactive where the truth has no sample."""
    a = np.zeros((len(ticks), len(names)))
    active = np.zeros((len(ticks), len(names)), dtype=bool)
    if truth is None:
        return a, active
    rows = _rows_at(truth, ticks, Ts)
    ok = rows >= 0
    cols = [truth.columns.index(n) for n in names]
    acols = [truth.columns.index(f'active_{n}') for n in names]
    a[ok] = truth.values[rows[ok]][:, cols]
    active[ok] = truth.values[rows[ok]][:, acols] > 0.5
    return a, active


def _thresholds(run: RunData, names, sigma, k_sigma) -> tuple[np.ndarray, str]:
    th = _nonempty(run, '/detector/thresholds')
    if th is not None:
        wanted = [f'{UIO_SOURCE}/{n}' for n in names]
        if all(w in th.columns for w in wanted):
            return np.array([th.values[0, th.columns.index(w)] for w in wanted]), 'detector'
    return k_sigma * sigma, 'k_sigma * noise sigma'


def fault_diagnosis_section(run: RunData) -> dict | None:
    """The ``fault_diagnosis`` section, or ``None`` for a run without the layer."""
    truth = _nonempty(run, '/plant/fault_truth')
    est = _nonempty(run, '/uio/fault_estimate')
    res = _nonempty(run, '/uio/residual')
    alarm = _nonempty(run, '/detector/alarm')
    if truth is None and est is None and res is None and alarm is None:
        return None
    sc = run.scenario
    Ts = float(sc.get('sample_time_s', 0.1))
    suite = _suite(run)
    names = list(suite.channel_names)
    units = [degree_unit(u) for u in suite.units]
    sigma = _noise_sigma(run, suite)
    det = sc.get('detector') or {}
    k_sigma = float(det.get('k_sigma', 4.0))
    confirm = int(det.get('confirm_samples', 2))
    mu, mu_from = _thresholds(run, names, sigma, k_sigma)
    events = [e for e in detector_events(run) if e.get('source', UIO_SOURCE) == UIO_SOURCE]
    out = {
        'suite': suite.name,
        'uio': est is not None,
        'detector': alarm is not None,
        'ground_truth_recorded': truth is not None,
        'k_sigma': k_sigma,
        'confirm_samples': confirm,
        'clear_hold_s': json_number(det.get('clear_hold_s', 2.0)),
        'units': dict(zip(names, units)),
        'noise_sigma': {n: json_number(math.degrees(s)) for n, s in zip(names, sigma)},
        'thresholds': {n: json_number(math.degrees(m)) for n, m in zip(names, mu)},
        'thresholds_from': mu_from,
    }
    # -- what was injected (ground truth alone) -----------------------------------------------
    injected = {}
    if truth is not None:
        t_all = truth.stamp_s
        a_all, act_all = _truth_at(truth, names, _ticks(t_all, Ts), Ts)
        for i, n in enumerate(names):
            idx = np.flatnonzero(act_all[:, i])
            if idx.size:
                injected[n] = {'sensor': i + 1, 'unit': units[i], 'onset_s': json_number(t_all[idx[0]]),
                               'end_s': json_number(t_all[idx[-1]]), 'active_samples': int(idx.size),
                               'peak_abs': json_number(math.degrees(np.max(np.abs(a_all[idx, i]))))}
    # without any ground truth (a replay bag: the plant did not run) nothing can be scored
    out['faulty_channels'] = list(injected) if truth is not None else None
    out['injected'] = injected if truth is not None else None
    # -- the UIO's samples: scores against the truth -------------------------------------------
    out['samples'] = int(len(est)) if est is not None else 0
    channels, false_alarms, false_events = {}, None, []
    fault_free = None
    if est is not None and truth is not None:
        t = est.stamp_s
        ticks = _ticks(t, Ts)
        a_hat = est.values[:, [est.columns.index(n) for n in names]]
        a_true, active = _truth_at(truth, names, ticks, Ts)
        score = score_faults(t, a_true, a_hat, events, channel_names=names, units=suite.units,
                             active=active, noise_sigma=sigma)
        for s in score.channels:
            d = s.as_dict()
            d['sensor'] = s.channel + 1
            d['noise_sigma'] = json_number(math.degrees(sigma[s.channel]))
            d['rmse_over_noise_sigma'] = json_number(s.reconstruction_rmse / math.degrees(sigma[s.channel]))
            d['reconstruction_rmse'] = json_number(s.reconstruction_rmse)
            channels[s.channel_name] = d
        if alarm is not None:
            false_alarms = score.false_alarms
            false_events = list(score.false_alarm_events)
        any_active = active.any(axis=1)
        recent = np.zeros_like(any_active)
        for j in np.flatnonzero(any_active):
            recent |= (t >= t[j] - 1e-9) & (t <= t[j] + GRACE_S + 1e-9)
        fault_free = ~recent
    out['channels'] = channels
    out['false_alarms'] = false_alarms
    out['false_alarm_events'] = false_events
    out['alarm_events'] = [{k: e.get(k) for k in ('t_s', 'kind', 'channel_name', 'onset_s',
                                                   'residual', 'threshold', 'active')}
                           for e in events]
    out['alarmed_channels'] = sorted({e['channel_name'] for e in events if e['kind'] == 'alarm'},
                                     key=names.index)
    out['cleared_channels'] = sorted({e['channel_name'] for e in events if e['kind'] == 'cleared'},
                                     key=names.index)
    # -- fault-free residual against mu ---------------------------------------------------------
    out['fault_free_samples'] = 0
    out['residual_max_over_mu'] = None
    out['worst_residual_over_mu'] = None
    out['worst_residual_channel'] = None
    if res is not None and est is not None and fault_free is not None:
        rows = _rows_at(res, _ticks(est.stamp_s, Ts), Ts)
        r = np.full((len(rows), len(names)), np.nan)
        r[rows >= 0] = res.values[rows[rows >= 0]][:, [res.columns.index(n) for n in names]]
        stat = confirmed_residual(np.nan_to_num(r, nan=0.0), confirm)
        mask = fault_free & (rows >= 0)
        out['fault_free_samples'] = int(mask.sum())
        if mask.any():
            peak = np.max(np.abs(r[mask]), axis=0) / mu
            worst = np.max(stat[mask], axis=0) / mu
            out['residual_max_over_mu'] = {n: json_number(v) for n, v in zip(names, peak)}
            out['worst_residual_over_mu'] = json_number(worst.max())
            out['worst_residual_channel'] = names[int(np.argmax(worst))]
    return out


# ------------------------------------------------------------------------------------- text
def _fmt(v, spec='.3f'):
    return 'n/a' if v is None else format(v, spec)


def fault_diagnosis_text(doc: dict) -> list[str]:
    """Summary lines for ``spacecraft analyze`` (text mode)."""
    fd = doc.get('fault_diagnosis')
    if not fd:
        return []
    lines = []
    if fd['injected'] is None:
        lines.append('fault diagnosis: no ground truth in this bag (/plant/fault_truth): not scored')
    for name, inj in (fd['injected'] or {}).items():
        c = fd['channels'].get(name)
        head = (f"fault on sensor {inj['sensor']} ({name}) from {inj['onset_s']:.1f} s to "
                f"{inj['end_s']:.1f} s, peak {inj['peak_abs']:.4g} {inj['unit']}")
        if c is None:
            lines.append(head + ': no UIO in this run')
            continue
        delay = c['detection_delay_s']
        lines.append(
            head + ': ' + ('MISSED' if delay is None else f'alarm after {delay:.3f} s')
            + f", a_hat locked after {_fmt(c['reconstruction_delay_samples'], 'd')} sample(s), RMSE "
              f"{_fmt(c['reconstruction_rmse'], '.4g')} {c['unit']} ({_fmt(c['rmse_over_noise_sigma'], '.2f')}"
              f" sigma), " + ('isolated' if c['isolated'] else 'NOT isolated'))
    if fd['uio'] or fd['detector']:
        worst = fd['worst_residual_over_mu']
        lines.append(
            f"fault diagnosis: alarms on {', '.join(fd['alarmed_channels']) or 'no channel'}; false "
            f"alarms {_fmt(fd['false_alarms'], 'd')}; worst fault-free residual "
            f"{_fmt(worst, '.2f')} mu over {fd['fault_free_samples']} samples"
            + (f" ({fd['worst_residual_channel']})" if worst is not None else ''))
    return lines


# ---------------------------------------------------------------------------------- figures
def fault_diagnosis_figures(run: RunData, doc: dict, out_dir: Path) -> list[Path]:
    """``fault_reconstruction_<channel>.png`` per faulty channel with a UIO estimate: the measured
    vs estimated channel (``C_i x_hat``) and the true one (top); ``a_hat`` vs the injected fault
    (bottom).  For Scenario 1 (gyro_q) this is measured vs estimated pitch rate, ``a_hat`` vs the
    true bias."""
    from spacecraft_nodes.fault_diagnosis.plots import plot_fault_reconstruction

    fd = doc.get('fault_diagnosis')
    if not fd or not fd['channels']:
        return []
    Ts = float(run.scenario.get('sample_time_s', 0.1))
    suite = _suite(run)
    names = list(suite.channel_names)
    est, state = _nonempty(run, '/uio/fault_estimate'), _nonempty(run, '/uio/state')
    meas, truth = _nonempty(run, '/plant/measurement'), _nonempty(run, '/plant/state_truth')
    fault_truth = _nonempty(run, '/plant/fault_truth')
    if est is None or state is None or meas is None:
        return []
    t = est.stamp_s
    ticks = _ticks(t, Ts)
    a_true, _ = _truth_at(fault_truth, names, ticks, Ts)

    def aligned(series, cols):
        rows = _rows_at(series, ticks, Ts)
        v = np.full((len(ticks), len(cols)), np.nan)
        v[rows >= 0] = series.values[rows[rows >= 0]][:, [series.columns.index(c) for c in cols]]
        return v

    y = aligned(meas, names)
    x_hat = aligned(state, STATE_NAMES)
    x_true = aligned(truth, STATE_NAMES) if truth is not None else None
    out = []
    for name in fd['channels']:
        i = names.index(name)
        path = Path(out_dir) / f'fault_reconstruction_{name}.png'
        plot_fault_reconstruction(t, y[:, i], x_hat @ suite.C[i], est.values[:, est.columns.index(name)],
                                  a_true[:, i], path, channel_label=CHANNEL_LABELS.get(name, name),
                                  unit=fd['units'][name],
                                  truth=None if x_true is None else x_true @ suite.C[i])
        out.append(path)
    return out
