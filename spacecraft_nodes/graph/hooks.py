"""What a layer may do inside the plant, network and controller nodes, and what it gets to do it.

The three base nodes run the loop; a layer (encoding, fault diagnosis, secure estimation) adds
behaviour at fixed points of it without the node importing the layer.  Each layer declares, in
its ``layer.py``, a hook factory per role (``Layer.hooks``); the node builds a :class:`Host`
for itself and calls every factory the loader (:mod:`spacecraft_nodes.layers`) returns for its
role, in layer order.  A hook overrides only the points it needs; the defaults of :class:`Hook`
leave the loop unchanged.

Points, in the order the node calls them:

plant, per torque command   ``decode_command(t_ns, u) -> u | None``  (None: reject the command)
plant, per period           ``advance()``  after the plant model stepped over ``[t_{k-1}, t_k)``
plant, per sample           ``corrupt_sample(t_ns, y) -> y``, then (after ``y`` is published)
                            ``after_sample(t_ns)``
network, per plant sample   ``forward_sample(slot, msg) -> msg``  before the uplink
network, per torque command ``forward_command(slot, msg) -> msg``  before the downlink
controller, per sample      ``control(msg) -> bool``  (True: the hook computed and sent the
                            command itself, through ``Host.publish_command``)

and once, at construction, ``plant_model() -> model | None`` (plant: a hook may provide the
model the node steps, e.g. the RK4 continuous-time plant).  Live commands: a hook registers a
handler for its command kind with :meth:`Host.handle`.

A ``msg`` handed to a hook is the received message as a read-only view read from its bytes
(:class:`~spacecraft_nodes.graph.messages.JointStateView`,
:class:`~spacecraft_nodes.graph.messages.WrenchStampedView`: the fields of the rclpy message) or
what an earlier hook returned; a hook that changes the values returns a new message
(:func:`~spacecraft_nodes.graph.messages.joint_state_view`,
:func:`~spacecraft_nodes.graph.messages.wrench_view`, or the rclpy builders ``joint_state`` and
``wrench``), and one that does not returns ``msg`` itself, which then goes on as its own bytes.
"""
from __future__ import annotations

from typing import Any, Callable, Mapping

__all__ = ['Hook', 'Host', 'declare_entries', 'entries_of']


class Hook:
    """A layer's presence in one node: every point is a no-op by default (module docstring)."""

    def plant_model(self):
        return None

    def decode_command(self, t_ns: int, u):
        return u

    def advance(self) -> None:
        pass

    def corrupt_sample(self, t_ns: int, y):
        return y

    def after_sample(self, t_ns: int) -> None:
        pass

    def forward_sample(self, slot: int, msg):
        return msg

    def forward_command(self, slot: int, msg):
        return msg

    def control(self, msg) -> bool:
        return False


class Host:
    """The part of a node a hook may use: its parameters, topics, logger and command kinds.

    ``provided`` are the role's extras, named in the node (the plant and controller give
    ``suite``; the network ``slot_of(msg)`` and ``uplink_parameters()``; the controller
    ``K`` and ``publish_command(t_ns, u)``).
    """

    def __init__(self, node, io, params: Mapping[str, Any], commands=None, **provided):
        self._node = node
        self._io = io
        self._commands = commands
        self.role = io.role
        self.params = dict(params)
        self.active_roles = io.active_roles
        for name, value in provided.items():
            setattr(self, name, value)

    @property
    def logger(self):
        return self._node.get_logger()

    def publisher(self, topic: str):
        return self._io.publisher(topic)

    def subscribe(self, topic: str, callback) -> None:
        self._io.subscription(topic, callback)

    def handle(self, kind: str, handler: Callable) -> None:
        """Apply live commands of ``kind`` with ``handler(command, spec, tick)``."""
        self._commands.register(kind, handler)

    def declare(self, name: str, kind_or_default):
        """Declare one more parameter (e.g. an entry of a list) and return its value."""
        return self._node.declare_parameter(name, kind_or_default).value


def declare_entries(host: Host, prefix: str, fields: Mapping[str, Any]) -> list[dict]:
    """The list ``prefix`` passed as typed parameters ``prefix.count`` and ``prefix.<i>.<field>``.

    ``fields`` maps each field name to its ``rclpy.parameter.Parameter.Type``; a field the entry
    does not give is left out of its dict.
    """
    entries = []
    for i in range(int(host.params[f'{prefix}.count'])):
        entry = {name: host.declare(f'{prefix}.{i}.{name}', kind) for name, kind in fields.items()}
        entries.append({k: v for k, v in entry.items() if v is not None})
    return entries


def entries_of(params: Mapping[str, Any], prefix: str) -> list[dict]:
    """The list ``prefix`` of a role's parameter dictionary (as a builder returns it) as dicts."""
    return [{name.split('.', 2)[2]: value for name, value in params.items()
             if name.startswith(f'{prefix}.{i}.')} for i in range(int(params[f'{prefix}.count']))]
