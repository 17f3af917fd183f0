"""Unknown-input observer for sensor faults: the general delayed design and the runtime observer.

Design (Sundaram-style delayed UIO, :func:`design_uio`)
-------------------------------------------------------
For ``x(k+1) = A x + B_u u + B_f a``, ``y = C x + D_f a`` with known input ``u`` and unknown input
``a`` (the faults: a unit column of ``D_f`` per faulty sensor, ``B_f = 0``), stack ``L + 1``
outputs ``Y[k:k+L] = O_L x(k) + J_L A[k:k+L] + M_L U[k:k+L]`` (:func:`window_matrices`) with the
smallest window ``L`` for which ``rank J_L - rank J_{L-1} = q`` (:func:`minimal_delay`).  The
observer::

    x_hat(k+1) = E x_hat(k) + F (Y[k:k+L] - M_L U[k:k+L]) + B_u u(k),
    F = S + G N,   S = [B_f 0 ... 0] J_L^+,   N J_L = 0,   E = A - F O_L,

decouples the error ``e(k+1) = E e(k)`` from ``a`` because ``F J_L = [B_f 0 ... 0]``; the free
gain ``G`` places the eigenvalues of ``E`` (:func:`~spacecraft_nodes.core.control.place` on the
dual pair).  The fault follows from (report, Tasks 1-2)::

    a_hat(k) = [B_f; D_f]^+ [x_hat(k+1) - A x_hat(k) - B_u u(k); y(k) - C x_hat(k)].

For sensor faults ``L = 0`` and ``S = 0``; with every channel hypothesised faulty
(``D_f = I``) ``N`` is empty, so ``F = 0`` and ``E = A``: the design collapses to a simulation of
the model driven by the known input (``UIODesign.is_collapsed``).

Runtime observer (:class:`UnknownInputObserver`)
------------------------------------------------
The controller feeds back the *faulty* measurement, so a fault also reaches the dynamics through
the loop; the observer therefore propagates with the *known* torque command ``u(k)`` it hears on
the link, ``x_hat(k+1) = A x_hat(k) + B u(k)``, which is exact in the real loop.  A pure
simulation is exact only for the design inertia, so the runtime observer is a bank of two
``L = 0, S = 0`` observers (:class:`KnownInputKalman`) whose free gain ``G_k`` is the Kalman gain
of its model restricted to the channels not hypothesised faulty (``F_k = G_k N_k``):

* the *robust* observer augments the state with the per-axis control-effectiveness error
  ``eta = -delta / (1 + delta)`` of a true inertia ``(1 + delta) I_nom`` (input matrix
  ``B (1 + eta)``) and a small white acceleration for unmodelled torques; its innovation is the
  published ``residual``, the detector's input;
* the *nominal* observer trusts the design inertia and has no process noise (the weighted
  least-squares fit of the healthy data propagated by the exact model); on a channel under the
  fault hypothesis ``a_hat = y - C x_hat_nominal``, elsewhere ``a_hat`` is the residual.

Both leave out, each sample, the channels whose alarm is active in an internal
:class:`~spacecraft_nodes.core.detector.Detector` (same class and parameters as the detector
node, fed the same residual, so the two agree) and any single-sample innovation beyond
``outlier_gate_sigma`` standard deviations (so the first faulty samples, before the alarm is
confirmed, do not leak into the estimates).

Limits: ``a_hat`` on an isolated channel assumes the design inertia, so under an inertia error
it carries about ``|delta|`` times the attitude change since the channel was isolated; after an
angle-sensor fault the nominal observer dead-reckons that angle with the rate it had fitted; a
fault smaller than the outlier gate and the alarm threshold is partly absorbed.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import null_space

from spacecraft_nodes.errors import GainDesignError, UIOError
from spacecraft_nodes.core.control import place
from spacecraft_nodes.core.detector import Detector, DetectorEvent, DetectorParameters
from spacecraft_nodes.core.model import AttitudeModel
from spacecraft_nodes.core.noise import channel_sigmas
from spacecraft_nodes.core.sensors import SensorSuite, sensor_suite

__all__ = [
    'DEFAULT_GYRO_NOISE_SIGMA_RAD_S', 'DEFAULT_ANGLE_NOISE_SIGMA_RAD', 'INERTIA_UNCERTAINTY',
    'OUTLIER_GATE_SIGMA', 'UNMODELLED_ACCELERATION_SIGMA_RAD_S2', 'UIOError',
    'channel_noise_sigma', 'effectiveness_sigma_for',
    'sensor_fault_matrices', 'window_matrices', 'minimal_delay', 'UIODesign', 'design_uio',
    'UIOParameters', 'KnownInputKalman', 'UIOStep', 'UnknownInputObserver', 'UIORun', 'run_uio',
]

DEFAULT_GYRO_NOISE_SIGMA_RAD_S = math.radians(0.05)
"""Rate-gyro noise standard deviation: 0.05 deg/s."""
DEFAULT_ANGLE_NOISE_SIGMA_RAD = math.radians(0.01)
"""Angle-sensor noise standard deviation: 0.01 deg (36 arcsec), a coarse star-tracker class."""
INERTIA_UNCERTAINTY = 0.6
"""Relative inertia error the robust observer is designed for (the sweep's +-60 %)."""
OUTLIER_GATE_SIGMA = 3.0
"""Single-sample innovation gate, in innovation standard deviations."""
UNMODELLED_ACCELERATION_SIGMA_RAD_S2 = 1e-5
"""White angular-acceleration noise of the robust observer, rad/s^2 (see :class:`UIOParameters`)."""


def channel_noise_sigma(suite: SensorSuite,
                        gyro_sigma_rad_s: float = DEFAULT_GYRO_NOISE_SIGMA_RAD_S,
                        angle_sigma_rad: float = DEFAULT_ANGLE_NOISE_SIGMA_RAD) -> NDArray[np.float64]:
    """Noise std per channel of ``suite`` (:func:`~spacecraft_nodes.core.noise.channel_sigmas`)
    with the project's defaults, 0.05 deg/s and 0.01 deg."""
    return channel_sigmas(suite, gyro_sigma_rad_s, angle_sigma_rad)


def effectiveness_sigma_for(inertia_uncertainty: float = INERTIA_UNCERTAINTY) -> float:
    """Prior std of the effectiveness error ``eta = -delta/(1+delta)`` for ``|delta| <= d``.

    The largest ``|eta|`` is ``d / (1 - d)`` (at ``delta = -d``); the prior puts it at 2 sigma.
    ``d = 0.6`` gives 0.75.
    """
    if not 0 <= inertia_uncertainty < 1:
        raise UIOError(f'inertia uncertainty must be in [0, 1), got {inertia_uncertainty}')
    return 0.5 * inertia_uncertainty / (1.0 - inertia_uncertainty)


# --------------------------------------------------------------------------------------------
# Design
# --------------------------------------------------------------------------------------------

def sensor_fault_matrices(n_states: int, n_outputs: int, channels: Sequence[int]):
    """``(B_f, D_f)`` for sensor faults on ``channels`` (0-based): ``B_f = 0``, unit columns of ``D_f``.

    Report, "Fault model": a sensor fault never enters the dynamics and adds one unit column to
    ``D_f`` per faulty channel.
    """
    channels = [int(c) for c in channels]
    if len(set(channels)) != len(channels):
        raise UIOError(f'faulty channels must be distinct, got {channels}')
    if any(not 0 <= c < n_outputs for c in channels):
        raise UIOError(f'faulty channels must be in 0..{n_outputs - 1}, got {channels}')
    D_f = np.zeros((n_outputs, len(channels)))
    D_f[channels, range(len(channels))] = 1.0
    return np.zeros((n_states, len(channels))), D_f


def window_matrices(A: ArrayLike, B: ArrayLike, C: ArrayLike, D: ArrayLike, L: int):
    """``(O_L, J_L)`` of ``Y[k:k+L] = O_L x(k) + J_L U[k:k+L]`` for ``x+ = A x + B u, y = C x + D u``.

    ``O_L = [C; CA; ...; CA^L]``; block ``(i, j)`` of ``J_L`` is ``D`` for ``i = j``,
    ``C A^(i-j-1) B`` for ``i > j`` and zero above the diagonal.
    """
    A, B, C, D = (np.atleast_2d(np.asarray(M, dtype=float)) for M in (A, B, C, D))
    if L < 0:
        raise UIOError(f'window L must be >= 0, got {L}')
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    if A.shape != (n, n) or B.shape[0] != n or C.shape[1] != n or D.shape != (p, m):
        raise UIOError(f'inconsistent shapes A {A.shape}, B {B.shape}, C {C.shape}, D {D.shape}')
    powers = [np.eye(n)]
    for _ in range(L):
        powers.append(A @ powers[-1])
    O_L = np.vstack([C @ P for P in powers])
    J_L = np.zeros(((L + 1) * p, (L + 1) * m))
    for i in range(L + 1):
        for j in range(i + 1):
            block = D if i == j else C @ powers[i - j - 1] @ B
            J_L[i * p:(i + 1) * p, j * m:(j + 1) * m] = block
    return O_L, J_L


def _rank(M: NDArray) -> int:
    return int(np.linalg.matrix_rank(M)) if M.size else 0


def minimal_delay(A: ArrayLike, B_f: ArrayLike, C: ArrayLike, D_f: ArrayLike,
                  max_delay: int | None = None) -> int:
    """Smallest ``L`` with ``rank J_L - rank J_{L-1} = q`` (the unknown input is invertible).

    Raises
    ------
    UIOError
        If no ``L <= max_delay`` (default: the state dimension) satisfies the condition.
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    B_f = np.asarray(B_f, dtype=float).reshape(A.shape[0], -1)
    q = B_f.shape[1]
    max_delay = A.shape[0] if max_delay is None else int(max_delay)
    previous = 0
    for L in range(max_delay + 1):
        _, J_L = window_matrices(A, B_f, C, np.asarray(D_f, dtype=float).reshape(-1, q), L)
        rank = _rank(J_L)
        if rank - previous == q:
            return L
        previous = rank
    raise UIOError(f'the {q} unknown input(s) cannot be reconstructed with a window L <= '
                   f'{max_delay} (rank J_L - rank J_(L-1) never reaches {q})')


@dataclass(frozen=True)
class UIODesign:
    """A delayed unknown-input observer ``x_hat(k+1) = E x_hat(k) + F (Y - M_L U) + B_u u(k)``.

    Attributes: the model ``A, B_u, C, B_f, D_f``; the window ``L``; ``O_L``, ``J_L``, ``M_L``;
    the gains ``S``, ``N``, ``G``, ``F = S + G N`` and ``E = A - F O_L``; ``reconstruction``
    ``= [B_f; D_f]^+``.
    """

    A: NDArray
    B_u: NDArray
    C: NDArray
    B_f: NDArray
    D_f: NDArray
    L: int
    O_L: NDArray
    J_L: NDArray
    M_L: NDArray
    S: NDArray
    N: NDArray
    G: NDArray
    F: NDArray
    E: NDArray
    reconstruction: NDArray

    @property
    def is_collapsed(self) -> bool:
        """True when ``F = 0`` and ``E = A``: the observer is a simulation of the model."""
        return bool(np.allclose(self.F, 0.0) and np.allclose(self.E, self.A))

    def step(self, x_hat: ArrayLike, Y_window: ArrayLike, U_window: ArrayLike) -> NDArray:
        """``x_hat(k+1)`` from ``x_hat(k)``, outputs ``y(k..k+L)`` and known inputs ``u(k..k+L)``.

        ``Y_window`` has shape ``(L+1, p)``, ``U_window`` shape ``(L+1, m_u)``.
        """
        Y = np.asarray(Y_window, dtype=float).reshape(-1)
        U = np.asarray(U_window, dtype=float).reshape(self.L + 1, -1)
        return self.E @ np.asarray(x_hat, dtype=float) + self.F @ (Y - self.M_L @ U.reshape(-1)) \
            + self.B_u @ U[0]

    def reconstruct(self, x_hat_k: ArrayLike, x_hat_next: ArrayLike, y_k: ArrayLike,
                    u_k: ArrayLike) -> NDArray:
        """``a_hat(k) = [B_f; D_f]^+ [x_hat(k+1) - A x_hat(k) - B_u u(k); y(k) - C x_hat(k)]``."""
        x_k = np.asarray(x_hat_k, dtype=float)
        stacked = np.concatenate([np.asarray(x_hat_next, dtype=float) - self.A @ x_k
                                  - self.B_u @ np.asarray(u_k, dtype=float),
                                  np.asarray(y_k, dtype=float) - self.C @ x_k])
        return self.reconstruction @ stacked


def design_uio(A: ArrayLike, C: ArrayLike, B_f: ArrayLike, D_f: ArrayLike,
               B_u: ArrayLike | None = None, *, delay: int | None = None,
               max_delay: int | None = None, poles: Sequence[complex] | None = None,
               G: ArrayLike | None = None) -> UIODesign:
    """Design the delayed UIO for ``x+ = A x + B_u u + B_f a``, ``y = C x + D_f a``.

    Parameters
    ----------
    A, C, B_f, D_f : array_like
        Model and fault matrices (``B_f`` n x q, ``D_f`` p x q).
    B_u : array_like, optional
        Known-input matrix (n x m_u); default no known input.
    delay : int, optional
        Window ``L``; default :func:`minimal_delay`.
    max_delay : int, optional
        Search bound for the minimal delay.
    poles : sequence, optional
        Eigenvalues for ``E``, placed with the free gain ``G`` on the pair ``(A - S O_L, N O_L)``.
    G : array_like, optional
        The free gain itself (n x rows of N); default zero (or from ``poles``).

    Returns
    -------
    UIODesign

    Raises
    ------
    UIOError
        If the unknown input is not reconstructable (rank condition, ``[B_f; D_f]`` without
        full column rank), the decoupling has no solution, or the poles cannot be placed.

    Notes
    -----
    Sundaram & Hadjicostis, "Delayed observers for linear systems with unknown inputs", IEEE TAC
    52(2), 2007: ``F J_L = [B_f 0 ... 0]`` with general solution ``F = S + G N``,
    ``S = [B_f 0] J_L^+`` and ``N`` an orthonormal basis of the left null space of ``J_L``.

    Example
    -------
    >>> import numpy as np
    >>> from spacecraft_nodes.core.model import AttitudeModel
    >>> m = AttitudeModel()
    >>> B_f, D_f = sensor_fault_matrices(6, 6, range(6))
    >>> d = design_uio(m.A_d, m.C, B_f, D_f, m.B_d)
    >>> d.L, d.N.shape[0], d.is_collapsed
    (0, 0, True)
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    n = A.shape[0]
    C = np.atleast_2d(np.asarray(C, dtype=float))
    p = C.shape[0]
    B_f = np.asarray(B_f, dtype=float).reshape(n, -1)
    q = B_f.shape[1]
    D_f = np.asarray(D_f, dtype=float).reshape(p, q)
    B_u = np.zeros((n, 0)) if B_u is None else np.asarray(B_u, dtype=float).reshape(n, -1)
    for name, M in (('A', A), ('C', C), ('B_f', B_f), ('D_f', D_f), ('B_u', B_u)):
        if not np.all(np.isfinite(M)):
            raise UIOError(f'{name} has non-finite entries')
    stacked = np.vstack([B_f, D_f])
    if _rank(stacked) < q:
        raise UIOError('[B_f; D_f] must have full column rank: the faults are not separable')
    L = minimal_delay(A, B_f, C, D_f, max_delay) if delay is None else int(delay)
    O_L, J_L = window_matrices(A, B_f, C, D_f, L)
    _, M_L = window_matrices(A, B_u, C, np.zeros((p, B_u.shape[1])), L)
    target = np.hstack([B_f, np.zeros((n, L * q))])
    S = target @ np.linalg.pinv(J_L)
    if not np.allclose(S @ J_L, target, atol=1e-9 * max(1.0, np.abs(target).max(initial=0.0))):
        raise UIOError(f'no gain F with F J_L = [B_f 0] exists for L = {L}; try a longer window')
    N = null_space(J_L.T).T
    A1, C1 = A - S @ O_L, N @ O_L
    if G is not None and poles is not None:
        raise UIOError('give either G or poles, not both')
    if poles is not None:
        if N.shape[0] == 0:
            raise UIOError('no free gain: every output direction is hypothesised faulty, so '
                           'F = S and E = A - S O_L (the collapsed design)')
        try:
            G = place(A1.T, C1.T, poles).T          # eig(A1 - G C1) = poles, on the dual pair
        except GainDesignError as err:
            raise UIOError(f'observer poles of E: {err}') from None
    G = np.zeros((n, N.shape[0])) if G is None else np.asarray(G, dtype=float).reshape(n, N.shape[0])
    F = S + G @ N
    E = A1 - G @ C1
    return UIODesign(A=A, B_u=B_u, C=C, B_f=B_f, D_f=D_f, L=L, O_L=O_L, J_L=J_L, M_L=M_L, S=S, N=N,
                     G=G, F=F, E=E, reconstruction=np.linalg.pinv(stacked))


# --------------------------------------------------------------------------------------------
# Runtime
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class UIOParameters:
    """Tuning of :class:`UnknownInputObserver`.

    Attributes
    ----------
    effectiveness_sigma : float
        Prior std of the robust observer's per-axis effectiveness error ``eta``;
        default :func:`effectiveness_sigma_for` ``(0.6)`` = 0.75.
    unmodelled_acceleration_sigma_rad_s2 : float
        White angular-acceleration noise of the robust observer, for torques the linear model
        lacks (the gyroscopic coupling ``(I_y - I_z)/I_x q r`` of the nonlinear plant is ~1e-6
        rad/s^2 at the rates a gyro bias induces; 1e-5 keeps an order of magnitude of margin and
        changes neither the fault-free residual statistics nor the sweep).  The nominal observer
        has none: it reconstructs with the design model as it is.
    outlier_gate_sigma : float
        A channel whose innovation exceeds this many innovation standard deviations is left out
        of that sample's update.
    detector : DetectorParameters
        The internal fault hypothesis (use the detector node's parameters).
    """

    effectiveness_sigma: float = field(default_factory=effectiveness_sigma_for)
    unmodelled_acceleration_sigma_rad_s2: float = UNMODELLED_ACCELERATION_SIGMA_RAD_S2
    outlier_gate_sigma: float = OUTLIER_GATE_SIGMA
    detector: DetectorParameters = field(default_factory=DetectorParameters)

    def __post_init__(self):
        if not (math.isfinite(self.effectiveness_sigma) and self.effectiveness_sigma >= 0):
            raise UIOError(f'effectiveness_sigma must be finite and >= 0, got {self.effectiveness_sigma}')
        if not (math.isfinite(self.outlier_gate_sigma) and self.outlier_gate_sigma > 0):
            raise UIOError(f'outlier_gate_sigma must be finite and > 0, got {self.outlier_gate_sigma}')
        accel = self.unmodelled_acceleration_sigma_rad_s2
        if not (math.isfinite(accel) and accel >= 0):
            raise UIOError(f'unmodelled_acceleration_sigma_rad_s2 must be finite and >= 0, got {accel}')


class KnownInputKalman:
    """The ``L = 0, S = 0`` UIO with known input and a Kalman free gain, decoupled per sample.

    Model (per axis ``j`` the input column is scaled by ``1 + eta_j``)::

        x(k+1) = A x(k) + B u(k) + B diag(u(k)) eta + G w(k),   eta(k+1) = eta(k),
        y = C x + n,

    with ``n ~ N(0, diag(noise_sigma^2))``, ``w`` a white angular acceleration of std
    ``acceleration_sigma_rad_s2`` (``G`` its ZOH map ``[Ts I; Ts^2/2 I]``; default zero: the
    model is exact up to ``eta``).  With ``effectiveness_sigma = 0`` the state is ``x`` alone (the
    design inertia is trusted).  Each sample the update uses the channels that are not excluded
    by the caller (the fault hypothesis) and whose innovation is within ``outlier_gate_sigma``
    standard deviations; ``F_k = G_k N_k`` in the notation of :class:`UIODesign`.

    The first measurement initialises the estimate by weighted least squares
    (``x_hat = (C^T R^-1 C)^-1 C^T R^-1 y``, covariance ``(C^T R^-1 C)^-1``) unless an initial
    state is given.

    Parameters
    ----------
    model : AttitudeModel
        Design model (``A_d``, ``B_d``).
    C : array_like (p, 6)
    noise_sigma : array_like (p,)
        Measurement noise std per channel, SI.
    effectiveness_sigma : float
    outlier_gate_sigma : float
    x0, x0_sigma : array_like (6,), optional
        Known initial state and its std per state; both or neither.
    acceleration_sigma_rad_s2 : float
        Std of ``w``, rad/s^2.
    """

    def __init__(self, model: AttitudeModel, C: ArrayLike, noise_sigma: ArrayLike,
                 effectiveness_sigma: float = 0.0, outlier_gate_sigma: float = OUTLIER_GATE_SIGMA,
                 x0: ArrayLike | None = None, x0_sigma: ArrayLike | None = None,
                 acceleration_sigma_rad_s2: float = 0.0):
        self.A = np.asarray(model.A_d)
        self.B = np.asarray(model.B_d)
        self.C = np.atleast_2d(np.asarray(C, dtype=float))
        n, m = self.B.shape
        if self.C.shape[1] != n:
            raise UIOError(f'C must have {n} columns, got shape {self.C.shape}')
        sigma = np.asarray(noise_sigma, dtype=float)
        if sigma.shape != (self.C.shape[0],) or not np.all(np.isfinite(sigma)) or np.any(sigma <= 0):
            raise UIOError(f'noise_sigma must hold {self.C.shape[0]} finite values > 0, '
                           f'got {np.asarray(noise_sigma).tolist()}')
        self.R = sigma**2
        self.gate = float(outlier_gate_sigma)
        self.n, self.m_eta = n, (m if effectiveness_sigma > 0 else 0)
        self.effectiveness_sigma = float(effectiveness_sigma)
        self.z = np.zeros(n + self.m_eta)
        self.P = np.zeros((n + self.m_eta,) * 2)
        self._eye = np.eye(n + self.m_eta)
        self._H = np.hstack([self.C, np.zeros((self.C.shape[0], self.m_eta))])
        Ts = model.sample_time_s
        G = np.vstack([np.eye(m) * Ts, np.eye(m) * 0.5 * Ts**2, np.zeros((self.m_eta, m))])
        self._Q = float(acceleration_sigma_rad_s2)**2 * (G @ G.T)
        self.initialised = False
        self._fresh = False
        if (x0 is None) != (x0_sigma is None):
            raise UIOError('give both x0 and x0_sigma, or neither')
        if x0 is not None:
            x0 = np.asarray(x0, dtype=float)
            s0 = np.broadcast_to(np.asarray(x0_sigma, dtype=float), (n,))
            if x0.shape != (n,) or not np.all(np.isfinite(x0)) or not np.all(np.isfinite(s0)):
                raise UIOError(f'x0 must hold {n} finite values')
            self._initialise(x0, np.diag(s0**2))

    def _initialise(self, x0: NDArray, P0: NDArray) -> None:
        self.z[:self.n] = x0
        self.P[:self.n, :self.n] = P0
        if self.m_eta:
            self.P[self.n:, self.n:] = np.eye(self.m_eta) * self.effectiveness_sigma**2
        self.initialised = True

    @property
    def x_hat(self) -> NDArray[np.float64]:
        """Current (predicted) state estimate ``x_hat(k)`` (a copy)."""
        return self.z[:self.n].copy()

    @property
    def eta_hat(self) -> NDArray[np.float64]:
        """Effectiveness-error estimate per axis (zeros for the nominal observer)."""
        return self.z[self.n:].copy() if self.m_eta else np.zeros(self.B.shape[1])

    def innovation(self, y: NDArray) -> tuple[NDArray, NDArray]:
        """``r = y - C x_hat(k)`` and its standard deviation ``sqrt(diag(C P C^T + R))``.

        On the first call without an initial state, initialises from ``y`` (``r = y - C x_hat``
        of the least-squares fit).  The result is kept for the :meth:`update` that follows.
        """
        if not self.initialised:
            finite = np.isfinite(y)
            Cf, W = self.C[finite], 1.0 / self.R[finite]
            info = Cf.T @ (W[:, None] * Cf)
            if _rank(info) < self.n:
                raise UIOError('the first measurement does not determine the state (C restricted '
                               'to the received channels lacks full column rank); give x0')
            P0 = np.linalg.inv(info)
            self._initialise(P0 @ Cf.T @ (W * y[finite]), P0)
            self._fresh = True  # this sample is already in the estimate: no update with it
        CP = self.C @ self.P[:self.n, :self.n]
        r = y - self.C @ self.z[:self.n]
        s = np.sqrt(np.einsum('ij,ij->i', CP, self.C) + self.R)
        self._innovation = (r, s)
        return r, s

    def update(self, exclude: NDArray | None = None) -> NDArray[np.bool_]:
        """Measurement update with the innovation of the last :meth:`innovation` call.

        Uses the channels that are finite, within the outlier gate and not in ``exclude``;
        returns that mask.
        """
        r, s = self._innovation
        use = np.abs(r) <= self.gate * s  # False where r is NaN (missing)
        if exclude is not None:
            use &= ~exclude
        if self._fresh:
            self._fresh = False
            return np.zeros_like(use)
        if use.any():
            H = self._H[use]
            R = self.R[use]
            PHt = self.P @ H.T
            S = H @ PHt
            S.flat[::R.size + 1] += R
            K = np.linalg.solve(S, PHt.T).T
            self.z = self.z + K @ r[use]
            IKH = self._eye - K @ H
            self.P = IKH @ self.P @ IKH.T + (K * R) @ K.T  # Joseph form
        return use

    def predict(self, u: NDArray) -> None:
        """``x_hat(k+1) = A x_hat + B u + B diag(u) eta_hat``; ``P <- Phi P Phi^T + G Q G^T``."""
        n = self.n
        if self.m_eta:
            Bu = self.B * u[None, :]
            Phi = self._eye.copy()
            Phi[:n, :n] = self.A
            Phi[:n, n:] = Bu
            self.z = Phi @ self.z
            self.z[:n] += self.B @ u
        else:
            Phi = self.A
            self.z = self.A @ self.z + self.B @ u
        P = Phi @ self.P @ Phi.T + self._Q
        self.P = 0.5 * (P + P.T)


class UIOStep(NamedTuple):
    """What :meth:`UnknownInputObserver.step` returns for one sample (all SI)."""

    x_hat: NDArray[np.float64]
    """Robust state estimate ``x_hat(k)`` predicted from the samples before ``k``."""
    a_hat: NDArray[np.float64]
    """Fault reconstruction per channel: ``y_i(k) - C_i x_hat_nominal(k)`` on a channel under the
    fault hypothesis, the residual elsewhere (no fault hypothesised there)."""
    residual: NDArray[np.float64]
    """Robust innovation ``y(k) - C x_hat(k)`` per channel: the detector's input."""
    hypothesis: NDArray[np.bool_]
    """Channels the observers were decoupled from on this sample (active alarms)."""
    x_hat_nominal: NDArray[np.float64]
    """Nominal-inertia state estimate."""
    eta_hat: NDArray[np.float64]
    """Robust effectiveness-error estimate per axis (``I_true/I_nom ~ 1/(1+eta)``)."""


class UnknownInputObserver:
    """Sensor-fault UIO running on the measurement and the known torque command.

    See the module docstring for the design.  ``step(y, u)`` must be called once per sample with
    the measurement ``y(k)`` and the torque ``u(k)`` held over ``[t_k, t_k+1)`` (the command
    computed from that sample; behind a delaying link, the command the plant applies).

    Parameters
    ----------
    model : AttitudeModel
        Design (nominal) model.
    suite : SensorSuite
    noise_sigma : array_like, optional
        Noise std per channel, SI; default :func:`channel_noise_sigma`.
    params : UIOParameters
    x0, x0_sigma : array_like, optional
        Known initial state (default: initialise from the first measurement).
    """

    def __init__(self, model: AttitudeModel = AttitudeModel(), suite: SensorSuite | None = None,
                 noise_sigma: ArrayLike | None = None, params: UIOParameters = UIOParameters(),
                 x0: ArrayLike | None = None, x0_sigma: ArrayLike | None = None):
        self.model = model
        self.suite = sensor_suite('six') if suite is None else suite
        sigma = channel_noise_sigma(self.suite) if noise_sigma is None else \
            np.asarray(noise_sigma, dtype=float)
        self.noise_sigma = sigma
        self.params = params
        C = self.suite.C
        self.robust = KnownInputKalman(model, C, sigma, params.effectiveness_sigma,
                                       params.outlier_gate_sigma, x0, x0_sigma,
                                       params.unmodelled_acceleration_sigma_rad_s2)
        self.nominal = KnownInputKalman(model, C, sigma, 0.0, params.outlier_gate_sigma, x0, x0_sigma)
        self.detector = Detector.from_noise(sigma, params.detector, self.suite.channel_names)
        self.k = 0
        self.events: list[DetectorEvent] = []

    @property
    def thresholds(self) -> NDArray[np.float64]:
        """The detector thresholds ``mu`` per channel, SI."""
        return self.detector.thresholds

    def step(self, y: ArrayLike, u: ArrayLike, t_s: float | None = None) -> UIOStep:
        """Process sample ``k``: residual, hypothesis, reconstruction, then predict ``k+1``.

        Parameters
        ----------
        y : array_like (p,)
            Measurement, SI; NaN entries are treated as missing.
        u : array_like (3,)
            Known torque command over ``[t_k, t_k+1)``, N m.
        t_s : float, optional
            Sample time (default ``k * Ts``), used for the detector's clear hold.
        """
        y = np.asarray(y, dtype=float)
        u = np.asarray(u, dtype=float)
        if y.shape != (self.suite.size,):
            raise UIOError(f'y must have shape ({self.suite.size},), got {y.shape}')
        if u.shape != (self.model.B_d.shape[1],) or not np.all(np.isfinite(u)):
            raise UIOError(f'u must hold {self.model.B_d.shape[1]} finite torques, got {u.tolist()}')
        if np.any(np.isinf(y)):
            raise UIOError('y has an infinite entry')
        t = self.k * self.model.sample_time_s if t_s is None else float(t_s)
        residual, _ = self.robust.innovation(y)
        nominal_residual, _ = self.nominal.innovation(y)
        x_hat, x_nom, eta = self.robust.x_hat, self.nominal.x_hat, self.robust.eta_hat
        self.events.extend(self.detector.update(t, residual))
        hypothesis = self.detector.active
        a_hat = np.where(hypothesis, nominal_residual, residual)
        for observer in (self.robust, self.nominal):
            observer.update(hypothesis)
            observer.predict(u)
        self.k += 1
        return UIOStep(x_hat, a_hat, residual, hypothesis, x_nom, eta)


@dataclass(frozen=True)
class UIORun:
    """A whole run through :class:`UnknownInputObserver`: the :class:`UIOStep` fields stacked
    (one row per sample, SI), the thresholds ``mu`` and the detector events."""

    time_s: NDArray
    x_hat: NDArray
    a_hat: NDArray
    residual: NDArray
    hypothesis: NDArray
    x_hat_nominal: NDArray
    eta_hat: NDArray
    thresholds: NDArray
    events: tuple[DetectorEvent, ...]


def run_uio(time_s: ArrayLike, y: ArrayLike, u: ArrayLike, *, model: AttitudeModel = AttitudeModel(),
            suite: SensorSuite | None = None, noise_sigma: ArrayLike | None = None,
            params: UIOParameters = UIOParameters(), x0: ArrayLike | None = None,
            x0_sigma: ArrayLike | None = None) -> UIORun:
    """Evaluate a recorded run offline: arrays in, arrays out.

    Parameters
    ----------
    time_s : array_like (n,)
        Sample times, s.
    y : array_like (n, p)
        Measurements as received, SI.
    u : array_like (n, 3)
        Torque command held after each sample, N m.

    Returns
    -------
    UIORun
        ``events`` are those of the observer's internal detector, i.e. what a detector node with
        the same parameters raises on the published residual.
    """
    t = np.asarray(time_s, dtype=float)
    Y = np.atleast_2d(np.asarray(y, dtype=float))
    U = np.atleast_2d(np.asarray(u, dtype=float))
    if t.ndim != 1 or Y.shape[0] != t.size or U.shape[0] != t.size:
        raise UIOError(f'time ({t.shape}), y ({Y.shape}) and u ({U.shape}) need the same number of rows')
    uio = UnknownInputObserver(model, suite, noise_sigma, params, x0, x0_sigma)
    steps = [uio.step(Y[k], U[k], t[k]) for k in range(t.size)]
    columns = {name: np.array([getattr(step, name) for step in steps]) for name in UIOStep._fields}
    return UIORun(time_s=t, thresholds=uio.thresholds.copy(), events=tuple(uio.events), **columns)
