"""``spacecraft campaign FILE_OR_NAME [--out DIR] [--jobs N] [--scheduler tcp://H:P] [--rerun 17,42]``.

Runs a campaign (:mod:`spacecraft_nodes.campaign`) with one progress bar on stderr, then prints
where the table and figures are and lists the failed runs with their errors.  Started again with
the same ``--out``, it resumes: complete runs are kept.  ``spacecraft campaign --list`` prints the
shipped campaigns.  Exit codes: 0 every run succeeded, 1 some run failed, 2 bad input (one line on
stderr), 130 / 143 / 129 interrupted by SIGINT / SIGTERM / SIGHUP (the runs completed so far stay
archived; the same command resumes).
"""
from __future__ import annotations

import contextlib
import signal
import sys
from pathlib import Path

__all__ = ['register', 'cmd_campaign', 'print_summary', 'stop_signals']


@contextlib.contextmanager
def stop_signals(received: list):
    """SIGINT, SIGTERM and SIGHUP raise KeyboardInterrupt in the main thread while the campaign
    runs (so the cluster and its workers are shut down, never orphaned); the signal numbers
    received are appended to ``received``."""

    def stop(signum, _frame):
        received.append(signum)
        raise KeyboardInterrupt

    saved = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    try:
        yield received
    finally:
        for s, handler in saved.items():
            signal.signal(s, handler)


def register(subparsers) -> None:
    p = subparsers.add_parser(
        'campaign', help='run many runs of a scenario over seeds and parameters, in parallel (Dask)',
        description='Run a campaign file: a base scenario (or core experiment), the parameters to vary '
                    '(grid, list, random), the seeds and the metrics to keep; runs in parallel on a '
                    'Dask cluster, archived in OUT/runs/<i>/, tabled in OUT/results.csv.')
    p.add_argument('campaign', nargs='?', help='shipped campaign name (see --list) or a YAML path')
    p.add_argument('--out', metavar='DIR', help='output directory (default campaigns/<name>); '
                                                'the same DIR again resumes the campaign')
    p.add_argument('--jobs', type=int, metavar='N', help='worker processes of the local cluster '
                                                         '(default: one per core)')
    p.add_argument('--scheduler', metavar='tcp://HOST:PORT',
                   help='run on this Dask scheduler instead of a local cluster (workers need this '
                        'package and must see --out at the same path)')
    p.add_argument('--rerun', metavar='I,J,...', help='execute these runs again even if complete')
    p.add_argument('--no-figures', action='store_true', help='skip the figures')
    p.add_argument('--list', action='store_true', help='list the shipped campaigns and exit')
    p.set_defaults(func=cmd_campaign)


def run_sweep_campaigns(campaigns, out: Path, jobs: int | None):
    """Run the campaigns of a ``spacecraft sweep`` (names or specs) into ``out/<name>/``, no figures.

    Returns their results, or the sweep's exit code after one line per problem on stderr: 2 for a
    bad campaign or an ``out`` that cannot be created, 1 when a run failed."""
    from spacecraft_nodes.campaign import CampaignError, load_campaign, run_campaign

    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        print(f'error: --out {out}: cannot create the directory ({exc.strerror})', file=sys.stderr)
        return 2
    try:
        specs = [load_campaign(c) if isinstance(c, (str, Path)) else c for c in campaigns]
        results = [run_campaign(spec, out / spec.name, jobs=jobs, figures=False) for spec in specs]
    except CampaignError as exc:
        print(str(exc), file=sys.stderr)
        return 2
    failures = [f"FAILED {res.spec.name} run {r['run']}: {r['error']}" for res in results for r in res.failures]
    if failures:
        print('\n'.join(failures), file=sys.stderr)
        return 1
    return results


def print_summary(result, stream=None) -> None:
    stream = stream or sys.stdout
    rows = result.rows
    ok = sum(r['status'] == 'ok' for r in rows)
    print(f'[campaign] {result.spec.name}: {ok}/{len(rows)} runs ok '
          f'({len(result.executed)} executed now) -> {result.table}', file=stream)
    for fig in result.figures:
        print(f'figure: {fig}', file=stream)
    for r in result.failures:
        print(f"FAILED run {r['run']} (seed {r['seed']}): {r['error']}", file=stream)
    if result.failures:
        print(f"re-run them with --rerun {','.join(str(r['run']) for r in result.failures)}",
              file=stream)


def cmd_campaign(args) -> int:
    from spacecraft_nodes.campaign import CampaignError, load_campaign, run_campaign, shipped_campaigns
    from spacecraft_nodes.campaign.engine import parse_rerun

    if args.list:
        for name in shipped_campaigns():
            print(f'{name:<28} {load_campaign(name).description}')
        return 0
    if not args.campaign:
        print('error: name a campaign (a YAML path or a shipped name; --list shows them)', file=sys.stderr)
        return 2
    received: list[int] = []
    try:
        spec = load_campaign(args.campaign)
        rerun = parse_rerun(args.rerun)
        with stop_signals(received):
            result = run_campaign(spec, Path(args.out or Path('campaigns') / spec.name), jobs=args.jobs,
                                  scheduler=args.scheduler, rerun=rerun, figures=not args.no_figures)
    except CampaignError as exc:
        print(str(exc), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        signum = received[0] if received else signal.SIGINT
        print(f'[campaign] interrupted ({signal.Signals(signum).name}): the complete runs stay archived; '
              f'the same command resumes', file=sys.stderr)
        return {signal.SIGINT: 130, signal.SIGTERM: 143, signal.SIGHUP: 129}[signum]
    print_summary(result)
    return 0 if result.ok else 1
