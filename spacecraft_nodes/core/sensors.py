"""Sensor architectures: which linear combinations of the state each sensor measures.

* ``six``: three rate gyros (p, q, r) and three attitude-angle sensors (phi, theta, psi), C = I6.
* ``nine``: the six plus the summation sensors y7 = phi + theta, y8 = theta + psi, y9 = phi + psi
  (report, "Restoring one-fault observability").
* ``compact``: six channels, no extra sensor, every channel an attitude reading taken at a time
  offset ``tau = COMPACT_TIME_OFFSET_S`` (so rate and angle share each channel, all in rad):

  - channels 1-3, ``lead_phi``, ``lead_theta``, ``lead_psi``: the body-axis attitude propagated
    ``tau`` ahead with the gyro rate (a latency-compensated attitude output),
    ``y_i = angle_i + tau rate_i ~ angle_i(t + tau)``;
  - channels 4-6, ``lag_phi_theta``, ``lag_theta_psi``, ``lag_phi_psi``: skewed attitude heads
    whose axis lies between two body axes (small-angle reading ``angle_j + angle_k``, scaled like
    the summation sensors) reporting with latency ``tau``,
    ``y = (angle_j + angle_k) - tau (rate_j + rate_k) ~ (angle_j + angle_k)(t - tau)``.

  With ``A_d - I = [[0, 0], [Ts I3, 0]]`` the PBH test at ``z = 1`` shows that ``(A_d, C_J)`` is
  observable iff the angle part of ``C_J`` has rank 3: the angle rows
  ``e1, e2, e3, e1+e2, e2+e3, e1+e3`` have at most three in any plane, so every four of them
  span R^3 and every 4-channel subset is observable (one-attack observability, like ``nine``
  with N = 6).  The opposite signs of the rate terms (lead against lag) keep ``C`` invertible,
  ``det C = tau^3 det(2 S) = 16 tau^3 != 0`` (S the summation matrix): one sample of the six
  channels still fixes the full state.

Sensor indices are 1-based in user-facing text (``sensor 4`` is the roll-angle sensor), 0-based
in arrays.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from spacecraft_nodes.errors import ModelError

__all__ = ['SensorSuite', 'sensor_suite', 'SENSOR_SUITES', 'COMPACT_TIME_OFFSET_S', 'degree_unit']

_SIX_NAMES = ('gyro_p', 'gyro_q', 'gyro_r', 'angle_phi', 'angle_theta', 'angle_psi')
_SIX_UNITS = ('rad/s', 'rad/s', 'rad/s', 'rad', 'rad', 'rad')
_SUM_NAMES = ('sum_phi_theta', 'sum_theta_psi', 'sum_phi_psi')
_COMPACT_NAMES = ('lead_phi', 'lead_theta', 'lead_psi', 'lag_phi_theta', 'lag_theta_psi',
                  'lag_phi_psi')
COMPACT_TIME_OFFSET_S = 0.5
"""Time offset ``tau`` (s) of the ``compact`` channels: lead on 1-3, latency on 4-6."""


@dataclass(frozen=True)
class SensorSuite:
    """A named set of N linear sensors ``y = C x``.

    Attributes
    ----------
    name : str
    C : ndarray (N, 6)
    channel_names : tuple of str, one per row of ``C`` (the ``name`` field of the message)
    units : tuple of str
    """

    name: str
    C: NDArray[np.float64]
    channel_names: tuple[str, ...]
    units: tuple[str, ...]

    @property
    def size(self) -> int:
        return len(self.channel_names)

    def index(self, channel: str | int) -> int:
        """0-based index of a channel given by name or by 1-based sensor number."""
        if isinstance(channel, (int, np.integer)) and not isinstance(channel, bool):
            if 1 <= int(channel) <= self.size:
                return int(channel) - 1
            raise KeyError(f'sensor number {channel} is outside 1..{self.size} for the '
                           f'{self.name!r} suite')
        if channel in self.channel_names:
            return self.channel_names.index(channel)
        raise KeyError(f'unknown sensor channel {channel!r}; the {self.name!r} suite has '
                       f'{", ".join(self.channel_names)}')


def _six() -> SensorSuite:
    return SensorSuite('six', np.eye(6), _SIX_NAMES, _SIX_UNITS)


def _nine() -> SensorSuite:
    S = np.zeros((3, 6))
    S[0, [3, 4]] = 1.0
    S[1, [4, 5]] = 1.0
    S[2, [3, 5]] = 1.0
    return SensorSuite('nine', np.vstack([np.eye(6), S]), _SIX_NAMES + _SUM_NAMES,
                       _SIX_UNITS + ('rad',) * 3)


def _compact(time_offset_s: float = COMPACT_TIME_OFFSET_S) -> SensorSuite:
    S = np.array([[1.0, 1.0, 0.0], [0.0, 1.0, 1.0], [1.0, 0.0, 1.0]])
    tau = float(time_offset_s)
    C = np.block([[tau * np.eye(3), np.eye(3)], [-tau * S, S]])
    return SensorSuite('compact', C, _COMPACT_NAMES, ('rad',) * 6)


SENSOR_SUITES = {'six': _six, 'nine': _nine, 'compact': _compact}


def sensor_suite(name: str) -> SensorSuite:
    """Return the sensor suite called ``name`` (``six`` or ``nine``; later layers add more)."""
    try:
        suite = SENSOR_SUITES[name]()
    except KeyError:
        raise KeyError(f'unknown sensor suite {name!r}; known: {", ".join(SENSOR_SUITES)}') from None
    suite.C.setflags(write=False)
    return suite


def degree_unit(si_unit: str) -> str:
    """The unit a user reads a channel in: ``'rad/s' -> 'deg/s'``, ``'rad' -> 'deg'``.

    Raises
    ------
    ModelError
        For a unit that is not radian-based.
    """
    if si_unit.startswith('rad'):
        return 'deg' + si_unit[3:]
    raise ModelError(f'no degree-based unit for {si_unit!r}')
