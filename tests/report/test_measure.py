"""The report's measurements against independently derived values (spacecraft_nodes.report.measure)."""
import math

import numpy as np
import pytest

from spacecraft_nodes.report.measure import (Bench, attacker_copy, below_from_s, lc_sweep,
                                             measure)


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


def test_the_recovery_after_the_attack_is_reported_as_not_measured(bench):
    m = measure('recovery_after_attack', bench)
    assert m.value is None and 'no end' in m.detail


def test_an_unknown_measurement_names_the_known_ones(bench):
    with pytest.raises(KeyError, match='no measurement named .nope.; known: .*spectral_radius'):
        measure('nope', bench)
