"""Deterministic bias sweep, SSE metrics and figures."""
import json
import math

import numpy as np
import pytest

from spacecraft_nodes.secure_estimation.core.sensor_attacks import bias_deg
from spacecraft_nodes.secure_estimation.core.metrics import (
    SSEMetricsError, decoded_correct_fraction, state_error_rms)
from spacecraft_nodes.secure_estimation.core.sweep import (
    SecureLoopConfig, SSEBiasSweepConfig, SweepCase, SweepError, default_sweep_cases,
    simulate_secure_loop, sweep_sse_bias)
from spacecraft_nodes.secure_estimation.plots import plot_secure_loop_result, plot_sweep_result

SHORT_LOOP = SecureLoopConfig(duration_s=30.0, attack_start_s=15.0)


@pytest.fixture(scope='module')
def sweep():
    cases = default_sweep_cases(rate_magnitudes_deg_s=(0.05, 10.0),
                                angle_magnitudes_deg=(0.5, 90.0))
    return sweep_sse_bias(SSEBiasSweepConfig(loop=SHORT_LOOP, cases=cases))


def _rows(sweep, suite, sensor):
    return [r for r in sweep.rows if r.suite == suite and r.sensor == sensor]


def test_rate_gyro_attacks_decode_correctly_on_six_sensors(sweep):
    for sensor in (1, 2, 3):
        rows = _rows(sweep, 'six', sensor)
        assert [r.magnitude for r in rows] == [0.05, 10.0] and rows[0].unit == 'deg/s'
        assert all(r.decoded_correct_fraction == 1.0 and r.decoded_correctly for r in rows)
        assert all(r.angle_error_rms_deg < 1e-6 and r.rate_error_rms_deg_s < 1e-6 for r in rows)


def test_roll_angle_attack_decodes_wrongly_with_six_and_x_hat_follows_it(sweep):
    rows = _rows(sweep, 'six', 4)
    assert all(r.decoded_correct_fraction == 0.0 and not r.decoded_correctly for r in rows)
    for r in rows:      # the estimate on the roll channel is off by about the bias itself
        assert r.channel_error_rms == pytest.approx(r.magnitude, rel=0.05)


@pytest.mark.parametrize('suite, sensor', [('nine', 4), ('nine', 7), ('compact', 1)])
def test_roll_and_summation_attacks_decode_correctly_with_redundancy(sweep, suite, sensor):
    rows = _rows(sweep, suite, sensor)
    assert [r.magnitude for r in rows] == [0.5, 90.0] and rows[0].unit == 'deg'
    assert all(r.decoded_correct_fraction == 1.0 for r in rows)
    assert all(r.channel_error_rms < 1e-6 for r in rows)


def test_sweep_agrees_with_the_observability_analysis(sweep):
    assert all(r.decoded_correctly == r.predicted_isolable for r in sweep.rows)


def test_sweep_table_and_json(sweep):
    text = sweep.table_text()
    assert 'six      sensor 4 (angle_phi): 0/2 correct for 0.5-90 deg -> decoded wrongly' in text
    assert 'nine     sensor 4 (angle_phi): 2/2 correct' in text
    data = json.loads(sweep.to_json())
    assert len(data['rows']) == len(sweep.rows) == 14
    assert data['loop']['design']['decay_radius'] == 0.9
    cases = sweep.cases()
    assert {(c['suite'], c['sensor']) for c in cases} == {
        ('six', 1), ('six', 2), ('six', 3), ('six', 4), ('nine', 4), ('nine', 7), ('compact', 1)}


def test_sweep_rejects_unknown_channel():
    cfg = SSEBiasSweepConfig(loop=SHORT_LOOP, cases=(SweepCase('six', 'sum_phi_theta', (1.0,)),))
    with pytest.raises(SweepError, match="unknown sensor channel 'sum_phi_theta'"):
        sweep_sse_bias(cfg)
    with pytest.raises(SweepError, match='attack_start_s'):
        SecureLoopConfig(duration_s=10.0, attack_start_s=20.0)


def test_loop_result_metrics_and_figures(tmp_path):
    attack = bias_deg('angle_phi', magnitude_deg=5.0, start_s=SHORT_LOOP.attack_start_s)
    six = simulate_secure_loop('six', [attack], SHORT_LOOP)
    nine = simulate_secure_loop('nine', [attack], SHORT_LOOP)
    assert six.decoded_correct_fraction() == 0.0 and nine.decoded_correct_fraction() == 1.0
    assert six.attacked_sensors == (4,) and six.pi.shape == (300, 3) and nine.pi.shape == (300, 9)
    truth, estimate, measured = six.channel_traces(4)
    np.testing.assert_allclose(measured - truth, six.a[:, 3])
    assert nine.state_error_rms().angles_deg < 1e-6
    paths = [plot_secure_loop_result(six, tmp_path / 'six_roll.png'),
             plot_secure_loop_result(nine, tmp_path / 'nine_roll.png')]
    for p in paths:
        assert p.exists() and p.stat().st_size > 10_000


def test_sweep_figure(sweep, tmp_path):
    path = plot_sweep_result(sweep, tmp_path / 'figs' / 'sweep.png')
    assert path.exists() and path.stat().st_size > 10_000


# ---------------------------------------------------------------------- metrics on plain arrays
def test_decoded_correct_fraction_from_subsets_and_masks():
    t = np.arange(6) * 1.0
    subsets = [(1, 2, 3), (1, 2, 3), (2, 3), (1, 3), (2, 3), (1, 2)]
    assert decoded_correct_fraction(t, subsets, 1, attack_start_s=2.0) == 0.5
    mask = np.array([[i in s for i in (1, 2, 3)] for s in subsets])
    assert decoded_correct_fraction(t, mask, [1], 2.0) == 0.5
    assert decoded_correct_fraction(t, subsets, (1, 2), 2.0, attack_end_s=5.0) == 0.0
    with pytest.raises(SSEMetricsError, match='no sample lies in the attack window'):
        decoded_correct_fraction(t, subsets, 1, 10.0)
    with pytest.raises(SSEMetricsError, match='5 trusted subsets for 6 sample times'):
        decoded_correct_fraction(t, subsets[:5], 1, 0.0)
    with pytest.raises(SSEMetricsError, match='outside 1..3'):
        decoded_correct_fraction(t, mask, 4, 0.0)


def test_state_error_rms_is_in_degrees():
    t = np.arange(4) * 0.1
    x = np.zeros((4, 6))
    x_hat = np.zeros((4, 6))
    x_hat[:, 3] = math.radians(2.0)                 # 2 deg roll error
    x_hat[:, 0] = math.radians(0.3)                 # 0.3 deg/s roll-rate error
    err = state_error_rms(t, x, x_hat)
    assert err.per_state['phi'] == pytest.approx(2.0)
    assert err.per_state['p'] == pytest.approx(0.3)
    assert err.angles_deg == pytest.approx(2.0 / math.sqrt(3))
    assert err.to_dict()['units'] == {'rates': 'deg/s', 'angles': 'deg'}
    assert state_error_rms(t, x, x_hat, start_s=0.15).samples == 2
    with pytest.raises(SSEMetricsError, match='must both be'):
        state_error_rms(t, x, x_hat[:, :5])
    with pytest.raises(SSEMetricsError, match='finite'):
        state_error_rms(t, x, np.full((4, 6), np.nan))
