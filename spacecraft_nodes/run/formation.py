"""Formations: several spacecraft side by side in one ROS graph, each in a namespace of its own.

A formation file (``spacecraft_nodes/formations/<name>.yaml``, or any path) lists its members, each
a scenario (shipped name or path) with optional field overrides and a seed::

    formation:
      name: formation_link_attack
      description: one line
      seed: 4                                      # every member's, unless the member sets its own
      members:
        sc1: {scenario: sse_roll_angle_attack, set: {duration_s: 20.0}}
        sc2: {scenario: sse_roll_angle_attack, set: {duration_s: 20.0, sensor_attacks: []}}

The member names are their ROS namespaces (``/sc1``, ``/sc2``; graph/contract.py).
``spacecraft run FORMATION`` isolates the formation's graph once (a private network namespace or
ROS domain, :mod:`spacecraft_nodes.run.isolation`), then runs every member at the same time as a
``spacecraft run MEMBER --namespace NAME --expose`` of its own in that graph: same ROS domain, each
member with its own driver (``/sc1/clock``), link, estimators and recorder, and each admitting only
its own participants (the roster, graph/trust.py), so no member hears another's topics.

The bag: one per member, ``BAG/<member>/`` (topics ``/sc1/...``), plus ``BAG/formation.yaml`` (the
formation as run, the members' exit codes).  One bag per member keeps each member's bag exactly
what a solo run in that namespace records (the analyses, replay and recovery work on it unchanged)
and lets a member fail without touching the other's bag.  ``spacecraft analyze BAG`` prints each
member's summary (``--json``: ``{"formation", "members": {name: analysis}}``).

Members run in-process (``spacecraft run --in-process``: one DDS participant each).  Members as node
processes (``run_formation(..., in_process=False)``) put ten or more participants on one domain,
and Fast DDS's localhost discovery then leaves some pairs undiscovered (its initial peers cover a
few participant ids, ``s_maximumInitialPeersRange`` = 4): measured here, both members of a
two-member multi-process formation of ``step_response`` never became ready (30 s) in its private
network namespace, while each member alone did (and each of twelve bare rclpy nodes saw between
1 and 12 of the 12 node names after 25 s, on the host network as in a network namespace).

Exit code: 0 when every member completed, else the first failing member's (1, or 130/143/129 when
interrupted); 2 for a bad formation file (one line).
"""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import yaml

from spacecraft_nodes.errors import ContractError, ScenarioError
from spacecraft_nodes.scenario_base import shipped_file, shipped_names

__all__ = ['Member', 'Formation', 'formation_file', 'load_formation', 'member_command', 'run_formation',
           'is_formation_bag', 'cmd_run_formation', 'cmd_analyze_formation', 'FORMATION_RECORD']

FOLDER = 'formations'
#: the file in a formation's bag directory that says what ran
FORMATION_RECORD = 'formation.yaml'


@dataclass(frozen=True)
class Member:
    name: str                 # also its ROS namespace, /<name>
    scenario: str             # shipped scenario name or path
    overrides: tuple = ()     # --set key=value items
    seed: int | None = None


@dataclass(frozen=True)
class Formation:
    name: str
    description: str
    members: tuple            # of Member, in file order


def formation_file(name_or_path) -> Path | None:
    """The formation file ``name_or_path`` names (a shipped formation or a YAML file whose top
    level is ``formation:``), or None when it names something else (e.g. a scenario)."""
    shipped = shipped_file(FOLDER, name_or_path)
    if shipped is not None and Path(str(name_or_path)).is_file():
        try:
            raw = yaml.safe_load(shipped.read_text(encoding='utf-8'))
        except (OSError, UnicodeDecodeError, yaml.YAMLError, RecursionError):
            return None    # the scenario loader reports what is wrong with the file
        return shipped if isinstance(raw, dict) and set(raw) == {'formation'} else None
    return shipped


def shipped_formations() -> list[str]:
    return shipped_names(FOLDER)


def load_formation(name_or_path, seed: int | None = None) -> Formation:
    """Read and check a formation file; raise :class:`ScenarioError` with one line."""
    from spacecraft_nodes.graph.contract import validate_namespace
    from spacecraft_nodes.scenario import resolve_scenario_path

    path = formation_file(name_or_path)
    if path is None:
        raise ScenarioError(f'formation error: {name_or_path}: no such formation file')
    src = path.name
    try:
        doc = yaml.safe_load(path.read_text(encoding='utf-8'))['formation']
        members = doc['members']
        if not isinstance(members, dict) or len(members) < 2:
            raise ScenarioError(f'formation error: {src}: members: give two or more, name: {{scenario: ...}}')
        base_seed = doc.get('seed') if seed is None else seed
        out = []
        for name, spec in members.items():
            if not isinstance(spec, dict) or not set(spec) <= {'scenario', 'set', 'seed'} or 'scenario' not in spec:
                raise ScenarioError(f'formation error: {src}: members.{name}: expected '
                                    f'{{scenario: NAME, set: {{field: value}}, seed: N}}')
            try:
                ns = validate_namespace(str(name))
            except ContractError as exc:
                raise ScenarioError(f'formation error: {src}: members.{name}: {exc}') from None
            if ns.count('/') != 1:
                raise ScenarioError(f'formation error: {src}: members.{name}: one namespace token')
            resolve_scenario_path(str(spec['scenario']))
            sets = spec.get('set') or {}
            if not isinstance(sets, dict):
                raise ScenarioError(f'formation error: {src}: members.{name}.set: expected a mapping')
            member_seed = spec.get('seed', base_seed) if seed is None else seed
            if member_seed is not None and (isinstance(member_seed, bool) or not isinstance(member_seed, int)):
                raise ScenarioError(f'formation error: {src}: members.{name}.seed: expected an integer')
            out.append(Member(ns[1:], str(spec['scenario']),
                              tuple(f'{k}={json.dumps(v)}' for k, v in sets.items()), member_seed))
        return Formation(str(doc.get('name', path.stem)), str(doc.get('description', '')), tuple(out))
    except ContractError as exc:
        raise ScenarioError(f'formation error: {src}: {exc}') from None
    except (KeyError, TypeError, AttributeError, yaml.YAMLError, OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f'formation error: {src}: malformed formation file ({type(exc).__name__}: {exc})') from None


def member_command(member: Member, bag_dir: Path, *, in_process: bool = False,
                   stall_timeout_s: float = 10.0) -> list[str]:
    """The ``spacecraft run`` command line of one member (in the formation's graph: --expose)."""
    cmd = [sys.executable, '-m', 'spacecraft_nodes.cli', 'run', member.scenario,
           '--namespace', member.name, '--bag', str(bag_dir / member.name), '--expose',
           '--stall-timeout', str(stall_timeout_s)]
    for item in member.overrides:
        cmd += ['--set', item]
    if member.seed is not None:
        cmd += ['--seed', str(member.seed)]
    if in_process:
        cmd.append('--in-process')
    return cmd


def _die_with_parent():   # in the child, between fork and exec
    import ctypes

    try:
        ctypes.CDLL('libc.so.6', use_errno=True).prctl(1, signal.SIGTERM)   # PR_SET_PDEATHSIG
    except OSError:
        pass


def run_formation(formation: Formation, bag_dir: Path, *, in_process: bool = False,
                  stall_timeout_s: float = 10.0, log=None) -> dict:
    """Run every member at once in the current ROS graph (the caller has isolated it); return
    ``{member: exit code}``.  A stop signal (SIGINT, SIGTERM, SIGHUP) is passed on to the members,
    which close their bags as a solo run does."""
    log = log or (lambda m: print(m, file=sys.stderr, flush=True))
    bag_dir.mkdir(parents=True)
    procs = {}
    logs = {}
    received = []
    previous = {}
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        try:
            previous[sig] = signal.signal(sig, lambda signum, _f: received.append(signum))
        except ValueError:   # not the main thread: the caller handles its signals
            break
    try:
        for member in formation.members:
            logs[member.name] = bag_dir / f'{member.name}.out'
            with open(logs[member.name], 'wb') as out:
                procs[member.name] = subprocess.Popen(
                    member_command(member, bag_dir, in_process=in_process, stall_timeout_s=stall_timeout_s),
                    stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.STDOUT,
                    preexec_fn=_die_with_parent)
        log(f'[spacecraft] formation {formation.name!r}: ' + ', '.join(
            f'{m.name} ({m.scenario}, pid {procs[m.name].pid})' for m in formation.members))
        forwarded = set()
        while any(p.poll() is None for p in procs.values()):
            for sig in received:
                if sig not in forwarded:
                    forwarded.add(sig)
                    for p in procs.values():
                        if p.poll() is None:
                            p.send_signal(sig)
            time.sleep(0.05)
    finally:
        for p in procs.values():   # only reached early by an exception of this process
            if p.poll() is None:
                p.terminate()
                try:
                    p.wait(10)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
        for sig, old in previous.items():
            signal.signal(sig, old)
    codes = {name: p.returncode for name, p in procs.items()}
    (bag_dir / FORMATION_RECORD).write_text(yaml.safe_dump({
        'formation': formation.name, 'description': formation.description,
        'members': {m.name: {'scenario': m.scenario, 'set': list(m.overrides), 'seed': m.seed,
                             'namespace': '/' + m.name, 'bag': m.name, 'exit_code': codes[m.name]}
                    for m in formation.members}}, sort_keys=False))
    return codes


def is_formation_bag(path) -> bool:
    return (Path(path) / FORMATION_RECORD).is_file()


def cmd_run_formation(args) -> int:
    """``spacecraft run FORMATION``: the flags that apply to a whole formation are --bag, --seed,
    --expose and --stall-timeout (the members' own fields come from the formation file); the
    members run in-process (module docstring)."""
    from spacecraft_nodes.bag import default_bag_dir
    from spacecraft_nodes.run.isolation import IsolationError, private_graph
    from spacecraft_nodes.run.orchestrator import BagDirError, prepare_bag_dir

    unsupported = [flag for flag, on in (('--set', args.set), ('--namespace', args.namespace != '/'),
                                         ('--topics', args.topics), ('--exclude', args.exclude),
                                         ('--realtime', args.realtime), ('--live', args.live),
                                         ('--hosts', args.hosts != 'single')) if on]
    if unsupported:
        print(f'error: {", ".join(unsupported)}: not for a formation (set the members\' fields in '
              f'its file)', file=sys.stderr)
        return 2
    try:
        formation = load_formation(args.scenario, args.seed)
        bag = prepare_bag_dir(Path(args.bag) if args.bag else default_bag_dir(formation.name))
    except (ScenarioError, BagDirError) as exc:
        print(str(exc) if isinstance(exc, ScenarioError) else f'error: {exc}', file=sys.stderr)
        return 2
    try:
        graph = private_graph(expose=args.expose)
    except IsolationError as exc:
        print(f'[spacecraft] FAILED: {exc}', file=sys.stderr)
        return 1
    print(f'[spacecraft] {graph.describe()}', file=sys.stderr)
    codes = run_formation(formation, bag, in_process=True, stall_timeout_s=args.stall_timeout)
    for name, code in codes.items():
        tail = (bag / f'{name}.out').read_text(errors='replace').strip().splitlines()
        print(f'[spacecraft] member {name}: exit {code}, bag {bag / name}')
        for line in tail[-40:]:
            print(f'  {name} | {line}')
    print(f'[spacecraft] formation bag: {bag}')
    failed = [c for c in codes.values() if c]
    return failed[0] if failed else 0


def analyze_formation(path) -> dict:
    """``{"formation", "members": {name: analysis document}}`` of a formation's bag directory."""
    from spacecraft_nodes.analysis import analyze_run
    from spacecraft_nodes.bag import read_bag

    record = yaml.safe_load((Path(path) / FORMATION_RECORD).read_text()) or {}
    members = {}
    for name, info in (record.get('members') or {}).items():
        bag = Path(path) / str(info.get('bag', name))
        members[name] = analyze_run(read_bag(bag, namespace=info.get('namespace')))
    return {'formation': record.get('formation'), 'members': members}


def cmd_analyze_formation(args) -> int:
    from spacecraft_nodes.analysis import format_text
    from spacecraft_nodes.bag import BagError

    if args.plots or args.namespace:
        print('error: --plots/--namespace: analyse one member\'s bag (BAG/<member>) for those', file=sys.stderr)
        return 2
    try:
        doc = analyze_formation(args.bag[0])
    except (BagError, OSError, yaml.YAMLError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(doc, indent=2, allow_nan=False, default=str))
        return 0
    print(f"formation {doc['formation']!r}: {len(doc['members'])} members")
    for name, member in doc['members'].items():
        print(f'--- {name} ---')
        print(format_text(member))
    return 0
