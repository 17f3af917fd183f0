"""``spacecraft report [--out DIR] [--quick] [--graph] [--jobs N] [--scheduler tcp://H:P]``.

Measures every entry of the source report's table and writes ``DIR/report.md`` (with
``DIR/figures/*.png``) and ``DIR/report.json``.  ``--quick`` shortens horizons and thins seeds
and swept values (minutes instead of tens of minutes); ``--graph`` also runs the report campaign
as node graphs.  Exit codes: 0 written (whatever the verdicts), 2 bad input.
"""
from __future__ import annotations

import sys
from pathlib import Path

__all__ = ['register', 'cmd_report']


def register(subparsers) -> None:
    rp = subparsers.add_parser(
        'report', help='reproduce the source report: every number and figure beside the '
                       'measured one, with a verdict (report.md + figures/ + report.json)')
    rp.add_argument('--out', default='report', metavar='DIR',
                    help='output directory (default report/)')
    rp.add_argument('--quick', action='store_true',
                    help='short horizons, two seeds, fewer swept values (for tests)')
    rp.add_argument('--graph', action='store_true',
                    help='also run the report campaign (campaigns/report.yaml) as node graphs')
    rp.add_argument('--jobs', type=int, metavar='N', help='campaign workers (with --graph)')
    rp.add_argument('--scheduler', metavar='tcp://HOST:PORT',
                    help='Dask scheduler for the campaign (with --graph)')
    rp.set_defaults(func=cmd_report)


def cmd_report(args) -> int:
    from spacecraft_nodes.progress import SweepProgress
    from spacecraft_nodes.report.reference import load_reference
    from spacecraft_nodes.report.writer import build_report, write_report

    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        print(f'error: --out {out}: cannot create the directory ({exc.strerror})', file=sys.stderr)
        return 2
    if args.jobs is not None and args.jobs < 1:
        print(f'error: --jobs must be >= 1, got {args.jobs}', file=sys.stderr)
        return 2
    items = load_reference()
    with SweepProgress('report', len(items), unit='item') as progress:
        rows = build_report(out, quick=args.quick, items=items,
                            progress=lambda i, n, name: progress(i, n, name))
    graph = None
    if args.graph:
        from spacecraft_nodes.report.graph_runs import run_graph_campaign

        graph = run_graph_campaign(out, jobs=args.jobs, scheduler=args.scheduler)
    path = write_report(rows, out, quick=args.quick, graph=graph)
    counts = {}
    for r in rows:
        counts[r.verdict.verdict] = counts.get(r.verdict.verdict, 0) + 1
    print(f"report: {path}  ({', '.join(f'{n} {k}' for k, n in counts.items())})")
    for r in rows:
        if r.verdict.verdict in ('differs', 'not measured'):
            print(f'  {r.verdict.verdict}: {r.item.id}: {r.item.shown()} vs {r.measured.shown}')
    return 0
