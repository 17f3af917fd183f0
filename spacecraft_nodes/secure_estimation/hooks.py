"""The secure-estimation layer's hook in the network: sensor attacks ``y_i(k) = C_i x(k) + a_i(k)``.

:class:`NetworkSensorAttacks` adds the active attacks to every plant sample before the link's
delay and loss.  The attacks are :mod:`spacecraft_nodes.secure_estimation.core.sensor_attacks`
objects evaluated at the sample's stamp, so a run is deterministic; ``/network/attack_truth``
records the ``a_i(k)`` added to every sample.

Sources of attacks:

* the scenario's ``sensor_attacks`` list as typed parameters, ``sensor_attacks.count`` and
  ``sensor_attacks.<i>.{type, channels (1-based), start_s, end_s, magnitude (SI, one per
  channel), channel_unit, frequency_hz, phase_rad, record_start_s, record_end_s}`` (the fields of
  the core attack, built by :func:`spacecraft_nodes.secure_estimation.scenario.attack_entries`);
  an invalid entry is logged and skipped, the others run;
* live commands of kind ``sensor_attack`` (``spacecraft inject sensor_attack start NAME --set
  type=bias --set sensor=4 --set bias_deg=5``): ``start`` adds the attack from the relayed tick (or
  from the spec's absolute ``start_s``), ``change`` replaces it, ``stop`` removes it.  A replay
  must be scheduled in the scenario (its recording window has to be observed first).

``sensor_attacks.publish_truth`` is set by the scenario when attacks are scheduled or the secure
estimator runs; a live attack switches it on.  An attack that fails while running (a replay that
recorded nothing) is logged and the scenario's attacks are switched off; the node keeps
forwarding.
"""
from __future__ import annotations

import math

import numpy as np
from rclpy.parameter import Parameter

from spacecraft_nodes.core.sensors import sensor_suite
from spacecraft_nodes.graph.commands import CommandError
from spacecraft_nodes.graph.hooks import Hook, declare_entries
from spacecraft_nodes.graph.messages import joint_state_cdr, joint_state_view, joint_values, stamp_ns, tick_time_ns
from spacecraft_nodes.secure_estimation.core.sensor_attacks import (BiasAttack, RampAttack, ReplayAttack,
                                                                    SensorAttackError, SensorAttackSchedule,
                                                                    SinusoidAttack)
from spacecraft_nodes.secure_estimation.scenario import live_sensor_attack

__all__ = ['NetworkSensorAttacks', 'ATTACK_FIELDS', 'attack_from_entry']

# one typed parameter per field of each entry: sensor_attacks.<i>.<field>
ATTACK_FIELDS = {'type': Parameter.Type.STRING, 'channels': Parameter.Type.INTEGER_ARRAY,
                 'start_s': Parameter.Type.DOUBLE, 'end_s': Parameter.Type.DOUBLE,
                 'magnitude': Parameter.Type.DOUBLE_ARRAY, 'channel_unit': Parameter.Type.STRING,
                 'frequency_hz': Parameter.Type.DOUBLE, 'phase_rad': Parameter.Type.DOUBLE,
                 'record_start_s': Parameter.Type.DOUBLE, 'record_end_s': Parameter.Type.DOUBLE}
_CLASSES = {cls.kind: cls for cls in (BiasAttack, RampAttack, SinusoidAttack, ReplayAttack)}


def attack_from_entry(entry: dict):
    """The core attack of one ``sensor_attacks.<i>`` entry."""
    fields = dict(entry)
    kind = fields.pop('type')
    if kind not in _CLASSES:
        raise SensorAttackError(f'type: unknown attack type {kind!r}; known: {", ".join(_CLASSES)}')
    fields['channels'] = tuple(int(c) for c in fields['channels'])
    fields.setdefault('end_s', math.inf)
    if 'magnitude' in fields:
        fields['magnitude'] = tuple(float(v) for v in fields['magnitude'])
    return _CLASSES[kind](**fields)


class NetworkSensorAttacks(Hook):
    def __init__(self, host):
        p = host.params
        self.host = host
        self.log = host.logger
        self.sample_time_s = float(p['sample_time_s'])
        self.pub_truth = host.publisher('/network/attack_truth')
        self.publish_truth = bool(p['sensor_attacks.publish_truth'])
        self.schedule: SensorAttackSchedule | None = None
        self._scenario_attacks: list = []
        self._live: dict = {}
        host.handle('sensor_attack', self.on_command)
        try:
            self.suite = sensor_suite(p['plant.sensors'])
        except KeyError as exc:
            self.suite = None
            self.log.error(f'sensor attacks disabled: plant.sensors: {exc.args[0]}')
            return
        for i, entry in enumerate(declare_entries(host, 'sensor_attacks', ATTACK_FIELDS)):
            try:
                attack = attack_from_entry(entry)
                SensorAttackSchedule([attack], self.suite)   # channels and units against the suite
            except (SensorAttackError, KeyError, TypeError, ValueError) as exc:
                self.log.error(f'sensor attack skipped: sensor_attacks.{i}: {exc}')
                continue
            self.log.info(f'sensor attack scheduled: {attack.describe()}')
            self._scenario_attacks.append(attack)
        self._rebuild()

    def _rebuild(self) -> None:
        attacks = self._scenario_attacks + list(self._live.values())
        self.schedule = SensorAttackSchedule(attacks, self.suite) if attacks else None

    # ------------------------------------------------------------------ samples
    def forward_sample(self, slot: int, msg):
        """The sample ``msg`` with the active attacks added (a new message if any is non-zero);
        publishes its ground truth."""
        if self.suite is None or (self.schedule is None and not self.publish_truth):
            return msg
        t_ns = stamp_ns(msg.header.stamp)
        y = joint_values(msg)
        a = None
        if self.schedule is not None and not np.isfinite(y).all():
            self.log.warning(f'sample at t={t_ns * 1e-9:.3f} s has non-finite values: forwarded '
                             'without attacks', throttle_duration_sec=10.0)
        elif self.schedule is not None:
            try:
                y_att, a = self.schedule.apply(t_ns * 1e-9, y)
                if a.any():
                    msg = joint_state_view(t_ns, msg.name, y_att, msg.header.frame_id)
            except SensorAttackError as exc:
                self.log.error(f"the scenario's sensor attacks are switched off at "
                               f't={t_ns * 1e-9:.3f} s: {exc}')
                self._scenario_attacks = []
                self._rebuild()
                a = None
        if self.publish_truth:
            values = a if a is not None else np.zeros(len(y))
            self.pub_truth.publish(joint_state_cdr(t_ns, msg.name, values, msg.header.frame_id))
        return msg

    # ------------------------------------------------------------------ live commands
    def on_command(self, cmd, spec, tick) -> None:
        """Kind ``sensor_attack`` (spec: :class:`~spacecraft_nodes.secure_estimation.scenario.SensorAttackSpec`)."""
        if self.suite is None:
            raise CommandError('sensor attacks are disabled on this network (bad sensors parameter)')
        if cmd.action == 'stop':
            if self._live.pop(cmd.name, None) is None:
                raise CommandError(f'no live sensor attack named {cmd.name!r} is running')
        else:
            if cmd.action == 'start' and cmd.name in self._live:
                raise CommandError(f'a sensor attack named {cmd.name!r} is running already; '
                                   'use action change')
            if cmd.action == 'change' and cmd.name not in self._live:
                raise CommandError(f'no live sensor attack named {cmd.name!r} to change')
            now_s = tick_time_ns(tick, self.sample_time_s) * 1e-9
            self._live[cmd.name] = live_sensor_attack(spec, self.suite, now_s)
            self.publish_truth = True
        self._rebuild()
        self.log.info(f'tick {tick}: sensor attack {cmd.action} {cmd.name}'
                      + ('' if cmd.action == 'stop' else f': {self._live[cmd.name].describe()}'))
