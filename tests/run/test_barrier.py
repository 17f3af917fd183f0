"""The lockstep barrier (spacecraft_nodes/run/barrier.py) against the rule it implements, on any
sequence of publications, receptions and acks: quiescent exactly when, on every lockstep topic
of the plan, every subscriber has received (as far as the barrier knows) as many messages as the
topic's publishers have published."""
from __future__ import annotations

from dataclasses import dataclass, field

from hypothesis import given, settings
from hypothesis import strategies as st

from spacecraft_nodes.graph.ack import Ack
from spacecraft_nodes.graph.contract import load_contract
from spacecraft_nodes.run.barrier import Barrier

ROLES = ('plant', 'network', 'controller')


@dataclass
class _Counts:
    """A role's own counts (what its LockstepIO holds)."""
    pub_counts: dict = field(default_factory=dict)
    sub_counts: dict = field(default_factory=dict)


def _setup(shared_roles):
    contract = load_contract()
    counts = {r: _Counts() for r in (*ROLES, 'sim_driver', 'recorder')}
    barrier = Barrier(contract, list(ROLES), counts['sim_driver'], counts['recorder'])
    for role in shared_roles:                    # nodes of the driver's process
        barrier.share_counts(role, counts[role].pub_counts, counts[role].sub_counts)
    return barrier, counts


def _expected(barrier, view) -> bool:
    """The rule, from the counts the barrier has been given (``view``: role -> (pub, sub))."""
    for name, pubs, subs in barrier.plan:
        published = sum(view[r][0].get(name, 0) for r in pubs)
        if any(view[r][1].get(name, 0) < published for r in subs):
            return False
    return True


# a publication, a reception, an ack; 'deliver': a publication that reaches every subscriber
# (so that balanced states, where the barrier's answer turns, are common)
_STEP = st.tuples(st.sampled_from(('pub', 'recv', 'ack', 'deliver')), st.integers(0, 4), st.integers(0, 40))


@settings(max_examples=300, deadline=None)
@given(shared=st.sets(st.sampled_from(ROLES)), steps=st.lists(_STEP, max_size=120))
def test_quiescent_is_the_balance_of_what_the_barrier_was_told(shared, steps):
    barrier, counts = _setup(shared)
    plan = barrier.plan
    roles = (*ROLES, 'sim_driver', 'recorder')
    # what the barrier knows: shared and its own roles live, the others as of their last ack
    view = {r: (counts[r].pub_counts, counts[r].sub_counts) if r in shared or r in ('sim_driver', 'recorder')
            else ({}, {}) for r in roles}
    for kind, who, which in steps:
        name, pubs, subs = plan[which % len(plan)]
        if kind in ('pub', 'deliver'):
            role = pubs[who % len(pubs)]
            counts[role].pub_counts[name] = counts[role].pub_counts.get(name, 0) + 1
            for sub in subs if kind == 'deliver' else ():
                counts[sub].sub_counts[name] = counts[sub].sub_counts.get(name, 0) + 1
        elif kind == 'recv':
            role = subs[who % len(subs)]
            counts[role].sub_counts[name] = counts[role].sub_counts.get(name, 0) + 1
        else:
            role = ROLES[who % len(ROLES)]
            if role in shared:
                ack = Ack(role, True, counts[role].pub_counts, counts[role].sub_counts)
            else:   # a parsed ack: copies, as from a node process
                ack = Ack(role, True, dict(counts[role].pub_counts), dict(counts[role].sub_counts))
                view[role] = (dict(ack.pub), dict(ack.sub))
            barrier.take(ack)
            assert role in barrier.ready_roles
        assert barrier.quiescent() == _expected(barrier, view), (kind, role, name)


def test_a_tick_travels_the_plan_and_ends_quiescent():
    """One tick of the three nodes, all in the driver's process: not quiescent while any message
    is in flight, quiescent when the last one is received."""
    barrier, counts = _setup(ROLES)
    subscribers = {name: subs for name, _, subs in barrier.plan}   # (the recorder among them)
    hops = [('sim_driver', '/clock'), ('plant', '/plant/measurement'), ('network', '/controller/measurement'),
            ('controller', '/controller/torque_cmd'), ('network', '/plant/torque_cmd')]
    assert barrier.quiescent()
    for tick in (1, 2):
        for sender, topic in hops:
            counts[sender].pub_counts[topic] = tick
            for receiver in subscribers[topic]:
                assert not barrier.quiescent()
                counts[receiver].sub_counts[topic] = tick
        assert barrier.quiescent()
