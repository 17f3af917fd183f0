"""Plant node: truth dynamics and sensors, advanced one tick per ``/clock`` message.

On ``/clock`` tick ``k`` it integrates ``x(k-1) -> x(k)`` under the torque held over the last
interval (the newest command received, zero-order hold), then publishes the true state and the
sensor sample ``y(k) = C x(k) + n(k)``.  Torque commands are latched when they arrive; a command
older (by stamp) than the one already held is ignored.

Nonlinear encoding (issue 5, :mod:`.encoding_layer`): with ``continuous_time`` the linear plant is
integrated with RK4 sub-steps between ticks (the observer's map), the master Chua circuit publishes
``xi(t_k)`` on ``/plant/chua_sync`` after each sample, and each command is decoded,
``u_rx = u / (1 + eps xi)``, with the ``xi`` of its stamp, the guard ``eps |xi| <= guard`` enforced.

Sensor faults (issue 3, :mod:`.fault_layer`): the scheduled and live faults corrupt the sample,
``y(k) = C x(k) + n(k) + D_f a(k)`` (the measurement, not the motion), and ``/plant/fault_truth``
records ``a(k)`` for every sample; live faults arrive as commands of kind ``fault``.

Authenticated link (``link.security.enabled``, :mod:`spacecraft_nodes.graph.secure_link`): each
sample is also sealed onto ``/plant/sensor_frame``; torque commands arrive as frames on
``/plant/command_frame``, and an accepted one is published on ``/plant/torque_cmd``, which the
plant's own subscription takes as above.  Refused frames are reported on ``/plant/link_security``.
"""
from __future__ import annotations

import numpy as np
from rclpy.node import Node

from spacecraft_nodes.core.model import STATE_NAMES
from spacecraft_nodes.core.noise import SensorNoise, channel_sigmas
from spacecraft_nodes.core.plant import make_plant
from spacecraft_nodes.core.rng import stream
from spacecraft_nodes.core.sensors import sensor_suite
from spacecraft_nodes.graph.messages import joint_state, joint_values, stamp_ns, tick_time_ns, wrench, wrench_torque
from spacecraft_nodes.graph.command_port import CommandPort
from spacecraft_nodes.graph.common import run_node
from spacecraft_nodes.encoding.hooks import PLANT_PARAMETERS as _ENCODING_PARAMETERS, PlantEncoding
from spacecraft_nodes.fault_diagnosis.hooks import PLANT_PARAMETERS as _FAULT_PARAMETERS, PlantFaults
from spacecraft_nodes.graph.lockstep import LockstepIO
from spacecraft_nodes.graph.secure_link import PARAMETERS as _LINK_SECURITY_PARAMETERS, SealingPublisher, SecureLinkEnd

__all__ = ['PlantNode', 'main', 'PARAMETERS']

PARAMETERS = {
    'sample_time_s': 0.1,
    'model': 'linear',
    'inertia_kg_m2': [10.0, 12.0, 2.0],
    'sensors': 'six',
    'initial_state': [0.0] * 6,
    'integration_substeps': 10,
    'noise_enabled': True,
    'gyro_noise_sigma_rad_s': float(np.deg2rad(0.05)),
    'angle_noise_sigma_rad': float(np.deg2rad(0.01)),
    'seed': 0,
}
PARAMETERS.update(_ENCODING_PARAMETERS)  # issue 5: continuous-time plant, master Chua circuit, decoder
PARAMETERS.update(_FAULT_PARAMETERS)  # issue 3: sensor faults (faults_json) and their ground truth
PARAMETERS.update(_LINK_SECURITY_PARAMETERS)  # the authenticated link (secure_link.py)


class PlantNode(Node):
    def __init__(self, role: str = 'plant', **kwargs):
        super().__init__(kwargs.pop('node_name', role), **kwargs)
        p = {name: self.declare_parameter(name, default).value for name, default in PARAMETERS.items()}
        self.sample_time_s = float(p['sample_time_s'])
        self.plant = make_plant(p['model'], p['inertia_kg_m2'], self.sample_time_s,
                                p['initial_state'], int(p['integration_substeps']))
        self.suite = sensor_suite(p['sensors'])
        sigma = channel_sigmas(self.suite, p['gyro_noise_sigma_rad_s'], p['angle_noise_sigma_rad'])
        self.noise = SensorNoise(sigma, stream(int(p['seed']), 'plant/sensor_noise'), bool(p['noise_enabled']))
        self.u_held = np.zeros(3)
        self._u_stamp_ns = -1
        self._tick = -1

        self.io = LockstepIO(self, role)
        self.pub_truth = self.io.publisher('/plant/state_truth')
        self.pub_meas = self.io.publisher('/plant/measurement')
        self.pub_applied = self.io.publisher('/plant/torque_applied')
        self.io.subscription('/plant/torque_cmd', self.on_torque)
        self.io.subscription('/clock', self.on_clock)
        # the authenticated link: seal each sample, open each command frame
        self.link = SecureLinkEnd(self, self.io, p, send='uplink', receive='downlink',
                                  frame_topic='/plant/sensor_frame', status_topic='/plant/link_security',
                                  receive_values=3, receive_topic='/plant/command_frame',
                                  on_opened=self.on_command_frame)
        if self.link.enabled:
            self.pub_meas = SealingPublisher(self.pub_meas, self.link, joint_values)
            self.pub_opened_cmd = self.io.publisher('/plant/torque_cmd')
        self.commands = CommandPort(self, self.io, '/plant/command')
        # issue 5 (encoding_layer.py): may replace self.plant by the RK4 continuous-time plant
        self.encoding = PlantEncoding(self, p)
        # issue 3 (fault_layer.py): sensor faults on the measurement, /plant/fault_truth, kind 'fault'
        self.faults = PlantFaults(self, p)

    def on_torque(self, msg) -> None:
        t_ns = stamp_ns(msg.header.stamp)
        u = wrench_torque(msg)
        if t_ns < self._u_stamp_ns:
            return  # stale (reordered) command: keep the newer one
        if not np.all(np.isfinite(u)):
            self.get_logger().error(f'rejected torque command with non-finite value {u.tolist()}')
            return
        u = self.encoding.decode(t_ns, u)  # issue 5: u_rx = u / (1 + eps xi); identity when off
        if u is None:
            return
        self.u_held = u
        self._u_stamp_ns = t_ns

    def on_command_frame(self, msg) -> None:
        opened = self.link.open(msg, tick_time_ns(max(self._tick, 0), self.sample_time_s))
        if opened is not None:
            self.pub_opened_cmd.publish(wrench(*opened))

    def on_clock(self, msg) -> None:
        t_ns = stamp_ns(msg.clock)
        tick = int(round(t_ns / (self.sample_time_s * 1e9)))
        if tick <= self._tick:
            self.get_logger().warning(f'ignored /clock going back to tick {tick}')
            return
        while self._tick >= 0 and self._tick < tick:
            # advance over [t_{k-1}, t_k) under the held torque (ticks are never skipped by the
            # driver; the loop only makes a skipped tick explicit rather than silently wrong)
            self.pub_applied.publish(wrench(tick_time_ns(self._tick, self.sample_time_s), self.u_held))
            self.plant.step(self.u_held)
            self.encoding.advance()  # issue 5: master Chua circuit over the same period
            self._tick += 1
        self._tick = tick
        x = self.plant.x
        y = self.suite.C @ x + self.noise.sample()
        y = self.faults.apply(t_ns, y)  # issue 3: + D_f a(k), ground truth on /plant/fault_truth
        self.pub_truth.publish(joint_state(t_ns, STATE_NAMES, x))
        self.pub_meas.publish(joint_state(t_ns, self.suite.channel_names, y, self.suite.name))
        self.encoding.publish_sample(t_ns)  # issue 5: xi(t_k) on /plant/chua_sync


def main(args=None):
    return run_node(PlantNode, args)


if __name__ == '__main__':
    main()
