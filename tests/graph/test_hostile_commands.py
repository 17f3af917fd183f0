"""Property-based robustness: >1000 malformed or hostile commands sent to a running graph.

A multi-process graph runs (paced, so it is still running while we attack it); hypothesis
generates commands that are invalid by construction (wrong types, unknown kinds and channels,
NaN/Inf, huge values, truncated and oversized payloads, non-objects) and publishes them on
``/sim/command`` — plus raw garbage straight onto the nodes' own command topics.  Every one must
be answered with a rejection and a reason, no node may die, and the samples recorded must equal,
bit for bit, those of an undisturbed run of the same scenario and seed.
"""
from __future__ import annotations

import json
import signal

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from std_msgs.msg import String

from spacecraft_nodes.bag import read_bag
from spacecraft_nodes.graph.commands import KINDS, MAX_COMMAND_BYTES, CommandError, parse_command
from spacecraft_nodes.run.orchestrator import run_scenario
from spacecraft_nodes.scenario import load_scenario
from tests.graph_process import GraphProcess
from tests.probe import GraphProbe

OVERRIDES = ['noise.enabled=true', 'duration_s=100000', 'seed=4']
SAMPLE_TOPICS = ('/plant/state_truth', '/plant/measurement', '/controller/torque_cmd', '/plant/torque_cmd')
VALID = {'id': 'h', 'kind': 'link', 'action': 'start', 'name': 'x', 'spec': {'drop_probability': 0.1}}

junk = st.one_of(st.none(), st.booleans(), st.integers(-10**30, 10**30), st.text(max_size=20),
                 st.lists(st.integers(), max_size=3), st.dictionaries(st.text(max_size=5), st.integers(), max_size=2))
bad_number = st.one_of(st.floats(allow_nan=True, allow_infinity=True).filter(lambda v: not 0 <= v <= 1),
                       st.integers().filter(lambda v: not 0 <= v <= 1), st.just(10**400), st.text(max_size=8))


def _dump(obj) -> str:
    return json.dumps(obj, allow_nan=True)


@st.composite
def hostile(draw):
    """A command text that is invalid by construction."""
    choice = draw(st.integers(0, 9))
    cmd = json.loads(json.dumps(VALID))
    if choice == 0:     # not JSON at all, or JSON that is not an object
        return draw(st.one_of(st.text(max_size=60).filter(lambda t: not t.strip().startswith('{')),
                              st.recursive(junk, lambda c: st.lists(c, max_size=3), max_leaves=5).map(_dump)))
    if choice == 1:     # truncated payload
        text = _dump(cmd)
        return text[:draw(st.integers(0, len(text) - 1))]
    if choice == 2:     # envelope field of the wrong type
        field = draw(st.sampled_from(['id', 'kind', 'action', 'name', 'spec']))
        value = draw(junk.filter(lambda v: not isinstance(v, (str, dict)) or field in ('action', 'name', 'kind')))
        if field == 'spec' and isinstance(value, dict):
            value = [value]
        cmd[field] = value
    elif choice == 3:   # unknown kind or action
        key = draw(st.sampled_from(['kind', 'action']))
        cmd[key] = draw(st.text(min_size=1, max_size=12).filter(lambda v: v not in KINDS and v not in ('start', 'change', 'stop')))
    elif choice == 4:   # spec value out of range, NaN, Inf, huge, wrong type
        cmd['spec'] = {draw(st.sampled_from(['drop_probability', 'loss_bad', 'duplicate_probability'])): draw(bad_number)}
    elif choice == 5:   # integer fields negative, fractional or huge
        cmd['spec'] = {draw(st.sampled_from(['delay_ticks', 'jitter_ticks'])):
                       draw(st.one_of(st.integers(max_value=-1), st.integers(min_value=10**6), st.floats(0.1, 0.9)))}
    elif choice == 6:   # unknown spec field / unknown envelope field
        if draw(st.booleans()):
            cmd['spec'] = {draw(st.text(min_size=1, max_size=10).filter(lambda k: k not in ('direction', 'delay_ticks', 'jitter_ticks', 'drop_probability', 'p_good_to_bad', 'p_bad_to_good', 'loss_bad', 'duplicate_probability'))): 1}
        else:
            cmd[draw(st.text(min_size=1, max_size=10).filter(lambda k: k not in VALID))] = draw(junk)
    elif choice == 7:   # bad names: empty, too long, odd characters
        cmd['name'] = draw(st.one_of(st.just(''), st.text(min_size=65, max_size=80),
                                     st.text(min_size=1, max_size=10).filter(lambda n: any(not (c.isascii() and (c.isalnum() or c in '_.:-')) for c in n))))
    elif choice == 8:   # stop with a spec, or missing required fields
        if draw(st.booleans()):
            cmd['action'] = 'stop'
        else:
            del cmd[draw(st.sampled_from(['kind', 'action', 'name']))]
    else:               # oversized
        cmd['spec'] = {'direction': 'both', 'pad': 'x' * (MAX_COMMAND_BYTES + draw(st.integers(0, 100)))}
    return _dump(cmd)


ANSWER_WITHIN_SIM_S = 30.0   # a command is answered within a tick or two; 300 ticks is a hang


@pytest.fixture(scope='module')
def graph(tmp_path_factory):
    bag = tmp_path_factory.mktemp('hostile') / 'bag'
    run = GraphProcess('run', 'step_response', '--expose', *sum((['--set', o] for o in OVERRIDES), []),
                       '--bag', str(bag), '--realtime', '20')
    lines = run.lines
    attacker = GraphProbe('commander', ('/sim/command', '/plant/command', '/network/command'))
    try:
        # every peer matched, both ways (volatile topics lose what is sent before the match):
        # /sim/command -> driver + recorder, /plant|network/command -> the node (the recorder
        # takes the driver's own messages on them by a call), and the answers <- driver, plant,
        # network; and the graph's clock is running
        subscribers = {'/sim/command': 2, '/plant/command': 1, '/network/command': 1}
        ok = attacker.wait(lambda: any('running' in ln for ln in lines)
                           and all(p.get_subscription_count() >= subscribers[t] for t, p in attacker.pubs.items())
                           and attacker.status_sub.get_publisher_count() >= 3
                           and attacker.sim_time_s is not None, alive=run.alive)
        assert ok, run.stderr
        yield run.proc, attacker, bag, lines
    finally:
        attacker.close()
        run.end()   # Ctrl-C; the run closes its bag


@pytest.fixture(scope='module')
def campaign(graph):
    """Send the hostile commands (each test below uses the record, in whichever order they run).

    Returns one record per command: the text, whether ``parse_command`` refused it, where it was
    sent, the answer statuses the graph may give, and the answer (None if none came within
    ``ANSWER_WITHIN_SIM_S`` of simulation time).
    """
    proc, attacker, _bag, lines = graph
    records = []

    @settings(max_examples=1100, deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
    @given(text=hostile(), direct=st.integers(0, 19))
    def attack(text, direct):
        try:
            parse_command(text)
            refused = False
        except CommandError:
            refused = True
        assert proc.poll() is None, 'the graph died: ' + ''.join(lines[-20:])
        before = len(attacker.answers)
        if direct == 0:  # now and then, garbage straight onto a node's own command topic
            n_direct = sum(r['topic'] != '/sim/command' for r in records)
            topic = '/plant/command' if n_direct % 2 else '/network/command'
            want = ('failed',)
        else:
            topic = '/sim/command'
            want = ('rejected',)
        sent_at = attacker.sim_time_s
        attacker.pubs[topic].publish(String(data=text))
        attacker.wait(lambda: len(attacker.answers) > before
                      or attacker.sim_time_s - sent_at > ANSWER_WITHIN_SIM_S,
                      alive=lambda: proc.poll() is None)
        records.append(dict(text=text, refused=refused, topic=topic, want=want,
                            answer=attacker.answers[-1] if len(attacker.answers) > before else None))

    attack()
    return records


def test_every_hostile_command_is_rejected_with_a_reason(campaign):
    assert len(campaign) >= 1000
    assert sum(r['topic'] != '/sim/command' for r in campaign) >= 20      # both paths exercised
    for r in campaign:
        assert r['refused'], f'the strategy made a valid command: {r["text"][:80]!r}'
        assert r['answer'] is not None, f'no answer to {r["text"][:80]!r}'
        assert r['answer']['status'] in r['want'], r
        assert r['answer']['reason'], r


def test_the_graph_survived_and_its_samples_are_unaffected(graph, campaign, tmp_path):
    proc, attacker, bag, lines = graph
    assert len(campaign) >= 1000
    assert proc.poll() is None, ''.join(lines[-20:])
    proc.send_signal(signal.SIGINT)
    proc.wait(timeout=60)
    assert proc.returncode == 130
    hostile_run = read_bag(bag)
    n = len(hostile_run.get('/plant/state_truth'))
    assert n > 50
    clean = run_scenario(load_scenario('step_response', OVERRIDES[:-2] + ['seed=4', f'duration_s={n * 0.1 + 1}']),
                         tmp_path / 'clean', in_process=True, log=lambda m: None)
    assert clean.ok, clean.error
    clean_run = read_bag(clean.bag_dir)
    for topic in SAMPLE_TOPICS:
        a = hostile_run.get(topic).values
        np.testing.assert_array_equal(a, clean_run.get(topic).values[:len(a)], err_msg=topic)
