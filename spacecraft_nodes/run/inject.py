"""``spacecraft inject``: publish one live command to a running graph and report its fate.

    spacecraft inject KIND ACTION NAME [--set field=value ...] [--spec JSON] [--timeout S] [--namespace NS]
    spacecraft inject --json '{"kind": "link", "action": "start", "name": "lossy", "spec": {...}}'

The command is validated here first (same rules as the driver: a bad one exits 2 without
touching ROS), then published on ``/sim/command``; the driver answers ``accepted`` (with the tick
it takes effect) or ``rejected`` (with the reason), and the target node ``applied`` or
``failed``.  Exit codes: 0 applied (or accepted, with ``--no-wait-applied``), 1 rejected/failed,
2 invalid command, 3 no running graph heard within ``--timeout`` or no final answer within
``--timeout`` of sending.  ``--namespace sc1`` reaches the graph started with
``spacecraft run ... --namespace sc1`` (its ``/sc1/sim/command``; graph/contract.py).
"""
from __future__ import annotations

import json
import os
import sys
import time
import uuid

from spacecraft_nodes.graph.commands import KINDS, CommandError, parse_command
from spacecraft_nodes.scenario import ScenarioError, parse_value

__all__ = ['register', 'build_command', 'send_command']


def build_command(kind, action, name, spec_json=None, sets=(), command_id=None) -> str:
    spec = {}
    if spec_json:
        try:
            spec = json.loads(spec_json)
        except ValueError as exc:
            raise CommandError(f'--spec is not valid JSON ({exc})') from None
        except RecursionError:
            raise CommandError('--spec is nested too deeply') from None
        if not isinstance(spec, dict):
            raise CommandError('--spec must be a JSON object')
    for item in sets or ():
        if '=' not in item:
            raise CommandError(f'--set {item!r}: expected field=value')
        key, raw = item.split('=', 1)
        spec[key.strip()] = parse_value(raw)
    return json.dumps({'id': command_id or uuid.uuid4().hex[:8], 'kind': kind, 'action': action,
                       'name': name, 'spec': spec})


def _driver_hears(node, pub) -> bool:
    """The driver's reader of /sim/command is discovered and every discovered reader matched
    ours (the count, not the names, tells a match: the recorder reads the topic too)."""
    readers = node.get_subscriptions_info_by_topic('sim/command')   # in the node's namespace
    return ('sim_driver' in {i.node_name for i in readers}
            and pub.get_subscription_count() >= max(len(readers), 1))


def _shown(status: dict) -> str:
    """One answer as printed: ``t_s`` rounded to the nanosecond stamp it stands for (24.2)."""
    if isinstance(status.get('t_s'), float):
        status = {**status, 't_s': round(status['t_s'], 9)}
    return json.dumps(status)


def send_command(text: str, timeout_s: float = 10.0, wait_applied: bool = True, log=print,
                 namespace: str = '/') -> int:
    """Publish ``text`` on /sim/command (in ROS ``namespace``) and wait for the answers; return the
    exit code.

    Two waits of up to ``timeout_s`` each: for the driver to hear the command topic, then for
    the final answer after publishing.  The answers are published transient-local (the last
    100 of each node, ``msg_schemas/commands.yaml``), so an answer sent before this reader
    matched its writer is still delivered; one sent before this command (an older command's,
    replayed from that history) is told apart by its source timestamp and ignored.
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import String

    from spacecraft_nodes.graph.contract import load_contract
    from spacecraft_nodes.run.orchestrator import graph_environment

    for key, value in graph_environment().items():
        if key in ('FASTDDS_DEFAULT_PROFILES_FILE', 'ROS_AUTOMATIC_DISCOVERY_RANGE', 'RMW_IMPLEMENTATION'):
            os.environ.setdefault(key, value)
    cmd_id = json.loads(text).get('id')
    contract = load_contract()
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    answers: list[tuple[int, str]] = []   # (source timestamp in ns, JSON)
    try:
        node = rclpy.create_node('commander', context=ctx, namespace=namespace, enable_rosout=False)
        command, status = contract.topic('/sim/command'), contract.topic('/sim/command_status')
        pub = node.create_publisher(String, command.ros_name, command.qos.profile())
        node.create_subscription(String, status.ros_name,
                                 lambda m, info: answers.append((info['source_timestamp'], m.data)),
                                 contract.topic('/sim/command_status').qos.profile())
        ex = SingleThreadedExecutor(context=ctx)   # (the EventsExecutor gives no message info)
        ex.add_node(node)
        deadline = time.monotonic() + timeout_s
        while not _driver_hears(node, pub) and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        if not _driver_hears(node, pub):
            if pub.get_subscription_count() == 0:
                where = '' if namespace == '/' else f' in namespace {namespace}'
                log(f'error: no running graph heard on ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "0")}{where} '
                    f'within {timeout_s:g} s (start one with `spacecraft run ... --realtime 1.0 --expose`)',
                    file=sys.stderr)
                return 3
            # a reader that never matches (e.g. one with an incompatible QoS) is not the driver's:
            # send anyway, the driver's answer tells whether it heard
        sent_ns = time.time_ns()        # the answers' source timestamps are the same wall clock
        pub.publish(String(data=text))
        final = {'applied': 0, 'failed': 1, 'rejected': 1}
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
            while answers:
                stamp_ns, data = answers.pop(0)
                status = json.loads(data)
                if status.get('id') != cmd_id or stamp_ns < sent_ns:
                    continue
                log(_shown(status))
                if status['status'] in final or (status['status'] == 'accepted' and not wait_applied):
                    return final.get(status['status'], 0)
        log(f'error: no final answer for command {cmd_id} within {timeout_s:g} s of sending it',
            file=sys.stderr)
        return 3
    finally:
        rclpy.try_shutdown(context=ctx)


def cmd_inject(args) -> int:
    from spacecraft_nodes.graph.contract import ContractError, validate_namespace

    try:
        namespace = validate_namespace(args.namespace)
    except ContractError as exc:
        print(f'error: --namespace: {exc}', file=sys.stderr)
        return 2
    try:
        if args.json:
            text = args.json
        else:
            if not (args.kind and args.action and args.name):
                raise CommandError('give KIND ACTION NAME, or --json')
            text = build_command(args.kind, args.action, args.name, args.spec, args.set, args.id)
        parse_command(text)
    except CommandError as exc:
        print(f'command error: {exc}', file=sys.stderr)
        return 2
    except (RecursionError, ScenarioError) as exc:
        print(f'command error: {exc if isinstance(exc, ScenarioError) else "the command is nested too deeply"}',
              file=sys.stderr)
        return 2
    return send_command(text, args.timeout, not args.no_wait_applied,
                        log=lambda m, file=sys.stdout: print(m, file=file, flush=True), namespace=namespace)


def register(subparsers) -> None:
    kinds = '; '.join(f'{k} ({v.target}): {v.description}' for k, v in sorted(KINDS.items()))
    p = subparsers.add_parser('inject', help='send a live fault/attack/link command to a running graph',
                              description=__doc__.split('\n\n')[0] + '  Kinds: ' + kinds)
    p.add_argument('kind', nargs='?', help='what to inject: ' + ', '.join(sorted(KINDS)))
    p.add_argument('action', nargs='?', choices=['start', 'change', 'stop'])
    p.add_argument('name', nargs='?', help='label of the injected item (to change or stop it later)')
    p.add_argument('--set', action='append', default=[], metavar='FIELD=VALUE', help='a spec field (repeatable)')
    p.add_argument('--spec', metavar='JSON', help='the whole spec as a JSON object')
    p.add_argument('--json', metavar='JSON', help='the whole command envelope as JSON')
    p.add_argument('--id', help='command id (default: random)')
    p.add_argument('--timeout', type=float, default=10.0, help='seconds to wait for the graph, and again for the answers (10)')
    p.add_argument('--namespace', default='/', metavar='NS',
                   help='ROS namespace of the graph (spacecraft run --namespace NS; default /)')
    p.add_argument('--no-wait-applied', action='store_true', help='return once the driver accepted it')
    p.set_defaults(func=cmd_inject)
