"""Network node: the radio link between plant and controller, both directions.

Uplink ``/plant/measurement -> /controller/measurement`` and downlink
``/controller/torque_cmd -> /plant/torque_cmd``, each a :class:`~spacecraft_nodes.core.link.LinkDirection`
(fixed delay in ticks, seeded drops).  The link is slotted by the plant's samples: slot ``k``
opens when the plant's sample ``k`` reaches the link, and every message due in slot ``k`` (both
directions) is released then.  Releasing on the plant's sample, which the plant sends after
integrating, guarantees a delayed torque is applied over ``[t_k, t_k+1)`` and never leaks into
the previous interval.  Messages are forwarded unchanged (same stamp).

The layers' hooks (:mod:`spacecraft_nodes.graph.hooks`) see every plant sample before the uplink
and every torque command before the downlink (e.g. the secure-estimation layer's sensor attacks
``y_i(k) = C_i x(k) + a_i(k)``; the encoding layer's sync-scalar link and Lemma-1 attacker).

Authenticated link (``link.security.enabled``, :mod:`spacecraft_nodes.graph.secure_link`): the
network carries sealed frames instead (``/plant/sensor_frame -> /controller/sensor_frame``,
``/controller/command_frame -> /plant/command_frame``), slotted by the sample time in their clear
header, through the same link model.  It holds no key, so the hooks see a *probe* in place of each
sample (every channel carries the sample time in s) or command (zero torque): where a hook changes
the probe, the attacker can only damage the frame (:func:`~spacecraft_nodes.graph.secure_link.tamper`);
where it puts an earlier sample's values back (a replay), the network resends that sample's
frame.  The receiver refuses both; the hooks' ground truth still records what they meant to add.

Framed link (``link.frame_samples`` ``F > 1``, :mod:`spacecraft_nodes.core.link`): the samples of
a frame arrive in one tick, each slotted by its own stamp as above; a torque command is offered in
the last slot of the frame it comes back in (:meth:`NetworkNode.command_slot`), so with no delay it
reaches the plant in the same tick, whatever the order of arrival inside the tick.

Live parameters (:mod:`spacecraft_nodes.graph.live_parameters`): ``link.<d>.<field>`` and
``sensor_attack.<name>`` change the link and the live sensor attacks (``ros2 param set``, rclpy
``SetParameters``).  The parameter callback validates a change and sends it as the equivalent
command on ``/sim/command``: it takes effect at the next tick boundary, through the same path as
``spacecraft inject``, so it is as protected as that topic (open, validated by the driver, relayed
only by the driver, recorded) and the lockstep stays deterministic.  Any other parameter is
refused while the node runs.  The parameters follow what is in force: after any applied link or
sensor-attack command (scheduled, injected or from a parameter) the node sets them to the values
now used.  ``/network/active`` (``std_srvs/Trigger``) answers with what is in force: the link of
both directions, the live items with their specs and the scenario's scheduled attacks.
"""
from __future__ import annotations

import json

import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import String
from std_srvs.srv import Trigger

from spacecraft_nodes.core.diagnostics import DIAGNOSTICS_TOPIC, Status
from spacecraft_nodes.core.link import LinkDirection, LinkParameters
from spacecraft_nodes.core.link_health import link_health
from spacecraft_nodes.core.rng import stream
from spacecraft_nodes.core.sensors import sensor_suite
from spacecraft_nodes.errors import CommandError
from spacecraft_nodes.graph.command_port import CommandPort
from spacecraft_nodes.graph.diagnostics import diagnostic_array_cdr
from spacecraft_nodes.graph.common import run_node
from spacecraft_nodes.graph.hooks import Host, entries_of
from spacecraft_nodes.graph.live_parameters import (ATTACK_KIND, LINK_DIRECTIONS, LINK_FIELDS, ActiveItems,
                                                    commands_for)
from spacecraft_nodes.graph.lockstep import LockstepIO
from spacecraft_nodes.graph.messages import (joint_state, joint_state_cdr, joint_values, stamp_ns, to_time, wrench,
                                             wrench_torque)
from spacecraft_nodes.graph.secure_link import frame_slot_time_ns, tamper
from spacecraft_nodes.layers import hooks_for
from spacecraft_nodes.scenario import default_node_parameters

__all__ = ['NetworkNode', 'main', 'LINK_STATS_NAMES', 'ACTIVE_SERVICE']

LINK_STATS_NAMES = [f'{d}_{k}' for d in ('uplink', 'downlink')
                    for k in ('offered', 'delivered', 'dropped', 'duplicated', 'reordered',
                              'in_flight', 'mean_latency_ticks', 'bad_state')]

_LINK_FIELDS = tuple(LinkParameters().as_dict())
_CAPTURE_LIMIT = 200_000   # sensor frames the network keeps for replays (the newest)
#: the status service: what is in force now (JSON in the Trigger response's message)
ACTIVE_SERVICE = '/network/active'


def _finite(value):
    """``value`` with every non-finite float as None (strict JSON has no Infinity)."""
    if isinstance(value, float):
        return value if np.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


class _RecordingPort(CommandPort):
    """The network's command port, which also notes what each applied command put in force."""

    def __init__(self, node, io, topic, on_applied):
        super().__init__(node, io, topic)
        self._on_applied = on_applied

    def register(self, kind, handler) -> None:
        def applied(cmd, spec, tick, _handler=handler):
            _handler(cmd, spec, tick)
            self._on_applied(cmd, tick)
        super().register(kind, applied)


class NetworkNode(Node):
    def __init__(self, role: str = 'network', **kwargs):
        # sensor_attack.<name> parameters are created by a SetParameters call (live_parameters)
        kwargs.setdefault('allow_undeclared_parameters', True)
        super().__init__(kwargs.pop('node_name', role), **kwargs)
        p = {name: self.declare_parameter(name, default).value
             for name, default in default_node_parameters()[role].items()}
        self.sample_time_s = float(p['sample_time_s'])
        seed = int(p['seed'])
        self.uplink, self.downlink = (
            LinkDirection(params=LinkParameters(**{k: p[f'link.{d}.{k}'] for k in _LINK_FIELDS}),
                          rng=stream(seed, f'network/{d}'))
            for d in ('uplink', 'downlink'))
        self.slot = -1
        self.frame_samples = int(p['link.frame_samples'])

        self.io = LockstepIO(self, role)
        # frames (link.security) or samples; the frame topics exist in both modes (unsecured, no
        # frame flows), the sample topics only unsecured (the contract's link.security override)
        self.frames = bool(p['link.security.enabled'])
        self.suite = sensor_suite(p['plant.sensors'])
        self._captured: dict[int, object] = {}   # sample time (ns) -> its frame, for replays
        frame_pubs = (self.io.publisher('/controller/sensor_frame'), self.io.publisher('/plant/command_frame'))
        if self.frames:
            self.pub_to_controller, self.pub_to_plant = frame_pubs
        else:
            self.pub_to_controller = self.io.publisher('/controller/measurement')
            self.pub_to_plant = self.io.publisher('/plant/torque_cmd')
        self.pub_link_stats = self.io.publisher('/network/link_stats')
        # link health for live tools and the bag, once per second of simulation time
        self._pub_diagnostics = self.io.publisher(DIAGNOSTICS_TOPIC)
        self._diagnostics_every = max(1, int(round(1.0 / self.sample_time_s)))
        self._reported = {d: (0, 0, 0) for d in ('uplink', 'downlink')}
        self.io.subscription('/plant/sensor_frame', self.on_sensor_frame)
        self.io.subscription('/controller/command_frame', self.on_command_frame)
        if not self.frames:
            self.io.subscription('/plant/measurement', self.on_plant_measurement)
            self.io.subscription('/controller/torque_cmd', self.on_torque_cmd)
        self.active = ActiveItems()
        self.commands = _RecordingPort(self, self.io, '/network/command', self._on_command_applied)
        self.commands.register('link', self.on_link_command)
        self._scenario_link = {'uplink': self.uplink.params, 'downlink': self.downlink.params}
        host = Host(self, self.io, p, self.commands, slot_of=self.slot_of,
                    uplink_parameters=lambda: self.uplink.params)
        self.hooks = [make(host) for make in hooks_for(role)]
        self._params = p
        # live parameters (module docstring): registered after every declaration (a declaration
        # runs the callbacks too)
        command = self.io.contract.topic('/sim/command')
        self._pub_command = self.create_publisher(String, command.ros_name, command.qos.profile())
        self._syncing = False
        self._parameter_changes = 0
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.create_service(Trigger, ACTIVE_SERVICE, self._on_active_request)

    # -- live parameters and what is in force ----------------------------------------------------
    def _on_set_parameters(self, params) -> SetParametersResult:
        """Validate a parameter change and send it as the equivalent live command (module docstring)."""
        if self._syncing:
            return SetParametersResult(successful=True)
        try:
            commands = commands_for({q.name: q.value for q in params}, self.active.names(ATTACK_KIND))
        except (CommandError, ValueError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        for command in commands:
            self._parameter_changes += 1
            command['id'] = f'param-{self._parameter_changes}'
            self._pub_command.publish(String(data=json.dumps(command, separators=(',', ':'))))
        self.get_logger().info('parameter change sent as ' + ', '.join(
            f"{c['kind']} {c['action']} {c['name']}" for c in commands) + ' (applies at the next tick)')
        return SetParametersResult(successful=True)

    def _on_command_applied(self, cmd, tick) -> None:
        """Note what an applied command put in force and set the live parameters to it."""
        self.active.applied(cmd, tick)
        if cmd.kind == 'link':
            values = [Parameter(f'link.{d}.{f}', value=getattr(getattr(self, d).params, f))
                      for d in LINK_DIRECTIONS for f in LINK_FIELDS]
        elif cmd.kind == ATTACK_KIND:
            live = {i['name']: i['spec'] for i in self.active.items() if i['kind'] == ATTACK_KIND}
            values = [Parameter(f'{ATTACK_KIND}.{cmd.name}', value=json.dumps(live[cmd.name])
                                if cmd.name in live else '')]
        else:
            return
        self._syncing = True
        try:
            self.set_parameters(values)
        finally:
            self._syncing = False

    def active_now(self) -> dict:
        """What is in force (the ``/network/active`` answer): the link of both directions, the live
        items with their specs, and the scenario's scheduled attacks with their windows."""
        scheduled = []
        if int(self._params.get('sensor_attacks.count', 0)):
            declared = {f'sensor_attacks.{k}': v.value
                        for k, v in self.get_parameters_by_prefix('sensor_attacks').items()}
            for i, entry in enumerate(entries_of(declared, 'sensor_attacks')):
                scheduled.append({'kind': ATTACK_KIND, 'index': i, **entry})
        if self._params.get('stealthy_attack.enabled'):
            scheduled.append({'kind': 'stealthy_attack', **{k.split('.', 1)[1]: v for k, v in self._params.items()
                                                             if k.startswith('stealthy_attack.')}})
        t_s = max(self.slot, 0) * self.sample_time_s
        for item in scheduled:
            start, end = item.get('start_s'), item.get('end_s', float('inf'))
            if start is not None:
                item['active'] = bool(start <= t_s < (end if end is not None else float('inf')))
        return {'slot': self.slot, 't_s': t_s,
                'link': {d: getattr(self, d).params.as_dict() for d in LINK_DIRECTIONS},
                'live': self.active.items(), 'scheduled': scheduled}

    def _on_active_request(self, _request, response):
        response.success = True
        response.message = json.dumps(_finite(self.active_now()), separators=(',', ':'), default=str)
        return response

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

    def slot_of(self, msg) -> int:
        """The link slot of a message: its stamp in ticks."""
        return int(round(stamp_ns(msg.header.stamp) / (self.sample_time_s * 1e9)))

    def command_slot(self) -> int:
        """The slot a torque command is offered in: the current one, framed the last of its frame."""
        f = self.frame_samples
        return self.slot if f == 1 or self.slot <= 0 else -(-self.slot // f) * f

    def publish_link_stats(self, stamp) -> None:
        """Cumulative statistics of both directions (one message per slot, see msg_schemas/link.yaml)."""
        values = []
        for d in (self.uplink, self.downlink):
            s = d.stats
            values += [s.offered, s.delivered, s.dropped, s.duplicated, s.reordered, d.in_flight,
                       s.mean_latency_ticks, float(d.bad_state)]
        self.pub_link_stats.publish(joint_state_cdr(stamp_ns(stamp), LINK_STATS_NAMES, values))
        if self.slot > 0 and self.slot % self._diagnostics_every == 0:
            self.publish_diagnostics(stamp)

    def publish_diagnostics(self, stamp) -> None:
        """Both directions' health over the period since the last report, on ``/diagnostics``."""
        status = []
        for name in ('uplink', 'downlink'):
            d = getattr(self, name)
            s = d.stats
            now = (s.offered, s.delivered, s.dropped)
            period = [a - b for a, b in zip(now, self._reported[name])]
            self._reported[name] = now
            level, text = link_health(*period)
            values = {'period_offered': period[0], 'period_delivered': period[1], 'period_dropped': period[2],
                      'offered': s.offered, 'delivered': s.delivered, 'dropped': s.dropped,
                      'duplicated': s.duplicated, 'reordered': s.reordered, 'in_flight': d.in_flight,
                      'mean_latency_ticks': round(s.mean_latency_ticks, 3), 'bad_state': int(d.bad_state)}
            status.append(Status(f'{self.get_name()}: {name}', level, text, 'radio link',
                                 tuple((k, str(v)) for k, v in values.items())))
        self._pub_diagnostics.publish(diagnostic_array_cdr(stamp_ns(stamp), status))

    def on_plant_measurement(self, msg) -> None:
        self.slot = max(self.slot, self.slot_of(msg))
        for m in self.downlink.release(self.slot):
            self.pub_to_plant.publish(m)
        for hook in self.hooks:
            msg = hook.forward_sample(self.slot, msg)
        self.uplink.offer(self.slot, msg)
        for m in self.uplink.release(self.slot):
            self.pub_to_controller.publish(m)
        self.publish_link_stats(msg.header.stamp)

    # -- frames (link.security) ------------------------------------------------------------------
    def _attack_sensor_frame(self, t_ns: int, frame):
        """The frame the link's attackers let through in place of the sensor frame of ``t_ns``
        (module docstring)."""
        t_s = t_ns * 1e-9
        probe = joint_state(t_ns, self.suite.channel_names, [t_s] * self.suite.size, self.suite.name)
        out = probe
        for hook in self.hooks:
            out = hook.forward_sample(self.slot, out)
        self._captured[t_ns] = frame
        if len(self._captured) > _CAPTURE_LIMIT:
            del self._captured[next(iter(self._captured))]
        v = joint_values(out)
        changed = ~np.isclose(v, t_s, rtol=0.0, atol=1e-12)
        if out is probe or not changed.any():
            return frame
        earlier = {int(round(x * 1e9)) for x in v[changed]}
        if len(earlier) == 1 and (old := earlier.pop()) in self._captured and old < t_ns:
            return self._captured[old]          # a replay: the earlier sample's own frame
        return tamper(frame)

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
        self.uplink.offer(self.slot, self._attack_sensor_frame(t_ns, msg))
        for m in self.uplink.release(self.slot):
            self.pub_to_controller.publish(m)
        self.publish_link_stats(to_time(t_ns))

    def on_command_frame(self, msg) -> None:
        if not self.frames:
            return
        probe = wrench(frame_slot_time_ns(msg) or 0, [0.0, 0.0, 0.0])
        out = probe
        for hook in self.hooks:
            out = hook.forward_command(self.slot, out)
        if out is not probe and np.any(wrench_torque(out) != 0.0):
            msg = tamper(msg)
        self.downlink.offer(self.slot, msg)
        for m in self.downlink.release(self.slot):
            self.pub_to_plant.publish(m)

    def on_torque_cmd(self, msg) -> None:
        slot = self.command_slot()
        for hook in self.hooks:
            msg = hook.forward_command(slot, msg)
        self.downlink.offer(slot, msg)
        for m in self.downlink.release(slot):
            self.pub_to_plant.publish(m)


def main(args=None):
    return run_node(NetworkNode, args)


if __name__ == '__main__':
    main()
