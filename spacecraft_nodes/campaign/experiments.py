"""The ``runner: core`` experiments: one point of a layer's plain numpy loop, as a document.

A core campaign names an experiment as its ``base`` (``encoding.epsilon``); its ``vary`` keys are
the experiment's parameters (``eps``), validated by the experiment's strict model, and each run
returns a JSON-ready document whose dotted paths are the campaign's ``metrics`` -- the same role
``spacecraft analyze --json`` plays for a graph run.  The points are the members the layers'
sweeps used to batch; one point per run lets the campaign spread them over workers.

* ``encoding.epsilon`` -- the Lemma-1 attack against the encoded loop for one encoding depth
  ``eps`` (:func:`~spacecraft_nodes.encoding.core.sweep.sweep_epsilon`).
* ``encoding.attack_magnitude`` -- peak deviation of the target angle from the un-attacked loop
  for one attack magnitude ``r_a_n_m`` (the member of
  :func:`~spacecraft_nodes.encoding.core.sweep.sweep_attack_magnitude`).
* ``fault_diagnosis.inertia`` -- loop and UIO robustness for one inertia error ``delta``
  (:func:`~spacecraft_nodes.fault_diagnosis.core.robustness.inertia_sweep`).
* ``secure_estimation.sse_bias`` -- the noise-free secure loop under a constant bias on one
  channel (:func:`~spacecraft_nodes.secure_estimation.core.sweep.sweep_sse_bias`).

The run seed reaches the experiments that draw noise (``inertia``); the others are deterministic.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from typing import Annotated, Callable

import numpy as np
from pydantic import Field, ValidationError

from spacecraft_nodes.scenario_base import Strict, one_line_error
from spacecraft_nodes.campaign.spec import CampaignError

__all__ = ['Experiment', 'EXPERIMENTS', 'experiment', 'run_experiment']


def _json_ready(doc):
    """Numpy values as plain floats/lists; NaN and infinity as None (as ``analyze --json``)."""
    def clean(v):
        if isinstance(v, dict):
            return {str(k): clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        if isinstance(v, np.ndarray):
            return clean(v.tolist())
        if isinstance(v, (np.bool_, bool)):
            return bool(v)
        if isinstance(v, (np.integer, int)):
            return int(v)
        if isinstance(v, (np.floating, float)):
            return float(v) if math.isfinite(v) else None
        return v
    return json.loads(json.dumps(clean(doc), allow_nan=False))


class EpsilonPoint(Strict):
    eps: Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
    post_attack_s: Annotated[float, Field(gt=0.0, allow_inf_nan=False)] = 2.0


def _epsilon(p: EpsilonPoint, seed: int) -> dict:
    from spacecraft_nodes.encoding.core.sweep import sweep_epsilon

    sweep = sweep_epsilon([p.eps], post_attack_s=p.post_attack_s)
    d = sweep.to_dict()
    d.pop('fast_region_eps_min')               # a property of the whole sweep, not of one point
    return {**{k: (v[0] if isinstance(v, list) else v) for k, v in d.items()},
            'fast': bool(sweep.fast[0])}


class AttackMagnitudePoint(Strict):
    r_a_n_m: Annotated[float, Field(allow_inf_nan=False)]
    post_attack_s: Annotated[float, Field(gt=0.0, allow_inf_nan=False)] = 20.0


def _attack_magnitude(p: AttackMagnitudePoint, seed: int) -> dict:
    """Eq. of :func:`sweep_attack_magnitude` for one member: ``max_t |theta_a(t) - theta_0(t)|``
    on the target axis, against the un-attacked reference run in the same batch."""
    from spacecraft_nodes.encoding.core.continuous_loop import simulate_batch
    from spacecraft_nodes.encoding.core.sweep import sweep_attack_config

    cfg = sweep_attack_config(None, None, p.post_attack_s)
    result = simulate_batch([replace(cfg, attack=None),
                             replace(cfg, attack=replace(cfg.attack, r_a_n_m=p.r_a_n_m))])
    angle = 3 + cfg.attack.axis_index
    dev = np.max(np.abs(result.x[:, 1, angle] - result.x[:, 0, angle]))
    dev_hat = np.max(np.abs(result.x_hat[:, 1, angle] - result.x_hat[:, 0, angle]))
    return {'r_a_n_m': p.r_a_n_m, 'peak_attitude_deviation_rad': dev,
            'peak_attitude_deviation_deg': np.degrees(dev),
            'peak_estimate_deviation_rad': dev_hat,
            'detection_delay_s': result.alarm_time_s[1] - cfg.attack.start_time_s,
            'target_axis': cfg.attack.target_axis, 'attack_start_s': cfg.attack.start_time_s,
            'duration_s': cfg.duration_s}


class InertiaPoint(Strict):
    delta: Annotated[float, Field(gt=-1.0, allow_inf_nan=False)]


def _inertia(p: InertiaPoint, seed: int) -> dict:
    from spacecraft_nodes.fault_diagnosis.core.robustness import InertiaSweepConfig, inertia_sweep
    from spacecraft_nodes.core.sensors import degree_unit

    result = inertia_sweep(InertiaSweepConfig(deltas=(p.delta,), seed=seed))
    row = result.rows()[0]
    case = result.cases[0]
    return {**row, 'delta': p.delta,
            'thresholds': {n: math.degrees(m) for n, m in zip(result.channel_names, result.thresholds)},
            'threshold_units': {n: degree_unit(u) for n, u in zip(result.channel_names, result.units)},
            'pitch_time_s': case.time_s[::10], 'pitch_deg': np.degrees(case.angles[::10, 1])}


class SSEBiasPoint(Strict):
    suite: str = 'six'
    channel: str
    magnitude: Annotated[float, Field(allow_inf_nan=False)]


def _sse_bias(p: SSEBiasPoint, seed: int) -> dict:
    from dataclasses import asdict

    from spacecraft_nodes.secure_estimation.core.sweep import SSEBiasSweepConfig, SweepCase, sweep_sse_bias

    result = sweep_sse_bias(SSEBiasSweepConfig(cases=(SweepCase(p.suite, p.channel, (p.magnitude,)),)))
    return asdict(result.rows[0])


@dataclass(frozen=True)
class Experiment:
    """A core experiment: its parameter model and ``run(params, seed) -> document``."""

    params: type
    run: Callable
    description: str


EXPERIMENTS = {
    'encoding.epsilon': Experiment(EpsilonPoint, _epsilon, 'Lemma-1 attack against the encoded loop, one eps'),
    'encoding.attack_magnitude': Experiment(AttackMagnitudePoint, _attack_magnitude,
                                            'peak attitude deviation for one attack magnitude r_a'),
    'fault_diagnosis.inertia': Experiment(InertiaPoint, _inertia, 'loop and UIO robustness for one inertia error delta'),
    'secure_estimation.sse_bias': Experiment(SSEBiasPoint, _sse_bias, 'noise-free secure loop, one biased channel'),
}


def experiment(name: str) -> Experiment:
    try:
        return EXPERIMENTS[name]
    except KeyError:
        raise CampaignError(f'campaign error: base: unknown core experiment {name!r} '
                            f'(known: {", ".join(EXPERIMENTS)})') from None


def point_parameters(name: str, overrides: dict):
    """The experiment's validated parameters for one run's overrides (CampaignError if bad)."""
    try:
        return experiment(name).params.model_validate(overrides)
    except ValidationError as exc:
        raise CampaignError(one_line_error(exc, f'campaign error: {name}: ')) from None


def run_experiment(name: str, overrides: dict, seed: int) -> dict:
    """The document of one core run (JSON-ready)."""
    return _json_ready(experiment(name).run(point_parameters(name, overrides), seed))
