"""A node's end of the live-command path (see :mod:`spacecraft_nodes.graph.commands`).

The driver relays each accepted command on ``/<role>/command`` at a tick boundary; the port
validates it again, calls the handler registered for its
kind and reports ``applied`` or ``failed`` (with the reason) on ``/sim/command_status``.  A
handler is ``handler(command, spec, tick)``; it raises ``CommandError`` (or ``ValueError``/
``KeyError``) to refuse.  Nothing a command contains can stop the node.  When the run admits only its own participants
(:mod:`spacecraft_nodes.graph.trust`), a message on the topic from anyone but the driver is not
executed: the port answers ``failed`` ("not relayed by this run's driver").
"""
from __future__ import annotations

import json

from std_msgs.msg import String

from spacecraft_nodes.graph.commands import CommandError, parse_command

__all__ = ['CommandPort']


class CommandPort:
    def __init__(self, node, io, topic: str):
        self.node = node
        self.handlers: dict[str, object] = {}
        spec = io.contract.topic('/sim/command_status')
        self._status = node.create_publisher(String, spec.ros_name, spec.qos.profile())
        io.subscription(topic, self._on_command, on_stranger=self._on_stranger)

    def register(self, kind: str, handler) -> None:
        self.handlers[kind] = handler

    def _report(self, payload: dict) -> None:
        self._status.publish(String(data=json.dumps(payload, separators=(',', ':'))))

    def _on_stranger(self, msg) -> None:
        base = {'role': self.node.get_name()}
        try:
            raw = json.loads(msg.data) if len(msg.data) < 65536 else None
            if isinstance(raw, dict):
                base.update({k: str(raw.get(k))[:64] for k in ('id', 'name', 'kind', 'action') if k in raw})
        except (ValueError, RecursionError, TypeError):
            pass
        self._report({**base, 'status': 'failed', 'tick': None,
                      'reason': "not relayed by this run's driver: ignored"})

    def _on_command(self, msg) -> None:
        text = msg.data
        tick = None
        base = {'role': self.node.get_name()}
        try:
            raw = json.loads(text) if len(text) < 65536 else None
            if isinstance(raw, dict):
                tick = raw.pop('tick', None)
                raw.pop('t_s', None)
                base.update({k: raw.get(k) for k in ('id', 'name', 'kind', 'action')})
                text = json.dumps(raw)
            cmd, spec = parse_command(text)
            handler = self.handlers.get(cmd.kind)
            if handler is None:
                raise CommandError(f'{self.node.get_name()} has no handler for kind {cmd.kind!r}')
            if not isinstance(tick, int) or isinstance(tick, bool):
                raise CommandError('relayed command without an integer tick')
            handler(cmd, spec, tick)
        except (CommandError, ValueError, KeyError, TypeError) as exc:
            reason = str(exc) if not isinstance(exc, KeyError) else str(exc.args[0])
            self.node.get_logger().error(f'command refused: {reason}')
            self._report({**base, 'status': 'failed', 'tick': tick, 'reason': reason})
            return
        self._report({**base, 'status': 'applied', 'tick': tick})
