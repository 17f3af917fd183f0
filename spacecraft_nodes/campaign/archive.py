"""One run of a campaign, executed and archived in ``runs/<i>/`` (this runs on a Dask worker).

A run's directory holds, when the run is complete:

* ``scenario.yaml`` -- the resolved scenario (base + overrides + seed; graph runners), or
  ``params.json`` -- the experiment's validated parameters (``runner: core``);
* ``analyze.json`` -- the ``spacecraft analyze --json`` document of its bag (core: the
  experiment's document);
* ``bag/`` -- the recorded bag, if the retention policy keeps it; ``log.txt`` -- the nodes' and the
  orchestrator's console output;
* ``run.json`` -- index, seed, overrides, status (``ok`` / ``failed``), error, wall time and the
  campaign's metrics.  It is written last, by an atomic rename: a directory without it is an
  incomplete run (the campaign was killed) and runs again on resume.

Graph runs start ``python -m spacecraft_nodes.campaign.run_one`` as a child process of their own,
which isolates its graph as ``spacecraft run`` does (:func:`~spacecraft_nodes.run.isolation.private_graph`:
its own network namespace, or a ROS domain claimed for the run), so two runs never hear each other
whatever worker they share.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

from spacecraft_nodes.campaign.spec import CampaignError, CampaignSpec, RunSpec

__all__ = ['RUN_RECORD', 'execute_run', 'read_record', 'metric_value', 'scenario_overrides',
           'resolve_scenario', 'check_run']

RUN_RECORD = 'run.json'


def scenario_overrides(overrides: dict) -> list[str]:
    """``key=value`` strings of ``--set`` for typed override values (JSON is YAML flow syntax)."""
    return [f'{k}={json.dumps(v)}' for k, v in overrides.items()]


def resolve_scenario(spec: CampaignSpec, run: RunSpec):
    """The validated scenario of a graph run (raises :class:`CampaignError` naming the run)."""
    from spacecraft_nodes.scenario import ScenarioError, load_scenario

    try:
        return load_scenario(spec.base_ref(), scenario_overrides(run.overrides), run.seed)
    except ScenarioError as exc:
        raise CampaignError(f'campaign error: {spec.name}: run {run.index}: {exc}') from None


def check_run(spec: CampaignSpec, run: RunSpec) -> None:
    """Raise :class:`CampaignError` if the run's scenario or parameters are not valid."""
    if spec.runner == 'core':
        from spacecraft_nodes.campaign.experiments import point_parameters

        point_parameters(spec.base, run.overrides)
    else:
        resolve_scenario(spec, run)


def metric_value(doc: dict, path: str):
    """The value at dotted ``path`` of ``doc`` (list elements by index), None where absent."""
    node = doc
    for part in path.split('.'):
        if isinstance(node, dict) and part in node:
            node = node[part]
        elif isinstance(node, list) and part.isdigit() and int(part) < len(node):
            node = node[int(part)]
        else:
            return None
    return node


def read_record(run_dir: str | Path) -> dict | None:
    """The ``run.json`` of a complete run, None for an incomplete one."""
    path = Path(run_dir) / RUN_RECORD
    try:
        return json.loads(path.read_text(encoding='utf-8'))
    except (OSError, ValueError):
        return None


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + '.tmp')
    tmp.write_text(text, encoding='utf-8')
    os.replace(tmp, path)


def _one_line(text: str) -> str:
    return ' '.join(str(text).split())[:500]


def _graph_run(spec: CampaignSpec, run: RunSpec, run_dir: Path) -> dict:
    scenario = resolve_scenario(spec, run)
    (run_dir / 'scenario.yaml').write_text(scenario.to_yaml(), encoding='utf-8')
    cmd = [sys.executable, '-m', 'spacecraft_nodes.campaign.run_one', str(run_dir),
           '--mode', spec.runner]
    with open(run_dir / 'log.txt', 'w', encoding='utf-8') as log:
        try:
            proc = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                  timeout=spec.run_timeout_s)
        except subprocess.TimeoutExpired:
            raise RuntimeError(f'the run took longer than run_timeout_s = {spec.run_timeout_s:g} s') from None
    outcome = read_json(run_dir / 'outcome.json') or {}
    if proc.returncode != 0:
        raise RuntimeError(outcome.get('error') or f'the run exited with status {proc.returncode} '
                           f'(see {run_dir / "log.txt"})')
    doc = read_json(run_dir / 'analyze.json')
    if doc is None:
        raise RuntimeError('the run wrote no analyze.json')
    return doc


def read_json(path: Path):
    try:
        return json.loads(Path(path).read_text(encoding='utf-8'))
    except (OSError, ValueError):
        return None


def _apply_retention(spec: CampaignSpec, run: RunSpec, run_dir: Path, ok: bool) -> str:
    bag = run_dir / 'bag'
    if not bag.exists():
        return 'none'
    policy = spec.retention.bags
    keep = policy == 'keep' or (policy == 'thin' and (not ok or run.first_seed))
    if keep:
        return 'kept'
    shutil.rmtree(bag, ignore_errors=True)
    return 'dropped'


def execute_run(spec_doc: dict, run_doc: dict, run_dir: str) -> dict:
    """Execute one run into ``run_dir`` and return its record (what ``run.json`` holds).

    A failure of the run (its graph failed, it timed out, its analysis raised) is recorded, not
    raised: the campaign goes on and lists it.
    """
    spec = CampaignSpec.model_validate(spec_doc)
    run = RunSpec.from_dict(run_doc)
    run_dir = Path(run_dir)
    if run_dir.exists():
        shutil.rmtree(run_dir)          # an incomplete or re-run directory starts afresh
    run_dir.mkdir(parents=True)
    started = time.perf_counter()
    status, error, doc = 'ok', '', None
    try:
        if spec.runner == 'core':
            from spacecraft_nodes.campaign.experiments import point_parameters, run_experiment

            params = point_parameters(spec.base, run.overrides)
            (run_dir / 'params.json').write_text(json.dumps(params.model_dump(mode='json'), indent=2))
            doc = run_experiment(spec.base, run.overrides, run.seed)
            (run_dir / 'analyze.json').write_text(json.dumps(doc, indent=2, allow_nan=False))
        else:
            doc = _graph_run(spec, run, run_dir)
    except Exception as exc:   # recorded: one failed run must not end the campaign
        status, error = 'failed', _one_line(f'{type(exc).__name__}: {exc}' if not isinstance(
            exc, (RuntimeError, CampaignError)) else exc)
    bag = _apply_retention(spec, run, run_dir, status == 'ok')
    record = {**run.to_dict(), 'status': status, 'error': error,
              'wall_s': round(time.perf_counter() - started, 3), 'bag': bag,
              'metrics': {m: metric_value(doc, m) if doc is not None else None for m in spec.metrics}}
    _write_atomic(run_dir / RUN_RECORD, json.dumps(record, indent=2, allow_nan=False, default=str))
    return record
