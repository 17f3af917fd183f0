"""Scenario files: what a run simulates, validated strictly, and its mapping to node parameters.

A scenario is a YAML file (shipped ones live in ``spacecraft_nodes/scenarios/``) naming the plant,
the sensor noise, the link, the duration, the seed and the events of the run.  Users speak in
degrees here; :func:`node_parameters` converts to the SI ROS parameters the nodes declare.

Validation is strict: an unknown key, a wrong type or a missing file raises
:class:`ScenarioError` with one line naming the field, e.g.::

    scenario error: my.yaml: link.uplink.delay_ticks: Input should be a valid integer (got 'two')

``--set key=value`` overrides (:func:`apply_overrides`) use dotted paths (``link.uplink.delay_ticks=2``,
``events.0.t_s=5``); the value is parsed as a YAML scalar.
"""
from __future__ import annotations

import copy
import importlib
import json
import math
from importlib import resources
from pathlib import Path
from typing import Annotated, Literal, Union

import yaml
from pydantic import Field, ValidationError, model_validator

from spacecraft_nodes.scenario_base import (DEG, Finite, NonNegative, Positive, PositiveVec3, Probability,  # noqa: F401
                            ScenarioError, Strict, Vec3, one_line_error)
from spacecraft_nodes.secure_estimation.scenario import (ScheduledSensorAttack, SecureEstimatorSpec, network_attack_parameters,
                           secure_estimator_parameters)
from spacecraft_nodes.encoding import scenario as _enc  # issue 5: nonlinear-encoding layer sections
from spacecraft_nodes.fault_diagnosis import scenario as _flt  # issue 3: sensor faults, UIO, detector sections

__all__ = ['ScenarioError', 'Scenario', 'load_scenario', 'apply_overrides', 'node_parameters',
           'shipped_scenarios', 'resolve_scenario_path', 'ROLE_PARAMETERS']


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
    replay_window: Annotated[int, Field(ge=1, le=2**32)] = 65536


class LinkSpec(Strict):
    uplink: LinkDirectionSpec = LinkDirectionSpec()
    downlink: LinkDirectionSpec = LinkDirectionSpec()
    security: LinkSecuritySpec = LinkSecuritySpec()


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

# "module:function" checks run on every validated Scenario, each raising a pydantic
# ValidationError located at the offending field.  A layer with cross-section rules adds its own.
SCENARIO_CHECKS: list[str] = [
    'spacecraft_nodes.secure_estimation.scenario:check_scenario',
    'spacecraft_nodes.encoding.scenario:check_encoding_layer',
    'spacecraft_nodes.fault_diagnosis.scenario:check_fault_layer',
]


class Scenario(Strict):
    name: str
    description: str = ''
    duration_s: Positive
    sample_time_s: Positive = 0.1
    seed: Annotated[int, Field(ge=0, le=2**63 - 1)] = 0
    plant: PlantSpec = PlantSpec()
    controller: ControllerSpec = ControllerSpec()
    noise: NoiseSpec = NoiseSpec()
    link: LinkSpec = LinkSpec()
    events: list[Event] = []
    secure_estimator: SecureEstimatorSpec = SecureEstimatorSpec()
    sensor_attacks: list[ScheduledSensorAttack] = []
    # issue 5, nonlinear encoding (scenario_encoding.py): all off by default
    observer: _enc.ObserverSpec = _enc.ObserverSpec()
    chua: _enc.ChuaSpec = _enc.ChuaSpec()
    encoding: _enc.EncodingSpec = _enc.EncodingSpec()
    stealthy_attack: _enc.StealthyAttackSpec = _enc.StealthyAttackSpec()
    encoding_detector: _enc.EncodingDetectorSpec = _enc.EncodingDetectorSpec()
    # issue 3, fault diagnosis (scenario_faults.py): no faults, UIO and detector off by default
    faults: list[_flt.ScheduledFault] = []
    uio: _flt.UioSpec = _flt.UioSpec()
    detector: _flt.DetectorSpec = _flt.DetectorSpec()

    @model_validator(mode='after')
    def _cross_field_checks(self):
        # each layer's checks that need several sections (e.g. attacks against the sensor suite)
        for ref in SCENARIO_CHECKS:
            module, func = ref.split(':')
            getattr(importlib.import_module(module), func)(self)
        return self

    @property
    def n_ticks(self) -> int:
        """Number of clock ticks: samples at t = 0, Ts, ..., duration_s."""
        return int(round(self.duration_s / self.sample_time_s)) + 1

    def to_yaml(self) -> str:
        return yaml.safe_dump(self.model_dump(mode='json'), sort_keys=False)


def shipped_scenarios() -> list[str]:
    folder = resources.files('spacecraft_nodes') / 'scenarios'
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith('.yaml'))


def resolve_scenario_path(name_or_path: str) -> Path:
    """A path to an existing file, or the name of a shipped scenario (``step_response``)."""
    path = Path(name_or_path)
    if path.is_file():
        return path
    shipped = resources.files('spacecraft_nodes') / 'scenarios' / f'{name_or_path}.yaml'
    if shipped.is_file():
        return Path(str(shipped))
    raise ScenarioError(f'scenario error: {name_or_path}: no such file, and no shipped scenario of '
                        f'that name (shipped: {", ".join(shipped_scenarios())})')


_EVENT_TAGS = ('reference', 'command')


def _set_path(data: dict, dotted: str, value, source: str) -> None:
    parts = dotted.split('.')
    node = data
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        if isinstance(node, list):
            try:
                idx = int(part)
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
        where = f' line {mark.line + 1}' if mark else ''
        raise ScenarioError(f'scenario error: {source}:{where}: not valid YAML '
                            f'({getattr(exc, "problem", exc)})') from None
    if not isinstance(raw, dict):
        raise ScenarioError(f'scenario error: {source}: expected a mapping of fields at the top level')
    raw = apply_overrides(raw, overrides or [], source)
    if seed is not None:
        raw['seed'] = seed
    try:
        return Scenario.model_validate(raw)
    except ValidationError as exc:
        raise ScenarioError(one_line_error(exc, f'scenario error: {source}: ', _EVENT_TAGS, more=True)) from None


def _link_security_parameters(s: Scenario) -> dict:
    """The ``link.security.*`` parameters of the link's two ends and the network (the key file
    and the run nonce are added per run by the orchestrator)."""
    return {'link.security.enabled': s.link.security.enabled,
            'link.security.replay_window': s.link.security.replay_window}


def _plant_parameters(s: Scenario) -> dict:
    x0 = [float(v) * DEG for v in s.plant.initial_rate_deg_s] + [float(v) * DEG for v in s.plant.initial_attitude_deg]
    return {
        'sample_time_s': float(s.sample_time_s),
        'model': s.plant.model,
        'inertia_kg_m2': [float(v) for v in s.plant.inertia_kg_m2],
        'sensors': s.plant.sensors,
        'initial_state': x0,
        'integration_substeps': s.plant.integration_substeps,
        'noise_enabled': s.noise.enabled,
        'gyro_noise_sigma_rad_s': s.noise.gyro_sigma_deg_s * DEG,
        'angle_noise_sigma_rad': s.noise.angle_sigma_deg * DEG,
        'seed': s.seed,
        **_enc.plant_parameters(s),  # continuous-time plant, master circuit, decoder (issue 5)
        **_flt.plant_parameters(s),  # sensor faults and their ground truth (issue 3)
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
            out[f'{name}_{k}'] = v
    out.update(network_attack_parameters(s))  # sensor attacks (scenario_sse)
    out.update(_enc.network_parameters(s))  # Lemma-1 stealthy attacker (scenario_encoding)
    out['link.security.enabled'] = s.link.security.enabled
    return out


def _controller_parameters(s: Scenario) -> dict:
    return {
        'model_inertia_kg_m2': [float(v) for v in s.controller.model_inertia_kg_m2],
        'natural_frequency_rad_s': float(s.controller.natural_frequency_rad_s),
        'damping_ratio': float(s.controller.damping_ratio),
        'sensors': s.plant.sensors,
        'state_source': s.controller.state_source,
        **_enc.controller_parameters(s),  # observer, slave circuit, encoder (issue 5)
        **_link_security_parameters(s),
    }


# role -> function(scenario) -> that node's ROS parameters (SI units).  A layer that adds a role
# adds its builder here.
ROLE_PARAMETERS = {
    'plant': _plant_parameters,
    'network': _network_parameters,
    'controller': _controller_parameters,
    'secure_estimator': secure_estimator_parameters,
    'encoding_detector': _enc.encoding_detector_parameters,
    'uio': _flt.uio_parameters,            # issue 3 (scenario_faults.py)
    'detector': _flt.detector_parameters,
}


def node_parameters(s: Scenario) -> dict[str, dict]:
    """ROS parameters (SI units) of every node role for scenario ``s``."""
    return {role: build(s) for role, build in ROLE_PARAMETERS.items()}
