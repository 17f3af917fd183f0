"""Sensor architectures: which linear combinations of the state each sensor measures.

* ``six``: three rate gyros (p, q, r) and three attitude-angle sensors (phi, theta, psi), C = I6.
* ``nine``: the six plus the summation sensors y7 = phi + theta, y8 = theta + psi, y9 = phi + psi
  (report, "Restoring one-fault observability").

Sensor indices are 1-based in user-facing text (``sensor 4`` is the roll-angle sensor), 0-based
in arrays.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ['SensorSuite', 'sensor_suite', 'SENSOR_SUITES']

_SIX_NAMES = ('gyro_p', 'gyro_q', 'gyro_r', 'angle_phi', 'angle_theta', 'angle_psi')
_SIX_UNITS = ('rad/s', 'rad/s', 'rad/s', 'rad', 'rad', 'rad')
_SUM_NAMES = ('sum_phi_theta', 'sum_theta_psi', 'sum_phi_psi')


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


SENSOR_SUITES = {'six': _six, 'nine': _nine}


def sensor_suite(name: str) -> SensorSuite:
    """Return the sensor suite called ``name`` (``six`` or ``nine``; later layers add more)."""
    try:
        suite = SENSOR_SUITES[name]()
    except KeyError:
        raise KeyError(f'unknown sensor suite {name!r}; known: {", ".join(SENSOR_SUITES)}') from None
    suite.C.setflags(write=False)
    return suite
