"""The three rings on live graphs: an authenticated link, a lockstep that trusts no stranger, a
private graph per run."""
from __future__ import annotations

import os
import signal
import subprocess
import sys

import numpy as np

from spacecraft_nodes.bag import read_bag
from spacecraft_nodes.run.orchestrator import run_scenario
from spacecraft_nodes.scenario import load_scenario
from tests.bag_messages import data_messages

CLI = [sys.executable, '-m', 'spacecraft_nodes.cli']



def _run(tmp_path, name, scenario='step_response', overrides=(), **kw):
    res = run_scenario(load_scenario(scenario, list(overrides)), tmp_path / name, in_process=True,
                       log=lambda m: None, **kw)
    assert res.ok, res.error
    return res


def _status(run, topic):
    """Last cumulative counters of a link-security status topic (zeros if nothing was refused)."""
    series = run.get(topic)
    if series is None or not len(series):
        return {}
    return {name: int(v) for name, v in zip(series.columns, series.values[-1])}


# -- ring 2: the authenticated link --------------------------------------------------------------

def test_security_on_records_the_same_bag_as_security_off(tmp_path):
    off = _run(tmp_path, 'off', overrides=['duration_s=20', 'noise.enabled=true'])
    on = _run(tmp_path, 'on', overrides=['duration_s=20', 'noise.enabled=true', 'link.security.enabled=true'])
    assert data_messages(on.bag_dir) == data_messages(off.bag_dir)


def test_duplicates_and_reordering_are_refused_as_replays_without_changing_the_flight(tmp_path):
    """The window refuses exactly what the nodes' freshness policy would ignore anyway."""
    link = ['duration_s=30', 'link.uplink.duplicate_probability=0.3', 'link.uplink.jitter_ticks=2',
            'link.downlink.duplicate_probability=0.2']
    off = read_bag(_run(tmp_path, 'off', overrides=link).bag_dir)
    on = read_bag(_run(tmp_path, 'on', overrides=link + ['link.security.enabled=true']).bag_dir)
    np.testing.assert_array_equal(on.get('/plant/state_truth').values, off.get('/plant/state_truth').values)
    np.testing.assert_array_equal(on.get('/controller/torque_cmd').values, off.get('/controller/torque_cmd').values)
    ctrl, plant = _status(on, '/controller/link_security'), _status(on, '/plant/link_security')
    stats = on.get('/network/link_stats')
    np.testing.assert_array_equal(stats.values, off.get('/network/link_stats').values)  # same link draws
    col = {c: i for i, c in enumerate(stats.columns)}
    assert ctrl['replayed'] > 0 and plant['replayed'] > 0
    assert ctrl['bad_mac'] == ctrl['malformed'] == ctrl['unknown_spi'] == ctrl['out_of_window'] == 0
    # every uplink frame the link delivered was opened once: accepted (and published) or a replay
    delivered_up = int(stats.values[-1, col['uplink_delivered']])
    assert len(on.get('/controller/measurement')) + ctrl['replayed'] == delivered_up
    assert len(off.get('/controller/measurement')) == delivered_up


def test_a_link_attacker_can_only_destroy_frames(tmp_path):
    """The sensor attack on the link becomes refused frames (bad MAC) from its start: no attacked
    value reaches the controller, the loop loses its samples (a denial of service)."""
    res = _run(tmp_path, 'att', 'sse_rate_gyro_attack', ['duration_s=45', 'link.security.enabled=true'])
    run = read_bag(res.bag_dir)
    received = run.get('/controller/measurement')
    assert received.stamp_s.max() < 40.0 - 1e-9                   # nothing from the attack on
    ctrl = _status(run, '/controller/link_security')
    truth = run.get('/network/attack_truth')
    attacked = int((np.abs(truth.values).sum(axis=1) > 0).sum())
    assert attacked == 51                                          # 40.0 .. 45.0 s
    assert ctrl['bad_mac'] == attacked and ctrl['accepted'] == len(received)
    refusals = run.get('/controller/link_security')
    assert len(refusals) == attacked                               # one status message per refused frame


def test_a_replay_on_the_secured_link_resends_captured_frames_which_are_refused(tmp_path):
    replay = '[{type: replay, sensor: 4, start_s: 40.0, record_start_s: 10.0, record_end_s: 20.0}]'
    res = _run(tmp_path, 'replay', 'sse_rate_gyro_attack',
               ['duration_s=45', 'link.security.enabled=true', f'sensor_attacks={replay}'])
    run = read_bag(res.bag_dir)
    ctrl = _status(run, '/controller/link_security')
    assert ctrl['replayed'] == 51 and ctrl['bad_mac'] == 0           # 40.0 .. 45.0 s, all refused
    assert run.get('/controller/measurement').stamp_s.max() < 40.0 - 1e-9


def test_a_bad_key_file_is_one_line_and_exit_2(tmp_path):
    key = tmp_path / 'keys.json'
    key.write_text('{}')
    os.chmod(key, 0o600)
    out = subprocess.run(CLI + ['run', 'step_response', '--set', 'link.security.enabled=true',
                                '--set', f'link.security.key_file={key}', '--bag', str(tmp_path / 'b')],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [
        f'scenario error: link.security.key_file: key file {key}: expected "format": "spacecraft_nodes/sdls-keys/1"']
    assert not (tmp_path / 'b').exists()


# -- ring 3: a lockstep that trusts no stranger ---------------------------------------------------

def test_a_rogue_participant_cannot_change_an_exposed_run(tmp_path):
    """Every forgery of the security review (torque, measurements, reference, relayed commands,
    clock, acks, frames, roster) from a stranger on the run's domain is ignored: the bag equals a
    private run's, message for message, but for the recorded refusals of its relayed commands."""
    clean = _run(tmp_path, 'clean', overrides=['duration_s=30', 'link.security.enabled=true'])
    rogue = subprocess.Popen([sys.executable, '-m', 'spacecraft_nodes.run.rogue', '--at-s', '5',
                              '--duration-s', '300'], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        assert rogue.stdout.readline().strip() == 'rogue: on the domain'
        out = subprocess.run(CLI + ['run', 'step_response', '--expose', '--realtime', '10',
                                    '--set', 'duration_s=30', '--set', 'link.security.enabled=true',
                                    '--bag', str(tmp_path / 'exposed')],
                             capture_output=True, text=True, timeout=300)
    finally:
        rogue.send_signal(signal.SIGINT)
        summary = rogue.communicate(timeout=30)[0]
    assert out.returncode == 0, out.stderr
    assert 'exposed graph' in out.stderr
    forged = int(summary.split('forged ')[1].split()[0])
    last_clock_s = float(summary.split('last /clock seen ')[1].split()[0])
    assert forged > 100 and last_clock_s >= 10.0, summary   # it struck during the run
    exposed = data_messages(tmp_path / 'exposed')
    # the bag equals the private run's, but for the nodes' answers to the stranger's commands
    answers = [m for m in exposed if m[0] == '/sim/command_status']
    assert answers and all(b"not relayed by this run's driver" in raw for _, _, raw in answers)
    assert [m for m in exposed if m[0] != '/sim/command_status'] == data_messages(clean.bag_dir)
    logs = ''.join(p.read_text() for p in (tmp_path / 'exposed' / 'logs').glob('*.log'))
    assert 'ignored a message from a publisher that is not part of this run' in logs


# -- ring 1: a private graph per run --------------------------------------------------------------

def test_two_runs_at_once_on_one_domain_both_complete_as_if_alone(tmp_path):
    args = ['run', 'step_response', '--in-process', '--set', 'duration_s=30', '--set', 'noise.enabled=true']
    alone = subprocess.run(CLI + args + ['--bag', str(tmp_path / 'alone')], capture_output=True, text=True, timeout=300)
    assert alone.returncode == 0, alone.stderr
    both = [subprocess.Popen(CLI + args + ['--realtime', '20', '--bag', str(tmp_path / f'run{i}')],
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True) for i in (1, 2)]
    errs = [p.communicate(timeout=300)[1] for p in both]
    assert [p.returncode for p in both] == [0, 0], errs
    assert 'private graph' in errs[0] and 'private graph' in errs[1]
    reference = data_messages(tmp_path / 'alone')
    assert data_messages(tmp_path / 'run1') == reference and data_messages(tmp_path / 'run2') == reference
