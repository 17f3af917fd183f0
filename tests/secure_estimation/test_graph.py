"""Secure state estimation through the node graph, judged from the bag's analysis.

The five shipped scenarios run in-process, shortened to 60 s (the attack starts at 40 s, as in the
report; 20 s after the onset are ample: the decoder decides within a sample and the estimate
error settles within a few seconds).
"""
from __future__ import annotations

import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter

from spacecraft_nodes.analysis import analyze, format_text
from spacecraft_nodes.secure_estimation.analysis import secure_estimation_metrics
from spacecraft_nodes.bag import RunData, Series, read_bag
from spacecraft_nodes.secure_estimation.core.secure_estimator import SecureStateEstimator
from spacecraft_nodes.secure_estimation.core.sweep import SecureLoopConfig, SSEBiasSweepConfig, SweepCase, sweep_sse_bias
from spacecraft_nodes.run.orchestrator import run_scenario
from spacecraft_nodes.scenario import load_scenario

SHORT = ['duration_s=60']


def _run(tmp_path, name, overrides=(), in_process=True):
    s = load_scenario(name, SHORT + list(overrides))
    res = run_scenario(s, tmp_path / name, in_process=in_process, log=lambda m: None)
    assert res.ok, res.error
    assert res.ticks == s.n_ticks
    return res


@pytest.fixture(scope='module')
def docs(tmp_path_factory):
    root = tmp_path_factory.mktemp('sse')
    out = {}
    for name in ('sse_rate_gyro_attack', 'sse_roll_angle_attack', 'sse9_roll_angle_attack',
                 'sse9_summation_attack', 'sse_compact_roll_angle_attack'):
        res = _run(root, name)
        out[name] = analyze(res.bag_dir)
        out[name]['_bag'] = res.bag_dir
    return out


def _attacked(doc, sensor):
    """The section names the attacked sensor, and its attack RMS is the RMS of the recorded
    ground truth (/network/attack_truth) on that sensor over the attack, in deg or deg/s."""
    sec = doc['secure_estimation']
    assert sec['attack_truth_recorded'] is True
    assert sec['attacked_sensors'] == [sensor]
    assert sec['attack_start_s'] == pytest.approx(40.0)
    assert sec['attack_end_s'] == pytest.approx(60.0)
    assert sec['attack_samples'] == 201
    (ch,) = sec['attacked_channel_errors']
    truth = read_bag(doc['_bag']).get('/network/attack_truth')
    a = np.degrees(truth.values[:, sensor - 1])
    during = (truth.stamp_s >= 40.0 - 1e-9) & (truth.stamp_s <= 60.0 + 1e-9)
    assert ch['sensor'] == sensor and np.count_nonzero(a) == 201
    assert ch['attack_rms'] == pytest.approx(np.sqrt(np.mean(a[during]**2)), rel=1e-9)
    return ch


def _rejected(doc, sensor):
    sec = doc['secure_estimation']
    ch = _attacked(doc, sensor)
    assert sec['decoded_correct_fraction'] >= 0.99 and sec['decoded_correctly'] is True
    assert sec['isolation_delay_s'] is not None and sec['isolation_delay_s'] <= 0.5
    assert sec['suspected_fraction_post_attack'] == {str(sensor): pytest.approx(1.0, abs=0.01)}
    # x_hat stays on the true state: errors at the sensor-noise level (0.05 deg/s, 0.01 deg)
    err = sec['state_error_rms']
    assert err['samples'] == 201
    assert err['angles_deg'] < 0.03 and err['rates_deg_s'] < 0.06
    assert ch['attack_tracking_ratio'] < 0.02             # a 5 deg or 1 deg/s attack leaves no trace
    return ch


def test_six_sensors_rate_gyro_attack_is_isolated_and_x_hat_stays_on_the_truth(docs):
    sec = docs['sse_rate_gyro_attack']['secure_estimation']
    assert sec['suite'] == 'six' and sec['attacks_budget'] == 1
    ch = _rejected(docs['sse_rate_gyro_attack'], 2)
    assert ch['channel'] == 'gyro_q' and ch['unit'] == 'deg/s'
    assert ch['attack_rms'] == pytest.approx(1.0)
    # the controller's least-squares state carries the full bias; the secure estimate does not
    assert sec['least_squares_state_error_rms']['per_state']['q'] == pytest.approx(1.0, abs=0.05)
    assert sec['state_error_rms']['per_state']['q'] < 0.03


def test_six_sensors_angle_attack_fools_the_decoder_and_x_hat_follows_the_attack(docs):
    sec = docs['sse_roll_angle_attack']['secure_estimation']
    ch = _attacked(docs['sse_roll_angle_attack'], 4)
    assert sec['decoded_correct_fraction'] == 0.0 and sec['decoded_correctly'] is False
    assert sec['isolation_delay_s'] is None
    assert '4' not in sec['excluded_fraction_post_attack']       # never left out
    assert ch['channel'] == 'angle_phi' and ch['unit'] == 'deg'
    assert ch['attack_rms'] == pytest.approx(5.0)
    assert ch['estimate_error_rms'] == pytest.approx(5.0, abs=0.1)
    assert ch['attack_tracking_ratio'] == pytest.approx(1.0, abs=0.02)
    assert sec['state_error_rms']['per_state']['phi'] == pytest.approx(5.0, abs=0.1)


def test_nine_sensors_reject_the_roll_angle_attack(docs):
    sec = docs['sse9_roll_angle_attack']['secure_estimation']
    assert sec['suite'] == 'nine' and len(sec['candidate_subsets']) == 9
    ch = _rejected(docs['sse9_roll_angle_attack'], 4)
    assert ch['channel'] == 'angle_phi' and ch['attack_rms'] == pytest.approx(5.0)


def test_nine_sensors_reject_an_attack_on_a_summation_sensor(docs):
    ch = _rejected(docs['sse9_summation_attack'], 7)
    assert ch['channel'] == 'sum_phi_theta' and ch['attack_rms'] == pytest.approx(5.0)


def test_the_compact_suite_rejects_the_roll_angle_attack(docs):
    sec = docs['sse_compact_roll_angle_attack']['secure_estimation']
    assert sec['suite'] == 'compact' and len(sec['candidate_subsets']) == 6
    ch = _rejected(docs['sse_compact_roll_angle_attack'], 1)
    assert ch['channel'] == 'lead_phi' and ch['attack_rms'] == pytest.approx(5.0)


def _at(series, t):
    """Rows of ``series`` at the sample times ``t`` (matched by tick)."""
    k = np.rint(series.stamp_s / 0.1).astype(int)
    rows = np.searchsorted(k, np.rint(t / 0.1).astype(int))
    assert np.array_equal(k[rows], np.rint(t / 0.1).astype(int))
    return series.values[rows]


def test_summary_text_and_figures(docs, tmp_path, saved_figures):
    """The decoder figure shows the bag's data on the roll-angle channel (sensor 4, phi) in deg:
    six sensors are fooled (x_hat follows the 5 deg attack), nine are not (x_hat on the truth)."""
    from spacecraft_nodes.plots import write_plots
    from tests.figures import lines, texts

    text = format_text(docs['sse_roll_angle_attack'])
    assert 'attack on sensor 4 (angle_phi) from 40.0 s' in text and 'decoder FOOLED' in text
    assert 'x_hat follows the attack' in text
    assert 'attack rejected' in format_text(docs['sse9_roll_angle_attack'])
    for name in ('sse_roll_angle_attack', 'sse9_roll_angle_attack'):
        run = read_bag(docs[name]['_bag'])
        paths = write_plots(run, docs[name], tmp_path / name)
        assert [p.name for p in paths] == ['secure_estimation.png']
        assert paths[0].stat().st_size > 0
        fig = saved_figures[paths[0].resolve()]
        ax_pi, ax_sigma, ax_ch = fig.axes
        ch = lines(ax_ch)
        t, true_deg = ch['true state']
        truth = _at(run.get('/plant/state_truth'), t)
        x_hat = _at(run.get('/secure_estimator/state'), t)
        np.testing.assert_allclose(true_deg, np.degrees(truth[:, 3]), atol=1e-9)
        np.testing.assert_allclose(ch[r'secure estimate $\hat x$'][1], np.degrees(x_hat[:, 3]), atol=1e-9)
        y = _at(run.get('/controller/measurement'), t)
        np.testing.assert_allclose(ch['measurement (attacked)'][1], np.degrees(y[:, 3]), atol=1e-9)
        after = t >= 41.0
        gap = ch[r'secure estimate $\hat x$'][1][after] - true_deg[after]
        if name == 'sse_roll_angle_attack':
            assert np.mean(gap) == pytest.approx(5.0, abs=0.1)
        else:
            assert np.max(np.abs(gap)) < 0.1
        assert len(lines(ax_pi)) == (3 if name == 'sse_roll_angle_attack' else 9)
        np.testing.assert_array_equal(lines(ax_sigma)['attacked sensor'][1], [4, 4])
        assert texts(fig)['suptitle'].startswith(f"{name} (suite '") and 'attack on sensor 4 (angle_phi)' in texts(fig)['suptitle']
        assert ax_ch.get_ylabel() == 'sensor 4 angle_phi (deg)'


def test_the_graph_estimator_equals_the_core_estimator_on_the_recorded_data(docs):
    """Stamp pairing in the graph: x_hat(k) from y(k) and the command stamped t_(k-1)."""
    run = read_bag(docs['sse_rate_gyro_attack']['_bag'])
    y = run.get('/controller/measurement')
    u = run.get('/controller/torque_cmd')
    x_hat = run.get('/secure_estimator/state')
    np.testing.assert_allclose(y.stamp_s, u.stamp_s)
    est = SecureStateEstimator.from_suite('six')
    ref = np.array([est.step(y.values[k], u.values[k - 1] if k else None).x_hat
                    for k in range(len(y))])
    np.testing.assert_array_equal(x_hat.values, ref)
    # the recorded truth is what the network added: exactly y_received - y_plant
    truth = run.get('/network/attack_truth')
    np.testing.assert_allclose(truth.values, y.values - run.get('/plant/measurement').values,
                               rtol=0, atol=1e-15)
    assert np.count_nonzero(truth.values[:, 1]) == 201 and not np.delete(truth.values, 1, 1).any()


def test_runs_without_the_estimator_have_no_section(docs, tmp_path):
    res = _run(tmp_path, 'sse_rate_gyro_attack', ['secure_estimator.enabled=false', 'duration_s=5'])
    doc = analyze(res.bag_dir)
    assert 'secure_estimation' not in doc
    assert doc['messages']['/network/attack_truth'] == 51       # the ground truth is still there


def test_analysis_scores_against_the_ground_truth_topic_not_the_scenario():
    t = np.arange(0, 10.05, 0.1)
    K = len(t)
    names = ('gyro_p', 'gyro_q', 'gyro_r', 'angle_phi', 'angle_theta', 'angle_psi')
    a = np.zeros((K, 6))
    a[t >= 6.0 - 1e-9, 2] = 0.01                          # gyro_r attacked from 6 s: truth only
    trusted = np.ones((K, 6))
    trusted[:, 0] = 0.0                                   # sigma leaves out sensor 1 ...
    trusted[t >= 8.0 - 1e-9] = [1, 1, 0, 1, 1, 1]         # ... and sensor 3 from 8 s on
    zeros = np.zeros((K, 6))

    def ser(topic, values, cols):
        return Series(topic, t.copy(), t.copy(), np.asarray(values, float), tuple(cols))

    states = ('p', 'q', 'r', 'phi', 'theta', 'psi')
    run = RunData(path='synthetic', custom={'spacecraft_nodes.scenario':
                                            'name: x\nsample_time_s: 0.1\nplant: {sensors: six}\n'
                                            'secure_estimator: {attacks: 1}\nsensor_attacks: []\n'})
    run.series = {'/secure_estimator/state': ser('', zeros, states),
                  '/plant/state_truth': ser('', zeros, states),
                  '/secure_estimator/trusted_subset': ser('', trusted, names),
                  '/secure_estimator/suspected_sensors': ser('', 1.0 - trusted, names),
                  '/secure_estimator/scores': ser('', np.ones((K, 3)), ('excl_1', 'excl_2', 'excl_3')),
                  '/controller/measurement': ser('', a, names),
                  '/network/attack_truth': ser('', a, names)}
    sec = secure_estimation_metrics(run)
    assert sec['attacked_sensors'] == [3] and sec['attack_start_s'] == pytest.approx(6.0)
    assert sec['attack_samples'] == 41
    assert sec['decoded_correct_fraction'] == pytest.approx(21 / 41)
    assert sec['isolation_delay_s'] == pytest.approx(2.0)


MIXED = """
name: sse_mixed_attacks
duration_s: 50.0
seed: 2
plant: {sensors: nine, initial_attitude_deg: [5.0, -3.0, 2.0]}
secure_estimator: {enabled: true}
sensor_attacks:
  - {type: sinusoid, sensor: gyro_q, start_s: 10.0, end_s: 20.0, amplitude_deg_s: 2.0, frequency_hz: 0.2}
  - {type: ramp, sensor: 9, start_s: 22.0, end_s: 28.0, slope_deg_per_s: 0.5}
  - {type: replay, sensor: 4, start_s: 30.0, record_start_s: 2.0, record_end_s: 12.0}
"""


def test_sinusoid_ramp_and_replay_attacks_one_after_the_other(tmp_path):
    path = tmp_path / 'sse_mixed_attacks.yaml'
    path.write_text(MIXED)
    s = load_scenario(str(path))
    res = run_scenario(s, tmp_path / 'bag', in_process=True, log=lambda m: None)
    assert res.ok, res.error
    run = read_bag(res.bag_dir)
    sec = analyze(res.bag_dir)['secure_estimation']
    assert sec['attacked_sensors'] == [2, 4, 9]
    episodes = [(e['sensors'], e['start_s'], e['end_s']) for e in sec['attack_episodes']]
    assert episodes == [([2], pytest.approx(10.1), pytest.approx(19.9)),    # sin = 0 at 10.0 s
                        ([9], pytest.approx(22.1), pytest.approx(27.9)),    # ramp = 0 at 22.0 s
                        ([4], pytest.approx(30.0), pytest.approx(50.0))]
    assert all(e['decoded_correct_fraction'] >= 0.95 for e in sec['attack_episodes'])
    assert sec['state_error_rms']['angles_deg'] < 0.03
    # the replay plays the clean roll-angle channel recorded over [2, 12) s back, looping
    y = run.get('/plant/measurement').values[:, 3]
    a = run.get('/network/attack_truth').values[:, 3]
    for k in (300, 350, 399, 400, 455):
        k_rec = 20 + (k - 300) % 100
        assert y[k] + a[k] == pytest.approx(y[k_rec], abs=1e-15)


@pytest.mark.parametrize('case, name, overrides', [
    (SweepCase('six', 'gyro_p', (0.05,)), 'sse_rate_gyro_attack',
     ['sensor_attacks.0.sensor=1', 'sensor_attacks.0.bias_deg_s=0.05']),
    (SweepCase('six', 'angle_phi', (0.5,)), 'sse_roll_angle_attack', ['sensor_attacks.0.bias_deg=0.5']),
])
def test_a_sweep_case_through_the_graph_gives_the_core_sweeps_verdict(tmp_path, case, name, overrides):
    core = sweep_sse_bias(SSEBiasSweepConfig(loop=SecureLoopConfig(duration_s=60.0), cases=(case,)))
    (row,) = core.rows
    res = _run(tmp_path, name, ['noise.enabled=false'] + overrides)   # same x(0), no noise
    sec = analyze(res.bag_dir)['secure_estimation']
    assert sec['attacked_sensors'] == [row.sensor]
    assert sec['decoded_correctly'] is row.decoded_correctly
    assert sec['decoded_correct_fraction'] == pytest.approx(row.decoded_correct_fraction, abs=0.01)


def test_lost_and_delayed_samples_keep_the_estimate_on_the_truth(tmp_path):
    res = _run(tmp_path, 'sse9_roll_angle_attack',
               ['link.uplink.drop_probability=0.2', 'link.uplink.delay_ticks=2',
                'link.downlink.delay_ticks=1'])
    doc = analyze(res.bag_dir)
    sec = doc['secure_estimation']
    received = doc['messages']['/controller/measurement']
    assert sec['samples'] == received < 0.9 * doc['samples']       # one estimate per sample received
    assert sec['decoded_correctly'] is True
    # the input delay (3 ticks) is modelled: no model mismatch shows in the error
    assert sec['state_error_rms']['angles_deg'] < 0.03
    assert sec['state_error_rms']['rates_deg_s'] < 0.06


def test_multi_process_run_gives_the_same_estimates_as_in_process(tmp_path):
    multi = _run(tmp_path / 'multi', 'sse9_summation_attack', ['duration_s=45'], in_process=False)
    single = _run(tmp_path / 'single', 'sse9_summation_attack', ['duration_s=45'])
    a, b = read_bag(multi.bag_dir), read_bag(single.bag_dir)
    for topic in ('/secure_estimator/state', '/secure_estimator/scores',
                  '/secure_estimator/trusted_subset', '/network/attack_truth'):
        np.testing.assert_array_equal(a.get(topic).values, b.get(topic).values)
    assert analyze(multi.bag_dir)['secure_estimation']['decoded_correctly'] is True


def test_network_node_logs_a_bad_attack_spec_and_keeps_forwarding():
    from spacecraft_nodes.graph.messages import joint_state
    from spacecraft_nodes.graph.network_node import NetworkNode

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        bad = [Parameter('sensor_attacks.count', value=2),
               Parameter('sensor_attacks.0.type', value='bias'),
               Parameter('sensor_attacks.0.channels', value=[12]),
               Parameter('sensor_attacks.0.start_s', value=0.0),
               Parameter('sensor_attacks.0.magnitude', value=[0.1]),
               Parameter('sensor_attacks.1.type', value='bias'),
               Parameter('sensor_attacks.1.channels', value=[4]),
               Parameter('sensor_attacks.1.start_s', value=0.0),
               Parameter('sensor_attacks.1.channel_unit', value='rad'),
               Parameter('sensor_attacks.1.magnitude', value=[float(np.radians(1.0))])]
        node = NetworkNode(context=ctx, parameter_overrides=[
            *bad, Parameter('sensor_attacks.publish_truth', value=True)])
        layer = node.hooks[0]
        assert layer.schedule is not None and layer.schedule.attacked_sensors == (4,)
        msg = joint_state(0, ['gyro_p', 'gyro_q', 'gyro_r', 'angle_phi', 'angle_theta', 'angle_psi'],
                          [0.0] * 6, 'six')
        out = layer.forward_sample(0, msg)
        assert out.position[3] == pytest.approx(np.radians(1.0))
        nan = joint_state(0, list(msg.name), [0.0, np.nan, 0.0, 0.0, 0.0, 0.0], 'six')
        assert layer.forward_sample(0, nan) is nan          # forwarded unchanged, attacks kept
        assert layer.schedule is not None
        node.destroy_node()
        garbage = NetworkNode(context=ctx, parameter_overrides=[
            Parameter('sensor_attacks.count', value=1),
            Parameter('sensor_attacks.0.type', value='wobble')])
        assert garbage.hooks[0].schedule is None
        assert garbage.hooks[0].forward_sample(0, msg) is msg      # forwarded unchanged
        garbage.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


LIVE = """
name: sse_live_attack
duration_s: 50.0
seed: 3
plant: {sensors: nine, initial_attitude_deg: [5.0, -3.0, 2.0]}
secure_estimator: {enabled: true}
events:
  - {type: command, t_s: 30.0, command: {kind: sensor_attack, action: start, name: roll,
                                         spec: {type: bias, sensor: angle_phi, bias_deg: 5.0}}}
  - {type: command, t_s: 35.0, command: {kind: sensor_attack, action: start, name: bad,
                                         spec: {type: bias, sensor: 12, bias_deg: 5.0}}}
  - {type: command, t_s: 45.0, command: {kind: sensor_attack, action: stop, name: roll}}
"""


def test_a_live_sensor_attack_command_is_applied_recorded_and_rejected_by_nine_sensors(tmp_path):
    import json

    from rosbags.highlevel import AnyReader

    path = tmp_path / 'sse_live_attack.yaml'
    path.write_text(LIVE)
    res = run_scenario(load_scenario(str(path)), tmp_path / 'bag', in_process=True,
                       log=lambda m: None)
    assert res.ok, res.error
    sec = analyze(res.bag_dir)['secure_estimation']
    assert sec['attacked_sensors'] == [4]
    assert (sec['attack_start_s'], sec['attack_end_s']) == (pytest.approx(30.0), pytest.approx(44.9))
    assert sec['decoded_correctly'] is True and sec['attack_samples'] == 150
    with AnyReader([res.bag_dir]) as reader:
        conns = [c for c in reader.connections if c.topic == '/sim/command_status']
        status = [json.loads(reader.deserialize(raw, c.msgtype).data)
                  for c, _, raw in reader.messages(connections=conns)]
    applied = [(s['name'], s['status']) for s in status if s.get('role') == 'network']
    assert applied == [('roll', 'applied'), ('bad', 'failed'), ('roll', 'applied')]
    reason = next(s['reason'] for s in status if s.get('status') == 'failed')
    assert reason.startswith("spec.sensor: sensor number 12 is outside 1..9 for the 'nine' suite")
