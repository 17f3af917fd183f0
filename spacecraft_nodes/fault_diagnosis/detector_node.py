"""Detector node: per-channel alarms on the residuals of one or more sources (issue 3, generic).

A thin shell over :class:`~spacecraft_nodes.core.detector.Detector`, one per *source*.  A source is
a residual topic (a ``JointState``: one channel per ``name``, residual in ``position`` in the
channel's SI unit, stamped with the sample time ``t_k``) with the noise statistics its thresholds
come from.  Parameters:

* ``k_sigma``, ``confirm_samples``, ``clear_hold_s`` - shared by every source (and, for the UIO
  source, identical to the UIO's internal hypothesis: the scenario's ``detector`` section feeds
  both);
* ``sources`` - the source names, e.g. ``['uio']``; for each name ``<s>``:

  - ``<s>_topic``  the residual topic (default for ``uio``: ``/uio/residual``),
  - ``<s>_sigma``  fault-free residual std per channel (SI; one value = the same for all),
  - ``<s>_floor``  absolute lower bound of ``mu`` (SI; one value or one per channel; 0 = none).

Threshold rule (documented in :mod:`spacecraft_nodes.core.detector`): ``mu_i = max(k_sigma
sigma_i, floor_i)``; with ``k_sigma = 4``, ``confirm_samples = 2`` a white Gaussian residual
gives ~1.4e-4 expected false alarms in 10 min on six channels at 10 Hz.  A channel alarms after
``confirm_samples`` consecutive ``|r| > mu`` (isolation: the channels whose alarm is active), the
alarm is held (latched) while the residual stays above ``mu`` and clears after ``clear_hold_s``
at or below it (a ``cleared`` event).

Adding a source (another layer): put ``detector`` in the residual topic's ``subscribers`` in the
contract (one line) and pass ``sources += ['<s>']`` with ``<s>_topic``/``<s>_sigma``/``<s>_floor``
from the layer's parameter builder; the node declares those parameters for every listed source.
The node subscribes to every contract topic that lists ``detector`` as a subscriber (the lockstep
barrier counts on it) and judges those configured as a source; others are received and ignored.

Outputs (one source per message): ``/detector/alarm`` (``alarm`` = any active alarm, then
``<source>/<channel>`` 0/1) for every judged sample, ``/detector/events`` (JSON, one per alarm or
cleared event, with the isolated set after it) and ``/detector/thresholds`` (``mu`` per channel,
once per source at its first sample).  Policy for missing samples: a residual sample is judged
when it arrives (samples are independent; the confirmation counts consecutive *received*
samples of the source); a NaN channel means "no sample on that channel" and leaves its counters
unchanged; a sample not newer than the last judged one of its source is ignored; a message with
an Inf, or whose channels do not match the source's ``sigma``, is logged and skipped.
"""
from __future__ import annotations

import json
import math

import numpy as np
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import String

from spacecraft_nodes.core.detector import Detector, DetectorError, DetectorParameters
from spacecraft_nodes.graph.messages import joint_state, joint_values, stamp_ns
from spacecraft_nodes.graph.common import run_node
from spacecraft_nodes.graph.lockstep import LockstepIO

__all__ = ['DetectorNode', 'main', 'PARAMETERS', 'Source']

PARAMETERS = {
    'k_sigma': 4.0,
    'confirm_samples': 2,
    'clear_hold_s': 2.0,
    'sources': ['uio'],
    'uio_topic': '/uio/residual',
    'uio_sigma': [math.radians(0.05)] * 3 + [math.radians(0.01)] * 3,
    'uio_floor': [0.0],
}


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
        p = {name: self.declare_parameter(name, default).value for name, default in PARAMETERS.items()}
        self.params = DetectorParameters(k_sigma=float(p['k_sigma']),
                                         confirm_samples=int(p['confirm_samples']),
                                         clear_hold_s=float(p['clear_hold_s']))
        self.io = LockstepIO(self, role)
        self.pub_alarm = self.io.publisher('/detector/alarm')
        self.pub_events = self.io.publisher('/detector/events')
        self.pub_thresholds = self.io.publisher('/detector/thresholds')
        self.sources: dict[str, Source] = {}   # topic -> source
        for name in p['sources']:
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

    def _declare_source(self, name: str) -> Source | None:
        def declared(key, kind):
            full = f'{name}_{key}'
            if full in PARAMETERS:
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
            self.get_logger().error(f'source {name!r} ignored: give {name}_topic and {name}_sigma')
            return None
        floor = [0.0] if floor is None else floor
        sigma_arr, floor_arr = np.asarray(sigma, float), np.asarray(floor, float)
        if not (np.all(np.isfinite(sigma_arr)) and np.all(sigma_arr >= 0) and sigma_arr.size
                and np.all(np.isfinite(floor_arr)) and np.all(floor_arr >= 0) and floor_arr.size):
            self.get_logger().error(f'source {name!r} ignored: {name}_sigma and {name}_floor must be '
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
                self.pub_thresholds.publish(joint_state(t_ns, src.channels, det.thresholds, src.name))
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
        self.pub_alarm.publish(joint_state(t_ns, ['alarm', *src.channels],
                                           [float(any_active), *active.astype(float)], src.name))

    def _active_names(self) -> list[str]:
        out = []
        for s in self.sources.values():
            if s.detector is not None:
                out += [s.channels[i] for i in s.detector.isolated]
        return out


def main(args=None):
    return run_node(DetectorNode, args)


if __name__ == '__main__':
    main()
