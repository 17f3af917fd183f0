#!/usr/bin/env python3
"""Lockstep throughput of the attitude loop, in one run (ticks per second):

  (a) the pure core loop (spacecraft_nodes.core.loop.simulate_loop: numpy only),
  (b) the node graph in one process (EventsExecutor, the recorder writing the bag),
  (c) the node graph as separate processes (plant, network, controller + orchestrator),

and, beside (b) and (c), the bare rclpy chain with the same hops as one graph tick (the
middleware's limit): the driver sends a Float64MultiArray round the ring driver -> plant ->
network -> controller -> network -> plant -> driver (the tick's /clock, measurement, relayed
measurement, torque command, relayed command and the plant's ack), one topic per hop, reliable
QoS depth 1, the EventsExecutor spun as the graph's processes spin theirs (``spin_period``), the
shipped Fast DDS profile; in one process, or with the three relays as processes of their own.

Usage:  .venv/bin/python scripts/bench_graph.py [--duration-s 300] [--repeat 3]
Prints the median of the repeats and the ratios side by side (the graph's rate over the bare
chain's, measured in the same run: on a busy machine only the ratios mean much).  Graph start-up
(process launch, discovery) is reported separately and not counted in the tick rate.  Beside the
rates it prints the CPU time one tick costs (every thread of every process of the run, summed,
while the ticks run): on a machine shared with other work the rates follow the load, the CPU cost
of a tick much less, so the CPU ratio is the steadier of the two.
"""
from __future__ import annotations

import argparse
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


# -- the bare rclpy chain: the middleware's own limit for the graph's tick -------------------------
#: The hops of one graph tick, in order (sender, receiver): /clock, /plant/measurement,
#: /controller/measurement, /controller/torque_cmd, /plant/torque_cmd, and the plant's /sim/ack
#: that releases the next tick.
TICK_HOPS = (('driver', 'plant'), ('plant', 'network'), ('network', 'controller'),
             ('controller', 'network'), ('network', 'plant'), ('plant', 'driver'))
CHAIN_RELAYS = ('plant', 'network', 'controller')
_PROBE_PERIOD_S = 0.1
_CLOCK_TICKS_PER_S = os.sysconf('SC_CLK_TCK')


def _cpu_s(pids=()) -> float:
    """CPU seconds (user + system, all threads) of this process and of the processes ``pids``."""
    total = time.process_time()
    for pid in pids:
        try:
            fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
        except OSError:
            continue
        total += (int(fields[11]) + int(fields[12])) / _CLOCK_TICKS_PER_S   # utime, stime
    return total


def _chain_qos():
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
                      history=HistoryPolicy.KEEP_LAST, depth=1)


def _chain_topic(hop: int) -> str:
    return f'/bench_chain/hop{hop}'


def _relay_node(role: str, context=None):
    """A node that forwards each message of every hop it receives to the tick's next hop."""
    from rclpy.node import Node
    from std_msgs.msg import Float64MultiArray

    node = Node(f'chain_{role}', context=context) if context is not None else Node(f'chain_{role}')
    qos = _chain_qos()
    for hop, (_, dst) in enumerate(TICK_HOPS[:-1]):
        if dst == role:
            pub = node.create_publisher(Float64MultiArray, _chain_topic(hop + 1), qos)
            node.create_subscription(Float64MultiArray, _chain_topic(hop), pub.publish, qos)
    return node


class _ChainDriver:
    """Sends tick ``i`` round the ring and starts tick ``i + 1`` when it is back.  Before the
    timing it repeats a probe (negative id) until one has gone all the way round."""

    def __init__(self, n_ticks: int, context=None):
        from rclpy.clock import Clock, ClockType
        from rclpy.node import Node
        from std_msgs.msg import Float64MultiArray

        self.node = Node('chain_driver', context=context) if context is not None else Node('chain_driver')
        self.msg_class = Float64MultiArray
        self.n_ticks = n_ticks
        self.pub = self.node.create_publisher(Float64MultiArray, _chain_topic(0), _chain_qos())
        self.node.create_subscription(Float64MultiArray, _chain_topic(len(TICK_HOPS) - 1),
                                      self._on_back, _chain_qos())
        self.ready = False
        self.tick = -1
        self.t0 = self.t1 = None
        self.pids = ()            # the relay processes, whose CPU time counts too
        self.cpu0 = self.cpu1 = None
        self._probe = 0
        self._timer = self.node.create_timer(_PROBE_PERIOD_S, self._send_probe,
                                             clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _send(self, value: float) -> None:
        self.pub.publish(self.msg_class(data=[value] * 6))

    def _send_probe(self) -> None:
        self._probe -= 1
        self._send(float(self._probe))

    def _on_back(self, msg) -> None:
        value = msg.data[0]
        if not self.ready:
            if value < 0:
                self.ready = True
                self._timer.cancel()
                self.tick = 0
                self.cpu0 = _cpu_s(self.pids)
                self.t0 = time.perf_counter()
                self._send(0.0)
            return
        if value != float(self.tick):
            return  # a late probe
        self.tick += 1
        if self.tick >= self.n_ticks:
            self.t1 = time.perf_counter()
            self.cpu1 = _cpu_s(self.pids)
            return
        self._send(float(self.tick))

    @property
    def done(self) -> bool:
        return self.t1 is not None

    @property
    def ticks_per_s(self) -> float:
        return self.n_ticks / (self.t1 - self.t0)

    @property
    def cpu_us_per_tick(self) -> float:
        return (self.cpu1 - self.cpu0) / self.n_ticks * 1e6


def _spin_until(executor, predicate, timeout_s: float) -> None:
    """Spin as the graph's processes do (spin_period), until ``predicate()``."""
    from spacecraft_nodes.graph.common import spin_period

    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise RuntimeError('bare chain: no progress before the deadline')
        spin_period(executor, 0.1)


def bare_chain(n_ticks: int, in_process: bool, timeout_s: float = 300.0) -> tuple[float, float]:
    """Ticks per second and CPU microseconds per tick of the bare chain (the graph's tick hops,
    one message each)."""
    import rclpy
    from rclpy.experimental import EventsExecutor

    from spacecraft_nodes.run.orchestrator import graph_environment

    env = graph_environment()
    context = rclpy.Context()
    rclpy.init(context=context)
    executor = EventsExecutor(context=context)
    procs, nodes = [], []
    try:
        driver = _ChainDriver(n_ticks, context)
        nodes.append(driver.node)
        if in_process:
            nodes += [_relay_node(r, context) for r in CHAIN_RELAYS]
        else:
            procs = [subprocess.Popen([sys.executable, __file__, '--chain-relay', r], env=env,
                                      stdin=subprocess.DEVNULL) for r in CHAIN_RELAYS]
            driver.pids = tuple(p.pid for p in procs)
        for n in nodes:
            executor.add_node(n)
        _spin_until(executor, lambda: driver.done, timeout_s)
        return driver.ticks_per_s, driver.cpu_us_per_tick
    finally:
        for p in procs:
            p.send_signal(signal.SIGINT)
        for p in procs:
            try:
                p.wait(5.0)
            except subprocess.TimeoutExpired:
                p.kill()
        executor.shutdown()
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown(context=context)


class _RunLoopCpu:
    """CPU seconds spent by a graph run (this process and its node processes) while its ticks
    run: wraps the orchestrator's run loop for the duration of a ``with`` block."""

    def __enter__(self):
        from spacecraft_nodes.run import orchestrator

        self._cls = orchestrator._GraphRun
        self._original = self._cls.run_to_end
        self.cpu_s = None
        outer = self

        def run_to_end(run):
            pids = [p.pid for p in run.procs.procs.values()] if run.procs is not None else []
            c0 = _cpu_s(pids)
            try:
                return outer._original(run)
            finally:
                outer.cpu_s = _cpu_s(pids) - c0

        self._cls.run_to_end = run_to_end
        return self

    def __exit__(self, *exc):
        self._cls.run_to_end = self._original


def _chain_relay_main(role: str) -> int:
    """A relay of the multi-process chain, in a process of its own (until SIGINT or SIGTERM)."""
    from spacecraft_nodes.graph.common import run_node

    return run_node(lambda: _relay_node(role))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--duration-s', type=float, default=300.0, help='simulated seconds per run')
    parser.add_argument('--repeat', type=int, default=3)
    parser.add_argument('--modes', nargs='+', choices=('in-process', 'multi-process'),
                        default=['in-process', 'multi-process'], help='graph modes to run (default: both)')
    parser.add_argument('--chain-relay', choices=CHAIN_RELAYS, help=argparse.SUPPRESS)  # a chain process
    args = parser.parse_args()
    if args.chain_relay:
        return _chain_relay_main(args.chain_relay)
    os.environ.setdefault('ROS_DOMAIN_ID', str(50 + os.getpid() % 40))
    from spacecraft_nodes.run.orchestrator import graph_environment

    for key, value in graph_environment().items():
        os.environ.setdefault(key, value)

    from spacecraft_nodes.core.loop import simulate_loop
    from spacecraft_nodes.run.orchestrator import run_scenario
    from spacecraft_nodes.scenario import load_scenario, node_parameters

    s = load_scenario('step_response', [f'duration_s={args.duration_s}', 'noise.enabled=true'])
    params = node_parameters(s)
    rates = {'core': [], 'in-process': [], 'multi-process': []}
    chain = {'in-process': [], 'multi-process': []}
    startup = {'in-process': [], 'multi-process': []}
    cpu = {'in-process': [], 'multi-process': []}         # graph, CPU us per tick
    chain_cpu = {'in-process': [], 'multi-process': []}   # bare chain, CPU us per tick
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.repeat):
            t0 = time.perf_counter()
            simulate_loop(params['plant'], params['controller'], s.n_ticks, s.sample_time_s,
                          {0: np.deg2rad(s.events[0].attitude_deg)})
            rates['core'].append(s.n_ticks / (time.perf_counter() - t0))
            for mode in args.modes:
                t0 = time.perf_counter()
                with _RunLoopCpu() as loop_cpu:
                    res = run_scenario(s, Path(tmp) / f'{mode}-{i}', in_process=(mode == 'in-process'),
                                       log=lambda m: None)
                total = time.perf_counter() - t0
                if not res.ok:
                    print(f'{mode} run failed: {res.error}', file=sys.stderr)
                    return 1
                rates[mode].append(res.ticks_per_s)
                startup[mode].append(total - res.wall_s)
                cpu[mode].append(loop_cpu.cpu_s / s.n_ticks * 1e6)
                tps, us = bare_chain(s.n_ticks, in_process=(mode == 'in-process'))
                chain[mode].append(tps)
                chain_cpu[mode].append(us)
    med = {k: statistics.median(v) for k, v in rates.items() if v}
    bare = {k: statistics.median(v) for k, v in chain.items() if v}
    print(f'lockstep ticks per second, {s.n_ticks} ticks per run, median of {args.repeat} '
          f'(python {sys.version.split()[0]}, {os.cpu_count()} CPUs)')
    print(f"bare chain: {len(TICK_HOPS)} hops per tick ({' -> '.join(a for a, _ in TICK_HOPS)} -> driver)")
    print(f"{'mode':<16}{'ticks/s':>12}{'vs core':>10}{'vs in-proc':>12}{'start-up s':>12}"
          f"{'bare chain':>12}{'vs chain':>10}")
    for k in ('core', *args.modes):
        up = f"{statistics.median(startup[k]):.2f}" if startup.get(k) else '-'
        vs = (f"{bare[k]:>12.0f}{med[k] / bare[k]:>10.3f}") if k in bare else f"{'-':>12}{'-':>10}"
        in_proc = f"{med[k] / med['in-process']:>12.3f}" if 'in-process' in med else f"{'-':>12}"
        print(f"{k:<16}{med[k]:>12.0f}{med[k] / med['core']:>10.4f}{in_proc}{up:>12}{vs}")
    print('each repeat (graph / bare chain): ' + '; '.join(
        f"{k} " + ', '.join(f'{g:.0f}/{c:.0f}' for g, c in zip(rates[k], chain[k])) for k in args.modes))
    print('CPU per tick, us (all processes of the run, summed; median): ' + '; '.join(
        f"{k} graph {statistics.median(cpu[k]):.0f} / bare chain {statistics.median(chain_cpu[k]):.0f}"
        f" = chain/graph {statistics.median(chain_cpu[k]) / statistics.median(cpu[k]):.3f}"
        for k in args.modes))
    print('each repeat, CPU us per tick (graph / bare chain): ' + '; '.join(
        f"{k} " + ', '.join(f'{g:.0f}/{c:.0f}' for g, c in zip(cpu[k], chain_cpu[k])) for k in args.modes))
    if len(args.modes) == 2:
        print(f"ratios: core/in-process = {med['core'] / med['in-process']:.1f}x, "
              f"in-process/multi-process = {med['in-process'] / med['multi-process']:.2f}x")
    return 0


if __name__ == '__main__':
    sys.exit(main())
