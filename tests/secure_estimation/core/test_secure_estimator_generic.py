"""Secure state estimator on systems that are not the spacecraft: random (A, C) with sparse
attacks against an oracle observer that knows the clean sensors; the derived tie tolerance,
residual checks (a zero row of C), M = 0, the finite-window mode and the sticky tie-break."""
from itertools import combinations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from spacecraft_nodes.core.control import current_estimator_gain
from spacecraft_nodes.secure_estimation.core.secure_estimator import (
    ObserverDesign, SecureEstimatorError, SecureStateEstimator, WindowSecureEstimator)

SIZES = [(2, 3, 1), (4, 5, 1), (4, 6, 2), (6, 7, 2), (8, 9, 3)]     # (n, N, M)
STEPS = 300
SETTLE_STEPS = 150          # recursive mode: the estimates have settled to round-off by then
ATTACK_START = 40
NOISE_BOUND = 1e-4          # |eta_i(k)| <= NOISE_BOUND, uniform
ATTACK_SIZE = 1.0
SLOW = settings(max_examples=6, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow])


def random_system(rng, n, N):
    """Marginally stable A (rotations by distinct angles, so ||x(k)|| stays ||x(0)||, and A is
    cyclic: one generic row of C observes every state), B, and N random single-row sensors."""
    A = np.zeros((n, n))
    angles = rng.uniform(0.05, 0.6, n // 2) + 0.7 * np.arange(n // 2)
    for i, th in enumerate(angles):
        A[2 * i:2 * i + 2, 2 * i:2 * i + 2] = [[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]]
    if n % 2:
        A[-1, -1] = 0.97
    Q = np.linalg.qr(rng.standard_normal((n, n)))[0]
    A = Q @ A @ Q.T
    B = rng.standard_normal((n, 2))
    C = rng.standard_normal((N, n))
    return A, B, C


def simulate(rng, A, B, C, attacked, steps=STEPS, noise=0.0, attack_start=ATTACK_START):
    """y(k) = C x(k) + eta(k) + a(k), a on the attacked rows from attack_start (bias + ramp)."""
    n, N = A.shape[0], C.shape[0]
    x = rng.standard_normal(n)
    X, Y, U = np.empty((steps, n)), np.empty((steps, N)), np.zeros((steps, 2))
    sign = rng.choice([-1.0, 1.0], N)
    for k in range(steps):
        if k:
            U[k] = 0.1 * rng.standard_normal(2)
            x = A @ x + B @ U[k]
        X[k] = x
        Y[k] = C @ x + noise * rng.uniform(-1.0, 1.0, N)
        if k >= attack_start:
            for i in attacked:
                Y[k, i - 1] += sign[i - 1] * ATTACK_SIZE * (1.0 + 0.01 * (k - attack_start))
    return X, Y, U


def oracle(A, B, C, clean, Y, U):
    """The current-estimator observer on the clean rows only, same gain design."""
    rows = [i - 1 for i in clean]
    d = ObserverDesign()
    L = current_estimator_gain(A, C[rows], d.decay_radius, d.process_weight, d.measurement_weight,
                               d.riccati_solver)
    x = np.zeros(A.shape[0])
    out = []
    for k, (y, u) in enumerate(zip(Y, U)):
        x_bar = x if k == 0 else A @ x + B @ u
        x = x_bar + L @ (y[rows] - C[rows] @ x_bar)
        out.append(x)
    return np.array(out)


def random_case(seed, size_index, with_attack):
    rng = np.random.default_rng(seed)
    n, N, M = SIZES[size_index]
    A, B, C = random_system(rng, n, N)
    attacked = tuple(sorted(rng.choice(np.arange(1, N + 1), M, replace=False).tolist())) \
        if with_attack else ()
    return rng, (n, N, M), (A, B, C), attacked


@SLOW
@given(seed=st.integers(0, 2**31 - 1), size_index=st.integers(0, len(SIZES) - 1),
       with_attack=st.booleans())
def test_noise_free_random_systems_decode_and_match_the_oracle(seed, size_index, with_attack):
    rng, (n, N, M), (A, B, C), attacked = random_case(seed, size_index, with_attack)
    est = SecureStateEstimator(A, B, C, M)
    assert est.report.theorem1_holds
    X, Y, U = simulate(rng, A, B, C, attacked)
    clean = tuple(i for i in range(1, N + 1) if i not in attacked)
    ref = oracle(A, B, C, clean, Y, U)
    scale = float(np.max(np.linalg.norm(X, axis=1)))
    for k, (y, u) in enumerate(zip(Y, U)):
        e = est.step(y, u)
        # a clean sensor is never named, while the estimates settle or after
        assert set(e.suspected_sensors) <= set(attacked), (k, e.suspected_sensors, e.tolerance)
        if k >= SETTLE_STEPS:
            assert e.suspected_sensors == attacked
            assert np.linalg.norm(e.x_hat - X[k]) <= 1e-7 * scale
            assert np.linalg.norm(ref[k] - X[k]) <= 1e-7 * scale


@SLOW
@given(seed=st.integers(0, 2**31 - 1), size_index=st.integers(0, len(SIZES) - 1),
       with_attack=st.booleans())
def test_noisy_random_systems_name_no_clean_sensor_and_track_the_oracle(seed, size_index,
                                                                        with_attack):
    rng, (n, N, M), (A, B, C), attacked = random_case(seed, size_index, with_attack)
    est = SecureStateEstimator(A, B, C, M, noise_bound=NOISE_BOUND)
    X, Y, U = simulate(rng, A, B, C, attacked, noise=NOISE_BOUND)
    clean = tuple(i for i in range(1, N + 1) if i not in attacked)
    ref = oracle(A, B, C, clean, Y, U)
    errors = []
    for k, (y, u) in enumerate(zip(Y, U)):
        e = est.step(y, u)
        assert set(e.suspected_sensors) <= set(attacked), (k, e.suspected_sensors, e.tolerance)
        if k >= SETTLE_STEPS:
            errors.append(np.linalg.norm(e.x_hat - X[k]))
            # the clean bank members agree within their derived bound, so the secure estimate
            # is within 2 (kappa e0 + gamma eta) of a clean observer, whichever subset it picks
            assert e.error_bound >= np.linalg.norm(ref[k] - X[k])
            assert not set(attacked) & set(e.sigma_subset)
    oracle_rms = float(np.sqrt(np.mean(np.sum((ref[SETTLE_STEPS:] - X[SETTLE_STEPS:])**2, 1))))
    assert float(np.sqrt(np.mean(np.square(errors)))) <= 3.0 * oracle_rms + 1e-12


def test_noise_and_convergence_raise_the_tolerance_above_the_floor():
    rng = np.random.default_rng(3)
    A, B, C = random_system(rng, 4, 5)
    quiet = SecureStateEstimator(A, B, C, 1)
    noisy = SecureStateEstimator(A, B, C, 1, noise_bound=NOISE_BOUND)
    X, Y, U = simulate(rng, A, B, C, (), steps=400)
    taus = [(quiet.step(y, u).tolerance, noisy.step(y, u).tolerance) for y, u in zip(Y, U)]
    scale = float(np.linalg.norm(X[0]))
    assert taus[0][0] > 0.1 * scale                        # k = 0: nothing has converged
    assert taus[-1][0] < 1e-8 * scale + 2e-9               # settled: round-off level
    assert taus[-1][1] > 2 * NOISE_BOUND                   # the noise term stays
    assert taus[-1][1] == pytest.approx(taus[-1][0] + 2 * noisy._gamma_eta, rel=1e-6)


def test_stated_initial_error_bound_replaces_the_scale_proxy():
    rng = np.random.default_rng(5)
    A, B, C = random_system(rng, 4, 5)
    est = SecureStateEstimator(A, B, C, 1, initial_error_bound=10.0)
    X, Y, U = simulate(rng, A, B, C, ())
    e = est.step(Y[0])
    assert e.tolerance == pytest.approx(
        est.ambiguity_tolerance + est.relative_tolerance * np.linalg.norm(e.x_hat)
        + 2 * est._kappa[0] * 10.0)


def test_zero_row_sensor_is_flagged_by_its_residual():
    """Sensor 4 has a zero row of C: no state reaches it, so pi cannot see what it reports;
    its residual y_4 - 0 x_hat exceeds its bound."""
    rng = np.random.default_rng(11)
    A, B, C3 = random_system(rng, 4, 3)
    C = np.vstack([C3, np.zeros(4)])
    est = SecureStateEstimator(A, B, C, 1)
    X, Y, U = simulate(rng, A, B, C, ())
    Y[:, 3] = 5.0
    for k, (y, u) in enumerate(zip(Y, U)):
        e = est.step(y, u)
        assert e.residual_flagged == (4,)
        np.testing.assert_allclose(e.residuals[3], 5.0)
        if k >= SETTLE_STEPS:
            assert np.linalg.norm(e.x_hat - X[k]) < 1e-7 * np.linalg.norm(X[k])
    # reporting zero, it is consistent (any state explains it) and not flagged
    est.reset()
    assert est.step(np.r_[Y[0, :3], 0.0]).residual_flagged == ()


def test_residual_bound_is_the_documented_equation():
    rng = np.random.default_rng(2)
    A, B, C = random_system(rng, 4, 5)
    eta = np.array([1e-3, 2e-3, 1e-3, 1e-3, 5e-4])
    est = SecureStateEstimator(A, B, C, 1, noise_bound=eta)
    X, Y, U = simulate(rng, A, B, C, ())
    e = est.step(Y[0])
    bound = eta + np.linalg.norm(C, axis=1) * e.error_bound + est.ambiguity_tolerance
    r = Y[0] - C @ e.x_hat
    np.testing.assert_allclose(e.residuals, r)
    assert e.residual_flagged == tuple(i + 1 for i in np.flatnonzero(np.abs(r) > bound))


def test_no_attack_budget_is_a_plain_observer_with_residual_checks():
    rng = np.random.default_rng(7)
    A, B, C = random_system(rng, 4, 3)
    est = SecureStateEstimator(A, B, C, attacks=0)
    assert est.subsets == ((1, 2, 3),) and est.level2_subsets == () and est.n_observers == 1
    X, Y, U = simulate(rng, A, B, C, (2,), attack_start=200)
    ref = oracle(A, B, C, (1, 2, 3), Y, U)
    for k, (y, u) in enumerate(zip(Y, U)):
        e = est.step(y, u)
        assert e.suspected_sensors == () and e.pi.tolist() == [0.0] and not e.ambiguous
        np.testing.assert_allclose(e.x_hat, ref[k], rtol=1e-9, atol=1e-12)
        if SETTLE_STEPS <= k < 200:
            assert e.residual_flagged == ()
    assert 2 in e.residual_flagged                         # the attack moved x_hat off y_2
    assert est.report.isolable_sensors == () and est.report.theorem1_holds


@pytest.mark.parametrize('size_index', range(len(SIZES)))
@pytest.mark.parametrize('noise', [0.0, NOISE_BOUND])
def test_window_mode_decides_after_n_samples(size_index, noise):
    rng = np.random.default_rng(100 + size_index)
    n, N, M = SIZES[size_index]
    A, B, C = random_system(rng, n, N)
    attacked = tuple(range(1, M + 1))
    X, Y, U = simulate(rng, A, B, C, attacked, steps=n, noise=noise, attack_start=0)
    est = WindowSecureEstimator(A, B, C, M, noise_bound=noise)
    assert est.window == n
    e = est.decide(Y, U)
    assert e.suspected_sensors == attacked and e.k == n - 1
    assert set(e.residual_flagged) == set(attacked)
    # oracle: least squares for x(0) on the clean rows
    clean = [i for i in range(N) if i + 1 not in attacked]
    O = np.vstack([C[clean] @ np.linalg.matrix_power(A, k) for k in range(n)])
    forced = np.zeros((n, A.shape[0]))
    for k in range(1, n):
        forced[k] = A @ forced[k - 1] + B @ U[k]
    x0_ref = np.linalg.lstsq(O, (Y[:, clean] - forced @ C[clean].T).reshape(-1), rcond=None)[0]
    tol = 1e-8 * np.linalg.norm(X[0]) + 10 * est._gamma_eta
    np.testing.assert_allclose(e.x_hat_window_start, x0_ref, atol=tol)
    np.testing.assert_allclose(e.x_hat, np.linalg.matrix_power(A, n - 1) @ x0_ref + forced[-1],
                               atol=tol * np.linalg.norm(np.linalg.matrix_power(A, n - 1), 2))
    if noise == 0.0:
        np.testing.assert_allclose(e.x_hat, X[-1], atol=1e-8 * np.linalg.norm(X[-1]))


def test_window_mode_without_attack_names_nobody():
    rng = np.random.default_rng(9)
    A, B, C = random_system(rng, 6, 7)
    for noise in (0.0, NOISE_BOUND):
        est = WindowSecureEstimator(A, B, C, 2, noise_bound=noise)
        X, Y, U = simulate(rng, A, B, C, (), steps=6, noise=noise)
        e = est.decide(Y, U)
        assert e.suspected_sensors == () and e.ambiguous and e.residual_flagged == ()


def test_window_mode_errors():
    rng = np.random.default_rng(1)
    A, B, C = random_system(rng, 4, 5)
    with pytest.raises(SecureEstimatorError, match='not observable within a window of 1'):
        WindowSecureEstimator(A, B, C, 1, window=1)
    with pytest.raises(SecureEstimatorError, match='window must be an integer >= 1'):
        WindowSecureEstimator(A, B, C, 1, window=0)
    est = WindowSecureEstimator(A, B, C, 1)
    with pytest.raises(SecureEstimatorError, match=r'Y must be \(4, 5\)'):
        est.decide(np.zeros((3, 5)))
    with pytest.raises(SecureEstimatorError, match=r'U must be \(4, 2\)'):
        est.decide(np.zeros((4, 5)), np.zeros((4, 3)))


def test_bad_tolerance_arguments():
    rng = np.random.default_rng(1)
    A, B, C = random_system(rng, 4, 5)
    with pytest.raises(SecureEstimatorError, match='noise_bound must be one number or 5'):
        SecureStateEstimator(A, B, C, 1, noise_bound=[1e-3, 1e-3])
    with pytest.raises(SecureEstimatorError, match='noise_bound'):
        SecureStateEstimator(A, B, C, 1, noise_bound=-1.0)
    with pytest.raises(SecureEstimatorError, match='initial_error_bound must be finite'):
        SecureStateEstimator(A, B, C, 1, initial_error_bound=np.inf)
    with pytest.raises(SecureEstimatorError, match='relative_tolerance must be finite'):
        SecureStateEstimator(A, B, C, 1, relative_tolerance=-1e-9)


def test_sticky_tie_break_does_not_flicker():
    """sigma(k) changes only when sigma(k-1) stops being a minimiser (within tau_0): after an
    attack on sensor 2 ends, every subset becomes consistent again and the decoder keeps the one
    it trusted rather than returning to the first subset in order."""
    rng = np.random.default_rng(21)
    A, B, C = random_system(rng, 4, 3)
    x0 = rng.standard_normal(4)
    est = SecureStateEstimator(A, B, C, 1, x_hat0=x0)
    x = x0.copy()
    sigmas, pis = [], []
    for k in range(400):
        y = C @ x + (10 <= k < 30) * np.array([0.0, 0.5, 0.0])
        e = est.step(y)
        sigmas.append(e.sigma_index)
        pis.append(e.pi)
        x = A @ x
    assert sigmas[0] == 0 and sigmas[35] == 1                 # excl. 1 first, excl. 2 in the attack
    assert max(pis[-1]) < est.ambiguity_tolerance              # all consistent again at the end
    for k in range(1, len(sigmas)):
        if sigmas[k] != sigmas[k - 1]:
            assert pis[k][sigmas[k - 1]] > min(pis[k]) + est.ambiguity_tolerance, k
    assert sigmas[-1] == 1


def test_bank_size_matches_the_binomial_count():
    rng = np.random.default_rng(4)
    for n, N, M in SIZES:
        A, B, C = random_system(rng, n, N)
        est = SecureStateEstimator(A, B, C, M)
        assert len(est.subsets) == len(list(combinations(range(N), N - M)))
        assert len(est.level2_subsets) == len(list(combinations(range(N), N - 2 * M)))


def test_construction_errors_name_the_argument():
    from spacecraft_nodes.secure_estimation.core.secure_estimator import ObserverDesignError
    rng = np.random.default_rng(1)
    A, B, C = random_system(rng, 4, 5)
    with pytest.raises(SecureEstimatorError, match=r'^B must be a 2-D matrix, got shape \(4,\)$'):
        SecureStateEstimator(A, B[:, 0], C, 1)
    with pytest.raises(SecureEstimatorError, match='^C contains NaN or Inf$'):
        SecureStateEstimator(A, B, np.full_like(C, np.nan), 1)
    with pytest.raises(SecureEstimatorError, match=r'each finite and >= 0, got \[1, 2\]$'):
        SecureStateEstimator(A, B, C, 1, noise_bound=[1, 2])
    with pytest.raises(ObserverDesignError, match='^process_weight must be finite and > 0, got 0'):
        ObserverDesign(process_weight=0.0)


def test_a_zero_initial_error_bound_and_the_suite_name_are_kept():
    rng = np.random.default_rng(1)
    A, B, C = random_system(rng, 4, 5)
    est = SecureStateEstimator(A, B, C, 1, initial_error_bound=0.0, suite_name='generic')
    assert est.initial_error_bound == 0.0 and est.report.suite == 'generic'


def test_suspects_can_be_named_once_the_level_two_observers_see_the_state():
    """A generic (A, C) with 3 of n = 4 rows observes the state in ceil(4 / 3) = 2 samples."""
    rng = np.random.default_rng(1)
    A, B, C = random_system(rng, 4, 5)
    est = SecureStateEstimator(A, B, C, 1)
    assert {len(P) for P in est.level2_subsets} == {3} and est.identifiable_after == 2


def test_noise_term_is_the_whole_geometric_series():
    """Scalar observer F = 0.5, L = 0.2, eta = 0.01: gamma eta = sum_j 0.5^j 0.2 0.01 = 0.004,
    the table kappa(k) = 0.5^k stopping at the first value below the cutoff 1e-13.  Cut after 3
    terms (0.0035), the geometric remainder 0.0005 * 0.5 / (1 - 0.5) restores the whole sum."""
    from spacecraft_nodes.secure_estimation.core.secure_estimator import (KAPPA_CUTOFF,
                                                                          convergence_bounds)
    kappa, rho, gamma_eta = convergence_bounds(np.array([[[0.5]]]), np.array([[[1.0]]]),
                                               np.array([[[0.2]]]), np.array([0.01]))
    assert rho == 0.5 and gamma_eta == pytest.approx(0.2 * 0.01 / (1 - 0.5), rel=1e-12)
    K = int(np.ceil(np.log(KAPPA_CUTOFF) / np.log(0.5))) + 1
    np.testing.assert_allclose(kappa, 0.5 ** np.arange(K), rtol=1e-12)
    kappa, _, gamma_eta = convergence_bounds(np.array([[[0.5]]]), np.array([[[1.0]]]),
                                             np.array([[[0.2]]]), np.array([0.01]), max_steps=3)
    assert kappa.tolist() == [1.0, 0.5, 0.25] and gamma_eta == pytest.approx(0.004, rel=1e-12)


def test_window_mode_error_bound_keeps_a_positive_round_off_floor():
    rng = np.random.default_rng(1)
    A, B, C = random_system(rng, 4, 5)
    est = WindowSecureEstimator(A, B, C, 1, relative_tolerance=0.0)
    X, Y, U = simulate(rng, A, B, C, (), steps=4)
    e = est.decide(Y, U)
    # noise-free, no relative tolerance: only the least-squares round-off floor remains, which is
    # a few hundred eps of the estimate's size
    scale = np.linalg.norm(e.x_hat_window_start)
    assert 0.0 < e.error_bound < 1e3 * np.finfo(float).eps * scale
    assert e.tolerance == pytest.approx(est.ambiguity_tolerance + e.error_bound, rel=1e-12)


def test_run_is_step_over_the_rows_and_estimates_serialise():
    rng = np.random.default_rng(2)
    A, B, C = random_system(rng, 4, 5)
    X, Y, U = simulate(rng, A, B, C, (2,), steps=60, attack_start=10)
    by_run = SecureStateEstimator(A, B, C, 1).run(Y, U)
    stepper = SecureStateEstimator(A, B, C, 1)
    by_step = [stepper.step(y, u) for y, u in zip(Y, U)]
    assert len(by_run) == 60
    for a, b in zip(by_run, by_step):
        np.testing.assert_allclose(a.x_hat, b.x_hat, rtol=1e-12, atol=1e-12)
        assert a.suspected_sensors == b.suspected_sensors
    d = by_run[-1].to_dict()
    assert d['suspected_sensors'] == [2] and d['k'] == 59 and len(d['x_hat']) == 4
    assert d['sigma_subset'] == list(by_run[-1].sigma_subset) and 2 not in d['sigma_subset']
    assert d['tolerance'] == by_run[-1].tolerance and d['margin'] == by_run[-1].margin
    # without U the inputs are zero
    free = SecureStateEstimator(A, B, C, 1).run(Y[:5])
    zero = SecureStateEstimator(A, B, C, 1).run(Y[:5], np.zeros((5, 2)))
    np.testing.assert_allclose([e.x_hat for e in free], [e.x_hat for e in zero], rtol=0, atol=0)
    with pytest.raises(SecureEstimatorError, match=r'^Y must be \(samples, 5\), got shape \(5,\)$'):
        stepper.run(Y[0])
    with pytest.raises(SecureEstimatorError, match=r'^U must be \(60, 2\), got shape \(60, 3\)$'):
        stepper.run(Y, np.zeros((60, 3)))


def test_kappa_beyond_its_table_continues_the_geometric_decay(monkeypatch):
    """With the kappa(k) table cut short (5 entries, the last still above the cutoff), the tie
    tolerance tau(k) = 2 kappa(k) e0 (no noise, no round-off, no floor) is extrapolated from the
    table's end by the largest error-pole modulus rho per sample: tau(5) = rho tau(4),
    tau(6) = rho tau(5), with one rho for both steps."""
    import spacecraft_nodes.secure_estimation.core.secure_estimator as se
    full = se.convergence_bounds
    monkeypatch.setattr(se, 'convergence_bounds', lambda *args: full(*args, max_steps=5))
    rng = np.random.default_rng(3)
    A, B, C = random_system(rng, 4, 5)
    est = SecureStateEstimator(A, B, C, 1, ambiguity_tolerance=0.0, relative_tolerance=0.0,
                               initial_error_bound=1.0)
    X, Y, U = simulate(rng, A, B, C, (), steps=8)
    tau = np.array([e.tolerance for e in est.run(Y, U)])
    rho = max(np.max(np.abs(np.linalg.eigvals(F))) for F in est._F)     # slowest error pole
    assert 0.0 < rho < 1.0 and tau[4] > 0.0
    np.testing.assert_allclose(tau[5:] / tau[4], rho ** np.arange(1, 4), rtol=1e-9)
