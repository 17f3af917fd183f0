"""The spacecraft command: run scenarios as ROS 2 node graphs, inject, analyse, replay, sweep.

    spacecraft run SCENARIO [--set key=value ...] [--bag DIR] [--seed N] [--in-process] [--realtime X] [--expose] [--live]
                   [--hosts single|split|space|ground|link [--discovery MODE[=ADDRESSES]] [--secrets DIR]]
                   [--namespace NS]                (the whole graph in ROS namespace NS: /NS/plant/...)
    spacecraft run FORMATION [--bag DIR] [--seed N]   (members in-process; spacecraft_nodes/formations/*.yaml)
    spacecraft live [--port P]                     (Foxglove WebSocket bridge of an --expose graph)
    spacecraft demo {sse,encoding} [--port P]      (the report's two demos in the browser)
    spacecraft analyze BAG [--json] [--plots DIR] [--namespace NS]
    spacecraft bag recover BAG
    spacecraft scenarios
    spacecraft config [--write]                    (the shipped parameter files)
    spacecraft sweep NAME [--out DIR] [--json]     (NAME: see `spacecraft sweep --help`)
    spacecraft campaign FILE_OR_NAME [--out DIR] [--jobs N] [--scheduler tcp://H:P] [--rerun 17,42]
    spacecraft inject KIND ACTION NAME [--set field=value ...] [--namespace NS]   (a running graph)
    spacecraft replay BAG [--roles ...] [--set key=value ...]
    spacecraft observability --sensors {6,9,compact} [--attacks M] [--json]
    spacecraft compare BAG_A BAG_B [--json] [--plots DIR]
    spacecraft report [--out DIR] [--quick] [--graph]   (the source report, reproduced)
    spacecraft link --proxy TOPIC:=SOURCE [...]      (the link and attacker in any ROS 2 graph)

Layers add subcommands (``Layer.register_cli``) and sweeps (``Layer.sweeps``: ``run(args) -> int``
runs the sweep's shipped campaign(s) (:mod:`spacecraft_nodes.campaign`) into ``args.out``, then
prints a table and writes its figure there) in their ``layer.py``; :func:`sweeps` and
:func:`build_parser` read them.

Exit codes: 0 success, 1 a run failed (node died, stall), 2 bad input (one line on stderr naming
the field or file), 130 interrupted by Ctrl-C, 143 by SIGTERM, 129 by SIGHUP (in all three the
bag is closed and readable).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from spacecraft_nodes.errors import SpacecraftNodesError

__all__ = ['main', 'console_main', 'build_parser', 'sweeps']


def sweeps() -> dict:
    """Every sweep: name -> :class:`~spacecraft_nodes.layers.Sweep` (the layers', then the link's)."""
    from spacecraft_nodes.layers import Sweep, layers
    from spacecraft_nodes.run import link_sweep

    out = {name: sweep for layer in layers() for name, sweep in layer.sweeps.items()}
    out['loss'] = Sweep(link_sweep.loss, 'uplink loss rate (i.i.d. and bursty): how secure '
                        'estimation and fault detection degrade')
    return out


def _err(msg: str) -> int:
    print(msg, file=sys.stderr)
    return 2


LINK_READY_TIMEOUT_S = 600.0   # --hosts link waits this long for the other hosts' segments


def cmd_run(args) -> int:
    from spacecraft_nodes.analysis import analyze, format_text
    from spacecraft_nodes.run.orchestrator import BagDirError, prepare_bag_dir, run_scenario
    from spacecraft_nodes.run.pacing import check_realtime
    from spacecraft_nodes.scenario import ScenarioError, load_scenario

    from spacecraft_nodes.bag import default_bag_dir
    from spacecraft_nodes.core.sdls import KeyFileError, load_key_file
    from spacecraft_nodes.run import isolation
    from spacecraft_nodes.run import hosts as split_hosts
    from spacecraft_nodes.run.hosts import HostsError
    from spacecraft_nodes.run.isolation import IsolationError, private_graph
    from spacecraft_nodes.run.recorder import TopicSelection
    from spacecraft_nodes.graph.contract import ContractError, validate_namespace
    from spacecraft_nodes.run import formation

    if formation.formation_file(args.scenario) is not None:
        return formation.cmd_run_formation(args)
    try:
        namespace = validate_namespace(args.namespace)
        if namespace != '/' and (args.hosts != 'single' or args.live):
            raise ValueError('--namespace: not with --hosts or --live (they reach the default namespace only)')
    except ContractError as exc:
        return _err(f'error: --namespace: {exc}')
    except ValueError as exc:
        return _err(f'error: {exc}')
    try:
        scenario = load_scenario(args.scenario, args.set, args.seed)
        if scenario.link.security.enabled and scenario.link.security.key_file:
            try:
                load_key_file(scenario.link.security.key_file)
            except KeyFileError as exc:
                raise ScenarioError(f'scenario error: link.security.key_file: {exc}') from None
        check_realtime(args.realtime)
        if not 0.1 <= args.stall_timeout <= 3600:
            raise ValueError(f'--stall-timeout must be between 0.1 and 3600 s, got {args.stall_timeout!r}')
        hosts = split_hosts.from_arguments(scenario, args)      # None: one host
        # --topics may name a topic as the contract spells it or as it is named in the namespace
        from spacecraft_nodes.graph.contract import contract_name
        topics = tuple(contract_name(t, namespace) or t for t in args.topics) if args.topics else None
        selection = TopicSelection(topics, args.exclude)
        bag = prepare_bag_dir(Path(args.bag) if args.bag else default_bag_dir(
            scenario.name + ('' if args.hosts in ('single', 'split', 'link') else f'-{args.hosts}')
            + ('' if namespace == '/' else '-' + namespace.strip('/').replace('/', '-'))))
        secrets = split_hosts.shared_secrets(scenario, args, log=lambda m: print(m, file=sys.stderr))
        if args.hosts in ('space', 'ground'):
            return split_hosts.run_segment(scenario, hosts, secrets, bag / 'logs',
                                           lambda m: print(m, file=sys.stderr, flush=True))
    except (ScenarioError, BagDirError, HostsError) as exc:
        return _err(str(exc))
    except ValueError as exc:
        return _err(f'error: {exc}')
    observer = None
    if not 0 <= args.live_port <= 65535:
        return _err(f'error: --live-port must be 0..65535, got {args.live_port}')
    if args.live:   # its socket opens before the run moves into its private network
        from spacecraft_nodes.live.bridge import LiveBridge, LiveServerError, start_server

        try:
            server = start_server('127.0.0.1', args.live_port)
        except LiveServerError as exc:
            return _err(f'error: --live-port: {exc}')
        observer = LiveBridge(server)
        print(f'[spacecraft] live: Foxglove WebSocket on {server.url} (layouts in docs/foxglove/)',
              file=sys.stderr, flush=True)
    try:
        if args.hosts == 'link':   # the real network: the roster admits the run's own only
            graph = isolation.Isolation('exposed', int(os.environ.get('ROS_DOMAIN_ID', '0') or 0))
        elif hosts is not None:   # no fallback: the segments need namespaces
            try:
                isolation.enter_private_network()
            except IsolationError as exc:
                raise IsolationError(f'--hosts split needs network namespaces: {exc}') from None
            graph = isolation.Isolation('netns', int(os.environ.get('ROS_DOMAIN_ID', '0') or 0))
            print(f'[spacecraft] separate hosts: space, link and ground segments in network namespaces '
                  f'of their own, discovery {hosts.discovery}', file=sys.stderr)
        else:
            graph = private_graph(expose=args.expose)
    except IsolationError as exc:
        print(f'[spacecraft] FAILED: {exc}', file=sys.stderr)
        return 1
    if args.hosts != 'split':    # the split run said where its segments are
        print(f'[spacecraft] {graph.describe()}', file=sys.stderr)
    try:
        result = run_scenario(scenario, bag, in_process=args.in_process, realtime=args.realtime,
                              stall_timeout_s=args.stall_timeout,
                              ready_timeout_s=LINK_READY_TIMEOUT_S if args.hosts == 'link' else 30.0,
                              admit_only_run=graph.mode != 'netns' or hosts is not None, hosts=hosts,
                              secrets=secrets, observer=observer, selection=selection, namespace=namespace,
                              release_middleware=not args.process_ends)
    except BagDirError as exc:
        return _err(f'error: {exc}')
    except HostsError as exc:
        print(f'[spacecraft] FAILED: {exc}', file=sys.stderr)
        return 1
    finally:
        if observer is not None:
            observer.server.stop()
    if getattr(hosts, 'packet_counts', None):
        print(f'[spacecraft] packet link (forwarded, dropped frames per bridge port): '
              + ', '.join(f'{port} {c["forwarded"]}/{c["dropped"]}' for port, c in hosts.packet_counts.items()),
              file=sys.stderr)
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


def _open_bag(path, namespace=None):
    """Read the bag at ``path`` (the topics of ROS ``namespace``, default the bag's own),
    rebuilding it first if its recording was killed."""
    from spacecraft_nodes.bag import needs_recovery, read_bag, recover_bag

    if needs_recovery(path):
        print(f'[spacecraft] {recover_bag(path)}', file=sys.stderr)
    return read_bag(path, namespace=namespace)


def cmd_analyze(args) -> int:
    from spacecraft_nodes.analysis import analyze_run, format_text
    from spacecraft_nodes.bag import BagError, newest_bag, resolve_bag
    from spacecraft_nodes.run import formation

    if len(args.bag) == 1 and formation.is_formation_bag(args.bag[0]):
        return formation.cmd_analyze_formation(args)
    try:
        bags = [resolve_bag(b) for b in args.bag]
        bag = newest_bag(bags)
        if len(bags) > 1 or str(bag) != args.bag[0]:
            print(f'[spacecraft] analysing {bag}' + (f' (the newest of {len(bags)})' if len(bags) > 1 else ''),
                  file=sys.stderr)
        run = _open_bag(bag, args.namespace)
    except BagError as exc:
        return _err(f'error: {exc}')
    doc = analyze_run(run)
    if args.plots:
        from spacecraft_nodes.plots import write_plots

        try:
            Path(args.plots).mkdir(parents=True, exist_ok=True)
            doc['figures'] = [str(p) for p in write_plots(run, doc, args.plots)]
        except OSError as exc:
            return _err(f'error: --plots {args.plots}: cannot write the figures there ({exc.strerror or exc})')
    if args.json:
        print(json.dumps(doc, indent=2, sort_keys=False, allow_nan=False, default=str))
    else:
        print(format_text(doc))
        for fig in doc.get('figures', []):
            print(f'figure: {fig}')
    return 0


def cmd_bag_recover(args) -> int:
    from spacecraft_nodes.bag import BagError, needs_recovery, recover_bag

    if not Path(args.bag).is_dir():
        return _err(f'error: {args.bag}: no such bag directory')
    try:
        if not needs_recovery(args.bag) and not args.force:
            print(f'{args.bag}: the bag is complete; nothing to recover (--force rebuilds it anyway)')
            return 0
        print(recover_bag(args.bag))
    except BagError as exc:
        return _err(f'error: {exc}')
    return 0


def cmd_scenarios(_args) -> int:
    from spacecraft_nodes.run.formation import load_formation, shipped_formations
    from spacecraft_nodes.scenario import load_scenario, shipped_scenarios

    for name in shipped_scenarios():
        print(f'{name:<30} {load_scenario(name).description}')
    for name in shipped_formations():   # several spacecraft in one graph, each in its namespace
        f = load_formation(name)
        members = ', '.join(f'{m.name}: {m.scenario}' for m in f.members)
        print(f'{name:<30} formation ({members}): {f.description}')
    return 0


def cmd_sweep(args) -> int:
    known = sweeps()
    if args.name not in known:
        return _err(f'error: unknown sweep {args.name!r}; known: {", ".join(sorted(known))}')
    return known[args.name].run(args)


def cmd_config(args) -> int:
    from spacecraft_nodes.graph.node_config import stale_configs, write_configs

    if args.write:
        for path in write_configs():
            print(f'wrote {path}')
        return 0
    stale = stale_configs()
    for role in stale:
        print(f'config/{role}.yaml is out of date with the defaults (spacecraft config --write)',
              file=sys.stderr)
    return 1 if stale else 0


def build_parser() -> argparse.ArgumentParser:
    from spacecraft_nodes.campaign import cli as campaign_cli
    from spacecraft_nodes.layers import layers
    from spacecraft_nodes.live import cli as live_cli
    from spacecraft_nodes.report import cli as report_cli
    from spacecraft_nodes.proxy import cli as proxy_cli
    from spacecraft_nodes.run import attack_matrix, inject, replay
    from spacecraft_nodes.run.hosts import HOSTS_MODES

    known = sweeps()
    parser = argparse.ArgumentParser(prog='spacecraft', description=__doc__.split('\n\n')[0])
    sub = parser.add_subparsers(dest='command', required=True)

    run = sub.add_parser('run', help='run a scenario as a ROS 2 node graph and record a bag')
    run.add_argument('scenario', help='shipped scenario name (see `spacecraft scenarios`) or a YAML path')
    run.add_argument('--set', action='append', default=[], metavar='KEY=VALUE',
                     help='override a scenario field, dotted path (repeatable), e.g. link.uplink.delay_ticks=2')
    run.add_argument('--bag', help='output bag directory (default bags/<scenario>-<time to the microsecond>)')
    run.add_argument('--topics', nargs='+', metavar='TOPIC',
                     help='record only these topics (like ros2 bag record --topics); default: every '
                          'recorded topic and /rosout')
    run.add_argument('--exclude', metavar='REGEX',
                     help='leave out the topics matching REGEX (like ros2 bag record --exclude-regex), '
                          "e.g. '^/rosout$' or 'chua|residual'")
    run.add_argument('--seed', type=int, help='override the scenario seed')
    run.add_argument('--in-process', action='store_true', help='run every node in this process (one executor)')
    run.add_argument('--realtime', type=float, metavar='X',
                     help='pace simulation time at X times wall time (1.0 = real time; 0.001..10000)')
    run.add_argument('--expose', action='store_true',
                     help='run on the shared ROS_DOMAIN_ID of the host network (for `spacecraft inject`, '
                          'ros2 topic echo, Foxglove); default: a private graph (own network namespace, '
                          'or a ROS domain claimed for this run)')
    run.add_argument('--hosts', choices=HOSTS_MODES, default='single',
                     help='split: space segment (plant, on-board fault diagnosis), ground segment '
                          '(controller, estimators) and the network node each in a network namespace '
                          'of its own, the link the only path between them; space|ground|link: only '
                          'that segment, on this one of several real hosts (README "Separate hosts")')
    run.add_argument('--discovery', metavar='MODE[=ADDRESSES]',
                     help='how the segments find each other: multicast (default), static or server; on '
                          'real hosts static=IP[,IP...] (the other hosts) or server=HOST[:PORT] '
                          '(--hosts link with plain "server" runs the discovery server)')
    run.add_argument('--packet-loss', type=float, default=0.0, metavar='P',
                     help='--hosts split: drop each Ethernet frame on the veth pairs with probability P '
                          '(a userspace bridge; DDS retransmits, so this costs latency, not samples)')
    run.add_argument('--packet-delay-ms', type=float, default=0.0, metavar='D',
                     help='--hosts split: hold each frame on the veth pairs D ms')
    run.add_argument('--secrets', metavar='DIR',
                     help='real hosts: the run\'s shared secrets; --hosts link writes DIR (which must not '
                          'exist), the other hosts read a copy of it')
    run.add_argument('--stall-timeout', type=float, default=10.0, metavar='S',
                     help='end the run (exit 1) when the graph makes no progress for S seconds (default 10)')
    run.add_argument('--namespace', default='/', metavar='NS',
                     help='run the whole graph in ROS namespace NS (e.g. sc1: /sc1/plant/measurement, '
                          '/sc1/clock); graphs in other namespaces of the same ROS domain run beside it')
    run.add_argument('--live', action='store_true',
                     help='serve the run live over a Foxglove WebSocket on 127.0.0.1 (with --realtime 1.0)')
    run.add_argument('--live-port', type=int, default=8765, metavar='P',
                     help='port of the --live server (default 8765; 0 = any free port)')
    run.set_defaults(func=cmd_run)

    an = sub.add_parser('analyze', help='print the metrics of a recorded bag')
    an.add_argument('bag', nargs='+', help='rosbag2 directory written by `spacecraft run`, or a scenario '
                    'name (its newest bag in bags/); of several (a shell glob), the newest')
    an.add_argument('--json', action='store_true', help='print the analysis as JSON (schema in docs/analysis.md)')
    an.add_argument('--plots', metavar='DIR', help='write the figures into DIR')
    an.add_argument('--namespace', metavar='NS',
                    help="the ROS namespace whose topics to analyse (default: the bag's own)")
    an.set_defaults(func=cmd_analyze)

    bag = sub.add_parser('bag', help='bag maintenance: rebuild a bag whose recording was killed')
    bag_sub = bag.add_subparsers(dest='bag_command', required=True)
    rec = bag_sub.add_parser('recover', help='rebuild the MCAP index and metadata.yaml of a bag from what '
                                             'reached the disk (the damaged file is kept beside it)')
    rec.add_argument('bag', help='rosbag2 directory written by `spacecraft run`')
    rec.add_argument('--force', action='store_true', help='rebuild even a bag that looks complete')
    rec.set_defaults(func=cmd_bag_recover)

    sc = sub.add_parser('scenarios', help='list the shipped scenarios')
    sc.set_defaults(func=cmd_scenarios)

    cf = sub.add_parser('config', help='check (or --write) the shipped parameter files against the defaults')
    cf.add_argument('--write', action='store_true', help='regenerate spacecraft_nodes/config/<role>.yaml')
    cf.set_defaults(func=cmd_config)

    sw = sub.add_parser('sweep', help='run a parameter sweep: prints a table, writes a figure',
                        description='sweeps: ' + '; '.join(f'{k}: {v.description}' for k, v in known.items()))
    sw.add_argument('name', choices=sorted(known) or ['(none)'], help='which sweep')
    sw.add_argument('--out', default='sweeps', metavar='DIR', help='directory for the figure and JSON (default sweeps/)')
    sw.add_argument('--json', action='store_true', help='print the sweep result as JSON instead of a table')
    sw.add_argument('--jobs', type=int, metavar='N',
                    help='worker processes of the sweeps that run as campaigns (sse-bias, loss)')
    sw.set_defaults(func=cmd_sweep)

    campaign_cli.register(sub)
    inject.register(sub)
    replay.register(sub)
    proxy_cli.register(sub)
    attack_matrix.register(sub)
    live_cli.register(sub)
    report_cli.register(sub)
    for layer in layers():
        if layer.register_cli is not None:
            layer.register_cli(sub)
    return parser


def main(argv=None, *, process_ends: bool = False) -> int:
    """Run one ``spacecraft`` command; ``process_ends``: the process ends when it returns
    (:func:`console_main`), so a run may leave its middleware to the exit
    (:func:`~spacecraft_nodes.run.orchestrator.run_scenario`, ``release_middleware``)."""
    args = build_parser().parse_args(argv)
    args.process_ends = process_ends
    try:
        return args.func(args)
    except SpacecraftNodesError as exc:  # bad input found below the command's own checks
        return _err(f'error: {exc}')
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # e.g. `spacecraft analyze BAG | head`
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


def console_main() -> None:
    """The ``spacecraft`` command (and ``python -m spacecraft_nodes.cli``): :func:`main`, then
    the end of the process without the interpreter's teardown.

    When the command has returned, what it wrote is closed (the bag is closed and synced before
    the summary is printed); what is left is the exit handlers, which run here, and the output,
    which is flushed.  The process then ends with ``os._exit``: freeing every module and, after
    a run, the middleware's static state (Fast DDS's factories) added 0.2-0.3 s to each command
    on a 2-core machine, and nothing a caller can see.  While another thread is still alive
    (which the usual exit would wait for) the process ends the usual way."""
    code = main(process_ends=True)   # argparse's --help and usage errors raise SystemExit: the usual way
    import threading

    if threading.active_count() > 1:
        sys.exit(code)
    import atexit

    atexit._run_exitfuncs()   # what sys.exit would run: logging's flush, weakref finalizers
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):   # a closed pipe or stream: nothing left to deliver
            pass
    os._exit(0 if code is None else code if isinstance(code, int) else 1)   # as sys.exit reads it


if __name__ == '__main__':
    console_main()
