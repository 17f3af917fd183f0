"""Scenario sections of the fault-diagnosis layer: sensor faults, the UIO, the detector.

Three top-level sections of a scenario file (:class:`~spacecraft_nodes.scenario.Scenario`)::

    faults:                       # applied by the plant to its measurement (not to the motion)
      - {type: bias, sensor: 2, start_s: 40.0, bias_deg_s: 0.3}
      - {type: bias, sensor: angle_theta, start_s: 40.0, end_s: 90.0, bias_deg: 0.5}
      - {type: drift, sensor: gyro_r, start_s: 10.0, drift_deg_s_per_s: 0.01}
      - {type: stuck, sensor: 5, start_s: 60.0}
      - {type: noise, sensor: 1, start_s: 30.0, noise_sigma_deg_s: 0.2}
      - {type: intermittent, sensor: 4, start_s: 20.0, bias_deg: 0.5, period_s: 10.0,
         duty_cycle: 0.3}

    uio:                          # the unknown-input observer node runs when enabled
      enabled: true
      inertia_uncertainty: 0.6    # |delta| the robust observer is designed for (I_true = (1+delta) I_nom)
      unmodelled_acceleration_sigma_rad_s2: 1.0e-5
      outlier_gate_sigma: 3.0     # single-sample innovation gate (innovation std)
      known_initial_state: true   # start from the scenario's plant initial state (see below)
      initial_rate_sigma_deg_s: 1.0e-6
      initial_attitude_sigma_deg: 1.0e-6

    detector:                     # the residual detector node runs when enabled
      enabled: true
      k_sigma: 4.0                # mu_i = k_sigma * sigma_i (sigma_i: the channel's sensor noise std)
      confirm_samples: 2          # consecutive samples above mu before an alarm
      clear_hold_s: 2.0           # quiet time below mu before a 'cleared' event

Faults (:mod:`spacecraft_nodes.fault_diagnosis.core.faults`): active on ``start_s <= t < end_s`` (``end_s``
omitted: to the end of the run); ``y_i(k) = C_i x(k) + n_i(k) + a_i(k)``:

============  =========================================  ==========================================
type          a(t)                                       magnitude field (exactly one; by channel)
============  =========================================  ==========================================
bias          constant                                   ``bias_deg`` / ``bias_deg_s``
drift         rate * (t - start_s)                       ``drift_deg_per_s`` / ``drift_deg_s_per_s``
stuck         the channel holds its value at onset       none
noise         extra white noise of this std              ``noise_sigma_deg`` / ``noise_sigma_deg_s``
intermittent  bias during the first duty_cycle *         ``bias_deg`` / ``bias_deg_s``, and
              period_s of every period from start_s      ``period_s``, ``duty_cycle`` in (0, 1]
============  =========================================  ==========================================

``sensor`` is one 1-based sensor number (``2`` = ``gyro_q`` of the ``six`` suite) or a channel
name.  Magnitudes are degree-based with the unit in the name: ``*_deg_s`` (and
``drift_deg_s_per_s``) for rate gyros (rad/s channels), ``*_deg`` (and ``drift_deg_per_s``) for
channels in rad (angle, summation, compact); the wrong one is rejected naming the field, as are
NaN/Inf, an unknown sensor and fields of another fault type.  Noise-increase draws come from the
random stream :data:`~spacecraft_nodes.fault_diagnosis.core.faults.FAULT_STREAM` under the scenario seed.

The UIO and the detector share one set of thresholds: the ``detector`` section's ``k_sigma``,
``confirm_samples`` and ``clear_hold_s`` go to both nodes (the UIO's internal fault hypothesis is a
:class:`~spacecraft_nodes.core.detector.Detector` with the same parameters fed the same residual,
so the two agree alarm for alarm), and both take ``sigma_i`` from the ``noise`` section
(``gyro_sigma_deg_s``, ``angle_sigma_deg``, whether or not ``noise.enabled``).

Known initial state: with ``uio.known_initial_state`` the UIO starts at the scenario's
``plant.initial_rate_deg_s`` / ``plant.initial_attitude_deg`` with the given tiny std - the
scenario knows where the craft starts.  Without it the observer fits the state to its first
measurement, and the dead-reckoned angle of an angle-sensor fault then drifts with the rate error
of that fit (:mod:`spacecraft_nodes.fault_diagnosis.core.uio`, "Limits"): the reconstruction RMSE leaves the noise
floor by up to ~40 % over 80 s.

Live injection
--------------
:class:`FaultSpec` is a fault *without* a schedule (``start_s`` optional: the tick the command is
relayed); it validates the ``spec`` of a live command of kind ``fault`` (target: plant), e.g.
``spacecraft inject fault start pitch-bias --set type=bias --set sensor=2 --set bias_deg_s=0.3``.
The suite-dependent checks (sensor number in range, unit of the channel) run in the plant
(:meth:`FaultSpec.check_against`); a failure is reported as ``failed`` with the reason.
:class:`ScheduledFault` (scenario files) requires ``start_s``.

ROS parameters
--------------
Dotted names equal to the scenario paths, SI inside.  The plant gets the fault list as typed
parameters, ``faults.count`` and ``faults.<i>.{type, sensor, start_s, end_s, magnitude, period_s,
duty_cycle}`` (:func:`fault_entries`: the sensor resolved to its 1-based number, the magnitude
converted to SI, the fields of the core ``Fault``); ``faults.publish_truth`` switches
``/plant/fault_truth`` on from the first sample (when the scenario has faults or runs the UIO or
the detector).  The UIO and the detector get their sections' SI parameters
(:func:`uio_parameters`, :func:`detector_parameters`).
"""
from __future__ import annotations

from typing import Annotated, Any, ClassVar, Literal, Sequence

from pydantic import Field, PlainValidator, ValidationError, model_validator
from pydantic_core import PydanticCustomError

from spacecraft_nodes.core.detector import CLEAR_HOLD_S, CONFIRM_SAMPLES, K_SIGMA
from spacecraft_nodes.scenario_base import DEG, Finite, NonNegative, Positive, Strict, one_line_error
from spacecraft_nodes.scenario_signals import ChannelSignalSpec, fail, known_channel_units

__all__ = ['FaultSpec', 'ScheduledFault', 'UioSpec', 'DetectorSpec', 'FAULT_TYPES',
           'MAGNITUDE_FIELDS', 'check_fault_layer', 'check_faults', 'fault_entries', 'plant_parameters', 'uio_parameters', 'detector_parameters',
           'noise_sigma_si', 'uio_initial_state']

FAULT_TYPES = ('bias', 'drift', 'stuck', 'noise', 'intermittent')
# fault type -> its magnitude fields (exactly one must be given; stuck has none)
MAGNITUDE_FIELDS = {
    'bias': ('bias_deg', 'bias_deg_s'),
    'drift': ('drift_deg_per_s', 'drift_deg_s_per_s'),
    'stuck': (),
    'noise': ('noise_sigma_deg', 'noise_sigma_deg_s'),
    'intermittent': ('bias_deg', 'bias_deg_s'),
}
# the other fields of each fault type (all required)
REQUIRED_FIELDS = {'intermittent': ('period_s', 'duty_cycle')}
# magnitude field -> SI unit of the channels it is meant for
_CHANNEL_UNIT = {'bias_deg': 'rad', 'bias_deg_s': 'rad/s', 'drift_deg_per_s': 'rad',
                 'drift_deg_s_per_s': 'rad/s', 'noise_sigma_deg': 'rad', 'noise_sigma_deg_s': 'rad/s'}


def _sensor_ref(value):
    if isinstance(value, bool) or not isinstance(value, (int, str)) or \
            (isinstance(value, int) and value < 1) or (isinstance(value, str) and not value):
        raise PydanticCustomError('sensor_ref', 'a sensor is one 1-based sensor number or a '
                                  'channel name (e.g. gyro_q)')
    if isinstance(value, str) and value not in known_channel_units():
        raise PydanticCustomError('sensor_ref', f'unknown sensor channel {value!r}; channels: '
                                  f'{", ".join(known_channel_units())}')
    return value


SensorRef = Annotated[Any, PlainValidator(_sensor_ref, json_schema_input_type=int | str)]
DutyCycle = Annotated[float, Field(gt=0.0, le=1.0, allow_inf_nan=False)]


class FaultSpec(ChannelSignalSpec):
    """One sensor fault (see the module docstring); ``start_s`` optional (live: "now")."""

    type: Literal['bias', 'drift', 'stuck', 'noise', 'intermittent']
    sensor: SensorRef
    start_s: NonNegative | None = None
    end_s: Positive | None = None
    bias_deg: Finite | None = None
    bias_deg_s: Finite | None = None
    drift_deg_per_s: Finite | None = None
    drift_deg_s_per_s: Finite | None = None
    noise_sigma_deg: NonNegative | None = None
    noise_sigma_deg_s: NonNegative | None = None
    period_s: Positive | None = None
    duty_cycle: DutyCycle | None = None

    NOUN: ClassVar[str] = 'fault'
    MAGNITUDE_FIELDS: ClassVar[dict] = MAGNITUDE_FIELDS
    REQUIRED_FIELDS: ClassVar[dict] = REQUIRED_FIELDS
    CHANNEL_UNIT: ClassVar[dict] = _CHANNEL_UNIT

    @model_validator(mode='after')
    def _fields_of_the_type(self):
        self.check_type_fields()
        field = self.magnitude_field
        if field is not None and isinstance(self.sensor, str):
            unit = known_channel_units()[self.sensor]
            if unit != _CHANNEL_UNIT[field]:
                fail((field,), self._unit_message(self.sensor, unit, field), getattr(self, field))
        return self

    # ------------------------------------------------------------------ helpers
    def _unit_message(self, channel: str, unit: str, field: str) -> str:
        other = next(f for f in MAGNITUDE_FIELDS[self.type] if f != field)
        return f'sensor {channel} measures {unit}; give {other} instead'

    def check_against(self, suite, loc: Sequence = ()) -> int:
        """Resolve ``sensor`` in ``suite`` and check the magnitude's unit; return the 0-based index.

        Raises a pydantic ``ValidationError`` located at ``loc`` + the offending field.
        """
        try:
            index = suite.index(self.sensor)
        except KeyError as exc:
            fail((*loc, 'sensor'), str(exc.args[0]), self.sensor)
        field = self.magnitude_field
        if field is not None:
            unit = suite.units[index]
            if unit != _CHANNEL_UNIT[field]:
                fail((*loc, field), self._unit_message(
                    f'{index + 1} ({suite.channel_names[index]})', unit, field), getattr(self, field))
        return index

    def to_fault(self, suite, start_s: float | None = None):
        """The core :class:`~spacecraft_nodes.fault_diagnosis.core.faults.Fault` (SI inside).

        ``start_s`` is used when the spec has none (a live fault starting now).
        """
        from spacecraft_nodes.fault_diagnosis.core.faults import Fault

        index = self.check_against(suite)
        start = self.start_s if self.start_s is not None else start_s
        if start is None:
            raise ValueError('the fault has no start_s')
        field = self.magnitude_field
        magnitude_deg = 0.0 if field is None else float(getattr(self, field))
        return Fault.from_degrees(self.type, index + 1, float(start), magnitude_deg, suite=suite,
                                  end_s=self.end_s, period_s=self.period_s,
                                  duty_cycle=self.duty_cycle)

    def label(self) -> str:
        f = self.magnitude_field
        mag = f' {f}={getattr(self, f):g}' if f else ''
        end = '' if self.end_s is None else f' to {self.end_s:g} s'
        start = 'now' if self.start_s is None else f'{self.start_s:g} s'
        return f'{self.type} fault on sensor {self.sensor}{mag} from {start}{end}'


class ScheduledFault(FaultSpec):
    """A fault of a scenario file: ``start_s`` is required."""

    start_s: NonNegative


class UioSpec(Strict):
    """The ``uio`` section (see the module docstring)."""

    enabled: bool = False
    inertia_uncertainty: Annotated[float, Field(ge=0.0, lt=1.0, allow_inf_nan=False)] = 0.6
    unmodelled_acceleration_sigma_rad_s2: NonNegative = 1e-5
    outlier_gate_sigma: Positive = 3.0
    known_initial_state: bool = True
    initial_rate_sigma_deg_s: Positive = 1e-6
    initial_attitude_sigma_deg: Positive = 1e-6


class DetectorSpec(Strict):
    """The ``detector`` section: the thresholds of the detector node *and* of the UIO's hypothesis."""

    enabled: bool = False
    k_sigma: Positive = K_SIGMA
    confirm_samples: Annotated[int, Field(ge=1, le=1000)] = CONFIRM_SAMPLES
    clear_hold_s: NonNegative = CLEAR_HOLD_S


# ---------------------------------------------------------------------- checks and parameters
def check_faults(faults: Sequence[FaultSpec], suite_name: str, loc: Sequence = ('faults',)) -> None:
    """Suite-dependent checks of every fault (sensor exists, magnitude unit matches)."""
    from spacecraft_nodes.core.sensors import sensor_suite

    suite = sensor_suite(suite_name)
    for i, spec in enumerate(faults):
        spec.check_against(suite, (*loc, i))


def check_fault_layer(s) -> None:
    """Cross-section checks (``Layer.check``): faults against the
    plant's suite; a UIO needs a positive noise model (its Kalman gains and thresholds)."""
    check_faults(s.faults, s.plant.sensors)
    if s.uio.enabled or s.detector.enabled:
        for name in ('gyro_sigma_deg_s', 'angle_sigma_deg'):
            if not getattr(s.noise, name) > 0:
                fail(('noise', name), 'must be > 0 with the uio or the detector enabled: it is '
                      'the noise model of the observer and of the thresholds mu = k_sigma sigma '
                      '(it is used even when noise.enabled is false)', getattr(s.noise, name))


def noise_sigma_si(s) -> tuple[float, float]:
    """(gyro rad/s, angle rad) noise std of the scenario's noise model."""
    return float(s.noise.gyro_sigma_deg_s * DEG), float(s.noise.angle_sigma_deg * DEG)


def uio_initial_state(s) -> tuple[list[float], list[float]]:
    """The UIO's known initial state ``x0`` and its std per state (SI), from the plant section."""
    x0 = [float(v) * DEG for v in s.plant.initial_rate_deg_s] + \
        [float(v) * DEG for v in s.plant.initial_attitude_deg]
    sigma = [float(s.uio.initial_rate_sigma_deg_s) * DEG] * 3 + \
        [float(s.uio.initial_attitude_sigma_deg) * DEG] * 3
    return x0, sigma


def fault_entries(faults: Sequence[FaultSpec], suite_name: str) -> dict:
    """The fault list as the plant's typed parameters ``faults.count``, ``faults.<i>.<field>``
    (``sensor`` 1-based, ``magnitude`` SI; the core :class:`Fault` fields)."""
    from spacecraft_nodes.core.sensors import sensor_suite

    suite = sensor_suite(suite_name)
    out = {'faults.count': len(faults)}
    for i, spec in enumerate(faults):
        f = spec.to_fault(suite)
        entry = {'type': f.kind, 'sensor': f.channel + 1, 'start_s': float(f.start_s),
                 'end_s': f.end_s, 'magnitude': float(f.magnitude), 'period_s': f.period_s,
                 'duty_cycle': f.duty_cycle}
        out.update({f'faults.{i}.{k}': v for k, v in entry.items() if v is not None})
    return out


def plant_parameters(s) -> dict:
    """The plant's fault parameters: the typed fault list and the ground-truth switch."""
    return {
        **fault_entries(s.faults, s.plant.sensors),
        'faults.publish_truth': bool(s.faults) or bool(s.uio.enabled) or bool(s.detector.enabled),
    }


def _detector_core(s) -> dict:
    d = s.detector
    return {'k_sigma': float(d.k_sigma), 'confirm_samples': int(d.confirm_samples),
            'clear_hold_s': float(d.clear_hold_s)}


def uio_parameters(s) -> dict:
    """ROS parameters (SI) of the ``uio`` role.  The model is the controller's
    (``controller.model_inertia_kg_m2``: the design knowledge, not the true plant)."""
    from spacecraft_nodes.fault_diagnosis.core.uio import effectiveness_sigma_for

    u = s.uio
    gyro, angle = noise_sigma_si(s)
    x0, x0_sigma = uio_initial_state(s)
    return {
        'sample_time_s': float(s.sample_time_s),
        'plant.sensors': s.plant.sensors,
        'controller.model_inertia_kg_m2': [float(v) for v in s.controller.model_inertia_kg_m2],
        'noise.gyro_sigma_rad_s': gyro,
        'noise.angle_sigma_rad': angle,
        'uio.effectiveness_sigma': float(effectiveness_sigma_for(u.inertia_uncertainty)),
        'uio.unmodelled_acceleration_sigma_rad_s2': float(u.unmodelled_acceleration_sigma_rad_s2),
        'uio.outlier_gate_sigma': float(u.outlier_gate_sigma),
        **{f'detector.{k}': v for k, v in _detector_core(s).items()},
        'uio.known_initial_state': bool(u.known_initial_state),
        'uio.initial_state': x0,
        'uio.initial_state_sigma': x0_sigma,
    }


def detector_parameters(s) -> dict:
    """ROS parameters (SI) of the ``detector`` role: the ``k sigma`` rule and its one source here,
    the UIO residual, with the per-channel noise std of the plant's suite."""
    from spacecraft_nodes.core.noise import channel_sigmas
    from spacecraft_nodes.core.sensors import sensor_suite

    gyro, angle = noise_sigma_si(s)
    return {
        'detector.rule': 'k_sigma',
        **{f'detector.{k}': v for k, v in _detector_core(s).items()},
        'detector.sources': ['uio'],
        'detector.uio.topic': '/uio/residual',
        'detector.uio.sigma': [float(v) for v in channel_sigmas(sensor_suite(s.plant.sensors), gyro, angle)],
        'detector.uio.floor': [0.0],
    }
