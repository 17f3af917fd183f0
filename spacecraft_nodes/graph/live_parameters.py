"""The network node's live parameters and its record of what is in force (no rclpy here).

Live changes the ROS way: the link and the sensor attacks are ROS parameters of the network node
that ``ros2 param set`` or an rclpy ``SetParameters`` call changes while the graph runs.

=============================  ==================================================================
parameter                      meaning
=============================  ==================================================================
``link.<d>.<field>``           ``d`` uplink or downlink; ``field`` one of :data:`LINK_FIELDS`
                               (``core/link.py`` ``LinkParameters``), e.g. ``link.uplink.drop_probability``
``sensor_attack.<name>``       a JSON object, the spec of live sensor attack ``name`` (the
                               ``sensor_attack`` command's spec, e.g. ``{"type": "bias", "sensor": 4,
                               "bias_deg": 5}``); the empty string ends it
=============================  ==================================================================

A change is not applied by the parameter call itself: :func:`commands_for` turns it into the live
command that means the same (kind ``link``, action ``start``, name :data:`PARAMETER_ITEM`, the
fields changed; or kind ``sensor_attack``, ``start``/``change``/``stop`` ``name``), validated by the
same models as every command (:mod:`spacecraft_nodes.graph.commands`).  A value they refuse
fails the parameter call with the reason; an accepted one is sent on ``/sim/command``, so the
driver validates it again, relays it at the next tick boundary (the change acts from a
well-defined tick, as a scheduled command does) and the command, its relay and its status are in
the bag.  Every other parameter of the node is fixed once it runs (:func:`refusal` says why).

:class:`ActiveItems` records what the applied commands put in force, for the node's status
service (``/network/active``, ``std_srvs/Trigger``).
"""
from __future__ import annotations

import json
from typing import Any, Collection, Mapping

from spacecraft_nodes.errors import CommandError
from spacecraft_nodes.graph.commands import LinkChange, parse_command, validate_spec

__all__ = ['LINK_DIRECTIONS', 'LINK_FIELDS', 'LINK_PARAMETERS', 'ATTACK_KIND', 'PARAMETER_ITEM',
           'link_parameter', 'attack_parameter', 'is_live', 'refusal', 'commands_for', 'ActiveItems']

LINK_DIRECTIONS = ('uplink', 'downlink')
LINK_FIELDS = tuple(f for f in LinkChange.model_fields if f != 'direction')
LINK_PARAMETERS = tuple(f'link.{d}.{f}' for d in LINK_DIRECTIONS for f in LINK_FIELDS)
ATTACK_KIND = 'sensor_attack'
#: the name of the live link item that parameter changes start (``inject link stop parameters``
#: restores the scenario's link)
PARAMETER_ITEM = 'parameters'


def link_parameter(name: str) -> tuple[str, str] | None:
    """``(direction, field)`` of a live link parameter, or None."""
    parts = name.split('.')
    if len(parts) == 3 and parts[0] == 'link' and parts[1] in LINK_DIRECTIONS and parts[2] in LINK_FIELDS:
        return parts[1], parts[2]
    return None


def attack_parameter(name: str) -> str | None:
    """The item name of a ``sensor_attack.<name>`` parameter, or None."""
    prefix = ATTACK_KIND + '.'
    return name[len(prefix):] if name.startswith(prefix) and len(name) > len(prefix) else None


def is_live(name: str) -> bool:
    return link_parameter(name) is not None or attack_parameter(name) is not None


def refusal(name: str) -> str:
    """The reason a parameter that is not live cannot change."""
    return (f'{name}: fixed while the node runs; live: link.<uplink|downlink>.<'
            f'{"|".join(LINK_FIELDS)}> and {ATTACK_KIND}.<name>')


def _attack_spec(name: str, value: Any) -> dict | None:
    """The spec dict of a ``sensor_attack.<name>`` value (None: the empty string, stop)."""
    if not isinstance(value, str):
        raise CommandError(f'{name}: a JSON object as a string (or the empty string to stop), '
                           f'got {type(value).__name__}')
    if not value.strip():
        return None
    try:
        spec = json.loads(value)
    except (ValueError, RecursionError) as exc:
        raise CommandError(f'{name}: not valid JSON ({str(exc)[:80]})') from None
    if not isinstance(spec, dict):
        raise CommandError(f'{name}: expected a JSON object, got {type(spec).__name__}')
    return spec


def commands_for(changes: Mapping[str, Any], running_attacks: Collection[str]) -> list[dict]:
    """The live commands (envelopes, module docstring) that put the parameter ``changes`` into
    effect, every one validated; ``running_attacks``: the live sensor attacks by name.

    Raises :class:`~spacecraft_nodes.errors.CommandError` naming the first parameter refused.
    """
    link: dict[str, dict] = {}
    commands = []
    for name, value in changes.items():
        target = link_parameter(name)
        attack = attack_parameter(name)
        if target is not None:
            direction, field = target
            link.setdefault(direction, {})[field] = value
        elif attack is not None:
            spec = _attack_spec(name, value)
            if spec is None:
                if attack not in running_attacks:
                    raise CommandError(f'{name}: no live sensor attack named {attack!r} is running')
                action, spec = 'stop', {}
            else:
                action = 'change' if attack in running_attacks else 'start'
            commands.append({'kind': ATTACK_KIND, 'action': action, 'name': attack, 'spec': spec})
        else:
            raise CommandError(refusal(name))
    link_commands = []
    for direction, fields in link.items():
        try:
            validate_spec('link', {'direction': direction, **fields})
        except CommandError as exc:
            raise CommandError(f'link.{direction}.{_field_error(exc)}') from None
        link_commands.append({'kind': 'link', 'action': 'start', 'name': PARAMETER_ITEM,
                              'spec': {'direction': direction, **fields}})
    for command in commands:
        try:
            parse_command(json.dumps(command))
        except CommandError as exc:
            raise CommandError(f'{ATTACK_KIND}.{command["name"]}: {_field_error(exc)}') from None
    return link_commands + commands


def _field_error(exc: CommandError) -> str:
    """A command validation error without its ``spec.`` location prefix (the parameter names it)."""
    text = str(exc)
    for prefix in ('spec: ', 'spec.'):
        text = text.removeprefix(prefix)
    return text


class ActiveItems:
    """What the applied live commands of one node put in force: ``(kind, name) -> item``.

    ``applied(command, tick)`` after a handler accepted a command: ``start``/``change`` record the
    item with its spec and the tick it acts from, ``stop`` removes it (a ``link`` stop restores the
    scenario's link, so it removes every live link item).
    """

    def __init__(self):
        self._items: dict[tuple[str, str], dict] = {}

    def applied(self, command, tick: int) -> None:
        key = (command.kind, command.name)
        if command.action == 'stop':
            if command.kind == 'link':
                self._items = {k: v for k, v in self._items.items() if k[0] != 'link'}
            self._items.pop(key, None)
            return
        since = self._items.get(key, {}).get('since_tick', tick)
        self._items[key] = {'kind': command.kind, 'name': command.name, 'spec': dict(command.spec),
                            'since_tick': since, 'changed_tick': tick}

    def names(self, kind: str) -> set[str]:
        return {name for k, name in self._items if k == kind}

    def items(self) -> list[dict]:
        return [dict(v) for _, v in sorted(self._items.items())]
