"""``spacecraft compare BAG_A BAG_B``: two recorded runs side by side, from their bags only.

    spacecraft compare BAG_A BAG_B [--json] [--plots DIR]

The samples of the two runs are paired by ``header.stamp`` (sample time) over their common
stamps.  The document (schema ``spacecraft_nodes.encoding.compare/1``, see ``docs/analysis.md``) holds

* ``trajectory``: the plant trajectories (``/plant/state_truth``): ``relative_difference`` =
  ``max |x_B - x_A| / max |x_A|`` over every common sample and state
  (:func:`~spacecraft_nodes.encoding.core.metrics.relative_trajectory_difference`; the zero
  performance cost of the encoding is ``relative_difference < 1e-9`` between an encoded and an
  unencoded run), the largest absolute difference per state, and ``identical`` (bit for bit);
* ``estimate``: the same for the controllers' estimates (``/controller/estimate``), when both
  runs have them;
* ``encoding``: for two runs of the encoding layer, each run's encoding switch, attack start,
  residual jump and detection delay (their ``spacecraft analyze`` numbers);
* ``common_topics``: the data topics with samples in both bags, and ``skipped``: each section or
  figure that was not produced, with the reason (a topic missing from a bag, no common stamps,
  runs that are not an encoded/unencoded pair).

``--plots DIR`` writes ``encoding_comparison.png`` for two runs of the encoding layer under the
same stealthy attack: the three panels residual (log, with ``mu``), true target angle and the
deceived estimate, encoding off (the unencoded run, whichever of A and B it is) against on.  For
any other pair it compares what is common: ``trajectory_comparison.png``, the three attitude
angles of A and B over their common stamps and their difference B - A.  What it cannot draw it
names in ``skipped``.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from spacecraft_nodes.encoding.analysis import attack_start_s, encoding_section, paired
from spacecraft_nodes.bag import RunData
from spacecraft_nodes.encoding.core.metrics import relative_trajectory_difference
from spacecraft_nodes.core.model import STATE_NAMES

__all__ = ['SCHEMA', 'compare_runs', 'compare_figures', 'register', 'cmd_compare']

SCHEMA = 'spacecraft_nodes.encoding.compare/1'
ZERO_COST_RELATIVE = 1e-9


def _states(run_a: RunData, run_b: RunData, topic: str):
    a, b = run_a.get(topic), run_b.get(topic)
    if a is None or b is None or not len(a) or not len(b):
        return None
    t, (i, j) = paired(a, b)
    if t.size == 0:
        return None
    cols = [c for c in STATE_NAMES if c in a.columns and c in b.columns]
    xa = np.column_stack([a.column(c)[i] for c in cols])
    xb = np.column_stack([b.column(c)[j] for c in cols])
    return t, cols, xa, xb


def _why_not(run_a: RunData, run_b: RunData, topic: str) -> str:
    """Why ``topic`` cannot be compared (``_states`` returned None)."""
    missing = [side for side, run in (('A', run_a), ('B', run_b))
               if run.get(topic) is None or not len(run.get(topic))]
    if missing:
        return f'{topic} has no samples in {" and ".join(missing)}'
    return f'{topic}: the two runs have no sample time in common'


def _difference(run_a: RunData, run_b: RunData, topic: str) -> dict | None:
    got = _states(run_a, run_b, topic)
    if got is None:
        return None
    t, cols, xa, xb = got
    diff = np.abs(xb - xa)
    rel = relative_trajectory_difference(xb, xa) if np.any(xa) else None
    return {
        'topic': topic, 'common_samples': int(t.size), 'from_s': float(t[0]), 'to_s': float(t[-1]),
        'relative_difference': rel,
        'within_1e_9': None if rel is None else bool(rel < ZERO_COST_RELATIVE),
        'identical': bool(np.array_equal(xa, xb)),
        'max_abs_difference': {c: float(v) for c, v in zip(cols, diff.max(axis=0))},
    }


def _summary(run: RunData) -> dict:
    s = run.scenario or {}
    return {'bag': str(run.path), 'scenario': s.get('name'), 'seed': s.get('seed'),
            'mode': run.custom.get('spacecraft_nodes.mode')}


def compare_runs(run_a: RunData, run_b: RunData) -> dict:
    """The comparison document of runs A and B (module docstring)."""
    doc = {'schema': SCHEMA, 'a': _summary(run_a), 'b': _summary(run_b),
           'common_topics': sorted(t for t in run_a.series if len(run_a.series[t])
                                   and t in run_b.series and len(run_b.series[t])),
           'skipped': {}}
    for key, topic in (('trajectory', '/plant/state_truth'), ('estimate', '/controller/estimate')):
        doc[key] = _difference(run_a, run_b, topic)
        if doc[key] is None:
            doc['skipped'][key] = _why_not(run_a, run_b, topic)
    enc_a, enc_b = encoding_section(run_a), encoding_section(run_b)
    if enc_a is not None and enc_b is not None:
        keys = ('enabled', 'attack_start_s', 'mu', 'residual_jump_decades',
                'residual_peak_after_attack', 'detection_delay_s')
        doc['encoding'] = {'a': {k: enc_a.get(k) for k in keys},
                           'b': {k: enc_b.get(k) for k in keys}}
    else:
        runs = [side for side, enc in (('A', enc_a), ('B', enc_b)) if enc is None]
        doc['skipped']['encoding'] = (f'{runs[0]} is not a run' if len(runs) == 1 else 'neither A nor B is a run') + ' of the encoding layer'
    return doc


def trajectory_figure(run_a: RunData, run_b: RunData, path) -> Path | None:
    """Three panels, one per axis: the true attitude angle of A and of B over their common
    stamps, and B - A on a second axis (deg)."""
    import matplotlib.pyplot as plt

    from spacecraft_nodes.core.model import AXES
    from spacecraft_nodes.plot_style import save_figure

    got = _states(run_a, run_b, '/plant/state_truth')
    if got is None:
        return None
    t, cols, xa, xb = got
    angles = [c for c in ('phi', 'theta', 'psi') if c in cols]
    fig, axes = plt.subplots(len(angles), 1, figsize=(8, 2.3 * len(angles)), sharex=True, squeeze=False)
    for ax, axis, col in zip(axes[:, 0], AXES, angles):
        j = cols.index(col)
        ax.plot(t, np.rad2deg(xa[:, j]), label='A')
        ax.plot(t, np.rad2deg(xb[:, j]), ls='--', label='B')
        ax.set_ylabel(f'{axis} [deg]')
        diff = ax.twinx()
        diff.plot(t, np.rad2deg(xb[:, j] - xa[:, j]), color='tab:red', lw=0.8, label='B - A')
        diff.set_ylabel('B - A [deg]', color='tab:red')
        ax.legend(loc='upper left')
        diff.legend(loc='upper right')
    axes[-1, 0].set_xlabel('time [s]')
    fig.suptitle(f"True attitude: A = {run_a.scenario.get('name', run_a.path)}, "
                 f"B = {run_b.scenario.get('name', run_b.path)}", fontsize=10)
    fig.tight_layout()
    return save_figure(fig, Path(path))


def compare_figures(run_a: RunData, run_b: RunData, doc: dict, out_dir) -> list[Path]:
    """The figures that apply (module docstring); each one that does not is named, with the
    reason, in ``doc['skipped']``."""
    skipped = doc.setdefault('skipped', {})
    enc_fig = _encoding_figure(run_a, run_b, doc, out_dir)
    if not isinstance(enc_fig, str):
        return [enc_fig]
    skipped['encoding_comparison.png'] = enc_fig
    traj = trajectory_figure(run_a, run_b, Path(out_dir) / 'trajectory_comparison.png')
    if traj is None:
        skipped['trajectory_comparison.png'] = _why_not(run_a, run_b, '/plant/state_truth')
        return []
    return [traj]


def _encoding_figure(run_a: RunData, run_b: RunData, doc: dict, out_dir) -> Path | str:
    """``encoding_comparison.png`` (three panels, encoding off against on), or why not."""
    from spacecraft_nodes.encoding.plots import plot_encoding_comparison

    enc = doc.get('encoding')
    if not enc:
        return doc.get('skipped', {}).get('encoding', 'not two runs of the encoding layer')
    if enc['a']['enabled'] == enc['b']['enabled']:
        return f"needs one run with the encoding on and one with it off (both {'on' if enc['a']['enabled'] else 'off'})"
    off, on = (run_a, run_b) if enc['b']['enabled'] else (run_b, run_a)
    topics = ['/controller/residual', '/plant/state_truth', '/controller/estimate']
    series = [off.get(topics[0]), on.get(topics[0]), off.get(topics[1]), on.get(topics[1]),
              off.get(topics[2]), on.get(topics[2])]
    if any(s is None or not len(s) for s in series):
        return 'needs ' + ', '.join(topics) + ' in both runs'
    t, idx = paired(*series)
    on_enc = encoding_section(on)
    attack = on_enc.get('attack') or (encoding_section(off) or {}).get('attack')
    axis = attack['target_axis'] if attack else 'pitch'
    angle = {'roll': 'phi', 'pitch': 'theta', 'yaw': 'psi'}[axis]
    mu = on_enc.get('mu')
    path = Path(out_dir) / 'encoding_comparison.png'
    plot_encoding_comparison(
        t, series[0].column('residual')[idx[0]], series[1].column('residual')[idx[1]],
        mu if mu is not None else float('nan'),
        series[2].column(angle)[idx[2]], series[3].column(angle)[idx[3]],
        series[4].column(angle)[idx[4]], series[5].column(angle)[idx[5]],
        t_attack_s=attack_start_s(on) or attack_start_s(off), axis_name=axis, path=path)
    return path


def _text(doc: dict) -> str:
    lines = [f"A: {doc['a']['scenario']} [{doc['a']['bag']}]", f"B: {doc['b']['scenario']} [{doc['b']['bag']}]"]
    for key in ('trajectory', 'estimate'):
        d = doc.get(key)
        if d is None:
            continue
        rel = 'n/a' if d['relative_difference'] is None else f"{d['relative_difference']:.3e}"
        worst = max(d['max_abs_difference'].items(), key=lambda kv: kv[1])
        lines.append(f"{key}: {d['common_samples']} common samples ({d['from_s']:g}-{d['to_s']:g} s), "
                     f"relative difference {rel}" + (' (identical)' if d['identical'] else '')
                     + f", largest on {worst[0]}: {worst[1]:.3e}")
    enc = doc.get('encoding')
    if enc:
        for side in ('a', 'b'):
            e = enc[side]
            delay = 'no alarm' if e['detection_delay_s'] is None else f"alarm after {e['detection_delay_s']:.3f} s"
            jump = 'n/a' if e['residual_jump_decades'] is None else f"{e['residual_jump_decades']:.1f}"
            attack = 'no attack' if e['attack_start_s'] is None else f"attack at {e['attack_start_s']:g} s"
            lines.append(f"{side.upper()}: encoding {'on' if e['enabled'] else 'off'}, {attack}, "
                         f"residual jump {jump} decades, {delay}")
    lines.append(f"common topics: {len(doc.get('common_topics', []))}"
                 + (f" ({', '.join(doc['common_topics'])})" if doc.get('common_topics') else ''))
    for what, reason in doc.get('skipped', {}).items():
        lines.append(f'not compared: {what}: {reason}')
    return '\n'.join(lines)


def cmd_compare(args) -> int:
    from spacecraft_nodes.bag import BagError, read_bag

    try:
        run_a, run_b = read_bag(args.bag_a), read_bag(args.bag_b)
    except BagError as exc:
        print(f'error: {exc}', file=__import__('sys').stderr)
        return 2
    doc = compare_runs(run_a, run_b)
    if args.plots:
        try:
            Path(args.plots).mkdir(parents=True, exist_ok=True)
            doc['figures'] = [str(p) for p in compare_figures(run_a, run_b, doc, args.plots)]
        except OSError as exc:
            print(f'error: --plots {args.plots}: cannot write the figures there ({exc.strerror or exc})',
                  file=__import__('sys').stderr)
            return 2
    if args.json:
        print(json.dumps(doc, indent=2, allow_nan=False, default=str))
    else:
        print(_text(doc))
        for fig in doc.get('figures', []):
            print(f'figure: {fig}')
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser('compare', help='compare two recorded runs (e.g. encoded vs unencoded)',
                              description=__doc__.split('\n\n')[0])
    p.add_argument('bag_a', help='first rosbag2 directory (e.g. the unencoded run)')
    p.add_argument('bag_b', help='second rosbag2 directory (e.g. the encoded run)')
    p.add_argument('--json', action='store_true', help='print the comparison as JSON')
    p.add_argument('--plots', metavar='DIR', help='write the comparison figure(s) into DIR')
    p.set_defaults(func=cmd_compare)
