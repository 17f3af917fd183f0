"""``spacecraft sweep inertia``: robustness of the loop and of the UIO to inertia error.

The true inertia is ``I_true = (1 + delta) I_nom`` for ``delta`` in
:data:`~spacecraft_nodes.fault_diagnosis.core.robustness.SWEEP_DELTAS` (-60 % .. +60 %, 13 values); the controller
and the UIO keep ``I_nom``.  Each ``delta`` runs the pure-numpy loop of
:func:`spacecraft_nodes.fault_diagnosis.core.robustness.inertia_sweep` (the node graph reproduces that loop bit
for bit; tests/fault_diagnosis/test_graph.py runs one ``delta`` through the graph and gets
the same verdict): attitude hold until ``STEP_TIME_S``, then a ``STEP_DEG`` slew on all three
axes, fault-free, once without noise (settling, model error) and once with the default noise
(0.05 deg/s, 0.01 deg: the residual the detector sees).  Verdicts per ``delta``: the true closed
loop is stable (spectral radius < 1), every axis settles (+/-2 %), and the worst fault-free
residual - the detector's statistic ``min`` over ``confirm_samples`` consecutive ``|r|`` - stays
below ``mu`` (ratio < 1, no alarm).

The deltas run as the shipped campaign ``inertia`` (one run a delta, in parallel, archived in
``--out/inertia/runs/<i>/``; every delta with the campaign's seed 0).
Prints a table (or the JSON with ``--json``), shows a progress bar on stderr and writes
``inertia_sweep.png`` (left: pitch step responses per ``delta``; right: worst-case fault-free
residual / ``mu`` per ``delta``, with and without noise, against the threshold line) and
``inertia_sweep.json`` into ``--out``.  Exit code 0 when every verdict holds, 1 otherwise.
"""
from __future__ import annotations

import json
from pathlib import Path

__all__ = ['inertia', 'sweep_document', 'table_text', 'INERTIA_CAMPAIGN']


def sweep_document(result) -> dict:
    """JSON-ready result: per-delta rows, the thresholds and the verdicts."""
    import math

    from spacecraft_nodes.core.sensors import degree_unit

    rows = result.rows()
    for row in rows:
        if not math.isfinite(row['settling_time_s']):
            row['settling_time_s'] = None
    return {
        'sweep': 'inertia',
        'deltas_pct': [r['delta_pct'] for r in rows],
        'step_deg': result.config.step_deg,
        'step_time_s': result.config.step_time_s,
        'duration_s': result.config.duration_s,
        'thresholds': {n: math.degrees(m) for n, m in zip(result.channel_names, result.thresholds)},
        'threshold_units': {n: degree_unit(u)
                            for n, u in zip(result.channel_names, result.units)},
        'rows': rows,
        'all_stable': result.all_stable,
        'all_settled': result.all_settled,
        'worst_residual_over_mu': result.worst_ratio,
        'worst_residual_over_mu_noise_free': result.worst_ratio_noise_free,
        'residual_below_mu': result.worst_ratio < 1.0,
        'false_alarms': sum(r['false_alarms'] for r in rows),
    }


def table_text(doc: dict) -> str:
    lines = [f"{'delta_%':>8} {'rho':>8} {'stable':>6} {'settled':>7} {'overshoot_%':>11} "
             f"{'settling_s':>10} {'worst_r/mu':>10} {'(channel)':<12} {'noise-free':>10} {'alarms':>6} "
             f"{'eta_hat_pitch':>13}"]
    for r in doc['rows']:
        settle = 'never' if r['settling_time_s'] is None else f"{r['settling_time_s']:.1f}"
        lines.append(f"{r['delta_pct']:>+8.0f} {r['spectral_radius']:>8.5f} {str(r['stable']):>6} "
                     f"{str(r['settled']):>7} {r['overshoot_pct']:>11.2f} {settle:>10} "
                     f"{r['worst_residual_over_mu']:>10.3f} {r['worst_residual_channel']:<12} "
                     f"{r['worst_residual_over_mu_noise_free']:>10.3f} {r['false_alarms']:>6d} "
                     f"{r['eta_hat'][1]:>+13.3f}")
    ok = doc['all_stable'] and doc['all_settled'] and doc['residual_below_mu']
    lines.append(f"verdict: {'every delta' if doc['all_stable'] else 'NOT every delta'} stable, "
                 f"{'all' if doc['all_settled'] else 'NOT all'} settle, worst fault-free residual "
                 f"{doc['worst_residual_over_mu']:.3f} mu (noise-free {doc['worst_residual_over_mu_noise_free']:.3f} mu)"
                 f", {doc['false_alarms']} false alarm(s) -> {'PASS' if ok else 'FAIL'}")
    return '\n'.join(lines)


#: the shipped campaign whose runs make ``spacecraft sweep inertia`` (one run a delta)
INERTIA_CAMPAIGN = 'inertia'


def inertia(args) -> int:
    """``spacecraft sweep inertia [--out DIR] [--json] [--jobs N]``: the campaign
    :data:`INERTIA_CAMPAIGN` (archived in ``--out/inertia/``), then the table, figure and JSON."""
    from spacecraft_nodes.campaign.cli import run_sweep_campaigns
    from spacecraft_nodes.campaign.experiments import inertia_result_from_documents, run_documents
    from spacecraft_nodes.fault_diagnosis.plots import plot_inertia_sweep

    out = Path(args.out)
    campaigns = run_sweep_campaigns([INERTIA_CAMPAIGN], out, getattr(args, 'jobs', None))
    if isinstance(campaigns, int):
        return campaigns
    campaign = campaigns[0]
    result = inertia_result_from_documents(run_documents(campaign))
    fig = plot_inertia_sweep(result, out / 'inertia_sweep.png')
    doc = {**sweep_document(result), 'figure': str(fig), 'json': str(out / 'inertia_sweep.json'),
           'campaign': str(campaign.table)}
    (out / 'inertia_sweep.json').write_text(json.dumps(doc, indent=2))
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        print(table_text(doc))
        print(f'figure: {fig}\njson: {out / "inertia_sweep.json"}')
    return 0 if doc['all_stable'] and doc['all_settled'] and doc['residual_below_mu'] else 1
