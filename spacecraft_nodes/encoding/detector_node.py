"""Encoding detector node: latching alarm on the controller's residual ``||y - C x_hat||``.

A thin shell over :class:`spacecraft_nodes.encoding.core.continuous_loop.ResidualDetector` (issue 5).  For
every ``/controller/residual`` sample ``r_k`` (stamp ``t_k``) it

1. before ``calibration_start_s``: ignores it for the threshold;
2. within ``[calibration_start_s, calibration_start_s + calibration_window_s)`` (the trusted window
   after the encoding starts): records the floor ``max r``;
3. from then on (armed): ``mu = max(mu_factor * floor, mu_min)`` (or the fixed ``mu`` when
   ``mu > 0``) and the alarm latches at the first ``r_k > mu`` and stays on;

and publishes ``/encoding_detector/alarm`` (alarm, armed, mu, residual, floor) stamped ``t_k``.
Samples older than one already judged are ignored; a non-finite residual is logged and skipped.

This is the issue-5 detector for this one residual (the generic detector node of issue 3 did not
exist when the layer was wired); it follows the alarm-topic convention the analysis reads: a
``JointState`` on ``/<detector>/alarm`` with an ``alarm`` channel (``spacecraft analyze``'s
``alarms`` lists its latch times).
"""
from __future__ import annotations

import numpy as np
from rclpy.node import Node

from spacecraft_nodes.encoding.core.continuous_loop import DetectorParameters, ResidualDetector
from spacecraft_nodes.graph.messages import joint_state, joint_values, stamp_ns
from spacecraft_nodes.graph.common import run_node
from spacecraft_nodes.graph.lockstep import LockstepIO

__all__ = ['EncodingDetectorNode', 'main', 'PARAMETERS', 'ALARM_NAMES']

PARAMETERS = {
    'mu': 0.0,                     # > 0: fixed threshold; 0: calibrate (residual units)
    'mu_factor': 1000.0,
    'mu_min': 1e-10,
    'calibration_start_s': 2.0,
    'calibration_window_s': 0.5,
}
ALARM_NAMES = ('alarm', 'armed', 'mu', 'residual', 'floor')


class EncodingDetectorNode(Node):
    def __init__(self, role: str = 'encoding_detector', **kwargs):
        super().__init__(kwargs.pop('node_name', role), **kwargs)
        p = {name: self.declare_parameter(name, default).value for name, default in PARAMETERS.items()}
        mu = float(p['mu'])
        params = DetectorParameters(mu=mu if mu > 0 else None, mu_factor=float(p['mu_factor']),
                                    mu_min=float(p['mu_min']),
                                    calibration_start_s=float(p['calibration_start_s']),
                                    calibration_window_s=float(p['calibration_window_s']))
        self.detector = ResidualDetector(params)
        self._last_stamp_ns = -1
        self._latched = False

        self.io = LockstepIO(self, role)
        self.pub_alarm = self.io.publisher('/encoding_detector/alarm')
        self.io.subscription('/controller/residual', self.on_residual)

    def on_residual(self, msg) -> None:
        t_ns = stamp_ns(msg.header.stamp)
        r = joint_values(msg)
        if t_ns <= self._last_stamp_ns:
            return
        if r.shape != (1,) or not np.isfinite(r[0]):
            self.get_logger().error(f'skipped residual at t={t_ns * 1e-9:.3f} s: expected one '
                                    f'finite value, got {r.tolist()}')
            return
        self._last_stamp_ns = t_ns
        t = t_ns / 1e9
        det = self.detector
        alarm = bool(det.update(t, r[0]))
        armed = det.armed(t)
        if alarm and not self._latched:
            self._latched = True
            self.get_logger().warning(f'alarm latched at t={t:.3f} s: residual {r[0]:.3e} > mu '
                                      f'{float(det.mu):.3e}')
        self.pub_alarm.publish(joint_state(
            t_ns, ALARM_NAMES, (float(alarm), float(armed), float(det.mu), float(r[0]),
                                float(det.floor)), 'encoding_detector'))


def main(args=None):
    return run_node(EncodingDetectorNode, args)


if __name__ == '__main__':
    main()
