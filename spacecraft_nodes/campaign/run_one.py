"""``python -m spacecraft_nodes.campaign.run_one RUN_DIR --mode in-process|multi-process``.

The child process of one graph run of a campaign: it reads ``RUN_DIR/scenario.yaml``, gives the run
a private graph (:func:`~spacecraft_nodes.run.isolation.private_graph`: its own network namespace,
or a ROS domain claimed for this process's life), records ``RUN_DIR/bag``, writes the analysis
(``analyze.json``) and ``outcome.json`` (exit code, error, ticks, wall time), and exits with the
run's exit code.  Its console output is the run's ``log.txt``.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

__all__ = ['main']


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='python -m spacecraft_nodes.campaign.run_one')
    parser.add_argument('run_dir')
    parser.add_argument('--mode', choices=('in-process', 'multi-process'), default='in-process')
    args = parser.parse_args(argv)
    run_dir = Path(args.run_dir)

    from spacecraft_nodes.analysis import analyze
    from spacecraft_nodes.run.isolation import IsolationError, private_graph
    from spacecraft_nodes.run.orchestrator import run_scenario
    from spacecraft_nodes.scenario import load_scenario

    outcome = {'exit_code': 1, 'error': '', 'ticks': 0, 'n_ticks': 0, 'wall_s': 0.0}
    try:
        scenario = load_scenario(str(run_dir / 'scenario.yaml'))
        isolation = private_graph()
        print(f'[campaign] {isolation.describe()}', flush=True)
        result = run_scenario(scenario, run_dir / 'bag', in_process=args.mode == 'in-process',
                              admit_only_run=isolation.mode != 'netns',
                              log=lambda msg: print(msg, flush=True))
        outcome.update(exit_code=result.exit_code, error=result.error, ticks=result.ticks,
                       n_ticks=result.n_ticks, wall_s=result.wall_s)
        if result.ok:
            doc = analyze(result.bag_dir)
            (run_dir / 'analyze.json').write_text(
                json.dumps(doc, indent=2, allow_nan=False, default=str), encoding='utf-8')
    except IsolationError as exc:
        outcome['error'] = f'no private graph: {exc}'
    except Exception as exc:   # the campaign records it; the traceback goes to log.txt
        import traceback

        traceback.print_exc()
        outcome['error'] = ' '.join(f'{type(exc).__name__}: {exc}'.split())[:500]
        outcome['exit_code'] = 1
    (run_dir / 'outcome.json').write_text(json.dumps(outcome, indent=2), encoding='utf-8')
    return int(outcome['exit_code'])


if __name__ == '__main__':
    sys.exit(main())
