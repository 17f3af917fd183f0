"""``spacecraft replay BAG``: feed a recorded run through the estimator and detector nodes only.

The plant, the link and the controller are not started.  The lockstep driver re-publishes, tick
by tick, every recorded message those absent roles had published (the running roles' inputs such
as ``/controller/measurement`` and ``/controller/torque_cmd``, and the ground truth the analysis
scores against), serialised bytes exactly as recorded, at the tick they were logged in; the estimators and detectors run on identical data,
so two detector settings (``--set``) or two implementations can be compared sample for sample.
The output is a new bag holding the replayed inputs and the new outputs; the input bag's path is
kept in its ``custom_data`` (``spacecraft_nodes.replay_of``).
"""
from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path

from spacecraft_nodes.errors import ReplayError
from spacecraft_nodes.graph.contract import load_contract
from spacecraft_nodes.scenario import Scenario, ScenarioError, apply_overrides
from spacecraft_nodes.yamlio import load_yaml

__all__ = ['ReplaySource', 'ReplayError', 'replay_bag', 'DYNAMICS_ROLES', 'register']

DYNAMICS_ROLES = ('plant', 'network', 'controller')


class ReplaySource:
    """Recorded messages of ``topics`` grouped by the tick (log time, ns) they were logged at."""

    def __init__(self, bag: Path, topics: list[str], namespace: str = '/'):
        from rosbags.highlevel import AnyReader

        from spacecraft_nodes.graph.contract import resolve_name

        self.topics = list(topics)
        self._by_time: dict[int, list] = defaultdict(list)
        recorded = {resolve_name(t, namespace): t for t in self.topics}   # a namespaced bag's names
        with AnyReader([Path(bag)]) as reader:
            conns = [c for c in reader.connections if c.topic in recorded]
            for conn, t_ns, raw in (reader.messages(connections=conns) if conns else ()):
                self._by_time[int(t_ns)].append((recorded[conn.topic], bytes(raw)))
        self.count = sum(len(v) for v in self._by_time.values())

    def messages_at(self, t_ns: int) -> list[tuple[str, bytes]]:
        return self._by_time.get(int(t_ns), [])


def _scenario_of(bag: Path, overrides) -> Scenario:
    meta = load_yaml((bag / 'metadata.yaml').read_text()) or {}
    custom = meta.get('rosbag2_bagfile_information', {}).get('custom_data') or {}
    text = custom.get('spacecraft_nodes.scenario')
    if not text:
        raise ReplayError(f'{bag}: the bag has no spacecraft_nodes scenario in its custom_data')
    raw = apply_overrides(load_yaml(text), overrides or [], f'{bag.name} (recorded scenario)')
    try:
        return Scenario.model_validate(raw)
    except Exception as exc:
        raise ReplayError(f'{bag}: recorded scenario does not validate with --set overrides ({exc})') from None


def replay_bag(bag: str | Path, out_bag: str | Path, *, roles: list[str] | None = None,
               overrides: list[str] | None = None, in_process: bool = True, log=None):
    """Replay ``bag`` through ``roles`` (default: every estimator/detector role the scenario ran)."""
    from spacecraft_nodes.bag import BagError, needs_recovery, recover_bag
    from spacecraft_nodes.run.orchestrator import run_scenario, scenario_roles

    bag = Path(bag)
    if needs_recovery(bag):  # its recording was killed: rebuild it from what reached the disk
        try:
            recover_bag(bag)
        except BagError as exc:
            raise ReplayError(str(exc)) from None
    if not (bag / 'metadata.yaml').is_file():
        raise ReplayError(f'{bag}: not a rosbag2 directory (no metadata.yaml)')
    scenario = _scenario_of(bag, overrides)
    contract = load_contract()
    available = [r for r in scenario_roles(scenario) if r not in DYNAMICS_ROLES]
    roles = list(roles) if roles else available
    unknown = [r for r in roles if r not in contract.roles or contract.roles[r].module is None
               or r in DYNAMICS_ROLES]
    if unknown:
        raise ReplayError(f'cannot replay into {unknown}: choose estimator/detector roles '
                          f'({", ".join(r for r in contract.graph_roles(lambda p: True) if r not in DYNAMICS_ROLES)})')
    if not roles:
        raise ReplayError(f'{bag}: the recorded scenario ran no estimator or detector; name them with --roles')
    meta = load_yaml((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    in_bag = {t['topic_metadata']['name'] for t in meta['topics_with_message_count'] if t['message_count'] > 0}
    # a bag recorded in a ROS namespace (spacecraft run --namespace) is replayed by its contract names
    from spacecraft_nodes.bag import bag_namespace
    from spacecraft_nodes.graph.contract import contract_name

    try:
        namespace = bag_namespace(in_bag)
    except BagError as exc:
        raise ReplayError(str(exc)) from None
    in_bag = {contract_name(t, namespace, contract) or t for t in in_bag}
    # every recorded message of the absent roles: the inputs of the running roles, and the ground
    # truth (true state, injected faults and attacks) that the analysis of the new bag scores against
    topics = [t.name for t in contract.lockstep_topics()
              if t.record and t.name in in_bag and 'sim_driver' not in t.publishers
              and not set(t.publishers) & set(roles)]
    if not any(set(contract.topic(t).subscribers) & set(roles) for t in topics):
        raise ReplayError(f'{bag}: nothing recorded that {roles} subscribe to')
    source = ReplaySource(bag, topics, namespace)
    return run_scenario(scenario, out_bag, in_process=in_process, roles=roles, replay=source, log=log,
                        extra_custom={'spacecraft_nodes.replay_of': str(bag.resolve()),
                                      'spacecraft_nodes.replay_topics': json.dumps(topics)})


def cmd_replay(args) -> int:
    import sys
    import time

    from spacecraft_nodes.analysis import analyze, format_text
    from spacecraft_nodes.run.orchestrator import BagDirError

    out = Path(args.bag_out) if args.bag_out else Path('bags') / f'replay-{Path(args.bag).name}-{time.strftime("%H%M%S")}'
    if out.exists():
        print(f'error: bag directory {out} exists already; choose another --bag', file=sys.stderr)
        return 2
    try:
        result = replay_bag(args.bag, out, roles=args.roles.split(',') if args.roles else None,
                            overrides=args.set, in_process=not args.multi_process)
    except (ReplayError, ScenarioError, BagDirError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    print(f'[spacecraft] replay ({result.mode}): {result.ticks}/{result.n_ticks} ticks in {result.wall_s:.2f} s; bag: {out}')
    if result.ticks:
        print(format_text(analyze(out)))
    if result.exit_code:
        print(f'[spacecraft] FAILED: {result.error}', file=sys.stderr)
    return result.exit_code


def register(subparsers) -> None:
    p = subparsers.add_parser('replay', help='feed a recorded bag through the estimator/detector nodes only',
                              description=__doc__.split('\n\n')[0])
    p.add_argument('bag', help='a bag written by `spacecraft run`')
    p.add_argument('--roles', help='comma-separated roles to run (default: the estimators/detectors the run had)')
    p.add_argument('--set', action='append', default=[], metavar='KEY=VALUE',
                   help='override a field of the recorded scenario (e.g. a detector threshold)')
    p.add_argument('--bag', dest='bag_out', help='output bag directory')
    p.add_argument('--multi-process', action='store_true', help='run each node in its own process')
    p.set_defaults(func=cmd_replay)
