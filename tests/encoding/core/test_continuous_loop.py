"""The continuous-time encoding layer: zero cost, stealth without encoding, detection with it."""
from dataclasses import replace

import numpy as np
import pytest

from spacecraft_nodes.encoding.core.chua import ChuaError
from spacecraft_nodes.core.detector import CalibratedThreshold
from spacecraft_nodes.encoding.core.continuous_loop import (
    AttitudePlant, ContinuousLoopConfig,
    LoopConfigError, ObserverPD, simulate_batch,
    simulate_continuous_loop)
from spacecraft_nodes.core.control import diagonal_observer_gain, pd_gains
from spacecraft_nodes.encoding.core.metrics import (
    detection_delay_s, relative_trajectory_difference, residual_floor, residual_jump_decades)
from spacecraft_nodes.core.integrators import IntegratorError, rk4_advance, rk4_advance_affine, rk4_step
from spacecraft_nodes.core.model import NOMINAL_INERTIA_KG_M2, continuous_model
from spacecraft_nodes.encoding.core.stealthy_attack import StealthyAttackParameters

T_ATTACK = 1.8
PITCH = 4          # theta in x = [p, q, r, phi, theta, psi]
ROLL = 3


def short_config(**kw) -> ContinuousLoopConfig:
    """Encoding from 1.5 s (sync is exact by ~1.4 s), detector armed at 1.7 s, 2.2 s horizon."""
    base = dict(duration_s=2.2, encoding_start_s=1.5,
                detector=CalibratedThreshold(calibration_window_s=0.2))
    base.update(kw)
    return ContinuousLoopConfig(**base)


def _tamper(t, xi):
    return xi + 0.05 if t >= 1.9 else xi


@pytest.fixture(scope='module')
def runs():
    base = short_config()
    pitch = StealthyAttackParameters(r_a_n_m=1.0, target_axis='pitch', start_time_s=T_ATTACK)
    roll = replace(pitch, target_axis='roll')
    members = {
        'off': replace(base, encoding_enabled=False),
        'on': base,
        'off_pitch': replace(base, encoding_enabled=False, attack=pitch),
        'on_pitch': replace(base, attack=pitch),
        'on_roll': replace(base, attack=roll),
        'off_roll': replace(base, encoding_enabled=False, attack=roll),
        'on_tampered_sync': replace(base, sync_tamper=_tamper),
    }
    result = simulate_batch(list(members.values()))
    return {name: result.member(i) for i, name in enumerate(members)}


def test_sync_below_1e_2_by_0_3_s_in_the_loop(runs):
    r = runs['on']
    err = np.abs(r.xi - r.xi_hat)
    assert np.max(err[(r.t >= 0.3) & (r.t < 0.35)]) < 1e-2
    assert np.max(err[(r.t >= 1.0) & (r.t < 1.05)]) < 1e-10


def test_zero_performance_cost_without_attack(runs):
    off, on = runs['off'], runs['on']
    assert relative_trajectory_difference(on.x, off.x) < 1e-9
    assert relative_trajectory_difference(on.x_hat, off.x_hat) < 1e-9
    # the encoding really is on: the transmitted torque differs from the command
    active = on.t >= on.encoding_start_s
    assert np.max(np.abs(on.u_tx[active] - on.u_cmd[active])) > 1e-2 * np.max(np.abs(on.u_cmd))
    assert np.array_equal(off.u_tx, off.u_cmd)
    assert not on.alarm.any() and not off.alarm.any()
    assert on.encoder_guard_count == 0 and on.decoder_guard_count == 0


def test_encoding_before_sync_would_cost_performance():
    """Why the encoding waits for sync: started at t = 0 the runs differ far beyond 1e-9."""
    cfg = short_config(duration_s=0.5, encoding_start_s=0.0)
    r = simulate_batch([replace(cfg, encoding_enabled=False), cfg])
    assert relative_trajectory_difference(r.x[:, 1], r.x[:, 0]) > 1e-7


def test_unencoded_stealthy_attack_is_invisible_but_drives_the_attitude(runs):
    r, ref = runs['off_pitch'], runs['off']
    post = r.t >= T_ATTACK
    floor = residual_floor(r.t, r.residual, T_ATTACK, pre_window_s=0.1, y=r.y)
    assert np.max(r.residual[post]) < 1e3 * floor          # stays at the float64 floor
    assert np.max(r.residual[post]) < r.mu
    assert not r.alarm.any() and np.isnan(r.alarm_time_s)
    deviation = abs(r.x[-1, PITCH] - ref.x[-1, PITCH])
    assert deviation > 3e-3                                 # ~0.5 r_a/I t^2 after 0.4 s
    assert abs(r.x_hat[-1, PITCH] - ref.x_hat[-1, PITCH]) < 1e-12   # perfectly deceived


def test_encoded_stealthy_attack_is_detected_at_injection(runs):
    r, ref = runs['on_pitch'], runs['on']
    k = np.searchsorted(r.t, T_ATTACK)
    assert np.max(r.residual[:k]) < r.mu                    # quiet before the injection
    # one link period after the injection the residual is many decades above mu
    assert r.residual[k + 1] > 1e4 * r.mu
    jump = residual_jump_decades(r.t, r.residual, T_ATTACK, pre_window_s=0.1,
                                 post_window_s=0.4, y=r.y)
    assert jump > 10
    delay = detection_delay_s(r.t, r.alarm, T_ATTACK)
    assert delay is not None and delay <= 0.05
    assert delay == pytest.approx(r.alarm_time_s - T_ATTACK)
    assert r.alarm[-1]                                      # latched
    # the deceived estimate stays put while the true attitude drifts
    true_dev = abs(r.x[-1, PITCH] - ref.x[-1, PITCH])
    est_dev = abs(r.x_hat[-1, PITCH] - ref.x_hat[-1, PITCH])
    assert true_dev > 3e-3 and est_dev < 0.2 * true_dev


def test_roll_angle_attack_is_detected_only_with_encoding(runs):
    on, off, ref = runs['on_roll'], runs['off_roll'], runs['on']
    assert detection_delay_s(on.t, on.alarm, T_ATTACK) <= 0.05
    assert not off.alarm.any()
    assert abs(off.x[-1, ROLL] - ref.x[-1, ROLL]) > 1e-3


def test_tampering_with_the_sync_signal_is_detected(runs):
    r = runs['on_tampered_sync']
    assert r.alarm.any() and r.alarm_time_s <= 1.9 + 0.05




def test_observer_at_truth_is_an_exact_fixed_point_and_converges_otherwise():
    A, B, C = continuous_model()
    K = pd_gains(NOMINAL_INERTIA_KG_M2)
    L = diagonal_observer_gain(A, C)
    x0 = np.array([0.01, 0.0, -0.02, 0.1, -0.05, 0.03])
    plant = AttitudePlant(A, B, C, x0, 4)
    exact = ObserverPD(A, B, C, K, L, x0, 4)
    wrong = ObserverPD(A, B, C, K, L, np.zeros(6), 4)
    T = 1e-3
    for n in range(2000):
        y = plant.measure()
        u, r_exact = exact.sample(y)
        _, r_wrong = wrong.sample(y)
        plant.hold(u)
        assert r_exact == 0.0
        for comp in (plant, exact, wrong):
            comp.advance(n * T, T)
    assert np.array_equal(exact.x_hat, plant.x)
    assert np.max(np.abs(wrong.x_hat - plant.x)) < 1e-3 * np.max(np.abs(x0))  # e^{-4 * 2} ~ 3e-4


def test_single_run_api_shapes():
    r = simulate_continuous_loop(short_config(duration_s=0.05))
    assert r.t.shape == (51,) and r.x.shape == (51, 6) and r.residual.shape == (51,)
    assert r.xi.shape == r.xi_hat.shape == (51,)
    assert np.isnan(r.attack_start_s) and not r.batched


def test_config_validation():
    pitch = StealthyAttackParameters(start_time_s=1.6)
    with pytest.raises(LoopConfigError, match='before the detector'):
        short_config(attack=pitch)
    short_config(attack=pitch, detector=CalibratedThreshold(mu=1e-8))    # fixed mu: allowed
    with pytest.raises(ChuaError, match='does not resolve the Chua circuit'):
        short_config(n_substeps=1)
    with pytest.raises(LoopConfigError, match='link rate must be finite and > 0'):
        short_config(link_rate_hz=0.0)
    with pytest.raises(LoopConfigError, match='differs'):
        simulate_batch([short_config(), short_config(lc=10.0)])


def test_rk4_is_fourth_order_and_exact_for_the_double_integrator():
    f = lambda t, x: -x  # noqa: E731
    errs = [abs(rk4_advance(f, 0.0, 1.0, 1.0, n) - np.exp(-1.0)) for n in (10, 20)]
    assert errs[0] / errs[1] == pytest.approx(16.0, rel=0.05)
    # x'' = u (held): exact in one step of any length
    A, B, _ = continuous_model()
    u = np.array([0.5, -1.0, 2.0])
    x1 = rk4_step(lambda t, x: A @ x + B @ u, 0.0, np.zeros(6), 3.0)
    assert np.allclose(x1[3:], 0.5 * (B[:3] @ u) * 9.0, rtol=1e-14)
    batch = rk4_step(lambda t, x: -x, 0.0, np.ones((4, 2)), 0.1)
    assert batch.shape == (4, 2)
    with pytest.raises(IntegratorError, match='n_substeps must be a positive integer'):
        rk4_advance(f, 0.0, 1.0, 1.0, 0)


def test_the_affine_rk4_is_rk4_of_the_linear_right_hand_side_with_held_terms():
    """rk4_advance_affine(A.T, x, T, n, u B^T, nu L^T) against rk4_advance of
    x' = (x A^T + u B^T) + nu L^T evaluated at every stage: one RK4 map (agreement to rounding, on
    one state and on a batch), exact for the held-torque double integrator, same errors."""
    rng = np.random.default_rng(5)
    A, B, C = continuous_model()
    L = rng.normal(size=(6, 3))
    dense = rng.normal(size=(6, 6))
    for shape, A in (((), A), ((4,), A), ((), dense), ((3,), dense)):
        x = rng.normal(size=shape + (6,))
        u, nu = rng.normal(size=shape + (3,)), rng.normal(size=shape + (3,))
        want = rk4_advance(lambda t, z: (z @ A.T + u @ B.T) + nu @ L.T, 0.0, x, 1e-3, 4)
        got = rk4_advance_affine(A.T, x, 1e-3, 4, u @ B.T, nu @ L.T)
        assert got.shape == x.shape
        np.testing.assert_allclose(got, want, rtol=1e-14, atol=1e-16)
        np.testing.assert_allclose(rk4_advance_affine(A.T, x, 0.2, 3, u @ B.T),
                                   rk4_advance(lambda t, z: z @ A.T + u @ B.T, 0.0, x, 0.2, 3),
                                   rtol=1e-14, atol=1e-16)
    A, B, C = continuous_model()
    u = np.array([0.5, -1.0, 2.0])
    x1 = rk4_advance_affine(A.T, np.zeros(6), 3.0, 1, u @ B.T)
    assert np.allclose(x1[3:], 0.5 * (B[:3] @ u) * 9.0, rtol=1e-14)
    np.testing.assert_array_equal(rk4_advance_affine(A.T, x1, 0.0, 2), x1)   # a zero-length step
    with pytest.raises(IntegratorError, match='n_substeps must be a positive integer'):
        rk4_advance_affine(A.T, x1, 1.0, 0)
    with pytest.raises(IntegratorError, match='duration must be finite'):
        rk4_advance_affine(A.T, x1, float('nan'), 1)
