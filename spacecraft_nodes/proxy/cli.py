"""``spacecraft link``: run the link proxy (:mod:`spacecraft_nodes.proxy.link_proxy`) until Ctrl-C."""
from __future__ import annotations

import sys

__all__ = ['register', 'cmd_link', 'config_from_args']


def config_from_args(args):
    """The :class:`~spacecraft_nodes.proxy.core.ProxyConfig` of the parsed arguments."""
    from spacecraft_nodes.proxy.core import ProxyConfig, parse_link_settings, parse_route, parse_spec

    return ProxyConfig(routes=tuple(parse_route(r) for r in args.proxy),
                       link=parse_link_settings(args.link), tick_s=args.tick_s, msg_type=args.type,
                       fields=tuple(args.field), attacks=tuple(parse_spec(a, '--attack') for a in args.attack),
                       faults=tuple(parse_spec(f, '--fault') for f in args.fault), seed=args.seed)


def cmd_link(args) -> int:
    from spacecraft_nodes.graph.common import run_node
    from spacecraft_nodes.proxy.core import ProxyError
    from spacecraft_nodes.proxy.link_proxy import LinkProxy, message_class

    try:
        config = config_from_args(args)
        if config.msg_type is not None:
            message_class(config.msg_type)
    except ProxyError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    routes = ', '.join(f'{r.source} -> {r.topic}' for r in config.routes)
    print(f'[spacecraft] link proxy: {routes}; {config.link}; slot {config.tick_s} s', file=sys.stderr)
    # ROS must not read this command line: rcl would take TOPIC:=SOURCE for a (legacy) remapping
    # rule of the proxy's own topics
    return run_node(lambda: LinkProxy(config, node_name=args.node_name), args=[sys.argv[0]])


def register(subparsers) -> None:
    p = subparsers.add_parser(
        'link', help='the emulated radio link and attacker between a publisher and subscriber of any ROS 2 graph',
        description='Serve TOPIC from SOURCE through the emulated link: remap the publisher to SOURCE '
                    '(--ros-args -r TOPIC:=SOURCE); the subscribers keep TOPIC.  Ground truth on '
                    '/link_proxy<TOPIC>/attack_truth, statistics on /link_proxy<TOPIC>/link_stats.')
    p.add_argument('--proxy', action='append', required=True, metavar='TOPIC:=SOURCE',
                   help='a route, e.g. /imu:=/imu_raw (repeatable; each has its own link direction)')
    p.add_argument('--type', metavar='PKG/msg/NAME', help="the routes' message type (default: learnt from the graph)")
    p.add_argument('--tick-s', type=float, default=0.01, metavar='S',
                   help='slot length of the link (s on the node clock; default 0.01): delays are in slots')
    p.add_argument('--link', action='append', default=[], metavar='FIELD=VALUE',
                   help='link setting (repeatable): delay_ticks, jitter_ticks, drop_probability, '
                        'p_good_to_bad, p_bad_to_good, loss_bad, duplicate_probability')
    p.add_argument('--field', action='append', default=[], metavar='PATH',
                   help='a numeric field the attacks and faults act on, e.g. angular_velocity.x (repeatable; '
                        'channel numbers 1, 2, ... in this order)')
    p.add_argument('--attack', action='append', default=[], metavar='JSON',
                   help='a sensor attack, e.g. \'{"kind": "bias", "channels": ["angular_velocity.x"], '
                        '"start_s": 5, "magnitude": 0.01}\' (kinds bias, ramp, sinusoid, replay; SI)')
    p.add_argument('--fault', action='append', default=[], metavar='JSON',
                   help='a sensor fault, e.g. \'{"kind": "stuck", "channel": "angular_velocity.x", "start_s": 5}\' '
                        '(kinds bias, drift, stuck, noise, intermittent; magnitude SI)')
    p.add_argument('--seed', type=int, default=0, help='seed of the link and noise draws (default 0)')
    p.add_argument('--node-name', default='link_proxy', help='the node name (default link_proxy)')
    p.set_defaults(func=cmd_link)
