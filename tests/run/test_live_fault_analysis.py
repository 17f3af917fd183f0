"""A fault started during a run (the documented live path) is analysed without error."""
from __future__ import annotations

import json

import numpy as np

from spacecraft_nodes.analysis import analyze
from spacecraft_nodes.bag import read_bag
from spacecraft_nodes.run.inject import build_command
from spacecraft_nodes.run.orchestrator import run_scenario
from spacecraft_nodes.scenario import load_scenario


def test_analyze_a_run_with_a_fault_started_by_a_command(tmp_path):
    # the same command `spacecraft inject fault start pb --set type=bias --set sensor=2
    # --set bias_deg_s=0.3` sends, relayed by the driver as a scheduled command event
    command = json.loads(build_command('fault', 'start', 'pb', sets=['type=bias', 'sensor=2', 'bias_deg_s=0.3']))
    path = tmp_path / 'live.yaml'
    path.write_text(json.dumps({'name': 'live_fault', 'duration_s': 3.0, 'sample_time_s': 0.1,
                                'noise': {'enabled': False},
                                'events': [{'type': 'command', 't_s': 1.0, 'command': command}]}))
    res = run_scenario(load_scenario(str(path)), tmp_path / 'bag', in_process=True, log=lambda m: None)
    assert res.ok, res.error
    doc = analyze(res.bag_dir)
    assert doc['samples'] == 31
    run = read_bag(res.bag_dir)
    measured, truth = run.get('/plant/measurement'), run.get('/plant/state_truth')
    # without noise, sensor 2 (gyro_q) reads q + 0.3 deg/s from t = 1 s (tick 10) on, q before
    error_deg_s = np.degrees(measured.column('gyro_q') - truth.column('q'))
    np.testing.assert_allclose(error_deg_s[:10], 0.0, atol=1e-9)
    np.testing.assert_allclose(error_deg_s[10:], 0.3, atol=1e-9)


def test_two_references_on_one_tick_keep_the_last_and_do_not_stall(tmp_path):
    from spacecraft_nodes.run.events import ScheduledReference, schedule_events

    path = tmp_path / 'two.yaml'
    path.write_text(json.dumps({'name': 'two_refs', 'duration_s': 0.3, 'sample_time_s': 0.05,
                                'events': [{'type': 'reference', 't_s': 0.0, 'attitude_deg': [1.0, 0, 0]},
                                           {'type': 'reference', 't_s': 0.04, 'attitude_deg': [2.0, 0, 0]},
                                           {'type': 'reference', 't_s': 0.05, 'attitude_deg': [3.0, 0, 0]}]}))
    scenario = load_scenario(str(path))
    events = schedule_events(scenario)
    assert [(e.tick, round(np.degrees(e.attitude_rad[0]), 9)) for e in events] == [(0, 1.0), (1, 3.0)]  # ticks 0 and 1 (t = 0.04 and 0.05 s)
    assert all(isinstance(e, ScheduledReference) for e in events)
    res = run_scenario(scenario, tmp_path / 'bag', in_process=True, log=lambda m: None, stall_timeout_s=5)
    assert res.ok, res.error
    ref = read_bag(res.bag_dir).get('/guidance/attitude_reference')
    np.testing.assert_allclose(np.degrees(ref.values[:, 0]), [1.0, 3.0])
