#!/usr/bin/env python3
"""Lockstep throughput of the attitude loop, three ways, in one run (ticks per second):

  (a) the pure core loop (spacecraft_nodes.core.loop.simulate_loop: numpy only),
  (b) the node graph in one process (EventsExecutor, the recorder writing the bag),
  (c) the node graph as separate processes (plant, network, controller + orchestrator).

Usage:  .venv/bin/python scripts/bench_graph.py [--duration-s 300] [--repeat 3]
Prints the median of the repeats and the ratios side by side.  Graph start-up (process launch,
discovery) is reported separately and not counted in the tick rate.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--duration-s', type=float, default=300.0, help='simulated seconds per run')
    parser.add_argument('--repeat', type=int, default=3)
    args = parser.parse_args()
    os.environ.setdefault('ROS_DOMAIN_ID', str(50 + os.getpid() % 40))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

    from spacecraft_nodes.core.loop import simulate_loop
    from spacecraft_nodes.run.orchestrator import run_scenario
    from spacecraft_nodes.scenario import load_scenario, node_parameters

    s = load_scenario('step_response', [f'duration_s={args.duration_s}', 'noise.enabled=true'])
    params = node_parameters(s)
    rates = {'core': [], 'in-process': [], 'multi-process': []}
    startup = {'in-process': [], 'multi-process': []}
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.repeat):
            t0 = time.perf_counter()
            simulate_loop(params['plant'], params['controller'], s.n_ticks, s.sample_time_s,
                          {0: np.deg2rad(s.events[0].attitude_deg)})
            rates['core'].append(s.n_ticks / (time.perf_counter() - t0))
            for mode in ('in-process', 'multi-process'):
                t0 = time.perf_counter()
                res = run_scenario(s, Path(tmp) / f'{mode}-{i}', in_process=(mode == 'in-process'),
                                   log=lambda m: None)
                total = time.perf_counter() - t0
                if not res.ok:
                    print(f'{mode} run failed: {res.error}', file=sys.stderr)
                    return 1
                rates[mode].append(res.ticks_per_s)
                startup[mode].append(total - res.wall_s)
    med = {k: statistics.median(v) for k, v in rates.items()}
    print(f'lockstep ticks per second, {s.n_ticks} ticks per run, median of {args.repeat} '
          f'(python {sys.version.split()[0]}, {os.cpu_count()} CPUs)')
    print(f"{'mode':<16}{'ticks/s':>12}{'vs core':>10}{'vs in-proc':>12}{'start-up s':>12}")
    for k in ('core', 'in-process', 'multi-process'):
        up = f"{statistics.median(startup[k]):.2f}" if k in startup else '-'
        print(f"{k:<16}{med[k]:>12.0f}{med[k] / med['core']:>10.4f}{med[k] / med['in-process']:>12.3f}{up:>12}")
    print(f"ratios: core/in-process = {med['core'] / med['in-process']:.1f}x, "
          f"in-process/multi-process = {med['in-process'] / med['multi-process']:.2f}x")
    return 0


if __name__ == '__main__':
    sys.exit(main())
