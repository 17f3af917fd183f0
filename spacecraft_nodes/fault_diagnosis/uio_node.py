"""UIO node: sensor-fault detection, isolation and reconstruction with an unknown-input observer.

A thin shell over :class:`~spacecraft_nodes.fault_diagnosis.core.uio.UnknownInputObserver` (the general
delayed UIO design collapses for sensor faults on this plant to ``L = 0, S = 0, F = G N``; the
runtime observer is a bank of two known-input Kalman-gain observers - *robust*, which learns the
control effectiveness and whose innovation is the residual, and *nominal*, whose innovation on
a hypothesised-faulty channel is the reconstruction ``a_hat`` - see that module).

Inputs, both from the plant, paired by ``header.stamp`` (:class:`~spacecraft_nodes.fault_diagnosis.core.stream.UIOStream`):

* ``/plant/measurement``   ``y(k)``, stamped ``t_k`` - the sensor samples at the source, faults
  included (the UIO diagnoses the sensors, so it listens before the link: a link drop never
  hides a sample from it);
* ``/plant/torque_applied`` ``u(k)``, stamped ``t_k`` - the torque the plant actually held over
  ``[t_k, t_k+1)``: the known input of ``x(k+1) = A x(k) + B u(k)``.  With an ideal link it is
  the command ``/controller/torque_cmd`` stamped ``t_k``; behind a delaying or dropping link it is
  the command after the link that the plant really held (the newest accepted
  ``/plant/torque_cmd``); with the encoding layer it is the decoded torque.  Using the plant's own
  report avoids guessing the link delay from stamps.

``u(k)`` exists only once the plant has integrated over the interval (tick ``k+1``), so sample
``k`` is processed - and its outputs published, stamped ``t_k`` - in tick ``k+1``; the last
sample of a run (no interval after it) is not processed.  Missing inputs follow the policy of
:mod:`spacecraft_nodes.fault_diagnosis.core.stream` (a lost ``y`` is bridged by prediction, a lost ``u`` is
held).  A malformed message is logged and ignored.

Outputs per processed sample (``t_k``): ``/uio/state`` (robust ``x_hat(k)``), ``/uio/fault_estimate``
(``a_hat(k)`` per channel) and ``/uio/residual`` (``r(k) = y(k) - C x_hat(k)``, the input of the
detector node).  The observer's internal fault hypothesis is a
:class:`~spacecraft_nodes.core.detector.Detector` with the parameters ``k_sigma``,
``confirm_samples``, ``clear_hold_s`` - the detector node's (the scenario's ``detector`` section
feeds both), so the channels the UIO decouples are exactly the ones the detector node isolates.
Parameters: the dotted scenario paths of :func:`~spacecraft_nodes.fault_diagnosis.scenario.uio_parameters`.

Initial state: with ``known_initial_state`` the observers start at ``initial_state`` (the
scenario's plant initial state) with std ``initial_state_sigma``; otherwise they fit the state to
the first measurement.
"""
from __future__ import annotations

import math

import numpy as np
from rclpy.node import Node

from spacecraft_nodes.core.detector import DetectorParameters
from spacecraft_nodes.core.model import STATE_NAMES, AttitudeModel
from spacecraft_nodes.core.noise import channel_sigmas
from spacecraft_nodes.core.sensors import sensor_suite
from spacecraft_nodes.fault_diagnosis.core.uio import UIOError, UIOParameters, UnknownInputObserver
from spacecraft_nodes.fault_diagnosis.core.stream import UIOStream
from spacecraft_nodes.graph.messages import joint_state_cdr, joint_values, stamp_ns, wrench_torque
from spacecraft_nodes.graph.common import run_node
from spacecraft_nodes.graph.lockstep import LockstepIO
from spacecraft_nodes.graph.read_only import refuse_parameter_changes
from spacecraft_nodes.scenario import default_node_parameters

__all__ = ['UioNode', 'main']

class UioNode(Node):
    def __init__(self, role: str = 'uio', **kwargs):
        super().__init__(kwargs.pop('node_name', role), **kwargs)
        p = {name: self.declare_parameter(name, default).value
             for name, default in default_node_parameters()[role].items()}
        self.suite = sensor_suite(p['plant.sensors'])
        Ts = float(p['sample_time_s'])
        model = AttitudeModel(tuple(p['controller.model_inertia_kg_m2']), Ts)
        sigma = channel_sigmas(self.suite, float(p['noise.gyro_sigma_rad_s']),
                               float(p['noise.angle_sigma_rad']))
        detector = DetectorParameters(k_sigma=float(p['detector.k_sigma']),
                                      confirm_samples=int(p['detector.confirm_samples']),
                                      clear_hold_s=float(p['detector.clear_hold_s']))
        params = UIOParameters(effectiveness_sigma=float(p['uio.effectiveness_sigma']),
                               unmodelled_acceleration_sigma_rad_s2=float(p['uio.unmodelled_acceleration_sigma_rad_s2']),
                               outlier_gate_sigma=float(p['uio.outlier_gate_sigma']), detector=detector)
        x0 = x0_sigma = None
        if p['uio.known_initial_state']:
            x0 = np.asarray(p['uio.initial_state'], dtype=float)
            x0_sigma = np.asarray(p['uio.initial_state_sigma'], dtype=float)
        self.uio = UnknownInputObserver(model, self.suite, sigma, params, x0, x0_sigma)
        self.stream = UIOStream(self.uio, Ts)
        self.channels = list(self.suite.channel_names)
        self._hypothesis = np.zeros(self.suite.size, dtype=bool)
        self.get_logger().info(
            f"UIO: suite '{self.suite.name}', mu = k_sigma sigma = "
            + ', '.join(f'{n} {m:.3g}' for n, m in zip(self.channels, self.uio.thresholds))
            + (' (known initial state)' if x0 is not None else ' (initialised from the first sample)'))

        self.io = LockstepIO(self, role)
        refuse_parameter_changes(self)   # read only while running (graph/read_only.py)
        self.pub_state = self.io.publisher('/uio/state')
        self.pub_fault = self.io.publisher('/uio/fault_estimate')
        self.pub_residual = self.io.publisher('/uio/residual')
        self.io.subscription('/plant/measurement', self.on_measurement)
        self.io.subscription('/plant/torque_applied', self.on_torque)

    def on_measurement(self, msg) -> None:
        t_ns = stamp_ns(msg.header.stamp)
        try:
            self._publish(self.stream.measurement(t_ns, joint_values(msg)))
        except UIOError as exc:
            self.get_logger().error(f'ignored measurement at t={t_ns * 1e-9:.3f} s: {exc}')

    def on_torque(self, msg) -> None:
        t_ns = stamp_ns(msg.header.stamp)
        try:
            self._publish(self.stream.torque(t_ns, wrench_torque(msg)))
        except UIOError as exc:
            self.get_logger().error(f'ignored torque at t={t_ns * 1e-9:.3f} s: {exc}')

    def _publish(self, outputs) -> None:
        for err in self.stream.errors:
            self.get_logger().error(err)
        self.stream.errors.clear()
        frame = self.suite.name
        for out in outputs:
            step, t_ns = out.step, out.t_ns
            self.pub_state.publish(joint_state_cdr(t_ns, STATE_NAMES, step.x_hat, 'body'))
            self.pub_fault.publish(joint_state_cdr(t_ns, self.channels, step.a_hat, frame))
            self.pub_residual.publish(joint_state_cdr(t_ns, self.channels, step.residual, frame))
            if np.any(step.hypothesis != self._hypothesis):
                self._hypothesis = step.hypothesis.copy()
                hyp = [c for c, h in zip(self.channels, step.hypothesis) if h]
                self.get_logger().info(f't={t_ns * 1e-9:.3f} s: fault hypothesis '
                                       f'{", ".join(hyp) or "none (all channels healthy)"}')


def main(args=None):
    return run_node(UioNode, args)


if __name__ == '__main__':
    main()
