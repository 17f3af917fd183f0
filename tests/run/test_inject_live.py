"""``spacecraft inject`` against a live multi-process graph, then Ctrl-C as a terminal sends it.

One paced, exposed graph runs until stopped.  Every command that the target node applies must
exit 0 (one reused id must not be answered by the history of its first use), the printed ``t_s``
is the tick's time rounded to the nanosecond, and the end is a terminal's Ctrl-C: SIGINT to the
whole process group (orchestrator and node processes alike), after which every node log ends
cleanly (no ``terminate called``, ``Fatal Python error`` or traceback).  The test follows the
graph's own clock (a probe on ``/clock``), never a sleep.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys

import pytest

from spacecraft_nodes.cli import main as cli_main
from spacecraft_nodes.run.inject import _shown

CLI = [sys.executable, '-m', 'spacecraft_nodes.cli']
BAD_ENDINGS = ('terminate called', 'Fatal Python error', 'Traceback', 'error_already_set', 'Aborted')


def _inject(*args: str):
    out = subprocess.run(CLI + ['inject', *args, '--timeout', '120'], capture_output=True,
                         text=True, timeout=600)
    answers = [json.loads(line) for line in out.stdout.splitlines() if line.startswith('{')]
    return out, answers


def test_applied_commands_exit_0_and_ctrl_c_leaves_clean_node_logs(tmp_path):
    from tests.probe import STALL_S, GraphProbe

    bag = tmp_path / 'bag'
    run = subprocess.Popen(CLI + ['run', 'step_response', '--expose', '--set', 'duration_s=100000',
                                  '--bag', str(bag), '--realtime', '4'],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                           start_new_session=True)     # its own process group, as in a terminal
    probe = GraphProbe()
    try:
        assert probe.wait_sim_time(1.0, alive=lambda: run.poll() is None), run.stderr.read()
        plan = [('link', 'start', 'lossy', '--set', 'drop_probability=0.1'),
                ('fault', 'start', 'pb', '--set', 'type=bias', '--set', 'sensor=2',
                 '--set', 'bias_deg_s=0.1', '--id', 'reused'),
                ('fault', 'stop', 'pb'),
                ('link', 'stop', 'lossy')]
        for args in plan:
            out, answers = _inject(*args)
            assert out.returncode == 0, out.stdout + out.stderr
            assert [a['status'] for a in answers][-1] == 'applied'
            accepted = [a for a in answers if a['status'] == 'accepted']
            for a in accepted:                  # t_s printed as the tick's time (24.2, not 24.200000000000003)
                assert a['t_s'] == round(a['tick'] * 0.1, 9)
                assert f'"t_s": {round(a["tick"] * 0.1, 9)!r}' in out.stdout
        # the reused id again, for a command the plant refuses: its old "applied" is history
        out, answers = _inject('fault', 'stop', 'nothing-running', '--id', 'reused')
        assert out.returncode == 1, out.stdout + out.stderr
        assert answers[-1]['status'] == 'failed' and 'no running fault' in answers[-1]['reason']
        tick = max(a['tick'] for a in answers if a.get('tick') is not None)
        assert probe.wait_sim_time(tick * 0.1 + 1.0, alive=lambda: run.poll() is None), (
            f'the run ended with {run.returncode}: {run.stderr.read()}' if run.poll() is not None
            else f'no /clock for {STALL_S} s (last {probe.sim_time_s} s)')
    finally:
        probe.close()
        if run.poll() is None:
            os.killpg(run.pid, signal.SIGINT)       # a terminal's Ctrl-C: the whole group
        try:
            run.wait(timeout=120)
        except subprocess.TimeoutExpired:
            os.killpg(run.pid, signal.SIGKILL)
            run.wait(timeout=30)
    stderr = run.stderr.read()
    assert run.returncode == 130, stderr[-2000:]
    logs = sorted((bag / 'logs').glob('*.log'))
    assert {p.stem for p in logs} >= {'plant', 'network', 'controller'}
    for path in logs:
        text = path.read_text(errors='replace')
        for bad in BAD_ENDINGS:
            assert bad not in text, f'{path.name}: {text[-1500:]}'


def test_no_graph_exits_3_with_the_reason(capsys):
    code = cli_main(['inject', 'link', 'start', 'x', '--set', 'drop_probability=0.1',
                     '--timeout', '1.5'])
    err = capsys.readouterr().err
    assert code == 3
    assert 'error: no running graph heard on ROS_DOMAIN_ID=' in err and 'within 1.5 s' in err


def test_printed_answer_rounds_t_s_to_the_nanosecond():
    shown = json.loads(_shown({'status': 'accepted', 'tick': 242, 't_s': 242 * 0.1}))
    assert repr(242 * 0.1) == '24.200000000000003' and shown['t_s'] == 24.2
    assert json.loads(_shown({'status': 'applied', 'tick': 3}))['tick'] == 3


@pytest.mark.parametrize('argv, message', [
    (['inject', 'link', 'start'], 'command error: give KIND ACTION NAME, or --json'),
    (['inject', 'stealthy_attack', 'start', 'a', '--set', 'target_axis=up'],
     "command error: spec.target_axis: Input should be 'roll', 'pitch' or 'yaw'"),
])
def test_bad_commands_exit_2_without_ros(argv, message, capsys):
    assert cli_main(argv) == 2
    assert capsys.readouterr().err.strip().startswith(message)
