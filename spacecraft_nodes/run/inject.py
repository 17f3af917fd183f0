"""``spacecraft inject``: publish one live command to a running graph and report its fate.

    spacecraft inject KIND ACTION NAME [--set field=value ...] [--spec JSON] [--timeout S]
    spacecraft inject --json '{"kind": "link", "action": "start", "name": "lossy", "spec": {...}}'

The command is validated here first (same rules as the driver: a bad one exits 2 without
touching ROS), then published on ``/sim/command``; the driver answers ``accepted`` (with the tick
it takes effect) or ``rejected`` (with the reason), and the target node ``applied`` or
``failed``.  Exit codes: 0 applied (or accepted, with ``--no-wait-applied``), 1 rejected/failed,
2 invalid command, 3 no running graph or no answer before ``--timeout``.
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


def send_command(text: str, timeout_s: float = 10.0, wait_applied: bool = True, log=print) -> int:
    """Publish ``text`` on /sim/command and wait for the answers; return the exit code."""
    import rclpy
    from rclpy.experimental import EventsExecutor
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
    answers = []
    try:
        node = rclpy.create_node('commander', context=ctx, enable_rosout=False)
        pub = node.create_publisher(String, '/sim/command', contract.topic('/sim/command').qos.profile())
        status_sub = node.create_subscription(String, '/sim/command_status',
                                              lambda m: answers.append(m.data),
                                              contract.topic('/sim/command_status').qos.profile())
        ex = EventsExecutor(context=ctx)
        ex.add_node(node)
        deadline = time.monotonic() + timeout_s
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        if pub.get_subscription_count() == 0:
            log(f'error: no running graph heard on ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "0")} '
                f'within {timeout_s:.0f} s (start one with `spacecraft run ... --realtime 1.0`)', file=sys.stderr)
            return 3
        # the answers are volatile: wait until the status subscription has matched the driver's
        # and the target node's publishers, or an answer sent before the match would be lost
        from spacecraft_nodes.graph.commands import KINDS

        kind = KINDS.get(json.loads(text).get('kind'))
        answering = {'sim_driver'} | ({kind.target} if kind is not None else set())
        while time.monotonic() < deadline:
            infos = node.get_publishers_info_by_topic('/sim/command_status')
            readers = node.get_subscriptions_info_by_topic('/sim/command')
            # (counts, not names, for the match: a participant that died may linger in the
            # discovered list until its lease expires, so the lists may name more than match)
            if (answering <= {i.node_name for i in infos}
                    and status_sub.get_publisher_count() >= len(answering)
                    and 'sim_driver' in {i.node_name for i in readers}
                    and pub.get_subscription_count() >= 1):
                break
            ex.spin_once(timeout_sec=0.05)
        pub.publish(String(data=text))
        final = {'applied': 0, 'failed': 1, 'rejected': 1}
        while time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
            while answers:
                status = json.loads(answers.pop(0))
                if status.get('id') != cmd_id:
                    continue
                log(json.dumps(status))
                if status['status'] in final or (status['status'] == 'accepted' and not wait_applied):
                    return final.get(status['status'], 0)
        log(f'error: no final answer for command {cmd_id} within {timeout_s:.0f} s', file=sys.stderr)
        return 3
    finally:
        rclpy.try_shutdown(context=ctx)


def cmd_inject(args) -> int:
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
                        log=lambda m, file=sys.stdout: print(m, file=file, flush=True))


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
    p.add_argument('--timeout', type=float, default=10.0, help='seconds to wait for the answers')
    p.add_argument('--no-wait-applied', action='store_true', help='return once the driver accepted it')
    p.set_defaults(func=cmd_inject)
