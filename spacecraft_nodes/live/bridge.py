"""The Foxglove bridge: every recorded topic of a running graph as a Foxglove WebSocket channel.

    spacecraft run SCENARIO --realtime 1.0 --live [--live-port P]   (the bridge inside the run)
    spacecraft live [--port P] [--host H]                           (a graph run with --expose)

Each recorded topic of the contract becomes a channel with the topic's name, message encoding
``cdr`` and its ROS 2 message definition as ``ros2msg`` schema (:mod:`.schemas`); the serialised
messages are passed on untouched, each logged at the simulation time of its tick (the last
``/clock``).  One more channel, :data:`EVENTS_TOPIC` (``foxglove.Log``), carries the alarm events
(:mod:`.alarms`) and the answers to live commands, for Foxglove's Log panel.  The server is
``foxglove-sdk``'s (it runs offline); open it in Foxglove with "Open connection" ->
"Foxglove WebSocket" -> ``ws://127.0.0.1:8765`` and load a layout from ``docs/foxglove/``.

The bridge only reads (:class:`~.observer.Observer`): it publishes nothing on the graph.  Inside
a run (``--live``) the server's socket is opened before the run moves into its private network
namespace, so the browser on this machine reaches it while no participant outside reaches the
graph.
"""
from __future__ import annotations

import sys
import threading

from spacecraft_nodes.errors import LiveViewError
from spacecraft_nodes.live.alarms import ALARM_TOPICS, AlarmEdges, command_event
from spacecraft_nodes.live.observer import Observer
from spacecraft_nodes.live.schemas import MESSAGE_ENCODING, SCHEMA_ENCODING, ros2msg_definition

__all__ = ['DEFAULT_PORT', 'EVENTS_TOPIC', 'FoxgloveServer', 'LiveBridge', 'LiveServerError', 'LiveViewError',
           'start_server', 'register']

DEFAULT_PORT = 8765
EVENTS_TOPIC = '/live/events'


LiveServerError = LiveViewError   # the WebSocket server could not start (port taken, bad host)


class FoxgloveServer:
    """A Foxglove WebSocket server with one channel per topic (created on first use)."""

    def __init__(self, host: str = '127.0.0.1', port: int = DEFAULT_PORT, name: str = 'spacecraft_nodes'):
        import foxglove
        from foxglove.channels import LogChannel

        self._foxglove = foxglove
        self.context = foxglove.Context()
        try:
            self.server = foxglove.start_server(name=name, host=host, port=port, context=self.context)
        except Exception as exc:  # the SDK raises its own error type for a taken port
            raise LiveServerError(f'cannot serve the live view on {host}:{port}: {exc}') from None
        self.host = host
        self.channels: dict[str, object] = {}
        self.events = LogChannel(EVENTS_TOPIC, context=self.context)
        self._lock = threading.Lock()

    @property
    def port(self) -> int:
        return self.server.port

    @property
    def url(self) -> str:
        return f'ws://{self.host}:{self.port}'

    def advertise(self, topic: str, msg_type: str) -> None:
        """Create the channel of ``topic`` (a no-op if it exists: a restarted run reuses it)."""
        with self._lock:
            if topic in self.channels:
                return
            schema = self._foxglove.Schema(name=msg_type, encoding=SCHEMA_ENCODING,
                                           data=ros2msg_definition(msg_type).encode())
            self.channels[topic] = self._foxglove.Channel(topic, schema=schema, message_encoding=MESSAGE_ENCODING,
                                                          context=self.context)

    def log(self, topic: str, data: bytes, t_ns: int) -> None:
        self.channels[topic].log(bytes(data), log_time=int(t_ns))

    def event(self, event, t_ns: int) -> None:
        from foxglove.messages import Log, LogLevel, Timestamp

        level = {'warning': LogLevel.Warning, 'error': LogLevel.Error}.get(event.level, LogLevel.Info)
        self.events.log(Log(timestamp=Timestamp(int(t_ns) // 10**9, int(t_ns) % 10**9), level=level,
                            message=event.text, name=event.source), log_time=int(t_ns))

    def stop(self) -> None:
        self.server.stop()


class LiveBridge(Observer):
    """Passes every recorded topic of the graph on to a :class:`FoxgloveServer`."""

    node_name = 'live_bridge'

    def __init__(self, server: FoxgloveServer):
        super().__init__()
        self.server = server
        self.t_ns = 0
        self.counts: dict[str, int] = {}
        self._edges: dict[str, AlarmEdges] = {}

    def subscribe(self, node, topics) -> None:
        from spacecraft_nodes.live.observer import watch

        self._edges = {t.name: AlarmEdges(t.name) for t in topics if t.name in ALARM_TOPICS}
        for spec in topics:
            self.server.advertise(spec.name, spec.type)
            self.counts.setdefault(spec.name, 0)
            watch(node, spec, lambda data, _t=spec.name, _c=spec.msg_class(): self._on_message(_t, _c, data),
                  raw=True)

    def _on_message(self, topic: str, msg_class, data: bytes) -> None:
        from rclpy.serialization import deserialize_message

        if topic == '/clock':
            clock = deserialize_message(data, msg_class).clock
            self.t_ns = clock.sec * 10**9 + clock.nanosec
        self.counts[topic] += 1
        self.server.log(topic, data, self.t_ns)
        if topic in self._edges:
            msg = deserialize_message(data, msg_class)
            for event in self._edges[topic].update(self.t_ns / 1e9, msg.name, msg.position):
                self.server.event(event, self.t_ns)
        elif topic == '/sim/command_status':
            event = command_event(self.t_ns / 1e9, deserialize_message(data, msg_class).data)
            if event is not None:
                self.server.event(event, self.t_ns)


def start_server(host: str, port: int) -> FoxgloveServer:
    """Start the server (before the run enters its private network: see the module docstring)."""
    return FoxgloveServer(host, port)


def cmd_live(args) -> int:
    """``spacecraft live``: bridge the graph on this ROS domain until Ctrl-C."""
    import os
    import time

    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from spacecraft_nodes.run.orchestrator import graph_environment

    for key, value in graph_environment().items():
        if key in ('FASTDDS_DEFAULT_PROFILES_FILE', 'ROS_AUTOMATIC_DISCOVERY_RANGE', 'RMW_IMPLEMENTATION'):
            os.environ.setdefault(key, value)
    if not 0 <= args.port <= 65535:
        print(f'error: --port must be 0..65535, got {args.port}', file=sys.stderr)
        return 2
    try:
        server = start_server(args.host, args.port)
    except LiveServerError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    print(f'[spacecraft] live: Foxglove WebSocket on {server.url} (ROS_DOMAIN_ID='
          f'{os.environ.get("ROS_DOMAIN_ID", "0")}; the graph must run with --expose); layouts in '
          f'docs/foxglove/; Ctrl-C ends', file=sys.stderr, flush=True)
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    bridge = LiveBridge(server)
    try:
        bridge.attach(context, None)
        while True:
            time.sleep(0.5)
    except KeyboardInterrupt:
        return 0
    finally:
        bridge.detach()
        rclpy.try_shutdown(context=context)
        server.stop()


def register(subparsers) -> None:
    p = subparsers.add_parser('live', help='serve a running (--expose) graph over a Foxglove WebSocket',
                              description=__doc__.split('\n\n')[0])
    p.add_argument('--host', default='127.0.0.1', help='address to listen on (default 127.0.0.1)')
    p.add_argument('--port', type=int, default=DEFAULT_PORT, help=f'port (default {DEFAULT_PORT}; 0 = any free)')
    p.set_defaults(func=cmd_live)
