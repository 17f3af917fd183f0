"""One direction of the emulated radio link: fixed delay in ticks and seeded random drops.

The link is slotted: slot ``k`` is the tick in which the plant's sample ``k`` is taken.  A message
offered in slot ``k`` is dropped with probability ``drop_probability`` (one uniform draw per
message from the link's own stream) and otherwise delivered in slot ``k + delay_ticks``; messages
due in the same slot leave in the order they were offered.  Later issues add jitter, burst loss,
duplication and reordering behind the same interface.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ['LinkDirection', 'LinkStats']


@dataclass
class LinkStats:
    offered: int = 0
    delivered: int = 0
    dropped: int = 0


@dataclass
class LinkDirection:
    """Delay-and-drop channel.  ``offer`` a message in a slot, ``release`` what is due."""

    delay_ticks: int = 0
    drop_probability: float = 0.0
    rng: np.random.Generator = field(default_factory=lambda: np.random.default_rng(0))
    stats: LinkStats = field(default_factory=LinkStats)

    def __post_init__(self):
        if isinstance(self.delay_ticks, bool) or int(self.delay_ticks) != self.delay_ticks or self.delay_ticks < 0:
            raise ValueError(f'delay_ticks must be an integer >= 0, got {self.delay_ticks!r}')
        if not (0.0 <= float(self.drop_probability) <= 1.0):
            raise ValueError(f'drop_probability must lie in [0, 1], got {self.drop_probability!r}')
        self.delay_ticks = int(self.delay_ticks)
        self._queue: deque[tuple[int, Any]] = deque()

    def offer(self, slot: int, message: Any) -> bool:
        """Offer ``message`` in ``slot``; return False if the link dropped it."""
        self.stats.offered += 1
        if self.drop_probability > 0.0 and self.rng.random() < self.drop_probability:
            self.stats.dropped += 1
            return False
        self._queue.append((slot + self.delay_ticks, message))
        return True

    def release(self, slot: int) -> list[Any]:
        """Messages due in or before ``slot``, oldest first (fixed delay keeps the queue sorted)."""
        out = []
        while self._queue and self._queue[0][0] <= slot:
            out.append(self._queue.popleft()[1])
        self.stats.delivered += len(out)
        return out

    @property
    def in_flight(self) -> int:
        return len(self._queue)
