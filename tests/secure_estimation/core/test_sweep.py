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


def test_loop_result_metrics_and_figures(tmp_path, saved_figures):
    from tests.figures import lines, texts

    attack = bias_deg('angle_phi', magnitude_deg=5.0, start_s=SHORT_LOOP.attack_start_s)
    six = simulate_secure_loop('six', [attack], SHORT_LOOP)
    nine = simulate_secure_loop('nine', [attack], SHORT_LOOP)
    assert six.decoded_correct_fraction() == 0.0 and nine.decoded_correct_fraction() == 1.0
    assert six.attacked_sensors == (4,) and six.pi.shape == (300, 3) and nine.pi.shape == (300, 9)
    truth, estimate, measured = six.channel_traces(4)
    np.testing.assert_allclose(measured - truth, six.a[:, 3])
    assert nine.state_error_rms().angles_deg < 1e-6
    for result, name in ((six, 'six_roll.png'), (nine, 'nine_roll.png')):
        path = plot_secure_loop_result(result, tmp_path / name)
        assert path.stat().st_size > 0
        fig = saved_figures[path.resolve()]
        ax_pi, ax_sigma, ax_ch = fig.axes
        curves = lines(ax_pi)
        assert list(curves) == list(result.subset_labels)
        for j, label in enumerate(result.subset_labels):
            np.testing.assert_array_equal(curves[label][1], np.maximum(result.pi[:, j], 1e-12))
        t, left_out = lines(ax_sigma)[r'left out by $\sigma(k)$']
        np.testing.assert_array_equal(t, result.t_s)
        decided = ~result.ambiguous
        np.testing.assert_array_equal(left_out[decided],
                                      np.asarray(result.excluded_sensors).reshape(len(t), -1)[decided, 0])
        np.testing.assert_array_equal(lines(ax_sigma)['attacked sensor'][1], [4, 4])
        truth, estimate, measured = result.channel_traces(4)      # rad: drawn in deg
        ch = lines(ax_ch)
        np.testing.assert_allclose(ch['true state'][1], np.degrees(truth))
        np.testing.assert_allclose(ch[r'secure estimate $\hat x$'][1], np.degrees(estimate))
        np.testing.assert_allclose(ch['measurement (attacked)'][1], np.degrees(measured))
        assert texts(fig)['suptitle'] == f"suite '{result.suite}': attack on sensor(s) 4"
        assert ax_ch.get_ylabel() == 'sensor 4 angle_phi (deg)'
        after = (t >= SHORT_LOOP.attack_start_s) & decided
        # six sensors are fooled (sensor 4 is never the one left out), nine leave out sensor 4
        hits = left_out[after] == 4
        assert hits.all() if result is nine else not hits.any()


def test_sweep_figure(sweep, tmp_path, saved_figures):
    from tests.figures import lines, texts

    path = plot_sweep_result(sweep, tmp_path / 'figs' / 'sweep.png')
    assert path.stat().st_size > 0
    fig = saved_figures[path.resolve()]
    drawn = {}
    for ax in fig.axes:
        unit = ax.get_xlabel().removeprefix('bias magnitude (').removesuffix(')')
        for label, (x, y) in lines(ax).items():
            drawn[label] = (unit, x, y)
    cases = sweep.cases()
    assert len(drawn) == len(cases)
    for c in cases:
        label = c.get('label') or f"{c['suite']}: sensor {c['sensor']} ({c['channel']})"
        unit, x, y = drawn[label]
        assert unit == c['unit']
        np.testing.assert_array_equal(x, c['magnitudes'])
        np.testing.assert_allclose(y, 100 * np.asarray(c['fractions']))
    assert fig.axes[0].get_ylabel() == 'post-attack samples decoded correctly (%)'
    assert texts(fig)['suptitle'] == 'Deterministic bias sweep'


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
