"""/diagnostics (diagnostic_msgs/DiagnosticArray): the network node's link health, the detectors'
and the secure estimator's statuses (core/diagnostics.py), and the analysis that reads them back."""
from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from diagnostic_msgs.msg import DiagnosticArray

from spacecraft_nodes.analysis import analyze, diagnostics_reports, format_text
from spacecraft_nodes.bag import read_bag
from spacecraft_nodes.core import diagnostics as dg
from spacecraft_nodes.core.link_health import ERROR, OK, WARN, link_health
from spacecraft_nodes.fault_diagnosis.analysis import detector_events
from spacecraft_nodes.run.orchestrator import run_scenario
from spacecraft_nodes.scenario import load_scenario
from tests.graph_process import GraphProcess
from tests.probe import GraphProbe


def test_link_health_levels():
    assert link_health(0, 0, 0) == (ERROR, 'no message from the source in this period')
    assert link_health(10, 0, 10)[0] == ERROR
    assert link_health(10, 9, 1) == (WARN, '10 % lost (1 of 10)')
    assert link_health(100, 95, 5) == (OK, '95 delivered, 5 of 100 lost')


def _status(array) -> dict:
    out = {}
    for s in array.status:
        values = {kv.key: int(float(kv.value)) for kv in s.values if kv.key != 'mean_latency_ticks'}
        out[s.name] = (s.level[0] if isinstance(s.level, bytes) else s.level, s.message, values)
    return out


def test_a_lossy_uplink_is_a_warning_every_second_of_simulation_time(tmp_path):
    run = GraphProcess('run', 'step_response', '--expose', '--set', 'duration_s=100000',
                       '--set', 'link.uplink.drop_probability=0.5', '--bag', str(tmp_path / 'bag'),
                       '--realtime', '20')
    probe = GraphProbe('diagnostics_viewer')
    arrays: list[DiagnosticArray] = []
    probe.node.create_subscription(DiagnosticArray, '/diagnostics', arrays.append, 100)
    try:
        assert probe.wait(lambda: len(arrays) >= 3, alive=run.alive), run.stderr
    finally:
        probe.close()
        run.interrupt()
    assert run.finish(timeout_s=60) == 130, run.stderr
    for array in arrays[1:3]:        # whole periods (the probe may have joined during the first)
        status = _status(array)
        assert set(status) == {'network: uplink', 'network: downlink'}
        level, message, up = status['network: uplink']
        assert up['period_offered'] == 10                      # 1 s of 0.1-s samples
        assert (level, message) == link_health(up['period_offered'], up['period_delivered'], up['period_dropped'])
        assert up['period_delivered'] + up['period_dropped'] == 10
        assert array.header.stamp.nanosec == 0                 # a whole second of simulation time
    # over the periods seen, about half the uplink is lost: a warning at least once; the downlink is clean
    assert any(_status(a)['network: uplink'][0] in (WARN, ERROR) for a in arrays[1:3])
    assert all(_status(a)['network: downlink'][0] == OK for a in arrays[1:3])
    # the reports are in the bag too (a lockstep, recorded topic), one per second of simulation time
    statuses = analyze(tmp_path / 'bag')['diagnostics']['statuses']
    assert set(statuses) == {'network: uplink', 'network: downlink'}
    assert statuses['network: uplink']['reports'] >= len(arrays)
    assert statuses['network: uplink']['time_at_level_s'].get('WARN', 0.0) > 0


# -- detectors and the secure estimator (core/diagnostics.py) --------------------------------------

S = 1_000_000_000   # ns per s


def test_a_report_is_the_same_bytes_each_time_and_reads_back_in_rclpy():
    """Recorded reports compare byte for byte between runs: padding after a string is zero."""
    from rclpy.serialization import deserialize_message

    from spacecraft_nodes.graph.diagnostics import diagnostic_array_cdr

    statuses = [dg.Status('detector: uio/gyro_q', dg.ERROR, 'alarm', 'gyro_q',
                          (('residual_rad_s', '0.0123'), ('mu_rad_s', '0.004'), ('first_alarm_s', '40.1'))),
                dg.Status('network: uplink', dg.OK, '10 delivered, 0 of 10 lost', 'radio link', ())]
    t_ns = 40_100_000_000
    first = diagnostic_array_cdr(t_ns, statuses)
    noise = [diagnostic_array_cdr(t_ns + i, [dg.Status('x' * i, dg.WARN, 'y' * (7 - i))]) for i in range(7)]
    assert noise and diagnostic_array_cdr(t_ns, statuses) == first and len(first) % 4 == 0
    msg = deserialize_message(first, DiagnosticArray)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (40, 100_000_000)
    got = [(s.name, s.level[0] if isinstance(s.level, bytes) else s.level, s.message, s.hardware_id,
            tuple((kv.key, kv.value) for kv in s.values)) for s in msg.status]
    assert got == [(s.name, s.level, s.message, s.hardware_id, s.values) for s in statuses]


@functools.lru_cache(maxsize=1)
def _rosbags_typestore():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_KILTED)


_TEXT = st.text(st.characters(codec='utf-8', exclude_characters='\x00'), max_size=9)


@settings(max_examples=300, deadline=None)
@given(t_ns=st.integers(0, (2**31 - 1) * 1_000_000_000), statuses=st.lists(st.builds(
    dg.Status, _TEXT, st.integers(0, 127), _TEXT, _TEXT,
    st.lists(st.tuples(_TEXT, _TEXT), max_size=4).map(tuple)), max_size=4))
def test_a_report_has_the_bytes_rosbags_serialises(t_ns, statuses):
    """diagnostic_array_cdr writes the CDR itself: the same octets as rosbags' serialiser, padding
    included, for any texts (multi-octet UTF-8 shifts every later alignment), levels and counts."""
    from spacecraft_nodes.graph.diagnostics import diagnostic_array_cdr

    ts = _rosbags_typestore()
    T = ts.types
    sec, nanosec = divmod(t_ns, 1_000_000_000)
    msg = T['diagnostic_msgs/msg/DiagnosticArray'](
        header=T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](sec=sec, nanosec=nanosec),
                                        frame_id=''),
        status=[T['diagnostic_msgs/msg/DiagnosticStatus'](
            level=s.level, name=s.name, message=s.message, hardware_id=s.hardware_id,
            values=[T['diagnostic_msgs/msg/KeyValue'](key=k, value=v) for k, v in s.values]) for s in statuses])
    expected = bytes(ts.serialize_cdr(msg, 'diagnostic_msgs/msg/DiagnosticArray'))
    assert diagnostic_array_cdr(t_ns, statuses) == expected + bytes(-len(expected) % 4)


def test_cadence_reports_every_change_and_once_per_second_of_simulation_time():
    cad = dg.Cadence(1.0)
    ok, bad = [dg.Status('d: a', dg.OK, 'fine')], [dg.Status('d: a', dg.ERROR, 'alarm')]
    t = [k * S // 10 for k in range(40)]                # 0.1-s samples
    due = [cad.due(tk, dg.status_key(bad if 12 <= k < 15 else ok)) for k, tk in enumerate(t)]
    # the first sample, each whole second (heartbeat), and the two changes (at 1.2 s and 1.5 s)
    assert [k for k, d in enumerate(due) if d] == [0, 10, 12, 15, 20, 30]
    # a change of a value alone (not of level or message) is no reason to report
    cad = dg.Cadence(1.0)
    assert cad.due(0, dg.status_key([dg.Status('d: a', dg.OK, 'fine', values=(('x', '1'),))]))
    assert not cad.due(S // 10, dg.status_key([dg.Status('d: a', dg.OK, 'fine', values=(('x', '2'),))]))


def test_k_sigma_statuses_error_while_active_warn_while_confirming_units_in_the_keys():
    st = dg.k_sigma_statuses('detector', 'uio', ['gyro_q', 'angle_phi', 'angle_psi'],
                             residual=[0.01, 0.002, 0.0], thresholds=[0.0035, 0.0007, 0.0007],
                             active=[True, False, False], confirming=[False, True, False],
                             alarm_time_s=[40.1, math.nan, math.nan])
    assert [(s.name, s.level, s.hardware_id) for s in st] == [
        ('detector: uio/gyro_q', dg.ERROR, 'gyro_q'), ('detector: uio/angle_phi', dg.WARN, 'angle_phi'),
        ('detector: uio/angle_psi', dg.OK, 'angle_psi')]
    assert dict(st[0].values) == {'residual_rad_s': '0.01', 'mu_rad_s': '0.0035', 'first_alarm_s': '40.1'}
    assert dict(st[1].values)['mu_rad'] == '0.0007' and dict(st[1].values)['first_alarm_s'] == 'nan'


def test_mu_rule_status_warns_while_calibrating_and_errs_once_latched():
    calibrating = dg.mu_rule_status('encoding_detector', False, False, 0.3, 0.01, math.nan, math.nan)
    armed = dg.mu_rule_status('encoding_detector', False, True, 0.3, 0.01, 0.02, math.nan)
    latched = dg.mu_rule_status('encoding_detector', True, True, 0.3, 0.05, 0.02, 1.85)
    assert [s.level for s in (calibrating, armed, latched)] == [dg.WARN, dg.OK, dg.ERROR]
    assert calibrating.message == 'calibrating mu until 0.300 s' and calibrating.name == 'encoding_detector: residual'
    assert dict(latched.values) == {'residual_si': '0.05', 'mu_si': '0.02', 'armed': '1', 'alarm_s': '1.85'}


def test_secure_estimator_statuses_name_the_suspected_sensors():
    names = ['gyro_p', 'angle_phi', 'angle_theta']
    st = dg.secure_estimator_statuses('secure_estimator', names, suspected=[0, 1, 0], trusted=[1, 0, 1],
                                      ambiguous=False, residual_flagged=[0, 1, 1])
    assert (st[0].name, st[0].level, st[0].message) == ('secure_estimator: verdict', dg.ERROR, 'suspected: angle_phi')
    assert dict(st[0].values) == {'trusted_subset': 'gyro_p angle_theta', 'suspected_sensors': 'angle_phi',
                                  'residual_flagged': 'angle_phi angle_theta'}
    assert [(s.name, s.level) for s in st[1:]] == [('secure_estimator: gyro_p', dg.OK),
                                                   ('secure_estimator: angle_phi', dg.ERROR),
                                                   ('secure_estimator: angle_theta', dg.OK)]
    tie = dg.secure_estimator_statuses('secure_estimator', names, [0, 0, 0], [1, 0, 1], True, [0, 0, 0])
    assert (tie[0].level, tie[0].message) == (dg.OK, 'no sensor suspected (the smallest score is a tie)')
    assert all(s.level == dg.OK for s in tie[1:])


def test_level_timeline_times_each_level_until_the_end_of_the_run():
    reports = [(0.0, [('a', dg.OK, '')]), (1.0, [('a', dg.OK, ''), ('b', dg.WARN, 'w')]),
               (2.5, [('a', dg.ERROR, 'x')]), (3.0, [('a', dg.OK, '')])]
    tl = dg.level_timeline(reports, end_s=5.0)
    assert tl['a'] == {'first_report_s': 0.0, 'first_error_s': 2.5,
                       'time_at_level_s': {'OK': pytest.approx(4.5), 'ERROR': pytest.approx(0.5)},
                       'last_level': 'OK', 'last_message': '', 'reports': 4}
    assert tl['b']['time_at_level_s'] == {'WARN': pytest.approx(4.0)} and tl['b']['first_error_s'] is None


def _run(root: Path, name: str, *overrides):
    s = load_scenario(name, list(overrides))
    res = run_scenario(s, root / name, in_process=True, log=lambda m: None)
    assert res.ok, res.error
    return s, res.bag_dir


def _first_time(stamps, mask):
    hit = np.flatnonzero(mask)
    return float(stamps[hit[0]]) if hit.size else None


def test_detector_diagnostics_agree_with_its_alarm_events_and_samples(tmp_path):
    """The k-sigma detector (a gyro bias from 40 s): per channel, the first ERROR is the alarm
    event's time, the time at ERROR is the active samples' time on /detector/alarm; a status
    report once per second of simulation time plus the changes, never per sample."""
    s, bag = _run(tmp_path, 'uio_pitch_gyro_bias', 'duration_s=50')
    doc, run = analyze(bag), read_bag(bag)
    statuses = doc['diagnostics']['statuses']
    channels = ['gyro_p', 'gyro_q', 'gyro_r', 'angle_phi', 'angle_theta', 'angle_psi']
    assert {f'detector: uio/{c}' for c in channels} | {'network: uplink', 'network: downlink'} == set(statuses)
    first_alarm = {}
    for ev in detector_events(run):
        if ev['kind'] == 'alarm':
            first_alarm.setdefault(ev['channel_name'], ev['t_s'])
    assert set(first_alarm) == {'gyro_q'}
    alarm = run.get('/detector/alarm')
    for c in channels:
        entry = statuses[f'detector: uio/{c}']
        assert entry['first_error_s'] == pytest.approx(first_alarm.get(c)) if c in first_alarm \
            else entry['first_error_s'] is None
        active = alarm.column(f'uio/{c}') > 0.5
        assert entry['time_at_level_s'].get('ERROR', 0.0) == pytest.approx(active.sum() * s.sample_time_s,
                                                                            abs=s.sample_time_s + 1e-9)
    assert doc['alarms']['detector'] == [pytest.approx(min(first_alarm.values()))]
    assert statuses['detector: uio/gyro_q']['last_level'] == 'ERROR'
    samples = len(alarm)
    detector_reports = statuses['detector: uio/gyro_p']['reports']
    assert 50 <= detector_reports <= 50 + 10 and detector_reports < samples / 5
    assert 'diagnostics: 8 statuses' in format_text(doc) and 'detector: uio/gyro_q at 40.100 s' in format_text(doc)


def test_secure_estimator_diagnostics_agree_with_its_suspected_sensors(tmp_path):
    s, bag = _run(tmp_path, 'sse9_roll_angle_attack')
    doc, run = analyze(bag), read_bag(bag)
    statuses = doc['diagnostics']['statuses']
    susp = run.get('/secure_estimator/suspected_sensors')
    verdict = statuses['secure_estimator: verdict']
    assert verdict['first_error_s'] == pytest.approx(_first_time(susp.stamp_s, (susp.values > 0.5).any(axis=1)))
    assert verdict['first_error_s'] is not None
    for i, name in enumerate(susp.columns):
        entry = statuses[f'secure_estimator: {name}']
        mask = susp.values[:, i] > 0.5
        first = _first_time(susp.stamp_s, mask)
        assert entry['first_error_s'] == (pytest.approx(first) if first is not None else None)
        assert entry['time_at_level_s'].get('ERROR', 0.0) == pytest.approx(mask.sum() * s.sample_time_s,
                                                                            abs=s.sample_time_s + 1e-9)
    # nine sensors: the attacked roll angle sensor is the one suspected, from the attack to the end
    attacked = doc['secure_estimation']['attacked_channels']
    assert [n for n in susp.columns if statuses[f'secure_estimator: {n}']['first_error_s'] is not None] == attacked
    assert verdict['last_level'] == 'ERROR' and verdict['last_message'] == 'suspected: ' + ' '.join(attacked)
    assert len(diagnostics_reports(run)) < 3 * len(susp)


def test_a_flickering_trusted_subset_is_no_reason_to_report(tmp_path):
    """Six sensors under a roll-angle attack: the smallest scores tie nearly all the time and
    sigma(k) flickers between the tied subsets, but nothing is suspected then, so the statuses do
    not change: about one report per second, not one per sample."""
    _, bag = _run(tmp_path, 'sse_roll_angle_attack', 'duration_s=60')
    run = read_bag(bag)
    trusted = run.get('/secure_estimator/trusted_subset').values
    assert np.count_nonzero(np.any(trusted[1:] != trusted[:-1], axis=1)) > 100    # sigma flickers
    verdict = analyze(bag)['diagnostics']['statuses']['secure_estimator: verdict']
    assert verdict['reports'] < len(trusted) / 5
