#!/usr/bin/env python3
"""Real-time factor of every shipped encoding scenario, unframed and framed, in one run.

For each scenario (``chua_sync``, ``encoding_no_attack``, ``stealthy_attack_encoded``,
``stealthy_attack_unencoded``, ``stealthy_roll_angle_encoded``) and each frame length (1, the
unframed link, and ``--frame-samples``, by default the 10 the scenarios ship with), it runs the
node graph in one process and as separate processes, as fast as the middleware allows, and
prints the real-time factor (simulated seconds per wall second of the tick loop; start-up not
counted), the CPU seconds the whole run cost per simulated second (this process and its node
processes, start-up included: steadier than the wall clock on a shared machine) and the
framed/unframed ratios measured in the same run.  On a machine shared with other work only the
ratios mean much.

Usage:  .venv/bin/python scripts/bench_encoding.py [--duration-s 2] [--frame-samples 10]
        [--scenarios NAME ...] [--modes in-process multi-process]
Run it in a ROS domain of its own (``ROS_DOMAIN_ID``; the orchestrator isolates each graph).
"""
from __future__ import annotations

import argparse
import resource
import sys
import tempfile
import time
from pathlib import Path

SCENARIOS = ('chua_sync', 'encoding_no_attack', 'stealthy_attack_encoded',
             'stealthy_attack_unencoded', 'stealthy_roll_angle_encoded')
MODES = ('in-process', 'multi-process')


def _cpu_s() -> float:
    """CPU seconds of this process and of its ended (waited-for) child processes."""
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + children.ru_utime + children.ru_stime


def realtime_factor(name: str, frame_samples: int, mode: str, duration_s: float | None,
                    out_dir: Path) -> tuple[float, float]:
    """Simulated seconds per wall second of one run's ticks, and CPU s per simulated s (NaN, NaN
    if the run failed)."""
    from spacecraft_nodes.run.orchestrator import run_scenario
    from spacecraft_nodes.scenario import load_scenario

    overrides = [f'link.frame_samples={frame_samples}']
    if duration_s is not None:
        overrides.append(f'duration_s={duration_s:g}')
    s = load_scenario(name, overrides)
    cpu0 = _cpu_s()
    res = run_scenario(s, out_dir / f'{name}-{frame_samples}-{mode}', in_process=(mode == 'in-process'),
                       log=lambda m: None)
    cpu = _cpu_s() - cpu0
    if not res.ok:
        print(f'  {name} F={frame_samples} {mode}: failed: {res.error}', file=sys.stderr)
        return float('nan'), float('nan')
    return s.duration_s / res.wall_s, cpu / s.duration_s


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--duration-s', type=float, default=None,
                    help="simulated seconds per run (default: each scenario's own)")
    ap.add_argument('--frame-samples', type=int, default=10, help='the framed run (default 10)')
    ap.add_argument('--scenarios', nargs='+', default=list(SCENARIOS), choices=SCENARIOS)
    ap.add_argument('--modes', nargs='+', default=list(MODES), choices=MODES)
    args = ap.parse_args(argv)
    frames = (1, args.frame_samples)
    rows = []
    with tempfile.TemporaryDirectory(prefix='bench_encoding_') as tmp:
        for name in args.scenarios:
            for mode in args.modes:
                (a, ca), (b, cb) = (realtime_factor(name, f, mode, args.duration_s, Path(tmp))
                                    for f in frames)
                rows.append((name, mode, a, b, ca, cb))
                print(f'{name:28s} {mode:13s} F=1 {a:6.3f}x  F={frames[1]} {b:6.3f}x  ratio '
                      f'{b / a:5.2f}   CPU s per sim s {ca:6.2f} / {cb:6.2f}', flush=True)
    print('\nreal-time factor (simulated s per wall s) and CPU s per simulated s, framed / '
          'unframed in the same run')
    print(f'| scenario | mode | F=1 | F={frames[1]} | ratio | CPU F=1 | CPU F={frames[1]} |\n'
          '| --- | --- | --- | --- | --- | --- | --- |')
    for name, mode, a, b, ca, cb in rows:
        print(f'| {name} | {mode} | {a:.3f}x | {b:.3f}x | {b / a:.2f} | {ca:.2f} | {cb:.2f} |')
    return 0


if __name__ == '__main__':
    sys.exit(main())
