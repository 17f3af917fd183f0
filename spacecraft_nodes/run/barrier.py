"""The lockstep barrier: is every message of the tick delivered, and is every role ready?

Each graph node acknowledges (``/sim/ack``) how many messages it has published and received per
lockstep topic; the driver and the recorder count their own.  The graph is *quiescent* when, on
every lockstep topic, every barrier subscriber has received as many messages as the topic's
publishers have published — then the tick is over and the next may start
(:mod:`spacecraft_nodes.graph.lockstep` explains the counting).
"""
from __future__ import annotations

from spacecraft_nodes.graph.ack import AckError, parse_ack

__all__ = ['Barrier']


class Barrier:
    """Readiness and message balance of the roles of one graph.

    Parameters
    ----------
    contract : the topic contract
    roles : the graph roles that run
    driver_io, recorder_io : the driver's and the recorder's LockstepIO (recorder_io may be None)
    topics : the topics of this run (None: every contract topic)
    replayed : topics the driver re-publishes in place of absent roles
    recorded_by_call : topics the recorder takes by a call at publication
        (:meth:`~spacecraft_nodes.run.recorder.Recorder.take`): it has them before their
        publisher's ack, so it never lags on them and is not waited for
    """

    def __init__(self, contract, roles, driver_io, recorder_io=None, topics=None, replayed=(),
                 recorded_by_call=()):
        self.roles = list(roles)
        self.driver_io = driver_io
        self.recorder_io = recorder_io
        self.ready_roles: set[str] = set()
        # each role's (pub, sub) counts: its newest ack's, copied into the role's one dict (take);
        # the driver's, the recorder's and those of the nodes of this process (share_counts)
        # themselves
        self._pub: dict[str, dict] = {r: {} for r in self.roles}
        self._sub: dict[str, dict] = {r: {} for r in self.roles}
        self._pub['sim_driver'], self._sub['sim_driver'] = driver_io.pub_counts, driver_io.sub_counts
        self._pub['recorder'] = {}
        self._sub['recorder'] = recorder_io.sub_counts if recorder_io is not None else {}
        active = set(self.roles) | {'sim_driver'} | ({'recorder'} if recorder_io is not None else set())
        self.plan = []  # (topic, publisher roles, subscriber roles) of every lockstep topic here
        for t in contract.lockstep_topics():
            if topics is not None and t.name not in topics:
                continue
            pubs = ('sim_driver',) if t.name in replayed else tuple(r for r in t.publishers if r in active)
            subs = tuple(r for r in t.barrier_subscribers if r in active
                         and not (r == 'recorder' and t.name in recorded_by_call))
            if pubs and subs:
                self.plan.append((t.name, pubs, subs))
        self._rounds = self._balance_rounds()

    # -- acknowledgements ---------------------------------------------------------------------
    def on_ack(self, text, admits=None, channel_roles=()) -> str | None:
        """Take one ``/sim/ack`` payload (parsed strictly, :func:`~spacecraft_nodes.graph.ack.parse_ack`);
        ``admits(role)``: may its publisher speak for that role?  ``channel_roles`` ack on their
        process's socket (:mod:`~spacecraft_nodes.graph.ack_channel`), so a ``/sim/ack`` claiming
        one of them is not theirs.  Returns an error line, or None."""
        try:
            ack = parse_ack(text, self.roles)
        except AckError as exc:
            return f'ignored ack: {exc}'
        if ack.role in channel_roles:
            return (f'ignored /sim/ack for role {ack.role!r}: the process of that role acks on its '
                    'ack socket, not over DDS')
        if admits is not None and not admits(ack.role):
            return (f'ignored ack for role {ack.role!r} from a participant that is not that role '
                    'of this run')
        self.take(ack)
        return None

    def share_counts(self, role: str, pub: dict, sub: dict) -> None:
        """Read a node of this process's counts themselves from now on, as the driver's and the
        recorder's (its acks, which hold the same dicts, then copy nothing)."""
        self._pub[role], self._sub[role] = pub, sub
        self._rounds = self._balance_rounds()

    def _balance_rounds(self) -> list:
        """The plan with each role's counts dict in place of its name, indexed, starting from
        each of its topics in turn and going round (:meth:`quiescent`)."""
        entries = [(i, (name, tuple(self._pub[r] for r in pubs), tuple(self._sub[r] for r in subs)))
                   for i, (name, pubs, subs) in enumerate(self.plan)]
        return [entries[i:] + entries[:i] for i in range(len(entries))] or [[]]

    def take(self, ack) -> None:
        """Take one :class:`~spacecraft_nodes.graph.ack.Ack` of a running role, already checked
        (parsed by :meth:`on_ack`, or handed over by a node of this process)."""
        pub, sub = self._pub[ack.role], self._sub[ack.role]
        if ack.pub is not pub:   # (not a node of this process, whose dicts are these: share_counts)
            # counts are cumulative and a role never drops a topic: an update in place (one call,
            # atomic for the other threads) replaces them; the balance rounds (quiescent) hold
            # these dicts.  The sub counts after the pub counts: in between, a test sees older
            # receptions (not quiescent), never newer ones
            pub.update(ack.pub)
            sub.update(ack.sub)
        if ack.ready:
            self.ready_roles.add(ack.role)

    # -- readiness ----------------------------------------------------------------------------
    def ready(self) -> bool:
        local = self.driver_io.ready() and (self.recorder_io is None or self.recorder_io.ready())
        return local and all(r in self.ready_roles for r in self.roles)

    def not_ready(self) -> list[str]:
        out = [f'{r}: no readiness ack yet' for r in self.roles if r not in self.ready_roles]
        out += [f'sim_driver {u}' for u in self.driver_io.unmatched()]
        if self.recorder_io is not None:
            out += [f'recorder {u}' for u in self.recorder_io.unmatched()]
        return out

    # -- balance ------------------------------------------------------------------------------
    def _unbalanced(self):
        """Yield (topic, subscriber, received, published) for every unbalanced pair."""
        for name, pubs, subs in self.plan:
            published = sum(self._pub[r].get(name, 0) for r in pubs)
            for r in subs:
                got = self._sub[r].get(name, 0)
                if got < published:  # '>' only if an outsider published on our topic: no stall
                    yield name, r, got, published

    #: index in :attr:`plan` of the topic found unbalanced last (:meth:`quiescent` starts there)
    _last_unbalanced = 0

    def quiescent(self) -> bool:
        """Every message published on a lockstep topic has reached every subscriber (the test of
        :meth:`_unbalanced`, written out on the counts dicts themselves: it runs after every ack
        and recorded message).

        The plan is tested from the topic found unbalanced last, round to it: within a tick the
        messages travel the plan in its order (clock, measurement, relayed measurement, command,
        relayed command), so the topic that holds the tick back is that one or one soon after."""
        start = self._last_unbalanced
        for i, (name, pubs, subs) in self._rounds[start]:
            published = 0
            for counts in pubs:
                published += counts.get(name, 0)
            for counts in subs:
                if counts.get(name, 0) < published:
                    self._last_unbalanced = i
                    return False
        return True

    def imbalances(self) -> list[str]:
        """Lockstep topics whose published and received counts differ (for diagnostics)."""
        return [f'{name}: {r} received {got} of {pub}' for name, r, got, pub in self._unbalanced()]

    def lagging_roles(self) -> list[str]:
        """The roles that have not yet received everything published to them, in plan order."""
        out = []
        for _, r, _, _ in self._unbalanced():
            if r not in out:
                out.append(r)
        return out
