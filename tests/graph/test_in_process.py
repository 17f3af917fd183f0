"""The node graph in one process (EventsExecutor): behaviour, contract, determinism."""
from __future__ import annotations

import collections
import time

import numpy as np
import pytest
import rclpy
from rclpy.experimental import EventsExecutor
from rclpy.parameter import Parameter

from spacecraft_nodes.analysis import analyze
from spacecraft_nodes.bag import read_bag
from spacecraft_nodes.graph.contract import load_contract
from spacecraft_nodes.core.loop import simulate_loop
from spacecraft_nodes.live.observer import Observer, watch
from spacecraft_nodes.run.orchestrator import run_scenario, scenario_roles
from spacecraft_nodes.scenario import load_scenario, node_parameters
from tests.bag_messages import data_messages


def _run(tmp_path, name='bag', overrides=(), **kw):
    s = load_scenario('step_response', list(overrides))
    res = run_scenario(s, tmp_path / name, in_process=True, log=lambda m: None, **kw)
    assert res.ok, res.error
    assert res.ticks == s.n_ticks
    return s, res


def test_step_response_in_process_meets_the_report(tmp_path):
    _, res = _run(tmp_path)
    doc = analyze(res.bag_dir)
    for axis in ('roll', 'pitch', 'yaw'):
        m = doc['control'][axis]
        assert m['overshoot_pct'] == pytest.approx(1.5, abs=0.2)
        assert 37.0 <= m['settling_s'] <= 39.0
        assert abs(m['final_error_deg']) < 0.01
    contract = load_contract()
    assert set(doc['messages']) <= {t.name for t in contract.recorded()}
    for topic in ('/clock', '/plant/measurement', '/controller/measurement', '/controller/torque_cmd',
                  '/plant/torque_cmd', '/plant/state_truth', '/guidance/attitude_reference'):
        assert doc['messages'][topic] > 0


def test_graph_equals_the_pure_core_loop_bit_for_bit(tmp_path):
    s, res = _run(tmp_path, overrides=['noise.enabled=true', 'duration_s=20', 'seed=5',
                                       'plant.initial_attitude_deg=[1.0,-2.0,0.5]'])
    run = read_bag(res.bag_dir)
    p = node_parameters(s)
    ref = simulate_loop(p['plant'], p['controller'], s.n_ticks, s.sample_time_s,
                        {0: np.deg2rad(s.events[0].attitude_deg)})
    np.testing.assert_array_equal(run.get('/plant/state_truth').values, ref.x)
    np.testing.assert_array_equal(run.get('/plant/measurement').values, ref.y)
    np.testing.assert_array_equal(run.get('/controller/torque_cmd').values, ref.u)
    np.testing.assert_allclose(run.get('/plant/state_truth').stamp_s, ref.t_s, atol=1e-9)



def test_same_seed_gives_the_same_bag_message_for_message(tmp_path):
    over = ['noise.enabled=true', 'duration_s=10', 'link.uplink.drop_probability=0.2',
            'link.downlink.delay_ticks=1']
    _, a = _run(tmp_path, 'a', over)
    _, b = _run(tmp_path, 'b', over)
    _, c = _run(tmp_path, 'c', over + ['seed=99'])
    ma, mb, mc = data_messages(a.bag_dir), data_messages(b.bag_dir), data_messages(c.bag_dir)
    assert ma == mb
    assert ma != mc


def test_link_delay_and_drops_do_not_stall_the_lockstep(tmp_path):
    s, res = _run(tmp_path, overrides=['duration_s=30', 'link.uplink.delay_ticks=3',
                                       'link.uplink.drop_probability=0.25', 'link.downlink.delay_ticks=2'])
    run = read_bag(res.bag_dir)
    n = s.n_ticks
    got = res.messages['/controller/measurement']
    assert res.messages['/plant/measurement'] == n
    assert 0.6 * n < got < 0.9 * n  # about 75 % of the samples survive, minus the 3 still in flight
    meas = run.get('/controller/measurement')
    # delayed: the first sample reaches the controller in slot 3, stamped with its own time 0
    assert meas.stamp_s[0] <= 0.3 and meas.log_s[0] >= 0.3 - 1e-9
    assert np.all(meas.log_s - meas.stamp_s >= 0.3 - 1e-9)
    cmd = run.get('/plant/torque_cmd')
    assert np.all(cmd.log_s - cmd.stamp_s >= 0.5 - 1e-9)  # 3 ticks up + 2 down


def test_bag_opens_with_the_mcap_reader(tmp_path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    _, res = _run(tmp_path, overrides=['duration_s=2'])
    mcap_file = next(res.bag_dir.glob('*.mcap'))
    topics = {}
    with open(mcap_file, 'rb') as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for _schema, channel, _message, msg in reader.iter_decoded_messages():
            topics[channel.topic] = topics.get(channel.topic, 0) + 1
            if channel.topic == '/plant/state_truth':
                assert list(msg.name) == ['p', 'q', 'r', 'phi', 'theta', 'psi']
    expected = {name for name, n in res.messages.items() if n > 0}
    assert set(topics) == expected
    assert {'/clock', '/plant/state_truth', '/controller/torque_cmd'} <= expected
    assert topics['/clock'] == 21


def test_nodes_publish_only_what_the_contract_lists(tmp_path):
    from spacecraft_nodes.graph.controller_node import ControllerNode
    from spacecraft_nodes.graph.network_node import NetworkNode
    from spacecraft_nodes.graph.plant_node import PlantNode
    from spacecraft_nodes.run.recorder import Recorder
    from spacecraft_nodes.run.sim_driver import SimDriver

    contract = load_contract()
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        s = load_scenario('step_response')
        params = node_parameters(s)
        rec = Recorder(tmp_path / 'bag', context=ctx)
        nodes = {
            'plant': PlantNode(parameter_overrides=[Parameter(k, value=v) for k, v in params['plant'].items()], context=ctx),
            'network': NetworkNode(context=ctx),
            'controller': ControllerNode(context=ctx),
            'sim_driver': SimDriver(s, rec, context=ctx),
            'recorder': rec,
        }
        ex = EventsExecutor(context=ctx)
        for n in nodes.values():
            ex.add_node(n)
        probe = nodes['sim_driver']
        # readiness is the graph's own state (every node's ack, every endpoint matched); the
        # deadline only stops a hung discovery and is far beyond any load
        deadline = time.monotonic() + 300
        while not probe.graph_ready() and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        assert probe.graph_ready(), probe.not_ready()
        for role, node in nodes.items():
            published = dict(probe.get_publisher_names_and_types_by_node(node.get_name(), '/'))
            allowed = {t.name: t.type for t in contract.published_by(role, include_infrastructure=True)}
            for topic, types in published.items():
                assert topic in allowed, f'{role} publishes {topic}, which is not in the contract'
                assert allowed[topic] in types, f'{role} publishes {topic} as {types}, contract says {allowed[topic]}'
            # and every non-infrastructure topic the contract gives the role is really published
            for t in contract.published_by(role):
                assert t.name in published, f'{role} should publish {t.name}'
        rec.close()
        ex.shutdown()
    finally:
        rclpy.try_shutdown(context=ctx)


def test_realistic_link_jitter_burst_loss_duplication_with_published_statistics(tmp_path):
    s, res = _run(tmp_path, overrides=[
        'duration_s=60', 'noise.enabled=true',
        'link.uplink.jitter_ticks=2', 'link.uplink.p_good_to_bad=0.05', 'link.uplink.p_bad_to_good=0.3',
        'link.uplink.duplicate_probability=0.1', 'link.downlink.latency_s=0.25'])
    run = read_bag(res.bag_dir)
    stats = run.get('/network/link_stats')
    assert len(stats) == s.n_ticks
    last = dict(zip(stats.columns, stats.values[-1]))
    assert last['uplink_offered'] == s.n_ticks
    assert last['uplink_delivered'] == res.messages['/controller/measurement']
    assert last['uplink_dropped'] > 0 and last['uplink_duplicated'] > 0 and last['uplink_reordered'] > 0
    # delay 0 and jitter uniform on {0, 1, 2} ticks: every value occurs, the mean is ~1 tick, and
    # the published mean is the mean of what the controller received (log time - sample stamp)
    meas = run.get('/controller/measurement')
    lat = np.rint((meas.log_s - meas.stamp_s) / 0.1).astype(int)
    assert set(lat.tolist()) == {0, 1, 2}
    assert last['uplink_mean_latency_ticks'] == pytest.approx(lat.mean(), rel=1e-9)
    assert last['uplink_mean_latency_ticks'] == pytest.approx(1.0, abs=0.15)   # ~4 standard errors
    # latency_s = 0.25 s rounds up to 3 ticks on the downlink
    cmd = run.get('/plant/torque_cmd')
    np.testing.assert_allclose(cmd.log_s - cmd.stamp_s >= 0.3 - 1e-9, True)
    # the controller ignores duplicates and stale samples: one command per distinct fresh sample
    assert res.messages['/controller/torque_cmd'] < len(meas)
    assert np.all(np.diff(run.get('/controller/torque_cmd').stamp_s) > 0)


def test_clock_has_only_the_subscriptions_the_contract_lists(tmp_path, test_domain):
    """The graph's nodes take simulation time from ``/clock`` and the stamps, never from a ROS
    clock: a hidden ``/clock`` subscription (sim time's TimeSource) would add a callback per node
    and tick to the lockstep's work.  In a domain of its own, so that no participant of an earlier
    test is still in the graph."""
    from spacecraft_nodes.run.orchestrator import _in_process_nodes, _role_parameters, scenario_roles
    from spacecraft_nodes.run.recorder import Recorder

    s = load_scenario('step_response')
    roles = scenario_roles(s)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        rec = Recorder(tmp_path / 'bag', context=ctx)
        nodes = _in_process_nodes(_role_parameters(s, roles), roles, ctx)
        # the process's own endpoints are in its graph cache as soon as they are created
        names = sorted(i.node_name for i in rec.get_subscriptions_info_by_topic('/clock'))
        expected = sorted([*load_contract().topic('/clock').subscribers, 'recorder'])
        assert names == expected
        for n in nodes:
            n.destroy_node()
        rec.close()
    finally:
        rclpy.try_shutdown(context=ctx)


class _Subscribers(Observer):
    """Notes, as the run starts, which nodes subscribe to some topics over DDS."""

    def __init__(self, topics):
        super().__init__()
        self.topics = topics
        self.names: dict[str, list[str]] = {}

    def subscribe(self, node, topics) -> None:
        self.names = {t: sorted(i.node_name for i in node.get_subscriptions_info_by_topic(t))
                      for t in self.topics}


def test_the_recorder_takes_its_process_s_messages_by_call_and_records_the_same_bag(tmp_path):
    """In one process every node hands the recorder its messages by a call; across processes the
    driver does, and the node processes send theirs with their acks: in neither is the recorder
    a DDS subscriber of a lockstep topic.  Both record the same bag, message for message."""
    s = load_scenario('step_response', ['noise.enabled=true', 'duration_s=20', 'link.uplink.drop_probability=0.2',
                                        'link.downlink.delay_ticks=1', 'link.downlink.jitter_ticks=2'])
    watched = ('/clock', '/plant/state_truth', '/plant/measurement', '/controller/torque_cmd', '/sim/command')
    single_subs, multi_subs = _Subscribers(watched), _Subscribers(watched)
    single = run_scenario(s, tmp_path / 'single', in_process=True, log=lambda m: None, observer=single_subs)
    multi = run_scenario(s, tmp_path / 'multi', log=lambda m: None, observer=multi_subs)
    assert single.ok and multi.ok, (single.error, multi.error)
    assert data_messages(single.bag_dir) == data_messages(multi.bag_dir)
    contract = load_contract()
    for topic in watched[:-1]:
        assert 'recorder' not in single_subs.names[topic], single_subs.names
        assert set(single_subs.names[topic]) == set(contract.topic(topic).subscribers) & set(scenario_roles(s))
        # (the recorder runs in the watcher's process: its subscriptions would be listed at once)
        assert 'recorder' not in multi_subs.names[topic], multi_subs.names
    # not a lockstep topic (anyone may command): always over DDS
    assert 'recorder' in single_subs.names['/sim/command']


class _TruthWatcher(Observer):
    """Watches /plant/state_truth from the orchestrator's process, as a live view does."""

    def subscribe(self, node, topics) -> None:
        self.got = []
        watch(node, load_contract().topic('/plant/state_truth'), self.got.append, raw=True)


def test_a_topic_no_node_reads_goes_out_on_dds_only_while_someone_outside_listens(tmp_path, monkeypatch):
    """In one process the recorder takes every message by a call: the true state and the applied
    torque have no reader in the graph.  With a watcher matched the state goes out on DDS each
    tick; the torque, which nobody watches, never does.  Both are recorded all the same."""
    sent = collections.Counter()
    publish = rclpy.publisher.Publisher.publish

    def counted(self, msg):
        sent[self.topic_name] += 1
        return publish(self, msg)
    monkeypatch.setattr(rclpy.publisher.Publisher, 'publish', counted)
    watcher = _TruthWatcher()
    s, res = _run(tmp_path, overrides=['duration_s=20'], observer=watcher)
    run = read_bag(res.bag_dir)
    n = s.n_ticks
    assert len(run.get('/plant/state_truth').values) == n and len(run.get('/plant/torque_applied').values) == n - 1
    assert sent['/plant/torque_applied'] == 0
    # (a watcher matched before the first tick; its matched event is heard within a few ticks)
    assert n - 10 <= sent['/plant/state_truth'] <= n and watcher.got
    assert sent['/plant/measurement'] == n          # read by the network node: always sent
