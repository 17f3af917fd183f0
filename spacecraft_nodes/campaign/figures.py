"""Figures of a campaign: each metric against the first varied number, mean over seeds with a band.

For every metric, :func:`seed_statistics` groups the successful runs by parameter point and gives
the mean over the point's seeds and the two-sided 95 % confidence interval of that mean,
``mean +/- t_{0.975, n-1} s / sqrt(n)`` (Student's t, ``s`` the sample standard deviation over
the ``n`` seeds; no band for ``n = 1``).  :func:`write_figures` draws one figure per metric:
x is the first varied parameter whose values are all numbers, one line per combination of the
other parameters (x is the point number when no parameter is numeric).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

__all__ = ['seed_statistics', 'numeric_axis', 'write_figures']


def _number(v) -> float | None:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return float(v) if isinstance(v, bool) else None
    return float(v) if math.isfinite(v) else None


def seed_statistics(rows: list[dict], params: list[str], metric: str) -> list[dict]:
    """Per parameter point (in order of first appearance): ``point`` (the parameter values),
    ``n``, ``mean``, ``low``, ``high`` of ``metric`` over the point's successful seeds."""
    from scipy import stats

    groups: dict[tuple, list[float]] = {}
    firsts: dict[tuple, dict] = {}
    for row in rows:
        key = tuple(repr(row.get(p)) for p in params)
        firsts.setdefault(key, {p: row.get(p) for p in params})
        values = groups.setdefault(key, [])
        v = _number(row.get(metric)) if row.get('status') == 'ok' else None
        if v is not None:
            values.append(v)
    out = []
    for key, values in groups.items():
        n = len(values)
        mean = float(np.mean(values)) if n else math.nan
        half = (float(stats.t.ppf(0.975, n - 1) * np.std(values, ddof=1) / math.sqrt(n))
                if n > 1 else 0.0)
        out.append({'point': firsts[key], 'n': n, 'mean': mean, 'low': mean - half, 'high': mean + half})
    return out


def numeric_axis(rows: list[dict], params: list[str]) -> str | None:
    """The first parameter whose values are all numbers and not all equal."""
    for p in params:
        values = [row.get(p) for row in rows]
        if all(_number(v) is not None and not isinstance(v, bool) for v in values) and len(set(values)) > 1:
            return p
    return None


def write_figures(spec, rows: list[dict], out_dir: str | Path) -> list[Path]:
    """One PNG per metric of ``spec`` into ``out_dir`` (see the module docstring)."""
    from matplotlib.figure import Figure

    from spacecraft_nodes.plot_style import save_figure

    params = spec.param_names()
    x_name = numeric_axis(rows, params)
    others = [p for p in params if p != x_name]
    paths = []
    for metric in spec.metrics:
        points = seed_statistics(rows, params, metric)
        if not any(p['n'] for p in points):
            continue
        fig = Figure(figsize=(6.4, 4.0))
        ax = fig.add_subplot()
        lines: dict[str, list] = {}
        for k, p in enumerate(points):
            label = ', '.join(f'{o}={p["point"][o]}' for o in others) or metric
            x = float(p['point'][x_name]) if x_name else float(k)
            lines.setdefault(label, []).append((x, p['mean'], p['low'], p['high'], p['n']))
        for label, pts in lines.items():
            pts = sorted(q for q in pts if q[4] > 0)
            if not pts:
                continue
            xs, mean, low, high, _ = (np.array(c) for c in zip(*pts))
            (line,) = ax.plot(xs, mean, 'o-', label=label if len(lines) > 1 or others else 'mean over seeds')
            if np.any(high > low):
                ax.fill_between(xs, low, high, color=line.get_color(), alpha=0.25, linewidth=0)
        n_seeds = len(spec.seed_list())
        ax.set_title(f'{spec.name}: {metric}\nmean over {n_seeds} seed{"s" if n_seeds > 1 else ""}'
                     + (', band: 95 % confidence interval of the mean' if n_seeds > 1 else ''))
        ax.set_xlabel(x_name or 'parameter point')
        ax.set_ylabel(metric)
        if len(lines) <= 12:
            ax.legend(fontsize=7)
        paths.append(save_figure(fig, Path(out_dir) / f'{metric}.png'))
    return paths
