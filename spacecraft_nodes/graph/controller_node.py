"""Controller node: inertia-scaled PD law on the measurement it receives over the link.

For every received sample ``y`` it forms the state ``x = C^+ y`` (least squares; ``C = I`` for
the six-sensor suite) and publishes ``u = -K (x - x_ref)`` stamped with the sample's time.
``x_ref`` holds the latest ``/guidance/attitude_reference`` (zero rates).  A sample older than
one already used is ignored (documented policy for reordered or late samples); a tick with no
sample produces no command, and the plant holds the last torque.

A layer's hook may take over the control law for a sample (:mod:`spacecraft_nodes.graph.hooks`,
``control``): the encoding layer's continuous-time observer, slave circuit and encoder, which
regulates to the origin (the attitude reference is not used in that mode).

Defended mode (``state_source: secure_estimate``): the PD law acts on the secure estimator's
``/secure_estimator/state`` x_hat(k) (paired by stamp) instead of the measurement, so an attack the
estimator rejects does not steer the craft either.

Authenticated link (``link.security.enabled``, :mod:`spacecraft_nodes.graph.secure_link`): samples
arrive as frames on ``/controller/sensor_frame``; an accepted one is published on
``/controller/measurement``, which the controller's own subscription (and the secure estimator)
takes as above.  Every torque command is also sealed onto ``/controller/command_frame``.  Refused
frames are reported on ``/controller/link_security``.
"""
from __future__ import annotations

import math

import numpy as np
from rclpy.node import Node

from spacecraft_nodes.core.control import pd_gains, pd_torque
from spacecraft_nodes.core.sensors import sensor_suite
from spacecraft_nodes.graph.common import run_node
from spacecraft_nodes.graph.hooks import Host
from spacecraft_nodes.graph.lockstep import LockstepIO
from spacecraft_nodes.graph.messages import (joint_state, joint_values, stamp_ns, vector3_values, wrench, wrench_cdr,
                                             wrench_torque)
from spacecraft_nodes.graph.read_only import refuse_parameter_changes
from spacecraft_nodes.graph.secure_link import SealingPublisher, SecureLinkEnd, frame_slot_time_ns
from spacecraft_nodes.layers import hooks_for
from spacecraft_nodes.scenario import default_node_parameters

__all__ = ['ControllerNode', 'main']

class ControllerNode(Node):
    def __init__(self, role: str = 'controller', **kwargs):
        super().__init__(kwargs.pop('node_name', role), **kwargs)
        p = {name: self.declare_parameter(name, default).value
             for name, default in default_node_parameters()[role].items()}
        self.K = pd_gains(p['controller.model_inertia_kg_m2'], p['controller.natural_frequency_rad_s'],
                          p['controller.damping_ratio'])
        self.suite = sensor_suite(p['plant.sensors'])
        self.C_pinv = np.linalg.pinv(self.suite.C)
        self.x_ref = np.zeros(6)
        self._last_stamp_ns = -1

        self.io = LockstepIO(self, role)
        refuse_parameter_changes(self)   # read only while running (graph/read_only.py)
        self.pub_cmd = self.io.publisher('/controller/torque_cmd')
        self.io.subscription('/guidance/attitude_reference', self.on_reference)
        self.io.subscription('/controller/measurement', self.on_measurement)
        # defended loop: feed back the secure estimate instead of the measurement
        self.state_source = p['controller.state_source']
        if self.state_source not in ('measurement', 'secure_estimate'):
            raise ValueError(f"state_source must be 'measurement' or 'secure_estimate', got {self.state_source!r}")
        if 'secure_estimator' in self.io.active_roles:
            self.io.subscription('/secure_estimator/state', self.on_secure_estimate)
        elif self.state_source == 'secure_estimate':
            raise ValueError('state_source secure_estimate needs the secure_estimator role running')
        # the authenticated link: open each sensor frame, seal each command
        self.link = SecureLinkEnd(self, self.io, p, send='downlink', receive='uplink',
                                  frame_topic='/controller/command_frame',
                                  status_topic='/controller/link_security', receive_values=self.suite.size,
                                  receive_topic='/controller/sensor_frame', on_opened=self.on_sensor_frame)
        self._newest_opened_ns = 0
        # commands go out serialised (messages.wrench_cdr), except to the sealing publisher, which
        # reads the torque back from the message
        self._command_msg = wrench_cdr
        if self.link.enabled:
            self.pub_cmd = SealingPublisher(self.pub_cmd, self.link, wrench_torque)
            self.pub_opened = self.io.publisher('/controller/measurement')
            self._command_msg = wrench
        host = Host(self, self.io, p, suite=self.suite, K=self.K,
                    publish_command=lambda t_ns, u: self.pub_cmd.publish(self._command_msg(t_ns, u)))
        self.hooks = [make(host) for make in hooks_for(role)]

    def on_sensor_frame(self, msg) -> None:
        # a refusal is reported at the frame's (clear, here unverified) sample time, if it has one
        opened = self.link.open(msg, max(self._newest_opened_ns, frame_slot_time_ns(msg) or 0))
        if opened is not None:
            t_ns, y = opened
            self._newest_opened_ns = max(self._newest_opened_ns, t_ns)
            self.pub_opened.publish(joint_state(t_ns, self.suite.channel_names, y, self.suite.name))

    def on_reference(self, msg) -> None:
        ref = vector3_values(msg)
        if not np.all(np.isfinite(ref)):
            self.get_logger().error(f'rejected attitude reference with non-finite value {ref.tolist()}')
            return
        self.x_ref[3:] = ref

    def on_measurement(self, msg) -> None:
        if any(hook.control(msg) for hook in self.hooks):
            return
        if self.state_source == 'measurement':
            self._control(msg, self.suite.size, lambda y: self.C_pinv @ y, 'measurement')

    def on_secure_estimate(self, msg) -> None:
        if self.state_source == 'secure_estimate':
            self._control(msg, 6, lambda x: x, 'secure estimate')

    def _control(self, msg, size: int, to_state, what: str) -> None:
        """``u = -K (x - x_ref)`` for a fresh, well-formed sample; stamped with its sample time."""
        t_ns = stamp_ns(msg.header.stamp)
        v = joint_values(msg)
        if t_ns <= self._last_stamp_ns:
            return
        if v.shape != (size,) or not all(map(math.isfinite, v.tolist())):
            self.get_logger().error(f'rejected {what} at t={t_ns * 1e-9:.3f} s: expected '
                                    f'{size} finite values, got {v.tolist()}')
            return
        self._last_stamp_ns = t_ns
        self.pub_cmd.publish(self._command_msg(t_ns, pd_torque(self.K, to_state(v), self.x_ref)))


def main(args=None):
    return run_node(ControllerNode, args)


if __name__ == '__main__':
    main()
