"""The fault-diagnosis layer's hook in the plant node: sensor faults and their ground truth.

:class:`PlantFaults` corrupts the *measurement*, never the motion,
``y(k) = C x(k) + n(k) + D_f a(k)`` (the controller then feeds the corrupted sample back, which is
how a fault reaches the dynamics in this graph).  With no fault scheduled, no live fault and
``faults.publish_truth`` off (the defaults) the sample passes untouched.

* Scheduled faults: the typed parameters ``faults.count`` and ``faults.<i>.{type, sensor
  (1-based), start_s, end_s, magnitude (SI), period_s, duty_cycle}`` (built from the scenario by
  :func:`spacecraft_nodes.fault_diagnosis.scenario.plant_parameters`) become one
  :class:`~spacecraft_nodes.fault_diagnosis.core.faults.FaultSchedule`; an invalid entry is
  logged and skipped.
* Live faults (command kind ``fault``, :class:`~spacecraft_nodes.fault_diagnosis.scenario.FaultSpec`):
  ``start NAME`` adds a fault from the tick the command is relayed (or from its ``start_s``, which
  may not lie before that tick), ``change NAME`` replaces it from that tick (a drift restarts its
  ramp, a stuck-at latches anew), ``stop NAME`` ends it.  Each is its own one-fault schedule,
  applied after the scheduled ones in the order they were started.
* Time is the sample's stamp (``t_k = k Ts`` exactly); noise-increase draws come from
  ``stream(seed, FAULT_STREAM)``: a run is deterministic and equal to the pure-numpy loop
  :func:`spacecraft_nodes.fault_diagnosis.core.robustness.simulate_closed_loop`.
* Ground truth: ``/plant/fault_truth`` carries, for every sample, ``a(k) = y(k) - (C x(k) +
  n(k))`` per channel and the active flags, from the first sample when ``faults.publish_truth``
  is set, else from the tick of the first live ``fault`` command.
"""
from __future__ import annotations

import numpy as np
from pydantic import ValidationError
from rclpy.parameter import Parameter

from spacecraft_nodes.core.rng import stream
from spacecraft_nodes.fault_diagnosis.core.faults import FAULT_STREAM, Fault, FaultError, FaultSchedule
from spacecraft_nodes.graph.commands import CommandError
from spacecraft_nodes.graph.hooks import Hook, declare_entries
from spacecraft_nodes.graph.messages import joint_state, tick_time_ns
from spacecraft_nodes.scenario_base import one_line_error

__all__ = ['PlantFaults', 'FAULT_FIELDS']

# one typed parameter per field of each entry: faults.<i>.<field>
FAULT_FIELDS = {'type': Parameter.Type.STRING, 'sensor': Parameter.Type.INTEGER,
                'start_s': Parameter.Type.DOUBLE, 'end_s': Parameter.Type.DOUBLE,
                'magnitude': Parameter.Type.DOUBLE, 'period_s': Parameter.Type.DOUBLE,
                'duty_cycle': Parameter.Type.DOUBLE}


def fault_from_entry(entry: dict, suite) -> Fault:
    """The core fault of one ``faults.<i>`` entry (``sensor`` 1-based, SI magnitude)."""
    index = int(entry['sensor']) - 1
    if not 0 <= index < suite.size:
        raise FaultError(f'sensor: {entry["sensor"]} is not a sensor of the {suite.name!r} suite')
    return Fault(entry['type'], index, entry['start_s'], entry.get('end_s'),
                 entry.get('magnitude', 0.0), entry.get('period_s'), entry.get('duty_cycle'),
                 suite.channel_names[index])


class PlantFaults(Hook):
    """Plant side of the fault layer (module docstring)."""

    def __init__(self, host):
        p = host.params
        self.host = host
        self.suite = host.suite
        self.period_s = float(p['sample_time_s'])
        self.pub_truth = host.publisher('/plant/fault_truth')
        self.publish_truth = bool(p['faults.publish_truth'])
        self.rng = stream(int(p['seed']), FAULT_STREAM)
        faults = []
        for i, entry in enumerate(declare_entries(host, 'faults', FAULT_FIELDS)):
            try:
                faults.append(fault_from_entry(entry, self.suite))
            except (FaultError, KeyError, TypeError) as exc:
                host.logger.error(f'sensor fault skipped: faults.{i}: {exc}')
        for f in faults:
            host.logger.info(f'sensor fault scheduled: {f.label} from {f.start_s:g} s'
                             + ('' if f.end_s is None else f' to {f.end_s:g} s'))
        self.schedule = FaultSchedule(tuple(faults), self.suite.size) if faults else None
        self.live: dict[str, FaultSchedule] = {}
        self.names = list(self.suite.channel_names) + [f'active_{c}' for c in self.suite.channel_names]
        host.handle('fault', self.on_command)

    def corrupt_sample(self, t_ns: int, y):
        """The sample ``y(k)`` with every active fault applied; publishes the ground truth."""
        if self.schedule is None and not self.live and not self.publish_truth:
            return y
        t_s = t_ns / 1e9
        y_clean = np.asarray(y, dtype=float)
        y_out = y_clean
        active = np.zeros(self.suite.size, dtype=bool)
        for schedule in ([self.schedule] if self.schedule is not None else []) + list(self.live.values()):
            y_out, act, _ = schedule.apply(t_s, y_out, self.rng)
            active |= act
        if self.publish_truth:
            a = y_out - y_clean
            self.pub_truth.publish(joint_state(t_ns, self.names, np.concatenate([a, active]),
                                               self.suite.name))
        return y_out

    # -- live commands (kind 'fault') ---------------------------------------------------------
    def _build(self, spec, t_s: float):
        if spec.start_s is not None and spec.start_s < t_s - 1e-9:
            raise CommandError(f'spec.start_s: {spec.start_s:g} s is before the tick the command '
                               f'takes effect ({t_s:g} s)')
        if spec.end_s is not None and spec.end_s <= t_s + 1e-9:
            raise CommandError(f'spec.end_s: {spec.end_s:g} s is not after the tick the command '
                               f'takes effect ({t_s:g} s)')
        try:
            fault = spec.to_fault(self.suite, start_s=t_s)
        except ValidationError as exc:     # suite-dependent: sensor number, unit of the channel
            raise CommandError(one_line_error(exc, 'spec.')) from None
        except FaultError as exc:
            raise CommandError(f'spec: {exc}') from None
        return FaultSchedule((fault,), self.suite.size)

    def on_command(self, cmd, spec, tick: int) -> None:
        t_s = tick_time_ns(tick, self.period_s) / 1e9
        name = cmd.name
        if cmd.action == 'start':
            if name in self.live:
                raise CommandError(f'a fault named {name!r} is running already; change or stop it')
            self.live[name] = self._build(spec, t_s)
        elif cmd.action == 'change':
            if name not in self.live:
                raise CommandError(f'no running fault named {name!r} (running: '
                                   f'{", ".join(self.live) or "none"})')
            self.live[name] = self._build(spec, t_s)
        else:
            if self.live.pop(name, None) is None:
                raise CommandError(f'no running fault named {name!r} (running: '
                                   f'{", ".join(self.live) or "none"})')
        self.publish_truth = True
        what = spec.label() if spec is not None else 'stopped'
        self.host.logger.info(f'tick {tick} (t={t_s:g} s): fault {cmd.action} {name}: {what}')
