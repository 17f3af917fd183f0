"""One direction of the emulated radio link: latency, jitter, burst loss, duplication, reordering.

The link is slotted: slot ``k`` is the tick in which the plant's sample ``k`` is taken.  A message
offered in slot ``k``

1. is lost with the probability of the current state of a Gilbert–Elliott channel: a two-state
   Markov chain (Good, Bad) stepped once per offered message, with transition probabilities
   ``p_good_to_bad`` and ``p_bad_to_good`` and loss probabilities ``loss_good`` and ``loss_bad``
   (Gilbert 1960, Elliott 1963).  The plain i.i.d. drop of ``drop_probability = p`` is the
   special case ``loss_good = p`` with the chain never leaving Good;
2. otherwise is delivered in slot ``k + delay_ticks + j`` where the jitter ``j`` is drawn
   uniformly from ``{0, ..., jitter_ticks}``; messages due in the same slot leave in the order
   they were offered, so jitter reorders messages (a later sample can overtake an earlier one);
3. is duplicated with probability ``duplicate_probability``: a second copy with its own jitter.

All draws come from the link's own generator, in a fixed order per offered message (loss
transition, loss, jitter, duplicate, duplicate's jitter), so a run is reproducible.  The mean
burst length of the Bad state is ``1 / p_bad_to_good`` messages; the stationary loss rate is
``(p_bg loss_good + p_gb loss_bad) / (p_gb + p_bg)`` (:meth:`LinkParameters.mean_loss_rate`).

Frames.  A radio frame carries ``F`` consecutive link samples (``frame_samples``, default
:data:`DEFAULT_FRAME_SAMPLES` = 1: one sample per frame, the unframed link).  Every sample keeps
its own sample time ``t_n = n T``.  A frame is sent once its last sample is taken, so the samples
of a frame reach the controller together and their commands come back together, one frame
period later: the plant holds the command of sample ``n - D`` over ``[t_n, t_n+1]``, a uniform
actuation latency of ``D = F - 1`` link periods (:func:`actuation_latency_samples`; 0 for
``F = 1``, the zero-latency loop).  The link model above applies to each sample of a frame as
to an unframed sample, slotted by its sample time.
"""
from __future__ import annotations

import heapq
import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

__all__ = ['LinkParameters', 'LinkDirection', 'LinkStats', 'DEFAULT_FRAME_SAMPLES',
           'actuation_latency_samples']

#: Link samples per radio frame unless a scenario says otherwise (module docstring, "Frames").
DEFAULT_FRAME_SAMPLES = 1


def actuation_latency_samples(frame_samples: int) -> int:
    """``D = F - 1``: link periods between a sample and the period its command acts over."""
    if isinstance(frame_samples, bool) or not isinstance(frame_samples, (int, np.integer)) \
            or frame_samples < 1:
        raise ValueError(f'frame_samples must be an integer >= 1, got {frame_samples!r}')
    return int(frame_samples) - 1


def _probability(name: str, value: float) -> float:
    value = float(value)
    if not (0.0 <= value <= 1.0):
        raise ValueError(f'{name} must lie in [0, 1], got {value!r}')
    return value


def _ticks(name: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer, float)) \
            or not math.isfinite(value) or int(value) != value or value < 0:
        raise ValueError(f'{name} must be an integer >= 0, got {value!r}')
    return int(value)


@dataclass(frozen=True)
class LinkParameters:
    """Everything that defines one direction of the link (see the module docstring)."""

    delay_ticks: int = 0
    jitter_ticks: int = 0
    drop_probability: float = 0.0
    p_good_to_bad: float = 0.0
    p_bad_to_good: float = 1.0
    loss_bad: float = 1.0
    duplicate_probability: float = 0.0

    def __post_init__(self):
        for name in ('delay_ticks', 'jitter_ticks'):
            object.__setattr__(self, name, _ticks(name, getattr(self, name)))
        for name in ('drop_probability', 'p_good_to_bad', 'p_bad_to_good', 'loss_bad',
                     'duplicate_probability'):
            object.__setattr__(self, name, _probability(name, getattr(self, name)))
        if self.p_good_to_bad > 0 and self.p_bad_to_good == 0:
            raise ValueError('p_bad_to_good must be > 0 when p_good_to_bad > 0 (the Bad state would never end)')

    @property
    def loss_good(self) -> float:
        return self.drop_probability

    def mean_loss_rate(self) -> float:
        """Stationary loss probability of the Gilbert–Elliott chain."""
        if self.p_good_to_bad == 0:
            return self.loss_good
        pgb, pbg = self.p_good_to_bad, self.p_bad_to_good
        return (pbg * self.loss_good + pgb * self.loss_bad) / (pgb + pbg)

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass
class LinkStats:
    offered: int = 0
    delivered: int = 0
    dropped: int = 0
    duplicated: int = 0
    reordered: int = 0
    latency_ticks_sum: int = 0

    @property
    def mean_latency_ticks(self) -> float:
        return self.latency_ticks_sum / self.delivered if self.delivered else 0.0


class LinkDirection:
    """One direction of the link.  ``offer`` a message in a slot, ``release`` what is due.

    ``LinkDirection(delay_ticks, drop_probability, rng)`` is the short form of
    ``LinkDirection(params=LinkParameters(delay_ticks=..., drop_probability=...), rng=rng)``.
    """

    def __init__(self, delay_ticks: int = 0, drop_probability: float = 0.0,
                 rng: np.random.Generator | None = None, *, params: LinkParameters | None = None):
        self.params = params or LinkParameters(delay_ticks=delay_ticks, drop_probability=drop_probability)
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.stats = LinkStats()
        self.bad_state = False
        self._heap: list[tuple[int, int, int, Any]] = []  # (due slot, offer order, offered slot, msg)
        self._order = 0
        self._last_released_order = -1

    # -- configuration --------------------------------------------------------------------
    def reconfigure(self, **changes) -> LinkParameters:
        """Change parameters while running (live link commands); returns the new parameters."""
        unknown = set(changes) - set(LinkParameters.__dataclass_fields__)
        if unknown:
            raise ValueError(f'unknown link parameter(s) {sorted(unknown)}; known: '
                             f'{sorted(LinkParameters.__dataclass_fields__)}')
        self.params = LinkParameters(**{**self.params.as_dict(), **changes})
        return self.params

    @property
    def delay_ticks(self) -> int:
        return self.params.delay_ticks

    @property
    def drop_probability(self) -> float:
        return self.params.drop_probability

    # -- traffic ------------------------------------------------------------------------------
    def _jitter(self) -> int:
        j = self.params.jitter_ticks
        return int(self.rng.integers(0, j + 1)) if j else 0

    def _lost(self) -> bool:
        p = self.params
        if p.p_good_to_bad > 0.0:
            u = self.rng.random()
            self.bad_state = (u >= p.p_bad_to_good) if self.bad_state else (u < p.p_good_to_bad)
        loss = p.loss_bad if self.bad_state else p.loss_good
        return loss > 0.0 and self.rng.random() < loss

    def _enqueue(self, slot: int, message: Any) -> None:
        due = slot + self.params.delay_ticks + self._jitter()
        heapq.heappush(self._heap, (due, self._order, slot, message))
        self._order += 1

    def offer(self, slot: int, message: Any) -> bool:
        """Offer ``message`` in ``slot``; return False if the link lost it."""
        self.stats.offered += 1
        if self._lost():
            self.stats.dropped += 1
            return False
        self._enqueue(slot, message)
        if self.params.duplicate_probability > 0.0 and self.rng.random() < self.params.duplicate_probability:
            self.stats.duplicated += 1
            self._enqueue(slot, message)
        return True

    def release(self, slot: int) -> list[Any]:
        """Messages due in or before ``slot``: by due slot, then in the order offered."""
        out = []
        while self._heap and self._heap[0][0] <= slot:
            _due, order, offered, msg = heapq.heappop(self._heap)
            if order < self._last_released_order:
                self.stats.reordered += 1
            self._last_released_order = max(self._last_released_order, order)
            self.stats.latency_ticks_sum += slot - offered
            out.append(msg)
        self.stats.delivered += len(out)
        return out

    @property
    def in_flight(self) -> int:
        return len(self._heap)
