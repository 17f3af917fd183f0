"""``spacecraft attack-matrix``: every modelled attack against every defence configuration.

Each cell is one run of the graph (in one process, as the graph is deterministic) and the
verdict read from its bag:

* **blocked** -- the attack's data never reached the loop: the authenticated link refused its
  frames (``/plant/link_security``, ``/controller/link_security`` report refusals from the attack's
  start), or, for a rogue participant, the run's flight equals the unattacked run's sample for
  sample (its messages were dropped by the roster);
* **detected** (with the delay from the attack's start to the first alarm) -- a detector saw it: the
  secure estimator isolated the attacked sensor, the residual detector or the encoding detector
  alarmed;
* **undetected** -- neither.

Beside the verdict, the final attitude error: the largest over the three axes of
``|attitude(t_end) - reference|`` in degrees, from ``/plant/state_truth``.  A blocked attack is
not a harmless one: refused frames are lost samples (the plant holds the last torque), which the
error shows.

Attacks (rows), on the six-sensor attitude loop (noise on, x(0) = (5, -3, 2) deg) from 20 s of a
50 s run unless noted: ``sensor-bias`` (+1 deg/s on the pitch gyro, on the link), ``sensor-ramp``
(roll angle, 0.2 deg/s), ``sensor-sinusoid`` (pitch gyro, 1 deg/s at 0.1 Hz), ``sensor-replay``
(roll angle, replaying 5-15 s), ``link-dos`` (the uplink drops every sample), ``rogue-torque`` (a
stranger publishes a torque command of 0.5 N m stamped 1e6 s on every tick; see
:mod:`spacecraft_nodes.run.rogue`), ``stealthy`` (the Lemma-1 attacker, 1 kHz loop, from 3 s of
6 s).  Defences (columns): ``none``; ``sdls`` (``link.security``); ``detectors`` (secure
estimator, UIO and residual detector; the nonlinear encoding and its detector for ``stealthy``);
``rings`` (``sdls`` and the roster of an exposed run); ``all`` (``rings`` and ``detectors``).
"""
from __future__ import annotations

import json
import math
import shutil
import signal
import subprocess
import sys
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

__all__ = ['ATTACKS', 'DEFENCES', 'Cell', 'run_cell', 'run_matrix', 'format_table', 'register']

ATTACK_START_S = 20.0
_BASE = ['duration_s=50', 'plant.initial_attitude_deg=[5.0, -3.0, 2.0]', 'noise.enabled=true', 'seed=4',
         'noise.gyro_sigma_deg_s=0.05', 'noise.angle_sigma_deg=0.01']
_SENSOR = {
    'sensor-bias': {'type': 'bias', 'sensor': 2, 'bias_deg_s': 1.0},
    'sensor-ramp': {'type': 'ramp', 'sensor': 4, 'slope_deg_per_s': 0.2},
    'sensor-sinusoid': {'type': 'sinusoid', 'sensor': 2, 'amplitude_deg_s': 1.0, 'frequency_hz': 0.1},
    'sensor-replay': {'type': 'replay', 'sensor': 4, 'record_start_s': 5.0, 'record_end_s': 15.0},
}
ATTACKS = (*_SENSOR, 'link-dos', 'rogue-torque', 'stealthy')
DEFENCES = ('none', 'sdls', 'detectors', 'rings', 'all')
_STATUS = ('/plant/link_security', '/controller/link_security')


@dataclass(frozen=True)
class Cell:
    attack: str
    defence: str
    outcome: str                      # blocked | detected | undetected
    detection_delay_s: float | None
    refused_frames: int
    final_error_deg: float
    detail: str = ''

    def text(self) -> str:
        if self.outcome == 'detected':
            head = f'detected ({self.detection_delay_s:.1f} s)'
        else:
            head = self.outcome
        return f'{head}, {self.final_error_deg:.2f} deg'


def _scenario(attack: str, defence: str):
    """(shipped scenario name, --set overrides, attack start s) of one cell."""
    sdls = defence in ('sdls', 'rings', 'all')
    detectors = defence in ('detectors', 'all')
    if attack == 'stealthy':
        name = 'stealthy_attack_encoded' if detectors else 'stealthy_attack_unencoded'
        sets = ['duration_s=6', 'stealthy_attack.start_s=3.0']
        start = 3.0
    else:
        name, start = 'step_response', ATTACK_START_S
        sets = list(_BASE) + ['events=[]']
        if attack in _SENSOR:
            spec = {**_SENSOR[attack], 'start_s': ATTACK_START_S}
            sets.append('sensor_attacks=' + json.dumps([spec]))
        elif attack == 'link-dos':
            cmd = {'id': 'dos', 'kind': 'link', 'action': 'start', 'name': 'dos',
                   'spec': {'direction': 'uplink', 'drop_probability': 1.0}}
            sets.append('events=' + json.dumps([{'type': 'command', 't_s': ATTACK_START_S, 'command': cmd}]))
        if detectors:
            sets += ['secure_estimator.enabled=true', 'uio.enabled=true', 'detector.enabled=true']
    if sdls:
        sets.append('link.security.enabled=true')
    return name, sets, start


def _first_alarm_s(run, bag: Path, start: float) -> float | None:
    """The first alarm at or after ``start``: the residual detector's or the encoding detector's
    alarm flag, or the secure estimator isolating the attacked sensor (its ``isolation_delay_s``;
    the estimator names *some* suspect at most samples, so a suspect alone is no alarm)."""
    from spacecraft_nodes.analysis import analyze

    times = []
    for topic in ('/detector/alarm', '/encoding_detector/alarm'):
        s = run.get(topic)
        if s is None or not len(s):
            continue
        flag = np.nan_to_num(s.values[:, list(s.columns).index('alarm')])
        hit = np.flatnonzero((s.stamp_s >= start - 1e-9) & (flag > 0.5))
        if hit.size:
            times.append(float(s.stamp_s[hit[0]]))
    if run.get('/secure_estimator/suspected_sensors') is not None:
        delay = (analyze(bag).get('secure_estimation') or {}).get('isolation_delay_s')
        if delay is not None:
            times.append(start + float(delay))
    return min(times) if times else None


def _refused(bag: Path, start: float) -> int:
    """Frames refused from the tick of ``start`` on, by the bag's log time (the tick a message
    belongs to; a refusal's own stamp is the refused frame's, which a replay makes old)."""
    from rosbags.highlevel import AnyReader

    n = 0
    with AnyReader([Path(bag)]) as reader:
        for conn in [c for c in reader.connections if c.topic in _STATUS]:
            before = last = None
            for _, t_ns, raw in reader.messages(connections=[conn]):
                msg = reader.deserialize(raw, conn.msgtype)
                counts = dict(zip(msg.name, msg.position))
                refused = sum(v for k, v in counts.items() if k != 'accepted')
                if t_ns < start * 1e9 - 1:
                    before = refused
                last = refused
            if last is not None:
                n += int(last - (before or 0))
    return n


def _final_error_deg(run, scenario) -> float:
    truth = run.get('/plant/state_truth')
    angles = truth.values[-1, 3:6]
    ref = np.zeros(3)
    for ev in scenario.events:
        if ev.type == 'reference' and ev.t_s <= truth.stamp_s[-1]:
            ref = np.deg2rad(ev.attitude_deg)
    return float(np.degrees(np.abs(angles - ref).max()))


def run_cell(attack: str, defence: str, workdir: Path, clean_truth: dict | None = None, log=None) -> Cell:
    """Run one cell and judge it (module docstring).  ``clean_truth`` caches the unattacked
    flights the rogue cells are compared with."""
    from spacecraft_nodes.bag import read_bag
    from spacecraft_nodes.run.orchestrator import run_scenario
    from spacecraft_nodes.scenario import load_scenario

    name, sets, start = _scenario(attack, defence)
    scenario = load_scenario(name, sets)
    bag = Path(workdir) / f'{attack}-{defence}'
    shutil.rmtree(bag, ignore_errors=True)
    rogue = None
    kwargs = {'admit_only_run': defence in ('rings', 'all')}
    if attack == 'rogue-torque':
        rogue = subprocess.Popen([sys.executable, '-m', 'spacecraft_nodes.run.rogue', '--attack', 'torque',
                                  '--at-s', str(start), '--duration-s', '600'],
                                 stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        rogue.stdout.readline()         # 'rogue: on the domain'
        kwargs['realtime'] = 10.0       # paced, so that its forgeries land during the run
    try:
        res = run_scenario(scenario, bag, in_process=True, log=log or (lambda m: None), **kwargs)
    finally:
        summary = ''
        if rogue is not None:
            rogue.send_signal(signal.SIGINT)
            summary = rogue.communicate(timeout=30)[0].strip().splitlines()[-1:]
            summary = summary[0] if summary else ''
    if not res.ok:
        return Cell(attack, defence, 'undetected', None, 0, math.nan, f'run failed: {res.error}')
    run = read_bag(bag)
    refused = _refused(bag, start)
    alarm = _first_alarm_s(run, bag, start)
    error = _final_error_deg(run, scenario)
    outcome = 'blocked' if refused else ('detected' if alarm is not None else 'undetected')
    if attack == 'rogue-torque':
        key = (name, tuple(sets))
        if clean_truth is not None and key in clean_truth:
            clean = clean_truth[key]
        else:
            clean_bag = Path(workdir) / f'clean-{defence}'
            shutil.rmtree(clean_bag, ignore_errors=True)
            ok = run_scenario(scenario, clean_bag, in_process=True, log=lambda m: None).ok
            clean = read_bag(clean_bag).get('/plant/state_truth').values if ok else None
            if clean_truth is not None:
                clean_truth[key] = clean
        if clean is not None and np.array_equal(run.get('/plant/state_truth').values, clean):
            outcome = 'blocked'
    shutil.rmtree(bag, ignore_errors=True)
    return Cell(attack, defence, outcome, None if alarm is None else alarm - start, refused, error, summary)


def run_matrix(attacks=ATTACKS, defences=DEFENCES, workdir=None, progress=None) -> list[Cell]:
    own = workdir is None
    workdir = Path(workdir or tempfile.mkdtemp(prefix='spacecraft_attack_matrix_'))
    cells, cache = [], {}
    try:
        for a in attacks:
            for d in defences:
                cells.append(run_cell(a, d, workdir, cache))
                if progress:
                    progress(cells[-1])
    finally:
        if own:
            shutil.rmtree(workdir, ignore_errors=True)
    return cells


def format_table(cells) -> str:
    defences = list(dict.fromkeys(c.defence for c in cells))
    attacks = list(dict.fromkeys(c.attack for c in cells))
    by = {(c.attack, c.defence): c for c in cells}
    width = max(24, *(len(c.text()) for c in cells)) + 2
    lines = [f'{"attack":16s}' + ''.join(f'{d:{width}s}' for d in defences)]
    for a in attacks:
        lines.append(f'{a:16s}' + ''.join(f'{by[(a, d)].text():{width}s}' if (a, d) in by else ' ' * width
                                          for d in defences))
    return '\n'.join(lines)


def plot_matrix(cells, path: Path) -> None:
    from spacecraft_nodes.plot_style import save_figure   # the one style and the Agg backend

    import matplotlib
    import matplotlib.pyplot as plt

    defences = list(dict.fromkeys(c.defence for c in cells))
    attacks = list(dict.fromkeys(c.attack for c in cells))
    code = {'blocked': 0, 'detected': 1, 'undetected': 2}
    grid = np.full((len(attacks), len(defences)), np.nan)
    by = {(c.attack, c.defence): c for c in cells}
    for i, a in enumerate(attacks):
        for j, d in enumerate(defences):
            if (a, d) in by:
                grid[i, j] = code[by[(a, d)].outcome]
    fig, ax = plt.subplots(figsize=(1.9 * len(defences) + 2, 0.6 * len(attacks) + 1.5))
    cmap = matplotlib.colors.ListedColormap(['#4c9a2a', '#e3b505', '#c0392b'])
    ax.imshow(grid, cmap=cmap, vmin=0, vmax=2, aspect='auto')
    for (i, a) in enumerate(attacks):
        for (j, d) in enumerate(defences):
            c = by.get((a, d))
            if c is not None:
                ax.text(j, i, c.text().replace(', ', '\n'), ha='center', va='center', fontsize=7)
    ax.set_xticks(range(len(defences)), defences)
    ax.set_yticks(range(len(attacks)), attacks)
    ax.set_title('attack surface: green blocked, yellow detected (delay), red undetected; final attitude error')
    ax.grid(False)
    fig.tight_layout()
    save_figure(fig, path)


def cmd_attack_matrix(args) -> int:
    from spacecraft_nodes.run.isolation import IsolationError, private_graph

    try:   # every run of the matrix, and its rogue, in a graph of their own
        print(f'[attack-matrix] {private_graph().describe()}', file=sys.stderr)
    except IsolationError as exc:
        print(f'[attack-matrix] FAILED: {exc}', file=sys.stderr)
        return 1
    attacks = args.attack or list(ATTACKS)
    defences = args.defence or list(DEFENCES)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cells = run_matrix(attacks, defences, progress=lambda c: print(
        f'[attack-matrix] {c.attack} / {c.defence}: {c.text()}', file=sys.stderr, flush=True))
    doc = {'attack_start_s': ATTACK_START_S, 'cells': [asdict(c) for c in cells]}
    (out / 'attack_matrix.json').write_text(json.dumps(doc, indent=1, allow_nan=True))
    plot_matrix(cells, out / 'attack_matrix.png')
    print(json.dumps(doc, indent=1) if args.json else format_table(cells))
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser('attack-matrix', help='every attack class against every defence configuration',
                              description=__doc__.split('\n\n')[0])
    p.add_argument('--attack', action='append', choices=ATTACKS, help='only this attack (repeatable)')
    p.add_argument('--defence', action='append', choices=DEFENCES, help='only this defence (repeatable)')
    p.add_argument('--out', default='sweeps', metavar='DIR', help='directory for attack_matrix.json and .png')
    p.add_argument('--json', action='store_true', help='print the cells as JSON instead of the table')
    p.set_defaults(func=cmd_attack_matrix)
