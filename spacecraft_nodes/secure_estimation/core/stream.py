"""Feeding the secure state estimator from a stream of stamped messages.

In the node graph the received measurement ``y(k)`` and the torque commands arrive as separate
messages, and within one lockstep tick their order is not guaranteed (the command computed from
``y(k)`` may reach the estimator before ``y(k)`` itself).  :class:`SecureEstimatorStream` pairs them
by *sample time*, never by arrival order:

* sample index ``k = round(t / Ts)`` from the stamp of ``y(k)``;
* a command is stamped with the sample it was computed from; the torque the plant holds over
  ``[t_j, t_j+1)`` is the newest command stamped at or before ``t_(j - d)``, where ``d`` is the
  link's fixed delay from a sample to the torque it causes (``input_delay_ticks`` = uplink +
  downlink delay; 0 for an ideal link) - the plant's own zero-order hold, which also covers
  commands that were never sent because the link dropped their sample;
* :meth:`~.secure_estimator.SecureStateEstimator.step` takes ``y(k)`` with ``u(k-1)``.  Every command that can be
  ``u(k-1)`` was computed from a sample at least one tick older than ``y(k)``'s arrival, so the
  lockstep barrier guarantees it has been delivered when ``y(k)`` is processed; newer commands
  that arrived early simply wait in the buffer.

Missing samples (the link dropped ``y(j)``): the observers predict through the gap without
correction (:meth:`~.secure_estimator.SecureStateEstimator.predict`, with the ``u(j-1)`` above),
so the bank stays aligned with the sample clock; nothing is produced for a lost sample.  A sample
older than (or as old as) one already processed is ignored and ``None`` returned (a reordered or
duplicated packet).  The first sample received is the estimator's ``k = 0`` (its prior
``x_hat(0)`` applies then), whatever its stamp.

Finite-window mode
------------------
:class:`SlidingWindow` gives a
:class:`~.secure_estimator.WindowSecureEstimator` the interface of the recursive estimator, so the
same stream drives it: every ``step(y(k), u(k-1))`` appends the pair to a window of the last
``T`` samples and, once ``T`` consecutive samples are in, decides on ``y(k-T+1) .. y(k)`` with
the inputs between them.  Latency: no decision for the first ``T - 1`` samples (and again for
``T - 1`` samples after a lost one: a window must hold consecutive samples, so a gap empties it);
after that one decision per sample, whose ``x_hat`` is the estimate at the newest sample ``k``.
A sample takes part in ``T`` decisions, so an attack is seen from its first sample on and its
residual flags (checked over the whole window) outlast it by ``T - 1`` samples.
"""
from __future__ import annotations

import bisect
import dataclasses
from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from spacecraft_nodes.secure_estimation.core.secure_estimator import (
    SecureEstimate, SecureEstimatorError, SecureStateEstimator, WindowSecureEstimator)

__all__ = ['SecureEstimatorStream', 'StreamEstimate', 'SlidingWindow', 'MAX_BRIDGED_SAMPLES']

MAX_BRIDGED_SAMPLES = 100_000
"""Largest gap (samples) bridged by prediction; a longer one restarts the estimator."""


@dataclass(frozen=True)
class StreamEstimate:
    """A decoder output with its sample: ``tick`` = ``k`` of the stamp, ``t_ns`` the stamp,
    ``bridged`` the number of lost samples predicted through just before it, ``restarted`` True
    when a gap longer than :data:`MAX_BRIDGED_SAMPLES` reset the bank."""

    tick: int
    t_ns: int
    estimate: SecureEstimate
    bridged: int = 0
    restarted: bool = False


class SlidingWindow:
    """A :class:`WindowSecureEstimator` deciding on the last ``T`` samples, with the ``step`` /
    ``predict`` / ``reset`` interface of :class:`SecureStateEstimator` (module docstring,
    "Finite-window mode").

    ``step`` returns ``None`` until the window is full; the estimate's ``k`` is the index of the
    newest sample since the last reset (as for the recursive estimator).  ``predict`` (a lost
    sample) empties the window.
    """

    def __init__(self, estimator: WindowSecureEstimator):
        self.estimator = estimator
        self.window = estimator.window
        self.n_rows, self.n_inputs = estimator.n_rows, estimator.n_inputs
        self._Y: deque = deque(maxlen=self.window)
        self._U: deque = deque(maxlen=self.window)
        self._k = 0
        self._zero_u = np.zeros(self.n_inputs)

    @property
    def k(self) -> int:
        """Index of the next sample ``step`` will take."""
        return self._k

    def reset(self, x_hat0: ArrayLike | None = None) -> None:
        """Empty the window and forget the tie-breaking memory (a window needs no prior:
        ``x_hat0`` is accepted for the stream's sake and not used)."""
        self._Y.clear()
        self._U.clear()
        self._k = 0
        self.estimator.reset()

    def predict(self, u: ArrayLike | None = None) -> None:
        """A lost sample: the window must hold consecutive samples, so it starts again."""
        self._Y.clear()
        self._U.clear()
        self._k += 1

    def step(self, y: ArrayLike, u: ArrayLike | None = None) -> SecureEstimate | None:
        """Take ``y(k)`` with ``u(k-1)``; the decision on the last ``T`` samples once they are
        in, else ``None``."""
        y = np.asarray(y, dtype=float)
        u = self._zero_u if u is None else np.asarray(u, dtype=float)
        if y.shape != (self.n_rows,) or not np.isfinite(y).all():
            raise SecureEstimatorError(f'y must be {self.n_rows} finite measurements, got '
                                       f'{y.tolist()}')
        if u.shape != (self.n_inputs,) or not np.isfinite(u).all():
            raise SecureEstimatorError(f'u must be {self.n_inputs} finite inputs, got {u.tolist()}')
        self._Y.append(y)
        self._U.append(u)
        k = self._k
        self._k += 1
        if len(self._Y) < self.window:
            return None
        est = self.estimator.decide(np.array(self._Y), np.array(self._U))
        return dataclasses.replace(est, k=k)


class SecureEstimatorStream:
    """Stamp-paired driver of a :class:`SecureStateEstimator` or a :class:`SlidingWindow` (see the
    module docstring).

    Parameters
    ----------
    estimator : SecureStateEstimator or SlidingWindow
    sample_time_s : float
    input_delay_ticks : int
        Ticks from a sample to the torque it causes (uplink + downlink delay).
    x_hat0 : array_like (n,), optional
        Prior used at the first sample (and after a restart).
    """

    def __init__(self, estimator: SecureStateEstimator | SlidingWindow, sample_time_s: float,
                 input_delay_ticks: int = 0, x_hat0: ArrayLike | None = None):
        if not (np.isfinite(sample_time_s) and sample_time_s > 0):
            raise SecureEstimatorError(f'sample_time_s must be finite and > 0, got {sample_time_s}')
        if int(input_delay_ticks) != input_delay_ticks or input_delay_ticks < 0:
            raise SecureEstimatorError(f'input_delay_ticks must be an integer >= 0, got '
                                       f'{input_delay_ticks}')
        self.estimator = estimator
        self.sample_ns = int(round(sample_time_s * 1e9))
        self.delay = int(input_delay_ticks)
        self.x_hat0 = None if x_hat0 is None else np.asarray(x_hat0, dtype=float)
        self.estimator.reset(self.x_hat0)
        self._cmd_ticks: list[int] = []
        self._cmd_values: list[NDArray[np.float64]] = []
        self.last_tick: int | None = None
        self._zero_u = np.zeros(estimator.n_inputs)

    def tick_of(self, t_ns: int) -> int:
        return int(round(int(t_ns) / self.sample_ns))

    # ------------------------------------------------------------------ commands
    def command(self, t_ns: int, u: ArrayLike) -> None:
        """Store the torque command stamped ``t_ns`` (the stamp of the sample it came from)."""
        u = np.asarray(u, dtype=float)
        if u.shape != (self.estimator.n_inputs,) or not np.isfinite(u).all():
            raise SecureEstimatorError(f'a torque command must be {self.estimator.n_inputs} finite '
                                       f'numbers, got {u.tolist()}')
        tick = self.tick_of(t_ns)
        i = bisect.bisect_left(self._cmd_ticks, tick)
        if i < len(self._cmd_ticks) and self._cmd_ticks[i] == tick:
            self._cmd_values[i] = u            # same stamp again: the newer one counts
        else:
            self._cmd_ticks.insert(i, tick)
            self._cmd_values.insert(i, u)

    def input_over(self, j: int) -> NDArray[np.float64]:
        """``u(j)``: the torque held over ``[t_j, t_j+1)`` (zero before the first command)."""
        i = bisect.bisect_right(self._cmd_ticks, j - self.delay) - 1
        return self._cmd_values[i] if i >= 0 else self._zero_u

    def _prune(self, k: int) -> None:
        # keep the newest command usable as u(k) and everything newer
        i = bisect.bisect_right(self._cmd_ticks, k - self.delay) - 1
        if i > 0:
            del self._cmd_ticks[:i]
            del self._cmd_values[:i]

    # ------------------------------------------------------------------ samples
    def sample(self, t_ns: int, y: ArrayLike) -> StreamEstimate | None:
        """Process the measurement stamped ``t_ns``; ``None`` for a stale sample (or, in
        window mode, while the window fills).

        Raises
        ------
        SecureEstimatorError
            For a measurement of the wrong length or with NaN/Inf (nothing is changed).
        """
        y = np.asarray(y, dtype=float)
        est = self.estimator
        if y.shape != (est.n_rows,) or not np.isfinite(y).all():
            raise SecureEstimatorError(f'expected {est.n_rows} finite measurements, got '
                                       f'{y.tolist()}')
        k = self.tick_of(t_ns)
        bridged, restarted = 0, False
        if self.last_tick is not None:
            if k <= self.last_tick:
                return None
            gap = k - self.last_tick - 1
            if gap > MAX_BRIDGED_SAMPLES:
                est.reset(self.x_hat0)
                restarted = True
            else:
                for j in range(self.last_tick + 1, k):
                    est.predict(self.input_over(j - 1))
                bridged = gap
        out = est.step(y, self.input_over(k - 1))
        self.last_tick = k
        self._prune(k)
        if out is None:
            return None
        return StreamEstimate(k, int(t_ns), out, bridged, restarted)
