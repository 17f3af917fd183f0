import numpy as np
import pytest

from spacecraft_nodes.core.link import LinkDirection
from spacecraft_nodes.core.loop import simulate_loop
from spacecraft_nodes.core.model import ModelError
from spacecraft_nodes.core.noise import SensorNoise, channel_sigmas
from spacecraft_nodes.core.plant import LinearPlant, NonlinearPlant, make_plant
from spacecraft_nodes.core.rng import stream
from spacecraft_nodes.core.sensors import sensor_suite
from spacecraft_nodes.core.step_metrics import step_metrics
from spacecraft_nodes.scenario import load_scenario, node_parameters


def test_linear_plant_is_the_exact_double_integrator():
    """Under a held torque: rate(Ts) = rate + Ts u / I, angle(Ts) = angle + Ts rate + Ts^2 u / (2 I)."""
    J = np.array([10.0, 12.0, 2.0])
    x0 = np.array([0.01, -0.02, 0.03, 0.1, 0.2, -0.3])
    p = LinearPlant(tuple(J), 0.1, x0)
    u = np.array([0.1, -0.2, 0.05])
    expected = np.concatenate([x0[:3] + 0.1 * u / J, x0[3:] + 0.1 * x0[:3] + 0.01 * u / (2 * J)])
    np.testing.assert_allclose(p.step(u), expected, rtol=1e-14, atol=1e-17)
    np.testing.assert_allclose(p.x, expected, rtol=1e-14, atol=1e-17)


def test_nonlinear_plant_matches_linear_near_rest_and_shows_gyroscopic_coupling():
    u = np.array([0.01, 0.0, 0.0])
    lin, nl = make_plant('linear', (10, 12, 2)), make_plant('nonlinear', (10, 12, 2), substeps=20)
    for _ in range(10):
        lin.step(u), nl.step(u)
    np.testing.assert_allclose(nl.x, lin.x, atol=1e-12)  # single-axis motion: no cross product
    # spinning about two axes at once couples into the third (Euler's gyroscopic term)
    x0 = [0.2, 0.0, 0.3, 0, 0, 0]
    lin, nl = make_plant('linear', (10, 12, 2), x0=x0), make_plant('nonlinear', (10, 12, 2), x0=x0)
    for _ in range(10):
        lin.step(np.zeros(3)), nl.step(np.zeros(3))
    assert lin.x[1] == 0.0
    expected_q_dot = (2 - 10) * 0.2 * 0.3 / 12  # Iy q' = (Iz - Ix) p r
    assert nl.x[1] == pytest.approx(expected_q_dot * 1.0, rel=0.05)


def test_nonlinear_plant_conserves_angular_momentum_torque_free():
    nl = NonlinearPlant((10.0, 12.0, 2.0), 0.1, [0.3, 0.2, 0.5, 0, 0, 0], substeps=20)
    J = np.array([10.0, 12.0, 2.0])
    h0 = np.linalg.norm(J * nl.x[:3])
    for _ in range(100):
        nl.step(np.zeros(3))
    assert np.linalg.norm(J * nl.x[:3]) == pytest.approx(h0, rel=1e-6)


@pytest.mark.parametrize('u', [[1, 2], [np.nan, 0, 0]])
def test_plant_rejects_bad_torque(u):
    with pytest.raises(ModelError, match='torque'):
        make_plant('linear', (10, 12, 2)).step(u)


def test_unknown_plant_model():
    with pytest.raises(ModelError, match='unknown plant model'):
        make_plant('quantum', (10, 12, 2))


def test_streams_are_reproducible_and_independent():
    a1 = stream(7, 'plant/sensor_noise').standard_normal(5)
    a2 = stream(7, 'plant/sensor_noise').standard_normal(5)
    b = stream(7, 'network/uplink').standard_normal(5)
    c = stream(8, 'plant/sensor_noise').standard_normal(5)
    np.testing.assert_array_equal(a1, a2)
    assert not np.allclose(a1, b) and not np.allclose(a1, c)


def test_noise_sigma_per_channel():
    suite = sensor_suite('nine')
    sig = channel_sigmas(suite, 1e-3, 2e-4)
    assert np.allclose(sig[:3], 1e-3) and np.allclose(sig[3:], 2e-4)
    n = SensorNoise(sig, stream(1, 'x'))
    samples = np.array([n.sample() for _ in range(20000)])
    np.testing.assert_allclose(samples.std(axis=0), sig, rtol=0.03)
    assert not SensorNoise(sig, stream(1, 'x'), enabled=False).sample().any()


def test_link_delay_and_drop_statistics():
    link = LinkDirection(delay_ticks=2)
    out = []
    for k in range(6):
        link.offer(k, k)
        out.append(link.release(k))
    assert out == [[], [], [0], [1], [2], [3]]
    lossy = LinkDirection(0, 0.3, stream(3, 'network/uplink'))
    for k in range(20000):
        lossy.offer(k, k)
        lossy.release(k)
    assert lossy.stats.dropped / lossy.stats.offered == pytest.approx(0.3, abs=0.01)
    with pytest.raises(ValueError, match='drop_probability'):
        LinkDirection(0, 1.5)


def test_step_metrics_on_known_second_order_response():
    t = np.linspace(0, 100, 1001)
    y = 1 - np.exp(-0.1 * t)
    m = step_metrics(t, y, 1.0, 0.0)
    assert m.overshoot_pct == 0.0
    assert m.settling_s == pytest.approx(-np.log(0.02) / 0.1, abs=0.1)


def test_core_loop_reproduces_the_reported_step_response():
    s = load_scenario('step_response')
    params = node_parameters(s)
    res = simulate_loop(params['plant'], params['controller'], s.n_ticks, s.sample_time_s,
                        {0: np.deg2rad([10.0, 10.0, 10.0])})
    for axis in range(3):
        m = step_metrics(res.t_s, np.rad2deg(res.x[:, 3 + axis]), 10.0, 0.0)
        assert m.overshoot_pct == pytest.approx(1.5, abs=0.2)
        assert 37.0 <= m.settling_s <= 39.0
    # the same response from the per-axis recursion, written out by hand: with e = angle - ref,
    # u / I = -(2 zeta w_n) rate - w_n^2 e, rate += Ts u / I, e += Ts rate + Ts^2 u / (2 I)
    Ts, a, b = 0.1, 2 * 0.8 * 0.1, 0.1**2
    rate, e = 0.0, -np.deg2rad(10.0)
    angle = np.empty(s.n_ticks)
    for k in range(s.n_ticks):
        angle[k] = e + np.deg2rad(10.0)
        acc = -a * rate - b * e
        rate, e = rate + Ts * acc, e + Ts * rate + Ts**2 * acc / 2
    for axis in range(3):
        np.testing.assert_allclose(res.x[:, 3 + axis], angle, rtol=1e-9, atol=1e-12)
