"""Score a fault-diagnosis run against the injected ground truth (pure function of arrays).

Inputs are what the bag carries: sample times, the injected fault ``a(k)`` per channel, the
UIO's reconstruction ``a_hat(k)`` per channel and the detector's alarm events.  Definitions, per
channel ``i`` that carries a fault:

``onset_s`` / ``end_s``
    First and last sample at which the fault is active (``active``, by default ``a != 0``).
``detection_delay_s``
    Time of the first ``'alarm'`` event on ``i`` at or after the onset (and no later than
    ``end_s + grace_s``) minus the onset; None if the fault was missed.
``reconstruction_delay_samples``
    Samples from the onset until ``|a_hat_i - a_i| <= lock_tolerance_i`` holds for
    ``lock_hold_samples`` consecutive active samples ("locked"); None if it never locks.  The
    default tolerance is ``LOCK_TOLERANCE_SIGMA`` noise standard deviations when ``noise_sigma``
    is given (the reconstruction error of a perfect observer is the sensor noise), else
    ``LOCK_TOLERANCE_FRACTION`` of the peak ``|a_i|``.
``reconstruction_rmse``
    Root mean square of ``a_hat_i - a_i`` over the active samples from the lock on (all active
    samples if it never locks), in the channel's degree-based unit (deg/s for a gyro, deg for an
    angle sensor).
``isolated``
    Detected, and no alarm on a channel without a fault while this fault was active
    (``onset_s .. end_s + grace_s``).

``false_alarms`` counts every alarm event on a channel whose fault was not active at the event
or during the ``grace_s`` before it (the confirmation and the clear hold lag the residual).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike

from spacecraft_nodes.errors import FaultMetricsError
from spacecraft_nodes.core.sensors import degree_unit, sensor_suite

__all__ = [
    'LOCK_TOLERANCE_SIGMA', 'LOCK_TOLERANCE_FRACTION', 'LOCK_HOLD_SAMPLES', 'GRACE_S',
    'FaultMetricsError', 'ChannelFaultScore', 'FaultScore', 'score_faults', 'degree_unit',
]

LOCK_TOLERANCE_SIGMA = 3.0
LOCK_TOLERANCE_FRACTION = 0.1
LOCK_HOLD_SAMPLES = 3
GRACE_S = 1.0
_TIME_TOLERANCE_S = 1e-9


@dataclass(frozen=True)
class ChannelFaultScore:
    """Scores of one faulty channel (see the module docstring)."""

    channel: int
    channel_name: str
    unit: str
    onset_s: float
    end_s: float
    detection_delay_s: float | None
    reconstruction_delay_samples: int | None
    reconstruction_rmse: float
    isolated: bool

    @property
    def detected(self) -> bool:
        return self.detection_delay_s is not None

    def as_dict(self) -> dict:
        return asdict(self) | {'detected': self.detected}


@dataclass(frozen=True)
class FaultScore:
    """Scores of a run: one entry per faulty channel plus the run's false alarms."""

    channels: tuple[ChannelFaultScore, ...]
    false_alarms: int
    false_alarm_events: tuple[dict, ...]

    def __getitem__(self, channel_name: str) -> ChannelFaultScore:
        for score in self.channels:
            if score.channel_name == channel_name:
                return score
        raise KeyError(f'no fault on channel {channel_name!r}; faulty channels: '
                       f'{", ".join(s.channel_name for s in self.channels) or "none"}')

    def as_dict(self) -> dict:
        """JSON-ready: ``{'channels': {name: scores}, 'false_alarms': n, 'false_alarm_events': [...]}``."""
        return {'channels': {s.channel_name: s.as_dict() for s in self.channels},
                'false_alarms': self.false_alarms,
                'false_alarm_events': list(self.false_alarm_events)}


def _event_fields(event: Any, names: Sequence[str]) -> tuple[float, int, str]:
    get = event.get if isinstance(event, Mapping) else (lambda k, d=None: getattr(event, k, d))
    t, channel, kind = get('t_s'), get('channel'), get('kind')
    if t is None or channel is None or kind is None:
        raise FaultMetricsError(f'an event needs t_s, channel and kind, got {event!r}')
    if isinstance(channel, str):
        if channel not in names:
            raise FaultMetricsError(f'event on unknown channel {channel!r}')
        channel = names.index(channel)
    channel = int(channel)
    if not 0 <= channel < len(names):
        raise FaultMetricsError(f'event channel {channel} outside 0..{len(names) - 1}')
    return float(t), channel, str(kind)


def score_faults(time_s: ArrayLike, a_true: ArrayLike, a_hat: ArrayLike,
                 events: Iterable[Any], *, channel_names: Sequence[str] | None = None,
                 units: Sequence[str] | None = None, active: ArrayLike | None = None,
                 noise_sigma: ArrayLike | None = None, lock_tolerance: ArrayLike | None = None,
                 lock_hold_samples: int = LOCK_HOLD_SAMPLES, grace_s: float = GRACE_S) -> FaultScore:
    """Score detection, isolation and reconstruction of the injected faults of one run.

    Parameters
    ----------
    time_s : array_like (n,)
        Sample times, s, increasing.
    a_true, a_hat : array_like (n, N)
        Injected fault and its reconstruction per channel, SI.
    events : iterable
        Detector events (:class:`~spacecraft_nodes.core.detector.DetectorEvent` or mappings
        with ``t_s``, ``channel`` (index or name) and ``kind``); only ``'alarm'`` events count.
    channel_names, units : sequence of str, optional
        Default: the ``six`` suite's.
    active : array_like of bool (n, N), optional
        Where a fault is active; default ``a_true != 0``.
    noise_sigma : array_like (N,), optional
        Sensor noise std per channel, SI, for the default lock tolerance.
    lock_tolerance : array_like (N,), optional
        SI; overrides the default.
    lock_hold_samples : int
    grace_s : float

    Returns
    -------
    FaultScore
    """
    t = np.asarray(time_s, dtype=float)
    a = np.atleast_2d(np.asarray(a_true, dtype=float))
    est = np.atleast_2d(np.asarray(a_hat, dtype=float))
    if t.ndim != 1 or a.shape != est.shape or a.shape[0] != t.size:
        raise FaultMetricsError(f'time {t.shape}, a_true {a.shape} and a_hat {est.shape} disagree')
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(a))):
        raise FaultMetricsError('time and a_true must be finite')
    if t.size > 1 and np.any(np.diff(t) <= 0):
        raise FaultMetricsError('time must be strictly increasing')
    n_ch = a.shape[1]
    if channel_names is None and units is None and n_ch == 6:
        suite = sensor_suite('six')
        channel_names, units = suite.channel_names, suite.units
    if channel_names is None or units is None or len(channel_names) != n_ch or len(units) != n_ch:
        raise FaultMetricsError(f'give channel_names and units for the {n_ch} channels')
    names = tuple(channel_names)
    act = (a != 0.0) if active is None else np.asarray(active, dtype=bool)
    if act.shape != a.shape:
        raise FaultMetricsError(f'active has shape {act.shape}, expected {a.shape}')
    if lock_tolerance is not None:
        tol = np.broadcast_to(np.asarray(lock_tolerance, dtype=float), (n_ch,))
    elif noise_sigma is not None:
        tol = LOCK_TOLERANCE_SIGMA * np.broadcast_to(np.asarray(noise_sigma, dtype=float), (n_ch,))
    else:
        tol = LOCK_TOLERANCE_FRACTION * np.max(np.abs(a), axis=0)
    alarms = [e for e in (_event_fields(ev, names) for ev in events) if e[2] == 'alarm']

    def active_near(channel: int, t_event: float) -> bool:
        window = (t >= t_event - grace_s - _TIME_TOLERANCE_S) & (t <= t_event + _TIME_TOLERANCE_S)
        return bool(np.any(act[window, channel]))

    false_events = tuple(dict(t_s=te, channel=ch, channel_name=names[ch])
                         for te, ch, _ in alarms if not active_near(ch, te))
    faulty = [i for i in range(n_ch) if act[:, i].any()]
    scores = []
    for i in faulty:
        idx = np.flatnonzero(act[:, i])
        k0, k1 = int(idx[0]), int(idx[-1])
        onset, end = float(t[k0]), float(t[k1])
        hits = [te for te, ch, _ in alarms
                if ch == i and onset - _TIME_TOLERANCE_S <= te <= end + grace_s + _TIME_TOLERANCE_S]
        delay = (min(hits) - onset) if hits else None
        err = est[idx, i] - a[idx, i]
        within = np.isfinite(err) & (np.abs(np.nan_to_num(err, nan=np.inf)) <= tol[i])
        hold = max(1, int(lock_hold_samples))
        lock = None
        for j in range(within.size - hold + 1):
            if within[j:j + hold].all():
                lock = int(idx[j] - k0)
                break
        steady = err[(idx - k0) >= (lock or 0)]
        steady = steady[np.isfinite(steady)]
        rmse = math.degrees(float(np.sqrt(np.mean(steady**2)))) if steady.size else math.nan
        intruders = [ch for te, ch, _ in alarms
                     if ch != i and onset - _TIME_TOLERANCE_S <= te <= end + grace_s
                     and not active_near(ch, te)]
        scores.append(ChannelFaultScore(
            channel=i, channel_name=names[i], unit=degree_unit(units[i]), onset_s=onset,
            end_s=end, detection_delay_s=delay, reconstruction_delay_samples=lock,
            reconstruction_rmse=rmse, isolated=delay is not None and not intruders))
    return FaultScore(channels=tuple(scores), false_alarms=len(false_events),
                      false_alarm_events=false_events)
