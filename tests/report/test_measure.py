"""The report's measurements against independently derived values (spacecraft_nodes.report.measure)."""
import math
import re

import numpy as np
import pytest

from spacecraft_nodes.report.measure import (RECOVERY_BAND, Bench, attacker_copy, below_from_s,
                                             lc_sweep, measure, recovery_run)


@pytest.fixture
def bench(tmp_path):
    return Bench(tmp_path / 'figures', quick=True)


def test_spectral_radius_is_the_root_of_the_per_axis_determinant(bench):
    """Per axis A_cl = [[1 - Ts a, -Ts b], [Ts - Ts^2 a/2, 1 - Ts^2 b/2]] with a = 2 zeta w_n,
    b = w_n^2 (the inertia cancels); its eigenvalues are complex, so |z|^2 = det."""
    Ts, a, b = 0.1, 2 * 0.8 * 0.1, 0.1 ** 2
    tr = (1 - Ts * a) + (1 - Ts ** 2 * b / 2)
    det = (1 - Ts * a) * (1 - Ts ** 2 * b / 2) + Ts * b * (Ts - Ts ** 2 * a / 2)
    assert tr ** 2 < 4 * det
    m = measure('spectral_radius', bench)
    assert m.value == pytest.approx(math.sqrt(det), rel=1e-12)


def test_overshoot_is_close_to_the_continuous_second_order_value(bench):
    """exp(-pi zeta / sqrt(1 - zeta^2)) = 1.52 % for zeta = 0.8; the 0.1 s ZOH loop is near it."""
    expected = 100 * math.exp(-math.pi * 0.8 / math.sqrt(1 - 0.8 ** 2))
    assert measure('overshoot_pct', bench).value == pytest.approx(expected, abs=0.1)


def test_the_algebraic_claims_hold(bench):
    for name in ('zoh_equals_tustin', 'fault_matrix_full_column_rank', 'uio_collapses'):
        assert measure(name, bench).value is True, name
    assert measure('observable_subsets_six', bench).value == [[1, 4, 5, 6], [2, 4, 5, 6],
                                                              [3, 4, 5, 6]]
    assert measure('observable_pairs_six', bench).value == 0
    assert measure('nine_sensor_observable_subsets', bench).value == math.comb(9, 7)


def test_the_lc_threshold_is_alpha_over_seven_and_the_attack_setpoint_r_a_over_k_p(bench):
    assert measure('lc_threshold', bench).value == pytest.approx(15.6 / 7)
    # r_a = 1 N m over K_p = w_n^2 I_y = 0.01 * 12
    assert measure('attack_setpoint_deg', bench).value == pytest.approx(math.degrees(1 / 0.12))


def test_below_from_s_is_the_first_time_after_which_the_error_stays_below():
    t = np.arange(6) * 0.1
    assert below_from_s(t, [1, 0.5, 1e-3, 0.5, 1e-3, 0], 1e-2) == pytest.approx(0.4)
    assert below_from_s(t, np.zeros(6), 1e-2) == 0.0
    assert math.isnan(below_from_s(t, [0, 0, 0, 0, 0, 1], 1e-2))


def test_pecora_carroll_synchronises_above_the_threshold_for_every_lc():
    d = lc_sweep((0.0, 3.0, 8.0), duration_s=1.5)
    assert d['threshold'] == pytest.approx(15.6 / 7)
    pc = d['pecora_carroll']
    assert np.all(np.isfinite(pc['sync_from_s'][1:]))
    assert np.all(pc['final_error'][1:] < 1e-2)
    # the conditional Lyapunov exponent falls by one per unit of lc (lambda = -lc - alpha <1+g'>)
    assert np.diff(d['lyapunov']) == pytest.approx(-np.diff(d['lc']))


def test_the_attackers_copy_starts_at_r_a_and_settles_to_zero():
    """u_a = -K x_a + r_a with x_a(0) = 0 starts at r_a; x_a' = (A - B K) x_a + B r_a is the
    stable closed loop, whose equilibrium has K x_a = r_a, so u_a -> 0."""
    t, u_a = attacker_copy(80.0, 1e-2)
    assert u_a[0] == pytest.approx([0.0, 1.0, 0.0])
    assert abs(u_a[-1, 1]) < 1e-2
    envelope = np.abs(u_a[t > 40.0, 1]).max()
    assert envelope < np.abs(u_a[(t > 10.0) & (t < 40.0), 1]).max()


@pytest.fixture(scope='module')
def recovery():
    """A short stoppable attack: 0.2 s from 3 s, run on to 4 s (recorded every 10 ms)."""
    return recovery_run(3.0, 3.2, 4.0, record_every=10)


def _independent_loop():
    """``A_c`` (A_c^2 = 0), ``B_c``, ``C = I``, ``K = [2 zeta w_n I, w_n^2 I]`` and
    ``L = A_c - diag(-5, -5, -5, -4, -4, -4)`` (so ``A_c - L C`` has the shipped observer poles)."""
    from spacecraft_nodes.core.model import NOMINAL_INERTIA_KG_M2, continuous_model

    A, B, _ = continuous_model()
    assert np.abs(A @ A).max() == 0.0
    inertia, zeta, w_n = np.array(NOMINAL_INERTIA_KG_M2), 0.8, 0.1
    K = np.hstack([np.diag(2 * zeta * w_n * inertia), np.diag(w_n ** 2 * inertia)])
    L = A - np.diag([-5.0] * 3 + [-4.0] * 3)
    return A, B, np.eye(6), K, L


def test_after_the_end_the_loop_follows_the_closed_form_sampled_recursion(recovery):
    """With A_c nilpotent the held-input map over T is Phi = I + A T, Gamma = (T I + T^2/2 A) B,
    Gamma_L = (T I + T^2/2 A) L; the deviation from the un-attacked run obeys z+ = M z."""
    A, B, C, K, L = _independent_loop()
    T = 1e-3
    G = T * np.eye(6) + T ** 2 / 2 * A
    Phi = np.eye(6) + A * T
    M = np.block([[Phi, -G @ B @ K], [G @ L @ C, Phi - G @ B @ K - G @ L @ C]])
    M10 = np.linalg.matrix_power(M, 10)
    k = recovery['k_end']
    for name in ('encoded', 'classical'):
        dz = recovery[name]['dz']
        pred = [dz[k]]
        for _ in range(len(dz) - k - 1):
            pred.append(M10 @ pred[-1])
        # float64 rounding over 800 link periods of a 0.08 rad deviation: ~1e-11, 1e-9 bounds it
        np.testing.assert_allclose(dz[k:], np.array(pred), rtol=0,
                                   atol=1e-9 * recovery[name]['peak_rad'])


def test_the_mask_hides_the_deviation_until_the_end_and_the_observer_then_closes_the_gap(recovery):
    t, r = recovery['t'], recovery['classical']
    during = (t >= 3.0 - 1e-9) & (t < 3.2 - 1e-9)
    # perfectly stealthy: the estimate does not move while the plant is pushed off
    assert np.abs(r['dtheta_hat'][during]).max() < 1e-12
    # dtheta(0.2 s) ~ r_a / I_yy * (0.2 s)^2 / 2 = 1/12 * 0.02 = 1.7e-3 rad (the copy barely reacts)
    assert r['at_end_rad'] == pytest.approx(1.0 / 12.0 * 0.2 ** 2 / 2, rel=0.05)
    gap = r['observer_gap_rad']
    k = recovery['k_end']
    assert gap[k] == pytest.approx(abs(r['at_end_rad']))
    # slowest observer pole 4 rad/s: after 0.8 s the gap is below e^{-4 * 0.8} = 4 % (+ margin)
    assert gap[-1] < 0.1 * gap[k]


def test_the_recovery_time_is_that_of_the_continuous_closed_loop(recovery):
    """The continuous observer-based loop z' = [[A, -BK], [LC, A - BK - LC]] z from the deviation
    at the end: its time back within 2 % of the peak.  The held innovation shifts the observer
    poles by O(lambda T) = 0.4 %, and the grid is 0.05 s, so the two agree within 0.25 s."""
    from scipy.linalg import expm

    A, B, C, K, L = _independent_loop()
    A_cl = np.block([[A, -B @ K], [L @ C, A - B @ K - L @ C]])
    ts = np.arange(0.0, 120.0, 0.05)
    step = expm(A_cl * 0.05)
    for name in ('encoded', 'classical'):
        r = recovery[name]
        z = [r['dz'][recovery['k_end']]]
        for _ in range(len(ts) - 1):
            z.append(step @ z[-1])
        theta = np.array(z)[:, 4]
        peak = max(np.abs(r['dtheta']).max(), np.abs(theta).max())
        expected = below_from_s(ts, np.abs(theta), RECOVERY_BAND * peak)
        assert 30.0 < expected < 80.0                     # of the order of the 38 s settling
        assert r['recovered_after_s'] == pytest.approx(expected, abs=0.25)


def test_the_uio_runs_start_from_the_known_initial_state(tmp_path):
    """Seed 4 of uio_angle_sensor_bias: with the first-sample fit its dead-reckoned angle drifts
    (1.41 sigma); from the scenario's known initial state it stays at the noise floor."""
    m = measure('uio_all_scenarios', Bench(tmp_path, quick=True, seeds=(4,)))
    assert m.value is True and 'known initial state' in m.detail
    ratio = float(re.search(r'uio_angle_sensor_bias angle_phi: .*?RMSE ([0-9.]+)\.\.', m.detail)[1])
    assert 0.9 <= ratio <= 1.1


def test_an_unknown_measurement_names_the_known_ones(bench):
    with pytest.raises(KeyError, match='no measurement named .nope.; known: .*spectral_radius'):
        measure('nope', bench)
