"""Run a campaign on Dask ``distributed``: every pending run in parallel, archived, resumable.

:func:`run_campaign` expands the campaign (:func:`~spacecraft_nodes.campaign.spec.expand`), checks
every run's scenario or parameters before starting any (bad input fails at once, with one line),
and submits the runs that are not yet complete in ``OUT/runs/<i>/`` to a Dask cluster: a
``LocalCluster`` of ``jobs`` single-threaded worker processes (default: one per core), or the
scheduler at ``scheduler`` (``tcp://HOST:PORT``), whose workers must have this package installed
and see ``OUT`` at the same path (a shared file system).  Each run is executed by
:func:`~spacecraft_nodes.campaign.archive.execute_run`; a failed run is recorded, listed in
``CampaignResult.failures`` and re-run with ``rerun=[i, ...]``.

Resume: a campaign that was killed is started again with the same ``OUT``; complete runs (their
``run.json`` exists) are kept, incomplete ones run again.  ``OUT/campaign.yaml`` records the
campaign; an ``OUT`` that holds a different one is refused.

The table ``OUT/results.csv`` has one row per run: ``run, seed, status, error``, the varied parameters, then the metrics.
"""
from __future__ import annotations

import contextlib
import csv
import json
import logging
import os
from dataclasses import dataclass, field
from pathlib import Path

from spacecraft_nodes.campaign.archive import check_run, execute_run, read_record
from spacecraft_nodes.campaign.spec import CampaignError, CampaignSpec, RunSpec, expand, load_campaign

__all__ = ['CampaignResult', 'run_campaign', 'collect_rows', 'write_table', 'parse_rerun',
           'spec_payload']


@dataclass
class CampaignResult:
    """What a campaign produced.

    Attributes
    ----------
    spec : CampaignSpec
    out_dir : Path
    rows : list of dict
        One per run, in index order: ``run, seed, status, error``, each parameter, each metric.
    executed : list of int
        The runs executed by this call (the others were complete already).
    table : Path
        ``out_dir/results.csv``.
    figures : list of Path
    """

    spec: CampaignSpec
    out_dir: Path
    rows: list[dict]
    executed: list[int] = field(default_factory=list)
    table: Path | None = None
    figures: list[Path] = field(default_factory=list)

    @property
    def failures(self) -> list[dict]:
        """The rows of the runs that failed (``run``, ``error``, ...)."""
        return [r for r in self.rows if r['status'] != 'ok']

    @property
    def ok(self) -> bool:
        return not self.failures


def spec_payload(spec: CampaignSpec) -> dict:
    """The campaign as plain data for a worker, its base resolved to where this process found it."""
    doc = spec.model_dump(mode='json', by_alias=True)
    if spec.runner != 'core':
        ref = spec.base_ref()
        doc['base'] = str(Path(ref).resolve()) if Path(ref).is_file() else ref
    return doc


def parse_rerun(text: str | None) -> list[int]:
    """``'17,42'`` -> ``[17, 42]`` (CampaignError naming the bad item)."""
    if not text:
        return []
    out = []
    for item in str(text).split(','):
        item = item.strip()
        if not item.isdigit():
            raise CampaignError(f'error: --rerun: expected run indices like 17,42, got {item!r}')
        out.append(int(item))
    return out


def _prepare_out_dir(spec: CampaignSpec, out: Path) -> None:
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / 'runs').mkdir(exist_ok=True)
    except OSError as exc:
        raise CampaignError(f'error: --out {out}: cannot create the directory ({exc.strerror or exc})') from None
    recorded = out / 'campaign.yaml'
    text = spec.to_yaml()
    if recorded.is_file():
        if recorded.read_text(encoding='utf-8') != text:
            raise CampaignError(f'error: --out {out}: holds the results of a different campaign '
                                f'(its campaign.yaml differs); choose another --out')
    else:
        recorded.write_text(text, encoding='utf-8')


def collect_rows(spec: CampaignSpec, out: Path, runs: list[RunSpec] | None = None) -> list[dict]:
    """One row per run from the archive (a run not yet complete has status ``pending``)."""
    runs = expand(spec) if runs is None else runs
    names = spec.param_names()
    rows = []
    for run in runs:
        rec = read_record(out / 'runs' / str(run.index)) or {}
        metrics = rec.get('metrics') or {}
        rows.append({'run': run.index, 'seed': run.seed, 'status': rec.get('status', 'pending'),
                     'error': rec.get('error', ''),
                     **{k: run.overrides.get(k) for k in names},
                     **{m: metrics.get(m) for m in spec.metrics}})
    return rows


def _cell(v):
    if v is None:
        return ''
    if isinstance(v, (dict, list)):
        return json.dumps(v)
    return v


def write_table(rows: list[dict], out: Path) -> Path:
    """``out/results.csv``, written whole or not at all (a temporary file replaced)."""
    path = out / 'results.csv'
    tmp = path.with_name('results.csv.tmp')
    columns = list(rows[0]) if rows else ['run', 'seed', 'status', 'error']
    with open(tmp, 'w', newline='', encoding='utf-8') as fh:
        writer = csv.DictWriter(fh, fieldnames=columns)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _cell(v) for k, v in row.items()})
    os.replace(tmp, path)
    return path


@contextlib.contextmanager
def _client(jobs: int | None, scheduler: str | None):
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            client = Client(scheduler, timeout='10s')
        except (OSError, TimeoutError) as exc:
            raise CampaignError(f'error: --scheduler {scheduler}: cannot reach it ({exc})') from None
        try:
            yield client
        finally:
            client.close()
        return
    n = jobs or os.cpu_count() or 1
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address='127.0.0.1:0',
                      scheduler_kwargs={'dashboard': False},
                      silence_logs=logging.ERROR, memory_limit=0) as cluster, Client(cluster) as client:
        yield client


def run_campaign(spec: CampaignSpec | str | Path, out_dir: str | Path, *, jobs: int | None = None,
                 scheduler: str | None = None, rerun=None, progress: bool = True,
                 figures: bool = True) -> CampaignResult:
    """Run every pending run of ``spec`` into ``out_dir`` (see the module docstring).

    Parameters
    ----------
    spec : CampaignSpec, or a campaign name or path
    out_dir : path
    jobs : int, optional
        Worker processes of the local cluster (default: one per core); ignored with ``scheduler``.
    scheduler : str, optional
        Address of a running Dask scheduler, ``tcp://HOST:PORT``.
    rerun : iterable of int or str, optional
        Indices of runs to execute again even though they are complete (``'17,42'`` or a list).
    progress : bool
        Show one tqdm bar on stderr.
    figures : bool
        Write the figures (mean over seeds with a 95 % confidence band) into ``out_dir/figures``.

    Raises
    ------
    CampaignError
        Bad campaign, scenario override, run index or out directory (nothing has run then).
    """
    spec = load_campaign(spec)
    out = Path(out_dir)
    if jobs is not None and jobs < 1:
        raise CampaignError(f'error: --jobs must be at least 1, got {jobs}')
    runs = expand(spec)
    rerun = parse_rerun(rerun) if isinstance(rerun, str) else sorted(set(rerun or ()))
    bad = [i for i in rerun if not 0 <= i < len(runs)]
    if bad:
        raise CampaignError(f'error: --rerun: no run {bad[0]} (the campaign has runs 0..{len(runs) - 1})')
    seen_points = set()
    for run in runs:                    # every point's scenario or parameters, before any run
        if run.point not in seen_points:
            seen_points.add(run.point)
            check_run(spec, run)
    _prepare_out_dir(spec, out)
    pending = [r for r in runs if r.index in rerun or read_record(out / 'runs' / str(r.index)) is None]
    if pending:
        _execute(spec, out, pending, jobs, scheduler, progress)
    rows = collect_rows(spec, out, runs)
    result = CampaignResult(spec, out, rows, [r.index for r in pending], write_table(rows, out))
    if figures and spec.metrics and rows:
        from spacecraft_nodes.campaign.figures import write_figures

        result.figures = write_figures(spec, rows, out / 'figures')
    failures = {r['run']: r['error'] for r in result.failures}
    (out / 'failures.json').write_text(json.dumps(failures, indent=2), encoding='utf-8')
    return result


def _execute(spec: CampaignSpec, out: Path, pending: list[RunSpec], jobs, scheduler, progress) -> None:
    from distributed import as_completed

    from spacecraft_nodes.progress import SweepProgress

    payload = spec_payload(spec)
    bar = SweepProgress(spec.name, len(pending), unit='run') if progress else contextlib.nullcontext()
    with _client(jobs, scheduler) as client, bar:
        futures = [client.submit(execute_run, payload, run.to_dict(), str((out / 'runs' / str(run.index)).resolve()),
                                 key=f'{spec.name}-run-{run.index}-{os.getpid()}-{id(pending)}', pure=False)
                   for run in pending]
        failed = 0
        for done, future in enumerate(as_completed(futures), start=1):
            record = future.result()
            failed += record['status'] != 'ok'
            if progress:
                bar(done, len(pending), f"run {record['index']} {record['status']}"
                    + (f', {failed} failed' if failed else ''))
