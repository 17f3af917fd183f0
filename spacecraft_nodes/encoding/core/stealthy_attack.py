"""The perfectly stealthy integrity attacker of Joo, Qu and Namerikawa (2021), Lemma 1.

The attacker sits in the network, knows ``(A, B, C, K)`` and runs its own copy of the closed
loop (report, "The perfectly stealthy attack")::

    x_a' = A x_a + B u_a,   u_a = -K_a x_a + r_a,   y_a = -C x_a,   K_a = K,   x_a(t_s) = 0,

injecting ``u_a`` on the actuator channel (added to ``u_tx``) and ``y_a`` on the sensor channel
(added to ``y``) over ``t_s <= t < t_e`` (the end ``t_e`` optional: never by default).  ``r_a`` (N m) acts on one target axis.  The
plant deviation caused by ``u_a`` obeys the same equation as ``x_a``, so ``C x + y_a`` is what the
un-attacked loop would have measured and an observer residual does not move.  The attacker's copy
self-stabilises towards the set-point ``r_a / K_p`` on the target angle, so ``u_a -> 0``.

Stopping.  From ``t_e`` on the attacker injects nothing and its copy is reset, ``x_a = 0``: the
measurement shows the plant's true deviation again, and the controller brings it back (the
recovery the report shows once the attack is switched off).  A later start begins from
``x_a = 0`` as Lemma 1 requires.

Sampled link.  The link carries samples, so ``u_a`` reaches the plant held over each link period.
To stay *perfectly* stealthy the attacker integrates its copy with the same held input it injects:
``u_a,n = -K x_a(t_n) + r_a`` is latched at ``t_n`` and ``x_a' = A x_a + B u_a,n`` is integrated
over ``[t_n, t_n + T]`` with the RK4 scheme of :mod:`.integrators` (exact here: ``A`` is nilpotent
and the input is constant, so the solution is a quadratic in ``t``).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from spacecraft_nodes.errors import AttackError
from spacecraft_nodes.core.integrators import rk4_advance_affine
from spacecraft_nodes.core.model import AXES

__all__ = ['AttackError', 'StealthyAttackParameters', 'StealthyAttacker', 'linear_rhs',
           'attack_setpoint_rad', 'DEFAULT_R_A_N_M', 'DEFAULT_ATTACK_START_S']

DEFAULT_R_A_N_M = 1.0
DEFAULT_ATTACK_START_S = 40.0
_TIME_TOLERANCE_S = 1e-9


def _axis_index(axis) -> int:
    if isinstance(axis, (int, np.integer)) and not isinstance(axis, bool):
        if 0 <= int(axis) < 3:
            return int(axis)
        raise AttackError(f'target axis index must be 0, 1 or 2, got {axis}')
    if axis in AXES:
        return AXES.index(axis)
    raise AttackError(f'unknown target axis {axis!r}; known: {", ".join(AXES)}')


@dataclass(frozen=True)
class StealthyAttackParameters:
    """Lemma-1 attack schedule and magnitude.

    Attributes
    ----------
    r_a_n_m : float
        Attack reference torque ``r_a`` on the target axis, N m (1.0).
    target_axis : str or int
        ``'roll'``, ``'pitch'`` or ``'yaw'`` (or 0..2); pitch by default.
    start_time_s : float
        Injection instant ``t_s``, s (40 s as in the report).
    end_time_s : float or None
        First instant ``t_e`` at which the attacker no longer injects, s (None: never).
    """

    r_a_n_m: float = DEFAULT_R_A_N_M
    target_axis: str | int = 'pitch'
    start_time_s: float = DEFAULT_ATTACK_START_S
    end_time_s: float | None = None

    def __post_init__(self):
        if not np.isfinite(self.r_a_n_m):
            raise AttackError(f'r_a must be finite (N m), got {self.r_a_n_m}')
        if not np.isfinite(self.start_time_s) or self.start_time_s < 0:
            raise AttackError(f'attack start time must be finite and >= 0 s, got '
                              f'{self.start_time_s}')
        if self.end_time_s is not None and not (np.isfinite(self.end_time_s)
                                                and self.end_time_s > self.start_time_s):
            raise AttackError(f'attack end time must be finite and after the start '
                              f'({self.start_time_s:g} s), got {self.end_time_s}')
        _axis_index(self.target_axis)

    @property
    def end_or_never_s(self) -> float:
        """``t_e``, or ``inf`` when the attack never ends."""
        return np.inf if self.end_time_s is None else float(self.end_time_s)

    @property
    def axis_index(self) -> int:
        """0-based index of the target axis (0 roll, 1 pitch, 2 yaw)."""
        return _axis_index(self.target_axis)

    def r_a_vector(self) -> NDArray[np.float64]:
        """``r_a`` as a torque vector (3,), N m, non-zero on the target axis only."""
        r = np.zeros(3)
        r[self.axis_index] = self.r_a_n_m
        return r


def attack_setpoint_rad(params: StealthyAttackParameters, K: ArrayLike) -> float:
    """Target-angle set-point of the attacker's copy, ``r_a / K_p`` (rad) for ``K = [K_d, K_p]``."""
    K = np.asarray(K, dtype=float)
    i = params.axis_index
    return float(params.r_a_n_m / K[i, 3 + i])


def linear_rhs(t: float, x: NDArray, A: NDArray, B: NDArray, u: NDArray) -> NDArray[np.float64]:
    """``x' = A x + B u`` for row-stacked states ``x (..., n)`` and a held input ``u (..., m)``.

    The plant, the observer's model and the attacker's copy integrate it with
    :func:`~spacecraft_nodes.core.integrators.rk4_advance_affine` (``A.T`` and the held ``u B^T``):
    the same RK4 map, with ``u B^T`` computed once per period instead of at every stage."""
    return x @ A.T + u @ B.T


class StealthyAttacker:
    """Network-side Lemma-1 attacker (one component per link).

    Parameters
    ----------
    params : StealthyAttackParameters or sequence of them
        A sequence builds a batch of independent attackers (leading batch dimension).
    A, B, C, K : arrays
        The continuous model and the PD gain (``K_a = K``).
    n_substeps : int
        RK4 steps per link period for the copy ``x_a`` (1 is exact; see module docstring).

    Notes
    -----
    Per link sample ``t_n``: call :meth:`inject` (latches and returns ``u_a, y_a``), add ``u_a`` to
    the actuator message and ``y_a`` to the sensor message, then :meth:`advance` over the period.
    Outside ``[t_s, t_e)`` both are exactly zero and ``x_a`` is held at 0.  ``r_a``,
    ``start_time_s`` and ``end_time_s`` are plain attributes: a live command may change them
    between samples (a new ``r_a`` keeps the attack stealthy, the copy integrates what is injected).
    """

    def __init__(self, params: StealthyAttackParameters | Sequence[StealthyAttackParameters],
                 A: ArrayLike, B: ArrayLike, C: ArrayLike, K: ArrayLike, n_substeps: int = 1):
        self.A = np.asarray(A, dtype=float)
        self.B = np.asarray(B, dtype=float)
        self.C = np.asarray(C, dtype=float)
        self.K = np.asarray(K, dtype=float)
        if self.K.shape != (self.B.shape[1], self.A.shape[0]):
            raise AttackError(f'K must have shape {(self.B.shape[1], self.A.shape[0])}, got '
                              f'{self.K.shape}')
        if isinstance(params, StealthyAttackParameters):
            self.r_a = params.r_a_vector()
            self.start_time_s = np.float64(params.start_time_s)
            self.end_time_s = np.float64(params.end_or_never_s)
        else:
            params = list(params)
            if not params or not all(isinstance(p, StealthyAttackParameters) for p in params):
                raise AttackError('expected StealthyAttackParameters or a non-empty sequence')
            self.r_a = np.array([p.r_a_vector() for p in params])
            self.start_time_s = np.array([p.start_time_s for p in params])
            self.end_time_s = np.array([p.end_or_never_s for p in params])
        self.params = params
        self.n_substeps = int(n_substeps)
        batch = self.r_a.shape[:-1]
        self.x_a = np.zeros(batch + (self.A.shape[0],))
        self.u_a = np.zeros(batch + (self.B.shape[1],))
        self.y_a = np.zeros(batch + (self.C.shape[0],))

    def is_active(self, t: float):
        """Injecting at sample ``t``, ``t_s <= t < t_e`` (per batch member)."""
        return (t >= self.start_time_s - _TIME_TOLERANCE_S) & (t < self.end_time_s - _TIME_TOLERANCE_S)

    def inject(self, t: float):
        """Latch and return ``(u_a, y_a)`` at ``t``: ``u_a = -K x_a + r_a``, ``y_a = -C x_a``
        while active; zeros (and the copy reset to ``x_a = 0``) otherwise."""
        active = np.asarray(self.is_active(t))[..., None]
        self.x_a = np.where(active, self.x_a, 0.0)
        self.u_a = np.where(active, -(self.x_a @ self.K.T) + self.r_a, 0.0)
        self.y_a = np.where(active, -(self.x_a @ self.C.T), 0.0)
        return self.u_a, self.y_a

    def advance(self, t: float, duration: float) -> None:
        """Integrate ``x_a' = A x_a + B u_a,n`` over the link period with ``u_a,n`` held."""
        self.x_a = rk4_advance_affine(self.A.T, self.x_a, duration, self.n_substeps,
                                      self.u_a @ self.B.T)
