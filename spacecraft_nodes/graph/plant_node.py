"""Plant node: truth dynamics and sensors, advanced one tick per ``/clock`` message.

On ``/clock`` tick ``k`` it integrates ``x(k-1) -> x(k)`` under the torque held over the last
interval (the newest command received, zero-order hold), then publishes the true state and the
sensor sample ``y(k) = C x(k) + n(k)``.  Torque commands are latched when they arrive; a command
older (by stamp) than the one already held is ignored.

The layers' hooks (:mod:`spacecraft_nodes.graph.hooks`) may provide the plant model, decode each
command, advance with the plant, corrupt the sample before it is published and publish after it
(e.g. the encoding layer's RK4 plant, decoder and master circuit; the fault layer's sensor
faults ``y(k) = C x(k) + n(k) + D_f a(k)``).

Framed link (``link.frame_samples`` ``F > 1``, :mod:`spacecraft_nodes.core.link`): ``/clock`` comes
once per frame, at the time of its last sample; the plant steps period by period to it and
publishes every sample of the frame (each with its own stamp, the hooks called per sample as
above).  Commands are queued by stamp: over ``[t_n, t_n+1]`` the plant holds the newest command
stamped at or before ``t_{n-D}``, ``D = F - 1`` (the previous one while none is due, zero torque
before the first).  ``F = 1`` is the rule above.

Authenticated link (``link.security.enabled``, :mod:`spacecraft_nodes.graph.secure_link`): each
sample is also sealed onto ``/plant/sensor_frame``; torque commands arrive as frames on
``/plant/command_frame``, and an accepted one is published on ``/plant/torque_cmd``, which the
plant's own subscription takes as above.  Refused frames are reported on ``/plant/link_security``.
"""
from __future__ import annotations

import math
from collections import OrderedDict

import numpy as np
from rclpy.node import Node

from spacecraft_nodes.core.link import actuation_latency_samples
from spacecraft_nodes.core.model import STATE_NAMES
from spacecraft_nodes.core.noise import SensorNoise, channel_sigmas
from spacecraft_nodes.core.plant import make_plant
from spacecraft_nodes.core.rng import stream
from spacecraft_nodes.core.sensors import sensor_suite
from spacecraft_nodes.graph.command_port import CommandPort
from spacecraft_nodes.graph.common import run_node
from spacecraft_nodes.graph.hooks import Host
from spacecraft_nodes.graph.lockstep import LockstepIO
from spacecraft_nodes.graph.messages import (clock_ns_of_cdr, joint_state, joint_state_cdr, joint_values,
                                             tick_time_ns, wrench, wrench_cdr, wrench_of_cdr)
from spacecraft_nodes.graph.read_only import refuse_parameter_changes
from spacecraft_nodes.graph.secure_link import SealingPublisher, SecureLinkEnd
from spacecraft_nodes.layers import hooks_for
from spacecraft_nodes.scenario import default_node_parameters

__all__ = ['PlantNode', 'main']


class PlantNode(Node):
    def __init__(self, role: str = 'plant', **kwargs):
        super().__init__(kwargs.pop('node_name', role), **kwargs)
        p = {name: self.declare_parameter(name, default).value
             for name, default in default_node_parameters()[role].items()}
        self.sample_time_s = float(p['sample_time_s'])
        self.suite = sensor_suite(p['plant.sensors'])
        sigma = channel_sigmas(self.suite, p['noise.gyro_sigma_rad_s'], p['noise.angle_sigma_rad'])
        self.noise = SensorNoise(sigma, stream(int(p['seed']), 'plant/sensor_noise'), bool(p['noise.enabled']))
        self.u_held = np.zeros(3)
        self._u_stamp_ns = -1
        self._tick = -1
        self.frame_samples = int(p['link.frame_samples'])
        self._latency_samples = actuation_latency_samples(self.frame_samples)
        self._queued: OrderedDict[int, np.ndarray] = OrderedDict()   # framed: stamp -> command

        self.io = LockstepIO(self, role)
        refuse_parameter_changes(self)   # read only while running (graph/read_only.py)
        self.pub_truth = self.io.publisher('/plant/state_truth')
        self.pub_meas = self.io.publisher('/plant/measurement')
        self.pub_applied = self.io.publisher('/plant/torque_applied')
        # serialised (raw) subscriptions: the callbacks read the stamp and torque from the bytes
        self.io.subscription('/plant/torque_cmd', self.on_torque, raw=True)
        self.io.subscription('/clock', self.on_clock, raw=True)
        self.commands = CommandPort(self, self.io, '/plant/command')
        # the authenticated link: seal each sample, open each command frame
        self.link = SecureLinkEnd(self, self.io, p, send='uplink', receive='downlink',
                                  frame_topic='/plant/sensor_frame', status_topic='/plant/link_security',
                                  receive_values=3, receive_topic='/plant/command_frame',
                                  on_opened=self.on_command_frame)
        # samples go out serialised (messages.joint_state_cdr), except to the sealing publisher,
        # which reads the values back from the message
        self._sample_msg = joint_state_cdr
        if self.link.enabled:
            self.pub_meas = SealingPublisher(self.pub_meas, self.link, joint_values)
            self.pub_opened_cmd = self.io.publisher('/plant/torque_cmd')
            self._sample_msg = joint_state
        host = Host(self, self.io, p, self.commands, suite=self.suite)
        self.hooks = [make(host) for make in hooks_for(role)]
        provided = [m for m in (h.plant_model() for h in self.hooks) if m is not None]
        x0 = list(p['plant.initial_rate_rad_s']) + list(p['plant.initial_attitude_rad'])
        self.plant = provided[0] if provided else make_plant(
            p['plant.model'], p['plant.inertia_kg_m2'], self.sample_time_s, x0,
            int(p['plant.integration_substeps']))

    def on_torque(self, raw: bytes) -> None:
        t_ns, u = wrench_of_cdr(raw)
        if t_ns < self._u_stamp_ns:
            return  # stale (reordered) command: keep the newer one
        if not all(map(math.isfinite, u.tolist())):
            self.get_logger().error(f'rejected torque command with non-finite value {u.tolist()}')
            return
        for hook in self.hooks:
            u = hook.decode_command(t_ns, u)
            if u is None:
                return
        self._u_stamp_ns = t_ns
        if self._latency_samples:
            self._queued[t_ns] = u      # held from its period on (module docstring)
        else:
            self.u_held = u

    def _take_due_command(self, tick: int) -> None:
        """Framed link: hold the newest queued command stamped at or before ``t_{tick-D}``."""
        due_ns = tick_time_ns(tick - self._latency_samples, self.sample_time_s)
        while self._queued and next(iter(self._queued)) <= due_ns:
            _, self.u_held = self._queued.popitem(last=False)

    def on_command_frame(self, msg) -> None:
        opened = self.link.open(msg, tick_time_ns(max(self._tick, 0), self.sample_time_s))
        if opened is not None:
            self.pub_opened_cmd.publish(wrench(*opened))

    def on_clock(self, raw: bytes) -> None:
        t_ns = clock_ns_of_cdr(raw)
        tick = int(round(t_ns / (self.sample_time_s * 1e9)))
        if tick <= self._tick:
            self.get_logger().warning(f'ignored /clock going back to tick {tick}')
            return
        while self._tick >= 0 and self._tick < tick:
            # advance over [t_{k-1}, t_k) under the held torque (unframed, ticks are never skipped
            # by the driver; the loop only makes a skipped tick explicit rather than silently
            # wrong); framed, every sample of the frame is published on the way
            if self._latency_samples:
                self._take_due_command(self._tick)
            self.pub_applied.publish(wrench_cdr(tick_time_ns(self._tick, self.sample_time_s), self.u_held))
            self.plant.step(self.u_held)
            for hook in self.hooks:
                hook.advance()
            self._tick += 1
            if self.frame_samples > 1 and self._tick < tick:
                self._sample(tick_time_ns(self._tick, self.sample_time_s))
        self._tick = tick
        self._sample(t_ns)

    def _sample(self, t_ns: int) -> None:
        """Publish the true state and the sensor sample of time ``t_ns`` (the hooks around it)."""
        x = self.plant.x
        y = self.suite.C @ x + self.noise.sample()
        for hook in self.hooks:
            y = hook.corrupt_sample(t_ns, y)
        self.pub_truth.publish(joint_state_cdr(t_ns, STATE_NAMES, x))
        self.pub_meas.publish(self._sample_msg(t_ns, self.suite.channel_names, y, self.suite.name))
        for hook in self.hooks:
            hook.after_sample(t_ns)


def main(args=None):
    return run_node(PlantNode, args)


if __name__ == '__main__':
    main()
