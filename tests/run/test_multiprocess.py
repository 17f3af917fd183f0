"""The orchestrator with every node in its own process: behaviour, equivalence, failures."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from spacecraft_nodes.analysis import analyze
from spacecraft_nodes.bag import read_bag
from spacecraft_nodes.run.orchestrator import OTHER_GRAPH_WINDOW_S, run_scenario
from spacecraft_nodes.scenario import load_scenario
from tests.graph_process import GraphProcess
from tests.probe import GraphProbe


def test_multiprocess_step_response_matches_report_and_in_process_samples(tmp_path):
    s = load_scenario('step_response')
    multi = run_scenario(s, tmp_path / 'multi', log=lambda m: None)
    assert multi.ok, multi.error
    assert multi.ticks == s.n_ticks
    doc = analyze(multi.bag_dir)
    assert doc['mode'] == 'multi-process'
    for axis in ('roll', 'pitch', 'yaw'):
        assert doc['control'][axis]['overshoot_pct'] == pytest.approx(1.5, abs=0.2)
        assert 37.0 <= doc['control'][axis]['settling_s'] <= 39.0
    single = run_scenario(s, tmp_path / 'single', in_process=True, log=lambda m: None)
    a, b = read_bag(multi.bag_dir), read_bag(single.bag_dir)
    for topic in ('/plant/state_truth', '/plant/measurement', '/controller/torque_cmd'):
        np.testing.assert_array_equal(a.get(topic).values, b.get(topic).values)
    assert a.counts == b.counts


def test_a_killed_node_is_reported_and_the_bag_keeps_what_was_recorded(tmp_path):
    s = load_scenario('step_response', ['duration_s=600'])
    res = run_scenario(s, tmp_path / 'bag', log=lambda m: None, kill_after_ticks={'controller': 150})
    assert res.exit_code == 1
    assert "'controller'" in res.error and 'exited' in res.error
    assert res.ticks >= 150 and res.ticks < s.n_ticks
    run = read_bag(res.bag_dir)  # closed properly: readable, metadata written
    n = len(run.get('/plant/state_truth'))
    assert n >= 150
    assert run.counts['/plant/state_truth'] == n


def test_an_exception_where_the_ack_reader_runs_the_driver_ends_the_run_with_it(tmp_path, monkeypatch):
    """In a multi-process graph the ack channels' reader thread starts the ticks (sim_driver): an
    exception there (the bag's writer breaking at 5 s) ends the run with that exception, raised in
    the orchestrator's thread, not lost with the reader thread while the graph stalls."""
    from spacecraft_nodes.run.recorder import Recorder

    write_tick = Recorder.write_tick

    def failing(self, tick):
        if tick[1] >= 5_000_000_000:
            raise RuntimeError('the writer broke')
        write_tick(self, tick)

    monkeypatch.setattr(Recorder, 'write_tick', failing)
    with pytest.raises(RuntimeError, match='the writer broke'):
        run_scenario(load_scenario('step_response', ['duration_s=600']), tmp_path / 'bag',
                     log=lambda m: None, stall_timeout_s=120)


def _disk_full_from(monkeypatch, t_ns: int) -> None:
    """The bag's writes fail (``ENOSPC``) from simulation time ``t_ns`` on."""
    from spacecraft_nodes.run import bag_writer

    write = bag_writer.write_messages

    def failing(writer, tick_ns, messages):
        if tick_ns >= t_ns:
            raise OSError(28, 'No space left on device')
        write(writer, tick_ns, messages)
    monkeypatch.setattr(bag_writer, 'write_messages', failing)


@pytest.mark.parametrize('in_process', [False, True], ids=['multi-process', 'in-process'])
def test_a_bag_that_cannot_be_written_ends_the_run_in_one_line_and_keeps_what_it_holds(
        tmp_path, monkeypatch, in_process):
    """The disk fills at 5 s: the run ends at once with exit code 1 and one line naming the bag
    and the cause, not a traceback or a stall (in a multi-process graph the write fails in the ack
    channels' reader thread, which starts the ticks), and the bag keeps every tick before 5 s."""
    from spacecraft_nodes.bag import needs_recovery, recover_bag

    _disk_full_from(monkeypatch, 5_000_000_000)
    bag = tmp_path / 'bag'
    res = run_scenario(load_scenario('step_response', ['duration_s=600']), bag, in_process=in_process,
                       log=lambda m: None, stall_timeout_s=120)
    assert res.exit_code == 1 and '\n' not in res.error
    assert f'bag {bag}: cannot write it at t = 5.000 s (No space left on device)' in res.error
    assert f'spacecraft bag recover {bag}' in res.error
    assert 50 <= res.ticks < 60
    assert needs_recovery(bag)
    recover_bag(bag)
    stamps = read_bag(bag).get('/plant/state_truth').stamp_s
    np.testing.assert_allclose(stamps, np.arange(50) * 0.1, atol=1e-9)


def test_the_command_reports_a_full_disk_in_one_line(tmp_path):
    """``spacecraft run`` when the disk fills: exit code 1, the reason on one line, no traceback."""
    code = ('import sys; from spacecraft_nodes.run import bag_writer; write = bag_writer.write_messages\n'
            'def failing(w, t, m):\n'
            '    if t >= 2_000_000_000: raise OSError(28, "No space left on device")\n'
            '    write(w, t, m)\n'
            'bag_writer.write_messages = failing\n'
            'from spacecraft_nodes.cli import console_main; sys.argv[0] = "spacecraft"; console_main()\n')
    bag = tmp_path / 'bag'
    proc = subprocess.run([sys.executable, '-c', code, 'run', 'step_response', '--in-process', '--set',
                           'duration_s=20', '--bag', str(bag)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1, proc.stderr
    assert 'Traceback' not in proc.stderr + proc.stdout
    failed = [line for line in proc.stderr.splitlines() if line.startswith('[spacecraft] FAILED:')]
    assert failed == [f'[spacecraft] FAILED: bag {bag}: cannot write it at t = 2.000 s (No space left '
                      f'on device); what reached the disk is kept: spacecraft bag recover {bag}'], proc.stderr


def test_a_run_that_leaves_the_middleware_to_the_process_exit_still_closes_its_bag(tmp_path):
    """``release_middleware=False`` (the ``spacecraft`` command, whose process ends after the
    run): the bag is closed as usual, and the run's ROS context, nodes and executor are kept
    for the process's exit instead of being destroyed (in-process here: no node process whose
    exit could meet the teardown the option avoids)."""
    import rclpy

    from spacecraft_nodes.run import orchestrator

    before = len(orchestrator.LEFT_TO_PROCESS_EXIT)
    res = run_scenario(load_scenario('step_response', ['duration_s=2']), tmp_path / 'bag', in_process=True,
                       log=lambda m: None, release_middleware=False)
    left = orchestrator.LEFT_TO_PROCESS_EXIT[before:]
    try:
        assert res.ok, res.error
        assert len(read_bag(res.bag_dir).get('/plant/state_truth')) == 21   # closed: readable
        contexts = [o for o in left if isinstance(o, rclpy.Context)]
        nodes = [o for o in left if isinstance(o, rclpy.node.Node)]
        assert len(contexts) == 1 and contexts[0].ok()
        assert sorted(n.get_name() for n in nodes) == ['recorder', 'sim_driver']
    finally:   # what the process's exit would have released (this module's runs share a domain)
        del orchestrator.LEFT_TO_PROCESS_EXIT[before:]
        for o in left:
            if not isinstance(o, (rclpy.Context, rclpy.node.Node)):
                o.shutdown()
        for o in left:
            if isinstance(o, rclpy.node.Node):
                o.destroy_node()
        for o in left:
            if isinstance(o, rclpy.Context):
                rclpy.try_shutdown(context=o)


def test_ctrl_c_closes_the_bag(tmp_path):
    """Ctrl-C once the graph's clock has passed 5 s: exit 130, a bag with every sample up to then."""
    bag = tmp_path / 'bag'
    run = GraphProcess('run', 'step_response', '--expose', '--set', 'duration_s=100000', '--bag', str(bag),
                       '--realtime', '50')
    probe = GraphProbe()
    try:
        assert probe.wait_sim_time(5.0, alive=run.alive), run.stderr
    finally:
        probe.close()
    assert any('running' in ln for ln in run.lines), run.stderr
    run.interrupt()
    assert run.finish(timeout_s=60) == 130, run.stderr
    assert 'Traceback' not in run.stderr
    recorded = read_bag(bag)
    assert len(recorded.get('/plant/state_truth')) >= 51
    doc = json.loads(subprocess.run([sys.executable, '-m', 'spacecraft_nodes.cli', 'analyze', str(bag), '--json'],
                                    capture_output=True, text=True, timeout=60, check=True).stdout)
    assert doc['samples'] == len(recorded.get('/plant/state_truth'))


def test_a_second_graph_on_the_same_domain_is_refused(tmp_path):
    """The first graph, paced at 5x, is older than the yield window once its own clock has passed
    5 x (window + 0.5 s); only then does the second one start."""
    first = GraphProcess('run', 'step_response', '--in-process', '--expose', '--set', 'duration_s=100000',
                         '--bag', str(tmp_path / 'first'), '--realtime', '5')
    probe = GraphProbe()
    try:
        # the first graph must be older than the window in which a graph yields to another: at
        # most 5x real time, its clock at 5 x (window + 0.5) s means that much wall time at least
        assert probe.wait_sim_time(5.0 * (OTHER_GRAPH_WINDOW_S + 0.5), alive=first.alive), first.stderr
        probe.close()
        # paced so that it is still running when discovery reveals the first graph
        res = run_scenario(load_scenario('step_response', ['duration_s=10000']), tmp_path / 'second',
                           in_process=True, realtime=100.0, log=lambda m: None, ready_timeout_s=120)
        assert res.exit_code == 1, first.stderr
        assert 'another spacecraft graph' in res.error and 'ROS_DOMAIN_ID' in res.error
        assert first.alive(), 'the older graph must keep running'
    finally:
        probe.close()
        first.interrupt()
    assert first.finish(timeout_s=60) == 130, first.stderr
