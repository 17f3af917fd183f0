"""Unknown-input observer: the general design, its collapse, the closed-loop pitfall and
the layer's figures measured in a pure-numpy closed loop (spacecraft_nodes.fault_diagnosis.core.uio)."""
import math

import numpy as np
import pytest

from spacecraft_nodes.core.control import closed_loop_matrix, pd_gains
from spacecraft_nodes.core.detector import Detector
from spacecraft_nodes.fault_diagnosis.core.metrics import score_faults
from spacecraft_nodes.fault_diagnosis.core.faults import FaultSchedule
from spacecraft_nodes.core.model import AttitudeModel, spectral_radius
from spacecraft_nodes.fault_diagnosis.core.robustness import simulate_closed_loop
from spacecraft_nodes.core.sensors import sensor_suite
from spacecraft_nodes.fault_diagnosis.core.uio import (KnownInputKalman, UIOError, UnknownInputObserver,
                                       channel_noise_sigma, design_uio, minimal_delay, run_uio,
                                       sensor_fault_matrices, window_matrices)

MODEL = AttitudeModel()
A, B, C = MODEL.A_d, MODEL.B_d, MODEL.C
K = pd_gains(MODEL.inertia)
A_CL = closed_loop_matrix(A, B, K)
SIX = sensor_suite('six')
SIGMA = channel_noise_sigma(SIX)
SIGMA_DEG = np.degrees(SIGMA)
DEG = math.pi / 180
BIAS_Q = 0.3 * DEG


# ---------------------------------------------------------------- the general design

def test_window_matrices_stack_outputs_over_the_window():
    B_f = B[:, [1]]
    D_f = np.zeros((6, 1))
    O_2, J_2 = window_matrices(A, B_f, C, D_f, 2)
    np.testing.assert_allclose(O_2, np.vstack([C, C @ A, C @ A @ A]))
    assert J_2.shape == (18, 3)
    np.testing.assert_allclose(J_2[6:12, 0:1], C @ B_f)
    np.testing.assert_allclose(J_2[12:18, 0:1], C @ A @ B_f)
    np.testing.assert_allclose(J_2[12:18, 1:2], C @ B_f)
    assert not J_2[0:6].any() and not J_2[6:12, 1:].any()


def test_minimal_delay_is_zero_for_sensor_faults_and_one_for_an_actuator_fault():
    B_f, D_f = sensor_fault_matrices(6, 6, [1, 4])
    assert minimal_delay(A, B_f, C, D_f) == 0
    assert minimal_delay(A, B[:, [1]], C, np.zeros((6, 1))) == 1
    with pytest.raises(UIOError, match='cannot be reconstructed'):
        minimal_delay(np.zeros((1, 1)), [[1.0]], [[0.0]], [[0.0]])


def test_the_design_collapses_to_the_simulator_and_to_A_cl_for_this_plant():
    """L = 0 (D_f full column rank), S = 0 (B_f = 0), N empty so F = G N = 0 for any G, E = A."""
    B_f, D_f = sensor_fault_matrices(6, 6, range(6))
    design = design_uio(A, C, B_f, D_f, B)
    assert design.L == 0
    np.testing.assert_array_equal(design.S, 0.0)
    assert design.N.shape == (0, 6) and design.G.shape == (6, 0)
    np.testing.assert_array_equal(design.F, 0.0)
    np.testing.assert_allclose(design.E, A)
    assert design.is_collapsed
    # fed by its own estimate, u = -K x_hat, the observer is x_hat(k+1) = A_cl x_hat(k)
    np.testing.assert_allclose(design.E - B @ K, A_CL)
    assert spectral_radius(A_CL) == pytest.approx(0.992, abs=5e-4)
    with pytest.raises(UIOError, match='no free gain'):
        design_uio(A, C, B_f, D_f, B, poles=[0.5] * 6)


def test_the_collapse_is_exact_when_the_loop_is_fed_by_the_estimate():
    """x_hat(k+1) = A_cl x_hat(k) reproduces x exactly and a_hat = y - x_hat is the fault."""
    B_f, D_f = sensor_fault_matrices(6, 6, range(6))
    design = design_uio(A, C, B_f, D_f, B)
    x_ref = np.r_[0, 0, 0, 2, -1, 3] * DEG
    x0 = np.r_[0.01, -0.02, 0.0, 1.0, 0.5, -0.3] * DEG
    x, x_hat, x_cl = x0.copy(), x0.copy(), x0.copy()
    fault = np.zeros(6)
    a_err, x_err, cl_err = [], [], []
    for k in range(1500):
        if k == 400:
            fault[[1, 4]] = [BIAS_Q, 0.5 * DEG]
        y = C @ x + fault
        u = -K @ (x_hat - x_ref)
        x_next_hat = design.step(x_hat, y[None, :], u[None, :])
        a_err.append(design.reconstruct(x_hat, x_next_hat, y, u) - fault)
        x_cl = A_CL @ x_cl + B @ K @ x_ref
        x, x_hat = A @ x + B @ u, x_next_hat
        x_err.append(x_hat - x)
        cl_err.append(x_cl - x_hat)
    for err in (a_err, x_err, cl_err):
        assert np.abs(err).max() < 1e-12


def closed_loop_noise_free(n, fault_at, fault):
    """The graph's loop: the PD law on the (faulty) measurement, u = -K y."""
    x = np.zeros(6)
    X, Y, U = [], [], []
    for k in range(n):
        y = C @ x + (fault if k >= fault_at else 0.0)
        u = -K @ y
        X.append(x), Y.append(y), U.append(u)
        x = A @ x + B @ u
    return np.array(X), np.array(Y), np.array(U)


def test_pitfall_A_cl_simulator_mis_isolates_in_the_graph_loop_but_known_input_is_exact():
    fault = np.zeros(6)
    fault[1] = BIAS_Q
    X, Y, U = closed_loop_noise_free(3000, 400, fault)
    # the PD law rotates the craft by -(2 zeta / w_n) b = -16 b
    assert X[-1, 4] == pytest.approx(-16.0 * BIAS_Q, rel=1e-3)
    # the report's observer x_hat(k+1) = A_cl x_hat(k): sees a pitch-ANGLE "fault"
    x_cl = np.zeros(6)
    r_cl = []
    for y in Y:
        r_cl.append(y - C @ x_cl)
        x_cl = A_CL @ x_cl
    detector = Detector.from_noise(SIGMA, channel_names=SIX.channel_names)
    alarms = {e.channel_name for k, r in enumerate(r_cl) for e in detector.update(k * 0.1, r)}
    assert 'angle_theta' in alarms and np.abs(np.array(r_cl)[:, 4]).max() > 100 * 4 * SIGMA[4]
    # the same design fed with the known torque command: a_hat is the bias, exactly
    design = design_uio(A, C, *sensor_fault_matrices(6, 6, range(6)), B)
    x_hat = np.zeros(6)
    a_hat = []
    for y, u in zip(Y, U):
        x_next = design.step(x_hat, y[None, :], u[None, :])
        a_hat.append(design.reconstruct(x_hat, x_next, y, u))
        x_hat = x_next
    expected = np.where(np.arange(len(Y))[:, None] >= 400, fault, 0.0)
    np.testing.assert_allclose(a_hat, expected, atol=1e-12)


def test_a_partial_hypothesis_leaves_a_free_gain_that_stays_decoupled():
    """D_f = e_gyro_q: N keeps the other five channels, G places E, F D_f = 0, a_hat exact."""
    B_f, D_f = sensor_fault_matrices(6, 6, [1])
    design = design_uio(A, C, B_f, D_f, B, poles=np.linspace(0.5, 0.7, 6))
    assert design.N.shape == (5, 6)
    np.testing.assert_allclose(design.F @ D_f, 0.0, atol=1e-12)
    assert spectral_radius(design.E) < 0.71
    fault = np.zeros(6)
    fault[1] = BIAS_Q
    X, Y, U = closed_loop_noise_free(1000, 400, fault)
    x_hat = np.r_[0.1, -0.1, 0.1, 1.0, -1.0, 2.0] * DEG  # wrong start: the error decays
    for k, (y, u) in enumerate(zip(Y, U)):
        x_next = design.step(x_hat, y[None, :], u[None, :])
        a_hat = design.reconstruct(x_hat, x_next, y, u)
        x_hat = x_next
    np.testing.assert_allclose(x_hat, A @ X[-1] + B @ U[-1], atol=1e-12)
    assert a_hat[0] == pytest.approx(BIAS_Q, abs=1e-12)


def test_an_actuator_fault_needs_a_window_of_one_and_is_reconstructed_one_sample_late():
    B_f, D_f = B[:, [1]], np.zeros((6, 1))
    design = design_uio(A, C, B_f, D_f, B, poles=np.linspace(0.2, 0.4, 6))
    assert design.L == 1
    assert spectral_radius(design.E) < 0.41
    rng = np.random.default_rng(0)
    x = np.zeros(6)
    x_hat = np.full(6, 1e-3)
    X, Y, U, F = [], [], [], []
    for k in range(300):
        f = 0.02 * math.sin(0.05 * k) if k > 50 else 0.0
        u = 0.01 * rng.standard_normal(3)
        X.append(x), Y.append(C @ x), U.append(u), F.append(f)
        x = A @ x + B @ u + B_f[:, 0] * f
    estimates = []
    for k in range(299):
        x_next = design.step(x_hat, np.array(Y[k:k + 2]), np.array(U[k:k + 2]))
        estimates.append(design.reconstruct(x_hat, x_next, Y[k], U[k])[0])
        x_hat = x_next
    np.testing.assert_allclose(x_hat, X[299], atol=1e-9)
    np.testing.assert_allclose(estimates[200:], F[200:299], atol=1e-9)


def test_design_rejects_inseparable_faults_and_conflicting_gains():
    D_f = np.zeros((6, 2))
    D_f[1] = 1.0  # two unknown inputs on the same channel
    with pytest.raises(UIOError, match='full column rank'):
        design_uio(A, C, np.zeros((6, 2)), D_f, B)
    B_f, D_f = sensor_fault_matrices(6, 6, [1])
    with pytest.raises(UIOError, match='either G or poles'):
        design_uio(A, C, B_f, D_f, B, poles=[0.5] * 6, G=np.zeros((6, 5)))
    with pytest.raises(UIOError, match='distinct'):
        sensor_fault_matrices(6, 6, [1, 1])
    with pytest.raises(UIOError, match='non-finite'):
        design_uio(A * np.nan, C, B_f, D_f)


# ---------------------------------------------------------------- the runtime observer

def test_first_measurement_initialises_without_being_counted_twice():
    kf = KnownInputKalman(MODEL, C, SIGMA)
    y0 = np.r_[1, 2, 3, 4, 5, 6] * 1e-3
    r, s = kf.innovation(y0)
    np.testing.assert_allclose(r, 0.0, atol=1e-15)
    np.testing.assert_allclose(s, np.sqrt(2) * SIGMA)
    assert not kf.update().any()
    np.testing.assert_allclose(np.diag(kf.P), SIGMA**2)


def test_runtime_rejects_bad_input():
    uio = UnknownInputObserver()
    with pytest.raises(UIOError, match='shape'):
        uio.step(np.zeros(5), np.zeros(3))
    with pytest.raises(UIOError, match='torques'):
        uio.step(np.zeros(6), np.array([0, np.nan, 0]))
    with pytest.raises(UIOError, match='infinite'):
        uio.step(np.r_[np.inf, np.zeros(5)], np.zeros(3))
    with pytest.raises(UIOError, match='noise_sigma'):
        UnknownInputObserver(noise_sigma=np.zeros(6))
    with pytest.raises(UIOError, match='both'):
        UnknownInputObserver(x0=np.zeros(6))


def schedule(*faults):
    return FaultSchedule.from_specs(
        [dict(kind='bias', channel=c, start_s=40.0, magnitude_deg=m) for c, m in faults], SIX)


def scenario(*faults, duration_s=120.0, seed=0, **kw):
    run = simulate_closed_loop(duration_s, schedule=schedule(*faults), seed=seed, **kw)
    return run, score_faults(run.time_s, run.a_true, run.a_hat, run.events, noise_sigma=SIGMA)


@pytest.fixture(scope='module')
def scenario_1():
    return scenario(('gyro_q', 0.3))


@pytest.fixture(scope='module')
def scenario_2():
    return scenario(('angle_phi', 0.5))


@pytest.fixture(scope='module')
def scenario_3():
    return scenario(('gyro_r', 0.3), ('angle_theta', 0.5))


def assert_at_noise_floor(score, channel):
    s = score[channel]
    ratio = s.reconstruction_rmse / SIGMA_DEG[s.channel]
    assert s.reconstruction_delay_samples is not None and s.reconstruction_delay_samples <= 2
    assert abs(ratio - 1.0) <= 0.10, f'{channel}: RMSE {s.reconstruction_rmse:.4f} = {ratio:.3f} sigma'
    assert s.isolated and s.detection_delay_s <= 0.2 + 1e-9


def test_scenario_1_pitch_gyro_bias_locks_at_the_noise_floor_and_is_isolated(scenario_1):
    run, score = scenario_1
    assert_at_noise_floor(score, 'gyro_q')
    assert score['gyro_q'].unit == 'deg/s'
    assert score.false_alarms == 0
    assert {e.channel_name for e in run.events} == {'gyro_q'}
    # the loop turns the bias into a real rotation, which the estimate follows
    assert np.degrees(run.x[-1, 4]) == pytest.approx(-16 * 0.3, abs=0.1)
    assert np.degrees(np.abs(run.x_hat[-1, 4] - run.x[-1, 4])) < 0.01


def test_scenario_2_angle_sensor_bias(scenario_2):
    run, score = scenario_2
    assert_at_noise_floor(score, 'angle_phi')
    assert score['angle_phi'].unit == 'deg'
    assert score.false_alarms == 0
    assert {e.channel_name for e in run.events} == {'angle_phi'}


def test_scenario_3_yaw_gyro_and_pitch_angle_at_once(scenario_3):
    run, score = scenario_3
    for channel in ('gyro_r', 'angle_theta'):
        assert_at_noise_floor(score, channel)
    assert score.false_alarms == 0
    assert {e.channel_name for e in run.events} == {'gyro_r', 'angle_theta'}


def test_ten_fault_free_minutes_raise_no_alarm():
    run = simulate_closed_loop(600.0, seed=1)
    assert run.time_s.size == 6000
    assert run.events == ()
    assert not run.hypothesis.any()
    # the residual is white noise at the sensor level
    np.testing.assert_allclose(np.std(run.residual[100:], axis=0), SIGMA, rtol=0.05)


def test_with_the_known_initial_state_the_angle_reconstruction_does_not_drift():
    """From the first measurement the rate is known to ~4e-5 deg/s at 40 s, so an angle fault's
    reconstruction drifts ~0.35 sigma per 80 s; a known initial state removes the drift."""
    run, score = scenario(('angle_theta', 0.5), duration_s=300.0, seed=11, uio_x0=np.zeros(6),
                          uio_x0_sigma=1e-12)
    assert score['angle_theta'].reconstruction_rmse / SIGMA_DEG[4] == pytest.approx(1.0, abs=0.05)
    assert score.false_alarms == 0
    np.testing.assert_allclose(run.x_hat_nominal, run.x, atol=1e-12)


def test_offline_evaluation_reproduces_the_online_run(scenario_3):
    run, _ = scenario_3
    offline = run_uio(run.time_s, run.y, run.u)
    np.testing.assert_array_equal(offline.a_hat, run.a_hat)
    np.testing.assert_array_equal(offline.residual, run.residual)
    np.testing.assert_array_equal(offline.x_hat, run.x_hat)
    assert offline.events == run.events
    np.testing.assert_allclose(offline.thresholds, 4 * SIGMA)


def test_effectiveness_prior_puts_the_worst_inertia_error_at_two_sigma():
    """eta = -delta / (1 + delta) is largest at delta = -d: d / (1 - d); sigma = half of it."""
    from spacecraft_nodes.fault_diagnosis.core.uio import UIOParameters, effectiveness_sigma_for

    assert effectiveness_sigma_for(0.6) == pytest.approx(0.75, rel=1e-12)
    assert effectiveness_sigma_for(0.2) == pytest.approx(0.5 * 0.2 / 0.8, rel=1e-12)
    assert effectiveness_sigma_for(0.0) == 0.0
    assert effectiveness_sigma_for() == pytest.approx(0.75, rel=1e-12)
    assert UIOParameters().effectiveness_sigma == pytest.approx(0.75, rel=1e-12)
    for bad in (1.0, -0.1, 1.5):
        with pytest.raises(UIOError, match=r'^inertia uncertainty must be in \[0, 1\), got '):
            effectiveness_sigma_for(bad)


def test_design_checks_name_the_matrix_and_the_channel_range():
    with pytest.raises(UIOError, match=r'^faulty channels must be in 0\.\.5, got \[6\]$'):
        sensor_fault_matrices(6, 6, [6])
    B_f, D_f = sensor_fault_matrices(6, 6, [1])
    with pytest.raises(UIOError, match='^B_f has non-finite entries$'):
        design_uio(A, C, np.full_like(B_f, np.nan), D_f, B)
    from spacecraft_nodes.fault_diagnosis.core.uio import UIOParameters
    with pytest.raises(UIOError, match='^outlier_gate_sigma must be finite and > 0, got 0.0$'):
        UIOParameters(outlier_gate_sigma=0.0)


def test_minimal_delay_searches_up_to_and_including_max_delay():
    # the actuator fault needs L = 1: found with max_delay = 1, impossible with max_delay = 0
    assert minimal_delay(A, B[:, [1]], C, np.zeros((6, 1)), max_delay=1) == 1
    with pytest.raises(UIOError, match=r'window L <= 0'):
        minimal_delay(A, B[:, [1]], C, np.zeros((6, 1)), max_delay=0)


def test_x0_sigma_sets_the_first_innovation_spread():
    """With x0 known to sigma_0, the first innovation has std sqrt(diag(C sigma_0^2 C^T) + R)."""
    sigma0 = 0.1
    kf = KnownInputKalman(MODEL, C, SIGMA, x0=np.zeros(6), x0_sigma=sigma0)
    _, s = kf.innovation(np.zeros(6))
    np.testing.assert_allclose(s, np.sqrt(np.diag(C @ C.T) * sigma0**2 + SIGMA**2), rtol=1e-12)


def test_the_observer_runs_on_its_own_clock_and_reports_the_effectiveness_estimate():
    uio = UnknownInputObserver()
    first = uio.step(np.zeros(6), np.zeros(3))             # no t_s: sample k at k * Ts
    assert np.asarray(first.eta_hat).shape == (3,) and not np.any(first.eta_hat)
    uio.step(np.zeros(6), np.zeros(3))
    assert uio.k == 2


def test_a_channel_under_a_fault_hypothesis_does_not_enter_the_update():
    """Once the detector holds channel 1 faulty, y_1 no longer moves the estimate."""
    def observer():
        return UnknownInputObserver(x0=np.zeros(6), x0_sigma=1e-6)

    a, b = observer(), observer()
    y_fault = np.zeros(6)
    y_fault[1] = 1.0                                       # far beyond mu and the outlier gate
    for k in range(5):
        a.step(y_fault, np.zeros(3), k * MODEL.sample_time_s)
        b.step(y_fault, np.zeros(3), k * MODEL.sample_time_s)
    assert a.detector.active.tolist() == [False, True, False, False, False, False]
    y_a, y_b = np.zeros(6), np.zeros(6)
    y_b[1] = 2 * SIGMA[1]                                  # inside the gate: used if not excluded
    a.step(y_a, np.zeros(3), 5 * MODEL.sample_time_s)
    b.step(y_b, np.zeros(3), 5 * MODEL.sample_time_s)
    np.testing.assert_allclose(a.robust.x_hat, b.robust.x_hat, rtol=0, atol=1e-18)
    np.testing.assert_allclose(a.nominal.x_hat, b.nominal.x_hat, rtol=0, atol=1e-18)


def test_offline_evaluation_uses_the_given_noise_sigma():
    from spacecraft_nodes.core.detector import thresholds_from_noise
    from spacecraft_nodes.fault_diagnosis.core.uio import UIOParameters
    sigma = 3.0 * SIGMA
    p = UIOParameters().detector
    run = run_uio(np.arange(3) * MODEL.sample_time_s, np.zeros((3, 6)), np.zeros((3, 3)),
                  noise_sigma=sigma)
    np.testing.assert_allclose(run.thresholds, thresholds_from_noise(sigma, p.k_sigma, p.floor))
    assert run.eta_hat.shape == (3, 3)
