"""A listening node for tests that drive a live graph: they wait on the graph's own state.

:class:`GraphProbe` follows the simulation time (``/clock``) and collects every command answer
(``/sim/command_status``), so a test waits for "sim time has reached t" or "the command was
applied" instead of sleeping for a wall-clock interval that assumes an idle machine.  The
``stall_s`` bound of :meth:`GraphProbe.wait` is a safety net against a hung graph only: it is
measured from the last message the probe received, so a slow but live graph never trips it.
"""
from __future__ import annotations

import json
import time

import rclpy
from rclpy.experimental import EventsExecutor
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from spacecraft_nodes.graph.contract import load_contract

STALL_S = 120.0


class GraphProbe:
    def __init__(self, name: str = 'test_probe', command_publishers: tuple[str, ...] = ()):
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node(name, context=self.ctx, enable_rosout=False)
        contract = load_contract()
        self.sim_time_s = None
        self.answers: list[dict] = []
        self._last_message = time.monotonic()
        self.clock_sub = self.node.create_subscription(
            Clock, '/clock', self._on_clock, contract.topic('/clock').qos.profile())
        self.status_sub = self.node.create_subscription(
            String, '/sim/command_status', self._on_status,
            contract.topic('/sim/command_status').qos.profile())
        self.pubs = {t: self.node.create_publisher(String, t, contract.topic(t).qos.profile())
                     for t in command_publishers}
        self.ex = EventsExecutor(context=self.ctx)
        self.ex.add_node(self.node)

    def _on_clock(self, msg) -> None:
        self.sim_time_s = msg.clock.sec + 1e-9 * msg.clock.nanosec
        self._last_message = time.monotonic()

    def _on_status(self, msg) -> None:
        self.answers.append(json.loads(msg.data))
        self._last_message = time.monotonic()

    def wait(self, predicate, stall_s: float = STALL_S, alive=lambda: True) -> bool:
        """Spin until ``predicate()`` holds; give up only if nothing arrived for ``stall_s``
        (or ``alive()`` turns False, e.g. the graph's process ended)."""
        self._last_message = time.monotonic()
        while not predicate():
            if time.monotonic() - self._last_message > stall_s or not alive():
                break
            self.ex.spin_once(timeout_sec=0.05)
        return bool(predicate())

    def wait_sim_time(self, t_s: float, **kw) -> bool:
        """Wait until the graph's simulation time has reached ``t_s``."""
        return self.wait(lambda: self.sim_time_s is not None and self.sim_time_s >= t_s - 1e-9, **kw)

    def close(self) -> None:
        """Leave the graph (idempotent)."""
        if self.ex is None:
            return
        self.ex.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)
        self.ex = None
