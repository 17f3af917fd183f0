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

__all__ = ['Experiment', 'EXPERIMENTS', 'experiment', 'point_parameters', 'run_experiment',
           'inertia_result_from_documents', 'epsilon_sweep_from_documents',
           'attack_magnitude_sweep_from_documents', 'run_documents']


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


_Seconds = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]


class _LoopKnobs(Strict):
    """Optional changes to the encoding layer's default loop (``None``: the core's default)."""

    encoding_start_s: _Seconds | None = None
    calibration_window_s: _Seconds | None = None

    def loop_base(self):
        """The ``ContinuousLoopConfig`` these knobs describe, or None for the core's default."""
        from spacecraft_nodes.core.detector import CalibratedThreshold
        from spacecraft_nodes.encoding.core.continuous_loop import ContinuousLoopConfig

        kw = {}
        if self.encoding_start_s is not None:
            kw['encoding_start_s'] = self.encoding_start_s
        if self.calibration_window_s is not None:
            kw['detector'] = CalibratedThreshold(calibration_window_s=self.calibration_window_s)
        return ContinuousLoopConfig(**kw) if kw else None


class EpsilonPoint(_LoopKnobs):
    eps: Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
    post_attack_s: _Seconds = 2.0


def _epsilon(p: EpsilonPoint, seed: int) -> dict:
    from spacecraft_nodes.encoding.core.sweep import sweep_epsilon

    sweep = sweep_epsilon([p.eps], base=p.loop_base(), post_attack_s=p.post_attack_s)
    d = sweep.to_dict()
    d.pop('fast_region_eps_min')               # a property of the whole sweep, not of one point
    return {**{k: (v[0] if isinstance(v, list) else v) for k, v in d.items()},
            'fast': bool(sweep.fast[0])}


def _nan_array(values) -> np.ndarray:
    return np.array([np.nan if v is None else v for v in values], dtype=float)


def epsilon_sweep_from_documents(docs: list[dict]):
    """The :class:`EpsilonSweep` of the ``encoding.epsilon`` documents of a campaign, in order."""
    from spacecraft_nodes.encoding.core.sweep import EpsilonSweep

    def col(name, dtype=float):
        return _nan_array([d[name] for d in docs]).astype(dtype)

    first = docs[0]
    return EpsilonSweep(
        eps=col('eps'), peak_residual=col('peak_residual'), detection_delay_s=col('detection_delay_s'),
        residual_jump_decades=col('residual_jump_decades'),
        encoder_guard_count=col('encoder_guard_count', int), decoder_guard_count=col('decoder_guard_count', int),
        within_guard=np.array([bool(d['within_guard']) for d in docs]), mu=col('mu'),
        eps_guard_free=first['eps_guard_free'], link_period_s=first['link_period_s'],
        attack_start_s=first['attack_start_s'], fast_detection_s=first['fast_detection_s'])


class AttackMagnitudePoint(_LoopKnobs):
    r_a_n_m: Annotated[float, Field(allow_inf_nan=False)]
    post_attack_s: _Seconds = 20.0


def _attack_magnitude(p: AttackMagnitudePoint, seed: int) -> dict:
    """One member of :func:`sweep_attack_magnitude`: ``max_t |theta_a(t) - theta_0(t)|`` on the
    target axis, against the un-attacked reference run in the same batch."""
    from spacecraft_nodes.encoding.core.continuous_loop import simulate_batch
    from spacecraft_nodes.encoding.core.sweep import sweep_attack_config

    cfg = sweep_attack_config(p.loop_base(), None, p.post_attack_s)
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


def attack_magnitude_sweep_from_documents(docs: list[dict]):
    """The :class:`AttackMagnitudeSweep` of the ``encoding.attack_magnitude`` documents, with the
    least-squares line of the peak deviation against ``r_a`` (:func:`fit_line`)."""
    from spacecraft_nodes.encoding.core.sweep import AttackMagnitudeSweep, fit_line

    r_a = _nan_array([d['r_a_n_m'] for d in docs])
    dev = _nan_array([d['peak_attitude_deviation_rad'] for d in docs])
    slope, intercept, r2 = fit_line(r_a, dev)
    first = docs[0]
    return AttackMagnitudeSweep(
        r_a_n_m=r_a, peak_attitude_deviation_rad=dev,
        peak_estimate_deviation_rad=_nan_array([d['peak_estimate_deviation_rad'] for d in docs]),
        detection_delay_s=_nan_array([d['detection_delay_s'] for d in docs]),
        slope_rad_per_n_m=slope, intercept_rad=intercept, r_squared=r2,
        target_axis=first['target_axis'], attack_start_s=first['attack_start_s'],
        duration_s=first['duration_s'])


class InertiaPoint(Strict):
    delta: Annotated[float, Field(gt=-1.0, allow_inf_nan=False)]


def _inertia(p: InertiaPoint, seed: int) -> dict:
    """The sweep's row of one ``delta`` (``rows()[0]``), plus ``case``: every field of the
    :class:`InertiaCaseResult` (time series at full rate) and the thresholds, from which
    :func:`inertia_result_from_documents` rebuilds the sweep's result for its figure."""
    from dataclasses import fields

    from spacecraft_nodes.fault_diagnosis.core.robustness import InertiaSweepConfig, inertia_sweep
    from spacecraft_nodes.core.sensors import degree_unit

    result = inertia_sweep(InertiaSweepConfig(deltas=(p.delta,), seed=seed))
    case = result.cases[0]
    return {**result.rows()[0], 'delta': p.delta,
            'thresholds_deg': {n: math.degrees(m) for n, m in zip(result.channel_names, result.thresholds)},
            'threshold_units': {n: degree_unit(u) for n, u in zip(result.channel_names, result.units)},
            'case': {f.name: getattr(case, f.name) for f in fields(case)},
            'thresholds': result.thresholds, 'channel_names': list(result.channel_names),
            'units': list(result.units),
            'config': {'step_deg': result.config.step_deg, 'step_time_s': result.config.step_time_s,
                       'duration_s': result.config.duration_s,
                       'settling_band': result.config.settling_band}}


def inertia_result_from_documents(docs: list[dict]):
    """The :class:`InertiaSweepResult` of the ``fault_diagnosis.inertia`` documents of a campaign
    (one per ``delta``, in order; NaN where the document has null)."""
    from spacecraft_nodes.fault_diagnosis.core.robustness import (InertiaCaseResult, InertiaSweepConfig,
                                                                   InertiaSweepResult)

    def arr(v):
        return np.array([np.nan if x is None else x for x in v] if isinstance(v, list) and v and not
                        isinstance(v[0], list) else v, dtype=float)

    cases = []
    for d in docs:
        c = d['case']
        cases.append(InertiaCaseResult(
            delta=float(c['delta']), spectral_radius=float(c['spectral_radius']),
            time_s=arr(c['time_s']), angles=arr(c['angles']), overshoot_pct=arr(c['overshoot_pct']),
            settling_time_s=arr(c['settling_time_s']),
            worst_residual_noise_free=arr(c['worst_residual_noise_free']),
            worst_residual=arr(c['worst_residual']), peak_residual=arr(c['peak_residual']),
            worst_nominal_error_noise_free=arr(c['worst_nominal_error_noise_free']),
            false_alarms=int(c['false_alarms']), eta_hat=arr(c['eta_hat'])))
    cfg = docs[0]['config']
    config = InertiaSweepConfig(deltas=tuple(c.delta for c in cases), step_deg=cfg['step_deg'],
                                step_time_s=cfg['step_time_s'], duration_s=cfg['duration_s'],
                                settling_band=cfg['settling_band'])
    return InertiaSweepResult(config=config, cases=tuple(cases), thresholds=arr(docs[0]['thresholds']),
                              channel_names=tuple(docs[0]['channel_names']), units=tuple(docs[0]['units']))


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


def run_documents(result) -> list[dict]:
    """The archived document (``runs/<i>/analyze.json``) of every run of a campaign result."""
    return [json.loads((result.out_dir / 'runs' / str(r['run']) / 'analyze.json').read_text(encoding='utf-8'))
            for r in result.rows]
