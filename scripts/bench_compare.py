#!/usr/bin/env python3
"""Graph CPU per tick of two source trees, measured at the same time (pairs of runs):

each round runs an in-process ``step_response`` (noise on) from tree A and from tree B at once,
each pinned to a CPU of its own with ``taskset`` (swapped every round), and takes the CPU time of
each run's tick loop.  On a machine whose speed drifts within minutes, the pair ratio B / A is
the steady figure; the two runs of a pair see the same machine.

Usage:  .venv/bin/python scripts/bench_compare.py TREE_A TREE_B [--rounds 6] [--duration-s 1000]
A tree is a checkout of this repository (``git worktree add /tmp/before <commit>``).
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys

# run in a child with PYTHONPATH set to a tree: CPU microseconds of the tick loop per tick
_ONE_RUN = '''
import os, sys, tempfile, time
from pathlib import Path
from spacecraft_nodes.run import orchestrator
from spacecraft_nodes.scenario import load_scenario
for key, value in orchestrator.graph_environment().items():
    os.environ.setdefault(key, value)
run_to_end, cpu = orchestrator._GraphRun.run_to_end, []
def timed(run):
    c0 = time.process_time()
    try:
        return run_to_end(run)
    finally:
        cpu.append(time.process_time() - c0)
orchestrator._GraphRun.run_to_end = timed
s = load_scenario('step_response', [f'duration_s={sys.argv[1]}', 'noise.enabled=true'])
with tempfile.TemporaryDirectory() as tmp:
    res = orchestrator.run_scenario(s, Path(tmp) / 'bag', in_process=True, log=lambda m: None)
if not res.ok:
    sys.exit(f'run failed: {res.error}')
print(cpu[0] / s.n_ticks * 1e6)
'''


def _start(tree: str, cpu: int, domain: int, duration_s: float) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=os.path.abspath(tree), ROS_DOMAIN_ID=str(domain))
    return subprocess.Popen(['taskset', '-c', str(cpu), sys.executable, '-c', _ONE_RUN, str(duration_s)],
                            env=env, cwd='/', stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('tree_a')
    parser.add_argument('tree_b')
    parser.add_argument('--rounds', type=int, default=6)
    parser.add_argument('--duration-s', type=float, default=1000.0, help='simulated seconds per run')
    args = parser.parse_args()
    if (os.cpu_count() or 1) < 2:
        print('error: needs two CPUs (one per tree)', file=sys.stderr)
        return 2
    base = 50 + os.getpid() % 30
    a_us, b_us = [], []
    for r in range(args.rounds):
        cpu_a, cpu_b = (0, 1) if r % 2 == 0 else (1, 0)
        pa = _start(args.tree_a, cpu_a, base + 2 * (r % 5), args.duration_s)
        pb = _start(args.tree_b, cpu_b, base + 2 * (r % 5) + 1, args.duration_s)
        (out_a, err_a), (out_b, err_b) = pa.communicate(), pb.communicate()
        if pa.returncode or pb.returncode:
            print(f'round {r + 1}: a run failed (exit {pa.returncode}, {pb.returncode}):\n'
                  f'{err_a[-2000:]}{err_b[-2000:]}', file=sys.stderr)
            return 1
        a_us.append(float(out_a.split()[-1]))
        b_us.append(float(out_b.split()[-1]))
        print(f'round {r + 1}: A {a_us[-1]:.1f} us, B {b_us[-1]:.1f} us, B/A {b_us[-1] / a_us[-1]:.3f}', flush=True)
    ratios = [b / a for a, b in zip(a_us, b_us)]
    print(f'graph CPU per tick, median of {args.rounds} pairs: A {statistics.median(a_us):.1f} us, '
          f'B {statistics.median(b_us):.1f} us; pair ratio B/A {statistics.median(ratios):.3f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
