"""Node processes forked from the orchestrator (run/forkserver.py): what the child runs and
reports, when forking is refused, and a forked graph whose node is killed."""
import json
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time

import pytest

from spacecraft_nodes.run import forkserver
from spacecraft_nodes.run.forkserver import ChildSpec, fork, fork_refusal

MODULE = 'tests.run.fork_child'


def _spec(tmp_path, **env):
    return ChildSpec(MODULE, ['--ros-args', '-r', '__node:=plant'],
                     env={**os.environ, 'FORK_TEST_VALUE': 'forty-two', **env}, log=tmp_path / 'child.log')


def _wait_exit(child, timeout_s=30.0):
    return child.wait(timeout_s)


def test_a_forked_child_runs_main_with_its_arguments_environment_and_log(tmp_path):
    child = fork(_spec(tmp_path, FORK_TEST_CODE='3'))
    assert _wait_exit(child) == 3
    log = (tmp_path / 'child.log').read_text()
    assert 'args --ros-args -r __node:=plant argv --ros-args -r __node:=plant' in log
    assert 'env forty-two' in log and 'on stderr' in log


def test_an_exception_in_main_is_logged_and_exits_with_code_1(tmp_path):
    child = fork(_spec(tmp_path, FORK_TEST_MODE='raise'))
    assert _wait_exit(child) == 1
    log = (tmp_path / 'child.log').read_text()
    assert 'Traceback' in log and 'RuntimeError: broken node' in log


def test_a_signalled_child_reports_the_signal_and_wait_times_out_while_it_runs(tmp_path):
    term = fork(_spec(tmp_path, FORK_TEST_MODE='sleep'))
    term.send_signal(signal.SIGTERM)
    assert _wait_exit(term) == -signal.SIGTERM
    running = fork(_spec(tmp_path, FORK_TEST_MODE='sleep'))
    with pytest.raises(subprocess.TimeoutExpired):
        running.wait(0.2)
    running.kill()
    assert _wait_exit(running) == -signal.SIGKILL
    running.kill()   # an ended child: nothing to signal, no error
    assert running.poll() == -signal.SIGKILL


def test_pass_fds_reach_the_forked_child_under_their_numbers(tmp_path):
    r, w = os.pipe()
    try:
        spec = _spec(tmp_path, FORK_TEST_MODE='fd', FORK_TEST_FD=str(w))
        spec.pass_fds = (w,)
        child = fork(spec)
        assert _wait_exit(child) == 0
        assert os.read(r, 100) == b'through the fd'
    finally:
        os.close(r)
        os.close(w)


def test_fork_is_refused_where_it_is_unsafe_or_not_asked_for(monkeypatch):
    monkeypatch.setenv(forkserver.START_METHOD_ENV, 'subprocess')
    assert 'subprocess' in fork_refusal()
    assert 'not one of' in fork_refusal('spawn')
    monkeypatch.delenv(forkserver.START_METHOD_ENV)
    monkeypatch.setenv('RMW_IMPLEMENTATION', 'rmw_cyclonedds_cpp')
    assert 'rmw_cyclonedds_cpp' in fork_refusal()
    monkeypatch.setenv('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    stop = threading.Event()
    t = threading.Thread(target=stop.wait)
    t.start()
    try:
        assert 'threads' in fork_refusal()
    finally:
        stop.set()
        t.join()


def test_fork_is_refused_once_the_middleware_was_initialised_in_the_process(test_domain):
    code = textwrap.dedent('''
        import rclpy
        from spacecraft_nodes.run.forkserver import fork_refusal
        before = fork_refusal()
        context = rclpy.Context(); rclpy.init(context=context)
        node = rclpy.create_node('probe', context=context)
        node.destroy_node(); rclpy.shutdown(context=context)
        print(repr(before), repr(fork_refusal()))
    ''')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=60,
                         env={**os.environ, 'ROS_DOMAIN_ID': str(test_domain)}).stdout
    assert out.strip() == "'' 'the middleware was initialised in this process'"


def test_a_killed_forked_node_is_reported_and_its_log_is_in_the_bag(tmp_path, test_domain):
    """A fresh interpreter forks its node processes; SIGKILL of one is noticed, the bag closes."""
    code = textwrap.dedent(f'''
        import json
        from spacecraft_nodes.run.orchestrator import run_scenario
        from spacecraft_nodes.scenario import load_scenario
        lines = []
        res = run_scenario(load_scenario('step_response', ['duration_s=600']), {str(tmp_path / 'bag')!r},
                           log=lines.append, kill_after_ticks={{'controller': 150}})
        print(json.dumps({{'code': res.exit_code, 'error': res.error, 'ticks': res.ticks,
                          'log': lines}}))
    ''')
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=300,
                          env={**os.environ, 'ROS_DOMAIN_ID': str(test_domain)})
    doc = json.loads(proc.stdout.strip().splitlines()[-1])
    assert any('node processes forked' in line for line in doc['log']), doc['log']
    assert doc['code'] == 1 and "'controller' exited with code -9" in doc['error'], doc
    assert 150 <= doc['ticks'] < 6001
    from spacecraft_nodes.bag import read_bag

    run = read_bag(tmp_path / 'bag')
    assert len(run.get('/plant/state_truth')) >= 150
    assert {p.name for p in (tmp_path / 'bag' / 'logs').iterdir()} >= {'plant.log', 'network.log', 'controller.log'}
    assert [p.name for p in tmp_path.iterdir()] == ['bag']   # no staging directory left beside it
