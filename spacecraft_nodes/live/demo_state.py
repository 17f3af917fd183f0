"""What the demo pages show: decimated time series, the decoder's verdict, the words to watch by.

The graph publishes every sample (10 Hz for secure estimation, 1 kHz for the encoding loop); a
page needs a few hundred points per panel.  :class:`Series` keeps one point per ``period_s`` of
simulation time over the last ``window_s`` (the mean, or for residuals the peak, of the samples in
the period: a one-sample leap must survive the decimation).  :func:`decoder_verdict` reads the
secure estimator's outputs against the attack's ground truth, the way the report's demo states
it.  :func:`sse_watch_text` / :func:`encoding_watch_text` are the report's "what to watch" lines.
No rclpy here: :mod:`.demo` feeds these from the graph's topics.
"""
from __future__ import annotations

import math
import threading
from collections import deque
from dataclasses import dataclass, field

__all__ = ['Series', 'DemoState', 'decoder_verdict', 'sse_watch_text', 'encoding_watch_text',
           'sensor_kind']


class Series:
    """One decimated time series (see the module docstring)."""

    def __init__(self, period_s: float, window_s: float, reduce: str = 'mean'):
        if reduce not in ('mean', 'max', 'last'):
            raise ValueError(f'reduce must be mean, max or last, got {reduce!r}')
        self.period_s, self.reduce = float(period_s), reduce
        self.points: deque = deque(maxlen=max(2, int(round(window_s / period_s))))
        self._bin = None
        self._acc: list[float] = []

    def add(self, t_s: float, value: float) -> None:
        b = math.floor(t_s / self.period_s + 1e-9)
        if self._bin is not None and b != self._bin:
            self._close()
        self._bin = b
        self._acc.append(float(value))

    def _close(self) -> None:
        finite = [v for v in self._acc if math.isfinite(v)]
        if finite:
            v = {'mean': lambda a: sum(a) / len(a), 'max': max, 'last': lambda a: a[-1]}[self.reduce](finite)
            self.points.append(((self._bin + 1) * self.period_s, v))
        self._acc = []

    def as_json(self) -> dict:
        pts = list(self.points)
        return {'t': [round(t, 6) for t, _ in pts], 'v': [v for _, v in pts]}


def sensor_kind(name: str) -> str:
    """'rate' for a gyro channel, 'angle' for an angle sensor, 'sum' for a summation sensor."""
    return 'rate' if name.startswith('gyro_') else 'sum' if name.startswith('sum_') else 'angle'


def decoder_verdict(attack_offsets, trusted_flags, names) -> dict:
    """The secure estimator's verdict at one sample.

    ``attack_offsets``: a_i(k) of /network/attack_truth; ``trusted_flags``: 1 for the sensors in
    sigma(k) (/secure_estimator/trusted_subset); ``names``: channel ids in suite order.  Returns
    ``{'verdict': 'clean' | 'rejected' | 'fooled', 'attacked': [1-based], 'excluded': [1-based],
    'text'}``: rejected when every attacked sensor is left out of sigma, fooled when sigma keeps one.
    """
    attacked = [i + 1 for i, a in enumerate(attack_offsets) if a != 0.0]
    excluded = [i + 1 for i, f in enumerate(trusted_flags) if f < 0.5]
    label = ', '.join(f'{i} ({names[i - 1]})' for i in attacked)
    if not attacked:
        return {'verdict': 'clean', 'attacked': [], 'excluded': excluded,
                'text': 'no attack: the secure estimate tracks the true state'}
    if set(attacked) <= set(excluded):
        return {'verdict': 'rejected', 'attacked': attacked, 'excluded': excluded,
                'text': f'attack rejected: the trusted subset leaves out sensor {label}'}
    return {'verdict': 'fooled', 'attacked': attacked, 'excluded': excluded,
            'text': f'decoder fooled: the trusted subset keeps the attacked sensor {label}'}


def sse_watch_text(sensor: int | None, names, suite: str) -> str:
    """What to watch, for an attack on ``sensor`` (1-based; None: no attack) with ``suite``."""
    if sensor is None:
        return ('No attack. Pick a sensor below and press "Start attack": attack a rate gyro (1-3) '
                'and the decoder isolates it; attack an angle sensor (4-6) and watch the secure '
                'estimate get dragged off the truth.')
    name = names[sensor - 1]
    kind = sensor_kind(name)
    if kind == 'rate':
        return (f'You are attacking sensor {sensor} ({name}, a rate gyro). Leaving one gyro out still '
                f'leaves an observable subset, so the score pi_S of the subset without it drops toward '
                f'zero: the decoder isolates sensor {sensor} and the secure estimate stays on the truth.')
    if suite == 'six':
        return (f'You are attacking sensor {sensor} ({name}, an angle sensor) with only the original 6 '
                f'sensors. Every observable subset must keep all three angle sensors, so none can '
                f'exclude the attacked one: no score reaches the floor and the secure estimate is '
                f'dragged toward the corrupted measurement. This is the observability blind spot - '
                f'now tick "Add redundant summation sensors" and watch it recover.')
    return (f'You are attacking sensor {sensor} ({name}) with the nine-sensor suite. The summation '
            f'sensors y7 = phi + theta, y8 = theta + psi, y9 = phi + psi make every 7-sensor subset '
            f'observable, so the subset without sensor {sensor} is a clean hypothesis: its pi_S drops '
            f'to the floor, the decoder rejects sensor {sensor} and the secure estimate stays locked '
            f'on the true state.')


def encoding_watch_text(attack_active: bool, encoded: bool, alarm: bool) -> str:
    if not attack_active and alarm:
        return ('The attack has stopped: the alarm stays latched, as an intrusion alert should. The '
                'attacker no longer masks the sensors, so the observer sees the true deviation again '
                'and the controller brings the pitch back: watch it recover.')
    if not attack_active:
        return ('No attack: the encoded loop flies exactly like the classical one (zero performance '
                'cost). Press "Launch stealthy attack" and watch the residual.')
    if not encoded:
        return ('Stealthy attack, classical loop (eps = 0): the residual stays at the noise floor - '
                'the attack is invisible - while the true pitch is dragged away and the deceived '
                'estimate stays put.')
    return ('Stealthy attack on the encoded loop: the residual leaps above the threshold mu at the '
            'injection instant' + (' and the alarm has latched' if alarm else '') + '. The attacker\'s '
            'own model self-stabilises (u_a -> 0), so the residual decays back after firing. Detection '
            'is not prevention: the true pitch is dragged off while the estimate stays put. Stop the '
            'attack and watch the controller recover.')


def _finite(value):
    """``value`` with every NaN or infinity replaced by None (JSON has neither; a score of a
    subset whose observers have not settled may be one)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


@dataclass
class DemoState:
    """The page's whole state, shared between the graph's observer thread and the web server."""

    kind: str
    config: dict = field(default_factory=dict)
    t_s: float = 0.0
    series: dict = field(default_factory=dict)
    latest: dict = field(default_factory=dict)
    statuses: deque = field(default_factory=lambda: deque(maxlen=12))
    phase: str = 'starting'      # starting | running | restarting | ended
    message: str = ''
    run_index: int = 0
    lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    def reset(self, config: dict, message: str) -> None:
        with self.lock:
            self.config, self.t_s, self.message = dict(config), 0.0, message
            self.series.clear()
            self.latest.clear()
            self.statuses.clear()          # each graph answers its own commands
            self.phase = 'starting'
            self.run_index += 1

    def add(self, name: str, t_s: float, value: float, *, period_s: float, window_s: float,
            reduce: str = 'mean') -> None:
        s = self.series.get(name)
        if s is None:
            s = self.series[name] = Series(period_s, window_s, reduce)
        s.add(t_s, value)

    def snapshot(self) -> dict:
        with self.lock:
            return {'kind': self.kind, 'config': self.config, 't_s': round(self.t_s, 3),
                    'phase': self.phase, 'message': self.message, 'run_index': self.run_index,
                    'latest': _finite(self.latest), 'statuses': list(self.statuses),
                    'series': {k: s.as_json() for k, s in self.series.items()}}
