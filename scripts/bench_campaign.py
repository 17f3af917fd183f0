#!/usr/bin/env python3
"""Campaign speed-up with workers, and a two-worker "cluster" on localhost giving the same results.

Runs one small campaign three times into fresh directories: on a local cluster of 1 worker, of 2
workers, and on a "cluster" whose scheduler and two workers are separate processes started here
(``dask scheduler`` / ``dask worker`` on 127.0.0.1), reached with ``--scheduler tcp://...`` as a
real cluster would be.  Prints the wall time of each, the speed-up ratios, and whether the three
result tables agree (every metric of every run, to 1e-12 relative).

The default campaign is core runs of the secure-estimation bias point (CPU-bound numpy);
``--graph`` uses in-process graph runs of a short scenario instead (a child process per run).
Usage: .venv/bin/python scripts/bench_campaign.py [--runs 8] [--graph]
"""
from __future__ import annotations

import argparse
import math
import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CORE = """
name: bench_core
base: secure_estimation.sse_bias
runner: core
vary:
  grid: {{magnitude: {magnitudes}}}
  list: [{{suite: six, channel: gyro_q}}]
metrics: [decoded_correct_fraction, angle_error_rms_deg, channel_error_rms]
"""

GRAPH = """
name: bench_graph
base: step_response
runner: in-process
seeds: {{first: 1, count: {runs}}}
vary:
  list: [{{duration_s: 20.0, noise.enabled: true}}]
metrics: [control.roll.overshoot_pct, control.pitch.peak_deg]
"""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def _wait_for_workers(address: str, n: int, timeout_s: float = 60.0) -> None:
    from distributed import Client

    with Client(address, timeout='30s') as client:
        client.wait_for_workers(n, timeout=timeout_s)


def _same(rows_a, rows_b, metrics) -> float:
    """Largest relative difference of any metric between two tables (inf if the shapes differ)."""
    if len(rows_a) != len(rows_b):
        return math.inf
    worst = 0.0
    for a, b in zip(rows_a, rows_b):
        if a['status'] != b['status'] or a['seed'] != b['seed']:
            return math.inf
        for m in metrics:
            x, y = a[m], b[m]
            if x is None or y is None:
                if x is not y:
                    return math.inf
                continue
            worst = max(worst, abs(x - y) / max(abs(x), abs(y), 1e-300))
    return worst


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--runs', type=int, default=8, help='runs in the campaign (default 8)')
    parser.add_argument('--graph', action='store_true', help='graph runs instead of core runs')
    args = parser.parse_args()
    from spacecraft_nodes.campaign import load_campaign, run_campaign

    with tempfile.TemporaryDirectory(prefix='bench_campaign_') as tmp:
        tmp = Path(tmp)
        text = (GRAPH.format(runs=args.runs) if args.graph else
                CORE.format(magnitudes=[round(0.05 * (k + 1), 3) for k in range(args.runs)]))
        (tmp / 'bench.yaml').write_text(text)
        spec = load_campaign(tmp / 'bench.yaml')
        walls, tables = {}, {}
        for label, kw in (('1 worker', {'jobs': 1}), ('2 workers', {'jobs': 2})):
            t0 = time.perf_counter()
            result = run_campaign(spec, tmp / label.replace(' ', '_'), progress=False, figures=False, **kw)
            walls[label], tables[label] = time.perf_counter() - t0, result.rows
        port = _free_port()
        address = f'tcp://127.0.0.1:{port}'
        procs = [subprocess.Popen([sys.executable, '-m', 'distributed.cli.dask_scheduler', '--host', '127.0.0.1',
                                   '--port', str(port), '--no-dashboard'],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
        try:
            for _ in range(2):
                procs.append(subprocess.Popen([sys.executable, '-m', 'distributed.cli.dask_worker', address,
                                               '--nworkers', '1', '--nthreads', '1', '--no-dashboard',
                                               '--memory-limit', '0'],
                                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                              env={**os.environ}))
            _wait_for_workers(address, 2)
            t0 = time.perf_counter()
            result = run_campaign(spec, tmp / 'cluster', scheduler=address, progress=False, figures=False)
            walls['2-worker cluster'], tables['2-worker cluster'] = time.perf_counter() - t0, result.rows
        finally:
            for p in reversed(procs):
                p.terminate()
            for p in procs:
                try:
                    p.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    p.kill()
    kind = 'graph (in-process, a child process per run)' if args.graph else 'core (numpy)'
    print(f'campaign: {len(tables["1 worker"])} {kind} runs on {os.cpu_count()} cores '
          f'(load average {os.getloadavg()[0]:.1f} at the end)')
    print(f"{'':<18}{'wall_s':>9}{'speed-up vs 1 worker':>22}{'ok runs':>9}")
    for label, wall in walls.items():
        ok = sum(r['status'] == 'ok' for r in tables[label])
        print(f'{label:<18}{wall:>9.1f}{walls["1 worker"] / wall:>22.2f}{ok:>9}')
    ref = tables['1 worker']
    for label in ('2 workers', '2-worker cluster'):
        diff = _same(ref, tables[label], spec.metrics)
        verdict = 'identical' if diff == 0 else ('agree' if diff <= 1e-12 else 'DIFFER')
        print(f'{label} vs 1 worker: largest relative metric difference {diff:.1e} -> {verdict}')
    return 0 if all(_same(ref, tables[k], spec.metrics) <= 1e-12 for k in tables) else 1


if __name__ == '__main__':
    sys.exit(main())
