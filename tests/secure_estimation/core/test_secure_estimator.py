"""Secure state estimator (Chong-Wakaiki-Hespanha): decoding behaviour, batched == loop, gains, errors."""
import numpy as np
import pytest

from spacecraft_nodes.core.control import pd_gains
from spacecraft_nodes.core.model import AttitudeModel
from spacecraft_nodes.secure_estimation.core.secure_estimator import (
    LoopSecureStateEstimator, ObserverDesign, ObserverDesignError, SecureEstimatorError,
    SecureStateEstimator)
from spacecraft_nodes.secure_estimation.core.sensor_attacks import (
    BiasAttack, RampAttack, SensorAttackSchedule, SinusoidAttack)
from spacecraft_nodes.core.sensors import sensor_suite

MODEL = AttitudeModel()
K_PD = pd_gains(MODEL.inertia)
ATTACK_START_S = 15.0
DURATION_S = 40.0
X0 = np.radians([0.2, -0.1, 0.3, 5.0, -3.0, 2.0])
STATE_TOL = 1e-9            # rad, rad/s: "x_hat stays on the true state" in a noise-free run


@pytest.fixture(scope='module')
def estimators():
    return {name: SecureStateEstimator.from_suite(name) for name in ('six', 'nine', 'compact')}


def closed_loop(est, suite, attacks, duration_s=DURATION_S):
    """Noise-free loop u = -K x_hat; returns post-attack (x, x_hat, sigma, suspected, a)."""
    schedule = SensorAttackSchedule(attacks, suite)
    est.reset(X0)
    x, u_prev = X0.copy(), np.zeros(3)
    out = []
    for k in range(int(duration_s / MODEL.sample_time_s)):
        t = k * MODEL.sample_time_s
        y, a = schedule.apply(t, suite.C @ x)
        e = est.step(y, u_prev)
        if t >= ATTACK_START_S:
            out.append((x.copy(), e.x_hat, e.sigma_subset, e.suspected_sensors, a))
        u_prev = -K_PD @ e.x_hat
        x = MODEL.A_d @ x + MODEL.B_d @ u_prev
    X, XH, sig, sus, A = zip(*out)
    return np.array(X), np.array(XH), sig, sus, np.array(A)


@pytest.mark.parametrize('sensor', [1, 2, 3])
def test_six_rate_gyro_attack_isolated_and_estimate_on_truth(estimators, sensor):
    suite = sensor_suite('six')
    attack = BiasAttack(channels=(sensor,), start_s=ATTACK_START_S, magnitude=np.radians(1.0))
    X, XH, sig, sus, _ = closed_loop(estimators['six'], suite, [attack])
    assert all(sensor not in s for s in sig)
    assert all(s == (sensor,) for s in sus)
    assert np.max(np.abs(XH - X)) < STATE_TOL


@pytest.mark.parametrize('sensor', [4, 5, 6])
def test_six_angle_attack_fools_decoder_and_estimate_follows_attack(estimators, sensor):
    suite = sensor_suite('six')
    bias = np.radians(5.0)
    attack = BiasAttack(channels=(sensor,), start_s=ATTACK_START_S, magnitude=bias)
    X, XH, sig, sus, _ = closed_loop(estimators['six'], suite, [attack])
    assert all(sensor in s for s in sig)                 # no candidate can drop an angle sensor
    assert all(sensor not in s for s in sus)             # ... so it is never suspected
    err = XH[-1] - X[-1]
    assert err[sensor - 1] == pytest.approx(bias, rel=1e-3)   # x_hat follows the attack
    assert np.max(np.abs(np.delete(err, sensor - 1))) < 1e-6
    # ... and the controller, trusting it, steers the real attitude away from the set-point
    assert X[-1, sensor - 1] < -0.5 * bias


@pytest.mark.parametrize('name, sensor', [('nine', 4), ('nine', 7), ('nine', 1),
                                          ('compact', 1), ('compact', 5)])
def test_one_fault_observable_suites_reject_the_attack(estimators, name, sensor):
    suite = sensor_suite(name)
    unit_scale = np.radians(5.0)
    attack = BiasAttack(channels=(sensor,), start_s=ATTACK_START_S, magnitude=unit_scale)
    X, XH, sig, sus, _ = closed_loop(estimators[name], suite, [attack])
    assert all(sensor not in s for s in sig)
    assert all(s == (sensor,) for s in sus)
    assert np.max(np.abs(XH - X)) < STATE_TOL


def test_ramp_and_sinusoid_attacks_are_rejected_by_nine(estimators):
    suite = sensor_suite('nine')
    for attack in (RampAttack(channels=('angle_theta',), start_s=ATTACK_START_S,
                              magnitude=np.radians(0.5)),
                   SinusoidAttack(channels=('sum_theta_psi',), start_s=ATTACK_START_S,
                                  magnitude=np.radians(3.0), frequency_hz=0.05, phase_rad=0.3)):
        X, XH, sig, _, a = closed_loop(estimators['nine'], suite, [attack])
        attacked = suite.index(attack.channels[0]) + 1
        nonzero = a[:, attacked - 1] != 0.0           # the ramp is exactly zero at its onset
        assert nonzero.sum() >= len(sig) - 1
        assert all(attacked not in s for s, on in zip(sig, nonzero) if on)
        assert np.max(np.abs(XH - X)) < STATE_TOL


@pytest.mark.parametrize('name', ['six', 'nine', 'compact'])
def test_batched_equals_per_observer_loop(name):
    suite = sensor_suite(name)
    fast = SecureStateEstimator.from_suite(suite)
    slow = LoopSecureStateEstimator.from_suite(suite)
    rng = np.random.default_rng(7)
    x = X0.copy()
    for k in range(120):
        y = suite.C @ x + (np.radians(2.0) * (k >= 40)) * np.eye(suite.size)[3]
        u = 0.01 * rng.standard_normal(3)
        a, b = fast.step(y, u), slow.step(y, u)
        np.testing.assert_allclose(a.x_hat, b.x_hat, rtol=0, atol=1e-12)
        np.testing.assert_allclose(a.pi, b.pi, rtol=0, atol=1e-12)
        assert a.sigma_subset == b.sigma_subset and a.suspected_sensors == b.suspected_sensors
        x = MODEL.A_d @ x + MODEL.B_d @ u
    np.testing.assert_allclose(fast.observer_estimates, slow.observer_estimates, atol=1e-12)


def test_bank_structure_six(estimators):
    est = estimators['six']
    assert est.subsets == ((2, 3, 4, 5, 6), (1, 3, 4, 5, 6), (1, 2, 4, 5, 6))
    assert est.excluded == ((1,), (2,), (3,))
    assert est.level2_subsets == ((1, 4, 5, 6), (2, 4, 5, 6), (3, 4, 5, 6))
    assert est.subset_labels == ('excl. 1', 'excl. 2', 'excl. 3')
    assert est.n_observers == 6 and not est.report.theorem1_holds
    nine = estimators['nine']
    assert len(nine.subsets) == 9 and len(nine.level2_subsets) == 36 and nine.report.theorem1_holds


def test_every_observer_is_schur_within_the_design_radius(estimators):
    for est in estimators.values():
        assert all(spec.spectral_radius < est.design.decay_radius for spec in est.observers)
    fast = SecureStateEstimator.from_suite('compact', design=ObserverDesign(decay_radius=0.5))
    assert max(spec.spectral_radius for spec in fast.observers) < 0.5


def test_observers_share_initial_estimate_and_first_step_ignores_u(estimators):
    est = estimators['nine']
    x0 = np.arange(6) * 0.01
    est.reset(x0)
    assert np.all(est.observer_estimates == x0)
    y = sensor_suite('nine').C @ x0
    a = est.step(y, u=np.ones(3)).x_hat
    est.reset(x0)
    b = est.step(y).x_hat
    np.testing.assert_array_equal(a, b)
    np.testing.assert_allclose(a, x0, atol=1e-15)      # consistent data leaves x_hat(0) alone


def test_noise_free_tie_is_ambiguous_and_suspects_nobody(estimators):
    est = estimators['nine']
    C = sensor_suite('nine').C
    est.reset(X0)
    e = est.step(C @ X0)
    assert e.ambiguous and e.suspected_sensors == ()
    assert e.sigma_index == 0                              # ties: the first subset in order


def test_two_attacks_on_a_generic_system():
    """M = 2, n = 2: one axis with five mixed angle+rate sensors; any N and M work."""
    Ts, inertia = 0.1, 10.0
    A = np.array([[1.0, 0.0], [Ts, 1.0]])
    B = np.array([[Ts / inertia], [0.5 * Ts**2 / inertia]])
    C = np.array([[0.0, 1.0], [0.5, 1.0], [-0.5, 1.0], [1.0, 1.0], [2.0, 1.0]])
    est = SecureStateEstimator(A, B, C, attacks=2)
    assert est.report.theorem1_holds
    assert len(est.subsets) == 10 and len(est.level2_subsets) == 5
    x = np.array([0.01, 0.1])
    for k in range(200):
        y = C @ x + (k >= 50) * np.array([0.0, 0.3, 0.0, -0.2, 0.0])
        e = est.step(y)
        if k >= 50:
            assert set(e.suspected_sensors) == {2, 4}
            np.testing.assert_allclose(e.x_hat, x, atol=1e-9)
        x = A @ x


def test_infeasible_budget_raises_a_readable_error():
    with pytest.raises(SecureEstimatorError, match='cannot be built for M = 2'):
        SecureStateEstimator.from_suite('six', attacks=2)


@pytest.mark.parametrize('y, u, message', [
    (np.zeros(5), None, 'must hold 9 measurements'),
    (np.r_[np.zeros(8), np.nan], None, 'NaN or Inf at rows \\[8\\]'),
    (np.zeros(9), np.zeros(2), 'u must be 3 finite inputs'),
    (np.zeros(9), np.array([0.0, np.inf, 0.0]), 'u must be 3 finite inputs'),
])
def test_bad_measurements_are_rejected(estimators, y, u, message):
    est = estimators['nine']
    est.reset()
    with pytest.raises(SecureEstimatorError, match=message):
        est.step(y, u)


def test_bad_construction_arguments():
    with pytest.raises(SecureEstimatorError, match='B must have 6 rows'):
        SecureStateEstimator(MODEL.A_d, np.zeros((5, 3)), np.eye(6))
    with pytest.raises(SecureEstimatorError, match='C must have 6 columns'):
        SecureStateEstimator(MODEL.A_d, MODEL.B_d, np.eye(5))
    with pytest.raises(SecureEstimatorError, match='x_hat0 must be 6 finite numbers'):
        SecureStateEstimator(MODEL.A_d, MODEL.B_d, np.eye(6), x_hat0=np.zeros(3))
    with pytest.raises(ObserverDesignError, match='decay_radius'):
        ObserverDesign(decay_radius=1.5)
