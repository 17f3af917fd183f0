"""Network node: the radio link between plant and controller, both directions.

Uplink ``/plant/measurement -> /controller/measurement`` and downlink
``/controller/torque_cmd -> /plant/torque_cmd``, each a :class:`~spacecraft_nodes.core.link.LinkDirection`
(fixed delay in ticks, seeded drops).  The link is slotted by the plant's samples: slot ``k``
opens when the plant's sample ``k`` reaches the link, and every message due in slot ``k`` (both
directions) is released then.  Releasing on the plant's sample, which the plant sends after
integrating, guarantees a delayed torque is applied over ``[t_k, t_k+1)`` and never leaks into
the previous interval.  Messages are forwarded unchanged (same stamp).

Authenticated link (``link.security.enabled``, :mod:`spacecraft_nodes.graph.secure_link`): the
network carries sealed frames instead (``/plant/sensor_frame -> /controller/sensor_frame``,
``/controller/command_frame -> /plant/command_frame``), slotted by the sample time in their clear
header, through the same link model.  It holds no key: an attack that would change a sample or a
command (the sensor attacks, the Lemma-1 attacker) can only damage the frame, which the receiver
then refuses; the ground truth still records what the attacker meant to add.

Sensor attacks (issue 4, :mod:`.sensor_attack_layer`): on the uplink, before the link's delay and
loss, the scenario's (and live) attacks corrupt the sample, ``y_i(k) = C_i x(k) + a_i(k)``, and
``/network/attack_truth`` records the ``a_i(k)`` added to every sample.  The attack list is the
JSON parameter ``sensor_attacks_json`` (the scenario's degree-based fields, see
:mod:`spacecraft_nodes.secure_estimation.scenario`); a bad entry is logged and skipped, the node keeps running.

Nonlinear encoding (issue 5, :mod:`.encoding_layer`): the Chua sync scalar
``/plant/chua_sync -> /controller/chua_sync`` crosses its own link direction with the uplink's
parameters, and the Lemma-1 stealthy attacker adds ``y_a`` to the sample of slot ``k`` and ``u_a``
to the command entering the link in slot ``k`` (ground truth on ``/network/stealthy_attack``).
"""
from __future__ import annotations

import math

from rclpy.node import Node
from sensor_msgs.msg import JointState

from spacecraft_nodes.core.link import LinkDirection, LinkParameters
from spacecraft_nodes.core.rng import stream
from spacecraft_nodes.graph.messages import stamp_ns
from spacecraft_nodes.graph.command_port import CommandPort
from spacecraft_nodes.graph.common import run_node
from spacecraft_nodes.encoding.hooks import NETWORK_PARAMETERS as _ENCODING_PARAMETERS, NetworkEncoding
from spacecraft_nodes.secure_estimation.hooks import PARAMETERS as _SENSOR_ATTACK_PARAMETERS, NetworkSensorAttacks
from spacecraft_nodes.graph.lockstep import LockstepIO
from spacecraft_nodes.graph.messages import joint_state, tick_time_ns, to_time
from spacecraft_nodes.graph.secure_link import frame_slot_time_ns, tamper

__all__ = ['NetworkNode', 'main', 'PARAMETERS', 'LINK_STATS_NAMES']

LINK_STATS_NAMES = [f'{d}_{k}' for d in ('uplink', 'downlink')
                    for k in ('offered', 'delivered', 'dropped', 'duplicated', 'reordered',
                              'in_flight', 'mean_latency_ticks', 'bad_state')]

_LINK_DEFAULTS = LinkParameters()
PARAMETERS = {
    'sample_time_s': 0.1,
    **{f'{d}_{k}': v for d in ('uplink', 'downlink') for k, v in _LINK_DEFAULTS.as_dict().items()},
    'seed': 0,
    **_SENSOR_ATTACK_PARAMETERS,  # issue 4: sensors, sensor_attacks_json, publish_attack_truth
}
PARAMETERS.update(_ENCODING_PARAMETERS)  # issue 5: Lemma-1 stealthy attacker
PARAMETERS['link.security.enabled'] = False  # frames instead of samples (secure_link.py)


class NetworkNode(Node):
    def __init__(self, role: str = 'network', **kwargs):
        super().__init__(kwargs.pop('node_name', role), **kwargs)
        p = {name: self.declare_parameter(name, default).value for name, default in PARAMETERS.items()}
        self.sample_time_s = float(p['sample_time_s'])
        seed = int(p['seed'])
        self.uplink, self.downlink = (
            LinkDirection(params=LinkParameters(**{k: p[f'{d}_{k}'] for k in _LINK_DEFAULTS.as_dict()}),
                          rng=stream(seed, f'network/{d}'))
            for d in ('uplink', 'downlink'))
        self.slot = -1

        self.io = LockstepIO(self, role)
        self.frames = bool(p['link.security.enabled'])
        self._captured: list = []   # (t_s, frame) recorded by a replay attack (frames mode)
        # the frame topics exist in both modes (as every layer's topics do); unsecured, no frame flows
        frame_pubs = (self.io.publisher('/controller/sensor_frame'), self.io.publisher('/plant/command_frame'))
        if self.frames:
            self.pub_to_controller, self.pub_to_plant = frame_pubs
        else:
            self.pub_to_controller = self.io.publisher('/controller/measurement')
            self.pub_to_plant = self.io.publisher('/plant/torque_cmd')
        self.pub_link_stats = self.io.publisher('/network/link_stats')
        # issue 4 (sensor_attack_layer.py): y_i + a_i(k) on the uplink, ground truth
        self.sensor_attacks = NetworkSensorAttacks(self, self.io, p)
        self.io.subscription('/plant/sensor_frame', self.on_sensor_frame)
        self.io.subscription('/controller/command_frame', self.on_command_frame)
        if not self.frames:
            self.io.subscription('/plant/measurement', self.on_plant_measurement)
            self.io.subscription('/controller/torque_cmd', self.on_torque_cmd)
        self.commands = CommandPort(self, self.io, '/network/command')
        self.commands.register('link', self.on_link_command)
        self.commands.register('sensor_attack', self.sensor_attacks.on_command)
        self._scenario_link = {'uplink': self.uplink.params, 'downlink': self.downlink.params}
        # issue 5 (encoding_layer.py): the sync scalar's link, the Lemma-1 stealthy attacker
        self.encoding = NetworkEncoding(self, p)

    def on_link_command(self, cmd, spec, tick) -> None:
        """Live link change (kind ``link``): start/change apply the fields given, stop restores."""
        directions = ('uplink', 'downlink') if cmd.action == 'stop' or spec.direction == 'both' \
            else (spec.direction,)
        for name in directions:
            link = getattr(self, name)
            if cmd.action == 'stop':
                link.params = self._scenario_link[name]
            else:
                link.reconfigure(**spec.changes())
        self.get_logger().info(f'tick {tick}: link {cmd.action} {cmd.name}: '
                               + ', '.join(f'{d}={getattr(self, d).params}' for d in directions))

    def _slot_of(self, msg) -> int:
        return int(round(stamp_ns(msg.header.stamp) / (self.sample_time_s * 1e9)))

    def publish_link_stats(self, stamp) -> None:
        """Cumulative statistics of both directions (one message per slot, see msg_schemas/link.yaml)."""
        values = []
        for d in (self.uplink, self.downlink):
            s = d.stats
            values += [s.offered, s.delivered, s.dropped, s.duplicated, s.reordered, d.in_flight,
                       s.mean_latency_ticks, float(d.bad_state)]
        msg = JointState(name=LINK_STATS_NAMES, position=values)
        msg.header.stamp = stamp
        self.pub_link_stats.publish(msg)

    def on_plant_measurement(self, msg) -> None:
        self.slot = max(self.slot, self._slot_of(msg))
        for m in self.downlink.release(self.slot):
            self.pub_to_plant.publish(m)
        msg = self.sensor_attacks.sensor(msg)  # issue 4: + a_i(k), ground truth
        msg = self.encoding.sensor(self.slot, msg)  # issue 5: + y_a (Lemma-1 attacker)
        self.uplink.offer(self.slot, msg)
        for m in self.uplink.release(self.slot):
            self.pub_to_controller.publish(m)
        self.publish_link_stats(msg.header.stamp)

    # -- frames (link.security) ------------------------------------------------------------------
    def _attack_frame(self, t_ns: int, msg):
        """What the link's attackers make of a sensor frame of time ``t_ns``: a replay attack
        sends a frame it captured in its recording window instead, any other active attack damages
        the frame (:func:`tamper`); the attacks' ground truth is published as usual."""
        suite, schedule = self.sensor_attacks.suite, self.sensor_attacks.schedule
        if suite is not None:
            probe = joint_state(t_ns, suite.channel_names, [0.0] * suite.size, suite.name)
            self.sensor_attacks.sensor(probe)            # ground truth of the schedule
            if self.encoding.attacker is not None:
                self.encoding.sensor(self.slot, probe)  # the Lemma-1 attacker's ground truth
        t_s = t_ns * 1e-9
        active = [a for a in (schedule.attacks if schedule is not None else ()) if a.active(t_s)]
        for a in (schedule.attacks if schedule is not None else ()):
            if getattr(a, 'kind', '') == 'replay' and a.record_start_s <= t_s < a.record_end_s:
                self._captured.append((t_s, msg))
        replay = next((a for a in active if getattr(a, 'kind', '') == 'replay'), None)
        if replay is not None and self._captured:
            t_rec = replay.record_start_s + math.fmod(t_s - replay.start_s, replay.record_end_s - replay.record_start_s)
            return min(self._captured, key=lambda c: abs(c[0] - t_rec))[1]
        if active or self._stealthy_active(t_ns):
            return tamper(msg)
        return msg

    def _stealthy_active(self, t_ns: int) -> bool:
        a = self.encoding.attacker
        return a is not None and self.slot >= 0 and bool(a.is_active(t_ns * 1e-9))

    def on_sensor_frame(self, msg) -> None:
        if not self.frames:
            return
        t_ns = frame_slot_time_ns(msg)
        if t_ns is None:
            self.get_logger().warning('dropped a sensor frame without a time header', throttle_duration_sec=5.0)
            return
        self.slot = max(self.slot, int(round(t_ns / (self.sample_time_s * 1e9))))
        for m in self.downlink.release(self.slot):
            self.pub_to_plant.publish(m)
        msg = self._attack_frame(t_ns, msg)
        self.uplink.offer(self.slot, msg)
        for m in self.uplink.release(self.slot):
            self.pub_to_controller.publish(m)
        self.publish_link_stats(to_time(t_ns))

    def on_command_frame(self, msg) -> None:
        if not self.frames:
            return
        if self._stealthy_active(tick_time_ns(self.slot, self.sample_time_s)):
            self.encoding._latch(self.slot)
            msg = tamper(msg)
        self.downlink.offer(self.slot, msg)
        for m in self.downlink.release(self.slot):
            self.pub_to_plant.publish(m)

    def on_torque_cmd(self, msg) -> None:
        msg = self.encoding.actuator(self.slot, msg)  # issue 5: + u_a (Lemma-1 attacker)
        self.downlink.offer(self.slot, msg)
        for m in self.downlink.release(self.slot):
            self.pub_to_plant.publish(m)


def main(args=None):
    return run_node(NetworkNode, args)


if __name__ == '__main__':
    main()
