"""``spacecraft sweep epsilon`` and ``spacecraft sweep attack-magnitude``.

Both run the pure-numpy loop of :mod:`spacecraft_nodes.encoding.core.sweep` (the node graph
reproduces that loop bit for bit, tests/encoding/test_graph.py), vectorised over the swept
values (``epsilon`` in batches of :data:`BATCH` to report progress; ``attack-magnitude`` in one
batch, whose members share the un-attacked reference, with a heartbeat), show progress on stderr,
print a table (or the JSON with ``--json``) and write the figure and the JSON into ``--out``:

* ``epsilon``: the Lemma-1 attack (1 N m on pitch, 0.5 s after the detector arms) against the
  encoded loop for each ``eps`` of :data:`~spacecraft_nodes.encoding.core.sweep.DEFAULT_EPS_VALUES`;
  peak residual and detection delay against ``eps`` (``epsilon_sweep.png``, ``epsilon_sweep.json``).
* ``attack-magnitude``: peak pitch deviation from the un-attacked run against ``r_a``
  (:data:`~spacecraft_nodes.encoding.core.sweep.DEFAULT_R_A_VALUES_N_M`, 20 s after the
  injection), the least-squares line and its R^2 (``attack_magnitude_sweep.png``, ``.json``).
"""
from __future__ import annotations

import json
from dataclasses import fields
from pathlib import Path

import numpy as np

from spacecraft_nodes.progress import SweepProgress
from spacecraft_nodes.encoding.core.sweep import (DEFAULT_EPS_VALUES, DEFAULT_R_A_VALUES_N_M, AttackMagnitudeSweep,
                                   EpsilonSweep, sweep_attack_magnitude, sweep_epsilon)

__all__ = ['epsilon', 'attack_magnitude', 'run_epsilon_sweep', 'run_attack_magnitude_sweep']

BATCH = 4
# what the two commands sweep (module level so a test can shrink them); BASE None = the core's
# default ContinuousLoopConfig (report values, 1 kHz link, encoding from 2 s)
EPS_VALUES = DEFAULT_EPS_VALUES
R_A_VALUES_N_M = DEFAULT_R_A_VALUES_N_M
BASE = None
EPSILON_POST_ATTACK_S = 2.0            # horizon after the injection
ATTACK_MAGNITUDE_POST_ATTACK_S = 20.0


def _chunks(values, n=BATCH):
    values = list(values)
    return [values[i:i + n] for i in range(0, len(values), n)]


def run_epsilon_sweep(eps_values=DEFAULT_EPS_VALUES, progress=None, **kw) -> EpsilonSweep:
    """:func:`sweep_epsilon` in batches of :data:`BATCH`, concatenated; ``progress(done, total,
    what)`` after each batch."""
    parts, done = [], 0
    for chunk in _chunks(eps_values):
        parts.append(sweep_epsilon(chunk, **kw))
        done += len(chunk)
        if progress is not None:
            progress(done, len(eps_values), f'eps <= {max(chunk):g}')
    arrays = {f.name: np.concatenate([getattr(p, f.name) for p in parts])
              for f in fields(EpsilonSweep) if isinstance(getattr(parts[0], f.name), np.ndarray)}
    scalars = {f.name: getattr(parts[0], f.name) for f in fields(EpsilonSweep) if f.name not in arrays}
    return EpsilonSweep(**arrays, **scalars)


def run_attack_magnitude_sweep(r_a_values=DEFAULT_R_A_VALUES_N_M, **kw) -> AttackMagnitudeSweep:
    """:func:`sweep_attack_magnitude` as one vectorised batch (one shared un-attacked reference)."""
    return sweep_attack_magnitude(r_a_values, **kw)


def _write(out: Path, stem: str, doc: dict, plot, sweep) -> tuple[Path, Path]:
    out.mkdir(parents=True, exist_ok=True)
    fig, data = out / f'{stem}.png', out / f'{stem}.json'
    plot(sweep, path=fig)
    data.write_text(json.dumps(doc, indent=2, allow_nan=False))
    return fig, data


def _ms(v) -> str:
    return 'never' if v is None or not np.isfinite(v) else f'{v * 1e3:.0f}'


def epsilon(args) -> int:
    """``spacecraft sweep epsilon``."""
    from spacecraft_nodes.encoding.plots import plot_epsilon_sweep

    with SweepProgress('epsilon', len(EPS_VALUES), unit='value') as progress:
        sweep = run_epsilon_sweep(EPS_VALUES, progress, base=BASE,
                                  post_attack_s=EPSILON_POST_ATTACK_S)
    doc = {'sweep': 'epsilon', **sweep.to_dict()}
    fig, data = _write(Path(args.out), 'epsilon_sweep', doc, plot_epsilon_sweep, sweep)
    if args.json:
        print(json.dumps(doc, indent=2, allow_nan=False))
        return 0
    print(f'Lemma-1 attack (1 N m on pitch) at {sweep.attack_start_s:g} s against the encoded loop; '
          f'guard-free up to eps = {sweep.eps_guard_free:.4f}')
    print(f"{'eps':>8} {'peak_residual':>14} {'mu':>9} {'jump_decades':>13} {'delay_ms':>9} "
          f"{'guard_clips':>12} {'within_guard':>13}")
    for k, e in enumerate(sweep.eps):
        clips = int(sweep.encoder_guard_count[k] + sweep.decoder_guard_count[k])
        print(f'{e:>8.3g} {sweep.peak_residual[k]:>14.3e} {sweep.mu[k]:>9.1e} '
              f'{sweep.residual_jump_decades[k]:>13.1f} {_ms(sweep.detection_delay_s[k]):>9} '
              f'{clips:>12} {str(bool(sweep.within_guard[k])):>13}')
    print(f'fast detection (<= {sweep.fast_detection_s:g} s) for every eps >= '
          f'{sweep.fast_region_eps_min:g}')
    print(f'figure: {fig}\ndata: {data}')
    return 0


def attack_magnitude(args) -> int:
    """``spacecraft sweep attack-magnitude``."""
    from spacecraft_nodes.encoding.plots import plot_attack_magnitude_sweep

    # one vectorised batch: the bar shows the elapsed time until it completes
    with SweepProgress('attack-magnitude', 1, unit='batch', heartbeat_s=2.0) as progress:
        sweep = run_attack_magnitude_sweep(R_A_VALUES_N_M, base=BASE,
                                           post_attack_s=ATTACK_MAGNITUDE_POST_ATTACK_S)
        progress(1, 1, f'{len(R_A_VALUES_N_M)} values and the un-attacked reference')
    doc = {'sweep': 'attack-magnitude', **sweep.to_dict()}
    fig, data = _write(Path(args.out), 'attack_magnitude_sweep', doc, plot_attack_magnitude_sweep,
                       sweep)
    if args.json:
        print(json.dumps(doc, indent=2, allow_nan=False))
        return 0
    print(f'Lemma-1 attack on {sweep.target_axis} at {sweep.attack_start_s:g} s, encoding on, '
          f'{sweep.duration_s - sweep.attack_start_s:g} s after the injection')
    print(f"{'r_a_N_m':>8} {'peak_dev_deg':>13} {'estimate_dev_deg':>17} {'delay_ms':>9}")
    for k, r in enumerate(sweep.r_a_n_m):
        print(f'{r:>8.3g} {np.rad2deg(sweep.peak_attitude_deviation_rad[k]):>13.4f} '
              f'{np.rad2deg(sweep.peak_estimate_deviation_rad[k]):>17.4f} '
              f'{_ms(sweep.detection_delay_s[k]):>9}')
    print(f'linear fit: peak deviation = {np.rad2deg(sweep.slope_rad_per_n_m):.4f} deg/(N m) * r_a '
          f'+ {np.rad2deg(sweep.intercept_rad):.2e} deg, R^2 = {sweep.r_squared:.9f}')
    print(f'figure: {fig}\ndata: {data}')
    return 0
