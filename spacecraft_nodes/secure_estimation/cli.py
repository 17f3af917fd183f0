"""Command line of the secure-state-estimation layer.

    spacecraft observability --sensors {6,9,compact} [--attacks M] [--json]
    spacecraft sweep sse-bias [--out DIR] [--json]

``observability`` prints the subset analysis of :mod:`spacecraft_nodes.secure_estimation.core.observability` for the
attitude model ``A_d`` and a sensor suite: which (N-M)- and (N-2M)-sensor subsets are observable,
whether Theorem 1 holds, which single-sensor attacks are isolable, and whether the secure
estimator can be built for that M.  ``sweep sse-bias`` runs the deterministic (noise-free) bias
sweep of :mod:`spacecraft_nodes.secure_estimation.core.sweep` and writes ``sse_bias_sweep.png`` and
``sse_bias_sweep.json`` into ``--out``.  Bad input: one line on stderr, exit code 2.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

__all__ = ['register', 'cmd_observability', 'cmd_sweep_sse_bias', 'sweep_result_from_rows',
           'SUITE_ALIASES', 'SSE_BIAS_CAMPAIGNS']

SUITE_ALIASES = {'6': 'six', 'six': 'six', '9': 'nine', 'nine': 'nine', 'compact': 'compact'}


def _err(msg: str) -> int:
    print(msg, file=sys.stderr)
    return 2


def register(subparsers) -> None:
    ob = subparsers.add_parser(
        'observability', help='which sensor subsets keep (A, C) observable under M attacked sensors',
        description='Observability of the attitude model under sensor attacks (Chong, Wakaiki, '
                    'Hespanha 2015): level-1 (N-M) and level-2 (N-2M) subsets, Theorem 1, '
                    'isolable sensors, feasibility of the secure estimator.')
    ob.add_argument('--sensors', required=True, metavar='{6,9,compact}',
                    help="sensor suite: 6 (three gyros + three angles), 9 (plus the summation "
                         "sensors phi+theta, theta+psi, phi+psi) or compact (six mixed channels)")
    ob.add_argument('--attacks', default='1', metavar='M', help='attack budget M (default 1)')
    ob.add_argument('--json', action='store_true', help='print the analysis as JSON')
    ob.set_defaults(func=cmd_observability)


def _analysis(suite_name: str, attacks: int):
    from spacecraft_nodes.secure_estimation.core.observability import analyze_suite_observability
    from spacecraft_nodes.core.sensors import sensor_suite

    suite = sensor_suite(suite_name)
    report = analyze_suite_observability(suite, attacks)
    # the bank's level-2 observers: observable (N-2M)-subsets inside a candidate; with M = 0
    # there are none (one observer on all sensors, pi = 0), as the estimator builds it
    pairs = {P for S in report.candidates for P in report.observable_level2
             if set(P) <= set(S)} if report.attacks > 0 else set()
    feasible = bool(report.candidates)
    extra = {
        'estimator_feasible': feasible,
        'estimator_observers': {'level1': len(report.candidates), 'level2': len(pairs)},
    }
    return suite, report, extra


def cmd_observability(args) -> int:
    from spacecraft_nodes.secure_estimation.core.observability import ObservabilityError

    suite_name = SUITE_ALIASES.get(str(args.sensors).strip().lower())
    if suite_name is None:
        return _err(f'error: --sensors: unknown sensor suite {args.sensors!r}; use 6, 9 or compact')
    try:
        attacks = int(str(args.attacks).strip())
    except ValueError:
        return _err(f'error: --attacks: expected an integer attack budget M, got {args.attacks!r}')
    try:
        suite, report, extra = _analysis(suite_name, attacks)
    except ObservabilityError as exc:
        return _err(f'error: --attacks: {exc}')
    if args.json:
        doc = {**report.to_dict(), **extra, 'C': suite.C.tolist(), 'units': list(suite.units)}
        print(json.dumps(doc, indent=2))
        return 0
    print(report.to_text())
    if extra['estimator_feasible']:
        obs = extra['estimator_observers']
        print(f"  secure estimator for M = {attacks}: feasible - a bank of {obs['level1']} level-1 "
              f"+ {obs['level2']} level-2 observers")
    else:
        print(f'  secure estimator for M = {attacks}: INFEASIBLE - no observable '
              f'{report.level1_size}-sensor subset contains an observable '
              f'{report.level2_size}-sensor subset')
    if suite.name == 'compact':
        from spacecraft_nodes.core.sensors import COMPACT_TIME_OFFSET_S

        print(f'  compact design: no sensor added; every channel mixes rate and angle '
              f'(tau = {COMPACT_TIME_OFFSET_S} s): lead_i = angle_i + tau rate_i, '
              f'lag_jk = (angle_j + angle_k) - tau (rate_j + rate_k)')
        for name, row in zip(suite.channel_names, suite.C):
            print(f'    {name:<14} [' + ' '.join(f'{v + 0.0:5.2f}' for v in row) + ']')
        print(f'  det C = {np.linalg.det(suite.C):.4f} (one sample fixes the state); the rank test '
              f'above covers every subset, so one-attack observability is proven exhaustively')
    return 0


#: the shipped campaigns whose runs make ``spacecraft sweep sse-bias`` (rate gyros, angle channels)
SSE_BIAS_CAMPAIGNS = ('sse_bias_rates', 'sse_bias_angles')


def sweep_result_from_rows(rows: list[dict]):
    """The :class:`SSESweepResult` of campaign rows of ``secure_estimation.sse_bias`` (ok rows),
    its cases in order of first appearance, each case's magnitudes in campaign order."""
    from spacecraft_nodes.secure_estimation.core.sweep import SSEBiasSweepConfig, SweepCase, SweepRow

    cases: dict[tuple, list] = {}
    for r in rows:
        cases.setdefault((r['suite'], r['channel']), []).append(r)
    fields = ('sensor', 'unit', 'decoded_correct_fraction', 'decoded_correctly', 'angle_error_rms_deg',
              'rate_error_rms_deg_s', 'channel_error_rms', 'predicted_isolable')
    sweep_rows = tuple(SweepRow(suite=r['suite'], channel=r['channel'], magnitude=float(r['magnitude']),
                                **{k: r[k] for k in fields})
                       for group in cases.values() for r in group)
    config = SSEBiasSweepConfig(cases=tuple(SweepCase(s, c, tuple(float(r['magnitude']) for r in group))
                                            for (s, c), group in cases.items()))
    from spacecraft_nodes.secure_estimation.core.sweep import SSESweepResult

    return SSESweepResult(sweep_rows, config)


def cmd_sweep_sse_bias(args) -> int:
    """``spacecraft sweep sse-bias``: the campaigns :data:`SSE_BIAS_CAMPAIGNS` (archived in
    ``--out/<campaign>/``), then the table, the figure and the JSON of the deterministic sweep."""
    from spacecraft_nodes.campaign.cli import run_sweep_campaigns
    from spacecraft_nodes.secure_estimation.plots import plot_sweep_result

    out = Path(args.out)
    results = run_sweep_campaigns(SSE_BIAS_CAMPAIGNS, out, getattr(args, 'jobs', None))
    if isinstance(results, int):
        return results
    result = sweep_result_from_rows([r for res in results for r in res.rows])
    fig = plot_sweep_result(result, out / 'sse_bias_sweep.png')
    doc = {**result.to_dict(), 'figure': str(fig), 'json': str(out / 'sse_bias_sweep.json'),
           'campaigns': [str(res.table) for res in results]}
    (out / 'sse_bias_sweep.json').write_text(json.dumps(doc, indent=2))
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        print(result.table_text())
        print(f'\nfigure: {fig}\njson: {out / "sse_bias_sweep.json"}')
    return 0
