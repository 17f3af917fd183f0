"""The ``/sim/ack`` lockstep message: one encoder for the nodes, one strict parser for the driver.

An ack is the JSON object ``{"role": str, "ready": bool, "pub": {topic: count}, "sub": {topic:
count}}`` with a node's cumulative message counts (see :mod:`spacecraft_nodes.graph.lockstep`).
The driver decides when the next tick starts from these counts, so it must never act on an ack it
did not fully understand: :func:`parse_ack` accepts exactly this shape, with a known role, topic
names that are ROS names, non-negative integer counts below 2**53, at most
:data:`MAX_ACK_OCTETS`, and otherwise raises :class:`AckError` with the reason -- never another
exception, whatever the payload.
"""
from __future__ import annotations

import functools
import json
import re
from dataclasses import dataclass

__all__ = ['MAX_ACK_OCTETS', 'MAX_TOPICS', 'MAX_COUNT', 'AckError', 'Ack', 'encode_ack', 'parse_ack']

MAX_ACK_OCTETS = 16384
MAX_TOPICS = 128
MAX_COUNT = 2 ** 53
_TOPIC = re.compile(r'/[A-Za-z0-9_/]{1,200}')
_FIELDS = {'role', 'ready', 'pub', 'sub'}


@functools.lru_cache(maxsize=1024)
def _is_topic(name: str) -> bool:
    """Is ``name`` a ROS topic name (cached: a graph's acks repeat the same few names)."""
    return _TOPIC.fullmatch(name) is not None


class AckError(ValueError):
    """An ack the driver must ignore; the message says why in one line."""


@dataclass(frozen=True)
class Ack:
    role: str
    ready: bool
    pub: dict
    sub: dict


def encode_ack(role: str, ready: bool, pub: dict, sub: dict) -> str:
    return json.dumps({'role': role, 'ready': ready, 'pub': pub, 'sub': sub}, separators=(',', ':'))


def _counts(name: str, value) -> dict:
    if not isinstance(value, dict):
        raise AckError(f'"{name}" must be an object of topic counts, got {type(value).__name__}')
    if len(value) > MAX_TOPICS:
        raise AckError(f'"{name}" lists {len(value)} topics (at most {MAX_TOPICS})')
    for topic, count in value.items():
        if not _is_topic(topic):
            raise AckError(f'"{name}" has a key that is not a topic name: {topic[:40]!r}')
        if isinstance(count, bool) or not isinstance(count, int) or not 0 <= count < MAX_COUNT:
            raise AckError(f'"{name}"[{topic!r}] must be an integer count in 0..2**53, got {str(count)[:40]}')
    return value


def parse_ack(text, roles) -> Ack:
    """Parse and validate one ack; ``roles`` are the roles whose acks the driver expects."""
    if not isinstance(text, str):
        raise AckError(f'ack is not text ({type(text).__name__})')
    if len(text) > MAX_ACK_OCTETS:
        raise AckError(f'oversized ack ({len(text)} characters, at most {MAX_ACK_OCTETS})')
    try:
        doc = json.loads(text)
    except (ValueError, RecursionError):
        raise AckError(f'ack is not JSON: {text[:60]!r}') from None
    if not isinstance(doc, dict):
        raise AckError(f'ack is not a JSON object: {text[:60]!r}')
    if set(doc) != _FIELDS:
        raise AckError(f'ack fields must be {sorted(_FIELDS)}, got {sorted(map(str, doc))[:8]}')
    role = doc['role']
    if not isinstance(role, str) or role not in roles:
        raise AckError(f'ack from a role not running in this graph: {str(role)[:40]!r}')
    if not isinstance(doc['ready'], bool):
        raise AckError(f'"ready" must be true or false, got {str(doc["ready"])[:20]}')
    return Ack(role, doc['ready'], _counts('pub', doc['pub']), _counts('sub', doc['sub']))
