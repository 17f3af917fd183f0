"""The report campaign: the shipped scenarios behind the report's numbers, run as node graphs.

``spacecraft_nodes/campaigns/report.yaml`` names the runs (the campaign engine's format,
:mod:`spacecraft_nodes.campaign`); :func:`run_graph_campaign` runs it with
:func:`~spacecraft_nodes.campaign.run_campaign` into ``out_dir/campaign`` and returns its rows,
which :func:`graph_markdown` turns into the report's last table.  The numpy loops measured by
:mod:`.measure` are what these graphs reproduce sample for sample; the campaign shows it on the
graph itself.
"""
from __future__ import annotations

from pathlib import Path

__all__ = ['CAMPAIGN_NAME', 'run_graph_campaign', 'graph_markdown']

CAMPAIGN_NAME = 'report'


def run_graph_campaign(out_dir: str | Path, *, jobs: int | None = None,
                       scheduler: str | None = None) -> dict:
    """Run the report campaign; ``{'rows': [...], 'failures': [...], 'dir': ...}``.

    Without the campaign engine installed, ``{'error': ...}`` says so (the report is still
    written from the numpy loops).
    """
    try:
        from spacecraft_nodes.campaign import load_campaign, run_campaign
    except ImportError as exc:
        return {'error': f'the campaign engine is not available ({exc})'}
    spec = load_campaign(CAMPAIGN_NAME)
    out = Path(out_dir) / 'campaign'
    result = run_campaign(spec, out, jobs=jobs, scheduler=scheduler, progress=True)
    rows = [{k: (v if isinstance(v, (int, float, str, bool)) or v is None else str(v))
             for k, v in row.items()} for row in result.rows]
    return {'dir': str(out), 'rows': rows,
            'failures': [f"run {f['run']}: {f.get('error')}" for f in result.failures]}


def graph_markdown(graph: dict | None) -> list[str]:
    """The report's graph-run section (empty when the campaign was not run)."""
    if not graph:
        return []
    lines = ['', '## The same scenarios as node graphs (the report campaign)', '']
    if 'error' in graph:
        return lines + [f"Not run: {graph['error']}."]
    rows = graph['rows']
    lines.append(f"`spacecraft campaign {CAMPAIGN_NAME} --out {graph['dir']}` (the base scenario "
                 f"as the in-process node graph, one run per seed): {len(rows)} runs, "
                 f"{len(graph['failures'])} failed" + ''.join(f'; {f}' for f in graph['failures'])
                 + '.')
    if not rows:
        return lines
    keys = [k for k in rows[0] if k not in ('error',)]
    lines += ['', '| ' + ' | '.join(k.split('.')[-1] for k in keys) + ' |', '|' + '---|' * len(keys)]
    for row in rows:
        lines.append('| ' + ' | '.join('' if row.get(k) is None else
                                       (f'{row[k]:.4g}' if isinstance(row[k], float)
                                        else str(row[k])) for k in keys) + ' |')
    lines.append('')
    for k in keys:
        values = [row[k] for row in rows if isinstance(row.get(k), (int, float))
                  and not isinstance(row.get(k), bool) and k not in ('run', 'seed')]
        if values:
            lines.append(f'* `{k}`: mean {sum(values) / len(values):.4g}, range '
                         f'{min(values):.4g}..{max(values):.4g} over {len(values)} runs')
    return lines
