"""Truth dynamics of the spacecraft behind one interface: linear (exact ZOH) or nonlinear.

Both plants hold the state ``x = [p, q, r, phi, theta, psi]`` and advance it by one sample
period under a torque held constant over the period (zero-order hold)::

    plant.step(u)  # x(k) -> x(k+1)

* :class:`LinearPlant`: ``x(k+1) = A_d x(k) + B_d u(k)`` with the exact ZOH of
  :mod:`spacecraft_nodes.core.model`.
* :class:`NonlinearPlant`: Euler's rigid-body equations with the gyroscopic terms,
  ``J w' = -w x (J w) + tau``, and the small-angle kinematics ``[phi, theta, psi]' = w``,
  integrated with fixed-step RK4 (``substeps`` per period).  Around ``w = 0`` it linearises to
  the linear plant, so the two differ only by the gyroscopic coupling: the model mismatch a user
  can measure.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from spacecraft_nodes.core.integrators import rk4_step
from spacecraft_nodes.core.model import SAMPLE_TIME_S, AttitudeModel, ModelError, _inertia_vector

__all__ = ['LinearPlant', 'NonlinearPlant', 'make_plant', 'PLANT_MODELS', 'euler_rigid_body']

PLANT_MODELS = ('linear', 'nonlinear')


def _state(x0: ArrayLike | None) -> NDArray[np.float64]:
    x = np.zeros(6) if x0 is None else np.array(x0, dtype=float)
    if x.shape != (6,) or not np.all(np.isfinite(x)):
        raise ModelError(f'initial state must be 6 finite numbers [p q r phi theta psi], got {x0!r}')
    return x


def _torque(u: ArrayLike) -> NDArray[np.float64]:
    u = np.asarray(u, dtype=float)
    if u.shape != (3,) or not all(map(math.isfinite, u.tolist())):
        raise ModelError(f'torque must be 3 finite numbers in N m, got {u!r}')
    return u


@dataclass
class LinearPlant:
    """Linearised attitude dynamics, exact ZOH: ``x(k+1) = A_d x(k) + B_d u(k)``."""

    inertia_kg_m2: tuple[float, float, float]
    sample_time_s: float = SAMPLE_TIME_S
    x: NDArray[np.float64] = field(default=None)

    def __post_init__(self):
        self.model = AttitudeModel(tuple(self.inertia_kg_m2), self.sample_time_s)
        self.x = _state(self.x)

    def step(self, u: ArrayLike) -> NDArray[np.float64]:
        self.x = self.model.A_d @ self.x + self.model.B_d @ _torque(u)
        return self.x


def euler_rigid_body(_t: float, x: NDArray, u: NDArray, inertia: NDArray) -> NDArray:
    """Right-hand side: ``w' = J^-1 (tau - w x (J w))``, ``[phi, theta, psi]' = w``."""
    w = x[:3]
    w_dot = (u - np.cross(w, inertia * w)) / inertia
    return np.concatenate([w_dot, w])


@dataclass
class NonlinearPlant:
    """Euler's equations with gyroscopic coupling and small-angle kinematics, RK4-integrated."""

    inertia_kg_m2: tuple[float, float, float]
    sample_time_s: float = SAMPLE_TIME_S
    x: NDArray[np.float64] = field(default=None)
    substeps: int = 10

    def __post_init__(self):
        self._inertia = _inertia_vector(self.inertia_kg_m2)
        self.x = _state(self.x)
        if int(self.substeps) != self.substeps or self.substeps < 1:
            raise ModelError(f'substeps must be an integer >= 1, got {self.substeps!r}')
        self._h = self.sample_time_s / int(self.substeps)

    def step(self, u: ArrayLike) -> NDArray[np.float64]:
        u = _torque(u)
        x = self.x
        for i in range(int(self.substeps)):
            x = rk4_step(euler_rigid_body, i * self._h, x, self._h, u, self._inertia)
        self.x = x
        return self.x


def make_plant(model: str, inertia_kg_m2, sample_time_s: float = SAMPLE_TIME_S,
               x0: ArrayLike | None = None, substeps: int = 10):
    """Build the plant named ``model`` (``'linear'`` or ``'nonlinear'``)."""
    if model == 'linear':
        return LinearPlant(tuple(inertia_kg_m2), sample_time_s, x0)
    if model == 'nonlinear':
        return NonlinearPlant(tuple(inertia_kg_m2), sample_time_s, x0, substeps)
    raise ModelError(f'unknown plant model {model!r}; choose one of {", ".join(PLANT_MODELS)}')
