#!/usr/bin/env python3
"""How fast the orchestrator notices a dead node, and what the bag keeps (multi-process).

Kills each graph node in turn with SIGKILL mid-run and prints, per node: the time from the kill
to the orchestrator's detection, the exit code, the tick reached and the samples the closed bag
still holds.  Usage: .venv/bin/python scripts/bench_failure.py [--repeat 3]
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
from pathlib import Path


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--repeat', type=int, default=3)
    args = parser.parse_args()
    os.environ.setdefault('ROS_DOMAIN_ID', str(50 + os.getpid() % 40))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    from spacecraft_nodes.bag import read_bag
    from spacecraft_nodes.run.orchestrator import run_scenario, scenario_roles
    from spacecraft_nodes.scenario import load_scenario

    s = load_scenario('step_response', ['duration_s=600'])
    print(f"{'killed node':<14}{'detect median s':>16}{'detect max s':>14}{'exit':>6}{'ticks':>8}{'samples in bag':>16}")
    with tempfile.TemporaryDirectory() as tmp:
        for role in scenario_roles(s):
            delays, last = [], None
            for i in range(args.repeat):
                res = run_scenario(s, Path(tmp) / f'{role}-{i}', log=lambda m: None, kill_after_ticks={role: 200})
                delays.append(res.failure_detection_s)
                last = res, len(read_bag(res.bag_dir).get('/plant/state_truth'))
            res, n = last
            print(f'{role:<14}{statistics.median(delays):>16.3f}{max(delays):>14.3f}{res.exit_code:>6}{res.ticks:>8}{n:>16}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
