"""The Foxglove bridge against a running graph, through the WebSocket protocol (no mock)."""
from __future__ import annotations

import asyncio
import threading

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from spacecraft_nodes.live.alarms import AlarmEdges, command_event
from spacecraft_nodes.live.bridge import EVENTS_TOPIC, FoxgloveServer, LiveBridge
from spacecraft_nodes.live.schemas import ros2msg_definition
from spacecraft_nodes.run.orchestrator import run_scenario, scenario_topics
from spacecraft_nodes.scenario import load_scenario
from tests.live.ws_client import collect

pytest.importorskip('websockets')
deserialize_cdr = get_typestore(Stores.ROS2_KILTED).deserialize_cdr


class _UntilEnough(LiveBridge):
    """The bridge, ending the run once the test has what it waited for."""

    def __init__(self, server):
        super().__init__(server)
        self.enough = threading.Event()

    def end_requested(self) -> bool:
        return self.enough.is_set()


def test_every_recorded_topic_is_a_channel_and_messages_flow(tmp_path):
    scenario = load_scenario('sse_rate_gyro_attack', ['duration_s=600'])
    server = FoxgloveServer(port=0)
    bridge = _UntilEnough(server)
    result = {}
    runner = threading.Thread(target=lambda: result.setdefault('run', run_scenario(
        scenario, tmp_path / 'bag', in_process=True, realtime=20.0, log=lambda m: None, observer=bridge)))
    runner.start()
    try:
        topics = ['/clock', '/plant/state_truth', '/secure_estimator/scores']
        channels, got = asyncio.run(collect(f'ws://127.0.0.1:{server.port}', topics, want=20))
    finally:
        bridge.enough.set()
        runner.join(60)
        server.stop()
    assert result['run'].exit_code == 0
    from spacecraft_nodes.graph.contract import load_contract

    recorded = {t.name for t in load_contract().recorded()} & set(scenario_topics(scenario))
    assert recorded <= set(channels)
    assert EVENTS_TOPIC in channels
    truth = channels['/plant/state_truth']
    assert (truth['encoding'], truth['schemaEncoding'], truth['schemaName']) == (
        'cdr', 'ros2msg', 'sensor_msgs/msg/JointState')
    assert truth['schema'] == ros2msg_definition('sensor_msgs/msg/JointState')
    # the payloads are CDR JointStates that decode with an independent reader, logged at sim time
    states = [deserialize_cdr(p, 'sensor_msgs/msg/JointState') for _, p in got['/plant/state_truth']]
    assert list(states[0].name) == ['p', 'q', 'r', 'phi', 'theta', 'psi']
    stamps = [s.header.stamp.sec + s.header.stamp.nanosec * 1e-9 for s in states]
    assert np.all(np.diff(stamps) > 0)
    log_s = np.array([t for t, _ in got['/plant/state_truth']]) * 1e-9
    np.testing.assert_allclose(log_s, stamps, atol=0.2)   # the tick's /clock, one sample period
    scores = deserialize_cdr(got['/secure_estimator/scores'][-1][1], 'sensor_msgs/msg/JointState')
    # six sensors, M = 1: only the subsets leaving out one gyro are observable candidates
    assert list(scores.name) == ['excl_1', 'excl_2', 'excl_3']


def test_alarm_edges_raise_once_and_clear():
    edges = AlarmEdges('/encoding_detector/alarm')
    assert edges.update(1.0, ['residual'], [0.0]) == []
    (raised,) = edges.update(1.1, ['residual'], [1.0])
    assert raised.level == 'warning' and 'raised on residual at 1.100 s' in raised.text
    assert edges.update(1.2, ['residual'], [1.0]) == []
    (cleared,) = edges.update(1.3, ['residual'], [0.0])
    assert cleared.level == 'info' and 'cleared' in cleared.text


def test_command_answers_become_events():
    ev = command_event(4.0, '{"id": "a", "kind": "sensor_attack", "action": "start", "name": "x", '
                            '"status": "rejected", "reason": "bad sensor"}')
    assert ev.level == 'warning' and 'rejected (bad sensor)' in ev.text
    assert command_event(1.0, 'not json') is None


def test_unknown_type_has_no_schema():
    with pytest.raises(KeyError, match='no ROS 2 message definition'):
        ros2msg_definition('nope_msgs/msg/Nothing')


def test_run_live_serves_the_private_graph_to_this_machine(tmp_path):
    """`spacecraft run --live` as a user starts it: the run moves into its own network namespace
    (as root) after opening the server's socket, so the client here still reaches it; Ctrl-C
    ends the run with the bag closed."""
    import os
    import re
    import signal
    import subprocess
    import sys
    import time

    bag = tmp_path / 'bag'
    log_path = tmp_path / 'run.log'
    with open(log_path, 'w') as log:
        proc = subprocess.Popen([sys.executable, '-m', 'spacecraft_nodes.cli', 'run', 'step_response',
                                 '--set', 'duration_s=600', '--realtime', '2', '--live', '--live-port', '0',
                                 '--bag', str(bag)], stdout=log, stderr=subprocess.STDOUT)
    try:
        url = None
        deadline = time.monotonic() + 60
        while url is None and time.monotonic() < deadline and proc.poll() is None:
            m = re.search(r'Foxglove WebSocket on (ws://\S+)', log_path.read_text())
            url = m.group(1) if m else time.sleep(0.1)
        assert url, f'the run never said where it serves the live view: {log_path.read_text()[-2000:]}'
        try:
            channels, got = asyncio.run(collect(url, ['/clock', '/plant/torque_applied'], want=10, timeout_s=120))
        except TimeoutError:
            raise AssertionError(f'no messages from the live run; its output:\n{log_path.read_text()[-3000:]}') from None
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=60)
    err = log_path.read_text()
    assert proc.returncode == 130, err[-2000:]
    assert '/guidance/attitude_reference' in channels
    torques = [deserialize_cdr(p, 'geometry_msgs/msg/WrenchStamped') for _, p in got['/plant/torque_applied']]
    assert all(np.isfinite(t.wrench.torque.x) for t in torques)
    assert (bag / 'metadata.yaml').exists()   # the bag was closed
    assert os.path.isdir(bag / 'logs')
