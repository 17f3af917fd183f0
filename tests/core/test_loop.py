"""The discrete reference loop: its plug-in points against independently derived values."""
import numpy as np
import pytest

from spacecraft_nodes.core.control import closed_loop_matrix, pd_gains
from spacecraft_nodes.core.loop import reference_tick, simulate_discrete_loop
from spacecraft_nodes.core.model import AttitudeModel
from spacecraft_nodes.core.plant import LinearPlant
from spacecraft_nodes.core.sensors import sensor_suite

MODEL = AttitudeModel()
K = pd_gains(MODEL.inertia)
X0 = np.array([0.001, -0.002, 0.0005, 0.05, -0.03, 0.02])


def _plant():
    return LinearPlant(tuple(MODEL.inertia), MODEL.sample_time_s, X0)


def test_noise_free_loop_follows_the_closed_loop_matrix():
    C = sensor_suite('nine').C
    run = simulate_discrete_loop(_plant(), C, K, 50, MODEL.sample_time_s)
    A_cl = closed_loop_matrix(MODEL.A_d, MODEL.B_d, K)     # C^+ C = I for the nine-sensor suite
    expected = [X0]
    for _ in range(49):
        expected.append(A_cl @ expected[-1])
    np.testing.assert_allclose(run.x, expected, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(run.y, run.x @ C.T, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(run.t_s, np.arange(50) * MODEL.sample_time_s)


def test_corruption_reaches_the_controller_and_the_record():
    C = sensor_suite('six').C
    bias = np.array([0.0, 0.01, 0.0, 0.0, 0.0, 0.0])
    run = simulate_discrete_loop(_plant(), C, K, 20, MODEL.sample_time_s,
                                 corrupt=lambda k, t, y: y + bias * (k >= 5))
    np.testing.assert_allclose(run.y - run.x @ C.T, np.outer(np.arange(20) >= 5, bias), atol=1e-15)
    np.testing.assert_allclose(run.u, -(run.y @ np.linalg.pinv(C).T) @ K.T, rtol=1e-12,
                               atol=1e-18)


def test_estimator_in_the_loop_hears_the_previous_command_and_monitor_the_current_one():
    C = sensor_suite('six').C
    heard, monitored = [], []

    def estimate(k, t, y, u_prev):
        heard.append(u_prev.copy())
        return np.linalg.solve(C, y)

    run = simulate_discrete_loop(_plant(), C, K, 10, MODEL.sample_time_s, estimate=estimate,
                                 monitor=lambda k, t, y, u: monitored.append(u.copy()))
    np.testing.assert_array_equal(heard[0], np.zeros(3))
    np.testing.assert_array_equal(np.array(heard[1:]), run.u[:-1])
    np.testing.assert_array_equal(np.array(monitored), run.u)


def test_the_reference_applies_from_its_tick_on():
    run = simulate_discrete_loop(_plant(), sensor_suite('six').C, K, 10, MODEL.sample_time_s,
                                 reference_by_tick={4: [0.1, 0.2, 0.3]})
    assert np.all(run.x_ref[:4] == 0)
    np.testing.assert_array_equal(run.x_ref[4:, 3:], np.tile([0.1, 0.2, 0.3], (6, 1)))
    time_s = np.arange(10) * 0.1
    assert reference_tick(time_s, 0.3) == 3 and reference_tick(time_s, 5.0) == 10


@pytest.mark.parametrize('start_s, tick', [(0.0, 0), (0.05, 1), (0.2 - 1e-12, 2)])
def test_reference_tick_is_the_first_sample_at_or_after_the_time(start_s, tick):
    assert reference_tick(np.arange(10) * 0.1, start_s) == tick
