"""``spacecraft analyze``: metrics of a recorded run, computed from its bag only.

The JSON document (``--json``) has a stable schema, ``spacecraft_nodes.analysis/1``, documented
in ``docs/analysis.md``; fields are only ever added.  Units are in the field names.

After the base ``control`` and ``diagnostics`` sections (the latter from the ``/diagnostics`` reports
in the bag, :func:`diagnostics_section`), each layer contributes its sections (``Layer.analysis`` in its
``layer.py``: ``(key, section(run) -> dict | None)``, ``None``: not applicable to this run, the
key is then left out) and the lines of the human summary (``Layer.text``).
"""
from __future__ import annotations

import math

import numpy as np

from spacecraft_nodes.bag import RunData, read_bag
from spacecraft_nodes.core.diagnostics import DIAGNOSTICS_TOPIC, LEVEL_NAMES, level_timeline
from spacecraft_nodes.core.model import AXES
from spacecraft_nodes.core.step_metrics import step_metrics
from spacecraft_nodes.layers import layers

__all__ = ['SCHEMA', 'analyze', 'analyze_run', 'control_metrics', 'diagnostics_reports',
           'diagnostics_section', 'diagnostics_text', 'format_text', 'json_number', 'sections']

SCHEMA = 'spacecraft_nodes.analysis/1'
_ANGLE_COLUMNS = ('phi', 'theta', 'psi')
_REF_COLUMNS = ('x', 'y', 'z')


def json_number(v) -> float | None:
    """``float(v)``, or ``None`` for ``None``, NaN or infinity: JSON has no NaN, and a metric that
    never happened (no detection, no settling) reads as null."""
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def control_metrics(run: RunData, band: float = 0.02) -> dict:
    """Per-axis step metrics of the true attitude against the last reference step on that axis."""
    truth = run.get('/plant/state_truth')
    ref = run.get('/guidance/attitude_reference')
    out = {}
    if truth is None or len(truth) == 0:
        return out
    t = truth.stamp_s
    for axis, col, rcol in zip(AXES, _ANGLE_COLUMNS, _REF_COLUMNS):
        y = np.rad2deg(truth.column(col))
        entry = {'final_attitude_deg': float(y[-1])}
        if ref is not None and len(ref):
            r_all = np.rad2deg(ref.column(rcol))
            prev = np.concatenate([[0.0], r_all[:-1]])
            steps = np.nonzero(r_all != prev)[0]
            if len(steps):
                i = steps[-1]
                t_step, r = float(ref.stamp_s[i]), float(r_all[i])
                y0 = float(np.interp(t_step, t, y))
                if r != y0:
                    m = step_metrics(t, y, r, t_step, band, y0=y0)
                    entry.update({
                        'step_time_s': m.step_time_s,
                        'step_deg': m.step_size,
                        'reference_deg': r,
                        'overshoot_pct': m.overshoot_pct,
                        'settling_s': json_number(m.settling_s),
                        'settling_band_pct': band * 100.0,
                        'final_error_deg': m.final_error,
                        'peak_deg': m.peak,
                    })
        out[axis] = entry
    return out


def diagnostics_reports(run: RunData) -> list[tuple[float, list[tuple[str, int, str]]]]:
    """``(stamp_s, [(name, level, message), ...])`` of every ``/diagnostics`` message of the run's
    namespace in the bag, by stamp (``RunData.diagnostics``; read now if :func:`read_bag` was given
    other topics; empty for a bag without the topic)."""
    if run.diagnostics is None:
        run.diagnostics = (read_bag(run.path, [DIAGNOSTICS_TOPIC], namespace=run.namespace).diagnostics
                           if (run.path / 'metadata.yaml').is_file() else [])
    return run.diagnostics


def diagnostics_section(run: RunData) -> dict | None:
    """Per status name on ``/diagnostics`` (core/diagnostics.py): the first ERROR time, the time at
    each level (until the last sample of the run), the last level and message; None without reports."""
    reports = diagnostics_reports(run)
    if not reports:
        return None
    truth = run.get('/plant/state_truth')
    end_s = float(truth.stamp_s[-1]) if truth is not None and len(truth) else None
    if end_s is not None:
        end_s = max(end_s, reports[-1][0])
    return {'reports': len(reports), 'statuses': level_timeline(reports, end_s)}


def diagnostics_text(doc: dict) -> list[str]:
    """The summary line of the ``diagnostics`` section."""
    d = doc.get('diagnostics')
    if not d:
        return []
    statuses = d['statuses']
    errors = [(v['first_error_s'], name) for name, v in statuses.items() if v['first_error_s'] is not None]
    last = {}
    for v in statuses.values():
        last[v['last_level']] = last.get(v['last_level'], 0) + 1
    now = ', '.join(f'{last[k]} {k}' for k in LEVEL_NAMES.values() if k in last)
    first = ', '.join(f'{name} at {t:.3f} s' for t, name in sorted(errors)[:4]) + \
        (f' (+{len(errors) - 4} more)' if len(errors) > 4 else '')
    return [f"diagnostics: {len(statuses)} statuses in {d['reports']} reports; first ERROR: "
            f"{first or 'none'}; at the end: {now}"]


def analyze(bag_path) -> dict:
    """The analysis document of the bag at ``bag_path``."""
    return analyze_run(read_bag(bag_path))


def sections() -> list[tuple]:
    """``(key, section(run))`` of every analysis section, in document order."""
    return [('control', control_metrics), ('diagnostics', diagnostics_section)] + \
        [item for layer in layers() for item in layer.analysis]


def analyze_run(run: RunData) -> dict:
    """The analysis document of an already loaded run."""
    scenario = run.scenario
    truth = run.get('/plant/state_truth')
    doc = {
        'schema': SCHEMA,
        'bag': str(run.path),
        'scenario': scenario.get('name'),
        'seed': scenario.get('seed'),
        'mode': run.custom.get('spacecraft_nodes.mode'),
        'samples': len(truth) if truth is not None else 0,
        'duration_s': float(truth.stamp_s[-1]) if truth is not None and len(truth) else 0.0,
        'messages': dict(sorted(run.counts.items())),
    }
    if run.namespace != '/':   # a run in a ROS namespace (spacecraft run --namespace)
        doc['namespace'] = run.namespace
    for key, build in sections():
        section = build(run)
        if section is not None:
            doc[key] = section
    return doc


def format_text(doc: dict) -> str:
    """Human-readable summary of an analysis document."""
    lines = [f"run {doc['scenario']!r} (seed {doc['seed']}, {doc['mode']}): "
             f"{doc['samples']} samples, {doc['duration_s']:.1f} s  [{doc['bag']}]"
             + (f" namespace {doc['namespace']}" if doc.get('namespace') else '')]
    ctrl = doc.get('control', {})
    if ctrl:
        lines.append(f"{'axis':<6} {'step_deg':>9} {'overshoot_pct':>14} {'settling_s':>11} {'final_error_deg':>16}")
        for axis, m in ctrl.items():
            if 'step_deg' in m:
                settle = 'never' if m['settling_s'] is None else f"{m['settling_s']:.1f}"
                lines.append(f"{axis:<6} {m['step_deg']:>9.3f} {m['overshoot_pct']:>14.3f} {settle:>11} "
                             f"{m['final_error_deg']:>16.2e}")
            else:
                lines.append(f"{axis:<6} (no reference step)  final attitude {m['final_attitude_deg']:.3f} deg")
    lines.extend(diagnostics_text(doc))
    for layer in layers():
        if layer.text is not None:
            lines.extend(layer.text(doc))
    return '\n'.join(lines)
