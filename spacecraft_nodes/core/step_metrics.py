"""Step-response metrics of a sampled signal: overshoot, settling time, final error.

For a step of the reference from ``y0`` to ``r`` at ``t_step`` (step size ``s = r - y0``):

* overshoot ``OS = max(0, max_k sign(s) (y_k - r)) / |s| * 100`` (per cent, samples after the step);
* ``+/-band`` settling time: time from ``t_step`` to the first sample after which
  ``|y_k - r| <= band |s|`` for every later sample (``nan`` if the signal never settles);
* final error ``y_N - r``.

Times are measured on the samples; with Ts = 0.1 s the settling time resolves to 0.1 s.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

__all__ = ['StepMetrics', 'step_metrics']


@dataclass(frozen=True)
class StepMetrics:
    step_time_s: float
    step_size: float
    overshoot_pct: float
    settling_s: float
    final_error: float
    peak: float

    def as_dict(self) -> dict:
        return asdict(self)


def step_metrics(t: np.ndarray, y: np.ndarray, reference: float, t_step: float,
                 band: float = 0.02, y0: float | None = None) -> StepMetrics:
    """Metrics of the response ``y(t)`` to a reference step to ``reference`` at ``t_step``."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.shape != y.shape or t.ndim != 1 or len(t) == 0:
        raise ValueError('t and y must be 1-D arrays of the same non-zero length')
    after = t >= t_step - 1e-12
    if not np.any(after):
        raise ValueError(f'no samples at or after the step time {t_step} s')
    ta, ya = t[after], y[after]
    start = ya[0] if y0 is None else float(y0)
    size = float(reference - start)
    if size == 0.0:
        raise ValueError('step size is zero: the reference equals the initial value')
    direction = np.sign(size)
    peak_excess = float(np.max(direction * (ya - reference)))
    overshoot = max(0.0, peak_excess) / abs(size) * 100.0
    outside = np.nonzero(np.abs(ya - reference) > band * abs(size))[0]
    if len(outside) == 0:
        settling = 0.0
    elif outside[-1] == len(ya) - 1:
        settling = float('nan')
    else:
        settling = float(ta[outside[-1] + 1] - t_step)
    peak = float(ya[np.argmax(direction * ya)])
    return StepMetrics(float(t_step), size, overshoot, settling, float(ya[-1] - reference), peak)
