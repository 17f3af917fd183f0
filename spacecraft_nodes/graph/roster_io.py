"""A node's side of the run's roster (``/sim/roster``): it proves it belongs, and learns who else does.

The protocol and its limits are in :mod:`spacecraft_nodes.graph.trust`.  :class:`RosterIO` publishes
the node's hello every :data:`HELLO_PERIOD_S` until its own hello comes back (which tells it its
participant's GUID prefix), then its identity, again every :data:`IDENTITY_PERIOD_S` (latched as
well, so a node that starts later or matched late still gets it),
verifies every announcement it receives, and answers :meth:`RosterIO.admits` for each message a
subscription of the node receives.  Without a run secret (a node started by hand, outside the
orchestrator) it publishes nothing and admits every publisher.
"""
from __future__ import annotations

from rclpy.clock import Clock, ClockType
from std_msgs.msg import String

from spacecraft_nodes.graph.trust import Roster, TrustError, secret_from_environment

__all__ = ['RosterIO', 'HELLO_PERIOD_S', 'IDENTITY_PERIOD_S']

HELLO_PERIOD_S = 0.05
IDENTITY_PERIOD_S = 0.5


class RosterIO:
    """Roster announcements of one node.

    Parameters
    ----------
    node : rclpy.node.Node
    roles : sequence of str
        The roles this node plays.
    contract : the topic contract (for the roster topic's QoS)
    secret : bytes or None, optional
        The run secret; default: read from the file named by ``SPACECRAFT_RUN_SECRET_FILE``.
    """

    def __init__(self, node, roles, contract, secret: bytes | None = None):
        self.node = node
        if secret is None:
            secret = secret_from_environment()   # raises TrustError with a one-line reason
        self.roster = Roster(secret, roles)
        self.stranger_messages = 0
        if not self.roster.enabled:
            return
        spec = contract.topic('/sim/roster')
        self._pub = node.create_publisher(String, spec.ros_name, spec.qos.profile())
        self._sub = node.create_subscription(String, spec.ros_name, self._on_announcement, spec.qos.profile())
        self._timer = node.create_timer(HELLO_PERIOD_S, self._say_hello,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._say_hello()

    @property
    def enabled(self) -> bool:
        return self.roster.enabled

    def _say_hello(self) -> None:
        if self.roster.own_prefix is None:
            self._pub.publish(String(data=self.roster.hello()))

    def _say_identity(self) -> None:
        self._pub.publish(String(data=self.roster.identity()))

    def _on_announcement(self, msg, info) -> None:
        try:
            outcome = self.roster.on_announcement(msg.data, info.get('publisher_gid'))
        except TrustError as exc:
            self.node.get_logger().warning(f'/sim/roster: refused an announcement: {exc}',
                                           throttle_duration_sec=5.0)
            return
        if outcome == 'learnt own prefix':
            self._timer.cancel()
            self._say_identity()
            self._timer = self.node.create_timer(IDENTITY_PERIOD_S, self._say_identity,
                                                 clock=Clock(clock_type=ClockType.STEADY_TIME))

    def admits(self, publisher_roles, info) -> bool:
        """Did this message come from a participant proven for one of ``publisher_roles``?"""
        if not self.roster.enabled:
            return True
        if self.roster.admits(info.get('publisher_gid'), publisher_roles):
            return True
        self.stranger_messages += 1
        return False

    def missing(self, roles) -> list[str]:
        """Roles whose participant has not proven itself yet."""
        return self.roster.missing(roles)
