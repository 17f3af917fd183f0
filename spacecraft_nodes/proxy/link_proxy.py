"""``spacecraft link --proxy TOPIC:=SOURCE ...``: the emulated radio link and the attacker as a node
between any publisher and subscriber of any ROS 2 graph.

The node knows nothing of the graph it joins: for each route (:mod:`spacecraft_nodes.proxy.core`)
it learns the message type of ``SOURCE`` from the graph (or is told, ``--type``), subscribes to
it, and publishes on ``TOPIC`` what its link direction lets through.  The link is slotted by a
timer of ``tick_s`` on the node's clock (ROS time: sim time under ``use_sim_time``): a message is
offered in the current slot, and every slot releases what is due (a zero delay forwards at once).
Before the link, the fields it was told about (``--field``) get the attacks and faults of
:class:`~spacecraft_nodes.proxy.core.Corruption`; ``/link_proxy<TOPIC>/attack_truth`` records the
ground truth ``a`` of every message (one channel per field) and ``/link_proxy<TOPIC>/link_stats``
the link's statistics every slot, for ``ros2 bag record`` beside the graph's own topics; every
:data:`DIAGNOSTICS_PERIOD_S` the link health of each route goes to ``/diagnostics``
(``diagnostic_msgs/DiagnosticArray``, level by :func:`~spacecraft_nodes.proxy.core.link_health`,
the period's counts and the cumulative statistics as key-values), where Foxglove's diagnostics
panel and ``rqt_runtime_monitor`` read it.

Example (a camera-less robot's IMU through a lossy 50 ms link with a gyro bias from t = 20 s)::

    ros2 run my_robot imu_driver --ros-args -r /imu:=/imu_raw
    spacecraft link --proxy /imu:=/imu_raw --tick-s 0.01 --link delay_ticks=5 \\
        --link drop_probability=0.1 --field angular_velocity.z \\
        --attack '{"kind": "bias", "channels": ["angular_velocity.z"], "start_s": 20, "magnitude": 0.02}'
"""
from __future__ import annotations

import importlib

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from spacecraft_nodes.core.diagnostics import DIAGNOSTICS_TOPIC
from spacecraft_nodes.core.link import LinkDirection
from spacecraft_nodes.core.rng import stream
from spacecraft_nodes.proxy.core import (STATS_NAMES, ProxyConfig, ProxyError, Route, get_field, link_health,
                                         set_field, stats_topic, truth_topic)

__all__ = ['LinkProxy', 'message_class', 'DISCOVERY_PERIOD_S', 'DIAGNOSTICS_PERIOD_S', 'DIAGNOSTICS_TOPIC']

DISCOVERY_PERIOD_S = 0.1
DIAGNOSTICS_PERIOD_S = 1.0

_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


def message_class(type_name: str):
    """The Python class of ``package/msg/Name`` (``ProxyError`` if it is not installed)."""
    package, _, name = type_name.partition('/msg/')
    try:
        return getattr(importlib.import_module(f'{package}.msg'), name)
    except (ImportError, AttributeError, ValueError):
        raise ProxyError(f'message type {type_name!r} is not installed here') from None


def _stamp_s(msg) -> float | None:
    header = getattr(msg, 'header', None)
    stamp = getattr(header, 'stamp', None)
    return None if stamp is None else stamp.sec + stamp.nanosec * 1e-9


class _RouteLink:
    """One route's wiring: its subscription, publisher, link direction and corruption."""

    def __init__(self, node: 'LinkProxy', route: Route, index: int):
        self.node, self.route = node, route
        cfg = node.config
        self.link = LinkDirection(params=cfg.link, rng=stream(cfg.seed, f'proxy/link{route.topic}'))
        self.corruption = cfg.corruption()
        self.sub = self.pub = None
        self._reported = (0, 0, 0)      # offered, delivered, dropped at the last diagnostics
        self.pub_truth = node.create_publisher(JointState, truth_topic(route), _QOS)
        self.pub_stats = node.create_publisher(JointState, stats_topic(route), _QOS)

    @property
    def wired(self) -> bool:
        return self.pub is not None

    def wire(self, type_name: str, reliability=ReliabilityPolicy.RELIABLE) -> None:
        """Create the route's endpoints for ``type_name``; the subscription takes the source
        publisher's reliability (a best-effort sensor driver is not matched by a reliable reader)."""
        cls = message_class(type_name)
        if self.corruption.active:
            probe = cls()
            for path in self.corruption.fields:
                get_field(probe, path)     # every field exists in this type
        self.pub = self.node.create_publisher(cls, self.route.topic, _QOS)
        sub_qos = QoSProfile(depth=1000, reliability=reliability)
        self.sub = self.node.create_subscription(cls, self.route.source, self.on_message, sub_qos)
        self.node.get_logger().info(f'{self.route.source} -> link -> {self.route.topic} ({type_name})')

    def on_message(self, msg) -> None:
        if self.corruption.active:
            t_s = _stamp_s(msg)
            t_s = self.node.clock_s() if t_s is None else t_s
            y = [get_field(msg, p) for p in self.corruption.fields]
            out, a = self.corruption.apply(t_s, y)
            for path, value, delta in zip(self.corruption.fields, out, a):
                if delta != 0.0:
                    set_field(msg, path, value)
            truth = JointState(name=list(self.corruption.fields), position=[float(v) for v in a])
            header = getattr(msg, 'header', None)
            if header is not None and hasattr(header, 'stamp'):
                truth.header.stamp = header.stamp
            else:
                truth.header.stamp = self.node.get_clock().now().to_msg()
            self.pub_truth.publish(truth)
        self.link.offer(self.node.slot, msg)
        self.release()

    def release(self) -> None:
        for m in self.link.release(self.node.slot):
            self.pub.publish(m)

    def publish_stats(self) -> None:
        s = self.link.stats
        values = [s.offered, s.delivered, s.dropped, s.duplicated, s.reordered, self.link.in_flight,
                  s.mean_latency_ticks, float(self.link.bad_state)]
        msg = JointState(name=list(STATS_NAMES), position=[float(v) for v in values])
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.pub_stats.publish(msg)


    def diagnostic(self) -> DiagnosticStatus:
        """The route's health over the period since the last call (module docstring)."""
        s = self.link.stats
        now = (s.offered, s.delivered, s.dropped)
        offered, delivered, dropped = (a - b for a, b in zip(now, self._reported))
        self._reported = now
        level, message = link_health(offered, delivered, dropped) if self.wired else \
            (2, f'waiting for a publisher on {self.route.source}')
        values = {'period_offered': offered, 'period_delivered': delivered, 'period_dropped': dropped,
                  **dict(zip(STATS_NAMES, (s.offered, s.delivered, s.dropped, s.duplicated, s.reordered,
                                           self.link.in_flight, round(s.mean_latency_ticks, 3),
                                           int(self.link.bad_state))))}
        return DiagnosticStatus(level=bytes([level]), name=f'{self.node.get_name()}: {self.route.topic}',
                                message=message, hardware_id=self.route.source,
                                values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])


class LinkProxy(Node):
    """The proxy node (module docstring); ``config`` is a :class:`~spacecraft_nodes.proxy.core.ProxyConfig`."""

    def __init__(self, config: ProxyConfig, **kwargs):
        super().__init__(kwargs.pop('node_name', 'link_proxy'), **kwargs)
        self.config = config
        self.slot = 0
        self._t0_ns = self.get_clock().now().nanoseconds
        self.routes = [_RouteLink(self, r, i) for i, r in enumerate(config.routes)]
        if config.msg_type is not None:
            for r in self.routes:
                r.wire(config.msg_type)
        self._warned: set[str] = set()      # sources whose type cannot be forwarded
        self._discovery = self.create_timer(DISCOVERY_PERIOD_S, self._discover)
        self._slot_timer = self.create_timer(config.tick_s, self._next_slot)
        self.pub_diagnostics = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, 10)
        self._diagnostics_timer = self.create_timer(DIAGNOSTICS_PERIOD_S, self.publish_diagnostics)

    def publish_diagnostics(self) -> None:
        msg = DiagnosticArray(status=[r.diagnostic() for r in self.routes])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.pub_diagnostics.publish(msg)

    def clock_s(self) -> float:
        """Seconds on the node's clock since the proxy started."""
        return (self.get_clock().now().nanoseconds - self._t0_ns) * 1e-9

    def _discover(self) -> None:
        """Wire each route whose source has appeared in the graph, with the source's type."""
        pending = [r for r in self.routes if not r.wired and r.route.source not in self._warned]
        if not pending:
            self._discovery.cancel()
            return
        types = dict(self.get_topic_names_and_types())
        for r in pending:
            names = types.get(r.route.source)
            if not names:
                continue
            infos = self.get_publishers_info_by_topic(r.route.source)
            best_effort = any(i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for i in infos)
            try:
                r.wire(names[0], ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE)
            except ProxyError as exc:
                if r.route.source not in self._warned:
                    self._warned.add(r.route.source)
                    self.get_logger().error(f'{r.route.source}: {exc}; not forwarded')

    def _next_slot(self) -> None:
        self.slot += 1
        for r in self.routes:
            if r.wired:
                r.release()
                r.publish_stats()
