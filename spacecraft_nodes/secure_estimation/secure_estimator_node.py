"""Secure-estimator node: state reconstruction when up to M unknown sensors are attacked.

Runs :class:`~spacecraft_nodes.secure_estimation.core.secure_estimator.SecureStateEstimator` (a bank of Luenberger
observers, one per observable (N-M)- and (N-2M)-sensor subset, and the ``argmin pi_S`` decoder;
Chong, Wakaiki, Hespanha 2015) on what the controller receives, ``/controller/measurement``, and
on the torque commands ``/controller/torque_cmd``.  For every sample ``y(k)`` it publishes, stamped
with the sample time ``t_k``:

* ``/secure_estimator/state``             ``x_hat(k)`` (rad/s, rad);
* ``/secure_estimator/trusted_subset``    ``sigma(k)`` as a 0/1 mask over the sensors;
* ``/secure_estimator/suspected_sensors`` the sensors left out of ``sigma(k)`` (all zero while the
  minimum score is a tie);
* ``/secure_estimator/scores``            every ``pi_S(k)``;
* ``/secure_estimator/residual_flags``    the residual check of every sensor as a 0/1 mask:
  ``|y_i(k) - C_i x_hat(k)|`` beyond its bound (``SecureEstimate.residual_flagged``).

The tolerances take the stated noise bound ``secure_estimator.noise_bound`` (per channel, SI)
and ``secure_estimator.initial_error_bound_rad`` (-1: not stated).  ``secure_estimator.mode:
window`` runs the finite-window estimator over the last ``secure_estimator.window_samples``
samples instead of the observer bank
(:class:`~spacecraft_nodes.secure_estimation.core.stream.SlidingWindow`): nothing is published
for the first ``T - 1`` samples (nor for ``T - 1`` samples after a lost one), then every output
above once per sample, ``x_hat`` at the newest sample, the residual flags over the whole window.

The verdict also goes to ``/diagnostics`` (:func:`~spacecraft_nodes.core.diagnostics.secure_estimator_statuses`:
``"secure_estimator: verdict"`` and one status per sensor, ERROR while suspected), on every change
and once per second of simulation time; the per-sample masks above stay, for the analysis.
The node's parameters are read only while it runs (:mod:`spacecraft_nodes.graph.read_only`).

Pairing (:class:`~spacecraft_nodes.secure_estimation.core.stream.SecureEstimatorStream`): samples and commands
are matched by ``header.stamp`` - a command carries the stamp of the sample it was computed from -
never by arrival order (within a tick the command may arrive before the sample).  ``y(k)`` is
processed with ``u(k-1)``, the torque the plant held over ``[t_k-1, t_k)``: the newest command
stamped at or before ``t_(k-1-d)``, ``d = input_delay_ticks`` (the link's fixed delay, uplink +
downlink).  Lost samples (link drops): the observers predict without correction through the
gap and nothing is published for the lost sample; a sample as old as one already processed is
ignored.  A malformed measurement or command is logged and ignored.
"""
from __future__ import annotations

import numpy as np
from rclpy.node import Node

from spacecraft_nodes.core.diagnostics import secure_estimator_statuses
from spacecraft_nodes.core.model import STATE_NAMES, AttitudeModel
from spacecraft_nodes.core.sensors import sensor_suite
from spacecraft_nodes.secure_estimation.core.secure_estimator import (
    ObserverDesign, SecureEstimatorError, SecureStateEstimator, WindowSecureEstimator)
from spacecraft_nodes.secure_estimation.core.stream import SecureEstimatorStream, SlidingWindow
from spacecraft_nodes.graph.messages import joint_state, joint_values, stamp_ns, wrench_torque
from spacecraft_nodes.graph.common import run_node
from spacecraft_nodes.graph.diagnostics import DiagnosticsReporter
from spacecraft_nodes.graph.read_only import refuse_parameter_changes
from spacecraft_nodes.graph.lockstep import LockstepIO
from spacecraft_nodes.scenario import default_node_parameters

__all__ = ['SecureEstimatorNode', 'main', 'score_names']

def score_names(excluded) -> list[str]:
    """Names of the ``/secure_estimator/scores`` entries: ``excl_4``, ``excl_1_2``, ..."""
    return ['excl_' + '_'.join(str(i) for i in ex) for ex in excluded]


class SecureEstimatorNode(Node):
    def __init__(self, role: str = 'secure_estimator', **kwargs):
        super().__init__(kwargs.pop('node_name', role), **kwargs)
        p = {name: self.declare_parameter(name, default).value
             for name, default in default_node_parameters()[role].items()}
        self.suite = sensor_suite(p['plant.sensors'])
        model = AttitudeModel(tuple(p['controller.model_inertia_kg_m2']), float(p['sample_time_s']))
        design = ObserverDesign(float(p['secure_estimator.decay_radius']), float(p['secure_estimator.process_weight']),
                                float(p['secure_estimator.measurement_weight']))
        x0 = np.asarray(p['secure_estimator.initial_state'], dtype=float)
        common = dict(ambiguity_tolerance=float(p['secure_estimator.ambiguity_tolerance']),
                      noise_bound=np.asarray(p['secure_estimator.noise_bound'], dtype=float))
        attacks = int(p['secure_estimator.attacks'])
        self.mode = p['secure_estimator.mode']
        if self.mode == 'window':
            self.estimator = WindowSecureEstimator(
                model.A_d, model.B_d, self.suite.C, attacks,
                window=int(p['secure_estimator.window_samples']),
                sensor_names=self.suite.channel_names, suite_name=self.suite.name, **common)
            source = SlidingWindow(self.estimator)
            what = f'window of {self.estimator.window} samples'
        elif self.mode == 'recursive':
            e0 = float(p['secure_estimator.initial_error_bound_rad'])
            self.estimator = SecureStateEstimator.from_suite(
                self.suite, attacks, model, design=design, x_hat0=x0,
                initial_error_bound=None if e0 < 0 else e0, **common)
            source = self.estimator
            what = f'{self.estimator.n_observers} observers'
        else:
            raise ValueError(f"secure_estimator.mode must be 'recursive' or 'window', got "
                             f'{self.mode!r}')
        self.stream = SecureEstimatorStream(source, float(p['sample_time_s']),
                                            int(p['secure_estimator.input_delay_ticks']), x0)
        self.names = list(self.suite.channel_names)
        self.score_names = score_names(self.estimator.excluded)
        # 0/1 masks over the sensors for every candidate subset, precomputed
        self._trusted = np.zeros((len(self.estimator.subsets), self.suite.size))
        for j, S in enumerate(self.estimator.subsets):
            self._trusted[j, [i - 1 for i in S]] = 1.0
        self._zeros = [0.0] * self.suite.size
        self.get_logger().info(
            f"secure estimator ({self.mode}): suite '{self.suite.name}', M = "
            f'{self.estimator.attacks}, {len(self.estimator.subsets)} candidate subsets, {what}')

        self.io = LockstepIO(self, role)
        self.pub_state = self.io.publisher('/secure_estimator/state')
        self.pub_trusted = self.io.publisher('/secure_estimator/trusted_subset')
        self.pub_suspected = self.io.publisher('/secure_estimator/suspected_sensors')
        self.pub_scores = self.io.publisher('/secure_estimator/scores')
        self.pub_residual = self.io.publisher('/secure_estimator/residual_flags')
        self.diagnostics = DiagnosticsReporter(self.io)
        self.io.subscription('/controller/torque_cmd', self.on_torque_cmd)
        self.io.subscription('/controller/measurement', self.on_measurement)
        refuse_parameter_changes(self)

    def on_torque_cmd(self, msg) -> None:
        try:
            self.stream.command(stamp_ns(msg.header.stamp), wrench_torque(msg))
        except SecureEstimatorError as exc:
            self.get_logger().error(f'ignored torque command: {exc}')

    def on_measurement(self, msg) -> None:
        t_ns = stamp_ns(msg.header.stamp)
        try:
            out = self.stream.sample(t_ns, joint_values(msg))
        except SecureEstimatorError as exc:
            self.get_logger().error(f'ignored measurement at t={t_ns * 1e-9:.3f} s: {exc}')
            return
        if out is None:
            return
        est = out.estimate
        frame = self.suite.name
        self.pub_state.publish(joint_state(t_ns, STATE_NAMES, est.x_hat, 'body'))
        trusted = self._trusted[est.sigma_index]
        self.pub_trusted.publish(joint_state(t_ns, self.names, trusted, frame))
        suspected = self._zeros if est.ambiguous else 1.0 - trusted
        self.pub_suspected.publish(joint_state(t_ns, self.names, suspected, frame))
        self.pub_scores.publish(joint_state(t_ns, self.score_names, est.pi, frame))
        flags = np.zeros(self.suite.size)
        flags[[i - 1 for i in est.residual_flagged]] = 1.0
        self.pub_residual.publish(joint_state(t_ns, self.names, flags, frame))
        # the statuses follow the suspected set: sigma(k) unless the smallest score is a tie (then
        # none, however sigma flickers between the tied subsets)
        key = -1 if est.ambiguous else int(est.sigma_index)
        self.diagnostics.report(t_ns, key, lambda: secure_estimator_statuses(
            self.get_name(), self.names, suspected, trusted, bool(est.ambiguous), flags))


def main(args=None):
    return run_node(SecureEstimatorNode, args)


if __name__ == '__main__':
    main()
