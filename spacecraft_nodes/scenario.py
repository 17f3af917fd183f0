"""Scenario files: what a run simulates, validated strictly, and its mapping to node parameters.

A scenario is a YAML file (shipped ones live in ``spacecraft_nodes/scenarios/``) naming the plant,
the sensor noise, the link, the duration, the seed and the events of the run, plus the sections
of every layer (``Layer.sections``, off by default).  Users speak in degrees here;
:func:`node_parameters` converts to the ROS parameters the nodes declare: dotted names equal to
the scenario paths, SI units (the unit in the name where the scenario speaks degrees).

Validation is strict: an unknown key, a wrong type or a missing file raises
:class:`ScenarioError` with one line naming the field, e.g.::

    scenario error: my.yaml: link.uplink.delay_ticks: Input should be a valid integer (got 'two')

``--set key=value`` overrides (:func:`apply_overrides`) use dotted paths (``link.uplink.delay_ticks=2``,
``events.0.t_s=5``); the value is parsed as a YAML scalar.
"""
from __future__ import annotations

import copy
import functools
import json
import math
from pathlib import Path
from typing import Annotated, Literal, Union

import yaml
from pydantic import Field, ValidationError, create_model, model_validator

from spacecraft_nodes.scenario_base import shipped_file, shipped_names
from spacecraft_nodes.scenario_base import (DEG, Finite, NonNegative, Positive, PositiveVec3, Probability,  # noqa: F401
                            ScenarioError, Strict, Vec3, one_line_error)
from spacecraft_nodes.core.link import DEFAULT_FRAME_SAMPLES
from spacecraft_nodes.core.sdls import DEFAULT_REPLAY_WINDOW
from spacecraft_nodes.layers import layers

__all__ = ['ScenarioError', 'Scenario', 'load_scenario', 'MAX_TICKS', 'MAX_DURATION_S',
           'MIN_SAMPLE_TIME_S', 'MAX_SAMPLE_TIME_S', 'apply_overrides', 'node_parameters',
           'shipped_scenarios', 'resolve_scenario_path', 'default_node_parameters']


class PlantSpec(Strict):
    model: Literal['linear', 'nonlinear'] = 'linear'
    inertia_kg_m2: PositiveVec3 = [10.0, 12.0, 2.0]
    sensors: Literal['six', 'nine', 'compact'] = 'six'
    initial_rate_deg_s: Vec3 = [0.0, 0.0, 0.0]
    initial_attitude_deg: Vec3 = [0.0, 0.0, 0.0]
    integration_substeps: Annotated[int, Field(ge=1, le=10000)] = 10


class ControllerSpec(Strict):
    """The PD law.  ``state_source``: what it feeds back — the least-squares state of the received
    measurement (``measurement``) or the secure estimate x_hat (``secure_estimate``, needs
    ``secure_estimator.enabled``): the loop is then defended, not only monitored."""

    natural_frequency_rad_s: Positive = 0.1
    damping_ratio: Positive = 0.8
    model_inertia_kg_m2: PositiveVec3 = [10.0, 12.0, 2.0]
    state_source: Literal['measurement', 'secure_estimate'] = 'measurement'


class NoiseSpec(Strict):
    enabled: bool = True
    gyro_sigma_deg_s: NonNegative = 0.05
    angle_sigma_deg: NonNegative = 0.01


class LinkDirectionSpec(Strict):
    """One direction of the link (core/link.py): latency, jitter, Gilbert-Elliott loss, duplicates.

    ``latency_s`` adds to ``delay_ticks`` (rounded up to whole ticks: the link is slotted); with
    ``--realtime 1.0`` it is wall time.  ``drop_probability`` is the loss in the Good state (the
    only state unless ``p_good_to_bad > 0``).
    """

    delay_ticks: Annotated[int, Field(ge=0, le=100000)] = 0
    latency_s: NonNegative = 0.0
    jitter_ticks: Annotated[int, Field(ge=0, le=100000)] = 0
    drop_probability: Probability = 0.0
    p_good_to_bad: Probability = 0.0
    p_bad_to_good: Probability = 1.0
    loss_bad: Probability = 1.0
    duplicate_probability: Probability = 0.0

    @model_validator(mode='after')
    def _consistent(self):
        if self.p_good_to_bad > 0 and self.p_bad_to_good == 0:
            raise ValueError('p_bad_to_good must be > 0 when p_good_to_bad > 0 (the Bad state would never end)')
        return self


class LinkSecuritySpec(Strict):
    """SDLS-style authentication of what crosses the link (core/sdls.py, graph/secure_link.py).

    When ``enabled``, sensor samples (uplink) and torque commands (downlink) travel as frames sealed
    with AES-256-GCM, one key and SPI per direction from ``key_file`` (a JSON key file of mode 0600;
    empty: the run creates a fresh one), and a receiver accepts a frame only if its MAC verifies and
    its sequence number lies in (last accepted, last accepted + ``replay_window``].
    """

    enabled: bool = False
    key_file: str = ''
    replay_window: Annotated[int, Field(ge=1, le=2**32)] = DEFAULT_REPLAY_WINDOW


class LinkSpec(Strict):
    """Both directions, their authentication, and the frame length.

    ``frame_samples`` ``F``: link samples per radio frame (core/link.py, "Frames"; default 1, the
    unframed link).  One lockstep tick carries one frame: the plant takes the frame's ``F``
    samples (each stamped with its own sample time) and holds each command ``F - 1`` link periods
    after its sample, the controller answers every sample of the frame in the same tick.
    ``F > 1`` needs ``duration_s`` to be a whole number of frames and no ``security``; scheduled
    events and live commands act from the first sample of the first frame that begins at or after
    their time (run/sim_driver.py).  The shipped 1 kHz encoding scenarios use ``F = 10``.
    """

    uplink: LinkDirectionSpec = LinkDirectionSpec()
    downlink: LinkDirectionSpec = LinkDirectionSpec()
    security: LinkSecuritySpec = LinkSecuritySpec()
    frame_samples: Annotated[int, Field(ge=1, le=1000)] = DEFAULT_FRAME_SAMPLES

    @property
    def framed(self) -> bool:
        """Several samples per frame: the graph then packs each callback's messages of a topic
        into one (the contract flag ``link.framed``, graph/frame_packing.py)."""
        return self.frame_samples > 1


class ReferenceEvent(Strict):
    """From ``t_s`` on, the controller tracks ``attitude_deg`` (roll, pitch, yaw)."""

    type: Literal['reference']
    t_s: NonNegative
    attitude_deg: Vec3


class CommandEvent(Strict):
    """At ``t_s`` the driver relays ``command`` (a live-injection command, see commands.py)."""

    type: Literal['command']
    t_s: NonNegative
    command: dict

    @model_validator(mode='after')
    def _valid_command(self):
        from spacecraft_nodes.graph.commands import CommandError, parse_command

        try:
            parse_command(json.dumps(self.command))
        except CommandError as exc:
            raise ValueError(f'command: {exc}') from None
        return self


Event = Annotated[Union[ReferenceEvent, CommandEvent], Field(discriminator='type')]

# bounds of a run: stamps are integer nanoseconds (k * round(Ts * 1e9)), and a run is at most
# MAX_TICKS ticks (about three hours at full speed)
MAX_DURATION_S = 1e7
MIN_SAMPLE_TIME_S = 1e-6
MAX_SAMPLE_TIME_S = 3600.0
MAX_TICKS = 10_000_000


class _BaseScenario(Strict):
    """The base loop's fields; :class:`Scenario` adds every layer's sections."""

    name: Annotated[str, Field(min_length=1, max_length=200)]
    description: str = ''
    duration_s: Annotated[float, Field(gt=0.0, le=MAX_DURATION_S, allow_inf_nan=False)]
    sample_time_s: Annotated[float, Field(ge=MIN_SAMPLE_TIME_S, le=MAX_SAMPLE_TIME_S, allow_inf_nan=False)] = 0.1
    seed: Annotated[int, Field(ge=0, le=2**63 - 1)] = 0
    plant: PlantSpec = PlantSpec()
    controller: ControllerSpec = ControllerSpec()
    noise: NoiseSpec = NoiseSpec()
    link: LinkSpec = LinkSpec()
    events: list[Event] = []

    @model_validator(mode='after')
    def _tick_count(self):
        if self.n_ticks > MAX_TICKS:
            raise ValueError(f'duration_s / sample_time_s gives {self.n_ticks} ticks, more than the '
                             f'{MAX_TICKS} a run may have (shorten duration_s or lengthen sample_time_s)')
        return self

    @model_validator(mode='after')
    def _whole_frames(self):
        from pydantic_core import InitErrorDetails, PydanticCustomError

        f = self.link.frame_samples
        problem = None
        if f > 1 and (self.n_ticks - 1) % f:
            problem = (f'duration_s / sample_time_s = {self.n_ticks - 1} samples is not a whole '
                       f'number of {f}-sample frames')
        elif f > 1 and self.link.security.enabled:
            problem = ('frames of several samples are not supported with link.security.enabled '
                       '(set link.frame_samples=1 for the unframed link)')
        if problem:
            raise ValidationError.from_exception_data('scenario', [InitErrorDetails(
                type=PydanticCustomError('frames', problem), loc=('link', 'frame_samples'), input=f)])
        return self

    @model_validator(mode='after')
    def _cross_field_checks(self):
        # each layer's checks that need several sections (e.g. attacks against the sensor suite)
        for layer in layers():
            if layer.check is not None:
                layer.check(self)
        return self

    @property
    def n_ticks(self) -> int:
        """Number of link samples: t = 0, Ts, ..., duration_s (one clock tick each when unframed)."""
        return int(round(self.duration_s / self.sample_time_s)) + 1

    @property
    def n_frames(self) -> int:
        """Number of lockstep ticks: the sample at t = 0, then one per frame of ``F`` samples."""
        return (self.n_ticks - 1) // self.link.frame_samples + 1

    def to_yaml(self) -> str:
        return yaml.safe_dump(self.model_dump(mode='json'), sort_keys=False)


# the scenario file: the base fields, then each layer's sections (``Layer.sections``), all off
# by default
Scenario = create_model(
    'Scenario', __base__=_BaseScenario, __module__=__name__,
    **{name: section for layer in layers() for name, section in layer.sections.items()})


def shipped_scenarios() -> list[str]:
    return shipped_names('scenarios')


def resolve_scenario_path(name_or_path: str) -> Path:
    """A path to an existing file, or the name of a shipped scenario (``step_response``)."""
    path = shipped_file('scenarios', name_or_path)
    if path is None:
        raise ScenarioError(f'scenario error: {name_or_path}: no such file, and no shipped scenario of '
                            f'that name (shipped: {", ".join(shipped_scenarios())})')
    return path


_EVENT_TAGS = ('reference', 'command')


def _set_path(data: dict, dotted: str, value, source: str) -> None:
    parts = dotted.split('.')
    node = data
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        if isinstance(node, list):
            try:
                idx = int(part)
                if idx < 0:
                    raise IndexError(idx)
                node[idx]
            except (ValueError, IndexError):
                raise ScenarioError(f'scenario error: {source}: --set {dotted}: '
                                    f'{".".join(parts[:i]) or "list"} has no element {part!r}') from None
            if last:
                node[idx] = value
            else:
                node = node[idx]
        elif isinstance(node, dict):
            if last:
                node[part] = value
            else:
                node = node.setdefault(part, {})
        else:
            raise ScenarioError(f'scenario error: {source}: --set {dotted}: '
                                f'{".".join(parts[:i])} is not a mapping')


def parse_value(raw: str):
    """A ``--set`` value: YAML scalar/flow syntax, plus numbers YAML 1.1 reads as text (``1e-3``)."""
    try:
        value = yaml.safe_load(raw) if raw.strip() else ''
    except yaml.YAMLError:
        return raw
    except RecursionError:
        raise ScenarioError(f'scenario error: --set value {raw[:40]!r}...: nested too deeply') from None
    if isinstance(value, str):
        try:
            return float(value) if value.strip().lower() not in ('nan', 'inf', '-inf', 'infinity') else value
        except ValueError:
            return value
    return value


def apply_overrides(data: dict, overrides: list[str], source: str = '<scenario>') -> dict:
    """Return a copy of the raw scenario mapping with ``key=value`` overrides applied."""
    data = copy.deepcopy(data)
    for item in overrides or ():
        if '=' not in item:
            raise ScenarioError(f'scenario error: --set {item!r}: expected key=value')
        key, raw = item.split('=', 1)
        _set_path(data, key.strip(), parse_value(raw), source)
    return data


def load_scenario(name_or_path: str, overrides: list[str] | None = None,
                  seed: int | None = None) -> Scenario:
    """Read, override and validate a scenario; raise :class:`ScenarioError` with one line."""
    path = resolve_scenario_path(name_or_path)
    source = path.name
    try:
        with open(path, encoding='utf-8') as fh:
            raw = yaml.safe_load(fh)
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f': line {mark.line + 1}' if mark else ''
        problem = ' '.join(str(getattr(exc, 'problem', None) or exc).split())  # one line
        raise ScenarioError(f'scenario error: {source}{where}: not valid YAML ({problem})') from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(f'scenario error: {source}: not UTF-8 text (byte {exc.start})') from None
    except RecursionError:
        raise ScenarioError(f'scenario error: {source}: nested too deeply') from None
    except OSError as exc:
        raise ScenarioError(f'scenario error: {source}: cannot read it ({exc.strerror or exc})') from None
    if not isinstance(raw, dict):
        raise ScenarioError(f'scenario error: {source}: expected a mapping of fields at the top level')
    try:
        raw = apply_overrides(raw, overrides or [], source)
        if seed is not None:
            raw['seed'] = seed
        return Scenario.model_validate(raw)
    except ValidationError as exc:
        raise ScenarioError(one_line_error(exc, f'scenario error: {source}: ', _EVENT_TAGS, more=True)) from None
    except RecursionError:
        raise ScenarioError(f'scenario error: {source}: nested too deeply') from None


def _link_security_parameters(s: Scenario) -> dict:
    """The ``link.security.*`` parameters of the link's two ends (the orchestrator sets the run's
    key file, if it creates one, and the run nonce)."""
    return {'link.security.enabled': s.link.security.enabled,
            'link.security.key_file': s.link.security.key_file,
            'link.security.replay_window': s.link.security.replay_window,
            'link.security.run_nonce': ''}


def _plant_parameters(s: Scenario) -> dict:
    return {
        'sample_time_s': float(s.sample_time_s),
        'seed': s.seed,
        'plant.model': s.plant.model,
        'plant.inertia_kg_m2': [float(v) for v in s.plant.inertia_kg_m2],
        'plant.sensors': s.plant.sensors,
        'plant.initial_rate_rad_s': [float(v) * DEG for v in s.plant.initial_rate_deg_s],
        'plant.initial_attitude_rad': [float(v) * DEG for v in s.plant.initial_attitude_deg],
        'plant.integration_substeps': s.plant.integration_substeps,
        'noise.enabled': s.noise.enabled,
        'noise.gyro_sigma_rad_s': s.noise.gyro_sigma_deg_s * DEG,
        'noise.angle_sigma_rad': s.noise.angle_sigma_deg * DEG,
        'link.frame_samples': s.link.frame_samples,
        **_link_security_parameters(s),
    }


def _link_parameters(d: LinkDirectionSpec, sample_time_s: float) -> dict:
    return {
        'delay_ticks': d.delay_ticks + int(math.ceil(d.latency_s / sample_time_s - 1e-9)),
        'jitter_ticks': d.jitter_ticks,
        'drop_probability': float(d.drop_probability),
        'p_good_to_bad': float(d.p_good_to_bad),
        'p_bad_to_good': float(d.p_bad_to_good),
        'loss_bad': float(d.loss_bad),
        'duplicate_probability': float(d.duplicate_probability),
    }


def _network_parameters(s: Scenario) -> dict:
    out = {'sample_time_s': float(s.sample_time_s), 'seed': s.seed}
    for name in ('uplink', 'downlink'):
        for k, v in _link_parameters(getattr(s.link, name), s.sample_time_s).items():
            out[f'link.{name}.{k}'] = v
    out['link.frame_samples'] = s.link.frame_samples
    out['link.security.enabled'] = s.link.security.enabled   # frames instead of samples
    out['plant.sensors'] = s.plant.sensors                    # the channels of a sensor frame
    return out


def _controller_parameters(s: Scenario) -> dict:
    return {
        'controller.model_inertia_kg_m2': [float(v) for v in s.controller.model_inertia_kg_m2],
        'controller.natural_frequency_rad_s': float(s.controller.natural_frequency_rad_s),
        'controller.damping_ratio': float(s.controller.damping_ratio),
        'controller.state_source': s.controller.state_source,
        'plant.sensors': s.plant.sensors,
        'link.frame_samples': s.link.frame_samples,
        **_link_security_parameters(s),
    }


# the base roles' own parameters; every layer adds its own (``Layer.role_parameters``)
_BASE_PARAMETERS = {'plant': _plant_parameters, 'network': _network_parameters,
                    'controller': _controller_parameters}


def node_parameters(s: Scenario) -> dict[str, dict]:
    """ROS parameters of every node role for scenario ``s``: dotted names equal to the scenario
    paths (``encoding.eps``, ``link.uplink.delay_ticks``), SI units (``plant.initial_attitude_rad``
    where the scenario speaks degrees)."""
    out = {role: build(s) for role, build in _BASE_PARAMETERS.items()}
    for layer in layers():
        for role, build in layer.role_parameters.items():
            out.setdefault(role, {}).update(build(s))
    return out


@functools.cache
def default_node_parameters() -> dict[str, dict]:
    """The parameters a node declares by default: those of the scenario of all defaults (every
    default lives in the scenario schema, which takes it from the core's dataclass)."""
    return node_parameters(Scenario(name='defaults', duration_s=1.0))
