"""Additive white Gaussian sensor noise, per channel.

``y_i(k) = C_i x(k) + n_i(k)``, ``n_i ~ N(0, sigma_i^2)`` independent over channels and samples.
Rate gyros share ``gyro_sigma_rad_s``; angle and summation sensors share ``angle_sigma_rad``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from spacecraft_nodes.core.sensors import SensorSuite

__all__ = ['SensorNoise', 'channel_sigmas']


def channel_sigmas(suite: SensorSuite, gyro_sigma_rad_s: float, angle_sigma_rad: float) -> NDArray:
    """Standard deviation per channel of ``suite``: gyro channels (unit rad/s) get the gyro value."""
    for name, value in (('gyro_sigma_rad_s', gyro_sigma_rad_s), ('angle_sigma_rad', angle_sigma_rad)):
        if not np.isfinite(value) or value < 0:
            raise ValueError(f'{name} must be finite and >= 0, got {value}')
    return np.array([gyro_sigma_rad_s if unit == 'rad/s' else angle_sigma_rad for unit in suite.units])


@dataclass
class SensorNoise:
    """Seeded noise source for one sensor suite.

    Parameters
    ----------
    sigma : ndarray (N,)
        Per-channel standard deviation in the channel's SI unit.
    rng : numpy.random.Generator
        The component's stream (see :func:`spacecraft_nodes.core.rng.stream`).
    enabled : bool
        When False, :meth:`sample` returns zeros and draws nothing.
    """

    sigma: NDArray
    rng: np.random.Generator
    enabled: bool = True

    def sample(self) -> NDArray:
        if not self.enabled:
            return np.zeros(len(self.sigma))
        return self.rng.standard_normal(len(self.sigma)) * self.sigma
