"""Orchestrator: runs a scenario as a graph of ROS 2 nodes and records it (ROS launch stand-in).

Multi-process mode (default) starts each graph node as its own process with the scenario's
parameters: forked from this process where that is safe, else spawned as
``python -m spacecraft_nodes.graph.<role>_node --ros-args --params-file ...``
(:mod:`spacecraft_nodes.run.forkserver`); ``in_process=True`` builds the same node classes in
this process's executor.  In both modes this process runs the lockstep
:class:`~spacecraft_nodes.run.sim_driver.SimDriver` and the
:class:`~spacecraft_nodes.run.recorder.Recorder` in one executor, and:

1. waits until every node reports its endpoints matched (deadline ``ready_timeout_s``);
2. runs the scenario tick by tick to its duration;
3. watches health: a node process that exits is noticed within ``HEALTH_PERIOD_S``, a graph
   that stops making progress for ``stall_timeout_s`` is reported with its unbalanced topics;
4. on Ctrl-C, SIGTERM or SIGHUP lets the tick in progress complete first (its samples reach the
   bag; at most ``TICK_DRAIN_S``), starting no new one;
5. on normal end, failure, Ctrl-C, SIGTERM or SIGHUP stops every process (SIGINT, then SIGTERM,
   then SIGKILL), closes the bag (which keeps everything recorded so far) and returns a
   :class:`RunResult` whose ``exit_code`` is 0 (completed), 1 (node failure, stall or no
   readiness), 130 (Ctrl-C), 143 (SIGTERM) or 129 (SIGHUP).

``namespace`` (``spacecraft run --namespace sc1``) puts the whole graph in that ROS namespace: the
node processes get ``-r __ns:=/sc1`` (in-process nodes, the driver and the recorder the node's
``namespace``), so every contract topic but the global ones (graph/contract.py) is
``/sc1/...``, ``/sc1/clock`` included, and runs in other namespaces of the same ROS domain are
other graphs; the bag records the names in the namespace.

If this process itself is killed (SIGKILL), the recorder has pushed its bag to the disk at least
every :data:`~spacecraft_nodes.run.recorder.SYNC_PERIOD_S`; ``spacecraft bag recover`` (or the next
``analyze``) rebuilds it.
"""
from __future__ import annotations

import contextlib
import ctypes
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import yaml

from spacecraft_nodes import __version__
from spacecraft_nodes.errors import BagDirError, BagWriteError
from spacecraft_nodes.graph.ack_channel import RECORD_TOPICS_ENV, AckChannels
from spacecraft_nodes.graph.common import graph_executor, prepare_log_calls, spin_period
from spacecraft_nodes.graph.contract import DEFAULT_NAMESPACE, load_contract, validate_namespace
from spacecraft_nodes.graph.trust import RUN_SECRET_ENV
from spacecraft_nodes.run import forkserver, isolation
from spacecraft_nodes.run.run_secrets import prepare_run_secrets
from spacecraft_nodes.scenario import Scenario, node_parameters

__all__ = ['RunResult', 'run_scenario', 'BagDirError', 'prepare_bag_dir', 'EXIT_INTERRUPTED', 'scenario_roles', 'scenario_topics', 'scenario_enables', 'graph_environment', 'HEALTH_PERIOD_S']

HEALTH_PERIOD_S = 0.1
#: the ROS objects of runs that left them to the process's exit (run_scenario, release_middleware)
LEFT_TO_PROCESS_EXIT: list = []
# Before its first tick a graph gives discovery this long (from its start) to reveal another
# graph's /clock on the same ROS domain, so that a second graph is refused before it interleaves
# its ticks with the first one's (``_other_graph``).  Only where another graph can be seen: not in
# the run's own network namespace (isolation.enter_private_network: nothing outside reaches it),
# nor when the run's roster admits only its own participants (the check is off then).
DISCOVERY_SETTLE_S = 0.5
# A graph refuses to run beside another on its ROS domain if it sees the other's /clock within
# this long after it started (discovery between processes takes ~0.1 s, but 2.5-3 s in about a
# third of cold starts, measured here); an older graph keeps running.  A run shorter than that
# can finish before it notices: give concurrent runs their own ROS_DOMAIN_ID.
OTHER_GRAPH_WINDOW_S = 5.0
# On a stop signal, how long the tick whose /clock is out may take to complete (a tick takes
# milliseconds; a node that has stopped answering must not hold the bag open).
TICK_DRAIN_S = 2.0


@dataclass
class RunResult:
    exit_code: int
    bag_dir: Path
    ticks: int
    n_ticks: int
    wall_s: float
    messages: dict = field(default_factory=dict)
    error: str = ''
    mode: str = 'multi-process'
    failure_detection_s: float | None = None  # kill_after_ticks only: time from kill to detection

    @property
    def ok(self) -> bool:
        return self.exit_code == 0

    @property
    def ticks_per_s(self) -> float:
        return self.ticks / self.wall_s if self.wall_s > 0 else float('nan')


def graph_environment(env: dict | None = None) -> dict:
    """Environment for the graph: the shipped Fast DDS profile and localhost discovery, unless set."""
    env = dict(os.environ if env is None else env)
    profile = resources.files('spacecraft_nodes') / 'config' / 'fastdds_profile.xml'
    env.setdefault('FASTDDS_DEFAULT_PROFILES_FILE', str(profile))
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    return env


def _die_with_parent():  # runs in the child between fork and exec
    try:
        ctypes.CDLL('libc.so.6', use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass


class _Processes:
    """The node processes of a multi-process run, forked from this process where that is safe
    (the node modules imported once here, :mod:`spacecraft_nodes.run.forkserver`), else spawned
    as ``python -m <module> --ros-args ...``; ``method`` says which ('fork' or 'subprocess').

    ``deferred``: the log directory ``log_dir`` (inside the bag) cannot be made yet.  Spawned
    processes then start only at :meth:`start`; forked ones are forked here, at once -- the
    orchestrator forks before its ``rclpy.init``, after which forking is unsafe, and they start
    their nodes while it builds its own -- writing their logs in a staging directory beside the
    bag (``.<bag>.logs-*``, same file system), which :meth:`start` renames into place (the files
    stay open across the rename: nothing written is lost).  If this process is killed before
    that, the staging directory is left beside the bag.

    ``ack_channels``: each node gets an inherited socket for its lockstep acks
    (:mod:`spacecraft_nodes.graph.ack_channel`), on the forked and the spawned path alike; only
    where the driver runs beside the processes (not for a segment of ``--hosts`` started apart).
    ``record_topics``: each role's topics that the recorder takes from its ack channel."""

    def __init__(self, roles, params: dict, workdir: Path, log_dir: Path, env: dict, hosts=None,
                 deferred: bool = False, namespace: str = DEFAULT_NAMESPACE,
                 ack_channels: bool = False, record_topics: dict | None = None):
        contract = load_contract()
        self.procs: dict = {}
        self.logs: dict[str, Path] = {}
        self.log_dir = log_dir
        # each node's ack socket (graph/ack_channel.py), inherited; only where the driver runs
        self.acks = AckChannels() if ack_channels else None
        self.fork_refusal = forkserver.fork_refusal()
        self.method = 'subprocess' if self.fork_refusal else 'fork'
        self._staging = None
        if self.method == 'fork' and deferred:
            self._staging = Path(tempfile.mkdtemp(prefix=f'.{log_dir.parent.name}.logs-',
                                                  dir=log_dir.parent.parent))
        self._specs = {}
        for role in roles:
            pfile = workdir / f'{role}.params.yaml'
            # keyed by the node's fully qualified name: a bare 'plant' matches only /plant
            key = role if namespace == DEFAULT_NAMESPACE else f'{namespace}/{role}'
            pfile.write_text(yaml.safe_dump({key: {'ros__parameters': params[role]}}))
            self.logs[role] = (self._staging or log_dir) / f'{role}.log'
            role_env = env if hosts is None else hosts.environment(role, env)
            ack_fd = None if self.acks is None else self.acks.create(role)
            if ack_fd is not None:
                role_env = {**role_env, **self.acks.environment(role),
                            RECORD_TOPICS_ENV: ','.join(sorted((record_topics or {}).get(role, ())))}
            self._specs[role] = forkserver.ChildSpec(
                contract.roles[role].module, ['--ros-args', '-r', f'__node:={role}', '-r', f'__ns:={namespace}',
                                             '--params-file', str(pfile)],
                env=role_env, log=self.logs[role],
                preexec=_die_with_parent if hosts is None else hosts.preexec(role),
                pass_fds=() if ack_fd is None else (ack_fd,))
        if self.method == 'fork':
            forkserver.preload(spec.module for spec in self._specs.values())
            if not deferred:
                log_dir.mkdir(parents=True, exist_ok=True)
            self.procs = {role: forkserver.fork(spec) for role, spec in self._specs.items()}
            self._specs = {}
            self._release_child_ends()
        if not deferred:
            self.start()

    def start(self) -> None:
        """Move the forked processes' logs into ``log_dir``, or spawn the processes (once)."""
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self._unstage()
        for role, spec in self._specs.items():
            self.procs[role] = forkserver.spawn(spec)
        self._specs = {}
        self._release_child_ends()

    def _release_child_ends(self) -> None:
        """Close this process's copy of each started child's ack socket end."""
        if self.acks is not None:
            for role in self.procs:
                self.acks.spawned(role)

    def _unstage(self) -> None:
        if self._staging is None:
            return
        staging, self._staging = self._staging, None
        if self.log_dir.parent.is_dir():
            for role, path in self.logs.items():
                target = self.log_dir / path.name
                with contextlib.suppress(FileNotFoundError):
                    os.rename(path, target)
                self.logs[role] = target
        shutil.rmtree(staging, ignore_errors=True)

    def dead(self) -> list[tuple[str, int]]:
        return [(r, p.returncode) for r, p in self.procs.items() if p.poll() is not None]

    def tail(self, role: str, lines: int = 8) -> str:
        try:
            text = self.logs[role].read_text(errors='replace').strip().splitlines()
        except OSError:
            return ''
        return '\n'.join(text[-lines:])

    def stop(self, timeout_s: float = 3.0) -> None:
        """End every process (SIGINT, then SIGTERM, then SIGKILL); logs still staged (the run
        failed before :meth:`start`) go into ``log_dir`` if the bag exists, else are removed."""
        try:
            self._end(timeout_s)
        finally:
            if self.acks is not None:
                self.acks.close()
        if self._staging is not None and self.log_dir.parent.is_dir():
            self.log_dir.mkdir(exist_ok=True)
        self._unstage()

    def _end(self, timeout_s: float) -> None:
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            alive = [p for p in self.procs.values() if p.poll() is None]
            if not alive:
                return
            for p in alive:
                try:
                    p.send_signal(sig)
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + timeout_s
            for p in alive:
                try:
                    p.wait(max(0.0, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    pass


def _in_process_nodes(params: dict, roles, context, namespace: str = DEFAULT_NAMESPACE):
    from rclpy.parameter import Parameter

    contract = load_contract()
    nodes = []
    for role in roles:
        overrides = [Parameter(k, value=v) for k, v in params[role].items()]
        nodes.append(contract.roles[role].load_class()(parameter_overrides=overrides, context=context,
                                                       namespace=namespace))
    return nodes


def scenario_enables(scenario: Scenario):
    """``enabled(path)``: is the scenario field at dotted ``path`` true (``enabled_by`` rules)."""
    def enabled(path: str) -> bool:
        node = scenario
        for part in path.split('.'):
            node = getattr(node, part, None)
            if node is None:
                return False
        return bool(node)

    return enabled


def scenario_roles(scenario: Scenario) -> list[str]:
    """The graph roles that run for ``scenario`` (always-on ones, plus those it enables)."""
    return load_contract().graph_roles(scenario_enables(scenario))


def scenario_topics(scenario: Scenario) -> list[str]:
    """The contract topics that exist in a run of ``scenario``."""
    return [t.name for t in load_contract().active_topics(scenario_enables(scenario))]


def scenario_flags(scenario: Scenario) -> list[str]:
    """The contract flags (the layers' topic overrides) that are on for ``scenario``."""
    enabled = scenario_enables(scenario)
    return [f for f in load_contract().flags() if enabled(f)]


def _role_parameters(scenario: Scenario, roles: list[str], secrets=None, hosts=None) -> dict:
    """Per-role ROS parameters: the scenario's, plus the list of running roles (with ``hosts``,
    the segments of :mod:`spacecraft_nodes.run.hosts`, those the role can reach), the contract
    flags and (``secrets``, :class:`~spacecraft_nodes.run.run_secrets.RunSecrets`) the link's key
    file and run nonce for the roles that take them.

    ``use_sim_time`` is off: every node takes the simulation time from the messages themselves
    (``/clock``, the stamps) and none reads its ROS clock, while sim time would give each node a
    second ``/clock`` subscription (rclpy's TimeSource) that costs a callback per tick in every
    node -- about a fifth of a tick's CPU time, measured with ``scripts/bench_graph.py``."""
    params = node_parameters(scenario)
    common = {'use_sim_time': False, 'graph_roles': list(roles),
              'contract_flags': ','.join(scenario_flags(scenario))}
    link = secrets.link_parameters() if secrets is not None else {}
    return {role: {**params.get(role, {}), **common,
                   **({'graph_roles': hosts.graph_roles(role)} if hosts is not None else {}),
                   **({k: v for k, v in link.items() if k in params.get(role, {})})}
            for role in roles}


class _RunFailure(RuntimeError):
    pass


class _StopSignal(KeyboardInterrupt):
    """Ctrl-C, SIGTERM or SIGHUP: end the run early, the bag closed and everything kept."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


# what ends a run early, and the exit code it gets (128 + signal number, as a shell reports it)
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
EXIT_INTERRUPTED = {signal.SIGINT: 130, signal.SIGTERM: 143, signal.SIGHUP: 129}


@contextlib.contextmanager
def _stop_signals(received: list):
    """While inside, SIGINT, SIGTERM and SIGHUP only append their number to ``received``.

    The run's loops look at it between two ``spin_once`` calls and raise :class:`_StopSignal`:
    an exception raised by the handler itself could surface inside an executor callback (C++
    frames) or half-way through closing the bag.  Installed before ``rclpy.init`` (whose own
    handlers chain to these); only the main thread can install handlers.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {sig: signal.signal(sig, lambda signum, _frame: received.append(signum))
                for sig in STOP_SIGNALS}
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def prepare_bag_dir(bag_dir: str | Path) -> Path:
    """Check that ``bag_dir`` can be created (its parent is made); raise :class:`BagDirError`."""
    bag_dir = Path(bag_dir)
    if bag_dir.exists() or bag_dir.is_symlink():
        raise BagDirError(f'bag directory {bag_dir} exists already; choose another --bag')
    blocking = next((p for p in bag_dir.parents if p.exists() and not p.is_dir()), None)
    if blocking is not None:
        raise BagDirError(f'bag directory {bag_dir}: cannot create it ({blocking} is a file, not a directory)')
    try:
        bag_dir.parent.mkdir(parents=True, exist_ok=True)
        if not os.access(bag_dir.parent, os.W_OK | os.X_OK):
            raise PermissionError('not writable')
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise BagDirError(f'bag directory {bag_dir}: cannot create it ({reason})') from None
    return bag_dir


class _GraphRun:
    """One run of a scenario: :meth:`start` builds the graph, :meth:`wait_ready` and
    :meth:`run_to_end` drive it, :meth:`stop` takes down whatever :meth:`start` built."""

    def __init__(self, scenario: Scenario, bag_dir: Path, *, in_process, realtime, ready_timeout_s,
                 stall_timeout_s, log, kill_after_ticks, roles, replay, extra_custom, admit_only_run=False,
                 hosts=None, secrets=None, observer=None,
                 selection=None, namespace=DEFAULT_NAMESPACE, release_middleware=True):
        self.scenario = scenario
        self.namespace = namespace
        self.hosts = hosts
        self.observer = observer
        self.selection = selection
        self.admit_only_run = admit_only_run
        self.release_middleware = release_middleware
        self.bag_dir = bag_dir
        self.in_process = in_process
        self.realtime = realtime
        self.ready_timeout_s = ready_timeout_s
        self.stall_timeout_s = stall_timeout_s
        self.log = log
        self.kill_after_ticks = dict(kill_after_ticks or {})
        self.roles = roles if roles is not None else scenario_roles(scenario)
        self.replay = replay
        self.mode = ('replay ' if replay is not None else '') + ('in-process' if in_process else 'multi-process')
        if hosts is not None:
            self.mode += f', hosts {hosts.label} (discovery {hosts.discovery})'
        self.custom = {
            'spacecraft_nodes.version': __version__,
            'spacecraft_nodes.scenario': scenario.to_yaml(),
            'spacecraft_nodes.mode': self.mode,
            **({'spacecraft_nodes.namespace': namespace} if namespace != DEFAULT_NAMESPACE else {}),
            **(extra_custom or {}),
        }
        self.topics = scenario_topics(scenario)
        self.result = RunResult(1, bag_dir, 0, scenario.n_ticks, 0.0, mode=self.mode)
        self.context = self.executor = self.recorder = self.driver = self.procs = self.workdir = None
        self.secrets = secrets
        self._saved_secret_env = None
        self.nodes = []
        self.t_start = time.monotonic()
        self._killed_at = None
        self.signals: list[int] = []  # stop signals received (see _stop_signals)
        self.bag_failure = None       # the BagWriteError that ended the run, if one did

    # -- start ----------------------------------------------------------------------------------
    def start(self) -> None:
        import rclpy
        from rclpy.executors import Executor
        from rclpy.parameter import Parameter

        from spacecraft_nodes.run.recorder import Recorder, recorded_by_call
        from spacecraft_nodes.run.sim_driver import SimDriver

        if self.hosts is not None:   # the segments' namespaces; this process is the link's
            self.hosts.open()
        security = self.scenario.link.security
        # the run's secrets: link keys (link.security) and, when the graph shares its domain, the
        # run secret by which its participants prove they belong (graph/trust.py)
        if self.secrets is None:
            self.secrets = prepare_run_secrets(security.enabled, security.key_file or None)
        env = graph_environment()
        env.pop(RUN_SECRET_ENV, None)
        if self.admit_only_run:
            env.update(self.secrets.environment())
        for key in ('FASTDDS_DEFAULT_PROFILES_FILE', 'ROS_AUTOMATIC_DISCOVERY_RANGE', 'RMW_IMPLEMENTATION'):
            os.environ.setdefault(key, env[key])
        self._saved_secret_env = os.environ.pop(RUN_SECRET_ENV, None)
        if self.admit_only_run:   # the driver, the recorder and in-process nodes read it here
            os.environ[RUN_SECRET_ENV] = env[RUN_SECRET_ENV]
        link_secrets = self.secrets if security.enabled else None
        params = _role_parameters(self.scenario, self.roles, link_secrets, self.hosts)
        flags = [Parameter('contract_flags', value=','.join(scenario_flags(self.scenario)))]
        # the roles that hand the recorder what they publish, not over DDS (recorder.py): the
        # driver, the nodes of this process, the node processes with an ack channel
        local = self.roles if self.hosts is None else self.hosts.local_roles(self.roles)
        by_call = {'sim_driver', *local}
        contract = load_contract().resolved(scenario_flags(self.scenario))
        by_channel = recorded_by_call(contract, {*self.roles, 'sim_driver', 'recorder'}, by_call)
        record_topics = {r: [t for t in by_channel if r in contract.topic(t).publishers] for r in local}
        if not self.in_process:   # before rclpy.init here: the node processes may then be forked
            self.workdir = tempfile.TemporaryDirectory(prefix='spacecraft_run_')
            self.procs = _Processes(local, params, Path(self.workdir.name), self.bag_dir / 'logs', env,
                                    self.hosts, deferred=True, namespace=self.namespace, ack_channels=True,
                                    record_topics=record_topics)
        prepare_log_calls()   # (the node modules are loaded; the node processes not yet forked)
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.executor = graph_executor(self.context, checks_publishers=self.admit_only_run)
        try:
            self.recorder = Recorder(self.bag_dir, self.custom, topics=self.topics, roles=self.roles,
                                     selection=self.selection, local_roles=by_call, namespace=self.namespace,
                                     context=self.context, parameter_overrides=flags)
        except OSError as exc:
            raise BagDirError(f'bag directory {self.bag_dir}: cannot write it ({exc.strerror or exc})') from None
        self.driver = SimDriver(self.scenario, self.recorder, self.realtime, self.roles, topics=self.topics,
                                replay=self.replay, context=self.context, parameter_overrides=flags,
                                namespace=self.namespace)
        self.executor.add_node(self.driver)
        self.executor.add_node(self.recorder)
        # what this process publishes reaches the recorder by call, not over DDS (recorder.py)
        self.driver.io.record_by_call(self.recorder.take, self.recorder.by_call)
        if self.in_process:
            self.nodes = _in_process_nodes(params, self.roles, self.context, self.namespace)
            for n in self.nodes:
                self.driver.attach_local(n.io)   # acks by call, not over DDS
                n.io.record_by_call(self.recorder.take, self.recorder.by_call)
                self.executor.add_node(n)
        else:   # the bag exists: their log directory can be made
            if self.hosts is not None:
                self.hosts.start_discovery(self.bag_dir / 'logs')
            self.procs.start()
            self.driver.attach_ack_channels(self.procs.acks,
                                            events_executor=not isinstance(self.executor, Executor))
        if self.observer is not None:
            self.observer.attach(self.context, self.topics)
        self._check_signals()

    # -- run ------------------------------------------------------------------------------------
    def _failed(self) -> str:
        if self.procs is not None:
            dead = self.procs.dead()
            if dead:
                role, code = dead[0]
                tail = self.procs.tail(role)
                return (f'node {role!r} exited with code {code} at tick {self.driver.tick}'
                        + (f'; its last output:\n{tail}' if tail else ''))
        return ''

    def wait_ready(self) -> None:
        """Spin until every node reports its endpoints matched (and, where another graph could
        share the domain, discovery had ``DISCOVERY_SETTLE_S`` to reveal it)."""
        driver, t_start = self.driver, self.t_start
        deadline = time.monotonic() + self.ready_timeout_s
        settle_s = 0.0 if driver.io.roster.enabled or isolation.in_private_network() else DISCOVERY_SETTLE_S
        while not driver.graph_ready() or time.monotonic() - t_start < settle_s:
            self.executor.spin_once(timeout_sec=0.02)
            self._check_signals()
            err = self._failed() or _other_graph(driver)
            if err:
                raise _RunFailure(err)
            if time.monotonic() > deadline:
                raise _RunFailure('graph not ready after {:.0f} s: {}'.format(
                    self.ready_timeout_s, '; '.join(driver.not_ready())))
        started = ''
        if self.procs is not None and self.procs.procs:
            started = ('; node processes forked' if self.procs.method == 'fork'
                       else f'; node processes spawned ({self.procs.fork_refusal})')
        self.log(f'[spacecraft] graph ready after {time.monotonic() - t_start:.2f} s ({self.mode}{started}); '
                 f'running {self.scenario.name!r}: {self.scenario.n_ticks} ticks of {self.scenario.sample_time_s} s')

    def run_to_end(self) -> None:
        """Tick to the scenario's end, checking the graph's health, the stop signals and the
        observer's end request every HEALTH_PERIOD_S (the executor serves the ticks in between,
        :func:`~spacecraft_nodes.graph.common.spin_period`)."""
        from rclpy.task import Future

        driver = self.driver
        t_run = time.monotonic()
        period = None   # the future that ends the period being spun: done when the run ends
        on_finished = driver.on_finished

        def finish():
            if on_finished is not None:
                on_finished()
            if period is not None and not period.done():
                period.set_result(True)
        driver.on_finished = finish
        driver.start()
        while not driver.finished:
            # (a future per period: rclpy 9.1.2 leaves each spin's done callback on its future)
            period = Future(executor=self.executor)
            spin_period(self.executor, HEALTH_PERIOD_S, period)
            if self.recorder.write_failure is not None:   # the driver has stopped ticking
                raise self.recorder.write_failure
            self._check_signals()
            if self.observer is not None and self.observer.end_requested():
                self._complete_tick_in_progress()
                break
            self._check_health(time.monotonic())
        self.result.wall_s = time.monotonic() - t_run

    def _check_signals(self) -> None:
        if self.signals:
            self._complete_tick_in_progress()
            raise _StopSignal(self.signals[0])

    def _complete_tick_in_progress(self) -> None:
        """Stop advancing, and spin until the graph is quiescent (the tick's samples recorded), a
        node has died, or ``TICK_DRAIN_S`` has passed: a bag closed on a signal then ends on a
        whole tick, with no sample of its last published /clock still in flight."""
        driver = self.driver
        if driver is None or self.executor is None or driver.tick < 0 or driver.finished:
            return
        driver.stop()
        deadline = time.monotonic() + TICK_DRAIN_S
        while not driver.quiescent() and time.monotonic() < deadline and not self._failed():
            self.executor.spin_once(timeout_sec=0.02)

    def _check_health(self, now: float) -> None:
        driver = self.driver
        if self.kill_after_ticks and self.procs is not None:
            for role, tick in list(self.kill_after_ticks.items()):
                if driver.tick >= tick:
                    self.procs.procs[role].kill()
                    self._killed_at = time.monotonic()
                    self.kill_after_ticks.pop(role)
        err = self._failed() or (_other_graph(driver) if now - self.t_start < OTHER_GRAPH_WINDOW_S else '')
        if err:
            if self._killed_at is not None:
                self.result.failure_detection_s = time.monotonic() - self._killed_at
            raise _RunFailure(err)
        if now - driver.last_progress > self.stall_timeout_s and not driver.finished:
            lagging = driver.barrier.lagging_roles()
            raise _RunFailure(f'graph stalled at tick {driver.tick} for {self.stall_timeout_s:g} s'
                              + (f', waiting for {", ".join(lagging)}' if lagging else '') + ': '
                              + '; '.join(driver.imbalances()))

    # -- stop -----------------------------------------------------------------------------------
    def _release(self, ros_object, release) -> None:
        """``release()`` a ROS object of the run, or keep it (a collected node would be destroyed)
        for the process's exit (:func:`run_scenario`, ``release_middleware``)."""
        if self.release_middleware:
            release()
        else:
            LEFT_TO_PROCESS_EXIT.append(ros_object)

    def _bag_failed(self, exc: BagWriteError) -> None:
        """The bag could not be written: the run fails with that one line (exit code 1)."""
        self.bag_failure = exc
        self.result.exit_code = 1
        self.result.error = str(exc)

    def stop(self) -> None:
        """Stop the graph and close the bag.  Each step releases its resource once, so this is safe
        after a :meth:`start` that failed half-way and may be called again if it was interrupted."""
        import rclpy

        if not self.result.wall_s:
            self.result.wall_s = time.monotonic() - self.t_start
        if self.driver is not None:
            self.driver.stop()
            self.result.ticks = self.driver.ticks_done
        if self.procs is not None:
            self.procs.stop()
            self.procs = None
        if self.recorder is not None:
            try:
                self.recorder.close()
            except BagWriteError as exc:   # (the rest is still released)
                self._bag_failed(exc)
            self.result.messages = dict(self.recorder.counts)
        if self.observer is not None:
            self.observer, observer = None, self.observer
            observer.detach()
        while self.nodes:
            self.nodes.pop().destroy_node()
        if self.executor is not None:
            self.executor, executor = None, self.executor
            self._release(executor, executor.shutdown)
        for name in ('driver', 'recorder'):
            node = getattr(self, name)
            if node is not None:
                setattr(self, name, None)
                self._release(node, node.destroy_node)
        if self.context is not None:
            self.context, context = None, self.context
            self._release(context, lambda: rclpy.try_shutdown(context=context))
        if self.workdir is not None:
            self.workdir, workdir = None, self.workdir
            workdir.cleanup()
        if self.secrets is not None:
            self.secrets, secrets = None, self.secrets
            secrets.remove()
            os.environ.pop(RUN_SECRET_ENV, None)
            if self._saved_secret_env is not None:
                os.environ[RUN_SECRET_ENV] = self._saved_secret_env
        if self.hosts is not None:   # after the node processes, which live in its namespaces
            self.hosts, hosts = None, self.hosts
            hosts.close()


def run_scenario(scenario: Scenario, bag_dir: str | Path, *, in_process: bool = False,
                 realtime: float | None = None, ready_timeout_s: float = 30.0,
                 stall_timeout_s: float = 10.0, log=None, kill_after_ticks: dict | None = None,
                 roles: list[str] | None = None, replay=None, extra_custom: dict | None = None,
                 admit_only_run: bool = False, hosts=None, secrets=None, observer=None,
                 selection=None, namespace: str = DEFAULT_NAMESPACE,
                 release_middleware: bool = True) -> RunResult:
    """Run ``scenario`` once and record it to ``bag_dir`` (which must not exist yet).

    ``hosts``: a :class:`~spacecraft_nodes.run.hosts.SplitHosts` puts each node process in its
    segment's network namespace (``--hosts split``); a :class:`~spacecraft_nodes.run.hosts.HostSegment`
    of the link starts only the network node here, the other segments' nodes being started on
    their hosts (``--hosts link``).  Either needs ``admit_only_run`` and multi-process mode, and
    is opened and closed by the run.  ``secrets``: the run's
    :class:`~spacecraft_nodes.run.run_secrets.RunSecrets` when the hosts share them (default: fresh).

    ``admit_only_run``: the graph shares its ROS domain with participants it did not start (the
    run is exposed, or no private network namespace could be had): every node then admits only
    messages from the run's own participants (:mod:`spacecraft_nodes.graph.trust`), at the cost of
    the slower executor (:func:`~spacecraft_nodes.graph.common.graph_executor`).

    ``kill_after_ticks`` (``{role: tick}``, multi-process only) kills a node with SIGKILL once the
    run has reached that tick: the fault-injection hook of the failure tests.  ``roles`` and
    ``replay`` (a :class:`~spacecraft_nodes.run.replay.ReplaySource`) are used by :func:`replay_bag`.
    ``selection`` (a :class:`~spacecraft_nodes.run.recorder.TopicSelection`) is what the bag keeps;
    one that names a topic the run does not record raises :class:`~spacecraft_nodes.errors.BagError`.
    Ctrl-C, SIGTERM and SIGHUP end the run early with the bag closed (exit code
    :data:`EXIT_INTERRUPTED`); a bag directory that cannot be created raises :class:`BagDirError`.

    ``observer`` watches the run from this process (the live view, :mod:`spacecraft_nodes.live`):
    ``observer.attach(context, topics)`` is called once the graph's ROS context is up (before the
    first tick), ``observer.detach()`` before it shuts down, and ``observer.end_requested()``
    between two spins; when it returns True the run ends as at its natural end (tick in progress
    completed, bag closed, exit 0).  It only reads the graph and may publish on ``/sim/command``.

    ``namespace``: the ROS namespace of the whole graph (module docstring); raises
    :class:`~spacecraft_nodes.errors.ContractError` when it is not a valid one.

    ``release_middleware=False`` leaves this process's ROS context, its driver and recorder
    nodes and so its DDS participant to the end of the process (kept in
    :data:`LEFT_TO_PROCESS_EXIT`), for a caller whose process ends right after the run (the
    ``spacecraft run`` command): Fast DDS 3.2 can deadlock destroying a participant while its
    discovery thread removes the endpoints of node processes that have just exited
    (``DomainParticipant::set_listener`` against ``on_writer_discovery``), and the run would
    never return.  The bag and the node processes are closed and stopped either way.
    """
    namespace = validate_namespace(namespace)
    log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    if hosts is not None and (in_process or not admit_only_run):
        raise ValueError('a split run needs separate node processes and the roster (admit_only_run)')
    if selection is not None:
        recorded = {t.name for t in load_contract().recorded()}
        selection.check([t for t in scenario_topics(scenario) if t in recorded])
    bag_dir = prepare_bag_dir(bag_dir)
    run = _GraphRun(scenario, bag_dir, in_process=in_process, realtime=realtime,
                    ready_timeout_s=ready_timeout_s, stall_timeout_s=stall_timeout_s, log=log,
                    kill_after_ticks=kill_after_ticks, roles=roles, replay=replay, extra_custom=extra_custom,
                    admit_only_run=admit_only_run, hosts=hosts, secrets=secrets, observer=observer,
                    selection=selection, namespace=namespace, release_middleware=release_middleware)
    result = run.result
    interrupted = False
    with _stop_signals(run.signals):
        try:
            run.start()
            run.wait_ready()
            run.run_to_end()
            result.exit_code = 0
        except _RunFailure as exc:
            result.error = str(exc)
            result.exit_code = 1
            log(f'[spacecraft] run failed: {exc}')
        except BagWriteError as exc:   # the disk is full, an I/O error: the graph stops
            run._bag_failed(exc)
        except KeyboardInterrupt as exc:  # _StopSignal, or SIGINT outside the main thread
            interrupted = True
            signum = exc.signum if isinstance(exc, _StopSignal) else signal.SIGINT
            result.exit_code = EXIT_INTERRUPTED[signum]
            name = 'Ctrl-C' if signum == signal.SIGINT else signal.Signals(signum).name
            result.error = f'interrupted ({name})'
            log(f'[spacecraft] interrupted ({name}): stopping the graph and closing the bag')
        finally:
            run.stop()  # further signals are only noted: closing the bag always completes
    if run.bag_failure is not None:
        log(f'[spacecraft] run failed: {result.error}')
    if interrupted:
        log(f'[spacecraft] bag closed at tick {result.ticks}: {bag_dir}')
    return result


def _other_graph(driver) -> str:
    """Another lockstep driver in this run's namespace on this ROS domain would interleave its
    clock with ours -- unless the run's roster keeps strangers out (``admit_only_run``).  A graph in
    another namespace has a clock of its own (``/sc2/clock``) and is no concern."""
    if driver.io.roster.enabled:
        return ''
    clock = driver.io.contract.topic('/clock').ros_name
    if driver.count_publishers(clock) > 1:
        where = driver.get_namespace()
        return (f'another spacecraft graph (a second {driver.resolve_topic_name(clock)} publisher) is running '
                f'on ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "0")}'
                + ('' if where == DEFAULT_NAMESPACE else f' in namespace {where}')
                + '; give this run its own domain or namespace, e.g. ROS_DOMAIN_ID=7 spacecraft run ... '
                  'or spacecraft run ... --namespace sc2')
    return ''
