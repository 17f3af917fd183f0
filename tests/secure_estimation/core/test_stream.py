"""Stamp pairing and lost-sample policy of the secure estimator's message stream (no ROS)."""
from __future__ import annotations

import numpy as np
import pytest

from spacecraft_nodes.core.model import AttitudeModel
from spacecraft_nodes.secure_estimation.core.secure_estimator import SecureEstimatorError, SecureStateEstimator
from spacecraft_nodes.secure_estimation.core.stream import SecureEstimatorStream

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
