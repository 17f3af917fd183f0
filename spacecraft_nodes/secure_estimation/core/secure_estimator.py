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

Ties (scores within ``ambiguity_tolerance`` of the minimum, e.g. every score at round-off level
before an attack in a noise-free run) are broken by keeping ``sigma(k-1)`` when it is still a
minimiser, else the first minimiser in :attr:`SecureStateEstimator.subsets` order, so the
published trusted subset does not flicker.  The suspected sensors are the complement of
``sigma(k)``; they are reported only when the minimum is unambiguous (the second smallest score
exceeds the smallest by more than ``ambiguity_tolerance``).  The norm mixes rad and rad/s, as in
the paper.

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

from dataclasses import dataclass
from itertools import combinations
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from spacecraft_nodes.core.control import current_estimator_gain, dare_doubling
from spacecraft_nodes.errors import ObserverDesignError, SecureEstimatorError
from spacecraft_nodes.secure_estimation.core.observability import ObservabilityReport, analyze_observability, sensor_groups, subset_rows

__all__ = [
    'SecureEstimatorError', 'ObserverDesignError', 'ObserverDesign', 'dare_doubling',
    'ObserverSpec', 'SecureEstimate', 'SecureStateEstimator', 'LoopSecureStateEstimator',
    'AMBIGUITY_TOLERANCE',
]

AMBIGUITY_TOLERANCE = 1e-9
"""Default tie tolerance on ``pi_S``: scores closer than this count as equal (round-off level of
noise-free runs; raise it to the noise level of ``pi`` for noisy data)."""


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
        Sensors outside ``sigma(k)`` (1-based); empty while the minimum is ambiguous.
    pi : ndarray (n_subsets,)
        ``pi_S(k)`` for every candidate ``S`` in :attr:`SecureStateEstimator.subsets` order.
    margin : float
        Second smallest minus smallest ``pi_S`` (``inf`` with a single candidate).
    ambiguous : bool
        ``margin <= ambiguity_tolerance``: several subsets are equally consistent.
    """

    k: int
    x_hat: NDArray[np.float64]
    sigma_index: int
    sigma_subset: tuple[int, ...]
    suspected_sensors: tuple[int, ...]
    pi: NDArray[np.float64]
    margin: float
    ambiguous: bool

    def to_dict(self) -> dict:
        """JSON-ready dictionary (lists of floats and ints)."""
        return {'k': self.k, 'x_hat': self.x_hat.tolist(), 'sigma_index': self.sigma_index,
                'sigma_subset': list(self.sigma_subset),
                'suspected_sensors': list(self.suspected_sensors), 'pi': self.pi.tolist(),
                'margin': self.margin, 'ambiguous': self.ambiguous}


def _matrix(value: ArrayLike, name: str) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 2:
        raise SecureEstimatorError(f'{name} must be a 2-D matrix, got shape {arr.shape}')
    if not np.all(np.isfinite(arr)):
        raise SecureEstimatorError(f'{name} contains NaN or Inf')
    return arr


class SecureStateEstimator:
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
        Attack budget ``M`` (default 1).
    groups : sequence of sequences of int, optional
        0-based rows of each sensor when a sensor delivers several rows (default: one row each).
    sensor_names : sequence of str, optional
    x_hat0 : array_like (n,), optional
        Common initial estimate ``x_hat(0)`` of every observer (default zeros).
    design : ObserverDesign
        Gain design, see the module docstring.
    ambiguity_tolerance : float
        Score difference below which the minimum counts as a tie (default
        :data:`AMBIGUITY_TOLERANCE`).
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
                 rtol: float | None = None,
                 suite_name: str | None = None):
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
        if not (np.isfinite(ambiguity_tolerance) and ambiguity_tolerance >= 0):
            raise SecureEstimatorError(f'ambiguity_tolerance must be finite and >= 0, got '
                                       f'{ambiguity_tolerance}')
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
        self.design = design
        self.ambiguity_tolerance = float(ambiguity_tolerance)

        all_sensors = set(range(1, report.n_sensors + 1))
        # order S by the sensors they leave out: 'excl. 1', 'excl. 2', ...
        level1 = sorted(report.candidates, key=lambda S: tuple(sorted(all_sensors - set(S))))
        level2 = sorted({P for S in level1 for P in _children(report, S)})
        self.subsets: tuple[tuple[int, ...], ...] = tuple(level1)
        self.level2_subsets: tuple[tuple[int, ...], ...] = tuple(level2)
        self.excluded = tuple(tuple(sorted(all_sensors - set(S))) for S in level1)

        specs = []
        for level, subsets in ((1, level1), (2, level2)):
            for J in subsets:
                rows = tuple(subset_rows(grp, [i - 1 for i in J]))
                L = current_estimator_gain(A, C[list(rows)], design.decay_radius,
                                           design.process_weight, design.measurement_weight,
                                           design.riccati_solver)
                radius = float(np.max(np.abs(np.linalg.eigvals(
                    (np.eye(n) - L @ C[list(rows)]) @ A))))
                specs.append(ObserverSpec(J, level, rows, L, radius))
        self.observers: tuple[ObserverSpec, ...] = tuple(specs)
        index = {spec.sensors: j for j, spec in enumerate(specs) if spec.level == 2}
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
    def subset_labels(self) -> tuple[str, ...]:
        """Short label of every ``S``: ``'excl. 4'`` names the sensor(s) it leaves out."""
        return tuple('excl. ' + ','.join(map(str, ex)) for ex in self.excluded)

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
        self._k = 0
        self._sigma_prev: int | None = None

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
        return self._decode(pi)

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
        X, D = self._X, self._D_s
        np.take(X, self._pair_s, axis=0, out=D, mode='clip')
        np.take(X, self._pair_p, axis=0, out=self._D_p, mode='clip')
        np.subtract(D, self._D_p, out=D)
        np.einsum('ij,ij->i', D, D, out=self._d)
        return np.sqrt(np.maximum.reduceat(self._d, self._starts))

    def _decode(self, pi: NDArray[np.float64]) -> SecureEstimate:
        sigma = int(np.argmin(pi))
        if pi.shape[0] > 1:
            two = np.partition(pi, 1)[:2]
            margin = float(two[1] - two[0])
        else:
            margin = float('inf')
        ambiguous = not margin > self.ambiguity_tolerance
        if ambiguous:
            level = pi[sigma] + self.ambiguity_tolerance
            previous = self._sigma_prev
            if previous is not None and pi[previous] <= level:
                sigma = previous                          # sticky: sigma(k-1) is still a minimiser
            else:
                sigma = int(np.argmax(pi <= level))       # first minimiser in subsets order
        self._sigma_prev = sigma
        return SecureEstimate(
            k=self._k - 1, x_hat=self._X[sigma].copy(), sigma_index=sigma,
            sigma_subset=self.subsets[sigma],
            suspected_sensors=() if ambiguous else self.excluded[sigma],
            pi=pi, margin=margin, ambiguous=ambiguous)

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


def _children(report: ObservabilityReport, S: tuple[int, ...]) -> list[tuple[int, ...]]:
    """Observable level-2 subsets inside ``S`` (1-based), lexicographic."""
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
            pi[s_idx] = max(float(np.linalg.norm(self._X[s_idx] - self._X[p])) for p in kids)
        return pi
