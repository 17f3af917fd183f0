"""Nothing recorded is lost: SIGTERM/SIGHUP close the bag like Ctrl-C; after SIGKILL the bag is
recovered up to the last second; a stopped node is reported by name; truncated bags are rebuilt."""
from __future__ import annotations

import os
import shutil
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from spacecraft_nodes.bag import BagError, needs_recovery, read_bag, recover_bag
from spacecraft_nodes.run.orchestrator import run_scenario
from spacecraft_nodes.run.recorder import PENDING_CUSTOM_DATA
from spacecraft_nodes.scenario import load_scenario
from tests.graph_process import GraphProcess


def _start_run(bag: Path, *args: str) -> GraphProcess:
    """``spacecraft run step_response`` in a subprocess, its stderr collected by a thread."""
    return GraphProcess('run', 'step_response', '--expose', '--bag', str(bag), *args)


def _wait_for_bag_data(bag: Path, timeout_s: float = 60.0) -> None:
    """Until the recorder has pushed a first chunk of messages to the disk."""
    mcap = bag / f'{bag.name}.mcap'
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if mcap.is_file() and mcap.stat().st_size > 20000:
            return
        time.sleep(0.05)
    raise AssertionError(f'no data reached {mcap}')


@pytest.mark.parametrize('sig, code', [(signal.SIGTERM, 143), (signal.SIGHUP, 129)])
def test_sigterm_and_sighup_close_the_bag_like_ctrl_c(tmp_path, sig, code):
    bag = tmp_path / 'bag'
    run = _start_run(bag, '--set', 'duration_s=100000', '--realtime', '50')
    run.wait_for('running')
    _wait_for_bag_data(bag)
    run.proc.send_signal(sig)
    assert run.finish() == code, run.stderr
    assert 'Traceback' not in run.stderr
    assert f'interrupted ({signal.Signals(sig).name})' in run.stderr
    assert not needs_recovery(bag) and not (bag / PENDING_CUSTOM_DATA).exists()
    data = read_bag(bag)
    truth = data.get('/plant/state_truth')
    n = len(truth)
    # every tick recorded before the signal is in the closed bag: samples 0..n-1, none missing
    # (how many depends on the machine's speed, so only the first flushed chunk's worth is known)
    assert n >= 1 and data.counts['/plant/state_truth'] == n
    np.testing.assert_array_equal(np.rint(truth.stamp_s / 0.1).astype(int), np.arange(n))
    # and the bag ends on a whole tick: every sample of the last /clock was let through before it
    # closed.  Each of step_response's per-tick topics carries one message per tick, but the torque
    # applied over [t_k, t_k+1), published when tick k+1 starts, which the last tick has not.
    counts = {t: c for t, c in data.counts.items() if c and t != '/guidance/attitude_reference'}
    whole = {t: n for t in ('/clock', '/plant/state_truth', '/plant/measurement', '/controller/measurement',
                            '/network/link_stats', '/controller/torque_cmd', '/plant/torque_cmd')}
    # the link's health goes to /diagnostics once per second of simulation time (ticks 10, 20, ...)
    health = {'/diagnostics': (n - 1) // 10} if n > 10 else {}
    assert counts == {**whole, '/plant/torque_applied': n - 1, **health}, counts
    # the nodes ended on the orchestrator's SIGINT without aborting
    for log in (bag / 'logs').glob('*.log'):
        text = log.read_text()
        assert 'Fatal Python error' not in text and 'terminate called' not in text, (log, text)


class _ClockWatcher:
    """Subscribes to the graph's /clock and keeps (wall time, simulation time) of every tick."""

    def __init__(self):
        import rclpy
        from rclpy.experimental import EventsExecutor
        from rosgraph_msgs.msg import Clock

        from spacecraft_nodes.graph.contract import load_contract

        self.samples: list[tuple[float, float]] = []
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node('clock_watcher', context=self.ctx, enable_rosout=False)
        self.node.create_subscription(Clock, '/clock', self._on_clock, load_contract().topic('/clock').qos.profile())
        self.executor = EventsExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self._stop = False
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _on_clock(self, msg) -> None:
        self.samples.append((time.monotonic(), msg.clock.sec + msg.clock.nanosec * 1e-9))

    def _spin(self) -> None:
        while not self._stop:
            self.executor.spin_once(timeout_sec=0.05)

    def sim_time_at(self, wall: float) -> float:
        return max((s for w, s in self.samples if w <= wall), default=-1.0)

    def close(self) -> None:
        """Leave (idempotent).  Call it while the graph still runs: Fast DDS 3.2 can deadlock
        destroying a participant while its discovery thread removes the endpoints of a graph
        that has just died (seen here: ``DomainParticipant::set_listener`` spinning against
        ``on_writer_discovery``), and the test would never end."""
        import rclpy

        if self._stop:
            return
        self._stop = True
        self.thread.join(timeout=5)
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)


def test_after_sigkill_of_the_orchestrator_the_recovered_bag_holds_every_tick_but_the_last_second(tmp_path):
    bag = tmp_path / 'bag'
    watcher = _ClockWatcher()
    try:
        run = _start_run(bag, '--set', 'duration_s=100000', '--set', 'noise.enabled=false', '--realtime', '20')
        run.wait_for('running')
        _wait_for_bag_data(bag)
        deadline = time.monotonic() + 60
        while watcher.sim_time_at(time.monotonic()) < 30.0 and time.monotonic() < deadline:
            time.sleep(0.05)  # until the graph has run 30 s of simulation time (~1.5 s of wall time)
        nodes = [run.child(m) for m in ('plant_node', 'network_node', 'controller_node')]
        watcher.close()   # (before the kill: see its docstring)
        t_kill = time.monotonic()
        run.proc.kill()
        run.finish()
        must_hold_s = watcher.sim_time_at(t_kill - 1.0)
    finally:
        watcher.close()
    assert must_hold_s >= 0.0
    assert needs_recovery(bag)
    recovery = recover_bag(bag)
    assert recovery.messages > 0 and (bag / 'logs').is_dir()
    data = read_bag(bag)
    truth = data.get('/plant/state_truth')
    ticks = np.round(truth.stamp_s / 0.1).astype(int)
    np.testing.assert_array_equal(ticks, np.arange(len(ticks)))  # every tick, none missing
    assert truth.stamp_s[-1] >= must_hold_s - 1e-9, (truth.stamp_s[-1], must_hold_s)
    assert data.scenario['name'] == 'step_response'  # the custom data survived
    # the node processes died with the orchestrator (PR_SET_PDEATHSIG)
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and any(_alive(pid) for pid in nodes):
        time.sleep(0.1)
    assert not any(_alive(pid) for pid in nodes)


def _alive(pid: int) -> bool:
    try:
        state = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state not in ('Z', 'X')


@pytest.mark.parametrize('realtime', [None, '2'])
def test_a_stopped_node_is_reported_by_name_within_the_stall_timeout(tmp_path, realtime):
    bag = tmp_path / 'bag'
    run = _start_run(bag, '--set', 'duration_s=100000', '--stall-timeout', '3',
               *(('--realtime', realtime) if realtime else ()))
    run.wait_for('running')
    _wait_for_bag_data(bag) if realtime is None else run.wait_for('t=0.000 s: reference')
    controller = run.child('controller_node')
    os.kill(controller, signal.SIGSTOP)
    try:
        code = run.finish(timeout_s=120)
    finally:
        try:
            os.kill(controller, signal.SIGCONT)
        except ProcessLookupError:
            pass
    assert code == 1, run.stderr
    assert 'stalled' in run.stderr and 'for 3 s, waiting for controller' in run.stderr, run.stderr
    assert 'Traceback' not in run.stderr
    assert len(read_bag(bag).get('/plant/state_truth')) > 0


@pytest.fixture(scope='module')
def closed_bag(tmp_path_factory):
    """A closed bag whose recorder ended a chunk at every tick (SYNC_PERIOD_S = 0)."""
    bag = tmp_path_factory.mktemp('closed') / 'bag'
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr('spacecraft_nodes.run.recorder.SYNC_PERIOD_S', 0.0)
        res = run_scenario(load_scenario('step_response', ['duration_s=20']), bag, in_process=True,
                           log=lambda m: None)
    assert res.ok, res.error
    return bag


def _kill_copy(src: Path, dst: Path, keep_fraction: float) -> Path:
    """A copy of bag ``src`` as a SIGKILL leaves it: the custom data the recorder wrote at open,
    no metadata.yaml, the MCAP file cut short."""
    shutil.copytree(src, dst)
    (dst / PENDING_CUSTOM_DATA).write_text(yaml.safe_dump(read_bag(src).custom))
    (dst / 'metadata.yaml').unlink()
    (dst / f'{src.name}.mcap').rename(dst / f'{dst.name}.mcap')
    mcap = dst / f'{dst.name}.mcap'
    data = mcap.read_bytes()
    mcap.write_bytes(data[:int(len(data) * keep_fraction)])
    return dst


def test_recover_keeps_every_complete_chunk_and_read_bag_recovers_by_itself(closed_bag, tmp_path):
    from mcap.reader import make_reader

    original = read_bag(closed_bag)
    with open(closed_bag / 'bag.mcap', 'rb') as fh:
        chunks = list(make_reader(fh).get_summary().chunk_indexes)
    cut = _kill_copy(closed_bag, tmp_path / 'cut', 0.6)
    size = (cut / 'cut.mcap').stat().st_size
    complete = [c for c in chunks if c.chunk_start_offset + c.chunk_length <= size]
    assert 0 < len(complete) < len(chunks)
    assert needs_recovery(cut)
    data = read_bag(cut)  # recovers first
    assert not needs_recovery(cut) and (cut / 'cut.mcap.damaged').is_file()
    truth, ref = data.get('/plant/state_truth'), original.get('/plant/state_truth')
    n = len(truth)
    assert 0 < n < len(ref)
    assert truth.stamp_s[-1] * 1e9 <= max(c.message_end_time for c in complete) + 1
    np.testing.assert_array_equal(truth.values, ref.values[:n])  # the same samples, bit for bit
    assert data.custom == original.custom


def test_recover_a_bag_whose_metadata_is_missing_but_whose_mcap_is_whole(closed_bag, tmp_path):
    whole = _kill_copy(closed_bag, tmp_path / 'whole', 1.0)
    recovered = recover_bag(whole)
    assert recovered.messages == sum(read_bag(closed_bag).counts.values())
    assert read_bag(whole).counts == read_bag(closed_bag).counts


def test_recover_names_what_it_cannot_do(tmp_path):
    with pytest.raises(BagError, match='no MCAP file to recover'):
        recover_bag(tmp_path)


