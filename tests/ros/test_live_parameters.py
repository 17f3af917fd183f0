"""Live link and attack settings as ROS parameters of the network node (SetParameters), the
status service listing what is in force, and the refusal of every other node's parameters while
it runs (graph/read_only.py)."""
from __future__ import annotations

import json

import numpy as np
import pytest

from spacecraft_nodes.bag import read_bag
from spacecraft_nodes.errors import CommandError
from spacecraft_nodes.graph.commands import Command
from spacecraft_nodes.graph.live_parameters import (PARAMETER_ITEM, ActiveItems, commands_for, is_live,
                                                    refusal)
from tests.graph_process import GraphProcess
from tests.probe import GraphProbe

ROLL_BIAS = '{"type": "bias", "sensor": 4, "bias_deg": 5.0}'


# -- the pure part: parameter changes -> live commands -------------------------------------------

def test_link_parameters_become_one_link_command_per_direction():
    got = commands_for({'link.uplink.delay_ticks': 2, 'link.uplink.drop_probability': 0.1,
                        'link.downlink.jitter_ticks': 1}, running_attacks=())
    assert got == [
        {'kind': 'link', 'action': 'start', 'name': PARAMETER_ITEM,
         'spec': {'direction': 'uplink', 'delay_ticks': 2, 'drop_probability': 0.1}},
        {'kind': 'link', 'action': 'start', 'name': PARAMETER_ITEM,
         'spec': {'direction': 'downlink', 'jitter_ticks': 1}}]


def test_attack_parameters_start_change_and_stop_a_live_attack():
    assert commands_for({'sensor_attack.roll': ROLL_BIAS}, ()) == [
        {'kind': 'sensor_attack', 'action': 'start', 'name': 'roll', 'spec': json.loads(ROLL_BIAS)}]
    assert commands_for({'sensor_attack.roll': ROLL_BIAS}, {'roll'})[0]['action'] == 'change'
    assert commands_for({'sensor_attack.roll': ''}, {'roll'}) == [
        {'kind': 'sensor_attack', 'action': 'stop', 'name': 'roll', 'spec': {}}]


@pytest.mark.parametrize('changes, reason', [
    ({'link.uplink.drop_probability': 1.5}, r'^link\.uplink\.drop_probability: Input should be less than or equal to 1'),
    ({'link.downlink.delay_ticks': -1}, r'^link\.downlink\.delay_ticks: Input should be greater than or equal to 0'),
    ({'seed': 5}, r'^seed: fixed while the node runs; live: link\.<uplink\|downlink>\.<delay_ticks'),
    ({'link.security.enabled': False}, r'^link\.security\.enabled: fixed while the node runs'),
    ({'sensor_attack.roll': '{"type": "bias"'}, r'^sensor_attack\.roll: not valid JSON'),
    ({'sensor_attack.roll': '[1]'}, r'^sensor_attack\.roll: expected a JSON object, got list'),
    ({'sensor_attack.roll': 3}, r'^sensor_attack\.roll: a JSON object as a string'),
    ({'sensor_attack.roll': ''}, r"^sensor_attack\.roll: no live sensor attack named 'roll' is running"),
    ({'sensor_attack.roll': '{"type": "laser", "sensor": 4}'}, r'^sensor_attack\.roll: type'),
    ({'sensor_attack.r o': ROLL_BIAS}, r'^sensor_attack\.r o: name: String should match pattern'),
])
def test_bad_values_are_refused_with_a_reason_naming_the_parameter(changes, reason):
    with pytest.raises(CommandError, match=reason):
        commands_for(changes, ())


def test_only_link_and_attack_parameters_are_live():
    assert is_live('link.uplink.loss_bad') and is_live('sensor_attack.x')
    assert not any(is_live(n) for n in ('link.uplink.latency_s', 'link.both.delay_ticks', 'sensor_attack.',
                                        'sensor_attacks.count', 'sample_time_s'))
    assert refusal('seed').startswith('seed: fixed')


def test_active_items_follow_the_applied_commands():
    active = ActiveItems()

    def cmd(kind, action, name, spec=None):
        return Command(kind=kind, action=action, name=name, spec=spec or {})

    active.applied(cmd('sensor_attack', 'start', 'roll', {'type': 'bias'}), 10)
    active.applied(cmd('sensor_attack', 'change', 'roll', {'type': 'ramp'}), 12)
    active.applied(cmd('link', 'start', 'a', {'delay_ticks': 1}), 13)
    active.applied(cmd('link', 'start', 'b', {'jitter_ticks': 1}), 14)
    assert active.items() == [
        {'kind': 'link', 'name': 'a', 'spec': {'delay_ticks': 1}, 'since_tick': 13, 'changed_tick': 13},
        {'kind': 'link', 'name': 'b', 'spec': {'jitter_ticks': 1}, 'since_tick': 14, 'changed_tick': 14},
        {'kind': 'sensor_attack', 'name': 'roll', 'spec': {'type': 'ramp'}, 'since_tick': 10, 'changed_tick': 12}]
    active.applied(cmd('link', 'stop', 'a'), 15)          # restores the scenario link: no link item left
    active.applied(cmd('sensor_attack', 'stop', 'roll'), 16)
    assert active.items() == [] and active.names('sensor_attack') == set()


# -- a live graph: rclpy SetParameters on the network node ---------------------------------------

class _Client:
    """SetParameters, GetParameters and /network/active from a plain rclpy node (the probe's)."""

    def __init__(self, probe, node='network'):
        from rcl_interfaces.srv import GetParameters, SetParameters
        from std_srvs.srv import Trigger

        self.probe = probe
        self.set = probe.node.create_client(SetParameters, f'/{node}/set_parameters')
        self.get = probe.node.create_client(GetParameters, f'/{node}/get_parameters')
        self.active = probe.node.create_client(Trigger, '/network/active')

    def _call(self, client, request):
        assert self.probe.wait(client.service_is_ready), f'{client.srv_name} not available'
        future = client.call_async(request)
        assert self.probe.wait(future.done), f'{client.srv_name}: no answer'
        return future.result()

    def set_parameter(self, name, value):
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter

        result = self._call(self.set, SetParameters.Request(
            parameters=[Parameter(name, value=value).to_parameter_msg()])).results[0]
        return result.successful, result.reason

    def get_parameter(self, name):
        from rcl_interfaces.srv import GetParameters
        from rclpy.parameter import parameter_value_to_python

        return parameter_value_to_python(self._call(self.get, GetParameters.Request(names=[name])).values[0])

    def what_is_active(self) -> dict:
        from std_srvs.srv import Trigger

        response = self._call(self.active, Trigger.Request())
        assert response.success
        return json.loads(response.message)


def _applied(probe, command_id):
    answers = [a for a in probe.answers if a.get('id') == command_id and a.get('status') == 'applied']
    return answers[0] if answers else None


def test_set_parameters_changes_the_link_and_the_attacks_of_a_running_graph(tmp_path):
    """An exposed multi-process graph (the roster is on): rclpy SetParameters calls change the
    uplink delay and start a sensor attack; bad values are refused with the reason; the bag shows
    each change acting from the tick the driver relayed it at."""
    bag = tmp_path / 'bag'
    run = GraphProcess('run', 'step_response', '--expose', '--set', 'duration_s=100000',
                       '--set', 'noise.enabled=false', '--bag', str(bag), '--realtime', '20')
    probe = GraphProbe('parameter_client')
    try:
        assert probe.wait_sim_time(1.0, alive=run.alive), run.stderr
        client = _Client(probe)
        ok, reason = client.set_parameter('link.uplink.drop_probability', 1.5)
        assert not ok and reason.startswith('link.uplink.drop_probability: Input should be less than or equal to 1')
        ok, reason = client.set_parameter('seed', 7)
        assert not ok and reason.startswith('seed: fixed while the node runs')
        for node in ('plant', 'controller'):     # node processes of their own: read only too
            assert _Client(probe, node).set_parameter('sample_time_s', 0.2) == (
                False, 'sample_time_s: read only while running; restart with --set sample_time_s=<value>')
        ok, reason = client.set_parameter('link.uplink.delay_ticks', 2.5)   # declared an integer
        assert not ok
        assert client.set_parameter('link.uplink.delay_ticks', 2) == (True, '')
        assert probe.wait(lambda: _applied(probe, 'param-1'), alive=run.alive), probe.answers
        assert client.set_parameter('sensor_attack.roll', ROLL_BIAS) == (True, '')
        assert probe.wait(lambda: _applied(probe, 'param-2'), alive=run.alive), probe.answers
        link_tick, attack_tick = _applied(probe, 'param-1')['tick'], _applied(probe, 'param-2')['tick']
        # the parameters follow what is in force, and the status service lists it
        assert client.get_parameter('link.uplink.delay_ticks') == 2
        assert json.loads(client.get_parameter('sensor_attack.roll')) == json.loads(ROLL_BIAS)
        active = client.what_is_active()
        assert active['link']['uplink']['delay_ticks'] == 2 and active['link']['downlink']['delay_ticks'] == 0
        assert [(i['kind'], i['name'], i['since_tick']) for i in active['live']] == [
            ('link', PARAMETER_ITEM, link_tick), ('sensor_attack', 'roll', attack_tick)]
        assert active['live'][1]['spec'] == json.loads(ROLL_BIAS)
        assert active['slot'] >= attack_tick - 1    # the plant's last sample: the tick before, or later
    finally:
        probe.close()
        run.interrupt()
    assert run.finish(timeout_s=60) == 130, run.stderr
    data = read_bag(bag)
    relayed = [json.loads(t) for t in _strings(bag, '/network/command')]
    assert [(c['id'], c['tick']) for c in relayed] == [('param-1', link_tick), ('param-2', attack_tick)]
    meas = data.get('/controller/measurement')
    latency_ticks = np.rint((meas.log_s - meas.stamp_s) / 0.1).astype(int)
    sent_tick = np.rint(meas.stamp_s / 0.1).astype(int)
    assert set(latency_ticks[sent_tick < link_tick]) == {0}
    assert set(latency_ticks[sent_tick >= link_tick]) == {2}
    truth = data.get('/network/attack_truth')
    t_tick = np.rint(truth.stamp_s / 0.1).astype(int)
    roll = truth.column(truth.columns[3])
    np.testing.assert_allclose(roll[t_tick < attack_tick], 0.0)
    np.testing.assert_allclose(np.degrees(roll[t_tick >= attack_tick]), 5.0)


def _strings(bag, topic):
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        return [reader.deserialize(raw, c.msgtype).data for c, _, raw in reader.messages(connections=conns)]


# -- every other node: read only while running -----------------------------------------------------

READ_ONLY = {   # node -> (one of its parameters, a value it would take if it were writable)
    'plant': ('seed', 99),
    'controller': ('controller.natural_frequency_rad_s', 2.5),
    'uio': ('uio.effectiveness_sigma', 0.5),
    'detector': ('detector.k_sigma', 9.0),
    'encoding_detector': ('encoding_detector.mu_factor', 3.0),
    'secure_estimator': ('secure_estimator.attacks', 2),
}


def test_every_node_but_the_network_refuses_set_parameters_with_a_reason(tmp_path):
    """One exposed graph with every graph role (in one process: seven node processes may not get
    ready in time on a loaded machine; the multi-process graph of the test above checks the plant
    and the controller): an rclpy SetParameters call on any node's parameter is refused with "read
    only while running; restart with --set"; the value stays; the graph keeps running; the network
    still takes its live parameters."""
    run = GraphProcess('run', 'uio_pitch_gyro_bias', '--expose', '--in-process', '--set', 'duration_s=100000',
                       '--set', 'secure_estimator.enabled=true', '--set', 'observer.enabled=true',
                       '--set', 'encoding_detector.enabled=true', '--bag', str(tmp_path / 'bag'),
                       '--realtime', '20')
    probe = GraphProbe('parameter_client')
    try:
        assert probe.wait_sim_time(0.5, alive=run.alive), run.stderr
        for node, (name, value) in READ_ONLY.items():
            client = _Client(probe, node)
            before = client.get_parameter(name)
            ok, reason = client.set_parameter(name, value)
            assert not ok, node
            assert reason == f'{name}: read only while running; restart with --set {name}=<value>', node
            assert client.get_parameter(name) == before != value, node
        ok, reason = _Client(probe, 'detector').set_parameter('use_sim_time', True)
        assert (ok, reason) == (False, 'use_sim_time: read only while running; set by the orchestrator for the run')
        assert _Client(probe).set_parameter('link.uplink.delay_ticks', 1) == (True, '')
        t_s = probe.sim_time_s
        assert probe.wait_sim_time(t_s + 1.0, alive=run.alive), run.stderr   # still running
    finally:
        probe.close()
        run.interrupt()
    assert run.finish(timeout_s=60) == 130, run.stderr
