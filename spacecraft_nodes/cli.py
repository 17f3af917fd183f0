"""The spacecraft command: run scenarios as ROS 2 node graphs, inject, analyse, replay, sweep.

    spacecraft run SCENARIO [--set key=value ...] [--bag DIR] [--seed N] [--in-process] [--realtime X] [--expose]
    spacecraft analyze BAG [--json] [--plots DIR]
    spacecraft scenarios
    spacecraft sweep NAME [--out DIR] [--json]     (NAME: see `spacecraft sweep --help`)
    spacecraft inject KIND ACTION NAME [--set field=value ...]   (a running graph)
    spacecraft replay BAG [--roles ...] [--set key=value ...]
    spacecraft observability --sensors {6,9,compact} [--attacks M] [--json]
    spacecraft compare BAG_A BAG_B [--json] [--plots DIR]

Layers add subcommands through :data:`SUBCOMMANDS` (modules with ``register(subparsers)``) and
sweeps through :data:`SWEEPS` (``name -> "module:function"``, ``function(args) -> int``; the
function prints a table, shows progress on stderr and writes its figure into ``args.out``).

Exit codes: 0 success, 1 a run failed (node died, stall), 2 bad input (one line on stderr naming
the field or file), 130 interrupted by Ctrl-C (the bag is closed and readable).
"""
from __future__ import annotations

import argparse
import importlib
import json
import sys
import time
from pathlib import Path

__all__ = ['main', 'build_parser', 'SWEEPS', 'SUBCOMMANDS']

# sweep name -> ("module:function", one-line description)
SWEEPS: dict[str, tuple[str, str]] = {}
SWEEPS['sse-bias'] = ('spacecraft_nodes.secure_estimation.cli:cmd_sweep_sse_bias',
                      'deterministic sensor-bias sweep of the secure state estimator (six, nine, compact)')
# modules whose register(subparsers) adds subcommands
SUBCOMMANDS: list[str] = ['spacecraft_nodes.run.inject', 'spacecraft_nodes.run.replay', 'spacecraft_nodes.run.attack_matrix']
SUBCOMMANDS.append('spacecraft_nodes.secure_estimation.cli')
# issue 5: nonlinear encoding (sweeps_encoding.py, compare.py)
SWEEPS['epsilon'] = ('spacecraft_nodes.encoding.cli:epsilon',
                     'encoding depth eps: peak residual and detection delay of the Lemma-1 attack')
SWEEPS['attack-magnitude'] = ('spacecraft_nodes.encoding.cli:attack_magnitude',
                              'Lemma-1 attack magnitude r_a: peak attitude deviation, linear fit and R^2')
SUBCOMMANDS.append('spacecraft_nodes.encoding.compare')
# issue 3: fault diagnosis (sweeps_faults.py)
SWEEPS['inertia'] = ('spacecraft_nodes.fault_diagnosis.cli:inertia',
                     'true inertia (1+delta) I_nom, delta -60..+60 %: stability, settling, worst fault-free UIO residual vs mu')
# issue 6: the radio link (sweeps_link.py)
SWEEPS['loss'] = ('spacecraft_nodes.run.link_sweep:loss',
                  'uplink loss rate (i.i.d. and bursty): how secure estimation and fault detection degrade')


def _err(msg: str) -> int:
    print(msg, file=sys.stderr)
    return 2


def _default_bag(name: str) -> Path:
    return Path('bags') / f'{name}-{time.strftime("%Y%m%d-%H%M%S")}'


def cmd_run(args) -> int:
    from spacecraft_nodes.analysis import analyze, format_text
    from spacecraft_nodes.run.orchestrator import run_scenario
    from spacecraft_nodes.scenario import ScenarioError, load_scenario

    try:
        scenario = load_scenario(args.scenario, args.set, args.seed)
    except ScenarioError as exc:
        return _err(str(exc))
    if args.realtime is not None and not args.realtime > 0:
        return _err(f'--realtime must be > 0, got {args.realtime}')
    bag = Path(args.bag) if args.bag else _default_bag(scenario.name)
    if bag.exists():
        return _err(f'error: bag directory {bag} exists already; choose another --bag')
    if scenario.link.security.enabled and scenario.link.security.key_file:
        from spacecraft_nodes.core.sdls import KeyFileError, load_key_file
        try:
            load_key_file(scenario.link.security.key_file)
        except KeyFileError as exc:
            return _err(f'scenario error: link.security.key_file: {exc}')
    from spacecraft_nodes.run.isolation import IsolationError, private_graph
    try:
        isolation = private_graph(expose=args.expose)
    except IsolationError as exc:
        print(f'[spacecraft] FAILED: {exc}', file=sys.stderr)
        return 1
    print(f'[spacecraft] {isolation.describe()}', file=sys.stderr)
    result = run_scenario(scenario, bag, in_process=args.in_process, realtime=args.realtime,
                          admit_only_run=isolation.mode != 'netns')
    print(f'[spacecraft] {result.mode}: {result.ticks}/{result.n_ticks} ticks in {result.wall_s:.2f} s '
          f'({result.ticks_per_s:.0f} ticks/s), {sum(result.messages.values())} messages recorded')
    print(f'[spacecraft] bag: {bag}')
    if result.ticks > 0:
        try:
            print(format_text(analyze(bag)))
        except Exception as exc:  # the run's outcome matters more than the summary
            print(f'[spacecraft] could not summarise the bag: {exc}', file=sys.stderr)
    if result.exit_code:
        print(f'[spacecraft] FAILED: {result.error}', file=sys.stderr)
    return result.exit_code


def cmd_analyze(args) -> int:
    from spacecraft_nodes.analysis import analyze_run, format_text
    from spacecraft_nodes.bag import BagError, read_bag

    try:
        run = read_bag(args.bag)
    except BagError as exc:
        return _err(f'error: {exc}')
    doc = analyze_run(run)
    if args.plots:
        from spacecraft_nodes.plots import write_plots

        doc['figures'] = [str(p) for p in write_plots(run, doc, args.plots)]
    if args.json:
        print(json.dumps(doc, indent=2, sort_keys=False, allow_nan=False, default=str))
    else:
        print(format_text(doc))
        for fig in doc.get('figures', []):
            print(f'figure: {fig}')
    return 0


def cmd_scenarios(_args) -> int:
    from spacecraft_nodes.scenario import load_scenario, shipped_scenarios

    for name in shipped_scenarios():
        print(f'{name:<30} {load_scenario(name).description}')
    return 0


def cmd_sweep(args) -> int:
    if args.name not in SWEEPS:
        return _err(f'error: unknown sweep {args.name!r}; known: {", ".join(sorted(SWEEPS))}')
    module, func = SWEEPS[args.name][0].split(':')
    return getattr(importlib.import_module(module), func)(args)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='spacecraft', description=__doc__.split('\n\n')[0])
    sub = parser.add_subparsers(dest='command', required=True)

    run = sub.add_parser('run', help='run a scenario as a ROS 2 node graph and record a bag')
    run.add_argument('scenario', help='shipped scenario name (see `spacecraft scenarios`) or a YAML path')
    run.add_argument('--set', action='append', default=[], metavar='KEY=VALUE',
                     help='override a scenario field, dotted path (repeatable), e.g. link.uplink.delay_ticks=2')
    run.add_argument('--bag', help='output bag directory (default bags/<scenario>-<time>)')
    run.add_argument('--seed', type=int, help='override the scenario seed')
    run.add_argument('--in-process', action='store_true', help='run every node in this process (one executor)')
    run.add_argument('--expose', action='store_true',
                     help='run on the shared ROS_DOMAIN_ID of the host network (for `spacecraft inject`, '
                          'ros2 topic echo, Foxglove); default: a private graph (own network namespace, '
                          'or a ROS domain claimed for this run)')
    run.add_argument('--realtime', type=float, metavar='X',
                     help='pace simulation time at X times wall time (1.0 = real time)')
    run.set_defaults(func=cmd_run)

    an = sub.add_parser('analyze', help='print the metrics of a recorded bag')
    an.add_argument('bag', help='rosbag2 directory written by `spacecraft run`')
    an.add_argument('--json', action='store_true', help='print the analysis as JSON (schema in docs/analysis.md)')
    an.add_argument('--plots', metavar='DIR', help='write the figures into DIR')
    an.set_defaults(func=cmd_analyze)

    sc = sub.add_parser('scenarios', help='list the shipped scenarios')
    sc.set_defaults(func=cmd_scenarios)

    sw = sub.add_parser('sweep', help='run a parameter sweep: prints a table, writes a figure',
                        description='sweeps: ' + '; '.join(f'{k}: {v[1]}' for k, v in SWEEPS.items()))
    sw.add_argument('name', choices=sorted(SWEEPS) or ['(none)'], help='which sweep')
    sw.add_argument('--out', default='sweeps', metavar='DIR', help='directory for the figure and JSON (default sweeps/)')
    sw.add_argument('--json', action='store_true', help='print the sweep result as JSON instead of a table')
    sw.set_defaults(func=cmd_sweep)

    for module in SUBCOMMANDS:
        importlib.import_module(module).register(sub)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # e.g. `spacecraft analyze BAG | head`
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == '__main__':
    sys.exit(main())
