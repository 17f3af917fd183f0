"""Stamp pairing and lost-sample policy of the secure estimator's message stream (no ROS)."""
from __future__ import annotations

import numpy as np
import pytest

from spacecraft_nodes.core.model import AttitudeModel
from spacecraft_nodes.secure_estimation.core.secure_estimator import (
    SecureEstimatorError, SecureStateEstimator, WindowSecureEstimator)
from spacecraft_nodes.secure_estimation.core.stream import SecureEstimatorStream, SlidingWindow

TS_NS = 100_000_000


def _data(suite='nine', n=80, seed=3):
    rng = np.random.default_rng(seed)
    est = SecureStateEstimator.from_suite(suite)
    model = AttitudeModel()
    x = np.radians(np.r_[0.2, -0.1, 0.3, 4.0, -2.0, 1.0])
    U = 0.01 * rng.standard_normal((n, 3))
    Y = []
    for k in range(n):
        Y.append(est.C @ x + 1e-4 * rng.standard_normal(est.n_rows))
        x = model.A_d @ x + model.B_d @ U[k]
    return est, np.array(Y), U


def test_commands_arriving_before_their_sample_do_not_change_the_result():
    est, Y, U = _data()
    ref = SecureStateEstimator.from_suite('nine')
    expected = [ref.step(Y[k], U[k - 1] if k else None) for k in range(len(Y))]
    stream = SecureEstimatorStream(est, 0.1)
    rng = np.random.default_rng(0)
    for k in range(len(Y)):
        # within tick k the command u(k) (stamped t_k) may come before or after y(k)
        if rng.random() < 0.5:
            stream.command(k * TS_NS, U[k])
            out = stream.sample(k * TS_NS, Y[k])
        else:
            out = stream.sample(k * TS_NS, Y[k])
            stream.command(k * TS_NS, U[k])
        assert out.tick == k and out.bridged == 0
        np.testing.assert_array_equal(out.estimate.x_hat, expected[k].x_hat)
        np.testing.assert_array_equal(out.estimate.pi, expected[k].pi)


def test_lost_samples_are_bridged_by_prediction_and_stale_ones_ignored():
    est, Y, U = _data()
    lost = {5, 6, 7, 30}
    ref = SecureStateEstimator.from_suite('nine')
    stream = SecureEstimatorStream(est, 0.1)
    for k in range(len(Y)):
        if k in lost:
            ref.predict(U[k - 1])
            # no command for a lost sample: the plant held u(k-1), so u(k) = u(k-1) as well
            U[k] = U[k - 1]
            continue
        want = ref.step(Y[k], U[k - 1] if k else None)
        out = stream.sample(k * TS_NS, Y[k])
        stream.command(k * TS_NS, U[k])
        assert out.bridged == (3 if k == 8 else 1 if k == 31 else 0)
        np.testing.assert_allclose(out.estimate.x_hat, want.x_hat, rtol=0, atol=1e-15)
    assert stream.sample(10 * TS_NS, Y[10]) is None      # older than the last processed sample


def test_input_delay_uses_the_command_of_the_sample_d_ticks_earlier():
    est, Y, U = _data(suite='six')
    d = 3
    ref = SecureStateEstimator.from_suite('six')
    stream = SecureEstimatorStream(est, 0.1, input_delay_ticks=d)
    for k in range(len(Y)):
        u_prev = U[k - 1 - d] if k - 1 - d >= 0 else np.zeros(3)
        want = ref.step(Y[k], u_prev if k else None)
        stream.command(k * TS_NS, U[k])
        out = stream.sample(k * TS_NS, Y[k])
        np.testing.assert_array_equal(out.estimate.x_hat, want.x_hat)
    assert len(stream._cmd_ticks) <= d + 2                # old commands are pruned


def test_bad_input_is_rejected_without_changing_the_state():
    est, Y, U = _data(suite='six')
    stream = SecureEstimatorStream(est, 0.1)
    stream.sample(0, Y[0])
    before = est.observer_estimates
    with pytest.raises(SecureEstimatorError, match='finite'):
        stream.sample(TS_NS, np.r_[Y[1][:-1], np.nan])
    with pytest.raises(SecureEstimatorError, match='6 finite'):
        stream.sample(TS_NS, Y[1][:4])
    with pytest.raises(SecureEstimatorError, match='torque command'):
        stream.command(TS_NS, [0.0, np.inf, 0.0])
    np.testing.assert_array_equal(est.observer_estimates, before)
    with pytest.raises(SecureEstimatorError, match='input_delay_ticks'):
        SecureEstimatorStream(est, 0.1, input_delay_ticks=-1)


def test_predict_needs_a_first_sample_and_propagates_open_loop():
    est = SecureStateEstimator.from_suite('six')
    with pytest.raises(SecureEstimatorError, match='first measurement'):
        est.predict()
    model = AttitudeModel()
    est.step(np.radians([0.1, 0.2, 0.3, 1.0, 2.0, 3.0]))
    X = est.observer_estimates
    u = np.array([0.01, -0.02, 0.005])
    est.predict(u)
    np.testing.assert_allclose(est.observer_estimates, X @ model.A_d.T + model.B_d @ u, atol=1e-15)
    assert est.k == 2
    with pytest.raises(SecureEstimatorError, match='finite inputs'):
        est.predict([np.nan, 0.0, 0.0])


def _window(suite='nine', T=6, **kw):
    from spacecraft_nodes.core.sensors import sensor_suite

    su, model = sensor_suite(suite), AttitudeModel()
    return WindowSecureEstimator(model.A_d, model.B_d, su.C, 1, window=T,
                                 sensor_names=su.channel_names, **kw)


def test_the_sliding_window_decides_on_the_last_T_samples_once_they_are_in():
    """Each decision is the window estimator's on y(k-T+1..k) with u(k-T)..u(k-1) between them
    (row 0 of U unused), so x_hat is the estimate at the newest sample."""
    _, Y, U = _data()
    T = 6
    ref = _window(T=T)
    stream = SecureEstimatorStream(SlidingWindow(_window(T=T)), 0.1)
    for k in range(len(Y)):
        out = stream.sample(k * TS_NS, Y[k])
        stream.command(k * TS_NS, U[k])
        if k < T - 1:
            assert out is None                           # the window is filling
            continue
        Uw = np.zeros((T, 3))
        Uw[1:] = U[k - T + 1:k]
        want = ref.decide(Y[k - T + 1:k + 1], Uw)
        assert out.tick == k and out.estimate.k == k
        np.testing.assert_array_equal(out.estimate.x_hat, want.x_hat)
        np.testing.assert_array_equal(out.estimate.pi, want.pi)
        assert out.estimate.residual_flagged == want.residual_flagged


def test_a_lost_sample_empties_the_window():
    _, Y, U = _data()
    T = 4
    stream = SecureEstimatorStream(SlidingWindow(_window(T=T)), 0.1)
    produced = []
    for k in range(30):
        if k == 10:
            continue                                     # lost on the link
        if stream.sample(k * TS_NS, Y[k]) is not None:
            produced.append(k)
        stream.command(k * TS_NS, U[k])
    # decisions from sample T-1 = 3 to 9, then T consecutive samples again: from 14 on
    assert produced == list(range(3, 10)) + list(range(14, 30))


def test_the_window_flags_a_sensor_no_state_explains_and_outlasts_it_by_T_minus_1_samples():
    _, Y, U = _data(n=40)
    Y = Y.copy()
    Y[20:25, 6] += np.radians(2.0)                      # sum_phi_theta off by 2 deg for 5 samples
    T = 6
    window = SlidingWindow(_window(T=T, noise_bound=5e-4))
    flagged = []
    for k in range(40):
        out = window.step(Y[k], U[k - 1] if k else None)
        if out is not None and out.residual_flagged:
            flagged.append((k, out.residual_flagged))
    assert flagged == [(k, (7,)) for k in range(20, 25 + T - 1)]
    with pytest.raises(SecureEstimatorError, match='9 finite measurements'):
        window.step(Y[0][:4])
