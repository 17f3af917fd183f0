"""``spacecraft sweep epsilon`` and ``spacecraft sweep attack-magnitude``.

Both run a shipped campaign of core runs (``epsilon``, ``attack_magnitude``: one swept value a run,
in parallel, archived in ``--out/<campaign>/runs/<i>/``) of the pure-numpy loop of
:mod:`spacecraft_nodes.encoding.core.sweep` (the node graph reproduces that loop bit for bit,
tests/encoding/test_graph.py), rebuild the layer's sweep result from the runs' documents, print a
table (or the JSON with ``--json``) and write the figure and the JSON into ``--out``:

* ``epsilon``: the Lemma-1 attack (1 N m on pitch, 0.5 s after the detector arms) against the
  encoded loop for each ``eps`` of :data:`~spacecraft_nodes.encoding.core.sweep.DEFAULT_EPS_VALUES`;
  peak residual and detection delay against ``eps`` (``epsilon_sweep.png``, ``epsilon_sweep.json``).
* ``attack-magnitude``: peak pitch deviation from the un-attacked run against ``r_a``
  (:data:`~spacecraft_nodes.encoding.core.sweep.DEFAULT_R_A_VALUES_N_M`, 20 s after the
  injection), the least-squares line and its R^2 (``attack_magnitude_sweep.png``, ``.json``).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from spacecraft_nodes.encoding.core.sweep import DEFAULT_EPS_VALUES, DEFAULT_R_A_VALUES_N_M

__all__ = ['epsilon', 'attack_magnitude', 'sweep_campaign']

# what the two commands sweep (module level so a test can shrink them); LOOP_KNOBS: changes to the
# core's default loop, as the experiments' parameters (``encoding_start_s``, ``calibration_window_s``)
EPS_VALUES = DEFAULT_EPS_VALUES
R_A_VALUES_N_M = DEFAULT_R_A_VALUES_N_M
LOOP_KNOBS: dict = {}
EPSILON_POST_ATTACK_S = 2.0            # horizon after the injection
ATTACK_MAGNITUDE_POST_ATTACK_S = 20.0


def sweep_campaign(name: str, key: str, values, post_attack_s: float, default_post_attack_s: float):
    """The shipped campaign ``name`` with ``key`` swept over ``values`` and, when they differ from
    the experiment's defaults, the loop knobs and horizon as one override set."""
    from spacecraft_nodes.campaign import load_campaign
    from spacecraft_nodes.campaign.spec import CampaignSpec

    doc = load_campaign(name).model_dump(mode='json', by_alias=True)
    extra = {**LOOP_KNOBS, **({'post_attack_s': post_attack_s} if post_attack_s != default_post_attack_s else {})}
    doc['vary'] = {'grid': {key: [float(v) for v in values]}, **({'list': [extra]} if extra else {})}
    return CampaignSpec.model_validate(doc)


def _run(spec, args):
    """Run the campaign into ``--out/<name>``; its documents, or an exit code."""
    from spacecraft_nodes.campaign.cli import run_sweep_campaigns
    from spacecraft_nodes.campaign.experiments import run_documents

    results = run_sweep_campaigns([spec], Path(args.out), getattr(args, 'jobs', None))
    return results if isinstance(results, int) else run_documents(results[0])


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
    from spacecraft_nodes.campaign.experiments import epsilon_sweep_from_documents
    from spacecraft_nodes.encoding.plots import plot_epsilon_sweep

    docs = _run(sweep_campaign('epsilon', 'eps', EPS_VALUES, EPSILON_POST_ATTACK_S, 2.0), args)
    if isinstance(docs, int):
        return docs
    sweep = epsilon_sweep_from_documents(docs)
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
    from spacecraft_nodes.campaign.experiments import attack_magnitude_sweep_from_documents
    from spacecraft_nodes.encoding.plots import plot_attack_magnitude_sweep

    docs = _run(sweep_campaign('attack_magnitude', 'r_a_n_m', R_A_VALUES_N_M,
                               ATTACK_MAGNITUDE_POST_ATTACK_S, 20.0), args)
    if isinstance(docs, int):
        return docs
    sweep = attack_magnitude_sweep_from_documents(docs)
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
