"""Strict /sim/ack parsing: the driver rejects every malformed, oversized or foreign ack with a reason."""
import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spacecraft_nodes.graph.ack import MAX_ACK_OCTETS, Ack, AckError, encode_ack, parse_ack

ROLES = {'plant', 'network', 'controller'}


def test_round_trip():
    text = encode_ack('plant', True, {'/plant/measurement': 3}, {'/clock': 3})
    assert parse_ack(text, ROLES) == Ack('plant', True, {'/plant/measurement': 3}, {'/clock': 3})


@pytest.mark.parametrize('payload, reason', [
    # the hostile acks: a list role, a list of counts, a billion published from a stranger role
    ('{"role": ["plant"], "ready": true, "pub": {}, "sub": {}}', 'ack from a role not running'),
    ('{"role": "plant", "ready": true, "pub": [1], "sub": {}}', '"pub" must be an object of topic counts'),
    ('{"role": "rogue", "ready": true, "pub": {"/plant/torque_cmd": 1000000000}, "sub": {}}', 'role not running'),
    ('{"role": "plant", "ready": true, "pub": {"/x": 1e9}, "sub": {}}', 'must be an integer count'),
    ('{"role": "plant", "ready": true, "pub": {"/x": -1}, "sub": {}}', 'must be an integer count'),
    ('{"role": "plant", "ready": true, "pub": {"/x": true}, "sub": {}}', 'must be an integer count'),
    ('{"role": "plant", "ready": true, "pub": {"/x": NaN}, "sub": {}}', 'must be an integer count'),
    ('{"role": "plant", "ready": true, "pub": {"/x": 9007199254740992}, "sub": {}}', 'must be an integer count'),
    ('{"role": "plant", "ready": true, "pub": {"not a topic": 1}, "sub": {}}', 'not a topic name'),
    ('{"role": "plant", "ready": 1, "pub": {}, "sub": {}}', '"ready" must be true or false'),
    ('{"role": "plant", "ready": true, "pub": {}}', 'ack fields must be'),
    ('{"role": "plant", "ready": true, "pub": {}, "sub": {}, "x": 1}', 'ack fields must be'),
    ('[1, 2]', 'not a JSON object'),
    ('{"role": "pl', 'not JSON'),
    ('[' * 100000 + ']' * 100000, 'oversized ack'),
    ('[' * 5000 + ']' * 5000, 'not JSON'),        # deep nesting: RecursionError, caught
    ('{"role": "plant", "ready": true, "pub": {"/x": ' + '9' * 5000 + '}, "sub": {}}', 'not JSON'),
    (None, 'ack is not text'),
])
def test_hostile_acks_are_rejected_with_a_reason(payload, reason):
    with pytest.raises(AckError, match=reason):
        parse_ack(payload, ROLES)


def test_too_many_topics():
    pub = {f'/t{i}': 1 for i in range(200)}
    with pytest.raises(AckError, match='lists 200 topics'):
        parse_ack(json.dumps({'role': 'plant', 'ready': True, 'pub': pub, 'sub': {}}), ROLES)


def test_size_limit_is_exact():
    ack = encode_ack('plant', True, {'/a': 1}, {})
    padded = ' ' * (MAX_ACK_OCTETS - len(ack)) + ack     # JSON allows leading white space
    assert parse_ack(padded, ROLES).pub == {'/a': 1}
    with pytest.raises(AckError, match='oversized'):
        parse_ack(' ' + padded, ROLES)


_json = st.recursive(st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=10),
                     lambda c: st.lists(c, max_size=4) | st.dictionaries(st.text(max_size=10), c, max_size=4),
                     max_leaves=20)


@settings(max_examples=400, deadline=None)
@given(st.one_of(st.text(max_size=200), _json.map(json.dumps),
                 st.fixed_dictionaries({'role': _json, 'ready': _json, 'pub': _json, 'sub': _json}).map(json.dumps)))
def test_parser_only_ever_raises_ack_error(text):
    try:
        ack = parse_ack(text, ROLES)
    except AckError:
        return
    assert ack.role in ROLES and isinstance(ack.ready, bool)
    assert all(isinstance(v, int) and v >= 0 for v in (*ack.pub.values(), *ack.sub.values()))

