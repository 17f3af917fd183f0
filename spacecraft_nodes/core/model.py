"""Linearised three-axis attitude model and its exact zero-order-hold discretisation.

State ``x = [p, q, r, phi, theta, psi]`` (body rates in rad/s, attitude angles in rad), input
``u = [tau_x, tau_y, tau_z]`` (reaction-wheel torques in N m).  Around the stationary operating
point the gyroscopic cross products vanish and the small-angle kinematics give ``phi' = p`` etc.,
so the dynamics split into three double integrators (report, "System and model")::

    x' = A_c x + B_c u,   A_c = [[0, 0], [I3, 0]],   B_c = [[J^-1], [0]],   C_c = I6.

``A_c`` is nilpotent (``A_c @ A_c == 0``), so the matrix exponential and the ZOH integral stop
after two terms and the discretisation is exact (report, "Discretisation")::

    A_d = I6 + A_c Ts,   B_d = (I6 Ts + 1/2 A_c Ts^2) B_c.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from spacecraft_nodes.errors import ModelError

__all__ = [
    'STATE_NAMES', 'AXES', 'NOMINAL_INERTIA_KG_M2', 'SAMPLE_TIME_S',
    'ModelError', 'AttitudeModel', 'continuous_model', 'discretize_zoh', 'discretize_expm',
    'spectral_radius',
]

STATE_NAMES = ('p', 'q', 'r', 'phi', 'theta', 'psi')
AXES = ('roll', 'pitch', 'yaw')
NOMINAL_INERTIA_KG_M2 = (10.0, 12.0, 2.0)
SAMPLE_TIME_S = 0.1


def _inertia_vector(inertia_kg_m2: ArrayLike) -> NDArray[np.float64]:
    inertia = np.asarray(inertia_kg_m2, dtype=float)
    if inertia.shape != (3,):
        raise ModelError(f'inertia must hold 3 principal moments (Ix, Iy, Iz), got shape {inertia.shape}')
    if not np.all(np.isfinite(inertia)) or np.any(inertia <= 0):
        raise ModelError(f'principal moments of inertia must be finite and > 0, got {inertia.tolist()}')
    return inertia


def continuous_model(inertia_kg_m2: ArrayLike = NOMINAL_INERTIA_KG_M2):
    """Return ``(A_c, B_c, C_c)`` of the linearised attitude dynamics.

    Parameters
    ----------
    inertia_kg_m2 : array_like, shape (3,)
        Principal moments of inertia ``(Ix, Iy, Iz)`` in kg m^2.

    Returns
    -------
    A_c : ndarray (6, 6)
    B_c : ndarray (6, 3)
    C_c : ndarray (6, 6), the identity (three gyros and three angle sensors).
    """
    inertia = _inertia_vector(inertia_kg_m2)
    A_c = np.zeros((6, 6))
    A_c[3:, :3] = np.eye(3)
    B_c = np.zeros((6, 3))
    B_c[:3, :] = np.diag(1.0 / inertia)
    return A_c, B_c, np.eye(6)


def discretize_zoh(A_c: NDArray, B_c: NDArray, sample_time_s: float = SAMPLE_TIME_S):
    """Exact ZOH discretisation of a system whose ``A_c`` is nilpotent of index 2.

    ``A_d = I + A_c Ts`` and ``B_d = (I Ts + 1/2 A_c Ts^2) B_c`` (report, "Discretisation").

    Raises
    ------
    ModelError
        If ``A_c @ A_c`` is not zero: the two-term series would then be an approximation; use
        :func:`discretize_expm` instead.
    """
    A_c = np.asarray(A_c, dtype=float)
    B_c = np.asarray(B_c, dtype=float)
    if sample_time_s <= 0 or not np.isfinite(sample_time_s):
        raise ModelError(f'sample time must be finite and > 0 s, got {sample_time_s}')
    if not np.allclose(A_c @ A_c, 0.0, atol=1e-12):
        raise ModelError('A_c is not nilpotent of index 2; the closed-form ZOH does not apply')
    n = A_c.shape[0]
    Ts = float(sample_time_s)
    A_d = np.eye(n) + A_c * Ts
    B_d = (np.eye(n) * Ts + 0.5 * A_c * Ts**2) @ B_c
    return A_d, B_d


def discretize_expm(A_c: NDArray, B_c: NDArray, sample_time_s: float = SAMPLE_TIME_S):
    """General ZOH via the matrix exponential of the augmented matrix ``[[A, B], [0, 0]] Ts``.

    Used as the reference for :func:`discretize_zoh` and for models that are not nilpotent.
    """
    from scipy.linalg import expm

    A_c = np.asarray(A_c, dtype=float)
    B_c = np.asarray(B_c, dtype=float)
    n, m = B_c.shape
    aug = np.zeros((n + m, n + m))
    aug[:n, :n] = A_c
    aug[:n, n:] = B_c
    phi = expm(aug * sample_time_s)
    return phi[:n, :n], phi[:n, n:]


def spectral_radius(A: NDArray) -> float:
    """Largest eigenvalue modulus of ``A`` (``< 1`` means Schur stable)."""
    return float(np.max(np.abs(np.linalg.eigvals(np.asarray(A, dtype=float)))))


@dataclass(frozen=True)
class AttitudeModel:
    """The discrete linear attitude model at sample time ``Ts`` for given inertias.

    Attributes ``A_c, B_c, C`` (continuous) and ``A_d, B_d`` (exact ZOH) are computed once.
    """

    inertia_kg_m2: tuple[float, float, float] = NOMINAL_INERTIA_KG_M2
    sample_time_s: float = SAMPLE_TIME_S

    def __post_init__(self):
        inertia = _inertia_vector(self.inertia_kg_m2)
        object.__setattr__(self, 'inertia_kg_m2', tuple(float(v) for v in inertia))
        A_c, B_c, C = continuous_model(inertia)
        A_d, B_d = discretize_zoh(A_c, B_c, self.sample_time_s)
        for name, value in (('A_c', A_c), ('B_c', B_c), ('C', C), ('A_d', A_d), ('B_d', B_d)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def inertia(self) -> NDArray[np.float64]:
        """Principal moments as an array, kg m^2."""
        return np.asarray(self.inertia_kg_m2)
