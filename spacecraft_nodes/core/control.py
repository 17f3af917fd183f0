"""Gain design: the PD attitude law, pole placement, the DARE and the observer gains.

Every gain of the project is designed here, from plain arrays, so a reader finds the controller
and all three estimators' gains in one module (python-control's ``statefbk``/``mateqn``):

* :func:`pd_gains` -- inertia-scaled decentralised PD law ``u = -K (x - x_ref)``.  Matching each
  axis' ``s^2 + (K_d/I) s + K_p/I`` to ``s^2 + 2 zeta w_n s + w_n^2`` gives ``K_p = w_n^2 I`` and
  ``K_d = 2 zeta w_n I`` (report, "Output-feedback PD controller"), so all three axes share one
  closed-loop response whatever their inertia; ``A_cl = A_d - B_d K`` (:func:`closed_loop_matrix`).
* :func:`place` -- state feedback ``K`` with ``eig(A - B K) = poles`` (the fault-diagnosis UIO
  places its free gain with it on the dual pair).
* :func:`dare` and :func:`dare_doubling` -- the stabilising solution of the discrete algebraic
  Riccati equation.
* :func:`current_estimator_gain` -- steady-state Kalman gain of the current estimator with a
  prescribed decay radius ``rho`` (the secure estimator's observer bank).
* :func:`diagonal_observer_gain` -- ``L = (A - Lambda) C^+``, the observer whose error matrix is
  exactly ``A - L C = Lambda`` (the encoding layer's continuous-time observer).

Each function checks its arguments and raises :class:`~spacecraft_nodes.errors.GainDesignError`
with a sentence naming the argument.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from spacecraft_nodes.core.model import _inertia_vector
from spacecraft_nodes.errors import GainDesignError

__all__ = ['NATURAL_FREQUENCY_RAD_S', 'DAMPING_RATIO', 'DEFAULT_OBSERVER_POLES', 'GainDesignError',
           'pd_gains', 'closed_loop_matrix', 'pd_torque', 'place', 'dare', 'dare_doubling',
           'current_estimator_gain', 'diagonal_observer_gain', 'RICCATI_SOLVERS']


def solve_discrete_are(a, b, q, r):
    """:func:`scipy.linalg.solve_discrete_are`, imported on first use: importing scipy.linalg (and
    scipy.signal, for :func:`place_poles`) at module level cost every graph node process seconds of
    start-up, and most never call either."""
    from scipy.linalg import solve_discrete_are as solve

    return solve(a, b, q, r)


NATURAL_FREQUENCY_RAD_S = 0.1
DAMPING_RATIO = 0.8
DEFAULT_OBSERVER_POLES = (-5.0, -5.0, -5.0, -4.0, -4.0, -4.0)
"""Eigenvalues of ``A - L C`` of the continuous-time observer, rad/s (rates, then angles): 40-50
times the PD bandwidth and far below the 1 kHz link rate."""
RICCATI_SOLVERS = ('doubling', 'scipy')

DOUBLING_MAX_ITERATIONS = 64
"""Iteration cap of :func:`dare_doubling` (it typically converges in 5-8 iterations)."""
DOUBLING_RTOL = 1e-13
"""Relative change of the Riccati iterate at which :func:`dare_doubling` stops."""


def _matrix(name: str, M: ArrayLike, rows: int | None = None, cols: int | None = None
            ) -> NDArray[np.float64]:
    try:
        M = np.atleast_2d(np.asarray(M, dtype=float))
    except (TypeError, ValueError):
        raise GainDesignError(f'{name} must be a real matrix') from None
    if M.ndim != 2 or (rows is not None and M.shape[0] != rows) \
            or (cols is not None and M.shape[1] != cols):
        want = f'({"n" if rows is None else rows}, {"m" if cols is None else cols})'
        raise GainDesignError(f'{name} must have shape {want}, got {M.shape}')
    if not np.all(np.isfinite(M)):
        raise GainDesignError(f'{name} has non-finite entries')
    return M


def _square(name: str, A: ArrayLike) -> NDArray[np.float64]:
    A = _matrix(name, A)
    if A.shape[0] != A.shape[1]:
        raise GainDesignError(f'{name} must be square, got shape {A.shape}')
    return A


# -- PD attitude law -------------------------------------------------------------------------

def pd_gains(inertia_kg_m2: ArrayLike, natural_frequency_rad_s: float = NATURAL_FREQUENCY_RAD_S,
             damping_ratio: float = DAMPING_RATIO) -> NDArray[np.float64]:
    """Return the 3x6 gain ``K = [diag(K_d), diag(K_p)]`` acting on ``x = [rates, angles]``.

    Parameters
    ----------
    inertia_kg_m2 : array_like (3,)
        Principal moments of inertia of the design model.
    natural_frequency_rad_s, damping_ratio : float
        ``w_n`` and ``zeta`` of every axis, both > 0.

    Returns
    -------
    K : ndarray (3, 6)
        ``K_p = w_n^2 I``, ``K_d = 2 zeta w_n I``.

    Raises
    ------
    ModelError
        For a non-positive inertia; :class:`GainDesignError` (a ``ModelError``) for a
        non-positive ``w_n`` or ``zeta``.

    Example
    -------
    >>> pd_gains((10.0, 10.0, 10.0))[0, [0, 3]]
    array([1.6, 0.1])
    """
    inertia = _inertia_vector(inertia_kg_m2)
    if not natural_frequency_rad_s > 0 or not damping_ratio > 0:
        raise GainDesignError('natural frequency and damping ratio must be > 0, got '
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


# -- pole placement --------------------------------------------------------------------------

def place(A: ArrayLike, B: ArrayLike, poles: ArrayLike) -> NDArray[np.float64]:
    """State-feedback gain ``K`` with ``eig(A - B K) = poles``.

    For an observer gain place on the dual pair: ``L = place(A.T, C.T, poles).T`` gives
    ``eig(A - L C) = poles``.

    Parameters
    ----------
    A : array_like (n, n)
    B : array_like (n, m)
    poles : array_like (n,)
        Desired eigenvalues; complex ones in conjugate pairs; a pole may repeat at most
        ``rank B`` times.

    Returns
    -------
    K : ndarray (m, n)

    Raises
    ------
    GainDesignError
        For inconsistent shapes, non-finite entries, or poles that cannot be placed
        (``(A, B)`` not controllable, a pole repeated more than ``rank B`` times).

    Notes
    -----
    :func:`scipy.signal.place_poles` (Kautz-Nichols-Van Dooren robust assignment, method
    ``YT``); exact up to round-off for a controllable pair.

    Example
    -------
    >>> import numpy as np
    >>> K = place([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], [-1.0, -2.0])
    >>> np.allclose(K, [[2.0, 3.0]])
    True
    """
    A = _square('A', A)
    n = A.shape[0]
    B = _matrix('B', B, rows=n)
    poles = np.atleast_1d(np.asarray(poles))
    if poles.shape != (n,) or not np.all(np.isfinite(poles)):
        raise GainDesignError(f'poles must be {n} finite numbers, got {poles.tolist()}')
    from scipy.signal import place_poles   # on first use (see solve_discrete_are)

    try:
        return place_poles(A, B, poles).gain_matrix
    except ValueError as err:
        raise GainDesignError(f'cannot place the poles {poles.tolist()}: {err}') from None


# -- discrete algebraic Riccati equation -----------------------------------------------------

def dare_doubling(a: NDArray, b: NDArray, q: NDArray, r: NDArray,
                  max_iterations: int = DOUBLING_MAX_ITERATIONS,
                  rtol: float = DOUBLING_RTOL) -> NDArray[np.float64] | None:
    """Stabilising solution of ``X = a^T X a - a^T X b (r + b^T X b)^-1 b^T X a + q``.

    Structure-preserving doubling (Chu, Fan, Lin 2005) on ``X = a^T X (I + G X)^-1 a + q`` with
    ``G = b r^-1 b^T``::

        W_k = I + G_k H_k
        A_k+1 = A_k W_k^-1 A_k
        G_k+1 = G_k + A_k W_k^-1 G_k A_k^T
        H_k+1 = H_k + A_k^T H_k W_k^-1 A_k

    starting from ``(a, G, q)``; ``H_k -> X`` quadratically.  Returns ``None`` when it does not
    converge within ``max_iterations`` (relative 1-norm change below ``rtol``) or breaks down;
    :func:`dare` then falls back to scipy.
    """
    n = a.shape[0]
    I = np.eye(n)
    Ak, Hk = a.copy(), q.copy()
    Gk = b @ np.linalg.solve(r, b.T)
    with np.errstate(over='ignore', invalid='ignore'):    # divergence is reported as None
        for _ in range(max_iterations):
            W = I + Gk @ Hk
            try:
                WA = np.linalg.solve(W, Ak)
                WG = np.linalg.solve(W, Gk)
            except np.linalg.LinAlgError:
                return None
            H_next = Hk + Ak.T @ Hk @ WA
            Gk = Gk + Ak @ WG @ Ak.T
            Ak = Ak @ WA
            if not (np.all(np.isfinite(H_next)) and np.all(np.isfinite(Ak))):
                return None
            if np.linalg.norm(H_next - Hk, 1) <= rtol * max(1.0, np.linalg.norm(H_next, 1)):
                return 0.5 * (H_next + H_next.T)
            Hk = H_next
    return None


def dare(a: ArrayLike, b: ArrayLike, q: ArrayLike, r: ArrayLike,
         solver: str = 'doubling') -> NDArray[np.float64]:
    """Stabilising solution ``X`` of the DARE ``X = a^T X a - a^T X b (r + b^T X b)^-1 b^T X a + q``.

    Parameters
    ----------
    a : array_like (n, n)
    b : array_like (n, m)
    q : array_like (n, n)
    r : array_like (m, m)
    solver : {'doubling', 'scipy'}
        ``'doubling'``: :func:`dare_doubling` in numpy (a few small solves; falls back to scipy
        if it does not converge); ``'scipy'``: :func:`scipy.linalg.solve_discrete_are`
        (generalised Schur method).  Both agree to round-off; doubling builds a large observer
        bank much faster (LAPACK calls on tiny matrices are slow when BLAS threads compete).

    Raises
    ------
    GainDesignError
        For an unknown solver, or when no stabilising solution exists (``(a^T, b^T)`` not
        detectable in the filter reading).
    """
    if solver not in RICCATI_SOLVERS:
        raise GainDesignError(f"riccati solver must be 'doubling' or 'scipy', got {solver!r}")
    X = dare_doubling(a, b, q, r) if solver == 'doubling' else None
    if X is None:
        try:
            X = solve_discrete_are(a, b, q, r)
        except (np.linalg.LinAlgError, ValueError) as exc:
            raise GainDesignError(f'the Riccati equation has no stabilising solution: {exc}') from None
    return X


# -- observer gains --------------------------------------------------------------------------

def current_estimator_gain(A: ArrayLike, C: ArrayLike, decay_radius: float = 0.9,
                           process_weight: float = 1.0, measurement_weight: float = 1.0,
                           riccati_solver: str = 'doubling') -> NDArray[np.float64]:
    """Current-estimator gain ``L`` with every pole of ``(I - L C) A`` inside ``|z| < rho``.

    For the filter-form observer ``x_hat(k) = x_bar(k) + L (y(k) - C x_bar(k))``,
    ``x_bar(k) = A x_hat(k-1) + B u(k-1)``, whose error obeys ``e(k) = (I - L C) A e(k-1)``.

    Parameters
    ----------
    A : array_like (n, n)
    C : array_like (p, n)
        ``(A, C)`` must be observable (detectable is not enough once ``rho < 1``).
    decay_radius : float
        ``rho`` in (0, 1]: every error mode decays at least as ``rho^k``.
    process_weight, measurement_weight : float
        ``q``, ``r`` > 0 of ``Q = q I`` and ``R = r I``; larger ``r / q`` gives slower, less
        noise-sensitive observers.
    riccati_solver : {'doubling', 'scipy'}
        See :func:`dare`.

    Returns
    -------
    L : ndarray (n, p)

    Raises
    ------
    GainDesignError
        For bad weights, radius or shapes, when the Riccati equation has no stabilising solution
        (``(A, C)`` not observable), or when the resulting error matrix is not inside ``rho``.

    Notes
    -----
    Steady-state Kalman gain of the scaled pair ``(A / rho, C)``:
    ``P = dare((A/rho)^T, C^T, q I, r I)``, ``L = P C^T (C P C^T + r I)^-1``.  The DARE makes
    ``(A/rho)(I - L C)`` Schur, so the error poles lie strictly inside ``|z| < rho``; the radius
    is checked after the design.  No pole list per subset size is needed and any observable
    ``(A, C)`` works.
    """
    if not (np.isfinite(decay_radius) and 0.0 < decay_radius <= 1.0):
        raise GainDesignError('decay_radius must lie in (0, 1] (a Schur error bound), '
                              f'got {decay_radius}')
    for name, value in (('process_weight', process_weight),
                        ('measurement_weight', measurement_weight)):
        if not (np.isfinite(value) and value > 0):
            raise GainDesignError(f'{name} must be finite and > 0, got {value}')
    A = _square('A', A)
    n = A.shape[0]
    C = _matrix('C', C, cols=n)
    p = C.shape[0]
    rho = decay_radius
    Q = process_weight * np.eye(n)
    R = measurement_weight * np.eye(p)
    try:
        P = dare((A / rho).T, C.T, Q, R, riccati_solver)
    except GainDesignError as exc:
        raise GainDesignError(f'no stabilising observer gain exists for this {p}-row sensor '
                              f'subset (is (A, C) observable?): {exc}') from None
    L = np.linalg.solve(C @ P @ C.T + R, C @ P).T
    radius = float(np.max(np.abs(np.linalg.eigvals((np.eye(n) - L @ C) @ A))))
    if not radius < rho * (1.0 + 1e-9):
        raise GainDesignError(f'the observer for this sensor subset has an error pole at '
                              f'|z| = {radius:.4f}, outside the requested radius {rho}')
    return L


def diagonal_observer_gain(A: ArrayLike, C: ArrayLike,
                           poles: ArrayLike = DEFAULT_OBSERVER_POLES) -> NDArray[np.float64]:
    """Observer gain ``L = (A - Lambda) C^+`` giving ``A - L C = Lambda = diag(poles)`` exactly.

    Parameters
    ----------
    A : array_like (n, n)
        Continuous-time system matrix.
    C : array_like (p, n)
        Must have full column rank (``C^+ C = I``), as both attitude sensor suites do.
    poles : array_like (n,)
        Real negative error eigenvalues, rad/s, in state order.

    Returns
    -------
    L : ndarray (n, p)

    Raises
    ------
    GainDesignError
        If ``C`` lacks full column rank or a pole is not real and negative.

    Notes
    -----
    ``A - L C = A - (A - Lambda) C^+ C = Lambda``: the error dynamics are decoupled per state,
    which :func:`place` would not guarantee.
    """
    A = _square('A', A)
    C = _matrix('C', C, cols=A.shape[0])
    poles = np.asarray(poles, dtype=float)
    if poles.shape != (A.shape[0],) or not np.all(np.isfinite(poles)) or np.any(poles >= 0):
        raise GainDesignError(f'observer poles must be {A.shape[0]} finite negative reals (rad/s), '
                              f'got {poles.tolist()}')
    if np.linalg.matrix_rank(C) < A.shape[0]:
        raise GainDesignError('diagonal_observer_gain needs C with full column rank')
    return (A - np.diag(poles)) @ np.linalg.pinv(C)
