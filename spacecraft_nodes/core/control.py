"""Inertia-scaled decentralised PD attitude law ``u = -K (x - x_ref)``.

Matching each axis' ``s^2 + (K_d/I) s + K_p/I`` to ``s^2 + 2 zeta w_n s + w_n^2`` gives
``K_p = w_n^2 I`` and ``K_d = 2 zeta w_n I`` (report, "Output-feedback PD controller"), so all
three axes share one closed-loop response whatever their inertia.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from spacecraft_nodes.core.model import ModelError, _inertia_vector

__all__ = ['NATURAL_FREQUENCY_RAD_S', 'DAMPING_RATIO', 'pd_gains', 'closed_loop_matrix',
           'pd_torque']

NATURAL_FREQUENCY_RAD_S = 0.1
DAMPING_RATIO = 0.8


def pd_gains(inertia_kg_m2: ArrayLike, natural_frequency_rad_s: float = NATURAL_FREQUENCY_RAD_S,
             damping_ratio: float = DAMPING_RATIO) -> NDArray[np.float64]:
    """Return the 3x6 gain ``K = [diag(K_d), diag(K_p)]`` acting on ``x = [rates, angles]``."""
    inertia = _inertia_vector(inertia_kg_m2)
    if not natural_frequency_rad_s > 0 or not damping_ratio > 0:
        raise ModelError('natural frequency and damping ratio must be > 0, got '
                         f'{natural_frequency_rad_s}, {damping_ratio}')
    K_p = natural_frequency_rad_s**2 * inertia
    K_d = 2.0 * damping_ratio * natural_frequency_rad_s * inertia
    return np.hstack([np.diag(K_d), np.diag(K_p)])


def closed_loop_matrix(A_d: NDArray, B_d: NDArray, K: NDArray) -> NDArray[np.float64]:
    """``A_cl = A_d - B_d K`` (report, "Discretisation")."""
    return np.asarray(A_d) - np.asarray(B_d) @ np.asarray(K)


def pd_torque(K: NDArray, x: NDArray, x_ref: NDArray) -> NDArray[np.float64]:
    """``u = -K (x - x_ref)`` in N m, for a state estimate or measurement ``x``."""
    return -(np.asarray(K) @ (np.asarray(x, dtype=float) - np.asarray(x_ref, dtype=float)))
