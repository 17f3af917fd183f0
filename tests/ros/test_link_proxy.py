"""The link proxy between two plain rclpy nodes that know nothing of this project."""
from __future__ import annotations

import time

import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import Imu, JointState

from spacecraft_nodes import cli
from spacecraft_nodes.core.link import LinkDirection, LinkParameters
from spacecraft_nodes.core.rng import stream
from spacecraft_nodes.proxy.core import (OK, Corruption, ProxyConfig, ProxyError, Route, get_field,
                                         parse_link_settings, parse_route, set_field)
from spacecraft_nodes.proxy.link_proxy import LinkProxy

N = 40
T_S = 0.1            # the talker's sample period (its header stamps)
BIAS = 0.5           # rad/s on angular_velocity.x from t = 2 s
ATTACK = {'kind': 'bias', 'channels': ['angular_velocity.x'], 'start_s': 2.0, 'magnitude': BIAS}
STUCK = {'kind': 'stuck', 'channel': 'angular_velocity.y', 'start_s': 3.0}
STALL_S = 30.0


# -- the pure part --------------------------------------------------------------------------------

def test_routes_and_link_settings_are_parsed_and_bad_ones_refused():
    assert parse_route('imu:=/imu_raw') == Route('/imu', '/imu_raw')
    with pytest.raises(ProxyError, match='expected TOPIC:=SOURCE'):
        parse_route('/imu')
    with pytest.raises(ProxyError, match='must differ'):
        parse_route('/imu:=/imu')
    assert parse_link_settings(['delay_ticks=3', 'drop_probability=0.25']) == LinkParameters(
        delay_ticks=3, drop_probability=0.25)
    with pytest.raises(ProxyError, match='FIELD one of delay_ticks'):
        parse_link_settings(['delay=3'])
    with pytest.raises(ProxyError, match=r'--link: drop_probability must lie in \[0, 1\]'):
        parse_link_settings(['drop_probability=2'])
    with pytest.raises(ProxyError, match="channels 'x' is not one of the --field paths"):
        ProxyConfig((Route('/a', '/b'),), fields=('angular_velocity.z',),
                    attacks=({'kind': 'bias', 'channels': ['x'], 'start_s': 0, 'magnitude': 1},))


def test_fields_are_read_and_written_by_path():
    msg = Imu()
    set_field(msg, 'angular_velocity.x', 1.25)
    set_field(msg, 'orientation_covariance[4]', 2.0)
    set_field(msg, 'header.stamp.sec', 7.4)           # an integer field gets the rounded value
    assert get_field(msg, 'angular_velocity.x') == 1.25 and msg.orientation_covariance[4] == 2.0
    assert msg.header.stamp.sec == 7
    with pytest.raises(ProxyError, match="Imu has no such field"):
        get_field(msg, 'angular_velocity.w')
    with pytest.raises(ProxyError, match='not a number in Imu'):
        get_field(msg, 'header.frame_id')


def test_corruption_applies_faults_then_attacks_with_their_ground_truth():
    c = Corruption(('angular_velocity.x', 'angular_velocity.y'), [ATTACK], [STUCK])
    y0 = np.array([0.1, 0.2])
    np.testing.assert_array_equal(c.apply(1.9, y0)[1], [0.0, 0.0])
    out, a = c.apply(2.0, y0)
    np.testing.assert_allclose(out, [0.1 + BIAS, 0.2]) and np.testing.assert_allclose(a, [BIAS, 0.0])
    c.apply(3.0, [0.3, 0.4])                                  # y stuck at its value at onset
    out, a = c.apply(3.1, [0.5, 0.6])
    np.testing.assert_allclose(out, [0.5 + BIAS, 0.4]) and np.testing.assert_allclose(a, [BIAS, -0.2])


# -- two plain rclpy nodes and the proxy between them ----------------------------------------------

class _Graph:
    def __init__(self, config: ProxyConfig):
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        self.talker = rclpy.create_node('imu_driver', context=self.ctx)
        self.listener = rclpy.create_node('attitude_filter', context=self.ctx)
        self.pub = self.talker.create_publisher(Imu, '/imu_raw', 100)       # remapped: /imu -> /imu_raw
        self.received: list[Imu] = []
        self.truth: list[JointState] = []
        self.stats: list[JointState] = []
        self.sub = self.listener.create_subscription(Imu, '/imu', self.received.append, 100)
        self.listener.create_subscription(JointState, '/link_proxy/imu/attack_truth', self.truth.append, 100)
        self.listener.create_subscription(JointState, '/link_proxy/imu/link_stats', self.stats.append, 100)
        self.diagnostics: list[DiagnosticArray] = []
        self.listener.create_subscription(DiagnosticArray, '/diagnostics', self.diagnostics.append, 100)
        self.proxy = LinkProxy(config, context=self.ctx)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        for n in (self.talker, self.listener, self.proxy):
            self.ex.add_node(n)

    def spin_until(self, predicate) -> bool:
        """Spin until ``predicate()``; give up only when nothing has changed for STALL_S."""
        last, seen = time.monotonic(), None
        while not predicate():
            now = (len(self.received), len(self.truth), self.proxy.routes[0].wired)
            if now != seen:
                seen, last = now, time.monotonic()
            if time.monotonic() - last > STALL_S:
                return False
            self.ex.spin_once(timeout_sec=0.01)
        return True

    def run(self) -> None:
        # the proxy learns /imu_raw's type from the graph, then every endpoint matches
        assert self.spin_until(lambda: self.proxy.routes[0].wired and self.pub.get_subscription_count() >= 1
                               and self.sub.get_publisher_count() >= 1)
        for k in range(N):
            msg = Imu()
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(round(k * T_S * 1e9), 10**9)
            msg.header.frame_id = f'imu_{k}'
            msg.angular_velocity.x, msg.angular_velocity.y = 0.01 * k, -0.02 * k
            self.pub.publish(msg)
        link = self.proxy.routes[0].link
        truths = N if self.proxy.routes[0].corruption.active else 0
        assert self.spin_until(lambda: link.stats.offered == N and link.in_flight == 0
                               and len(self.received) == link.stats.delivered and len(self.truth) == truths)

    def final_diagnostic(self) -> dict:
        """The route's diagnostic status once every message went through (as a dict)."""
        def final():
            for array in reversed(self.diagnostics):
                status = array.status[0]
                values = {kv.key: kv.value for kv in status.values}
                if values.get('offered') == str(N):
                    return {'level': status.level[0] if isinstance(status.level, bytes) else status.level,
                            'name': status.name, 'message': status.message, **values}
            return None
        self.proxy.publish_diagnostics()
        assert self.spin_until(lambda: final() is not None)
        return final()

    def close(self) -> None:
        self.ex.shutdown()
        for n in (self.talker, self.listener, self.proxy):
            n.destroy_node()
        rclpy.try_shutdown(context=self.ctx)


def test_the_proxy_delays_and_attacks_what_a_plain_publisher_sends_a_plain_subscriber():
    config = ProxyConfig((parse_route('/imu:=/imu_raw'),), link=LinkParameters(delay_ticks=3), tick_s=0.01,
                         fields=('angular_velocity.x', 'angular_velocity.y'), attacks=(ATTACK,), faults=(STUCK,))
    g = _Graph(config)
    try:
        g.run()
        health = g.final_diagnostic()
    finally:
        g.close()
    assert health['name'] == 'link_proxy: /imu' and health['level'] == OK
    assert health['delivered'] == str(N) and health['dropped'] == '0'
    assert [m.header.frame_id for m in g.received] == [f'imu_{k}' for k in range(N)]
    t = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in g.received])
    x = np.array([m.angular_velocity.x for m in g.received])
    y = np.array([m.angular_velocity.y for m in g.received])
    k = np.arange(N)
    np.testing.assert_allclose(x, 0.01 * k + np.where(t >= 2.0 - 1e-9, BIAS, 0.0), atol=1e-12)
    np.testing.assert_allclose(y, np.where(k >= 30, -0.02 * 30, -0.02 * k), atol=1e-12)
    truth = np.array([list(m.position) for m in g.truth])
    assert list(g.truth[0].name) == ['angular_velocity.x', 'angular_velocity.y']
    np.testing.assert_allclose(truth[:, 0], np.where(k >= 20, BIAS, 0.0), atol=1e-12)
    np.testing.assert_allclose(truth[:, 1], np.where(k >= 30, -0.02 * 30 + 0.02 * k, 0.0), atol=1e-12)
    last = dict(zip(g.stats[-1].name, g.stats[-1].position))
    assert last['offered'] == N and last['delivered'] == N and last['mean_latency_ticks'] >= 3


def test_losses_are_the_seeded_link_models_own():
    params = LinkParameters(drop_probability=0.2, p_good_to_bad=0.1, p_bad_to_good=0.4,
                            duplicate_probability=0.1)
    config = ProxyConfig((parse_route('/imu:=/imu_raw'),), link=params, tick_s=0.01, seed=11)
    g = _Graph(config)
    try:
        g.run()
        health = g.final_diagnostic()
    finally:
        g.close()
    assert health['dropped'] == str(g.proxy.routes[0].link.stats.dropped)
    # the same link direction, offline, from the same seed: which samples are lost or doubled
    # depends only on the draws per offered message (no jitter, so not on the slots)
    ref = LinkDirection(params=params, rng=stream(11, 'proxy/link/imu'))
    for k in range(N):
        ref.offer(0, f'imu_{k}')
    expected = ref.release(0)
    assert [m.header.frame_id for m in g.received] == expected
    assert 0 < ref.stats.dropped < N and ref.stats.duplicated > 0
    assert g.truth == []        # no fields named: nothing corrupted, no ground truth to publish


def test_the_command_refuses_bad_input_with_exit_code_2(capfd):
    assert cli.main(['link', '--proxy', '/imu:=/imu_raw', '--link', 'delay_ticks=-1']) == 2
    assert 'error: --link: delay_ticks must be an integer >= 0' in capfd.readouterr().err
    assert cli.main(['link', '--proxy', '/imu:=/imu_raw', '--field', 'angular_velocity.x',
                     '--attack', '{"kind": "bias"']) == 2
    assert 'not valid JSON' in capfd.readouterr().err


def test_spacecraft_link_as_its_own_process_serves_the_topic_from_its_source():
    """The command line: rcl must not take ``/imu:=/imu_raw`` for a remapping of the proxy itself."""
    from tests.graph_process import GraphProcess

    proxy = GraphProcess('link', '--proxy', '/imu:=/imu_raw', '--link', 'delay_ticks=2', '--field',
                         'angular_velocity.z', '--attack',
                         '{"kind": "bias", "channels": ["angular_velocity.z"], "start_s": 0, "magnitude": 0.25}')
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node('plain_driver', context=ctx)
    got: list[Imu] = []
    pub = node.create_publisher(Imu, '/imu_raw', 100)
    sub = node.create_subscription(Imu, '/imu', got.append, 100)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    try:
        proxy.wait_for('/imu_raw -> link -> /imu')
        deadline = time.monotonic() + 120     # a hung discovery only; progress is the messages
        while not (pub.get_subscription_count() and sub.get_publisher_count()) and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        for k in range(5):
            msg = Imu()
            msg.header.stamp.sec = k
            msg.angular_velocity.z = 0.125 * k
            pub.publish(msg)
        while len(got) < 5 and time.monotonic() < deadline and proxy.alive():
            ex.spin_once(timeout_sec=0.05)
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
        proxy.end()
    assert [(m.header.stamp.sec, m.angular_velocity.z) for m in got] == [(k, 0.125 * k + 0.25) for k in range(5)]
