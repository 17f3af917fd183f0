"""Detector node: alarms on residual topics, with the ``k sigma`` rule or the calibrated mu rule.

A thin shell over :class:`~spacecraft_nodes.core.detector.Detector`; the roles ``detector``
(fault diagnosis) and ``encoding_detector`` (encoding) both run it, each with its parameters
under its role's name (``<role>.rule`` selects the rule).  The node subscribes to every contract
topic that lists its role as a subscriber (the lockstep barrier counts on it).

``k_sigma`` rule (role ``detector``): one detector per *source*, a residual topic (a
``JointState``: one channel per ``name``, residual in ``position`` in the channel's SI unit,
stamped ``t_k``) with the noise statistics its thresholds come from.  Parameters
``<role>.k_sigma``, ``<role>.confirm_samples``, ``<role>.clear_hold_s`` (shared by every source
and, for the UIO, identical to the UIO's internal hypothesis), ``<role>.sources`` and, per source
``<s>``: ``<role>.<s>.topic``, ``<role>.<s>.sigma`` (fault-free std per channel, SI; one value =
the same for all), ``<role>.<s>.floor`` (absolute lower bound of ``mu``; 0 = none).  Outputs (one
source per message): ``/<role>/alarm`` (``alarm`` = any active alarm, then ``<source>/<channel>``
0/1) for every judged sample, ``/<role>/events`` (JSON, one per alarm or cleared event, with the
isolated set after it) and ``/<role>/thresholds`` (``mu`` per channel, once per source).  A NaN
channel leaves its counters unchanged; a sample not newer than the last judged one of its source
is ignored; a message with an Inf, or whose channels do not match the source's ``sigma``, is
logged and skipped.  Adding a source: put the role in the residual topic's ``subscribers`` in the
contract and add ``<s>`` to ``sources`` with its three parameters in the layer's builder.

mu rule (role ``encoding_detector``): one scalar residual (``/controller/residual``);
``<role>.mu`` (> 0: fixed; 0: calibrate), ``<role>.mu_factor``, ``<role>.mu_min``,
``<role>.calibration_start_s``, ``<role>.calibration_window_s``.  Publishes ``/<role>/alarm``
(alarm, armed, mu, residual, floor) for every sample; the alarm latches.

Both rules also report on ``/diagnostics`` (:mod:`spacecraft_nodes.core.diagnostics`: one status per
source channel, ``"detector: uio/gyro_q"``, or ``"encoding_detector: residual"``), on every change
of a level and once per second of simulation time; the per-sample ``/<role>/alarm`` stays, as the
analysis and the plots read every sample.  The node's parameters are read only while it runs
(:mod:`spacecraft_nodes.graph.read_only`).
"""
from __future__ import annotations

import json

import numpy as np
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import String

from spacecraft_nodes.core.detector import CalibratedThreshold, Detector, DetectorError, DetectorParameters
from spacecraft_nodes.core.diagnostics import k_sigma_statuses, mu_rule_status
from spacecraft_nodes.graph.common import run_node
from spacecraft_nodes.graph.diagnostics import DiagnosticsReporter
from spacecraft_nodes.graph.read_only import refuse_parameter_changes
from spacecraft_nodes.graph.lockstep import LockstepIO
from spacecraft_nodes.graph.messages import joint_state_cdr, joint_values, stamp_ns
from spacecraft_nodes.scenario import default_node_parameters

__all__ = ['DetectorNode', 'EncodingDetectorNode', 'main', 'main_encoding', 'Source', 'MU_ALARM_NAMES']

MU_ALARM_NAMES = ('alarm', 'armed', 'mu', 'residual', 'floor')


class Source:
    """One residual source: its detector (built at the first sample, from its channel names)."""

    def __init__(self, name: str, topic: str, sigma, floor, params: DetectorParameters):
        self.name, self.topic = name, topic
        self.sigma = np.asarray(sigma, dtype=float)
        self.floor = np.asarray(floor, dtype=float)
        self.params = params
        self.detector: Detector | None = None
        self.channels: list[str] = []
        self.last_stamp_ns = -1
        self.last_residual = None
        self.disabled = ''

    def build(self, channel_names) -> Detector:
        n = len(channel_names)
        sigma = np.broadcast_to(self.sigma, (n,)) if self.sigma.size == 1 else self.sigma
        floor = np.broadcast_to(self.floor, (n,)) if self.floor.size == 1 else self.floor
        if sigma.shape != (n,) or floor.shape != (n,):
            raise DetectorError(f'{self.name}: {n} channels {list(channel_names)}, but '
                                f'{self.sigma.size} sigma and {self.floor.size} floor values')
        params = DetectorParameters(self.params.k_sigma, self.params.confirm_samples,
                                    self.params.clear_hold_s,
                                    None if not np.any(floor > 0) else tuple(floor.tolist()))
        self.detector = Detector.from_noise(sigma, params, tuple(channel_names))
        self.channels = [f'{self.name}/{c}' for c in channel_names]
        return self.detector


class DetectorNode(Node):
    def __init__(self, role: str = 'detector', **kwargs):
        super().__init__(kwargs.pop('node_name', role), **kwargs)
        role = self.role = self.get_name()   # the role, also when started as `-r __node:=<role>`
        self.defaults = default_node_parameters()[role]
        p = {name: self.declare_parameter(name, default).value
             for name, default in self.defaults.items()}
        self.io = LockstepIO(self, role)
        self.pub_alarm = self.io.publisher(f'/{role}/alarm')
        self.diagnostics = DiagnosticsReporter(self.io)
        refuse_parameter_changes(self)
        if p[f'{role}.rule'] == 'mu':
            self._init_mu_rule(p)
            return
        self.params = DetectorParameters(k_sigma=float(p[f'{role}.k_sigma']),
                                         confirm_samples=int(p[f'{role}.confirm_samples']),
                                         clear_hold_s=float(p[f'{role}.clear_hold_s']))
        self.pub_events = self.io.publisher(f'/{role}/events')
        self.pub_thresholds = self.io.publisher(f'/{role}/thresholds')
        self.sources: dict[str, Source] = {}   # topic -> source
        for name in p[f'{role}.sources']:
            src = self._declare_source(name)
            if src is not None:
                self.sources[src.topic] = src
        # every contract topic the detector is a (barrier) subscriber of must be received
        self._ignored_logged = set()
        for spec in self.io.contract.subscribed_by(role):
            self.io.subscription(spec.name, lambda msg, _t=spec.name: self.on_residual(_t, msg))
        for topic, src in self.sources.items():
            if topic not in self.io.sub_counts:
                self.get_logger().error(f'source {src.name!r}: the contract does not list the '
                                        f'detector as a subscriber of {topic}; source ignored')

    # -- the mu rule ----------------------------------------------------------------------------
    def _init_mu_rule(self, p) -> None:
        r = self.role
        mu = float(p[f'{r}.mu'])
        rule = CalibratedThreshold(mu=mu if mu > 0 else None, mu_factor=float(p[f'{r}.mu_factor']),
                                   mu_min=float(p[f'{r}.mu_min']),
                                   calibration_start_s=float(p[f'{r}.calibration_start_s']),
                                   calibration_window_s=float(p[f'{r}.calibration_window_s']))
        self.detector = Detector.calibrated(rule)
        self._last_stamp_ns = -1
        self._latched = False
        for spec in self.io.contract.subscribed_by(r):
            self.io.subscription(spec.name, self.on_scalar_residual)

    def on_scalar_residual(self, msg) -> None:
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
        det.update(t, r)
        alarm = bool(det.latched[0])
        if alarm and not self._latched:
            self._latched = True
            self.get_logger().warning(f'alarm latched at t={t:.3f} s: residual {r[0]:.3e} > mu '
                                      f'{float(det.thresholds[0]):.3e}')
        self.pub_alarm.publish(joint_state_cdr(
            t_ns, MU_ALARM_NAMES, (float(alarm), float(det.armed(t)), float(det.thresholds[0]),
                                   float(r[0]), float(det.floor[0])), self.role))
        armed = det.armed(t)
        self.diagnostics.report(t_ns, (alarm, armed), lambda: [mu_rule_status(
            self.role, alarm, armed, det.armed_from_s, float(r[0]), float(det.thresholds[0]),
            float(det.alarm_time_s[0]))])

    # -- the k sigma rule -----------------------------------------------------------------------
    def _declare_source(self, name: str) -> Source | None:
        def declared(key, kind):
            full = f'{self.role}.{name}.{key}'
            if full in self.defaults:
                return self.get_parameter(full).value
            return self.declare_parameter(full, kind).value

        try:
            topic = declared('topic', Parameter.Type.STRING)
            sigma = declared('sigma', Parameter.Type.DOUBLE_ARRAY)
            floor = declared('floor', Parameter.Type.DOUBLE_ARRAY)
        except Exception as exc:   # rclpy type errors: name the parameter, keep running
            self.get_logger().error(f'source {name!r} ignored: {exc}')
            return None
        if not topic or sigma is None:
            self.get_logger().error(f'source {name!r} ignored: give {self.role}.{name}.topic and .sigma')
            return None
        floor = [0.0] if floor is None else floor
        sigma_arr, floor_arr = np.asarray(sigma, float), np.asarray(floor, float)
        if not (np.all(np.isfinite(sigma_arr)) and np.all(sigma_arr >= 0) and sigma_arr.size
                and np.all(np.isfinite(floor_arr)) and np.all(floor_arr >= 0) and floor_arr.size):
            self.get_logger().error(f'source {name!r} ignored: its sigma and floor must be '
                                    f'finite and >= 0 (got {list(sigma)}, {list(floor)})')
            return None
        self.get_logger().info(f'source {name!r}: {topic}, sigma {list(sigma)}, floor {list(floor)}, '
                               f'k_sigma {self.params.k_sigma}, confirm {self.params.confirm_samples}, '
                               f'clear hold {self.params.clear_hold_s} s')
        return Source(name, topic, sigma, floor, self.params)

    def on_residual(self, topic: str, msg) -> None:
        src = self.sources.get(topic)
        if src is None or src.disabled:
            if topic not in self._ignored_logged:
                self._ignored_logged.add(topic)
                self.get_logger().warning(f'{topic} is not a configured source: received, not judged'
                                          + (f' ({src.disabled})' if src is not None else ''))
            return
        t_ns = stamp_ns(msg.header.stamp)
        if t_ns <= src.last_stamp_ns:
            return
        r = joint_values(msg)
        try:
            det = src.detector
            if det is None:
                det = src.build(list(msg.name))
                self.pub_thresholds.publish(joint_state_cdr(t_ns, src.channels, det.thresholds, src.name))
            if list(msg.name) != list(det.channel_names):
                raise DetectorError(f'channels {list(msg.name)} differ from {list(det.channel_names)}')
            events = det.update(t_ns / 1e9, r)
        except DetectorError as exc:
            if src.detector is None:
                src.disabled = str(exc)
            self.get_logger().error(f'skipped residual of {src.name!r} at t={t_ns * 1e-9:.3f} s: {exc}',
                                    throttle_duration_sec=5.0)
            return
        src.last_stamp_ns = t_ns
        active_names = self._active_names()
        for ev in events:
            payload = {**ev.as_dict(), 'source': src.name, 'topic': topic, 'stamp_ns': t_ns,
                       'active': active_names}
            self.pub_events.publish(String(data=json.dumps(payload, separators=(',', ':'))))
            text = (f't={ev.t_s:.3f} s: {ev.kind} on {src.name}/{ev.channel_name} (|r| '
                    f'{abs(ev.residual):.3g} vs mu {ev.threshold:.3g}, since {ev.onset_s:.3f} s); '
                    f'active: {", ".join(active_names) or "none"}')
            if ev.kind == 'alarm':   # (rclpy: one severity per logging call site)
                self.get_logger().warning(text)
            else:
                self.get_logger().info(text)
        active = det.active
        any_active = bool(active.any()) or any(s.detector is not None and s.detector.active.any()
                                               for s in self.sources.values() if s is not src)
        self.pub_alarm.publish(joint_state_cdr(t_ns, ['alarm', *src.channels],
                                               [float(any_active), *active.astype(float)], src.name))
        src.last_residual = r
        built = [s for s in self.sources.values() if s.detector is not None]
        key = tuple((s.name, s.detector.active.tobytes(), s.detector.confirming.tobytes()) for s in built)
        self.diagnostics.report(t_ns, key, lambda: [status for s in built for status in self._statuses(s)])

    def _statuses(self, src: Source) -> list:
        """The diagnostics statuses of one source after its newest judged sample."""
        det = src.detector
        r = src.last_residual if src.last_residual is not None else np.full(det.size, np.nan)
        return k_sigma_statuses(self.role, src.name, det.channel_names, r, det.thresholds,
                                det.active, det.confirming, det.alarm_time_s)

    def _active_names(self) -> list[str]:
        out = []
        for s in self.sources.values():
            if s.detector is not None:
                out += [s.channels[i] for i in s.detector.isolated]
        return out


class EncodingDetectorNode(DetectorNode):
    """The ``encoding_detector`` role in-process (its parameters select the mu rule)."""

    def __init__(self, role: str = 'encoding_detector', **kwargs):
        super().__init__(role, **kwargs)


def main(args=None):
    return run_node(DetectorNode, args)


def main_encoding(args=None):
    """``encoding_detector_node``: the node under the ``encoding_detector`` role."""
    return run_node(EncodingDetectorNode, args)


if __name__ == '__main__':
    main()
