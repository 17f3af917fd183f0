"""``spacecraft sweep loss``: how detection degrades as the radio link loses samples.

Each point is a full run of the node graph (in-process, lockstep, so every point is exact and
reproducible) with the uplink losing a fraction ``p`` of the sensor samples, either independently
(i.i.d.) or in bursts (Gilbert–Elliott with a mean burst of ``BURST_MEAN_SAMPLES`` samples and the
same mean loss rate), scored by ``spacecraft analyze`` on the bag:

* ``sse_rate_gyro_attack`` (the secure estimator listens after the link): share of post-attack
  samples decoded correctly, isolation delay, angle error of the secure estimate;
* ``uio_pitch_gyro_bias`` (the UIO runs on board, on the plant side of the link): detection delay,
  reconstruction RMSE over the noise floor, false alarms — the control loop degrades through the
  lossy link, the onboard diagnosis should not.

The points are the shipped campaigns ``loss_sse`` and ``loss_uio`` (run in parallel, each run
archived in ``--out/<campaign>/runs/<i>/`` with its console output in ``log.txt``).  Prints a table
(or JSON with ``--json``), a progress bar on stderr, and writes ``loss_sweep.png`` and
``loss_sweep.json`` into ``--out``.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

__all__ = ['LOSS_RATES', 'BURST_MEAN_SAMPLES', 'CAMPAIGNS', 'link_overrides', 'point_of', 'row_of',
           'run_loss_sweep', 'loss']

LOSS_RATES = (0.0, 0.1, 0.2, 0.3, 0.5)
BURST_MEAN_SAMPLES = 5.0
SCENARIOS = ('sse_rate_gyro_attack', 'uio_pitch_gyro_bias')


def link_overrides(p: float, bursty: bool) -> list[str]:
    """Scenario overrides for an uplink losing a fraction ``p`` of the samples."""
    if p == 0.0:
        return []
    if not bursty:
        return [f'link.uplink.drop_probability={p}']
    # Gilbert–Elliott, loss only in Bad: mean burst 1/p_bg, stationary loss p_gb/(p_gb+p_bg) = p
    p_bg = 1.0 / BURST_MEAN_SAMPLES
    p_gb = p * p_bg / (1.0 - p)
    return ['link.uplink.drop_probability=0.0', f'link.uplink.p_good_to_bad={p_gb}',
            f'link.uplink.p_bad_to_good={p_bg}', 'link.uplink.loss_bad=1.0']


def _metrics(name: str, doc: dict) -> dict:
    if name.startswith('sse'):
        se = doc.get('secure_estimation') or {}
        err = (se.get('state_error_rms') or {}).get('angles_deg')
        return {'decoded_correct_fraction': se.get('decoded_correct_fraction'),
                'isolation_delay_s': se.get('isolation_delay_s'),
                'angle_error_rms_deg': err}
    fd = doc.get('fault_diagnosis') or {}
    ch = (fd.get('channels') or {}).get('gyro_q') or {}
    return {'detection_delay_s': ch.get('detection_delay_s'),
            'rmse_over_noise_sigma': ch.get('rmse_over_noise_sigma'),
            'false_alarms': fd.get('false_alarms')}


#: the shipped campaign of each scenario of the sweep
CAMPAIGNS = {'sse_rate_gyro_attack': 'loss_sse', 'uio_pitch_gyro_bias': 'loss_uio'}


def point_of(overrides: dict) -> tuple[float, bool]:
    """``(mean loss rate, bursty)`` of a point's uplink overrides (inverse of :func:`link_overrides`)."""
    p_gb = float(overrides.get('link.uplink.p_good_to_bad', 0.0))
    if p_gb > 0:
        p_bg = float(overrides['link.uplink.p_bad_to_good'])
        return round(p_gb / (p_gb + p_bg), 9), True
    return float(overrides.get('link.uplink.drop_probability', 0.0)), False


def row_of(name: str, campaign_row: dict) -> dict:
    """The sweep's row (scenario, loss, bursty, delivered fraction, the layer's metrics) of one
    campaign row."""
    keys = [k for k in campaign_row if k.startswith('link.uplink.')]
    loss, bursty = point_of({k: campaign_row[k] for k in keys if campaign_row[k] is not None})
    sent = campaign_row.get('messages./plant/measurement') or 0
    got = campaign_row.get('messages./controller/measurement') or 0
    doc = {'messages': {}}
    for path, value in campaign_row.items():        # the metric columns back into a document
        node = doc
        parts = path.split('.')
        if parts[0] in ('secure_estimation', 'fault_diagnosis'):
            for part in parts[:-1]:
                node = node.setdefault(part, {})
            node[parts[-1]] = value
    return {'scenario': name, 'loss': loss, 'bursty': bursty,
            'delivered_fraction': got / max(sent, 1), **_metrics(name, doc)}


def run_loss_sweep(out_dir, scenarios=SCENARIOS, jobs=None, progress: bool = True) -> list[dict]:
    """Run the campaign of each scenario (:data:`CAMPAIGNS`) into ``out_dir/<campaign>/`` and
    return the sweep's rows; a failed run raises RuntimeError naming it."""
    from spacecraft_nodes.campaign import run_campaign

    rows = []
    for name in scenarios:
        result = run_campaign(CAMPAIGNS[name], Path(out_dir) / CAMPAIGNS[name], jobs=jobs,
                              progress=progress, figures=False)
        if result.failures:
            r = result.failures[0]
            raise RuntimeError(f"{name}: run {r['run']} failed: {r['error']}")
        rows.extend(row_of(name, r) for r in result.rows)
    return rows


def _fmt(v, spec):
    return 'n/a' if v is None else format(v, spec)


def _table(rows) -> str:
    lines = []
    for name in dict.fromkeys(r['scenario'] for r in rows):
        sub = [r for r in rows if r['scenario'] == name]
        keys = [k for k in sub[0] if k not in ('scenario', 'loss', 'bursty')]
        lines.append(f'{name}')
        lines.append(f"  {'loss':>5} {'kind':>7} " + ' '.join(f'{k:>26}' for k in keys))
        for r in sub:
            kind = 'bursty' if r['bursty'] else 'iid'
            lines.append(f"  {r['loss']:>5.2f} {kind:>7} " + ' '.join(
                f"{_fmt(r[k], '.4f') if not isinstance(r[k], int) or isinstance(r[k], bool) else r[k]:>26}" for k in keys))
    return '\n'.join(lines)


def _figure(rows, path: Path) -> None:
    import matplotlib.pyplot as plt

    from spacecraft_nodes.plot_style import save_figure

    panels = [('sse_rate_gyro_attack', 'decoded_correct_fraction', 'SSE: decoded correctly',
               'share of attack samples decoded correctly'),
              ('sse_rate_gyro_attack', 'angle_error_rms_deg', 'SSE: angle error RMS',
               'angle error RMS (deg)'),
              ('uio_pitch_gyro_bias', 'detection_delay_s', 'UIO (on board): detection delay',
               'detection delay (s)')]
    fig, axes = plt.subplots(1, len(panels), figsize=(13, 3.8))
    for ax, (name, key, title, ylabel) in zip(axes, panels):
        ax.set_ylabel(ylabel)
        for bursty, style in ((False, 'o-'), (True, 's--')):
            pts = [(r['loss'], r[key]) for r in rows if r['scenario'] == name
                   and (r['bursty'] == bursty or r['loss'] == 0.0) and r[key] is not None]
            if pts:
                xs, ys = zip(*sorted(pts))
                ax.plot(xs, ys, style, label='bursty (Gilbert–Elliott)' if bursty else 'i.i.d.')
        ax.set_title(title, fontsize=9)
        ax.set_xlabel('uplink loss rate')
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path)


def loss(args) -> int:
    """CLI entry (``spacecraft sweep loss``): the campaigns ``loss_sse`` and ``loss_uio``."""
    from spacecraft_nodes.campaign.spec import CampaignError

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    try:
        rows = run_loss_sweep(out, jobs=getattr(args, 'jobs', None))
    except CampaignError as exc:
        print(str(exc), file=sys.stderr)
        return 2
    except RuntimeError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 1
    (out / 'loss_sweep.json').write_text(json.dumps(rows, indent=2))
    _figure(rows, out / 'loss_sweep.png')
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        print(_table(rows))
        print(f'figure: {out / "loss_sweep.png"}  data: {out / "loss_sweep.json"}')
    return 0
