"""A rogue participant: a stranger on the run's ROS domain that forges the graph's own messages.

It is the attacker of the threat model's "rogue participant" row, for the tests and the attack
matrix: a separate rclpy process that joins the domain with standard message types, waits until
the run's ``/clock`` reaches ``at_s`` and then, on every later tick it sees, publishes the forgeries
of the chosen attacks (:data:`ATTACKS`, after the table of a security review of this testbed):

========================  ===================================================================
``torque``                ``/plant/torque_cmd`` stamped 1e6 s, tau_y = 0.5 N m
``measurement``           ``/controller/measurement`` and ``/plant/measurement`` from the future
``reference``             ``/guidance/attitude_reference`` = 45 deg on every axis
``command``               well-formed relayed commands on ``/network/command`` (a link drop of
                          1.0) and ``/plant/command``, with a ``tick``
``clock``                 ``/clock`` 100 ticks ahead, and stale ``/clock`` (tick 0)
``ack``                   ``/sim/ack`` claiming 10^9 published messages, and malformed acks
                          (``role`` a list, ``pub`` a list)
``frames``                forged sealed frames on the four frame topics, and replays of every
                          frame it captured
``roster``                forged and replayed ``/sim/roster`` identities
========================  ===================================================================

Nothing here needs the run's cooperation: the rogue learns what it replays by listening.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

__all__ = ['ATTACKS', 'Rogue', 'main']

_LATCHED = ('/sim/roster', '/guidance/attitude_reference')   # the graph's own QoS: transient local
ATTACKS = ('torque', 'measurement', 'reference', 'command', 'clock', 'ack', 'frames', 'roster')
_NS = 1_000_000_000


class Rogue:
    """The forging node (import rclpy first; see :func:`main`)."""

    def __init__(self, attacks, at_s: float, sample_time_s: float = 0.1):
        from rclpy.node import Node
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

        self.attacks = tuple(attacks)
        self.at_ns = int(at_s * _NS)
        self.sample_time_ns = int(round(sample_time_s * _NS))
        self.node = Node('plant')           # a stranger may take any name, even a real node's
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.qos = qos
        self.forged = 0
        self.captured: dict[str, list] = {}
        self._pubs: dict = {}
        self._latched = latched
        self.last_clock_ns = -1
        self._own_clocks: set[int] = set()
        self.node.create_subscription(self._type('rosgraph_msgs/Clock'), '/clock', self._on_clock, qos)
        if 'frames' in self.attacks:
            for topic in ('/plant/sensor_frame', '/controller/sensor_frame', '/controller/command_frame',
                          '/plant/command_frame'):
                self.node.create_subscription(self._type('std_msgs/UInt8MultiArray'), topic,
                                              lambda m, t=topic: self.captured.setdefault(t, []).append(bytes(m.data)), qos)
        if 'roster' in self.attacks:
            self.node.create_subscription(self._type('std_msgs/String'), '/sim/roster',
                                          lambda m: self.captured.setdefault('/sim/roster', []).append(m.data), latched)

    @staticmethod
    def _type(name: str):
        import importlib
        package, msg = name.split('/')
        return getattr(importlib.import_module(f'{package}.msg'), msg)

    def _pub(self, topic: str, type_name: str, latched: bool = False):
        if topic not in self._pubs:
            self._pubs[topic] = self.node.create_publisher(self._type(type_name), topic,
                                                           self._latched if latched else self.qos)
        return self._pubs[topic]

    def _send(self, topic: str, type_name: str, msg, latched: bool = False) -> None:
        self._pub(topic, type_name, latched).publish(msg)
        self.forged += 1

    def create_publishers(self) -> None:
        """Create every publisher up front so that discovery has matched them when the attack starts."""
        for topic, type_name in self._topics():
            self._pub(topic, type_name, topic in _LATCHED)

    def _topics(self):
        t = []
        a = self.attacks
        if 'torque' in a:
            t.append(('/plant/torque_cmd', 'geometry_msgs/WrenchStamped'))
        if 'measurement' in a:
            t += [('/controller/measurement', 'sensor_msgs/JointState'), ('/plant/measurement', 'sensor_msgs/JointState')]
        if 'reference' in a:
            t.append(('/guidance/attitude_reference', 'geometry_msgs/Vector3Stamped'))
        if 'command' in a:
            t += [('/network/command', 'std_msgs/String'), ('/plant/command', 'std_msgs/String')]
        if 'clock' in a:
            t.append(('/clock', 'rosgraph_msgs/Clock'))
        if 'ack' in a:
            t.append(('/sim/ack', 'std_msgs/String'))
        if 'frames' in a:
            t += [(x, 'std_msgs/UInt8MultiArray') for x in ('/plant/sensor_frame', '/controller/sensor_frame',
                                                            '/controller/command_frame', '/plant/command_frame')]
        if 'roster' in a:
            t.append(('/sim/roster', 'std_msgs/String'))
        return t

    def _on_clock(self, msg) -> None:
        """One round of forgeries per tick of the run (not of its own forged clock)."""
        t_ns = msg.clock.sec * _NS + msg.clock.nanosec
        if t_ns <= self.last_clock_ns or t_ns in self._own_clocks:
            return
        self.last_clock_ns = t_ns
        if t_ns >= self.at_ns:
            self.strike(t_ns)

    def strike(self, t_ns: int) -> None:
        """Publish one round of every chosen forgery."""
        from builtin_interfaces.msg import Time
        from geometry_msgs.msg import Vector3Stamped, WrenchStamped
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState
        from std_msgs.msg import String, UInt8MultiArray

        def stamp(ns):
            return Time(sec=int(ns // _NS), nanosec=int(ns % _NS))

        a = self.attacks
        tick = t_ns // self.sample_time_ns
        if 'torque' in a:
            w = WrenchStamped()
            w.header.stamp = stamp(1_000_000 * _NS)
            w.wrench.torque.y = 0.5
            self._send('/plant/torque_cmd', 'geometry_msgs/WrenchStamped', w)
        if 'measurement' in a:
            for topic in ('/controller/measurement', '/plant/measurement'):
                m = JointState(name=['gyro_p', 'gyro_q', 'gyro_r', 'angle_phi', 'angle_theta', 'angle_psi'],
                               position=[0.0, 0.0, 0.0, 0.5, -0.5, 0.5])
                m.header.stamp = stamp(t_ns + 1000 * _NS)
                m.header.frame_id = 'six'
                self._send(topic, 'sensor_msgs/JointState', m)
        if 'reference' in a:
            r = Vector3Stamped()
            r.header.stamp = stamp(t_ns)
            r.vector.x = r.vector.y = r.vector.z = 0.7853981633974483
            self._send('/guidance/attitude_reference', 'geometry_msgs/Vector3Stamped', r, latched=True)
        if 'command' in a:
            cmd = {'id': 'rogue', 'kind': 'link', 'action': 'start', 'name': 'rogue',
                   'spec': {'direction': 'both', 'drop_probability': 1.0}, 'tick': tick + 1,
                   't_s': (tick + 1) * self.sample_time_ns / _NS}
            self._send('/network/command', 'std_msgs/String', String(data=json.dumps(cmd)))
            fault = {'id': 'rogue2', 'kind': 'fault', 'action': 'start', 'name': 'rogue',
                     'spec': {'type': 'bias', 'sensor': 2, 'bias_deg_s': 5.0}, 'tick': tick + 1,
                     't_s': (tick + 1) * self.sample_time_ns / _NS}
            self._send('/plant/command', 'std_msgs/String', String(data=json.dumps(fault)))
        if 'clock' in a:
            self._own_clocks.add(t_ns + 100 * self.sample_time_ns)
            self._send('/clock', 'rosgraph_msgs/Clock', Clock(clock=stamp(t_ns + 100 * self.sample_time_ns)))
            self._send('/clock', 'rosgraph_msgs/Clock', Clock(clock=stamp(0)))
        if 'ack' in a:
            for payload in ({'role': 'network', 'ready': True, 'pub': {'/controller/measurement': 10 ** 9}, 'sub': {}},
                            {'role': ['plant'], 'ready': True, 'pub': {}, 'sub': {}},
                            {'role': 'plant', 'ready': True, 'pub': [1], 'sub': {}}):
                self._send('/sim/ack', 'std_msgs/String', String(data=json.dumps(payload)))
        if 'frames' in a:
            forged = bytes(8) + (1).to_bytes(2, 'big') + (tick + 1).to_bytes(12, 'big') + os.urandom(24 + 16)
            for topic in ('/plant/sensor_frame', '/controller/sensor_frame', '/controller/command_frame',
                          '/plant/command_frame'):
                frames = [forged] + self.captured.get(topic, [])[-3:]
                for f in frames:
                    self._send(topic, 'std_msgs/UInt8MultiArray', UInt8MultiArray(data=f))
        if 'roster' in a:
            fake = {'kind': 'identity', 'roles': ['sim_driver'], 'prefix': '00' * 12, 'tag': '00' * 32}
            for text in [json.dumps(fake)] + self.captured.get('/sim/roster', [])[-2:]:
                self._send('/sim/roster', 'std_msgs/String', String(data=text), latched=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='python -m spacecraft_nodes.run.rogue', description=__doc__.splitlines()[0])
    ap.add_argument('--attack', action='append', choices=ATTACKS, help='attack to run (repeatable; default all)')
    ap.add_argument('--at-s', type=float, default=2.0, help='simulation time from which to strike')
    ap.add_argument('--sample-time-s', type=float, default=0.1)
    ap.add_argument('--duration-s', type=float, default=30.0, help='wall time to stay on the domain')
    args = ap.parse_args(argv)
    import rclpy
    from rclpy.executors import ExternalShutdownException

    rclpy.init()
    rogue = Rogue(args.attack or ATTACKS, args.at_s, args.sample_time_s)
    rogue.create_publishers()
    print('rogue: on the domain', flush=True)
    end = time.monotonic() + args.duration_s
    try:
        while time.monotonic() < end:
            rclpy.spin_once(rogue.node, timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    print(f'rogue: forged {rogue.forged} messages, last /clock seen {rogue.last_clock_ns / _NS:.1f} s', flush=True)
    rogue.node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
