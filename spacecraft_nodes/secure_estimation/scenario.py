"""Scenario sections of the secure-state-estimation layer: the estimator and the attacks.

Two top-level sections of a scenario file (:class:`~spacecraft_nodes.scenario.Scenario`)::

    secure_estimator:             # the secure_estimator node runs when enabled
      enabled: true
      attacks: 1                  # budget M: at most M sensors attacked at once (0: none)
      decay_radius: 0.9           # every observer error pole inside |z| < decay_radius
      process_weight: 1.0         # q of the gain design Q = q I  (core.secure_estimator)
      measurement_weight: 1.0     # r of R = r I
      ambiguity_tolerance: 1.0e-9 # pi_S closer than this to the minimum count as a tie
      initial_rate_deg_s: [0, 0, 0]     # common observer start x_hat(0)
      initial_attitude_deg: [0, 0, 0]

    sensor_attacks:               # applied by the network to y on its way to the controller
      - {type: bias, sensor: 4, start_s: 40.0, bias_deg: 5.0}
      - {type: bias, sensor: gyro_q, start_s: 40.0, end_s: 80.0, bias_deg_s: 1.0}
      - {type: ramp, sensor: angle_phi, start_s: 40.0, slope_deg_per_s: 0.1}
      - {type: sinusoid, sensor: [1, 2], start_s: 40.0, amplitude_deg_s: 0.5, frequency_hz: 0.05}
      - {type: replay, sensor: 4, start_s: 60.0, record_start_s: 20.0, record_end_s: 40.0}

An attack adds ``a_i(t)`` to channel ``i`` during ``start_s <= t < end_s`` (``end_s`` omitted: to
the end of the run), see :mod:`spacecraft_nodes.secure_estimation.core.sensor_attacks`:

=========  =====================================================  =================================
type       a(t)                                                   magnitude field (exactly one)
=========  =====================================================  =================================
bias       constant                                               ``bias_deg`` / ``bias_deg_s``
ramp       slope * (t - start_s)                                  ``slope_deg_per_s`` /
                                                                  ``slope_deg_s_per_s``
sinusoid   amplitude * sin(2 pi frequency_hz (t - start_s) + phase) ``amplitude_deg`` /
                                                                  ``amplitude_deg_s``,
                                                                  ``frequency_hz``, ``phase_deg``
replay     recorded clean channel from [record_start_s,            ``record_start_s``,
           record_end_s), played back (looping) instead of the     ``record_end_s``
           live one
=========  =====================================================  =================================

``sensor`` is a 1-based sensor number (``4`` is the roll-angle sensor of the ``six`` suite), a
channel name (``angle_phi``), or a list of them (the same magnitude on each).  Magnitudes are
degree-based with the unit in the name: ``*_deg`` fields are for channels measured in rad (angle,
summation, compact channels), ``*_deg_s`` fields for rate gyros (rad/s); the scenario check
rejects the wrong one, naming the field.

Live injection
--------------
:class:`SensorAttackSpec` is the attack *without* a schedule (``start_s`` optional: "now"); it is
it validates the ``spec`` of a live command as well, e.g.
``{"type": "bias", "sensor": 4, "bias_deg": 5.0}``, with :meth:`SensorAttackSpec.check_against`
for the suite-dependent checks and :meth:`SensorAttackSpec.to_attack` to build the core attack.
:class:`ScheduledSensorAttack` (scenario files) requires ``start_s``.

ROS parameters
--------------
Dotted names equal to the scenario paths, SI inside.  The network gets the attack list as typed
parameters, ``sensor_attacks.count`` and ``sensor_attacks.<i>.<field>`` (:func:`attack_entries`:
the fields of the core attack, channels as 1-based numbers, magnitudes converted to SI), so a
node builds the core attack without the scenario's schema.
"""
from __future__ import annotations

import math
from typing import Annotated, Any, ClassVar, Literal, Sequence

from pydantic import Field, PlainValidator, ValidationError, model_validator
from pydantic_core import PydanticCustomError

from spacecraft_nodes.scenario_base import DEG, Finite, NonNegative, Positive, Strict, Vec3, one_line_error
from spacecraft_nodes.scenario_signals import ChannelSignalSpec, fail

__all__ = ['SecureEstimatorSpec', 'SensorAttackSpec', 'ScheduledSensorAttack', 'ATTACK_TYPES',
           'MAGNITUDE_FIELDS', 'check_scenario', 'check_sensor_attacks',
           'secure_estimator_parameters', 'network_attack_parameters', 'attack_entries',
           'one_line_error', 'live_sensor_attack']

ATTACK_TYPES = ('bias', 'ramp', 'sinusoid', 'replay')
# attack type -> its magnitude fields (exactly one must be given; replay has none)
MAGNITUDE_FIELDS = {
    'bias': ('bias_deg', 'bias_deg_s'),
    'ramp': ('slope_deg_per_s', 'slope_deg_s_per_s'),
    'sinusoid': ('amplitude_deg', 'amplitude_deg_s'),
    'replay': (),
}
# the other fields of each attack type
REQUIRED_FIELDS = {'sinusoid': ('frequency_hz',), 'replay': ('record_start_s', 'record_end_s')}
OPTIONAL_FIELDS = {'sinusoid': ('phase_deg',)}
# magnitude field -> SI unit of the channels it is meant for
_CHANNEL_UNIT = {'bias_deg': 'rad', 'bias_deg_s': 'rad/s', 'slope_deg_per_s': 'rad',
                 'slope_deg_s_per_s': 'rad/s', 'amplitude_deg': 'rad', 'amplitude_deg_s': 'rad/s'}


def _sensor_ref(value):
    refs = value if isinstance(value, list) else [value]
    if not refs:
        raise PydanticCustomError('sensor_ref', 'name at least one sensor')
    for ref in refs:
        if isinstance(ref, bool) or not isinstance(ref, (int, str)) or \
                (isinstance(ref, int) and ref < 1) or (isinstance(ref, str) and not ref):
            raise PydanticCustomError('sensor_ref', 'a sensor is a 1-based sensor number, a '
                                      'channel name (e.g. angle_phi), or a list of them')
    if len(set(map(str, refs))) != len(refs):
        raise PydanticCustomError('sensor_ref', 'a sensor is listed twice')
    return value


SensorRef = Annotated[Any, PlainValidator(_sensor_ref, json_schema_input_type=int | str | list[int | str])]


class SensorAttackSpec(ChannelSignalSpec):
    """One additive sensor attack (see the module docstring); ``start_s`` optional ("now")."""

    type: Literal['bias', 'ramp', 'sinusoid', 'replay']
    sensor: SensorRef
    start_s: NonNegative | None = None
    end_s: Positive | None = None
    bias_deg: Finite | None = None
    bias_deg_s: Finite | None = None
    slope_deg_per_s: Finite | None = None
    slope_deg_s_per_s: Finite | None = None
    amplitude_deg: Finite | None = None
    amplitude_deg_s: Finite | None = None
    frequency_hz: NonNegative | None = None
    phase_deg: Finite | None = None
    record_start_s: NonNegative | None = None
    record_end_s: NonNegative | None = None

    NOUN: ClassVar[str] = 'attack'
    MAGNITUDE_FIELDS: ClassVar[dict] = MAGNITUDE_FIELDS
    REQUIRED_FIELDS: ClassVar[dict] = REQUIRED_FIELDS
    OPTIONAL_FIELDS: ClassVar[dict] = OPTIONAL_FIELDS
    CHANNEL_UNIT: ClassVar[dict] = _CHANNEL_UNIT

    @model_validator(mode='after')
    def _fields_of_the_type(self):
        self.check_type_fields()
        if self.type == 'replay':
            if not self.record_end_s > self.record_start_s:
                fail(('record_end_s',), f'must be later than record_start_s '
                     f'({self.record_start_s})', self.record_end_s)
            if self.start_s is not None and self.record_end_s > self.start_s:
                fail(('record_end_s',), f'the replayed window must be recorded before it is '
                     f'played: record_end_s is after start_s ({self.start_s})', self.record_end_s)
        return self

    # ------------------------------------------------------------------ suite-dependent
    @property
    def sensors(self) -> tuple:
        """The sensor references as a tuple (numbers and/or names)."""
        return tuple(self.sensor) if isinstance(self.sensor, list) else (self.sensor,)

    def check_against(self, suite, loc: Sequence = (), sample_time_s: float | None = None
                      ) -> tuple[int, ...]:
        """Resolve the sensors in ``suite`` and check the magnitude unit; return 1-based numbers.

        Raises a pydantic ``ValidationError`` whose location is ``loc`` + the offending field.
        """
        refs = self.sensors
        numbers = []
        for j, ref in enumerate(refs):
            where = (*loc, 'sensor') if len(refs) == 1 and not isinstance(self.sensor, list) \
                else (*loc, 'sensor', j)
            try:
                numbers.append(suite.index(ref) + 1)
            except KeyError as exc:
                fail(where, str(exc.args[0]), ref)
        if len(set(numbers)) != len(numbers):
            fail((*loc, 'sensor'), 'the same sensor is listed twice (by number and by name)',
                  self.sensor)
        field = self.magnitude_field
        if field is not None:
            want = _CHANNEL_UNIT[field]
            for i in numbers:
                unit = suite.units[i - 1]
                if unit != want:
                    other = next(f for f in MAGNITUDE_FIELDS[self.type] if f != field)
                    fail((*loc, field), f'sensor {i} ({suite.channel_names[i - 1]}) measures '
                          f'{unit}; give {other} instead', getattr(self, field))
        if self.type == 'replay' and sample_time_s:
            first = math.ceil(self.record_start_s / sample_time_s - 1e-9) * sample_time_s
            if not first < self.record_end_s - 1e-9:
                fail((*loc, 'record_end_s'), f'the window [{self.record_start_s}, '
                      f'{self.record_end_s}) s holds no sample (Ts = {sample_time_s} s)',
                      self.record_end_s)
        return tuple(numbers)

    def to_attack(self, suite, start_s: float | None = None):
        """The core :class:`~spacecraft_nodes.secure_estimation.core.sensor_attacks.SensorAttack` (SI inside).

        ``start_s`` is used when the spec has none (a live attack starting now).
        """
        from spacecraft_nodes.secure_estimation.core import sensor_attacks as sa

        channels = self.check_against(suite)
        start = self.start_s if self.start_s is not None else start_s
        if start is None:
            raise ValueError('the attack has no start_s')
        end = math.inf if self.end_s is None else self.end_s
        f = self.magnitude_field
        value = None if f is None else getattr(self, f)
        if self.type == 'bias':
            if f == 'bias_deg':
                return sa.bias_deg(channels, magnitude_deg=value, start_s=start, end_s=end)
            return sa.bias_deg_s(channels, magnitude_deg_s=value, start_s=start, end_s=end)
        if self.type == 'ramp':
            if f == 'slope_deg_per_s':
                return sa.ramp_deg_per_s(channels, slope_deg_per_s=value, start_s=start, end_s=end)
            return sa.ramp_deg_s_per_s(channels, slope_deg_s_per_s=value, start_s=start, end_s=end)
        if self.type == 'sinusoid':
            phase = self.phase_deg or 0.0
            if f == 'amplitude_deg':
                return sa.sinusoid_deg(channels, amplitude_deg=value, frequency_hz=self.frequency_hz,
                                       start_s=start, end_s=end, phase_deg=phase)
            return sa.sinusoid_deg_s(channels, amplitude_deg_s=value, frequency_hz=self.frequency_hz,
                                     start_s=start, end_s=end, phase_deg=phase)
        return sa.replay(channels, record_start_s=self.record_start_s,
                         record_end_s=self.record_end_s, start_s=start, end_s=end)


class ScheduledSensorAttack(SensorAttackSpec):
    """An attack of a scenario file: ``start_s`` is required."""

    start_s: NonNegative


class SecureEstimatorSpec(Strict):
    """The ``secure_estimator`` section (see the module docstring)."""

    enabled: bool = False
    attacks: Annotated[int, Field(ge=0, le=64)] = 1
    decay_radius: Annotated[float, Field(gt=0.0, le=1.0, allow_inf_nan=False)] = 0.9
    process_weight: Positive = 1.0
    measurement_weight: Positive = 1.0
    ambiguity_tolerance: NonNegative = 1e-9
    initial_rate_deg_s: Vec3 = [0.0, 0.0, 0.0]
    initial_attitude_deg: Vec3 = [0.0, 0.0, 0.0]


# ---------------------------------------------------------------------- checks and parameters
def check_sensor_attacks(attacks: Sequence[SensorAttackSpec], suite_name: str,
                         sample_time_s: float | None = None,
                         loc: Sequence = ('sensor_attacks',)) -> None:
    """Suite-dependent checks of every attack (channels exist, magnitude units match)."""
    from spacecraft_nodes.core.sensors import sensor_suite

    suite = sensor_suite(suite_name)
    for i, spec in enumerate(attacks):
        spec.check_against(suite, (*loc, i), sample_time_s)


_CLI_SUITE_NAMES = {'six': '6', 'nine': '9', 'compact': 'compact'}


def check_scenario(s) -> None:
    """Cross-field checks of a :class:`~spacecraft_nodes.scenario.Scenario` (``Layer.check``): attacks against the plant's sensor suite, and an attack budget
    the secure estimator can be built for."""
    check_sensor_attacks(s.sensor_attacks, s.plant.sensors, s.sample_time_s)
    est = s.secure_estimator
    if s.controller.state_source == 'secure_estimate' and not est.enabled:
        fail(('controller', 'state_source'), 'secure_estimate needs secure_estimator.enabled: true',
             s.controller.state_source)
    if est.enabled:
        from spacecraft_nodes.secure_estimation.core.observability import ObservabilityError, analyze_suite_observability
        from spacecraft_nodes.core.sensors import sensor_suite

        suite = sensor_suite(s.plant.sensors)
        try:
            report = analyze_suite_observability(suite, est.attacks)
        except ObservabilityError as exc:
            fail(('secure_estimator', 'attacks'), str(exc), est.attacks)
        if not report.candidates:
            cli_name = _CLI_SUITE_NAMES.get(suite.name, suite.name)
            fail(('secure_estimator', 'attacks'),
                  f"M = {est.attacks} is infeasible for the '{suite.name}' suite: no observable "
                  f'{report.level1_size}-sensor subset contains an observable '
                  f'{report.level2_size}-sensor subset (see spacecraft observability --sensors '
                  f'{cli_name} --attacks {est.attacks})', est.attacks)


def attack_entries(attacks: Sequence[SensorAttackSpec], suite_name: str) -> dict:
    """The attack list as the network's typed parameters ``sensor_attacks.count`` and
    ``sensor_attacks.<i>.<field>``: the fields of the core attack (channels 1-based, SI)."""
    import dataclasses

    from spacecraft_nodes.core.sensors import sensor_suite

    suite = sensor_suite(suite_name)
    out = {'sensor_attacks.count': len(attacks)}
    for i, spec in enumerate(attacks):
        attack = spec.to_attack(suite)
        entry = {'type': attack.kind}
        for f in dataclasses.fields(attack):
            value = getattr(attack, f.name)
            if not f.init or value is None or (f.name == 'end_s' and math.isinf(value)):
                continue
            if f.name == 'channels':
                value = [suite.index(c) + 1 for c in value]
            elif f.name == 'magnitude':
                value = [float(v) for v in value]
            entry[f.name] = value
        out.update({f'sensor_attacks.{i}.{k}': v for k, v in entry.items()})
    return out


def live_sensor_attack(spec: SensorAttackSpec, suite, now_s: float):
    """The core attack of a live command's ``spec`` (kind ``sensor_attack``), starting at the
    spec's absolute ``start_s`` or, without one, at ``now_s`` (the tick the command is relayed).

    Raises ``ValueError`` with one line naming the field (the reason sent back on the status
    topic), also for a replay: its recording window must be observed, so schedule it in the
    scenario.
    """
    if spec.type == 'replay':
        raise ValueError('spec.type: a replay attack must be scheduled in the scenario '
                         '(sensor_attacks), so that its recording window is observed')
    try:
        spec.check_against(suite, ('spec',))
    except ValidationError as exc:
        raise ValueError(one_line_error(exc)) from None
    start = float(now_s) if spec.start_s is None else spec.start_s
    if spec.end_s is not None and not spec.end_s > start:
        raise ValueError(f'spec.end_s: must be later than the start ({start:g} s) (got {spec.end_s})')
    return spec.to_attack(suite, start_s=start)


def _initial_state(e: SecureEstimatorSpec) -> list[float]:
    return [float(v) * DEG for v in e.initial_rate_deg_s] + \
        [float(v) * DEG for v in e.initial_attitude_deg]


def _fixed_delay_ticks(direction, sample_time_s: float) -> int:
    """The fixed part of one link direction's delay in ticks (``delay_ticks`` + ``latency_s``
    rounded up to whole ticks, as the network applies it); jitter is not included."""
    latency = float(getattr(direction, 'latency_s', 0.0) or 0.0)
    return int(direction.delay_ticks) + int(math.ceil(latency / sample_time_s - 1e-9))


def secure_estimator_parameters(s) -> dict:
    """ROS parameters (SI) of the ``secure_estimator`` role for scenario ``s``.

    The estimator's model is the controller's (``controller.model_inertia_kg_m2``: the ground
    segment's knowledge, not the true plant); ``input_delay_ticks`` is the link's fixed delay
    from a sample to the torque it causes (uplink + downlink, without jitter), see the node's
    docstring.
    """
    e = s.secure_estimator
    return {
        'sample_time_s': float(s.sample_time_s),
        'plant.sensors': s.plant.sensors,
        'controller.model_inertia_kg_m2': [float(v) for v in s.controller.model_inertia_kg_m2],
        'secure_estimator.attacks': int(e.attacks),
        'secure_estimator.decay_radius': float(e.decay_radius),
        'secure_estimator.process_weight': float(e.process_weight),
        'secure_estimator.measurement_weight': float(e.measurement_weight),
        'secure_estimator.ambiguity_tolerance': float(e.ambiguity_tolerance),
        'secure_estimator.initial_state': _initial_state(e),
        'secure_estimator.input_delay_ticks': _fixed_delay_ticks(s.link.uplink, s.sample_time_s)
        + _fixed_delay_ticks(s.link.downlink, s.sample_time_s),
    }


def network_attack_parameters(s) -> dict:
    """The network's attack parameters: the suite, the typed attack list and whether to publish
    ``/network/attack_truth`` (with attacks, or when the estimator runs)."""
    return {
        'plant.sensors': s.plant.sensors,
        **attack_entries(s.sensor_attacks, s.plant.sensors),
        'sensor_attacks.publish_truth': bool(s.sensor_attacks) or bool(s.secure_estimator.enabled),
    }
