"""The health of one link direction over a period, as ROS diagnostics levels (no rclpy here).

Used by the network node and the link proxy for their ``/diagnostics``
(``diagnostic_msgs/DiagnosticArray``): from the messages offered to the link in the period, those
delivered and those dropped, ERROR when the source was silent or nothing got through, WARN when at
least :data:`LOSS_WARN_FRACTION` was lost, else OK.
"""
from __future__ import annotations

from spacecraft_nodes.core.diagnostics import ERROR, OK, WARN

__all__ = ['OK', 'WARN', 'ERROR', 'LOSS_WARN_FRACTION', 'link_health']

#: a direction is WARN when its link lost at least this fraction of a period's messages
LOSS_WARN_FRACTION = 0.1


def link_health(offered: int, delivered: int, dropped: int) -> tuple[int, str]:
    """``(level, message)`` of a link direction over one diagnostics period, from the counts of messages
    offered to its link, delivered and dropped in that period: ERROR when the source was silent or
    nothing got through, WARN when at least :data:`LOSS_WARN_FRACTION` was lost, else OK."""
    if offered == 0:
        return ERROR, 'no message from the source in this period'
    if delivered == 0:
        return ERROR, f'nothing delivered ({dropped} of {offered} lost)'
    loss = dropped / offered
    if loss >= LOSS_WARN_FRACTION:
        return WARN, f'{100 * loss:.0f} % lost ({dropped} of {offered})'
    return OK, f'{delivered} delivered, {dropped} of {offered} lost'
