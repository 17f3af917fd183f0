"""ROS diagnostics of the graph's detectors and estimators, as plain data (no rclpy here).

One home for the levels of ``diagnostic_msgs/DiagnosticStatus`` (:data:`OK`, :data:`WARN`,
:data:`ERROR`, :data:`STALE`), for what each detector's state means as a level, and for when a
node reports (:class:`Cadence`).  The nodes publish the statuses on ``/diagnostics``
(``diagnostic_msgs/DiagnosticArray``, msg_schemas/topics.yaml) through
:mod:`spacecraft_nodes.graph.diagnostics`; ``spacecraft analyze`` reads them back from the bag
(:func:`level_timeline`).

Status names follow the ROS convention ``"<node>: <what>"``:

* k-sigma detector (role ``detector``), one status per source and channel, ``"detector: uio/gyro_q"``:
  ERROR while the channel's alarm is active (from the sample that completed the confirmation to
  the end of the clear hold), WARN while ``|r| > mu`` on a run not yet confirmed, else OK;
* mu rule (role ``encoding_detector``), one status ``"encoding_detector: residual"``: ERROR once the
  alarm has latched, WARN while the threshold is still being calibrated (not armed), else OK;
* secure estimator, ``"secure_estimator: verdict"`` (ERROR while some sensor is suspected, else OK,
  also while the smallest score is a tie: then no sensor can be suspected, the normal state of a
  clean run) and one status per sensor, ``"secure_estimator: gyro_p"`` (ERROR while suspected, else
  OK: "not suspected").

Key-values carry the numbers, with the unit in the key (``residual_rad_s``, ``mu_rad``; ``_si``
for the mu rule's residual norm, which mixes rad and rad/s channels).

Cadence: a node publishes every status it owns whenever the level or message of any of them
changes, and otherwise once per :data:`HEARTBEAT_S` of simulation time (the first sample at or
after each whole period).  Not every sample: ``/diagnostics`` is a status topic for live tools and
the bag must stay small; the per-sample values stay on the JointState topics
(``/detector/alarm``, ``/encoding_detector/alarm``, ``/secure_estimator/*``).  The first ERROR time of a
status is therefore the stamp of the sample that raised the alarm.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np

__all__ = ['DIAGNOSTICS_TOPIC', 'OK', 'WARN', 'ERROR', 'STALE', 'LEVEL_NAMES', 'HEARTBEAT_S', 'Status', 'Cadence',
           'status_key', 'channel_unit_key', 'k_sigma_statuses', 'mu_rule_status', 'secure_estimator_statuses',
           'level_timeline']

#: the status topic's contract name (relative like every lockstep topic: /diagnostics in the default
#: namespace, /sc1/diagnostics under --namespace sc1; msg_schemas/topics.yaml)
DIAGNOSTICS_TOPIC = '/diagnostics'
#: diagnostic levels (diagnostic_msgs/DiagnosticStatus)
OK, WARN, ERROR, STALE = 0, 1, 2, 3
LEVEL_NAMES = {OK: 'OK', WARN: 'WARN', ERROR: 'ERROR', STALE: 'STALE'}
#: a node that reports diagnostics republishes them at least once per this much simulation time
HEARTBEAT_S = 1.0


@dataclass(frozen=True)
class Status:
    """One ``DiagnosticStatus``: ``values`` are ``(key, text)`` pairs, as ``KeyValue`` carries them."""
    name: str
    level: int
    message: str
    hardware_id: str = ''
    values: tuple[tuple[str, str], ...] = ()


def _num(v) -> str:
    """A value as ``KeyValue`` text: 6 significant digits, ``nan`` when not available."""
    v = float(v)
    return f'{v:.6g}' if np.isfinite(v) else 'nan'


class Cadence:
    """When a node publishes its statuses (module docstring): on a change of its state ``key``, else
    at the first sample at or after each whole ``period_s`` of simulation time.

    ``key`` is whatever fixes the levels and messages of the node's statuses (e.g. the detector's
    active and confirming channels), so that the statuses themselves are built only when due, not
    for every sample; :func:`status_key` is the key of ready-made statuses."""

    def __init__(self, period_s: float = HEARTBEAT_S):
        self.period_ns = max(1, int(round(period_s * 1e9)))
        self._last = None
        self._next_ns = None

    def due(self, t_ns: int, key) -> bool:
        if key == self._last and self._next_ns is not None and t_ns < self._next_ns:
            return False
        self._last = key
        self._next_ns = (int(t_ns) // self.period_ns + 1) * self.period_ns
        return True


def status_key(statuses: Sequence[Status]) -> tuple:
    """The names, levels and messages of ``statuses``: a :class:`Cadence` key."""
    return tuple((s.name, s.level, s.message) for s in statuses)


def channel_unit_key(channel: str) -> str:
    """The unit suffix of a sensor channel's key-values: ``rad_s`` for ``gyro_*`` (rad/s), ``rad``
    for every angle channel (``angle_*``, ``sum_*``, ``lead_*``, ``lag_*``; msg_schemas/fault_diagnosis.yaml)."""
    return 'rad_s' if channel.rsplit('/', 1)[-1].startswith('gyro') else 'rad'


def k_sigma_statuses(role: str, source: str, channels: Sequence[str], residual, thresholds,
                     active, confirming, alarm_time_s) -> list[Status]:
    """The statuses of one source of the k-sigma detector after a judged sample: per channel,
    ERROR while its alarm is active, WARN while it is over ``mu`` but not confirmed, else OK."""
    out = []
    for i, ch in enumerate(channels):
        u = channel_unit_key(ch)
        if active[i]:
            level, text = ERROR, 'alarm'
        elif confirming[i]:
            level, text = WARN, 'over threshold, confirming'
        else:
            level, text = OK, 'no alarm'
        out.append(Status(f'{role}: {source}/{ch}', level, text, hardware_id=ch, values=(
            (f'residual_{u}', _num(residual[i])), (f'mu_{u}', _num(thresholds[i])),
            ('first_alarm_s', _num(alarm_time_s[i])))))
    return out


def mu_rule_status(role: str, latched: bool, armed: bool, armed_from_s: float, residual: float,
                   mu: float, alarm_time_s: float) -> Status:
    """The mu rule's status: ERROR once latched, WARN while calibrating (not armed), else OK."""
    if latched:
        level, text = ERROR, 'alarm latched'
    elif not armed:
        level, text = WARN, f'calibrating mu until {armed_from_s:.3f} s'
    else:
        level, text = OK, 'armed, no alarm'
    return Status(f'{role}: residual', level, text, hardware_id='controller', values=(
        ('residual_si', _num(residual)), ('mu_si', _num(mu)), ('armed', str(int(armed))),
        ('alarm_s', _num(alarm_time_s))))


def secure_estimator_statuses(role: str, sensors: Sequence[str], suspected, trusted, ambiguous: bool,
                              residual_flagged) -> list[Status]:
    """The secure estimator's verdict and one status per sensor (module docstring); ``suspected``,
    ``trusted``, ``residual_flagged``: 0/1 per sensor, in suite order."""
    bad = [s for s, v in zip(sensors, suspected) if v]
    if bad:
        level, text = ERROR, 'suspected: ' + ' '.join(bad)
    elif ambiguous:
        level, text = OK, 'no sensor suspected (the smallest score is a tie)'
    else:
        level, text = OK, 'no sensor suspected'
    out = [Status(f'{role}: verdict', level, text, hardware_id='sensor suite', values=(
        ('trusted_subset', ' '.join(s for s, v in zip(sensors, trusted) if v)),
        ('suspected_sensors', ' '.join(bad)),
        ('residual_flagged', ' '.join(s for s, v in zip(sensors, residual_flagged) if v))))]
    for s, v, f in zip(sensors, suspected, residual_flagged):
        out.append(Status(f'{role}: {s}', ERROR if v else OK, 'suspected' if v else 'not suspected',
                          hardware_id=s, values=(('residual_flagged', str(int(bool(f)))),)))
    return out


def level_timeline(reports: Iterable[tuple[float, Sequence[tuple[str, int, str]]]],
                   end_s: float | None = None) -> dict:
    """Per status name, from ``(stamp_s, [(name, level, message), ...])`` in time order: the time
    of its first report and of its first ERROR (s, None if never), the time spent at each level (s,
    a level holds from its report to the next report of that name, the last to ``end_s``, default
    the last report; nothing before the first report), the last level and message, and the number
    of reports."""
    reports = list(reports)
    if end_s is None:
        end_s = max((t for t, _ in reports), default=0.0)
    out: dict[str, dict] = {}
    last: dict[str, tuple[float, int]] = {}
    for t, statuses in reports:
        for name, level, message in statuses:
            entry = out.setdefault(name, {'first_report_s': t, 'first_error_s': None, 'time_at_level_s': {},
                                          'last_level': None, 'last_message': '', 'reports': 0})
            if name in last:
                t0, lv = last[name]
                key = LEVEL_NAMES.get(lv, str(lv))
                entry['time_at_level_s'][key] = entry['time_at_level_s'].get(key, 0.0) + (t - t0)
            last[name] = (t, level)
            if level == ERROR and entry['first_error_s'] is None:
                entry['first_error_s'] = t
            entry['last_level'] = LEVEL_NAMES.get(level, str(level))
            entry['last_message'] = message
            entry['reports'] += 1
    for name, (t0, lv) in last.items():
        key = LEVEL_NAMES.get(lv, str(lv))
        levels = out[name]['time_at_level_s']
        levels[key] = levels.get(key, 0.0) + max(0.0, end_s - t0)
        out[name]['time_at_level_s'] = {k: round(v, 9) for k, v in sorted(levels.items(), key=lambda kv: _order(kv[0]))}
    return dict(sorted(out.items()))


def _order(level_name: str) -> int:
    return next((k for k, v in LEVEL_NAMES.items() if v == level_name), 99)
