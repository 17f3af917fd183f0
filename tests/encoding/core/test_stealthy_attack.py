"""Lemma-1 attacker: schedule, self-stabilising copy, exact cancellation on the sampled link."""
import numpy as np
import pytest

from spacecraft_nodes.core.control import pd_gains
from spacecraft_nodes.core.model import NOMINAL_INERTIA_KG_M2, continuous_model
from spacecraft_nodes.encoding.core.stealthy_attack import (
    AttackError, StealthyAttacker, StealthyAttackParameters, attack_setpoint_rad, linear_rhs)
from spacecraft_nodes.core.integrators import rk4_advance

A, B, C = continuous_model()
K = pd_gains(NOMINAL_INERTIA_KG_M2)


def test_parameters_and_target_axis():
    p = StealthyAttackParameters(r_a_n_m=2.0, target_axis='roll', start_time_s=1.0)
    assert np.array_equal(p.r_a_vector(), [2.0, 0.0, 0.0])
    assert StealthyAttackParameters(target_axis=2).axis_index == 2
    # the report's set-point r_a / K_p (pitch K_p = 0.1^2 * 12 = 0.12)
    assert attack_setpoint_rad(StealthyAttackParameters(r_a_n_m=6.0), K) == pytest.approx(50.0)


@pytest.mark.parametrize('kwargs, message', [
    (dict(r_a_n_m=np.inf), 'r_a must be finite'), (dict(start_time_s=-1.0), 'start time must be finite and >= 0'),
    (dict(target_axis='sideways'), "unknown target axis 'sideways'"),
    (dict(target_axis=3), 'target axis index must be 0, 1 or 2')])
def test_bad_parameters_raise(kwargs, message):
    with pytest.raises(AttackError, match=message):
        StealthyAttackParameters(**kwargs)


def test_silent_before_start_then_u_a_equals_r_a_and_y_a_zero_at_injection():
    att = StealthyAttacker(StealthyAttackParameters(r_a_n_m=1.0, start_time_s=0.5), A, B, C, K)
    T = 0.01
    for n in range(50):
        u_a, y_a = att.inject(n * T)
        assert not np.any(u_a) and not np.any(y_a)
        att.advance(n * T, T)
    assert not np.any(att.x_a)
    u_a, y_a = att.inject(0.5)           # x_a(t_s) = 0
    assert np.array_equal(u_a, [0.0, 1.0, 0.0]) and not np.any(y_a)


def test_copy_self_stabilises_to_the_setpoint_and_u_a_vanishes():
    p = StealthyAttackParameters(r_a_n_m=1.0, target_axis='pitch', start_time_s=0.0)
    att = StealthyAttacker(p, A, B, C, K)
    T = 0.01
    for n in range(15000):               # 150 s, the copy's closed loop is e^{-0.08 t}
        att.inject(n * T)
        att.advance(n * T, T)
    u_a, y_a = att.inject(150.0)
    assert att.x_a[4] == pytest.approx(attack_setpoint_rad(p, K), rel=1e-3)   # 8.33 rad
    assert np.max(np.abs(u_a)) < 1e-3 * p.r_a_n_m
    assert np.allclose(y_a, -att.x_a)


def test_perfect_stealth_on_the_sampled_link():
    """The plant deviation caused by the held u_a equals x_a, so C x + y_a == C x_nominal."""
    p = StealthyAttackParameters(r_a_n_m=1.0, target_axis='yaw', start_time_s=0.0)
    att = StealthyAttacker(p, A, B, C, K)
    x_dev = np.zeros(6)                  # the plant's response to u_a alone (linearity)
    T = 1e-3
    worst = 0.0
    for n in range(3000):
        u_a, y_a = att.inject(n * T)
        worst = max(worst, float(np.max(np.abs(C @ x_dev + y_a))))
        x_dev = rk4_advance(linear_rhs, n * T, x_dev, T, 4, A, B, u_a)   # plant sub-steps
        att.advance(n * T, T)
    assert np.max(np.abs(x_dev)) > 1e-3          # the attitude is driven off
    # and the measurement does not show it, to rounding of the deviation itself
    assert worst < 1e-13 * np.max(np.abs(x_dev))


def test_batched_attackers():
    params = [StealthyAttackParameters(r_a_n_m=v, target_axis=a, start_time_s=s)
              for v, a, s in ((1.0, 'roll', 0.0), (2.0, 'pitch', 0.1), (0.0, 'yaw', 0.0))]
    att = StealthyAttacker(params, A, B, C, K)
    u_a, y_a = att.inject(0.0)
    assert np.array_equal(u_a, [[1.0, 0, 0], [0, 0, 0], [0, 0, 0]])
    assert y_a.shape == (3, 6)


def test_bad_gain_shape_raises():
    with pytest.raises(AttackError, match=r'K must have shape \(3, 6\), got \(6, 3\)'):
        StealthyAttacker(StealthyAttackParameters(), A, B, C, K.T)


def test_attack_stops_at_its_end_and_the_copy_restarts_from_zero():
    """Active on t_s <= t < t_e: from t_e on u_a = y_a = 0 and x_a = 0."""
    p = StealthyAttackParameters(r_a_n_m=1.0, start_time_s=0.1, end_time_s=0.3)
    att = StealthyAttacker(p, A, B, C, K)
    T = 0.01
    active = []
    for n in range(50):
        u_a, y_a = att.inject(n * T)
        active.append(bool(att.is_active(n * T)))
        if n * T >= 0.3 - 1e-12:
            assert not np.any(u_a) and not np.any(y_a) and not np.any(att.x_a)
        att.advance(n * T, T)
    assert active == [10 <= n < 30 for n in range(50)]
    # moving the window on (as a live restart does) begins again at x_a = 0, u_a = r_a
    att.start_time_s, att.end_time_s = np.float64(0.6), np.float64(np.inf)
    u_a, _ = att.inject(0.6)
    assert np.array_equal(u_a, [0.0, 1.0, 0.0])


@pytest.mark.parametrize('end', [0.5, 0.2, np.inf, np.nan])
def test_end_not_after_the_start_raises(end):
    with pytest.raises(AttackError, match=r'attack end time must be finite and after the start \(0.5 s\)'):
        StealthyAttackParameters(start_time_s=0.5, end_time_s=end)
