"""Scheduled sensor faults: bias, drift, stuck-at, noise increase and intermittent bias.

A sensor fault corrupts the measurement, not the motion (report, "Fault model")::

    y(k) = C x(k) + n(k) + D_f a(k),

with a unit column of ``D_f`` per faulty channel.  This module produces ``a(k)``: a
:class:`FaultSchedule` is applied to the healthy measurement ``y_clean = C x + n`` of every tick
and returns the faulty measurement, which channels carry an active fault, and the injected value
``a(k) = y_faulty(k) - y_clean(k)`` per channel (the ground truth the analysis scores against).

Fault kinds (``magnitude`` in SI: rad/s for gyros, rad for angle and summation sensors):

``bias``
    step: ``a = magnitude`` while active.
``drift``
    ramp: ``a = magnitude * (t - start_s)``; ``magnitude`` is a rate (rad/s per s or rad per s).
``stuck``
    stuck-at: the channel repeats the healthy value it had at the first active tick; ``a`` is that
    held value minus the current healthy value.  ``magnitude`` is unused.
``noise``
    noise increase: ``a = magnitude * w`` with ``w ~ N(0, 1)`` drawn from the caller's Generator;
    ``magnitude`` is the extra standard deviation.
``intermittent``
    intermittent bias: ``a = magnitude`` during the "on" part of each period.  Counting from
    ``start_s``, the bias is on for ``duty_cycle * period_s`` seconds and off for the rest of every
    period: on iff ``(t - start_s) mod period_s < duty_cycle * period_s``.  Fully deterministic.

A fault is active on ``start_s <= t < end_s`` (``end_s=None``: until the end of the run); the
comparisons allow :data:`TIME_TOLERANCE_S` so that tick times ``k * Ts`` computed in floating
point land on the intended side.  Several faults may act at once, on different channels or on the
same channel; on one channel they compose in schedule order (each acts on the value left by the
previous one, a stuck-at holds the value it received at onset).

Degrees appear only at the edge: :meth:`Fault.from_degrees` and :func:`parse_fault` take
``magnitude_deg`` in the channel's degree-based unit (deg/s for gyros, deg for angles; per second
for a drift).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import partial
from typing import Any, Iterable, Mapping, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from spacecraft_nodes.errors import FaultError, finite_number
from spacecraft_nodes.core.sensors import SensorSuite

__all__ = [
    'FAULT_KINDS', 'FAULT_KIND_ALIASES', 'FAULT_STREAM', 'TIME_TOLERANCE_S', 'FaultError', 'Fault',
    'FaultedMeasurement', 'FaultSchedule', 'parse_fault',
]

FAULT_KINDS = ('bias', 'drift', 'stuck', 'noise', 'intermittent')
FAULT_KIND_ALIASES = {
    'step': 'bias', 'ramp': 'drift', 'stuck_at': 'stuck', 'noise_increase': 'noise',
    'intermittent_bias': 'intermittent',
}
TIME_TOLERANCE_S = 1e-9
FAULT_STREAM = 'plant/sensor_faults'
"""Name of the random stream (:func:`spacecraft_nodes.core.rng.stream`) for fault draws."""


_finite = partial(finite_number, error=FaultError)


def _canonical_kind(kind: str) -> str:
    if not isinstance(kind, str):
        raise FaultError(f'fault kind must be a string, got {kind!r}')
    name = FAULT_KIND_ALIASES.get(kind.strip().lower(), kind.strip().lower())
    if name not in FAULT_KINDS:
        raise FaultError(f'unknown fault kind {kind!r}; known: {", ".join(FAULT_KINDS)} '
                         f'(aliases: {", ".join(FAULT_KIND_ALIASES)})')
    return name


@dataclass(frozen=True)
class Fault:
    """One scheduled fault on one sensor channel.

    Attributes
    ----------
    kind : str
        One of :data:`FAULT_KINDS` (aliases in :data:`FAULT_KIND_ALIASES` are accepted).
    channel : int
        0-based channel index in the sensor suite (use :meth:`from_degrees` or
        :func:`parse_fault` to give a name or a 1-based sensor number).
    start_s, end_s : float
        Active on ``start_s <= t < end_s``; ``end_s=None`` means until the end of the run.
    magnitude : float
        SI value (see the module docstring); unused for ``stuck``, ``>= 0`` for ``noise``.
    period_s, duty_cycle : float
        Only for ``intermittent``: period > 0 and on-fraction in (0, 1].
    channel_name : str
        For messages and records; filled from the suite by :func:`parse_fault`.
    """

    kind: str
    channel: int
    start_s: float
    end_s: float | None = None
    magnitude: float = 0.0
    period_s: float | None = None
    duty_cycle: float | None = None
    channel_name: str = ''

    def __post_init__(self):
        object.__setattr__(self, 'kind', _canonical_kind(self.kind))
        if isinstance(self.channel, bool) or not isinstance(self.channel, (int, np.integer)):
            raise FaultError(f'channel must be a 0-based integer index, got {self.channel!r}')
        if self.channel < 0:
            raise FaultError(f'channel index must be >= 0, got {self.channel}')
        object.__setattr__(self, 'channel', int(self.channel))
        start = _finite(self.start_s, 'start_s')
        if start < 0:
            raise FaultError(f'start_s must be >= 0 s, got {start}')
        end = _finite(self.end_s, 'end_s', allow_none=True)
        if end is not None and end <= start:
            raise FaultError(f'end_s ({end} s) must be later than start_s ({start} s)')
        magnitude = _finite(self.magnitude, 'magnitude')
        if self.kind == 'noise' and magnitude < 0:
            raise FaultError(f'a noise increase needs a standard deviation >= 0, got {magnitude}')
        object.__setattr__(self, 'start_s', start)
        object.__setattr__(self, 'end_s', end)
        object.__setattr__(self, 'magnitude', magnitude)
        if self.kind == 'intermittent':
            period = _finite(self.period_s, 'period_s')
            duty = _finite(self.duty_cycle, 'duty_cycle')
            if period <= 0:
                raise FaultError(f'an intermittent bias needs period_s > 0, got {period}')
            if not 0 < duty <= 1:
                raise FaultError(f'duty_cycle must be in (0, 1], got {duty}')
            object.__setattr__(self, 'period_s', period)
            object.__setattr__(self, 'duty_cycle', duty)
        elif self.period_s is not None or self.duty_cycle is not None:
            raise FaultError(f'period_s and duty_cycle apply only to intermittent faults, not '
                             f'{self.kind!r}')

    @classmethod
    def from_degrees(cls, kind: str, channel: str | int, start_s: float, magnitude_deg: float = 0.0,
                     *, suite: SensorSuite, end_s: float | None = None,
                     period_s: float | None = None, duty_cycle: float | None = None) -> 'Fault':
        """Build a fault from a channel name or 1-based sensor number and a degree magnitude.

        ``magnitude_deg`` is in the channel's degree-based unit (deg/s for a gyro, deg for an
        angle or summation sensor; per second for a drift) and is converted to SI here.

        Raises
        ------
        KeyError
            For a channel the suite does not have (from :meth:`SensorSuite.index`).
        FaultError
            For any other invalid field.
        """
        index = suite.index(channel)
        magnitude = math.radians(_finite(magnitude_deg, 'magnitude_deg'))
        return cls(kind, index, start_s, end_s, magnitude, period_s, duty_cycle,
                   suite.channel_names[index])

    def is_active(self, t_s: float) -> bool:
        """``start_s <= t < end_s`` within :data:`TIME_TOLERANCE_S`, and "on" for intermittent."""
        if t_s < self.start_s - TIME_TOLERANCE_S:
            return False
        if self.end_s is not None and t_s >= self.end_s - TIME_TOLERANCE_S:
            return False
        if self.kind == 'intermittent':
            phase = (max(t_s - self.start_s, 0.0) + TIME_TOLERANCE_S) % self.period_s
            return phase < self.duty_cycle * self.period_s
        return True

    @property
    def label(self) -> str:
        """Human-readable ``kind@channel`` for messages and figure legends."""
        return f'{self.kind}@{self.channel_name or self.channel}'


class FaultedMeasurement(NamedTuple):
    """What :meth:`FaultSchedule.apply` returns for one tick."""

    y: NDArray[np.float64]
    """Faulty measurement, SI, one entry per channel."""
    active: NDArray[np.bool_]
    """True on channels with at least one active fault."""
    a: NDArray[np.float64]
    """Injected fault ``a(k) = y - y_clean`` per channel (ground truth), SI."""


@dataclass
class FaultSchedule:
    """A set of faults applied, tick by tick, to the healthy measurement of a sensor suite.

    The schedule is deterministic given the Generator passed to :meth:`apply`: every call draws
    exactly one standard normal per ``noise`` fault (active or not), so the random stream consumed
    does not depend on which faults happen to be active.  Its only state is the value a stuck-at
    fault latched at onset (:meth:`reset` clears it).

    Parameters
    ----------
    faults : iterable of Fault
    n_channels : int
        Number of channels of the measurement vector (``suite.size``).
    """

    faults: tuple[Fault, ...]
    n_channels: int
    _held: dict[int, float] = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self):
        self.faults = tuple(self.faults)
        for fault in self.faults:
            if not isinstance(fault, Fault):
                raise FaultError(f'a schedule holds Fault objects, got {fault!r}')
            if fault.channel >= self.n_channels:
                raise FaultError(f'{fault.label}: channel index {fault.channel} is outside '
                                 f'0..{self.n_channels - 1}')
        self._noise = [i for i, f in enumerate(self.faults) if f.kind == 'noise']

    @classmethod
    def from_specs(cls, specs: Iterable[Mapping[str, Any] | Fault], suite: SensorSuite) -> 'FaultSchedule':
        """Build a schedule from :class:`Fault` objects and/or scenario dicts (:func:`parse_fault`)."""
        faults = [s if isinstance(s, Fault) else parse_fault(s, suite) for s in specs]
        return cls(tuple(faults), suite.size)

    @property
    def faulty_channels(self) -> tuple[int, ...]:
        """Sorted 0-based indices of every channel that carries a fault at some time."""
        return tuple(sorted({f.channel for f in self.faults}))

    def reset(self) -> None:
        """Forget latched stuck-at values (start a new run)."""
        self._held.clear()

    def apply(self, t_s: float, y_clean: ArrayLike, rng: np.random.Generator) -> FaultedMeasurement:
        """Corrupt the healthy measurement of the tick at ``t_s``.

        Implements ``y(k) = y_clean(k) + D_f a(k)`` with ``a(k)`` from the active faults.

        Parameters
        ----------
        t_s : float
            Sample time of the tick, s.
        y_clean : array_like, shape (n_channels,)
            Healthy measurement ``C x + n`` in SI.
        rng : numpy.random.Generator
            Source of the noise-increase draws (seeded by the caller).

        Returns
        -------
        FaultedMeasurement
            ``(y, active, a)``.
        """
        t = _finite(t_s, 'tick time')
        y_clean = np.asarray(y_clean, dtype=float)
        if y_clean.shape != (self.n_channels,):
            raise FaultError(f'y_clean must have shape ({self.n_channels},), got {y_clean.shape}')
        if not isinstance(rng, np.random.Generator):
            raise FaultError(f'rng must be a numpy.random.Generator, got {type(rng).__name__}')
        draws = rng.standard_normal(len(self._noise)) if self._noise else ()
        draw_of = dict(zip(self._noise, draws))
        y = y_clean.copy()
        active = np.zeros(self.n_channels, dtype=bool)
        for i, fault in enumerate(self.faults):
            if not fault.is_active(t):
                if fault.kind == 'stuck':
                    self._held.pop(i, None)
                continue
            ch = fault.channel
            active[ch] = True
            if fault.kind in ('bias', 'intermittent'):
                y[ch] += fault.magnitude
            elif fault.kind == 'drift':
                y[ch] += fault.magnitude * max(t - fault.start_s, 0.0)
            elif fault.kind == 'noise':
                y[ch] += fault.magnitude * draw_of[i]
            else:  # stuck
                y[ch] = self._held.setdefault(i, float(y[ch]))
        return FaultedMeasurement(y, active, y - y_clean)


_SPEC_KEYS = {'kind', 'type', 'channel', 'sensor', 'start_s', 'end_s', 'magnitude',
              'magnitude_deg', 'period_s', 'duty_cycle'}


def parse_fault(spec: Mapping[str, Any], suite: SensorSuite) -> Fault:
    """Build a :class:`Fault` from a scenario-file mapping.

    Accepted keys: ``kind`` (or ``type``), ``channel`` (or ``sensor``: a channel name or 1-based
    sensor number), ``start_s``, optional ``end_s``, exactly one of ``magnitude_deg`` (degree-based
    unit of the channel) or ``magnitude`` (SI) unless the kind is ``stuck``, and for
    ``intermittent`` ``period_s`` and ``duty_cycle``.

    Example
    -------
    >>> from spacecraft_nodes.core.sensors import sensor_suite
    >>> f = parse_fault({'kind': 'bias', 'channel': 'gyro_q', 'start_s': 40, 'magnitude_deg': 0.3},
    ...                 sensor_suite('six'))
    >>> f.channel, round(f.magnitude, 6)
    (1, 0.005236)
    """
    if not isinstance(spec, Mapping):
        raise FaultError(f'a fault specification is a mapping, got {spec!r}')
    unknown = set(spec) - _SPEC_KEYS
    if unknown:
        raise FaultError(f'unknown fault field(s) {", ".join(sorted(unknown))}; allowed: '
                         f'{", ".join(sorted(_SPEC_KEYS))}')
    kind = spec.get('kind', spec.get('type'))
    if kind is None:
        raise FaultError(f'fault specification {dict(spec)} has no kind')
    kind = _canonical_kind(kind)
    channel = spec.get('channel', spec.get('sensor'))
    if channel is None:
        raise FaultError(f'{kind} fault has no channel')
    if 'start_s' not in spec:
        raise FaultError(f'{kind} fault on {channel!r} has no start_s')
    if 'magnitude' in spec and 'magnitude_deg' in spec:
        raise FaultError(f'{kind} fault on {channel!r}: give magnitude (SI) or magnitude_deg, '
                         'not both')
    if kind != 'stuck' and 'magnitude' not in spec and 'magnitude_deg' not in spec:
        raise FaultError(f'{kind} fault on {channel!r} has no magnitude_deg')
    extra = dict(suite=suite, end_s=spec.get('end_s'), period_s=spec.get('period_s'),
                 duty_cycle=spec.get('duty_cycle'))
    if 'magnitude' in spec:
        index = suite.index(channel)
        return Fault(kind, index, spec['start_s'], extra['end_s'], spec['magnitude'],
                     extra['period_s'], extra['duty_cycle'], suite.channel_names[index])
    return Fault.from_degrees(kind, channel, spec['start_s'], spec.get('magnitude_deg', 0.0),
                              **extra)
