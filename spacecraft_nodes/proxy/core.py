"""The proxy's mathematics and configuration, without rclpy: routes, message fields, corruption.

A *route* ``TOPIC:=SOURCE`` (ROS remapping syntax, read as "serve TOPIC from SOURCE"): the
subscribers keep listening on ``TOPIC``; the publisher is remapped to ``SOURCE``
(``--ros-args -r TOPIC:=SOURCE``); the proxy takes every message on ``SOURCE`` through one
direction of the emulated link (:class:`~spacecraft_nodes.core.link.LinkDirection`: delay and
jitter in slots of ``tick_s``, Gilbert–Elliott loss, duplication) and publishes what it lets
through on ``TOPIC``.

*Fields* are the numeric message fields the attacks and faults act on, by dotted path with
optional indices (``angular_velocity.x``, ``position[2]``); in the order given they form the
channel vector ``y`` (channel ``i`` is field ``i``, 1-based numbers as in the sensor suites).
:class:`Corruption` applies the project's models to it, in each field's own unit (SI):

* sensor attacks ``y_i(k) = C_i x(k) + a_i(k)``
  (:mod:`spacecraft_nodes.secure_estimation.core.sensor_attacks`: bias, ramp, sinusoid, replay;
  spec as :func:`~spacecraft_nodes.secure_estimation.core.sensor_attacks.sensor_attack_from_dict`,
  ``channels`` by field path or number, ``magnitude`` SI);
* sensor faults ``y(k) = y_clean(k) + D_f a(k)``
  (:mod:`spacecraft_nodes.fault_diagnosis.core.faults`: bias, drift, stuck, noise, intermittent;
  spec as :func:`~spacecraft_nodes.fault_diagnosis.core.faults.parse_fault` with ``magnitude`` SI),

evaluated at the message's own time (its ``header.stamp``, or the proxy's clock for a message
without a header).  The ground truth ``a = y_out - y_in`` of every message is published beside it.
Every random draw (the link's, the noise fault's) comes from ``seed``.
"""
from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from spacecraft_nodes.core.link import LinkParameters
from spacecraft_nodes.core.link_health import ERROR, LOSS_WARN_FRACTION, OK, WARN, link_health
from spacecraft_nodes.core.rng import stream
from spacecraft_nodes.core.sensors import SensorSuite
from spacecraft_nodes.errors import FaultError, SensorAttackError, SpacecraftNodesError
from spacecraft_nodes.fault_diagnosis.core.faults import FaultSchedule, parse_fault
from spacecraft_nodes.secure_estimation.core.sensor_attacks import SensorAttackSchedule, sensor_attack_from_dict

__all__ = ['ProxyError', 'Route', 'parse_route', 'parse_link_settings', 'parse_spec', 'get_field',
           'set_field', 'Corruption', 'ProxyConfig', 'truth_topic', 'stats_topic', 'STATS_NAMES',
           'link_health', 'OK', 'WARN', 'ERROR', 'LOSS_WARN_FRACTION']

_TOPIC = re.compile(r'^/?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*$')
_PATH = re.compile(r'^[A-Za-z_][A-Za-z0-9_]*(\[\d+\])*(\.[A-Za-z_][A-Za-z0-9_]*(\[\d+\])*)*$')
STATS_NAMES = ('offered', 'delivered', 'dropped', 'duplicated', 'reordered', 'in_flight',
               'mean_latency_ticks', 'bad_state')


class ProxyError(SpacecraftNodesError):
    """A proxy argument a user must correct (route, link setting, field, attack or fault spec)."""


@dataclass(frozen=True)
class Route:
    """Serve ``topic`` (the subscribers' name) from ``source`` (where the publisher now publishes)."""

    topic: str
    source: str


def _absolute(name: str, what: str) -> str:
    if not _TOPIC.match(name):
        raise ProxyError(f'{what} {name!r} is not a ROS topic name')
    return name if name.startswith('/') else '/' + name


def parse_route(text: str) -> Route:
    """``TOPIC:=SOURCE`` -> :class:`Route` (both names made absolute)."""
    topic, sep, source = text.partition(':=')
    if not sep:
        raise ProxyError(f'--proxy {text!r}: expected TOPIC:=SOURCE, e.g. /imu:=/imu_raw')
    route = Route(_absolute(topic.strip(), '--proxy topic'), _absolute(source.strip(), '--proxy source'))
    if route.topic == route.source:
        raise ProxyError(f'--proxy {text!r}: the topic and its source must differ')
    return route


def parse_link_settings(items) -> LinkParameters:
    """``FIELD=VALUE`` settings (the fields of :class:`~spacecraft_nodes.core.link.LinkParameters`)."""
    known = LinkParameters.__dataclass_fields__
    values: dict[str, Any] = {}
    for item in items:
        key, sep, value = str(item).partition('=')
        key = key.strip()
        if not sep or key not in known:
            raise ProxyError(f'--link {item!r}: expected FIELD=VALUE with FIELD one of {", ".join(known)}')
        try:
            number = float(value)
        except ValueError:
            raise ProxyError(f'--link {item!r}: {value!r} is not a number') from None
        values[key] = int(number) if known[key].type in ('int', int) and number == int(number) else number
    try:
        return LinkParameters(**values)
    except (TypeError, ValueError) as exc:
        raise ProxyError(f'--link: {exc}') from None


def parse_spec(text: str, what: str) -> dict:
    """One JSON object given on the command line (an attack or a fault)."""
    try:
        spec = json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise ProxyError(f'{what} {text!r}: not valid JSON ({str(exc)[:60]})') from None
    if not isinstance(spec, dict):
        raise ProxyError(f'{what} {text!r}: expected a JSON object')
    return spec


def _steps(path: str):
    if not _PATH.match(path):
        raise ProxyError(f'--field {path!r}: not a field path (e.g. angular_velocity.x, position[0])')
    for part in path.split('.'):
        name, *indices = part.replace(']', '').split('[')
        yield name, [int(i) for i in indices]


def get_field(msg, path: str) -> float:
    """The number at ``path`` in ``msg`` (``ProxyError`` if there is none)."""
    value = msg
    try:
        for name, indices in _steps(path):
            value = getattr(value, name)
            for i in indices:
                value = value[i]
    except (AttributeError, IndexError, TypeError):
        raise ProxyError(f'--field {path!r}: {type(msg).__name__} has no such field') from None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ProxyError(f'--field {path!r}: not a number in {type(msg).__name__} ({type(value).__name__})')
    return float(value)


def set_field(msg, path: str, value: float) -> None:
    """Write ``value`` at ``path`` in ``msg`` (an integer field gets the rounded value)."""
    steps = list(_steps(path))
    parent = msg
    for name, indices in steps[:-1]:
        parent = getattr(parent, name)
        for i in indices:
            parent = parent[i]
    name, indices = steps[-1]
    if not indices:
        old = getattr(parent, name)
        setattr(parent, name, type(old)(round(value)) if isinstance(old, int) else float(value))
        return
    container = getattr(parent, name)
    for i in indices[:-1]:
        container = container[i]
    old = container[indices[-1]]
    container[indices[-1]] = type(old)(round(value)) if isinstance(old, (int, np.integer)) else float(value)


def _channel(spec: dict, key: str, fields: tuple[str, ...]):
    ch = spec.get(key)
    if isinstance(ch, str) and ch not in fields:
        raise ProxyError(f'{key} {ch!r} is not one of the --field paths ({", ".join(fields) or "none given"})')
    return ch


class Corruption:
    """The attacks and faults of one route, applied to the channel vector of its fields.

    Parameters
    ----------
    fields : sequence of str
        The field paths, channel ``i + 1`` = ``fields[i]``.
    attacks, faults : sequences of dict
        Specs (module docstring); raise :class:`ProxyError` with the reason.
    seed : int
        Seed of the noise faults' draws.
    """

    def __init__(self, fields, attacks=(), faults=(), seed: int = 0):
        self.fields = tuple(fields)
        if (attacks or faults) and not self.fields:
            raise ProxyError('--attack/--fault need the fields they act on (--field PATH)')
        try:
            parsed = []
            for spec in attacks:
                spec = dict(spec)
                chans = spec.get('channels')
                for ch in (chans if isinstance(chans, list) else [chans]):
                    _channel({'channels': ch}, 'channels', self.fields)
                parsed.append(sensor_attack_from_dict(spec))
            self.attacks = SensorAttackSchedule(parsed, list(self.fields)) if parsed else None
        except SensorAttackError as exc:
            raise ProxyError(f'--attack: {exc}') from None
        suite = SensorSuite('proxy', np.zeros((len(self.fields), 6)), self.fields, ('',) * len(self.fields))
        try:
            specs = []
            for spec in faults:
                spec = dict(spec)
                _channel(spec, 'channel' if 'channel' in spec else 'sensor', self.fields)
                if 'magnitude_deg' in spec:
                    raise ProxyError('--fault: give magnitude in the field\'s own unit (SI), not magnitude_deg')
                spec.setdefault('magnitude', 0.0)
                specs.append(parse_fault(spec, suite))
            self.faults = FaultSchedule(tuple(specs), len(self.fields)) if specs else None
        except (FaultError, KeyError) as exc:
            raise ProxyError(f'--fault: {exc.args[0] if isinstance(exc, KeyError) else exc}') from None
        self._rng = stream(seed, 'proxy/faults')

    @property
    def active(self) -> bool:
        return self.attacks is not None or self.faults is not None

    def apply(self, t_s: float, y) -> tuple[np.ndarray, np.ndarray]:
        """``(y_out, a)`` with ``a = y_out - y``: the faults first (at the sensor), then the
        attacks (on the link), both at time ``t_s``."""
        y = np.asarray(y, dtype=float)
        out = y
        if self.faults is not None:
            out = self.faults.apply(t_s, out, self._rng).y
        if self.attacks is not None and np.isfinite(out).all():
            out, _ = self.attacks.apply(t_s, out)
        return out, out - y


@dataclass(frozen=True)
class ProxyConfig:
    """Everything ``spacecraft link --proxy`` was told (validated at construction)."""

    routes: tuple[Route, ...]
    link: LinkParameters = field(default_factory=LinkParameters)
    tick_s: float = 0.01
    msg_type: str | None = None
    fields: tuple[str, ...] = ()
    attacks: tuple[dict, ...] = ()
    faults: tuple[dict, ...] = ()
    seed: int = 0

    def __post_init__(self):
        if not self.routes:
            raise ProxyError('give at least one --proxy TOPIC:=SOURCE')
        topics = [r.topic for r in self.routes] + [r.source for r in self.routes]
        if len(set(topics)) != len(topics):
            raise ProxyError('--proxy: every topic and source may appear once')
        if not (isinstance(self.tick_s, (int, float)) and math.isfinite(self.tick_s) and 1e-4 <= self.tick_s <= 60):
            raise ProxyError(f'--tick-s must be between 0.0001 and 60 s, got {self.tick_s!r}')
        if self.msg_type is not None and not re.match(r'^[A-Za-z_]\w*/msg/[A-Z]\w*$', self.msg_type):
            raise ProxyError(f'--type {self.msg_type!r}: expected package/msg/Name, e.g. sensor_msgs/msg/Imu')
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ProxyError(f'--seed must be a non-negative integer, got {self.seed!r}')
        for path in self.fields:
            list(_steps(path))
        Corruption(self.fields, self.attacks, self.faults, self.seed)   # checks the specs

    def corruption(self) -> Corruption:
        return Corruption(self.fields, self.attacks, self.faults, self.seed)


def truth_topic(route: Route) -> str:
    """Where the ground truth of a route's corruption is published (``sensor_msgs/JointState``)."""
    return f'/link_proxy{route.topic}/attack_truth'


def stats_topic(route: Route) -> str:
    """Where a route's link statistics are published, every slot (``sensor_msgs/JointState``)."""
    return f'/link_proxy{route.topic}/link_stats'
