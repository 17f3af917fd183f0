"""Fault diagnosis through the node graph, judged from the bag's analysis.

The four shipped scenarios run in-process at full length (3 x 120 s, 1 x 600 s) and every claim
of the layer is asserted on ``spacecraft analyze``'s ``fault_diagnosis`` section (gyro noise
sigma = 0.05 deg/s): a_hat locks within 2 samples, its RMSE is at the noise floor within 10 %,
the faulty channel(s) are isolated and no other channel alarms, and ten fault-free minutes raise
no alarm.  Also: the graph equals the pure-numpy loop bit for bit, live ``fault`` commands (a
scenario command event and ``spacecraft inject`` against a running multi-process graph), bad
fault specs, ``spacecraft replay`` of a UIO bag, the generic detector with a second source, and
one inertia-sweep case through the graph against the core sweep.
"""
from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
import yaml
from rclpy.parameter import Parameter

from spacecraft_nodes.analysis import analyze, format_text
from spacecraft_nodes.fault_diagnosis.analysis import read_string_topic
from spacecraft_nodes.bag import read_bag
from spacecraft_nodes.cli import main as cli_main
from spacecraft_nodes.fault_diagnosis.core.faults import FaultSchedule
from spacecraft_nodes.fault_diagnosis.core.robustness import InertiaSweepConfig, inertia_sweep, simulate_closed_loop
from spacecraft_nodes.core.sensors import sensor_suite
from spacecraft_nodes.fault_diagnosis.core.uio import run_uio
from spacecraft_nodes.run.orchestrator import run_scenario
from spacecraft_nodes.run.replay import replay_bag
from spacecraft_nodes.scenario import load_scenario
from spacecraft_nodes.fault_diagnosis.scenario import uio_initial_state

SIX = sensor_suite('six')
SCENARIOS = ('uio_pitch_gyro_bias', 'uio_angle_sensor_bias', 'uio_two_faults', 'uio_fault_free')


def _run(root, name, overrides=(), path=None, **kw):
    s = load_scenario(path or name, list(overrides))
    res = run_scenario(s, Path(root) / name, in_process=True, log=lambda m: None, **kw)
    assert res.ok, res.error
    assert res.ticks == s.n_ticks
    return s, res


@pytest.fixture(scope='module')
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp('faults')
    out = {}
    for name in SCENARIOS:
        t0 = time.monotonic()
        s, res = _run(root, name)
        doc = analyze(res.bag_dir)
        out[name] = {'scenario': s, 'bag': res.bag_dir, 'doc': doc, 'fd': doc['fault_diagnosis'],
                     'wall_s': time.monotonic() - t0}
    return out


def _at_noise_floor(fd, channel, unit, sigma_deg):
    c = fd['channels'][channel]
    assert c['unit'] == unit and c['noise_sigma'] == pytest.approx(sigma_deg)
    assert c['detected'] and c['detection_delay_s'] <= 0.2 + 1e-9          # 2-sample confirmation
    assert c['reconstruction_delay_samples'] is not None and c['reconstruction_delay_samples'] <= 2
    assert c['reconstruction_rmse'] == pytest.approx(sigma_deg, rel=0.10)   # the noise floor
    assert abs(c['rmse_over_noise_sigma'] - 1.0) <= 0.10
    assert c['isolated'] is True
    return c


def test_scenario_1_pitch_gyro_bias_is_reconstructed_at_the_noise_floor_and_isolated(runs):
    fd = runs['uio_pitch_gyro_bias']['fd']
    assert fd['uio'] and fd['detector'] and fd['ground_truth_recorded']
    # the ground truth in the bag is what was injected: +0.3 deg/s on sensor 2 from 40 s
    assert fd['faulty_channels'] == ['gyro_q']
    inj = fd['injected']['gyro_q']
    assert inj['sensor'] == 2 and inj['onset_s'] == pytest.approx(40.0)
    assert inj['peak_abs'] == pytest.approx(0.3) and inj['active_samples'] == 801
    _at_noise_floor(fd, 'gyro_q', 'deg/s', 0.05)
    assert fd['alarmed_channels'] == ['gyro_q']                             # no other channel
    assert fd['false_alarms'] == 0
    assert fd['thresholds']['gyro_q'] == pytest.approx(0.2) and fd['thresholds']['angle_phi'] == pytest.approx(0.04)
    # the loop turns the bias into a real rotation (-16 b); the UIO's state follows the truth
    ctrl = runs['uio_pitch_gyro_bias']['doc']['control']
    assert ctrl['pitch']['final_attitude_deg'] == pytest.approx(-4.8, abs=0.15)


def test_a_single_angle_sensor_fault(runs):
    fd = runs['uio_angle_sensor_bias']['fd']
    assert fd['faulty_channels'] == ['angle_phi']
    assert fd['injected']['angle_phi']['peak_abs'] == pytest.approx(0.5)
    _at_noise_floor(fd, 'angle_phi', 'deg', 0.01)
    assert fd['alarmed_channels'] == ['angle_phi'] and fd['false_alarms'] == 0


def test_two_simultaneous_faults_yaw_gyro_and_pitch_angle(runs):
    fd = runs['uio_two_faults']['fd']
    assert fd['faulty_channels'] == ['gyro_r', 'angle_theta']
    _at_noise_floor(fd, 'gyro_r', 'deg/s', 0.05)
    _at_noise_floor(fd, 'angle_theta', 'deg', 0.01)
    assert fd['alarmed_channels'] == ['gyro_r', 'angle_theta'] and fd['false_alarms'] == 0


def test_ten_fault_free_minutes_raise_no_alarm(runs):
    r = runs['uio_fault_free']
    fd = r['fd']
    assert r['doc']['samples'] == 6001 and fd['samples'] == 6000
    assert fd['faulty_channels'] == [] and fd['channels'] == {}
    assert fd['false_alarms'] == 0 and fd['alarmed_channels'] == [] and fd['alarm_events'] == []
    assert fd['fault_free_samples'] == 6000 and fd['worst_residual_over_mu'] < 1.0
    assert r['doc']['messages']['/plant/fault_truth'] == 6001               # truth recorded, all zero
    assert all(abs(m['final_error_deg']) < 0.05 for m in r['doc']['control'].values())


def test_summary_text_and_the_scenario_1_figure(runs, tmp_path, saved_figures):
    """The figure of the pitch-gyro bias shows the bag's data: a_hat is /uio/fault_estimate and
    the injected fault /plant/fault_truth on gyro_q (0.3 deg/s from 40 s), in deg/s."""
    from spacecraft_nodes.plots import write_plots
    from tests.figures import lines

    text = format_text(runs['uio_pitch_gyro_bias']['doc'])
    assert 'fault on sensor 2 (gyro_q) from 40.0 s' in text and 'isolated' in text
    assert 'false alarms 0' in format_text(runs['uio_fault_free']['doc'])
    run = read_bag(runs['uio_pitch_gyro_bias']['bag'])
    paths = write_plots(run, runs['uio_pitch_gyro_bias']['doc'], tmp_path)
    assert [p.name for p in paths] == ['fault_reconstruction_gyro_q.png']
    assert paths[0].stat().st_size > 0
    top, bottom = saved_figures[paths[0].resolve()].axes
    est = run.get('/uio/fault_estimate')
    t, a_hat = lines(bottom)['â (reconstructed)']
    np.testing.assert_array_equal(t, est.stamp_s)
    np.testing.assert_allclose(a_hat, np.degrees(est.values[:, est.columns.index('gyro_q')]))
    _, a = lines(bottom)['injected fault']
    np.testing.assert_allclose(a[t >= 40.0 - 1e-9], 0.3)
    assert not a[t < 40.0 - 1e-9].any()
    meas = run.get('/plant/measurement')
    k = np.rint(meas.stamp_s / 0.1).astype(int)
    rows = np.searchsorted(k, np.rint(t / 0.1).astype(int))
    np.testing.assert_allclose(lines(top)['measured'][1], np.degrees(meas.values[rows, 1]))
    assert top.get_ylabel() == 'pitch rate (deg/s)' and bottom.get_ylabel() == 'fault (deg/s)'


def test_the_graph_equals_the_pure_numpy_loop_and_the_detector_node_equals_the_uio_hypothesis(runs):
    """Same streams, same observer: the bag's samples and UIO outputs are the core loop's, bit for
    bit; and the detector node, fed the published residual with the same DetectorParameters,
    raises exactly the events of the UIO's internal hypothesis (run_uio on the recorded inputs)."""
    r = runs['uio_two_faults']
    s = r['scenario']
    x0, x0_sigma = uio_initial_state(s)
    schedule = FaultSchedule(tuple(f.to_fault(SIX) for f in s.faults), SIX.size)
    core = simulate_closed_loop(s.duration_s, schedule=schedule, seed=s.seed, uio_x0=x0,
                                uio_x0_sigma=x0_sigma)
    run = read_bag(r['bag'])
    n = len(core.time_s)
    for topic, ref in (('/plant/measurement', core.y), ('/controller/torque_cmd', core.u),
                       ('/uio/state', core.x_hat), ('/uio/fault_estimate', core.a_hat),
                       ('/uio/residual', core.residual)):
        np.testing.assert_array_equal(run.get(topic).values[:n], ref, err_msg=topic)
    np.testing.assert_array_equal(run.get('/plant/fault_truth').values[:n, :6], core.a_true)
    # u(k) is the torque the plant held; with the ideal link it is the command stamped t_k
    np.testing.assert_array_equal(run.get('/plant/torque_applied').values, core.u)
    offline = run_uio(core.time_s, run.get('/plant/measurement').values[:n],
                      run.get('/plant/torque_applied').values, x0=x0, x0_sigma=x0_sigma)
    node_events = [(e['t_s'], e['channel_name'], e['kind']) for e in r['fd']['alarm_events']]
    assert node_events == [(e.t_s, e.channel_name, e.kind) for e in offline.events]
    assert {e[1] for e in node_events} == {'gyro_r', 'angle_theta'}


KINDS_SCENARIO = """\
name: fault_kinds
duration_s: 90.0
seed: 2
uio: {enabled: true}
detector: {enabled: true}
faults:
  - {type: drift, sensor: gyro_p, start_s: 20.0, end_s: 60.0, drift_deg_s_per_s: 0.02}
  - {type: stuck, sensor: angle_psi, start_s: 30.0, end_s: 70.0}
  - {type: noise, sensor: gyro_r, start_s: 40.0, end_s: 60.0, noise_sigma_deg_s: 0.5}
  - {type: intermittent, sensor: angle_theta, start_s: 10.0, end_s: 50.0, bias_deg: 0.3,
     period_s: 10.0, duty_cycle: 0.4}
"""


def test_every_fault_kind_is_applied_as_in_the_core_and_recorded(tmp_path):
    f = tmp_path / 'fault_kinds.yaml'
    f.write_text(KINDS_SCENARIO)
    s, res = _run(tmp_path, 'fault_kinds', path=str(f))
    schedule = FaultSchedule(tuple(x.to_fault(SIX) for x in s.faults), SIX.size)
    core = simulate_closed_loop(s.duration_s, schedule=schedule, seed=s.seed, uio_x0=np.zeros(6),
                                uio_x0_sigma=uio_initial_state(s)[1])
    run = read_bag(res.bag_dir)
    n = len(core.time_s)
    truth = run.get('/plant/fault_truth').values[:n]
    # equal to rounding: a drift is a function of time, and the graph's t_k is the exact stamp
    np.testing.assert_allclose(truth[:, :6], core.a_true, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(truth[:, 6:] > 0.5, core.fault_active)
    np.testing.assert_allclose(run.get('/uio/fault_estimate').values[:n], core.a_hat, rtol=0, atol=1e-14)
    fd = analyze(res.bag_dir)['fault_diagnosis']
    assert fd['faulty_channels'] == ['gyro_p', 'gyro_r', 'angle_theta', 'angle_psi']
    ev = [(e['t_s'], e['channel_name'], e['kind']) for e in fd['alarm_events']]
    theta = [(round(t, 1), k) for t, c, k in ev if c == 'angle_theta']
    # intermittent 0.3 deg, on 4 s of every 10 s: an alarm per on-phase, cleared 2 s into the off-phase
    assert theta == [(10.1, 'alarm'), (16.0, 'cleared'), (20.1, 'alarm'), (26.0, 'cleared'),
                     (30.1, 'alarm'), (36.0, 'cleared'), (40.1, 'alarm'), (46.0, 'cleared')]
    # the drift (0.02 deg/s per s) alarms once it has grown past mu = 0.2 deg/s; drift and noise
    # increase clear 2 s after they end
    gyro_p = [(round(t, 1), k) for t, c, k in ev if c == 'gyro_p']
    assert gyro_p[0][1] == 'alarm' and 28.0 <= gyro_p[0][0] <= 31.0 and gyro_p[-1] == (62.0, 'cleared')
    assert [(round(t, 1), k) for t, c, k in ev if c == 'gyro_r'] == [(40.1, 'alarm'), (62.0, 'cleared')]
    assert fd['false_alarms'] == 0
    assert fd['injected']['gyro_r']['active_samples'] == 200 and fd['injected']['angle_theta']['active_samples'] == 160


def test_a_delaying_dropping_link_does_not_disturb_the_diagnosis(tmp_path):
    """The UIO's known input is the torque the plant held (/plant/torque_applied), so link delays
    and lost commands or samples change the loop's motion but not the observer's exactness."""
    s, res = _run(tmp_path, 'uio_pitch_gyro_bias', [
        'link.uplink.delay_ticks=2', 'link.downlink.delay_ticks=1',
        'link.uplink.drop_probability=0.2', 'link.downlink.drop_probability=0.1'])
    doc = analyze(res.bag_dir)
    assert doc['messages']['/controller/measurement'] < 0.85 * s.n_ticks       # samples were lost
    assert doc['messages']['/plant/torque_cmd'] < 0.8 * s.n_ticks              # and commands
    fd = doc['fault_diagnosis']
    _at_noise_floor(fd, 'gyro_q', 'deg/s', 0.05)
    assert fd['alarmed_channels'] == ['gyro_q'] and fd['false_alarms'] == 0
    assert fd['worst_residual_over_mu'] < 1.0


def test_replay_of_a_uio_bag_gives_the_same_alarms(runs, tmp_path):
    r = runs['uio_pitch_gyro_bias']
    res = replay_bag(r['bag'], tmp_path / 'replay', log=lambda m: None)
    assert res.ok, res.error
    topics = json.loads(yaml.safe_load((tmp_path / 'replay' / 'metadata.yaml').read_text())
                        ['rosbag2_bagfile_information']['custom_data']['spacecraft_nodes.replay_topics'])
    assert {'/plant/measurement', '/plant/torque_applied'} <= set(topics)     # the UIO's inputs
    a, b = read_bag(r['bag']), read_bag(tmp_path / 'replay')
    for topic in ('/uio/state', '/uio/fault_estimate', '/uio/residual', '/detector/alarm'):
        np.testing.assert_array_equal(a.get(topic).values, b.get(topic).values, err_msg=topic)
    assert read_string_topic(r['bag'], '/detector/events') == read_string_topic(tmp_path / 'replay', '/detector/events')
    fd = analyze(tmp_path / 'replay')['fault_diagnosis']
    assert fd['alarmed_channels'] == ['gyro_q'] and fd['alarm_events'] == r['fd']['alarm_events']
    assert '/plant/fault_truth' in topics     # the replay carries the ground truth: same scores
    assert fd['channels'] == r['fd']['channels'] and fd['false_alarms'] == 0
    # a bag without any ground truth (e.g. an older replay) is not scored - nothing is "false"
    b.series.pop('/plant/fault_truth', None)
    from spacecraft_nodes.fault_diagnosis.analysis import fault_diagnosis_section
    fd = fault_diagnosis_section(b)
    assert fd['ground_truth_recorded'] is False and fd['faulty_channels'] is None
    assert fd['false_alarms'] is None and fd['worst_residual_over_mu'] is None
    assert fd['alarmed_channels'] == ['gyro_q']


LIVE_SCENARIO = """\
name: live_fault
description: live fault commands (start, change, stop, refused) against the UIO graph
duration_s: 80.0
seed: 5
uio: {enabled: true}
detector: {enabled: true}
events:
  - {type: command, t_s: 20.0, command: {id: c1, kind: fault, action: start, name: pb,
     spec: {type: bias, sensor: 2, bias_deg_s: 0.3}}}
  - {type: command, t_s: 20.0, command: {id: c2, kind: fault, action: start, name: bad,
     spec: {type: bias, sensor: 8, bias_deg: 0.3}}}
  - {type: command, t_s: 40.0, command: {id: c3, kind: fault, action: change, name: pb,
     spec: {type: bias, sensor: 2, bias_deg_s: -0.5}}}
  - {type: command, t_s: 55.0, command: {id: c4, kind: fault, action: stop, name: pb}}
  - {type: command, t_s: 56.0, command: {id: c5, kind: fault, action: stop, name: pb}}
"""


def test_live_fault_commands_start_change_stop_with_status_and_ground_truth(tmp_path):
    f = tmp_path / 'live_fault.yaml'
    f.write_text(LIVE_SCENARIO)
    s, res = _run(tmp_path, 'live_fault', path=str(f))
    status = [json.loads(d) for _, d in read_string_topic(res.bag_dir, '/sim/command_status')]
    by_id = {(st['id'], st['status']): st for st in status}
    assert ('c1', 'applied') in by_id and by_id[('c1', 'applied')]['tick'] == 200
    assert ('c3', 'applied') in by_id and ('c4', 'applied') in by_id
    assert 'outside 1..6' in by_id[('c2', 'failed')]['reason']
    assert 'no running fault named' in by_id[('c5', 'failed')]['reason']
    truth = read_bag(res.bag_dir).get('/plant/fault_truth')
    t, a = truth.stamp_s, np.degrees(truth.values[:, 1])
    assert truth.stamp_s[0] == pytest.approx(0.0)          # the UIO runs: truth from the first sample
    np.testing.assert_allclose(a[(t >= 20 - 1e-9) & (t < 40 - 1e-9)], 0.3)
    np.testing.assert_allclose(a[(t >= 40 - 1e-9) & (t < 55 - 1e-9)], -0.5)
    assert not np.delete(truth.values[:, :6], 1, axis=1).any() and not a[t < 20 - 1e-9].any()
    assert not a[t >= 55 - 1e-9].any()
    fd = analyze(res.bag_dir)['fault_diagnosis']
    c = fd['channels']['gyro_q']
    assert c['onset_s'] == pytest.approx(20.0) and c['isolated'] and c['reconstruction_delay_samples'] <= 2
    assert c['rmse_over_noise_sigma'] == pytest.approx(1.0, abs=0.1)
    kinds = [(e['channel_name'], e['kind']) for e in fd['alarm_events']]
    assert kinds[0] == ('gyro_q', 'alarm') and kinds[-1] == ('gyro_q', 'cleared')   # cleared after stop
    assert fd['alarm_events'][-1]['t_s'] > 55.0 and fd['false_alarms'] == 0


def test_spacecraft_inject_fault_into_a_running_multi_process_graph(tmp_path):
    """``spacecraft inject`` against a paced multi-process graph that runs until stopped.

    The test follows the graph's own clock (a probe on ``/clock``): the graph runs until the
    fault has been applied and 10 s of simulation time have passed after it, however slowly a
    loaded machine starts the inject process or discovers the graph; then Ctrl-C ends the run.
    """
    from tests.graph_process import GraphProcess
    from tests.probe import GraphProbe

    bag = tmp_path / 'bag'
    run = GraphProcess('run', 'uio_fault_free', '--expose', '--set', 'duration_s=100000', '--bag', str(bag),
                       '--realtime', '8')
    probe = GraphProbe()
    try:
        assert probe.wait_sim_time(1.0, alive=run.alive), run.stderr
        inject = subprocess.run([sys.executable, '-m', 'spacecraft_nodes.cli', 'inject', 'fault',
                                 'start', 'pitch-bias', '--set', 'type=bias', '--set', 'sensor=2',
                                 '--set', 'bias_deg_s=0.3', '--timeout', '300'],
                                capture_output=True, text=True, timeout=600)
        assert inject.returncode == 0, inject.stdout + inject.stderr
        answers = [json.loads(line) for line in inject.stdout.splitlines() if line.startswith('{')]
        assert [a['status'] for a in answers] == ['accepted', 'applied'] and answers[1]['role'] == 'plant'
        tick = answers[1]['tick']
        assert probe.wait_sim_time(tick * 0.1 + 10.0, alive=run.alive), run.stderr
    finally:
        probe.close()
        run.end(timeout_s=120)
    assert run.proc.returncode == 130, run.stderr[-2000:]
    truth = read_bag(bag).get('/plant/fault_truth')
    k = np.rint(truth.stamp_s / 0.1).astype(int)
    assert k.max() >= tick + 100
    np.testing.assert_allclose(np.degrees(truth.values[k >= tick, 1]), 0.3)
    assert not truth.values[k < tick, :6].any()
    fd = analyze(bag)['fault_diagnosis']
    assert fd['alarmed_channels'] == ['gyro_q'] and fd['channels']['gyro_q']['isolated']
    assert fd['channels']['gyro_q']['onset_s'] == pytest.approx(tick * 0.1)


@pytest.mark.parametrize('argv, needle', [
    (['run', 'uio_pitch_gyro_bias', '--set', 'faults.0.sensor=7'], 'faults.0.sensor: sensor number 7 is outside 1..6'),
    (['run', 'uio_pitch_gyro_bias', '--set', 'faults.0.bias_deg_s=.nan'], 'faults.0.bias_deg_s: Input should be a finite number'),
    (['run', 'uio_pitch_gyro_bias', '--set', 'faults.0.sensor=angle_theta'], 'faults.0.bias_deg_s: sensor angle_theta measures rad; give bias_deg'),
    (['run', 'uio_pitch_gyro_bias', '--set', 'faults.0.type=wobble'], 'faults.0.type:'),
    (['inject', 'fault', 'start', 'x', '--set', 'type=bias', '--set', 'sensor=gyro_q', '--set', 'bias_deg=0.3'],
     'command error: spec.bias_deg: sensor gyro_q measures rad/s; give bias_deg_s instead'),
    (['inject', 'fault', 'start', 'x', '--set', 'type=drift', '--set', 'sensor=2'], 'command error: spec.drift_deg_per_s'),
    (['inject', 'fault', 'start', 'x', '--set', 'type=bias', '--set', 'sensor=0', '--set', 'bias_deg=1'], 'spec.sensor'),
])
def test_bad_fault_specs_exit_2_with_one_line(argv, needle, capsys):
    assert cli_main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1, err


def test_bad_fault_spec_from_the_shell_has_no_traceback():
    proc = subprocess.run([sys.executable, '-m', 'spacecraft_nodes.cli', 'run', 'uio_two_faults',
                           '--set', 'faults.1.sensor=12'], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and 'Traceback' not in proc.stderr
    assert proc.stderr.strip().splitlines() == [
        "scenario error: uio_two_faults.yaml: faults.1.sensor: sensor number 12 is outside 1..6 "
        "for the 'six' suite (got 12)"]


def test_the_detector_is_generic_a_second_source_with_its_own_sigma_and_floor(monkeypatch):
    """Another layer adds a source with parameters and one contract line (detector subscribes to
    its residual topic): here /controller/residual (one channel, noise-free: sigma 0, floor)."""
    from spacecraft_nodes.graph.contract import load_contract
    from spacecraft_nodes.graph.messages import joint_state, joint_state_of_cdr
    from spacecraft_nodes.graph.detector_node import DetectorNode

    contract = load_contract()
    spec = contract.topics['/controller/residual']
    monkeypatch.setitem(contract.topics, '/controller/residual',
                        dataclasses.replace(spec, subscribers=spec.subscribers + ('detector',)))
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        node = DetectorNode(context=ctx, parameter_overrides=[
            Parameter('detector.sources', value=['uio', 'enc', 'broken']),
            Parameter('detector.enc.topic', value='/controller/residual'),
            Parameter('detector.enc.sigma', value=[0.0]), Parameter('detector.enc.floor', value=[1e-3]),
            Parameter('detector.broken.topic', value='/uio/state'),
            Parameter('detector.broken.sigma', value=[1.0])])
        assert set(node.sources) == {'/uio/residual', '/controller/residual', '/uio/state'}
        assert set(node.io.sub_counts) == {'/uio/residual', '/controller/residual'}  # broken: not subscribed
        enc = node.sources['/controller/residual']
        published = []

        class Capture:   # a message as a subscriber reads it (alarms go out serialised)
            def __init__(self, convert):
                self.publish = lambda m: published.append(
                    convert(joint_state_of_cdr(m) if isinstance(m, bytes) else m))

        node.pub_events = Capture(lambda m: json.loads(m.data))
        node.pub_alarm = Capture(lambda m: ('alarm', list(m.name), list(m.position)))
        node.pub_thresholds = Capture(lambda m: ('mu', list(m.name), list(m.position)))
        for k, r in enumerate([1e-4, 2e-3, 2e-3, 1e-4]):
            node.on_residual('/controller/residual', joint_state(k * 100_000_000, ['residual'], [r], 'observer'))
        assert published[0] == ('mu', ['enc/residual'], [1e-3])
        events = [p for p in published if isinstance(p, dict)]
        assert [(e['source'], e['channel_name'], e['kind'], e['t_s']) for e in events] == \
            [('enc', 'residual', 'alarm', pytest.approx(0.2))]
        assert events[0]['active'] == ['enc/residual']
        alarms = [p for p in published if isinstance(p, tuple) and p[0] == 'alarm']
        assert alarms[2] == ('alarm', ['alarm', 'enc/residual'], [1.0, 1.0])
        assert enc.detector.thresholds.tolist() == [1e-3]
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def test_one_inertia_sweep_case_through_the_graph_gives_the_core_verdict(tmp_path):
    """delta = +60 %: the graph (true inertia 1.6 I_nom, controller and UIO nominal, the sweep's
    protocol: 10 deg slew on every axis at 20 s, noise, seed) settles and its worst fault-free
    residual stays below mu, as in the core sweep - and with the same residual, bit for bit."""
    delta = 0.6
    cfg = InertiaSweepConfig(deltas=(delta,), seed=7)
    (case,) = inertia_sweep(cfg).cases
    s, res = _run(tmp_path, 'uio_fault_free', [
        f'duration_s={cfg.duration_s}', f'seed={cfg.seed}', f'events.0.t_s={cfg.step_time_s}',
        f'events.0.attitude_deg=[{cfg.step_deg},{cfg.step_deg},{cfg.step_deg}]',
        f'plant.inertia_kg_m2=[{10 * (1 + delta)},{12 * (1 + delta)},{2 * (1 + delta)}]',
        'uio.known_initial_state=false'])           # the core sweep's UIO fits x(0) to y(0)
    doc = analyze(res.bag_dir)
    fd = doc['fault_diagnosis']
    core_ratio = float(np.max(case.worst_residual / (4 * np.radians([0.05] * 3 + [0.01] * 3))))
    graph_settles = all(m['settling_s'] is not None for m in doc['control'].values())
    assert graph_settles is case.settled is True                          # settles
    assert (fd['worst_residual_over_mu'] < 1.0) is (core_ratio < 1.0) is True   # residual below mu
    assert fd['worst_residual_over_mu'] == pytest.approx(core_ratio, rel=1e-12)
    assert fd['false_alarms'] == 0 == case.false_alarms
    # the core's step metrics are noise-free, the graph's are measured with the sensor noise fed back
    for axis, overshoot in zip(('roll', 'pitch', 'yaw'), case.overshoot_pct):
        assert doc['control'][axis]['overshoot_pct'] == pytest.approx(overshoot, abs=1.0)
