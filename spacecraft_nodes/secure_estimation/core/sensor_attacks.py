"""Additive attacks on sensor channels: ``y_i(k) = C_i x(k) + a_i(k)``.

The network node corrupts sensor messages on their way to the controller (report, "Task 3").
Each attack targets one or more channels of a :class:`~.sensors.SensorSuite` (by name, e.g.
``'angle_phi'``, or by 1-based sensor number, e.g. ``4``) during ``start_s <= t < end_s``:

* :class:`BiasAttack`     ``a(t) = magnitude``
* :class:`RampAttack`     ``a(t) = magnitude (t - start_s)`` (``magnitude`` is a slope per second)
* :class:`SinusoidAttack` ``a(t) = magnitude sin(2 pi f (t - start_s) + phase)``
* :class:`ReplayAttack`   records the clean channel during ``[record_start_s, record_end_s)`` and
  plays it back (looping) during ``[start_s, end_s)``: ``a(t) = y_rec(t') - y(t)`` with
  ``t' = record_start_s + ((t - start_s) mod (record_end_s - record_start_s))`` (latest recorded
  sample at or before ``t'``).

Magnitudes are SI inside (rad, rad/s, rad/s per second ...).  The helpers :func:`bias_deg`,
:func:`bias_deg_s`, :func:`ramp_deg_per_s`, :func:`ramp_deg_s_per_s`, :func:`sinusoid_deg`,
:func:`sinusoid_deg_s` take degree-based numbers with the unit in the name and remember which
channel unit they were meant for, so :class:`SensorAttackSchedule` rejects ``bias_deg`` on a gyro.
Everything is deterministic: the same sequence of ``apply`` calls gives the same output.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import partial
from typing import Any, ClassVar, Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from spacecraft_nodes.errors import SensorAttackError, finite_number

__all__ = [
    'SensorAttackError', 'SensorAttack', 'BiasAttack', 'RampAttack', 'SinusoidAttack',
    'ReplayAttack', 'SensorAttackSchedule', 'bias_deg', 'bias_deg_s', 'ramp_deg_per_s',
    'ramp_deg_s_per_s', 'sinusoid_deg', 'sinusoid_deg_s', 'replay', 'sensor_attack_from_dict',
    'REPLAY_TIME_TOLERANCE_S',
]

REPLAY_TIME_TOLERANCE_S = 1e-9
"""Slack when looking up a recorded sample, so ``t = k Ts`` round-off never misses a sample."""

Channel = str | int


_finite = partial(finite_number, error=SensorAttackError)


@dataclass(frozen=True, kw_only=True)
class SensorAttack:
    """Common fields of every attack.

    Attributes
    ----------
    channels : tuple of str or int
        Channel names or 1-based sensor numbers of the suite.
    start_s : float
        Attack onset (s, simulation time).
    end_s : float
        End of the attack (s, exclusive; default ``inf``).
    channel_unit : str or None
        SI unit of the channels this attack was written for (``'rad'`` or ``'rad/s'``), checked
        against the suite; ``None`` skips the check.
    """

    kind: ClassVar[str] = 'attack'
    channels: tuple[Channel, ...]
    start_s: float
    end_s: float = math.inf
    channel_unit: str | None = None

    def __post_init__(self):
        channels = self.channels
        if isinstance(channels, (str, int, np.integer)):
            channels = (channels,)
        channels = tuple(channels)
        if not channels:
            raise SensorAttackError(f'a {self.kind} attack needs at least one channel')
        for ch in channels:
            if isinstance(ch, bool) or not isinstance(ch, (str, int, np.integer)):
                raise SensorAttackError(f'channels are names or 1-based sensor numbers, got {ch!r}')
        object.__setattr__(self, 'channels', tuple(int(c) if not isinstance(c, str) else c
                                                   for c in channels))
        start = _finite(self.start_s, 'start_s')
        end = _finite(self.end_s, 'end_s', allow_inf=True)
        if not end > start:
            raise SensorAttackError(f'end_s ({end}) must be later than start_s ({start})')
        object.__setattr__(self, 'start_s', start)
        object.__setattr__(self, 'end_s', end)

    def active(self, t_s: float) -> bool:
        """``start_s <= t_s < end_s``."""
        return self.start_s <= t_s < self.end_s

    def offsets(self, t_s: float, y_clean: NDArray[np.float64]) -> NDArray[np.float64]:
        """``a(t)`` for each of :attr:`channels` (only called while :meth:`active`)."""
        raise NotImplementedError

    def observe(self, t_s: float, y_clean: NDArray[np.float64]) -> None:
        """See the clean channel values at ``t_s`` (only :class:`ReplayAttack` records)."""

    def reset(self) -> None:
        """Forget recorded data (only :class:`ReplayAttack` keeps any)."""

    def describe(self) -> str:
        chans = ', '.join(str(c) for c in self.channels)
        end = '' if math.isinf(self.end_s) else f' to {self.end_s:g} s'
        return f'{self.kind} on {chans} from {self.start_s:g} s{end}'


def _magnitudes(value: Any, n: int, name: str) -> tuple[float, ...]:
    if np.ndim(value) == 0:
        return (_finite(value, name),) * n
    values = tuple(_finite(v, name) for v in value)
    if len(values) != n:
        raise SensorAttackError(f'{name} has {len(values)} values for {n} channels; give one '
                                'number or one per channel')
    return values


@dataclass(frozen=True, kw_only=True)
class _MagnitudeAttack(SensorAttack):
    """An attack scaled by ``magnitude``: one SI number, or one per channel (validated here)."""

    magnitude: float | tuple[float, ...]

    def __post_init__(self):
        super().__post_init__()
        object.__setattr__(self, 'magnitude',
                           _magnitudes(self.magnitude, len(self.channels), 'magnitude'))


@dataclass(frozen=True, kw_only=True)
class BiasAttack(_MagnitudeAttack):
    """Constant offset ``a(t) = magnitude`` (SI, one number or one per channel)."""

    kind: ClassVar[str] = 'bias'

    def offsets(self, t_s, y_clean):
        return np.asarray(self.magnitude)


@dataclass(frozen=True, kw_only=True)
class RampAttack(_MagnitudeAttack):
    """Ramp ``a(t) = magnitude (t - start_s)``; ``magnitude`` is the slope (SI unit per s)."""

    kind: ClassVar[str] = 'ramp'

    def offsets(self, t_s, y_clean):
        return np.asarray(self.magnitude) * (t_s - self.start_s)


@dataclass(frozen=True, kw_only=True)
class SinusoidAttack(_MagnitudeAttack):
    """``a(t) = magnitude sin(2 pi frequency_hz (t - start_s) + phase_rad)``."""

    kind: ClassVar[str] = 'sinusoid'
    frequency_hz: float
    phase_rad: float = 0.0

    def __post_init__(self):
        super().__post_init__()
        f = _finite(self.frequency_hz, 'frequency_hz')
        if f < 0:
            raise SensorAttackError(f'frequency_hz must be >= 0, got {f}')
        object.__setattr__(self, 'frequency_hz', f)
        object.__setattr__(self, 'phase_rad', _finite(self.phase_rad, 'phase_rad'))

    def offsets(self, t_s, y_clean):
        arg = 2.0 * math.pi * self.frequency_hz * (t_s - self.start_s) + self.phase_rad
        return np.asarray(self.magnitude) * math.sin(arg)


@dataclass(frozen=True, kw_only=True)
class ReplayAttack(SensorAttack):
    """Record the clean channels during ``[record_start_s, record_end_s)``, replay them during
    ``[start_s, end_s)`` (looping over the recording), replacing the live values."""

    kind: ClassVar[str] = 'replay'
    record_start_s: float
    record_end_s: float
    _times: list = field(default_factory=list, init=False, repr=False, compare=False)
    _values: list = field(default_factory=list, init=False, repr=False, compare=False)

    def __post_init__(self):
        super().__post_init__()
        rs = _finite(self.record_start_s, 'record_start_s')
        re_ = _finite(self.record_end_s, 'record_end_s')
        if not re_ > rs:
            raise SensorAttackError(f'record_end_s ({re_}) must be later than record_start_s '
                                    f'({rs})')
        if re_ > self.start_s:
            raise SensorAttackError(f'the replay window must be recorded before it is played: '
                                    f'record_end_s ({re_}) is after start_s ({self.start_s})')
        object.__setattr__(self, 'record_start_s', rs)
        object.__setattr__(self, 'record_end_s', re_)

    def observe(self, t_s, y_clean):
        if self.record_start_s <= t_s < self.record_end_s:
            if self._times and t_s <= self._times[-1]:
                raise SensorAttackError(f'replay recording needs increasing time, got {t_s} s '
                                        f'after {self._times[-1]} s; call reset() to start over')
            self._times.append(float(t_s))
            self._values.append(np.array(y_clean, dtype=float))

    def reset(self):
        self._times.clear()
        self._values.clear()

    def offsets(self, t_s, y_clean):
        if not self._times:
            raise SensorAttackError(f'replay on {self.channels} has recorded nothing by {t_s} s: '
                                    f'no sample fell in [{self.record_start_s}, '
                                    f'{self.record_end_s}) s')
        duration = self.record_end_s - self.record_start_s
        t_rec = self.record_start_s + math.fmod(t_s - self.start_s, duration)
        i = int(np.searchsorted(self._times, t_rec + REPLAY_TIME_TOLERANCE_S, side='right')) - 1
        return self._values[max(i, 0)] - y_clean


class SensorAttackSchedule:
    """A set of attacks resolved against a sensor suite.

    Parameters
    ----------
    attacks : sequence of SensorAttack
    suite : SensorSuite or sequence of str
        The suite whose channels are attacked (or just its channel names; units are then not
        checked).

    Raises
    ------
    SensorAttackError
        For an unknown channel or a unit mismatch (e.g. :func:`bias_deg` on a rate gyro).
    """

    def __init__(self, attacks: Sequence[SensorAttack], suite):
        if isinstance(suite, (list, tuple)):
            names, units = tuple(str(s) for s in suite), None
        else:
            names, units = tuple(suite.channel_names), tuple(suite.units)
        self.channel_names = names
        self.n_channels = len(names)
        self.attacks: tuple[SensorAttack, ...] = tuple(attacks)
        self._index: list[NDArray[np.intp]] = []
        for attack in self.attacks:
            if not isinstance(attack, SensorAttack):
                raise SensorAttackError(f'expected a SensorAttack, got {attack!r}')
            idx = [self._resolve(ch) for ch in attack.channels]
            if len(set(idx)) != len(idx):
                raise SensorAttackError(f'{attack.describe()} lists a channel twice')
            if units is not None and attack.channel_unit is not None:
                for i in idx:
                    if units[i] != attack.channel_unit:
                        raise SensorAttackError(
                            f'{attack.describe()} is written for channels measured in '
                            f'{attack.channel_unit}, but {names[i]} (sensor {i + 1}) measures '
                            f'{units[i]}; use the helper for {units[i]} (e.g. '
                            f'{"bias_deg_s" if units[i] == "rad/s" else "bias_deg"})')
            self._index.append(np.asarray(idx, dtype=np.intp))

    def _resolve(self, channel: Channel) -> int:
        if isinstance(channel, str):
            if channel in self.channel_names:
                return self.channel_names.index(channel)
            raise SensorAttackError(f'unknown sensor channel {channel!r}; this suite has '
                                    f'{", ".join(self.channel_names)}')
        if 1 <= int(channel) <= self.n_channels:
            return int(channel) - 1
        raise SensorAttackError(f'sensor number {channel} is outside 1..{self.n_channels}')

    @property
    def attacked_sensors(self) -> tuple[int, ...]:
        """Every sensor some attack targets, 1-based, sorted."""
        return tuple(sorted({int(i) + 1 for idx in self._index for i in idx}))

    @property
    def first_start_s(self) -> float:
        """Earliest attack onset (``inf`` without attacks)."""
        return min((a.start_s for a in self.attacks), default=math.inf)

    def active_sensors(self, t_s: float) -> tuple[int, ...]:
        """Sensors under attack at ``t_s``, 1-based."""
        return tuple(sorted({int(i) + 1 for a, idx in zip(self.attacks, self._index)
                             if a.active(t_s) for i in idx}))

    def reset(self) -> None:
        """Clear replay recordings (start a new run)."""
        for attack in self.attacks:
            attack.reset()

    def apply(self, t_s: float, y: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Return ``(y_attacked, a_true)`` for the clean measurement ``y`` at time ``t_s``.

        ``y_attacked = y + a_true``; ``a_true`` is zero on channels not under attack.

        Raises
        ------
        SensorAttackError
            If ``t_s`` or ``y`` is not finite or ``y`` has the wrong length.
        """
        t = _finite(t_s, 't_s')
        y = np.asarray(y, dtype=float)
        if y.shape != (self.n_channels,):
            raise SensorAttackError(f'y must hold {self.n_channels} channel values, got shape '
                                    f'{y.shape}')
        if not np.isfinite(y).all():
            bad = [self.channel_names[i] for i in np.flatnonzero(~np.isfinite(y))]
            raise SensorAttackError(f'y contains NaN or Inf on channels {bad}')
        a = np.zeros(self.n_channels)
        for attack, idx in zip(self.attacks, self._index):
            attack.observe(t, y[idx])
            if attack.active(t):
                a[idx] += attack.offsets(t, y[idx])
        return y + a, a


# ---------------------------------------------------------------------- degree-based helpers
_DEG = math.pi / 180.0


def bias_deg(channels, *, magnitude_deg, start_s, end_s=math.inf) -> BiasAttack:
    """Bias on angle channels, ``magnitude_deg`` in degrees."""
    return BiasAttack(channels=channels, start_s=start_s, end_s=end_s, channel_unit='rad',
                      magnitude=np.multiply(magnitude_deg, _DEG).tolist())


def bias_deg_s(channels, *, magnitude_deg_s, start_s, end_s=math.inf) -> BiasAttack:
    """Bias on rate channels, ``magnitude_deg_s`` in deg/s."""
    return BiasAttack(channels=channels, start_s=start_s, end_s=end_s, channel_unit='rad/s',
                      magnitude=np.multiply(magnitude_deg_s, _DEG).tolist())


def ramp_deg_per_s(channels, *, slope_deg_per_s, start_s, end_s=math.inf) -> RampAttack:
    """Ramp on angle channels growing by ``slope_deg_per_s`` degrees every second."""
    return RampAttack(channels=channels, start_s=start_s, end_s=end_s, channel_unit='rad',
                      magnitude=np.multiply(slope_deg_per_s, _DEG).tolist())


def ramp_deg_s_per_s(channels, *, slope_deg_s_per_s, start_s, end_s=math.inf) -> RampAttack:
    """Ramp on rate channels growing by ``slope_deg_s_per_s`` deg/s every second."""
    return RampAttack(channels=channels, start_s=start_s, end_s=end_s, channel_unit='rad/s',
                      magnitude=np.multiply(slope_deg_s_per_s, _DEG).tolist())


def sinusoid_deg(channels, *, amplitude_deg, frequency_hz, start_s, end_s=math.inf,
                 phase_deg=0.0) -> SinusoidAttack:
    """Sinusoid on angle channels, amplitude in degrees."""
    return SinusoidAttack(channels=channels, start_s=start_s, end_s=end_s, channel_unit='rad',
                          magnitude=np.multiply(amplitude_deg, _DEG).tolist(),
                          frequency_hz=frequency_hz,
                          phase_rad=_finite(phase_deg, 'phase_deg') * _DEG)


def sinusoid_deg_s(channels, *, amplitude_deg_s, frequency_hz, start_s, end_s=math.inf,
                   phase_deg=0.0) -> SinusoidAttack:
    """Sinusoid on rate channels, amplitude in deg/s."""
    return SinusoidAttack(channels=channels, start_s=start_s, end_s=end_s, channel_unit='rad/s',
                          magnitude=np.multiply(amplitude_deg_s, _DEG).tolist(),
                          frequency_hz=frequency_hz,
                          phase_rad=_finite(phase_deg, 'phase_deg') * _DEG)


def replay(channels, *, record_start_s, record_end_s, start_s, end_s=math.inf) -> ReplayAttack:
    """Replay attack (no magnitude: the recording replaces the live channel)."""
    return ReplayAttack(channels=channels, start_s=start_s, end_s=end_s,
                        record_start_s=record_start_s, record_end_s=record_end_s)


_UNIT_SUFFIXES = {
    'bias': {'magnitude': (1.0, None), 'magnitude_deg': (_DEG, 'rad'),
             'magnitude_deg_s': (_DEG, 'rad/s')},
    'sinusoid': {'magnitude': (1.0, None), 'magnitude_deg': (_DEG, 'rad'),
                 'magnitude_deg_s': (_DEG, 'rad/s')},
    'ramp': {'magnitude': (1.0, None), 'magnitude_deg_per_s': (_DEG, 'rad'),
             'magnitude_deg_s_per_s': (_DEG, 'rad/s')},
}
_CLASSES = {'bias': BiasAttack, 'ramp': RampAttack, 'sinusoid': SinusoidAttack,
            'replay': ReplayAttack}


def sensor_attack_from_dict(spec: Mapping[str, Any]) -> SensorAttack:
    """Build an attack from a scenario mapping.

    Keys: ``kind`` (bias, ramp, sinusoid, replay), ``channels`` (name, number or list),
    ``start_s``, optional ``end_s``, and exactly one magnitude key - ``magnitude`` (SI),
    ``magnitude_deg`` / ``magnitude_deg_s`` (bias, sinusoid), ``magnitude_deg_per_s`` /
    ``magnitude_deg_s_per_s`` (ramp slope); sinusoid adds ``frequency_hz`` and optional
    ``phase_deg``; replay needs ``record_start_s`` and ``record_end_s``.
    """
    spec = dict(spec)
    kind = spec.pop('kind', None)
    if kind not in _CLASSES:
        raise SensorAttackError(f'unknown attack kind {kind!r}; use one of {", ".join(_CLASSES)}')
    if 'channels' not in spec or 'start_s' not in spec:
        raise SensorAttackError(f'a {kind} attack needs "channels" and "start_s"')
    kwargs: dict[str, Any] = {'channels': spec.pop('channels'), 'start_s': spec.pop('start_s')}
    if 'end_s' in spec:
        end = spec.pop('end_s')
        kwargs['end_s'] = math.inf if end is None else end
    if kind == 'replay':
        for key in ('record_start_s', 'record_end_s'):
            if key not in spec:
                raise SensorAttackError(f'a replay attack needs {key!r}')
            kwargs[key] = spec.pop(key)
    else:
        keys = [k for k in spec if k in _UNIT_SUFFIXES[kind]]
        if len(keys) != 1:
            raise SensorAttackError(f'a {kind} attack needs exactly one of '
                                    f'{", ".join(_UNIT_SUFFIXES[kind])}; got {keys or "none"}')
        scale, unit = _UNIT_SUFFIXES[kind][keys[0]]
        kwargs['magnitude'] = np.multiply(spec.pop(keys[0]), scale).tolist()
        kwargs['channel_unit'] = unit
        if kind == 'sinusoid':
            if 'frequency_hz' not in spec:
                raise SensorAttackError('a sinusoid attack needs "frequency_hz"')
            kwargs['frequency_hz'] = spec.pop('frequency_hz')
            kwargs['phase_rad'] = _finite(spec.pop('phase_deg', 0.0), 'phase_deg') * _DEG
    if spec:
        raise SensorAttackError(f'unexpected keys for a {kind} attack: {", ".join(sorted(spec))}')
    return _CLASSES[kind](**kwargs)
