"""Orchestrator: runs a scenario as a graph of ROS 2 nodes and records it (ROS launch stand-in).

Multi-process mode (default) starts each graph node as its own process
(``python -m spacecraft_nodes.graph.<role>_node --ros-args --params-file ...``) with the scenario's
parameters; ``in_process=True`` builds the same node classes in this process's executor.  In both
modes this process runs the lockstep :class:`~spacecraft_nodes.run.sim_driver.SimDriver` and the
:class:`~spacecraft_nodes.run.recorder.Recorder` in one executor, and:

1. waits until every node reports its endpoints matched (deadline ``ready_timeout_s``);
2. runs the scenario tick by tick to its duration;
3. watches health: a node process that exits is noticed within ``HEALTH_PERIOD_S``, a graph
   that stops making progress for ``stall_timeout_s`` is reported with its unbalanced topics;
4. on normal end, failure or Ctrl-C stops every process (SIGINT, then SIGTERM, then SIGKILL),
   closes the bag (which keeps everything recorded so far) and returns a :class:`RunResult`
   whose ``exit_code`` is 0 (completed), 1 (node failure, stall or no readiness) or 130 (Ctrl-C).
"""
from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import yaml

from spacecraft_nodes import __version__
from spacecraft_nodes.graph.common import graph_executor
from spacecraft_nodes.graph.contract import load_contract
from spacecraft_nodes.graph.trust import RUN_SECRET_ENV
from spacecraft_nodes.run.run_secrets import prepare_run_secrets
from spacecraft_nodes.scenario import Scenario, node_parameters

__all__ = ['RunResult', 'run_scenario', 'scenario_roles', 'scenario_topics', 'scenario_enables', 'graph_environment', 'HEALTH_PERIOD_S']

HEALTH_PERIOD_S = 0.1
DISCOVERY_SETTLE_S = 0.5
# A graph refuses to run beside another on its ROS domain if it sees the other's /clock within
# this long after it started (discovery between processes takes ~0.1 s, but 2.5-3 s in about a
# third of cold starts, measured here); an older graph keeps running.  A run shorter than that
# can finish before it notices: give concurrent runs their own ROS_DOMAIN_ID.
OTHER_GRAPH_WINDOW_S = 5.0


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
    """The node processes of a multi-process run."""

    def __init__(self, roles, params: dict, workdir: Path, log_dir: Path, env: dict):
        contract = load_contract()
        self.procs: dict[str, subprocess.Popen] = {}
        self.logs: dict[str, Path] = {}
        log_dir.mkdir(parents=True, exist_ok=True)
        for role in roles:
            pfile = workdir / f'{role}.params.yaml'
            pfile.write_text(yaml.safe_dump({role: {'ros__parameters': params[role]}}))
            self.logs[role] = log_dir / f'{role}.log'
            with open(self.logs[role], 'wb') as log:
                self.procs[role] = subprocess.Popen(
                    [sys.executable, '-m', contract.roles[role].module, '--ros-args',
                     '-r', f'__node:={role}', '--params-file', str(pfile)],
                    stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT, env=env,
                    preexec_fn=_die_with_parent)

    def dead(self) -> list[tuple[str, int]]:
        return [(r, p.returncode) for r, p in self.procs.items() if p.poll() is not None]

    def tail(self, role: str, lines: int = 8) -> str:
        try:
            text = self.logs[role].read_text(errors='replace').strip().splitlines()
        except OSError:
            return ''
        return '\n'.join(text[-lines:])

    def stop(self, timeout_s: float = 3.0) -> None:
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


def _in_process_nodes(params: dict, roles, context):
    from rclpy.parameter import Parameter

    contract = load_contract()
    nodes = []
    for role in roles:
        overrides = [Parameter(k, value=v) for k, v in params[role].items()]
        nodes.append(contract.roles[role].load_class()(parameter_overrides=overrides, context=context))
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
    """The contract flags (layer overrides) that are on for ``scenario``."""
    enabled = scenario_enables(scenario)
    return [f for f in load_contract().flags() if enabled(f)]


def _role_parameters(scenario: Scenario, roles: list[str], secrets=None) -> dict:
    """Per-role ROS parameters: the scenario's, plus sim time, the list of running roles, the
    contract flags and (``secrets``, :class:`~spacecraft_nodes.run.run_secrets.RunSecrets`) the
    link's key file and run nonce."""
    params = node_parameters(scenario)
    common = {'use_sim_time': True, 'graph_roles': list(roles),
              'contract_flags': ','.join(scenario_flags(scenario))}
    link = secrets.link_parameters() if secrets is not None else {}
    return {role: {**params.get(role, {}), **common,
                   **(link if 'link.security.enabled' in params.get(role, {}) else {})}
            for role in roles}


def run_scenario(scenario: Scenario, bag_dir: str | Path, *, in_process: bool = False,
                 realtime: float | None = None, ready_timeout_s: float = 30.0,
                 stall_timeout_s: float = 10.0, log=None, kill_after_ticks: dict | None = None,
                 roles: list[str] | None = None, replay=None, extra_custom: dict | None = None,
                 admit_only_run: bool = False) -> RunResult:
    """Run ``scenario`` once and record it to ``bag_dir`` (which must not exist yet).

    ``admit_only_run``: the graph shares its ROS domain with participants it did not start (the
    run is exposed, or no private network namespace could be had): every node then admits only
    messages from the run's own participants (:mod:`spacecraft_nodes.graph.trust`), at the cost of
    the slower executor (:func:`~spacecraft_nodes.graph.common.graph_executor`).

    ``kill_after_ticks`` (``{role: tick}``, multi-process only) kills a node with SIGKILL once the
    run has reached that tick: the fault-injection hook of the failure tests.  ``roles`` and
    ``replay`` (a :class:`~spacecraft_nodes.run.replay.ReplaySource`) are used by :func:`replay_bag`.
    """
    import rclpy
    from rclpy.parameter import Parameter

    from spacecraft_nodes.run.recorder import Recorder
    from spacecraft_nodes.run.sim_driver import SimDriver

    log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    bag_dir = Path(bag_dir)
    if bag_dir.exists():
        raise FileExistsError(f'bag directory {bag_dir} exists already; choose another --bag')
    bag_dir.parent.mkdir(parents=True, exist_ok=True)
    security = scenario.link.security
    secrets = prepare_run_secrets(security.enabled, security.key_file or None)  # KeyFileError: bad input
    env = graph_environment()
    env.pop(RUN_SECRET_ENV, None)
    if admit_only_run:
        env.update(secrets.environment())
    for key in ('FASTDDS_DEFAULT_PROFILES_FILE', 'ROS_AUTOMATIC_DISCOVERY_RANGE', 'RMW_IMPLEMENTATION'):
        os.environ.setdefault(key, env[key])
    saved_secret_env = os.environ.pop(RUN_SECRET_ENV, None)
    if admit_only_run:
        os.environ[RUN_SECRET_ENV] = env[RUN_SECRET_ENV]   # the driver, the recorder, in-process nodes
    roles = roles if roles is not None else scenario_roles(scenario)
    params = _role_parameters(scenario, roles, secrets)
    flags = [Parameter('contract_flags', value=','.join(scenario_flags(scenario)))]
    mode = ('replay ' if replay is not None else '') + ('in-process' if in_process else 'multi-process')
    custom = {
        'spacecraft_nodes.version': __version__,
        'spacecraft_nodes.scenario': scenario.to_yaml(),
        'spacecraft_nodes.mode': mode,
        **(extra_custom or {}),
    }
    topics = scenario_topics(scenario)

    context = rclpy.Context()
    rclpy.init(context=context)
    executor = graph_executor(context, checks_publishers=admit_only_run)
    recorder = Recorder(bag_dir, custom, topics=topics, roles=roles, context=context, parameter_overrides=flags)
    procs = None
    nodes = []
    workdir = tempfile.TemporaryDirectory(prefix='spacecraft_run_')
    result = RunResult(1, bag_dir, 0, scenario.n_ticks, 0.0, mode=mode)
    interrupted = False
    t_start = time.monotonic()
    try:
        driver = SimDriver(scenario, recorder, realtime, roles, topics=topics, replay=replay, context=context,
                           parameter_overrides=flags)
        executor.add_node(driver)
        executor.add_node(recorder)
        if in_process:
            nodes = _in_process_nodes(params, roles, context)
            for n in nodes:
                executor.add_node(n)
        else:
            procs = _Processes(roles, params, Path(workdir.name), bag_dir / 'logs', env)

        def failed() -> str:
            if procs is not None:
                dead = procs.dead()
                if dead:
                    role, code = dead[0]
                    tail = procs.tail(role)
                    return (f'node {role!r} exited with code {code} at tick {driver.tick}'
                            + (f'; its last output:\n{tail}' if tail else ''))
            return ''

        # 1. readiness
        deadline = time.monotonic() + ready_timeout_s
        # also give discovery DISCOVERY_SETTLE_S to reveal another graph on this domain
        while not driver.graph_ready() or time.monotonic() - t_start < DISCOVERY_SETTLE_S:
            executor.spin_once(timeout_sec=0.02)
            err = failed() or _other_graph(driver)
            if err:
                raise _RunFailure(err)
            if time.monotonic() > deadline:
                raise _RunFailure('graph not ready after {:.0f} s: {}'.format(
                    ready_timeout_s, '; '.join(driver.not_ready())))
        log(f'[spacecraft] graph ready after {time.monotonic() - t_start:.2f} s ({mode}); '
            f'running {scenario.name!r}: {scenario.n_ticks} ticks of {scenario.sample_time_s} s')

        # 2. run
        killed_at = None
        t_run = time.monotonic()
        driver.start()
        next_health = time.monotonic() + HEALTH_PERIOD_S
        while not driver.finished:
            executor.spin_once(timeout_sec=HEALTH_PERIOD_S)
            now = time.monotonic()
            if now < next_health and not driver.finished:
                continue
            next_health = now + HEALTH_PERIOD_S
            if kill_after_ticks and procs is not None:
                for role, tick in list(kill_after_ticks.items()):
                    if driver.tick >= tick:
                        procs.procs[role].kill()
                        killed_at = time.monotonic()
                        kill_after_ticks.pop(role)
            err = failed() or (_other_graph(driver) if now - t_start < OTHER_GRAPH_WINDOW_S else '')
            if err:
                if killed_at is not None:
                    result.failure_detection_s = time.monotonic() - killed_at
                raise _RunFailure(err)
            if now - driver.last_progress > stall_timeout_s and not driver.finished:
                raise _RunFailure(f'graph stalled at tick {driver.tick} for {stall_timeout_s:.0f} s: '
                                  + '; '.join(driver.imbalances()))
        result.wall_s = time.monotonic() - t_run
        result.exit_code = 0
    except _RunFailure as exc:
        result.error = str(exc)
        result.exit_code = 1
        log(f'[spacecraft] run failed: {exc}')
    except KeyboardInterrupt:
        interrupted = True
        result.exit_code = 130
        result.error = 'interrupted (Ctrl-C)'
        log('[spacecraft] interrupted: stopping the graph and closing the bag')
    finally:
        if not result.wall_s:
            result.wall_s = time.monotonic() - t_start
        try:
            driver.stop()
            result.ticks = driver.ticks_done
        except NameError:
            pass
        if procs is not None:
            procs.stop()
        recorder.close()
        result.messages = dict(recorder.counts)
        for n in nodes:
            n.destroy_node()
        executor.shutdown()
        try:
            driver.destroy_node()
        except NameError:
            pass
        recorder.destroy_node()
        rclpy.try_shutdown(context=context)
        workdir.cleanup()
        secrets.remove()
        if saved_secret_env is None:
            os.environ.pop(RUN_SECRET_ENV, None)
        else:
            os.environ[RUN_SECRET_ENV] = saved_secret_env
    if interrupted:
        log(f'[spacecraft] bag closed at tick {result.ticks}: {bag_dir}')
    return result


class _RunFailure(RuntimeError):
    pass


def _other_graph(driver) -> str:
    """Another lockstep driver on this ROS domain would interleave its /clock with ours -- unless
    the run's roster keeps strangers out, as it does for every run the orchestrator starts."""
    if driver.io.roster.enabled:
        return ''
    if driver.count_publishers('/clock') > 1:
        return (f'another spacecraft graph (a second /clock publisher) is running on '
                f'ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "0")}; give this run its own domain, '
                f'e.g. ROS_DOMAIN_ID=7 spacecraft run ...')
    return ''
