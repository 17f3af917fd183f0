"""Secure state estimation under ``M`` attacked sensors: observer bank and decoder.

Chong, Wakaiki and Hespanha (ACC 2015), discrete time at ``Ts = 0.1 s`` (report, "Task 3 -
Secure state estimation under sensor attacks").  The plant and attack model are::

    x(k+1) = A x(k) + B u(k),        y_i(k) = C_i x(k) + a_i(k),   at most M of the a_i != 0.

Observer bank
-------------
One Luenberger observer runs for every *candidate* level-1 subset ``S`` (``|S| = N - M``,
``(A, C_S)`` observable, and ``S`` contains at least one observable level-2 subset) and for every
observable level-2 subset ``P`` (``|P| = N - 2M``) inside a candidate.  Unobservable subsets are
not in the pool (:mod:`.observability`); nothing else is special-cased, so the six-sensor blind
spot for angle-sensor attacks emerges from the rank test alone.

Each observer ``J`` is a *current estimator* (filter form, so ``x_hat(k)`` already uses
``y(k)`` and the controller can act on it in the same sample)::

    x_bar_J(k) = A x_hat_J(k-1) + B u(k-1)                     (prediction; x_bar_J(0) = x_hat(0))
    x_hat_J(k) = x_bar_J(k) + L_J (y_J(k) - C_J x_bar_J(k))    (correction)

with error dynamics ``e_J(k) = (I - L_J C_J) A e_J(k-1)`` for attack-free ``y_J``.  All observers
start from the same ``x_hat(0)``.

Gain and poles
--------------
``L_J`` is the steady-state Kalman filter gain of ``(A / rho, C_J)``:
``P = dare((A/rho)^T, C_J^T, q I, r I)``, ``L_J = P C_J^T (C_J P C_J^T + r I)^-1`` (the DARE solved
by doubling, :func:`dare_doubling`, or by :func:`scipy.linalg.solve_discrete_are`).  The DARE has
a stabilising solution for every observable pair, and it makes ``(A/rho)(I - L_J C_J)`` Schur, so
all error poles (eigenvalues of ``(I - L_J C_J) A``) lie strictly inside the circle
``|z| < rho`` (:class:`ObserverDesign`, default ``rho = 0.9``: every error mode decays at least as
``0.9^k``, a time constant below ``Ts / -ln 0.9 = 0.95 s``; with ``q = r = 1`` the poles of the
attitude model land between about 0.33 and 0.78).  The method needs no pole list per subset size,
works for any observable ``(A, C_J)`` and any ``N``, and is checked after the design.

Decoder
-------
::

    pi_S(k) = max over observable P in S of ||x_hat_S(k) - x_hat_P(k)||_2,
    sigma(k) = argmin over candidates S of pi_S(k),        x_hat(k) = x_hat_sigma(k)(k).

Scores within ``ambiguity_tolerance`` (``tau_0``, round-off level) of the minimum are a tie,
broken by keeping ``sigma(k-1)`` when it is still a minimiser, else the first minimiser in
:attr:`SecureStateEstimator.subsets` order, so the published trusted subset does not flicker
(``sigma`` changes only when ``sigma(k-1)`` stops being a minimiser).  The norm mixes rad and
rad/s, as in the paper.

Naming suspects: the tie tolerance ``tau(k)``
---------------------------------------------
The sensors outside ``sigma(k)`` are reported as suspects only when no other candidate is as
consistent with the data as ``sigma(k)`` could be if it were clean, i.e. when the margin (second
smallest minus smallest ``pi_S``) exceeds::

    tau(k) = tau_0 + eps_rel s(k) + 2 (kappa(k) e0_bar(k) + gamma eta_bar).        (tau)

For attack-free ``y_J`` the error of observer ``J`` is
``e_J(k) = Phi_J(k) e(0) - sum_j F_J^j L_J eta_J(k - j)`` with ``Phi_J(k) = F_J^k (I - L_J C_J)``
and ``e(0) = x(0) - x_hat(0)``, so every clean pair ``(S, P)`` satisfies
``||x_hat_S - x_hat_P|| <= ||e_S|| + ||e_P|| <= 2 (kappa(k) ||e(0)|| + gamma eta_bar)`` with

* ``kappa(k) = max_J ||Phi_J(k)||_F`` - the observers' convergence (computed once, by iterating
  ``F_J``, until it falls below :data:`KAPPA_CUTOFF`, and taken as 0 after that: the term is
  then below the round-off term; a table cut at :data:`KAPPA_MAX_STEPS` first is extrapolated
  at the slowest pole, ``kappa(K) rho_max^(k - K)``);
* ``gamma eta_bar = max_J sum_j sum_r ||(F_J^j L_J)[:, r]||_2 eta_bar_r`` - the worst
  estimation error the stated per-row noise bound ``|eta_r(k)| <= eta_bar_r`` can cause (an
  l_inf -> l_2 bound by the triangle inequality over rows and lags);
* ``e0_bar(k)`` - ``initial_error_bound`` if stated, else the estimates' own scale, the running
  maximum of ``||x_hat_J(j) - x_hat(0)||`` over all observers ``J`` and ``j <= k`` (a proxy,
  not a guarantee, for ``||x(0) - x_hat(0)||``; evaluated only while ``kappa(k) > 0``);
  multiplied by ``||A||_2`` for every sample bridged by :meth:`SecureStateEstimator.predict`;
* ``eps_rel s(k)`` with ``s(k) = ||x_hat(k)||_2`` - round-off relative to the estimates' scale.

So the clean subset scores ``pi_S <= tau(k) - tau_0 - eps_rel s(k)``, and any other candidate
that is as consistent lies within ``tau(k)`` of it: clean sensors are not named while the
estimates settle (``kappa(k) e0_bar`` large) or because of noise within the stated bound.
Nor are suspects named before the bank has seen ``nu`` corrected samples, ``nu`` the largest
observability index of the level-2 subsets (the fewest samples with ``rank O_P = n``,
:func:`.observability.observability_index`): with fewer, some ``P`` cannot fix the state and the
data fit several attack sets (the finite-window mode needs the same samples).
``SecureEstimate.ambiguous`` is ``margin <= tau(k)`` or ``k + 1 < nu``; ``sigma(k)`` is still
the least disagreeing subset then (any tied subset is as good an estimate within ``tau``).

Residual checks
---------------
The bank compares state estimates only, so a sensor whose row of ``C`` no state reaches (a zero
row) or which reports what no state explains is invisible to ``pi``.  Every sensor ``i`` is
therefore also checked against the secure estimate::

    r_i(k) = y_i(k) - C_i x_hat(k),    flagged iff |r_i(k)| > eta_bar_i + ||C_i||_2 e_bar(k) + tau_0

row by row, with ``e_bar(k) = kappa(k) e0_bar(k) + gamma eta_bar + eps_rel s(k)`` the bound on
``||x(k) - x_hat(k)||`` above (valid when ``sigma(k)`` is clean).  ``M = 0`` (no attack
expected) is a single observer on all sensors with ``pi = 0``; the residual checks are then the
only attack detector.

Finite window
-------------
:class:`WindowSecureEstimator` decides from a window of ``T`` samples (default ``n``) instead of
recursively: for every observer subset ``J`` the least-squares initial state
``x_hat_J(0) = O_J^+ (Y_J - forced response)`` with ``O_J = [C_J; C_J A; ...; C_J A^(T-1)]``,
then the same ``pi_S`` / ``sigma`` / ``tau`` logic on the ``x_hat_J(0)`` (``kappa = 0``: no
transient; ``gamma = max_J sum_c ||O_J^+[:, c]||_2 eta_bar_c``; round-off scaled by
``cond(O_J)``), so results can be compared with the batch formulation of the literature at its
window.

Implementation
--------------
:class:`SecureStateEstimator` evaluates the whole bank as stacked arrays: the affine update
``x_hat_J(k) = F_J x_hat_J(k-1) + G_J u(k-1) + L_J y_J(k)`` with ``F_J = (I - L_J C_J) A``,
``G_J = (I - L_J C_J) B`` is one batched matmul over all observers plus one matrix-vector product
with the stacked ``[L_J | G_J]`` (``L_J`` zero-padded to all N rows), and the scores are one
gather, one row-norm and one ``maximum.reduceat``.  :class:`LoopSecureStateEstimator` is the
plain per-observer loop of the equations above (prediction, correction, per-pair norms), used to
check the stacked version and as the benchmark baseline.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import combinations
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from spacecraft_nodes.core.control import current_estimator_gain, dare_doubling
from spacecraft_nodes.errors import ObserverDesignError, SecureEstimatorError
from spacecraft_nodes.secure_estimation.core.observability import (
    ObservabilityReport, analyze_observability, observability_index, sensor_groups, subset_rows)

__all__ = [
    'SecureEstimatorError', 'ObserverDesignError', 'ObserverDesign', 'dare_doubling',
    'ObserverSpec', 'SecureEstimate', 'SecureStateEstimator', 'LoopSecureStateEstimator',
    'WindowSecureEstimator', 'AMBIGUITY_TOLERANCE', 'RELATIVE_TOLERANCE', 'KAPPA_CUTOFF',
]

AMBIGUITY_TOLERANCE = 1e-9
"""Default ``tau_0`` of equation (tau): scores closer than this count as equal (round-off level
of noise-free runs at the scale of the attitude model).  The tolerance that names suspects adds
the scale, convergence and noise terms of (tau) to it."""
RELATIVE_TOLERANCE = 1e-9
"""Default ``eps_rel`` of equation (tau): round-off relative to the estimates' scale."""
KAPPA_CUTOFF = 1e-13
"""``kappa(k)`` is computed by iteration until it falls below this (and is 0 from then on)."""
KAPPA_MAX_STEPS = 10_000
"""Iteration cap of the ``kappa(k)`` table (reached only with error poles near ``|z| = 1``;
beyond it ``kappa`` is extrapolated at the slowest pole)."""


@dataclass(frozen=True)
class ObserverDesign:
    """Gain design of every observer in the bank (see the module docstring, "Gain and poles").

    Attributes
    ----------
    decay_radius : float
        ``rho`` in (0, 1]: every error pole satisfies ``|z| < rho``.
    process_weight : float
        ``q`` > 0, the weight of ``Q = q I`` (state-update uncertainty).
    measurement_weight : float
        ``r`` > 0, the weight of ``R = r I`` per measurement row.  Larger ``r / q`` gives slower,
        less noise-sensitive observers.
    riccati_solver : {'doubling', 'scipy'}
        ``'doubling'``: the structure-preserving doubling algorithm in numpy (quadratic
        convergence, a few 6x6 solves; falls back to scipy if it does not converge);
        ``'scipy'``: :func:`scipy.linalg.solve_discrete_are` (generalised Schur method).  Both give
        the same gain to round-off; doubling builds a large bank much faster (scipy's LAPACK
        calls on tiny matrices are slow when OpenBLAS threads compete for few CPUs).
    """

    decay_radius: float = 0.9
    process_weight: float = 1.0
    measurement_weight: float = 1.0
    riccati_solver: str = 'doubling'

    def __post_init__(self):
        if self.riccati_solver not in ('doubling', 'scipy'):
            raise ObserverDesignError(f"riccati_solver must be 'doubling' or 'scipy', got "
                                      f'{self.riccati_solver!r}')
        if not (np.isfinite(self.decay_radius) and 0.0 < self.decay_radius <= 1.0):
            raise ObserverDesignError('decay_radius must lie in (0, 1] (a Schur error bound), '
                                      f'got {self.decay_radius}')
        for name in ('process_weight', 'measurement_weight'):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ObserverDesignError(f'{name} must be finite and > 0, got {value}')


@dataclass(frozen=True)
class ObserverSpec:
    """One observer of the bank.

    Attributes
    ----------
    sensors : tuple of int
        1-based sensor numbers of ``J``.
    level : int
        1 for an ``(N - M)``-subset ``S``, 2 for an ``(N - 2M)``-subset ``P``.
    rows : tuple of int
        0-based rows of ``C`` (and of ``y``) it uses.
    gain : ndarray (n, len(rows))
        ``L_J``.
    spectral_radius : float
        Largest error-pole modulus of ``(I - L_J C_J) A``.
    """

    sensors: tuple[int, ...]
    level: int
    rows: tuple[int, ...]
    gain: NDArray[np.float64]
    spectral_radius: float


@dataclass(frozen=True)
class SecureEstimate:
    """Output of one decoder step at sample ``k``.

    Attributes
    ----------
    k : int
        Sample index (0 for the first measurement).
    x_hat : ndarray (n,)
        ``x_hat(k) = x_hat_sigma(k)(k)``.
    sigma_index : int
        Position of ``sigma(k)`` in :attr:`SecureStateEstimator.subsets`.
    sigma_subset : tuple of int
        ``sigma(k)``, the trusted sensors, 1-based.
    suspected_sensors : tuple of int
        Sensors outside ``sigma(k)`` (1-based); empty while the minimum is ambiguous
        (``margin <= tau(k)``).
    pi : ndarray (n_subsets,)
        ``pi_S(k)`` for every candidate ``S`` in :attr:`SecureStateEstimator.subsets` order.
    margin : float
        Second smallest minus smallest ``pi_S`` (``inf`` with a single candidate).
    ambiguous : bool
        ``margin <= tau(k)``: another subset is as consistent as ``sigma(k)`` could be if clean.
    tolerance : float
        ``tau(k)`` of equation (tau) in the module docstring.
    error_bound : float
        ``e_bar(k)``, the bound on ``||x(k) - x_hat(k)||`` used by the residual checks.
    y : ndarray (rows,) or (T, rows), or None
        The measurement decoded (a finite-window decision: the window).
    x_hat_window_start : ndarray (n,) or None
        A finite-window decision's ``x_hat_sigma(0)``, the estimate at the window's first
        sample (``x_hat`` is the one at its last).

    The residual checks (``residuals``, ``residual_flagged``) are evaluated on first access, so
    a caller that does not read them pays nothing for them.
    """

    k: int
    x_hat: NDArray[np.float64]
    sigma_index: int
    sigma_subset: tuple[int, ...]
    suspected_sensors: tuple[int, ...]
    pi: NDArray[np.float64]
    margin: float
    ambiguous: bool
    tolerance: float = 0.0
    error_bound: float = 0.0
    y: NDArray[np.float64] | None = None
    x_hat_window_start: NDArray[np.float64] | None = None
    residual_check: 'ResidualCheck | _WindowResidualCheck | None' = field(
        default=None, repr=False, compare=False)

    @property
    def residuals(self) -> NDArray[np.float64]:
        """``r(k) = y(k) - C x_hat(k)``, one per row of ``C`` (a window: shape ``(T, rows)``)."""
        if self.residual_check is None or self.y is None:
            raise SecureEstimatorError('this estimate carries no measurement to check')
        return self.residual_check.residuals(self)

    @property
    def residual_flagged(self) -> tuple[int, ...]:
        """Sensors (1-based) with a row ``|r_i(k)| > eta_bar_i + ||C_i|| e_bar(k) + tau_0``
        (a window: at any of its samples): what they report is explained by no state within
        the bounds."""
        if self.residual_check is None or self.y is None:
            return ()
        return self.residual_check.flagged(self)

    def to_dict(self) -> dict:
        """JSON-ready dictionary (lists of floats and ints)."""
        return {'k': self.k, 'x_hat': self.x_hat.tolist(), 'sigma_index': self.sigma_index,
                'sigma_subset': list(self.sigma_subset),
                'suspected_sensors': list(self.suspected_sensors), 'pi': self.pi.tolist(),
                'margin': self.margin, 'ambiguous': self.ambiguous,
                'tolerance': self.tolerance, 'residual_flagged': list(self.residual_flagged)}


class ResidualCheck:
    """Per-row bounds of the residual checks (module docstring, "Residual checks").

    ``flagged(estimate)`` returns the 1-based sensors with a row
    ``|r_i| > eta_bar_i + ||C_i||_2 e_bar + tau_0``.
    """

    def __init__(self, C: NDArray, groups: Sequence[Sequence[int]], noise_bound: NDArray,
                 floor: float):
        self.C = C
        self.row_norms = np.sqrt(np.einsum('ij,ij->i', C, C))
        self.noise_bound = noise_bound
        self.floor = float(floor)
        self.sensor_of_row = np.empty(C.shape[0], dtype=np.intp)
        for i, rows in enumerate(groups):
            self.sensor_of_row[list(rows)] = i + 1

    def bound(self, error_bound: float) -> NDArray[np.float64]:
        """``eta_bar_i + ||C_i|| e_bar + tau_0`` per row."""
        return self.noise_bound + self.row_norms * error_bound + self.floor

    def flag_rows(self, over: NDArray[np.bool_]) -> tuple[int, ...]:
        return tuple(sorted({int(i) for i in self.sensor_of_row[over]}))

    def residuals(self, est: SecureEstimate) -> NDArray[np.float64]:
        return est.y - self.C @ est.x_hat

    def flagged(self, est: SecureEstimate) -> tuple[int, ...]:
        return self.flag_rows(np.abs(self.residuals(est)) > self.bound(est.error_bound))


def _matrix(value: ArrayLike, name: str) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 2:
        raise SecureEstimatorError(f'{name} must be a 2-D matrix, got shape {arr.shape}')
    if not np.all(np.isfinite(arr)):
        raise SecureEstimatorError(f'{name} contains NaN or Inf')
    return arr


class _SubsetBank:
    """Validated system, observability report and candidate layout shared by the recursive
    and the finite-window estimators: ``subsets`` (level 1), ``level2_subsets``, ``excluded``,
    the rows of every bank member and the ``(S, P)`` pairs of ``pi_S``."""

    def _init_bank(self, A: ArrayLike, B: ArrayLike, C: ArrayLike, attacks: int,
                   groups: Sequence[Sequence[int]] | None, sensor_names: Sequence[str] | None,
                   ambiguity_tolerance: float, noise_bound: float | ArrayLike,
                   relative_tolerance: float, rtol: float | None, suite_name: str | None
                   ) -> None:
        A = _matrix(A, 'A')
        B = _matrix(B, 'B')
        C = _matrix(C, 'C')
        n = A.shape[0]
        if A.shape != (n, n):
            raise SecureEstimatorError(f'A must be square, got shape {A.shape}')
        if B.shape[0] != n:
            raise SecureEstimatorError(f'B must have {n} rows (one per state), got shape {B.shape}')
        if C.shape[1] != n:
            raise SecureEstimatorError(f'C must have {n} columns (one per state), got shape '
                                       f'{C.shape}')
        for name, value in (('ambiguity_tolerance', ambiguity_tolerance),
                            ('relative_tolerance', relative_tolerance)):
            if value is not None and not (np.isfinite(value) and value >= 0):
                raise SecureEstimatorError(f'{name} must be finite and >= 0, got {value}')
        eta = np.asarray(noise_bound, dtype=float)
        if eta.ndim == 0:
            eta = np.full(C.shape[0], float(eta))
        if eta.shape != (C.shape[0],) or not (np.all(np.isfinite(eta)) and np.all(eta >= 0)):
            raise SecureEstimatorError(f'noise_bound must be one number or {C.shape[0]} numbers '
                                       f'(one per row of C), each finite and >= 0, got '
                                       f'{np.asarray(noise_bound).tolist()}')
        try:
            grp = sensor_groups(C.shape[0], groups)
            report = analyze_observability(A, C, attacks, groups=grp, sensor_names=sensor_names,
                                           suite=suite_name, rtol=rtol)
        except ValueError as exc:
            raise SecureEstimatorError(str(exc)) from None
        if not report.candidates:
            raise SecureEstimatorError(
                f'no {report.level1_size}-sensor subset is observable and contains an observable '
                f'{report.level2_size}-sensor subset, so the secure estimator cannot be built for '
                f'M = {report.attacks} with these {report.n_sensors} sensors; lower M or add '
                'sensors (see the observability report)')
        self.A, self.B, self.C = A, B, C
        self.n_states, self.n_inputs = n, B.shape[1]
        self.n_rows = C.shape[0]
        self.n_sensors = report.n_sensors
        self.attacks = report.attacks
        self.groups = grp
        self.report: ObservabilityReport = report
        self.sensor_names = report.sensor_names
        self.ambiguity_tolerance = float(ambiguity_tolerance)
        self.relative_tolerance = float(relative_tolerance)
        self.noise_bound = eta

        all_sensors = set(range(1, report.n_sensors + 1))
        # order S by the sensors they leave out: 'excl. 1', 'excl. 2', ...
        level1 = sorted(report.candidates, key=lambda S: tuple(sorted(all_sensors - set(S))))
        level2 = sorted({P for S in level1 for P in _children(report, S)})
        self.subsets: tuple[tuple[int, ...], ...] = tuple(level1)
        self.level2_subsets: tuple[tuple[int, ...], ...] = tuple(level2)
        self.excluded = tuple(tuple(sorted(all_sensors - set(S))) for S in level1)

        index = {P: len(level1) + j for j, P in enumerate(level2)}
        # every observer of the bank: (sensors, level, rows), level 1 first, then level 2
        self._bank = [(J, level, tuple(subset_rows(grp, [i - 1 for i in J])))
                      for level, subsets in ((1, level1), (2, level2)) for J in subsets]
        # (S, P) pairs, grouped by S in subsets order, as observer indices
        pair_s, pair_p, starts = [], [], []
        self._children_idx: list[list[int]] = []
        for s_idx, S in enumerate(level1):
            starts.append(len(pair_s))
            kids = [index[P] for P in _children(report, S)]
            self._children_idx.append(kids)
            pair_s += [s_idx] * len(kids)
            pair_p += kids
        self._pair_s = np.asarray(pair_s, dtype=np.intp)
        self._pair_p = np.asarray(pair_p, dtype=np.intp)
        self._starts = np.asarray(starts, dtype=np.intp)
        self._sigma_prev: int | None = None

    @property
    def subset_labels(self) -> tuple[str, ...]:
        """Short label of every ``S``: ``'excl. 4'`` names the sensor(s) it leaves out."""
        return tuple('excl. ' + ','.join(map(str, ex)) for ex in self.excluded)

    def _pair_scores(self, X: NDArray[np.float64]) -> NDArray[np.float64]:
        """``pi_S = max over P in S of ||x_S - x_P||`` for the bank estimates ``X`` (plain)."""
        if not self._pair_s.size:
            return np.zeros(len(self.subsets))
        D = X[self._pair_s] - X[self._pair_p]
        return np.sqrt(np.maximum.reduceat(np.einsum('ij,ij->i', D, D), self._starts))

    def _select(self, pi: NDArray[np.float64]) -> tuple[int, float]:
        """``sigma`` (sticky within ``tau_0``) and the margin of the scores ``pi``."""
        sigma = int(np.argmin(pi))
        if pi.shape[0] > 1:
            two = np.partition(pi, 1)[:2]
            margin = float(two[1] - two[0])
        else:
            margin = float('inf')
        if not margin > self.ambiguity_tolerance:
            level = pi[sigma] + self.ambiguity_tolerance
            previous = self._sigma_prev
            if previous is not None and pi[previous] <= level:
                sigma = previous                          # sticky: sigma(k-1) is still a minimiser
            else:
                sigma = int(np.argmax(pi <= level))       # first minimiser in subsets order
        self._sigma_prev = sigma
        return sigma, margin


class SecureStateEstimator(_SubsetBank):
    """Chong-Wakaiki-Hespanha observer bank and ``argmin pi_S`` decoder, evaluated stacked.

    Parameters
    ----------
    A : array_like (n, n)
        Discrete state matrix (``A_d``).
    B : array_like (n, m)
        Discrete input matrix (``B_d``).
    C : array_like (rows, n)
        Output matrix of all N sensors (``SensorSuite.C``).
    attacks : int
        Attack budget ``M`` (default 1); ``M = 0`` gives a plain observer on all sensors whose
        only attack detector is the residual check.
    groups : sequence of sequences of int, optional
        0-based rows of each sensor when a sensor delivers several rows (default: one row each).
    sensor_names : sequence of str, optional
    x_hat0 : array_like (n,), optional
        Common initial estimate ``x_hat(0)`` of every observer (default zeros).
    design : ObserverDesign
        Gain design, see the module docstring.
    ambiguity_tolerance : float
        ``tau_0`` of equation (tau): score difference below which the minimum counts as a tie
        for the choice of ``sigma`` (default :data:`AMBIGUITY_TOLERANCE`).
    noise_bound : float or array_like (rows,)
        ``eta_bar``: bound on the measurement noise of every row (or of each row), in the
        row's unit (default 0: noise-free).
    initial_error_bound : float, optional
        ``e0_bar``: bound on ``||x(0) - x_hat(0)||``; default: the estimates' scale (see
        equation (tau)).
    relative_tolerance : float
        ``eps_rel`` of equation (tau) (default :data:`RELATIVE_TOLERANCE`).
    rtol : float, optional
        Relative rank tolerance of the observability test.

    Attributes
    ----------
    subsets : tuple of tuple of int
        Every candidate level-1 subset ``S`` (1-based), ordered by the sensors it leaves out
        (``excl. 1`` first); the order of ``SecureEstimate.pi``.
    excluded : tuple of tuple of int
        The sensors each ``S`` leaves out (1-based).
    level2_subsets : tuple of tuple of int
        The observable level-2 subsets ``P`` in the bank.
    observers : tuple of ObserverSpec
        All observers, level 1 first (in ``subsets`` order), then level 2.
    report : ObservabilityReport
        The analysis the pool was built from (``report.theorem1_holds`` etc.).
    identifiable_after : int
        ``nu``: corrected samples before suspects can be named (module docstring).

    Raises
    ------
    SecureEstimatorError
        For bad shapes, non-finite matrices, or when no candidate subset exists (e.g. ``M = 2``
        with the six-sensor suite).
    """

    def __init__(self, A: ArrayLike, B: ArrayLike, C: ArrayLike, attacks: int = 1, *,
                 groups: Sequence[Sequence[int]] | None = None,
                 sensor_names: Sequence[str] | None = None,
                 x_hat0: ArrayLike | None = None,
                 design: ObserverDesign = ObserverDesign(),
                 ambiguity_tolerance: float = AMBIGUITY_TOLERANCE,
                 noise_bound: float | ArrayLike = 0.0,
                 initial_error_bound: float | None = None,
                 relative_tolerance: float = RELATIVE_TOLERANCE,
                 rtol: float | None = None,
                 suite_name: str | None = None):
        self._init_bank(A, B, C, attacks, groups, sensor_names, ambiguity_tolerance, noise_bound,
                        relative_tolerance, rtol, suite_name)
        if not (initial_error_bound is None
                or (np.isfinite(initial_error_bound) and initial_error_bound >= 0)):
            raise SecureEstimatorError(f'initial_error_bound must be finite and >= 0, got '
                                       f'{initial_error_bound}')
        self.design = design
        self.initial_error_bound = None if initial_error_bound is None \
            else float(initial_error_bound)
        A, C, grp, eta, n = self.A, self.C, self.groups, self.noise_bound, self.n_states
        level1 = self.subsets
        specs = []
        for J, level, rows in self._bank:            # level 1 first, then level 2
            L = current_estimator_gain(A, C[list(rows)], design.decay_radius, design.process_weight,
                                       design.measurement_weight, design.riccati_solver)
            radius = float(np.max(np.abs(np.linalg.eigvals((np.eye(n) - L @ C[list(rows)]) @ A))))
            specs.append(ObserverSpec(J, level, rows, L, radius))
        self.observers: tuple[ObserverSpec, ...] = tuple(specs)
        B = self.B
        pair_s = self._pair_s

        # stacked affine update x_J <- F_J x_J + [L_J | G_J] [y; u]
        n_obs = len(specs)
        I = np.eye(n)
        Lfull = np.zeros((n_obs, n, self.n_rows))
        Mstack = np.empty((n_obs, n, n))
        for j, spec in enumerate(specs):
            Lfull[j][:, list(spec.rows)] = spec.gain
            Mstack[j] = I - spec.gain @ C[list(spec.rows)]
        self._M = Mstack                                   # first step: x_hat0 is x_bar(0)
        self._F = np.matmul(Mstack, A)                     # (I - L C) A
        G = np.matmul(Mstack, B)                           # (I - L C) B
        self._W = np.concatenate([Lfull, G], axis=2).reshape(n_obs * n, self.n_rows + self.n_inputs)
        self._W0 = Lfull.reshape(n_obs * n, self.n_rows)
        self._z = np.zeros(self.n_rows + self.n_inputs)
        self._u0 = np.zeros(self.n_inputs)
        # preallocated work arrays: no allocation (and no fresh-page faults) per step
        n_pairs = len(pair_s)
        self._X_buffers = (np.empty((n_obs, n)), np.empty((n_obs, n)))
        self._Wz = np.empty(n_obs * n)
        self._D_s = np.empty((n_pairs, n))
        self._D_p = np.empty((n_pairs, n))
        self._d = np.empty(n_pairs)
        self._no_pairs = np.zeros(len(level1))             # pi for M = 0
        # equation (tau): convergence table kappa(k) and noise term gamma eta_bar
        self._kappa, self._rho_max, self._gamma_eta = convergence_bounds(
            self._F, Mstack, Lfull, eta)
        self._norm_A = float(np.linalg.norm(A, 2))
        self._residual_check = ResidualCheck(C, grp, eta, self.ambiguity_tolerance)
        # corrected samples after which kappa(k) = 0 and suspects may be named (fast path)
        self.identifiable_after = observability_index(
            A, [C[list(rows)] for J, level, rows in self._bank if level == 2], rtol)
        self._transient_steps = max(self._kappa.shape[0], self.identifiable_after) \
            if self._kappa[-1] < KAPPA_CUTOFF else np.inf
        self.reset(x_hat0)

    # ------------------------------------------------------------------ construction helpers
    @classmethod
    def from_suite(cls, suite, attacks: int = 1, model=None, **kwargs) -> 'SecureStateEstimator':
        """Build from a :class:`~.sensors.SensorSuite` (or its name) and an
        :class:`~.model.AttitudeModel` (default: nominal inertia, ``Ts = 0.1 s``)."""
        from spacecraft_nodes.core.model import AttitudeModel
        from spacecraft_nodes.core.sensors import sensor_suite

        if isinstance(suite, str):
            suite = sensor_suite(suite)
        model = AttitudeModel() if model is None else model
        kwargs.setdefault('sensor_names', suite.channel_names)
        kwargs.setdefault('suite_name', suite.name)
        return cls(model.A_d, model.B_d, suite.C, attacks, **kwargs)

    # ------------------------------------------------------------------ state
    @property
    def n_observers(self) -> int:
        return len(self.observers)

    @property
    def k(self) -> int:
        """Index of the next sample ``step`` will process."""
        return self._k

    @property
    def observer_estimates(self) -> NDArray[np.float64]:
        """Current ``x_hat_J`` of every observer, shape ``(n_observers, n)`` (a copy)."""
        return self._X.copy()

    def reset(self, x_hat0: ArrayLike | None = None) -> None:
        """Restart every observer from the common estimate ``x_hat(0)`` (default zeros)."""
        x0 = np.zeros(self.n_states) if x_hat0 is None else np.asarray(x_hat0, dtype=float)
        if x0.shape != (self.n_states,) or not np.all(np.isfinite(x0)):
            raise SecureEstimatorError(f'x_hat0 must be {self.n_states} finite numbers, got '
                                       f'{np.asarray(x_hat0).tolist()}')
        self._X = self._X_buffers[0]
        self._X_next = self._X_buffers[1]
        self._X[:] = x0
        self._x_hat0 = x0.copy()
        self._k = 0
        self._sigma_prev: int | None = None
        self._corrections = 0          # samples corrected so far: the index of kappa(k)
        self._e0_scale = 0.0           # running max of ||x_hat_J(j) - x_hat(0)||
        self._e0_growth = 1.0          # ||A||^(bridged samples)

    # ------------------------------------------------------------------ step
    def _check(self, y: ArrayLike, u: ArrayLike | None):
        y = np.asarray(y, dtype=float)
        if y.shape != (self.n_rows,):
            raise SecureEstimatorError(f'y must hold {self.n_rows} measurements (one per row of C),'
                                       f' got shape {y.shape}')
        if not np.isfinite(y).all():
            raise SecureEstimatorError(f'y contains NaN or Inf at rows '
                                       f'{np.flatnonzero(~np.isfinite(y)).tolist()}; drop or '
                                       'replace the sample before decoding')
        return y, self._check_u(u)

    def _check_u(self, u: ArrayLike | None) -> NDArray:
        """``u(k-1)`` as an array (zeros if omitted); m finite numbers or an error."""
        if u is None:
            return self._u0
        u = np.asarray(u, dtype=float)
        if u.shape != (self.n_inputs,) or not np.isfinite(u).all():
            raise SecureEstimatorError(f'u must be {self.n_inputs} finite inputs (the input '
                                       f'applied since the previous sample), got {u.tolist()}')
        return u

    def step(self, y: ArrayLike, u: ArrayLike | None = None) -> SecureEstimate:
        """Process the measurement ``y(k)`` given the input ``u(k-1)`` applied since ``k-1``.

        Parameters
        ----------
        y : array_like (rows,)
            Received (possibly attacked) measurement ``y(k)``.
        u : array_like (m,), optional
            Input applied over the previous sample interval, ``u(k-1)``; ignored at ``k = 0``
            (the observers then start from ``x_bar_J(0) = x_hat(0)``); default zeros.

        Returns
        -------
        SecureEstimate
        """
        y, u = self._check(y, u)
        self._update(y, u)
        pi = self._scores()
        self._k += 1
        self._corrections += 1
        return self._decode(pi, y)

    def predict(self, u: ArrayLike | None = None) -> None:
        """Bridge a lost measurement ``y(k)``: every observer predicts without correction,
        ``x_hat_J(k) = A x_hat_J(k-1) + B u(k-1)``.

        This is the policy for a sample the link dropped: the bank stays aligned with the sample
        clock (the next :meth:`step` processes ``y(k+1)`` with ``u(k)``), no score or decision is
        produced for ``k``, and the decoder's tie-breaking memory ``sigma(k-1)`` is kept.  Before
        the first :meth:`step` there is nothing to propagate (the common prior ``x_hat(0)``
        applies to whichever sample arrives first), so calling it then is an error.

        Raises
        ------
        SecureEstimatorError
            Before the first sample, or if ``u`` is not ``m`` finite numbers.
        """
        if self._k == 0:
            raise SecureEstimatorError('predict() bridges a lost sample between two measurements; '
                                       'call step() with the first measurement before it')
        u = self._check_u(u)
        X, X_next = self._X, self._X_next
        np.matmul(X, self.A.T, out=X_next)
        X_next += self.B @ u
        self._X, self._X_next = X_next, X
        self._k += 1
        self._e0_growth *= self._norm_A    # the error may grow by ||A|| without a correction

    def _update(self, y: NDArray, u: NDArray) -> None:
        X, X_next = self._X, self._X_next
        if self._k == 0:             # x_hat_J(0) = (I - L_J C_J) x_hat(0) + L_J y_J(0)
            np.matmul(self._M, X[:, :, None], out=X_next[:, :, None])
            np.matmul(self._W0, y, out=self._Wz)
        else:                        # x_hat_J(k) = F_J x_hat_J(k-1) + [L_J | G_J] [y(k); u(k-1)]
            z = self._z
            z[:self.n_rows] = y
            z[self.n_rows:] = u
            np.matmul(self._F, X[:, :, None], out=X_next[:, :, None])
            np.matmul(self._W, z, out=self._Wz)
        X_next.reshape(-1)[:] += self._Wz
        self._X, self._X_next = X_next, X

    def _scores(self) -> NDArray[np.float64]:
        # pi_S = max over P in S of ||x_hat_S - x_hat_P||, all (S, P) pairs at once
        # (indices are valid by construction; mode='clip' lets take write into out unbuffered)
        if not self._pair_s.size:
            return self._no_pairs.copy()
        X, D = self._X, self._D_s
        np.take(X, self._pair_s, axis=0, out=D, mode='clip')
        np.take(X, self._pair_p, axis=0, out=self._D_p, mode='clip')
        np.subtract(D, self._D_p, out=D)
        np.einsum('ij,ij->i', D, D, out=self._d)
        return np.sqrt(np.maximum.reduceat(self._d, self._starts))

    def tie_tolerance(self, x_hat: NDArray[np.float64]) -> tuple[float, float]:
        """``tau(k)`` of equation (tau) and ``e_bar(k)`` for the estimate ``x_hat(k)`` of the
        sample just corrected (updates the running scale ``e0_bar``)."""
        roundoff = self.relative_tolerance * math.sqrt(x_hat.dot(x_hat))
        clean_pair = self._gamma_eta               # kappa(k) e0_bar(k) + gamma eta_bar
        j = self._corrections - 1
        kappa = self._kappa
        if j < kappa.shape[0] or kappa[-1] >= KAPPA_CUTOFF:
            # kappa(k) from the table, or extrapolated when the table stopped at KAPPA_MAX_STEPS
            kap = float(kappa[j]) if j < kappa.shape[0] else \
                float(kappa[-1]) * self._rho_max ** (j - kappa.shape[0] + 1)
            if self.initial_error_bound is not None:
                e0 = self.initial_error_bound
            else:
                D = self._X - self._x_hat0
                self._e0_scale = max(self._e0_scale,
                                     math.sqrt(float(np.max(np.einsum('ij,ij->i', D, D)))))
                e0 = self._e0_scale
            clean_pair += kap * e0 * self._e0_growth
        return self.ambiguity_tolerance + roundoff + 2.0 * clean_pair, clean_pair + roundoff

    def _decode(self, pi: NDArray[np.float64], y: NDArray | None = None) -> SecureEstimate:
        sigma, margin = self._select(pi)
        x_hat = self._X[sigma].copy()
        if self._corrections > self._transient_steps:      # kappa(k) = 0: (tau) without it
            roundoff = self.relative_tolerance * math.sqrt(x_hat.dot(x_hat))
            error = roundoff + self._gamma_eta
            tau = self.ambiguity_tolerance + roundoff + 2.0 * self._gamma_eta
            ambiguous = not margin > tau
        else:
            tau, error = self.tie_tolerance(x_hat)
            ambiguous = not margin > tau or self._corrections < self.identifiable_after
        return SecureEstimate(self._k - 1, x_hat, sigma, self.subsets[sigma],
                              () if ambiguous else self.excluded[sigma], pi, margin, ambiguous,
                              tau, error, None if y is None else y.copy(), None,
                              self._residual_check)

    def run(self, Y: ArrayLike, U: ArrayLike | None = None) -> list[SecureEstimate]:
        """Open-loop convenience: ``step`` over rows of ``Y`` (K, rows) with ``U[k]`` as
        ``u(k-1)`` (``U`` shape (K, m); row 0 is ignored; default zeros)."""
        Y = np.asarray(Y, dtype=float)
        if Y.ndim != 2:
            raise SecureEstimatorError(f'Y must be (samples, {self.n_rows}), got shape {Y.shape}')
        U = np.zeros((Y.shape[0], self.n_inputs)) if U is None else np.asarray(U, dtype=float)
        if U.shape != (Y.shape[0], self.n_inputs):
            raise SecureEstimatorError(f'U must be ({Y.shape[0]}, {self.n_inputs}), got shape '
                                       f'{U.shape}')
        return [self.step(y, u) for y, u in zip(Y, U)]


def convergence_bounds(F: NDArray, M: NDArray, L: NDArray, noise_bound: NDArray,
                       cutoff: float = KAPPA_CUTOFF, max_steps: int = KAPPA_MAX_STEPS
                       ) -> tuple[NDArray[np.float64], float, float]:
    """``kappa(k)``, ``rho_max`` and ``gamma eta_bar`` of equation (tau) for a stack of observers.

    Parameters
    ----------
    F : ndarray (n_obs, n, n)
        Error matrices ``F_J = (I - L_J C_J) A``.
    M : ndarray (n_obs, n, n)
        First-sample error maps ``I - L_J C_J``.
    L : ndarray (n_obs, n, rows)
        Gains zero-padded to all rows of ``C``.
    noise_bound : ndarray (rows,)
        ``eta_bar_r``.

    Returns
    -------
    kappa : ndarray (K,)
        ``max_J ||F_J^k M_J||_F`` for ``k = 0..K-1``, ``K`` the first index below ``cutoff``
        (or ``max_steps``).
    rho_max : float
        Largest error-pole modulus, the rate at which ``kappa`` is extrapolated beyond ``K``.
    gamma_eta : float
        ``max_J sum_j sum_r ||(F_J^j L_J)[:, r]||_2 eta_bar_r``; the tail after the last term
        ``t`` is bounded by the geometric remainder ``t rho_max / (1 - rho_max)``.
    """
    n_obs = F.shape[0]
    if n_obs == 0:
        return np.zeros(1), 0.0, 0.0
    rho_max = float(max(np.max(np.abs(np.linalg.eigvals(f))) for f in F))
    noisy = bool(np.any(noise_bound > 0))
    Phi, T = M.copy(), L.copy()
    kappa, gamma = [], np.zeros(n_obs)
    for _ in range(max_steps):
        kap = float(np.sqrt(np.max(np.einsum('jab,jab->j', Phi, Phi))))
        kappa.append(kap)
        term = 0.0
        if noisy:
            per_obs = np.sqrt(np.einsum('jar,jar->jr', T, T)) @ noise_bound
            gamma += per_obs
            term = float(np.max(per_obs))
            T = np.matmul(F, T)
        if kap < cutoff and term <= cutoff * max(float(np.max(gamma)), 1e-300):
            break
        Phi = np.matmul(F, Phi)
    gamma_eta = float(np.max(gamma)) if noisy else 0.0
    if noisy and rho_max < 1.0:
        gamma_eta += term * rho_max / (1.0 - rho_max)
    return np.asarray(kappa), rho_max, gamma_eta


def _children(report: ObservabilityReport, S: tuple[int, ...]) -> list[tuple[int, ...]]:
    """Observable level-2 subsets inside ``S`` (1-based), lexicographic; none for ``M = 0``
    (``S`` is all sensors and ``pi_S = 0``)."""
    if report.attacks == 0:
        return []
    obs2 = set(report.observable_level2)
    return [P for P in combinations(S, report.level2_size) if P in obs2]


class LoopSecureStateEstimator(SecureStateEstimator):
    """Reference implementation: the same bank and decoder as a plain loop over observers.

    Every observer runs ``x_bar = A x_hat_J + B u``, ``x_hat_J = x_bar + L_J (y_J - C_J x_bar)``
    and every score ``pi_S = max_P ||x_hat_S - x_hat_P||`` is a Python ``max`` over ``P``.  Same
    constructor and results as :class:`SecureStateEstimator` (to round-off); used by the tests and
    by ``scripts/bench_sse.py`` as the baseline.
    """

    def _update(self, y: NDArray, u: NDArray) -> None:
        A, B, C = self.A, self.B, self.C
        first = self._k == 0
        for j, spec in enumerate(self.observers):
            rows = list(spec.rows)
            x_bar = self._X[j] if first else A @ self._X[j] + B @ u
            self._X[j] = x_bar + spec.gain @ (y[rows] - C[rows] @ x_bar)

    def _scores(self) -> NDArray[np.float64]:
        pi = np.empty(len(self.subsets))
        for s_idx, kids in enumerate(self._children_idx):
            pi[s_idx] = max((float(np.linalg.norm(self._X[s_idx] - self._X[p])) for p in kids),
                            default=0.0)
        return pi


class _WindowResidualCheck:
    """Residual checks of one finite-window decision: ``r(k) = y(k) - C x_hat(k)`` over the
    window, ``x_hat(k) = A^k x_hat_sigma(0) + forced(k)``, against
    ``eta_bar_i + ||C_i A^k||_2 e_bar + tau_0`` (``e_bar`` bounds the error of ``x_hat(0)``)."""

    def __init__(self, window: 'WindowSecureEstimator', Y_free: NDArray):
        self.window = window
        self.Y_free = Y_free                  # y(k) minus the forced response, (T, rows)

    def residuals(self, est: SecureEstimate) -> NDArray[np.float64]:
        w = self.window
        return self.Y_free - (w._O @ est.x_hat_window_start).reshape(w.window, w.n_rows)

    def flagged(self, est: SecureEstimate) -> tuple[int, ...]:
        w = self.window
        check = w._residual_check
        bound = check.noise_bound + w._CA_norms * est.error_bound + check.floor
        return check.flag_rows(np.any(np.abs(self.residuals(est)) > bound, axis=0))


class WindowSecureEstimator(_SubsetBank):
    """Finite-window (batch) secure estimator: least squares for ``x(0)`` per subset, then the
    ``pi_S`` / ``sigma`` / ``tau`` decoder of :class:`SecureStateEstimator`.

    For a window of ``T`` samples ``y(0..T-1)`` with inputs ``u(0..T-2)`` every bank subset ``J``
    (the same candidates ``S`` and level-2 subsets ``P``) solves::

        x_hat_J(0) = O_J^+ (Y_J - Gamma_J U),    O_J = [C_J; C_J A; ...; C_J A^(T-1)],

    ``Gamma_J U`` the forced response of the inputs on the rows of ``J`` (exact for noise-free,
    attack-free ``y_J`` once ``rank O_J = n``).  The scores compare the ``x_hat_J(0)``;
    ``x_hat = A^(T-1) x_hat_sigma(0) + forced(T-1)`` is the estimate at the window's last
    sample.  The tie tolerance is equation (tau) without a transient (``kappa = 0``), with
    ``gamma eta_bar = max_J sum_c ||O_J^+[:, c]||_2 eta_bar_c`` and the round-off term scaled
    by ``max_J cond(O_J)``; the residual checks run over the whole window.

    Parameters
    ----------
    A, B, C, attacks, groups, sensor_names, ambiguity_tolerance, noise_bound,
    relative_tolerance, rtol, suite_name
        As for :class:`SecureStateEstimator`.
    window : int, optional
        ``T``, samples per decision (default ``n``, the literature's horizon).

    Raises
    ------
    SecureEstimatorError
        As :class:`SecureStateEstimator`, and when some bank subset is not observable within
        ``T`` samples (``rank O_J < n``).
    """

    def __init__(self, A: ArrayLike, B: ArrayLike, C: ArrayLike, attacks: int = 1, *,
                 window: int | None = None,
                 groups: Sequence[Sequence[int]] | None = None,
                 sensor_names: Sequence[str] | None = None,
                 ambiguity_tolerance: float = AMBIGUITY_TOLERANCE,
                 noise_bound: float | ArrayLike = 0.0,
                 relative_tolerance: float = RELATIVE_TOLERANCE,
                 rtol: float | None = None,
                 suite_name: str | None = None):
        self._init_bank(A, B, C, attacks, groups, sensor_names, ambiguity_tolerance, noise_bound,
                        relative_tolerance, rtol, suite_name)
        A, B, C, n = self.A, self.B, self.C, self.n_states
        T = n if window is None else window
        if isinstance(T, bool) or int(T) != T or T < 1:
            raise SecureEstimatorError(f'window must be an integer >= 1 (samples), got {window!r}')
        T = int(T)
        self.window = T
        rows, m = self.n_rows, self.n_inputs
        powers = [np.eye(n)]
        for _ in range(T - 1):
            powers.append(A @ powers[-1])
        self._O = np.vstack([C @ Ak for Ak in powers])                  # (T rows, n)
        self._CA_norms = np.sqrt(np.einsum('kij,kij->ki', self._O.reshape(T, rows, n),
                                           self._O.reshape(T, rows, n)))
        # forced response: y(k) gets sum_{j=1..k} C A^(k-j) B u(j-1), U[j] = u(j-1)
        Gamma = np.zeros((T * rows, T * m))
        for k in range(1, T):
            for j in range(1, k + 1):
                Gamma[k * rows:(k + 1) * rows, j * m:(j + 1) * m] = C @ powers[k - j] @ B
        self._Gamma = Gamma
        self._forced_last = np.hstack([np.zeros((n, m))] + [powers[T - 1 - j] @ B
                                                            for j in range(1, T)])
        self._A_last = powers[T - 1]
        n_obs = len(self._bank)
        W = np.zeros((n_obs, n, T * rows))
        gamma = np.zeros(n_obs)
        conds = np.ones(n_obs)
        eta_cols = np.tile(self.noise_bound, T)
        for j, (J, level, J_rows) in enumerate(self._bank):
            cols = [k * rows + r for k in range(T) for r in J_rows]
            O_J = self._O[cols]
            sv = np.linalg.svd(O_J, compute_uv=False)
            if sv.size < n or not sv[n - 1] > sv[0] * max(O_J.shape) * np.finfo(float).eps:
                raise SecureEstimatorError(
                    f'sensor subset {list(J)} is not observable within a window of {T} samples '
                    f'(rank O_J < {n}); lengthen the window')
            conds[j] = sv[0] / sv[n - 1]
            pinv = np.linalg.pinv(O_J)
            W[j][:, cols] = pinv
            gamma[j] = float(np.sqrt(np.einsum('ac,ac->c', pinv, pinv)) @ eta_cols[cols])
        self._Wy = W.reshape(n_obs * n, T * rows)
        self._Wu = self._Wy @ Gamma
        self._gamma_eta = float(np.max(gamma))
        self._cond_max = float(np.max(conds))
        self._residual_check = ResidualCheck(C, self.groups, self.noise_bound,
                                             self.ambiguity_tolerance)

    def reset(self) -> None:
        """Forget the tie-breaking memory ``sigma`` of the previous window."""
        self._sigma_prev = None

    def decide(self, Y: ArrayLike, U: ArrayLike | None = None) -> SecureEstimate:
        """Decode one window.

        Parameters
        ----------
        Y : array_like (T, rows)
            ``y(0) .. y(T-1)``.
        U : array_like (T, m), optional
            ``U[k] = u(k-1)``, the input applied since the previous sample (row 0 ignored, as in
            :meth:`SecureStateEstimator.run`); default zeros.

        Returns
        -------
        SecureEstimate
            ``k = T - 1``; ``x_hat`` at the last sample, ``x_hat_window_start`` at the first.
        """
        T, rows, n = self.window, self.n_rows, self.n_states
        Y = np.asarray(Y, dtype=float)
        if Y.shape != (T, rows) or not np.isfinite(Y).all():
            raise SecureEstimatorError(f'Y must be ({T}, {rows}) finite measurements (one window), '
                                       f'got shape {Y.shape}')
        if U is None:
            U = np.zeros((T, self.n_inputs))
        U = np.asarray(U, dtype=float)
        if U.shape != (T, self.n_inputs) or not np.isfinite(U).all():
            raise SecureEstimatorError(f'U must be ({T}, {self.n_inputs}) finite inputs, got '
                                       f'shape {U.shape}')
        y, u = Y.reshape(-1), U.reshape(-1)
        X0 = (self._Wy @ y - self._Wu @ u).reshape(-1, n)
        pi = self._pair_scores(X0)
        sigma, margin = self._select(pi)
        x0 = X0[sigma]
        scale = math.sqrt(float(x0 @ x0))
        roundoff = (self.relative_tolerance + 64.0 * np.finfo(float).eps * self._cond_max) * scale
        tau = self.ambiguity_tolerance + roundoff + 2.0 * self._gamma_eta
        ambiguous = not margin > tau
        check = _WindowResidualCheck(self, (y - self._Gamma @ u).reshape(T, rows))
        return SecureEstimate(
            k=T - 1, x_hat=self._A_last @ x0 + self._forced_last @ u, sigma_index=sigma,
            sigma_subset=self.subsets[sigma],
            suspected_sensors=() if ambiguous else self.excluded[sigma],
            pi=pi, margin=margin, ambiguous=ambiguous, tolerance=tau,
            error_bound=self._gamma_eta + roundoff, y=Y.copy(), x_hat_window_start=x0.copy(),
            residual_check=check)
