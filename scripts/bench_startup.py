#!/usr/bin/env python3
"""Cold starts of ``spacecraft run``: how long until the graph is ready, and the whole command.

Each start is a fresh ``spacecraft run SCENARIO`` process (default ``step_response``), in a ROS
domain of its own (``--domains``; each id is locked as the test suite locks its ids,
``/tmp/spacecraft_nodes_domain_<id>.lock``, and used by one start at a time), for each mode:

  multi-process           the default: node processes forked from the orchestrator
  multi-process spawned   the same with SPACECRAFT_NODES_START_METHOD=subprocess (each node its own
                          ``python -m`` process, as before the fork server): the comparison
  in-process              ``--in-process``

It prints, per mode, min / median / max over the starts of: graph ready (the orchestrator's own
"graph ready after X s", from the run's start to every node matched), the command end to end
(wall, from exec to exit: imports, start, the run, closing the bag, the analysis) and the CPU
seconds the command and every process it started used (``wait4`` resource usage).  Modes
alternate start by start, so that a change in the machine's load reaches them alike; on a busy
machine the spawned/forked ratio of the same run means more than the absolute figures.

Usage:  .venv/bin/python scripts/bench_startup.py [--starts 20] [--domains 70,71] [--modes ...]
"""
from __future__ import annotations

import argparse
import fcntl
import resource
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent
SPACECRAFT = Path(sys.executable).with_name('spacecraft')
MODES = {
    'multi-process': ([], {}),
    'multi-process spawned': ([], {'SPACECRAFT_NODES_START_METHOD': 'subprocess'}),
    'in-process': (['--in-process'], {}),
}
_READY = re.compile(r'graph ready after ([0-9.]+) s')


def _domains(text: str) -> list[int]:
    out = []
    for part in text.split(','):
        lo, _, hi = part.partition('-')
        out.extend(range(int(lo), int(hi or lo) + 1))
    return out


def _lock(domain: int):
    fh = open(f'/tmp/spacecraft_nodes_domain_{domain}.lock', 'w')
    fcntl.flock(fh, fcntl.LOCK_EX)   # waits if a test or another bench holds it
    return fh


def one_start(scenario: str, mode: str, domain: int, bag: Path, timeout_s: float) -> dict:
    """Run ``spacecraft run`` once; its graph-ready time, wall and CPU seconds, and exit code."""
    extra_args, extra_env = MODES[mode]
    env = {**os.environ, 'ROS_DOMAIN_ID': str(domain), 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
           **extra_env}
    cmd = [str(SPACECRAFT), 'run', scenario, '--bag', str(bag), *extra_args]
    with _lock(domain):
        t0 = time.monotonic()
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True, cwd=HERE)
        try:
            out, _ = proc.communicate(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, _ = proc.communicate()
        wall = time.monotonic() - t0
    # the command's own CPU and that of every process it waited for (its node processes)
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    ready = _READY.search(out)
    return {'code': proc.returncode, 'wall_s': wall, 'ready_s': float(ready.group(1)) if ready else float('nan'),
            'cpu_total_s': usage.ru_utime + usage.ru_stime, 'output': out}


def _stats(values) -> str:
    values = [v for v in values if v == v]
    if not values:
        return '     -      -      -'
    return f'{min(values):6.2f} {statistics.median(values):6.2f} {max(values):6.2f}'


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--starts', type=int, default=20, help='cold starts per mode')
    parser.add_argument('--scenario', default='step_response')
    parser.add_argument('--domains', default='70,71', help='ROS domain ids to use, e.g. 70,71 or 40-59')
    parser.add_argument('--modes', nargs='+', choices=tuple(MODES), default=list(MODES))
    parser.add_argument('--timeout-s', type=float, default=120.0, help='per start')
    args = parser.parse_args()
    domains = _domains(args.domains)
    results = {m: [] for m in args.modes}
    cpu_before = 0.0
    with tempfile.TemporaryDirectory(prefix='bench_startup_') as tmp:
        n = 0
        for i in range(args.starts):
            for mode in args.modes:
                bag = Path(tmp) / f'{mode.replace(" ", "_")}_{i}'
                r = one_start(args.scenario, mode, domains[n % len(domains)], bag, args.timeout_s)
                n += 1
                r['cpu_s'], cpu_before = r['cpu_total_s'] - cpu_before, r['cpu_total_s']
                results[mode].append(r)
                print(f'start {i + 1:2d} {mode:22s} ready {r["ready_s"]:5.2f} s  end to end {r["wall_s"]:5.2f} s  '
                      f'cpu {r["cpu_s"]:5.2f} s  exit {r["code"]}', flush=True)
                if r['code'] != 0:
                    print(r['output'][-2000:], file=sys.stderr)
    load = os.getloadavg()
    print(f'\n{args.starts} cold starts of `spacecraft run {args.scenario}` per mode; {os.cpu_count()} CPUs, '
          f'load average now {load[0]:.1f} {load[1]:.1f} {load[2]:.1f}')
    print(f'{"mode":24s} {"graph ready (s)":>20s}   {"end to end (s)":>20s}   {"CPU (s)":>20s}   failed')
    print(f'{"":24s} {"min    med    max":>20s}   {"min    med    max":>20s}   {"min    med    max":>20s}')
    for mode, rs in results.items():
        failed = sum(r['code'] != 0 for r in rs)
        print(f'{mode:24s} {_stats(r["ready_s"] for r in rs):>20s}   {_stats(r["wall_s"] for r in rs):>20s}   '
              f'{_stats(r["cpu_s"] for r in rs):>20s}   {failed}')
    if 'multi-process' in results and 'multi-process spawned' in results:
        med = {m: statistics.median(r['wall_s'] for r in results[m]) for m in ('multi-process', 'multi-process spawned')}
        rdy = {m: statistics.median(r['ready_s'] for r in results[m]) for m in ('multi-process', 'multi-process spawned')}
        print(f'forked / spawned (medians): graph ready {rdy["multi-process"] / rdy["multi-process spawned"]:.2f}, '
              f'end to end {med["multi-process"] / med["multi-process spawned"]:.2f}')
    return 0 if all(r['code'] == 0 for rs in results.values() for r in rs) else 1


if __name__ == '__main__':
    sys.exit(main())
