"""Scenario sections of the nonlinear-encoding layer and their node parameters.

Five sections, all off by default (a scenario without them runs exactly as before)::

    observer:           # the continuous-time loop
      enabled: true     # controller: observer x_hat' = A x_hat + B u + L (y - C x_hat), PD on x_hat;
                        # plant: RK4 of x' = A x + B u (linear model) with the same sub-steps
      poles_rad_s: [-5, -5, -5, -4, -4, -4]
      starts_at_truth: true
      substeps: 4       # RK4 steps per link period (plant and observer: the same map)
    chua:               # master circuit on the plant, slave on the controller, xi over the link
      enabled: true
      alpha: 15.6, beta: 28.0, m0: -8/7, m1: -5/7, bp: 1.0, time_scale: 50.0, lc: 8.0
      coupling: pecora_carroll
      substeps: 4       # RK4 steps per link period (master and slave: the same map)
      master_initial_state: null   # null: a point on the attractor
      slave_initial_state: [0, 0, 0]
    encoding:           # u_tx = (1 + eps xi_hat)(-K x_hat), u_rx = (u_tx + u_a)/(1 + eps xi)
      enabled: true
      eps: 0.15
      guard: 0.5        # eps |xi| <= guard, enforced by clipping xi at both ends, reported
      start_s: 2.0      # both ends switch the encoding on here (after sync acquisition)
    stealthy_attack:    # Lemma 1 in the network node
      enabled: true
      start_s: 5.0
      end_s: null       # null: never; else the attacker stops injecting here (the recovery)
      r_a_n_m: 1.0
      target_axis: pitch
    encoding_detector:  # latching alarm on the controller's residual ||y - C x_hat|| against mu
      enabled: true
      mu: null          # null: mu = max(mu_factor * floor, mu_min), floor calibrated in
      mu_factor: 1000.0 #   [calibration_start_s, + calibration_window_s) (start: encoding.start_s)
      mu_min: 1.0e-10
      calibration_start_s: null
      calibration_window_s: 0.5

The link period is the scenario's ``sample_time_s`` (0.001 s for the 1 kHz link).  With a framed
link (``link.frame_samples: F``, :mod:`spacecraft_nodes.core.link`, "Frames") every command acts
``F - 1`` periods after its sample; the observer (``observer.*``), the decoder and the attacker
account for that latency, so detection, residual jump, sync and stealth do not change
(:func:`loop_config` passes ``F`` to the reference loop).  The rules
between sections (``chua`` needs ``observer``, ``encoding`` needs ``chua``, the detector arms
before the attack, the RK4 step resolves the circuit, ...) are checked by
:func:`check_encoding_layer`, which names the offending field.

Live command kind ``stealthy_attack`` (:class:`StealthyAttackCommand`, network node)::

    spacecraft inject stealthy_attack start lemma1 --set r_a_n_m=1.0 --set target_axis=pitch
    spacecraft inject stealthy_attack change lemma1 --set r_a_n_m=2.0
    spacecraft inject stealthy_attack stop lemma1

``start`` begins the attack at the tick the command is relayed (or at its ``start_s``, not
before that tick) with the copy at ``x_a = 0``; ``change`` replaces ``r_a``, the axis or
``end_s`` and keeps the copy (still stealthy); ``stop`` ends it at the tick relayed.  One
stealthy attack runs at a time; the scenario's is called ``scenario``.

Node parameters (declared in :mod:`.layer`): :func:`plant_parameters`, :func:`network_parameters`,
:func:`controller_parameters` (added to the base roles' parameters) and
:func:`encoding_detector_parameters`, dotted names equal to the scenario paths (``encoding.eps``).  :func:`loop_config` maps a scenario to the pure-numpy
:class:`~spacecraft_nodes.encoding.core.continuous_loop.ContinuousLoopConfig` the graph must reproduce.
"""
from __future__ import annotations

from typing import Annotated, Literal, Optional

import numpy as np
from pydantic import Field, ValidationError, model_validator
from pydantic_core import InitErrorDetails, PydanticCustomError

from spacecraft_nodes.core.detector import CalibratedThreshold
from spacecraft_nodes.encoding.core.chua import DEFAULT_LC, ChuaParameters
from spacecraft_nodes.encoding.core.continuous_loop import (DEFAULT_ENCODING_START_S, DEFAULT_OBSERVER_POLES,
                                                            DEFAULT_SUBSTEPS)
from spacecraft_nodes.encoding.core.encoding import EncodingParameters
from spacecraft_nodes.encoding.core.stealthy_attack import DEFAULT_ATTACK_START_S, DEFAULT_R_A_N_M
from spacecraft_nodes.scenario_base import DEG, Finite, NonNegative, Positive, Strict, Vec3

__all__ = ['ContinuousObserverSpec', 'ChuaSpec', 'EncodingSpec', 'StealthyAttackSpec',
           'StealthyAttackCommand', 'EncodingDetectorSpec', 'NO_END_S', 'check_encoding_layer', 'plant_parameters',
           'network_parameters', 'controller_parameters', 'encoding_detector_parameters',
           'loop_config', 'chua_parameters', 'encoding_parameters']

Negative = Annotated[float, Field(lt=0.0, allow_inf_nan=False)]
NO_END_S = 0.0   # ``stealthy_attack.end_s`` node parameter of an attack that never ends (ROS has no null)
Substeps = Annotated[int, Field(ge=1, le=1000)]


class ContinuousObserverSpec(Strict):
    """The continuous-time loop: observer + PD at the controller, RK4 plant (module docstring)."""

    enabled: bool = False
    poles_rad_s: Annotated[list[Negative], Field(min_length=6, max_length=6)] = \
        list(DEFAULT_OBSERVER_POLES)
    starts_at_truth: bool = True
    substeps: Substeps = DEFAULT_SUBSTEPS


class ChuaSpec(Strict):
    """Twin Chua circuits (dimensionless parameters; ``time_scale`` in circuit units per s)."""

    enabled: bool = False
    alpha: Positive = ChuaParameters.alpha
    beta: Annotated[float, Field(gt=0.25, allow_inf_nan=False)] = ChuaParameters.beta
    m0: Finite = ChuaParameters.m0
    m1: Finite = ChuaParameters.m1
    bp: Positive = ChuaParameters.bp
    time_scale: Positive = ChuaParameters.time_scale
    lc: Finite = DEFAULT_LC
    coupling: Literal['pecora_carroll', 'x_only'] = 'pecora_carroll'
    substeps: Substeps = DEFAULT_SUBSTEPS
    master_initial_state: Optional[Vec3] = None
    slave_initial_state: Vec3 = [0.0, 0.0, 0.0]


class EncodingSpec(Strict):
    """Encoder/decoder pair; off makes both exact identities (same loop, unencoded)."""

    enabled: bool = False
    eps: NonNegative = EncodingParameters.eps
    guard: Annotated[float, Field(gt=0.0, lt=1.0)] = EncodingParameters.guard
    xi_bound: Positive = EncodingParameters.xi_bound
    allow_clipping_on_attractor: bool = EncodingParameters.allow_clipping_on_attractor
    start_s: NonNegative = DEFAULT_ENCODING_START_S


def _end_after_start(spec):
    """``end_s`` (if given) after ``start_s`` (if given): a ValidationError at ``end_s``."""
    if spec.end_s is not None and spec.start_s is not None and spec.end_s <= spec.start_s:
        _fail('end_s', f'the attack must end after it starts ({spec.start_s:g} s)', spec.end_s)
    return spec


class StealthyAttackSpec(Strict):
    """Lemma-1 attacker in the network node (``r_a`` on the target axis, N m), active on
    ``start_s <= t < end_s`` (``end_s`` None: to the end of the run)."""

    enabled: bool = False
    start_s: NonNegative = DEFAULT_ATTACK_START_S
    end_s: Optional[Positive] = None
    r_a_n_m: Finite = DEFAULT_R_A_N_M
    target_axis: Literal['roll', 'pitch', 'yaw'] = 'pitch'

    _check_window = model_validator(mode='after')(_end_after_start)


class StealthyAttackCommand(Strict):
    """Spec of the live kind ``stealthy_attack`` (module docstring): ``start_s`` None is the
    tick the command is relayed, ``end_s`` None never."""

    r_a_n_m: Finite = DEFAULT_R_A_N_M
    target_axis: Literal['roll', 'pitch', 'yaw'] = 'pitch'
    start_s: Optional[NonNegative] = None
    end_s: Optional[Positive] = None

    _check_window = model_validator(mode='after')(_end_after_start)

    def label(self) -> str:
        end = '' if self.end_s is None else f' until {self.end_s:g} s'
        return f'r_a = {self.r_a_n_m:g} N m on {self.target_axis}{end}'


class EncodingDetectorSpec(Strict):
    """Latching residual alarm: the detector with the mu rule (``core.detector.CalibratedThreshold``)."""

    enabled: bool = False
    mu: Optional[Positive] = CalibratedThreshold.mu
    mu_factor: Annotated[float, Field(ge=1.0, allow_inf_nan=False)] = CalibratedThreshold.mu_factor
    mu_min: Positive = CalibratedThreshold.mu_min
    calibration_start_s: Optional[NonNegative] = CalibratedThreshold.calibration_start_s
    calibration_window_s: Positive = CalibratedThreshold.calibration_window_s


# -- the cross-section rules --------------------------------------------------------------------
def chua_parameters(s):
    from spacecraft_nodes.encoding.core.chua import ChuaParameters

    c = s.chua
    return ChuaParameters(alpha=float(c.alpha), beta=float(c.beta), m0=float(c.m0),
                          m1=float(c.m1), bp=float(c.bp), time_scale=float(c.time_scale))


def encoding_parameters(s):
    from spacecraft_nodes.encoding.core.encoding import EncodingParameters

    e = s.encoding
    return EncodingParameters(eps=float(e.eps), guard=float(e.guard), xi_bound=float(e.xi_bound),
                              allow_clipping_on_attractor=e.allow_clipping_on_attractor)


def _calibration_start_s(s) -> float:
    d = s.encoding_detector
    return float(s.encoding.start_s if d.calibration_start_s is None else d.calibration_start_s)


def _fail(field: str, message: str, value) -> None:
    """Raise a one-error ValidationError located at the dotted ``field``."""
    raise ValidationError.from_exception_data('encoding layer', [InitErrorDetails(
        type=PydanticCustomError('encoding_layer', message), loc=tuple(field.split('.')),
        input=value)])


def check_encoding_layer(s) -> None:
    """Cross-section rules of the layer (``Layer.check``); a broken
    rule raises a ValidationError located at the offending field."""
    from spacecraft_nodes.encoding.core.chua import ChuaError, check_step_resolution
    from spacecraft_nodes.encoding.core.encoding import EncodingError
    from spacecraft_nodes.core.sensors import sensor_suite

    if s.chua.enabled and not s.observer.enabled:
        _fail('chua.enabled', 'the slave circuit runs in the continuous-time controller: set '
              'observer.enabled: true', True)
    if s.encoding.enabled and not s.chua.enabled:
        _fail('encoding.enabled', 'the encoding needs the twin circuits: set chua.enabled: true',
              True)
    if s.encoding_detector.enabled and not s.observer.enabled:
        _fail('encoding_detector.enabled', "the detector watches the observer's residual: set "
              'observer.enabled: true', True)
    if s.observer.enabled:
        C = np.asarray(sensor_suite(s.plant.sensors).C)
        rank = int(np.linalg.matrix_rank(C))
        if rank < C.shape[1]:
            _fail('plant.sensors', f'the observer needs C with full column rank; this suite has '
                  f'rank {rank}', s.plant.sensors)
        if any(ev.type == 'reference' for ev in s.events):
            _fail('events', 'the continuous-time observer loop regulates to the origin; '
                  'reference events are not supported with observer.enabled', 'reference')
    if s.chua.enabled:
        try:
            check_step_resolution(chua_parameters(s), s.sample_time_s / s.chua.substeps,
                                  s.sample_time_s, float(s.chua.lc))
        except ChuaError as exc:
            _fail('sample_time_s', str(exc), s.sample_time_s)
    if s.encoding.enabled:
        try:
            encoding_parameters(s)
        except EncodingError as exc:
            _fail('encoding.eps', str(exc), s.encoding.eps)
    d = s.encoding_detector
    if d.enabled and s.stealthy_attack.enabled and d.mu is None:
        armed = _calibration_start_s(s) + d.calibration_window_s
        if s.stealthy_attack.start_s < armed - 1e-9:
            _fail('stealthy_attack.start_s',
                  f'the attack starts before the detector has calibrated mu and armed '
                  f'({armed:g} s); start it later or set encoding_detector.mu',
                  s.stealthy_attack.start_s)


# -- node parameters (dotted scenario paths, SI; added to the base roles' parameters) ------------
def _master_state0(s) -> list[float]:
    from spacecraft_nodes.encoding.core.chua import attractor_state

    if s.chua.master_initial_state is not None:
        return [float(v) for v in s.chua.master_initial_state]
    return [float(v) for v in attractor_state(chua_parameters(s))]


def _chua_common(s) -> dict:
    c = s.chua
    return {
        'chua.enabled': bool(c.enabled),
        'chua.alpha': float(c.alpha), 'chua.beta': float(c.beta), 'chua.m0': float(c.m0),
        'chua.m1': float(c.m1), 'chua.bp': float(c.bp), 'chua.time_scale': float(c.time_scale),
        'chua.substeps': int(c.substeps),
    }


def _encoding_common(s) -> dict:
    e = s.encoding
    return {
        'encoding.enabled': bool(e.enabled), 'encoding.eps': float(e.eps),
        'encoding.guard': float(e.guard), 'encoding.xi_bound': float(e.xi_bound),
        'encoding.allow_clipping_on_attractor': bool(e.allow_clipping_on_attractor),
        'encoding.start_s': float(e.start_s),
    }


def plant_parameters(s) -> dict:
    """Plant: continuous-time RK4 plant (``observer.enabled``), master circuit, decoder."""
    return {
        'observer.enabled': bool(s.observer.enabled),
        'observer.substeps': int(s.observer.substeps),
        **_chua_common(s),
        'chua.master_initial_state': _master_state0(s) if s.chua.enabled else [0.0, 0.0, 0.0],
        **_encoding_common(s),
    }


def network_parameters(s) -> dict:
    """Network: the Lemma-1 attacker (knows the controller's model and gains, and the sensors)."""
    a = s.stealthy_attack
    return {
        'stealthy_attack.enabled': bool(a.enabled),
        'stealthy_attack.start_s': float(a.start_s),
        'stealthy_attack.end_s': NO_END_S if a.end_s is None else float(a.end_s),
        'stealthy_attack.r_a_n_m': float(a.r_a_n_m),
        'stealthy_attack.target_axis': a.target_axis,
        'controller.model_inertia_kg_m2': [float(v) for v in s.controller.model_inertia_kg_m2],
        'controller.natural_frequency_rad_s': float(s.controller.natural_frequency_rad_s),
        'controller.damping_ratio': float(s.controller.damping_ratio),
        'plant.sensors': s.plant.sensors,
    }


def controller_parameters(s) -> dict:
    """Controller: observer + PD on x_hat, slave circuit, encoder."""
    o = s.observer
    x0 = [float(v) * DEG for v in s.plant.initial_rate_deg_s] + \
         [float(v) * DEG for v in s.plant.initial_attitude_deg]
    return {
        'sample_time_s': float(s.sample_time_s),
        'observer.enabled': bool(o.enabled),
        'observer.poles_rad_s': [float(v) for v in o.poles_rad_s],
        'observer.initial_state': x0 if o.starts_at_truth else [0.0] * 6,
        'observer.substeps': int(o.substeps),
        **_chua_common(s),
        'chua.lc': float(s.chua.lc),
        'chua.coupling': s.chua.coupling,
        'chua.slave_initial_state': [float(v) for v in s.chua.slave_initial_state],
        **_encoding_common(s),
    }


def encoding_detector_parameters(s) -> dict:
    """The detector of the observer residual: the mu rule (``mu`` 0: calibrate)."""
    d = s.encoding_detector
    return {
        'encoding_detector.rule': 'mu',
        'encoding_detector.mu': 0.0 if d.mu is None else float(d.mu),
        'encoding_detector.mu_factor': float(d.mu_factor),
        'encoding_detector.mu_min': float(d.mu_min),
        'encoding_detector.calibration_start_s': _calibration_start_s(s),
        'encoding_detector.calibration_window_s': float(d.calibration_window_s),
    }


def loop_config(s):
    """The pure-numpy configuration equivalent to scenario ``s`` (the graph's reference).

    Needs one RK4 sub-step count for the whole loop (``observer.substeps == chua.substeps``) and
    plant and controller sharing the inertia, as :func:`simulate_continuous_loop` assumes.
    """
    from spacecraft_nodes.core.detector import CalibratedThreshold
    from spacecraft_nodes.encoding.core.continuous_loop import ContinuousLoopConfig
    from spacecraft_nodes.encoding.core.stealthy_attack import StealthyAttackParameters

    if s.observer.substeps != s.chua.substeps:
        raise ValueError('loop_config needs observer.substeps == chua.substeps')
    if list(s.plant.inertia_kg_m2) != list(s.controller.model_inertia_kg_m2):
        raise ValueError('loop_config needs the controller model inertia equal to the plant one')
    a, d = s.stealthy_attack, s.encoding_detector
    attack = StealthyAttackParameters(r_a_n_m=float(a.r_a_n_m), target_axis=a.target_axis,
                                      start_time_s=float(a.start_s),
                                      end_time_s=None if a.end_s is None else float(a.end_s)) \
        if a.enabled else None
    return ContinuousLoopConfig(
        duration_s=float(s.duration_s), link_rate_hz=1.0 / float(s.sample_time_s),
        n_substeps=int(s.observer.substeps),
        inertia_kg_m2=tuple(float(v) for v in s.plant.inertia_kg_m2),
        natural_frequency_rad_s=float(s.controller.natural_frequency_rad_s),
        damping_ratio=float(s.controller.damping_ratio), sensor_suite=s.plant.sensors,
        initial_attitude_deg=tuple(float(v) for v in s.plant.initial_attitude_deg),
        initial_rates_rad_s=tuple(float(v) * DEG for v in s.plant.initial_rate_deg_s),
        observer_starts_at_truth=s.observer.starts_at_truth,
        observer_poles=tuple(float(v) for v in s.observer.poles_rad_s),
        frame_samples=int(s.link.frame_samples),
        chua=chua_parameters(s), lc=float(s.chua.lc), coupling=s.chua.coupling,
        slave_state0=tuple(float(v) for v in s.chua.slave_initial_state),
        master_state0=None if s.chua.master_initial_state is None
        else tuple(float(v) for v in s.chua.master_initial_state),
        encoding_enabled=bool(s.encoding.enabled), encoding=encoding_parameters(s),
        encoding_start_s=float(s.encoding.start_s), attack=attack,
        detector=CalibratedThreshold(mu=d.mu, mu_factor=float(d.mu_factor),
                                    mu_min=float(d.mu_min),
                                    calibration_start_s=d.calibration_start_s,
                                    calibration_window_s=float(d.calibration_window_s)))
