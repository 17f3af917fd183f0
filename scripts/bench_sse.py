#!/usr/bin/env python3
"""Cost of one secure-state-estimator step: stacked arrays against a plain per-observer loop.

Usage::

    .venv/bin/python scripts/bench_sse.py [--reps 2000] [--loop-budget-s 2.0]

For N = 6, 9, 12, 15 sensors and M = 1, 2 attacks it builds :class:`SecureStateEstimator`
(stacked) and :class:`LoopSecureStateEstimator` (reference loop) on the nominal attitude model
(``Ts = 0.1 s``), feeds both the same measurement sequence and reports the median wall time of
one ``step`` (input checks, all observers, all scores ``pi_S``, decoder, result object) in
microseconds, measured with ``time.perf_counter`` around every call.  The sensor suites:

* N = 6:  ``six``  - 3 rate gyros + 3 angle sensors (C = I6).
* N = 9:  ``nine`` - six + summation sensors phi+theta, theta+psi, phi+psi.
* N = 12: nine + difference sensors phi-theta, theta-psi, psi-phi (three more skewed attitude
  heads; no plane contains more than four of the nine angle rows, so M = 2 becomes feasible).
* N = 15: twelve + a redundant rate-gyro triad (a second IMU) measuring p, q, r again.

A combination whose candidate pool is empty (six sensors with M = 2: no 2-sensor subset is
observable) is listed as infeasible.  "Thm 1" says whether Theorem 1 holds (the estimator still
runs on the observable subsets when it does not, as for the six-sensor suite with M = 1).
Target: N = 9, M = 1 under 100 us per step.

A second table takes generic systems - a random marginally stable ``A`` with ``n = 6`` states
(rotations by distinct angles, seeded) and ``N`` random single-row sensors, so Theorem 1 holds
and the bank is the full ``C(N, N-M) + C(N, N-2M)`` - and prints, against ``N`` and that bank
size, the construction time and the median microseconds per decision of both modes side by
side: the recursive bank (:class:`SecureStateEstimator`, one ``step``) and the finite-window
mode (:class:`WindowSecureEstimator`, one ``decide`` over ``T = n`` samples).  A bank larger than
``--max-bank`` observers is not built (the line says so): that is where the bank stops being
feasible on this machine.

OpenBLAS threads: the script sets ``OPENBLAS_NUM_THREADS=1`` unless the variable is already set.
Every matrix here is tiny, so BLAS threads only add contention; on a 2-CPU machine they slow
the observer design (``solve_discrete_are``) about 15x, while the step times are the same either
way.  Set the variable yourself to measure another setting.
"""
from __future__ import annotations

import os

os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')   # before numpy is imported

import argparse  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from math import comb  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from spacecraft_nodes.core.model import AttitudeModel  # noqa: E402
from spacecraft_nodes.secure_estimation.core.secure_estimator import (  # noqa: E402
    LoopSecureStateEstimator, SecureEstimatorError, SecureStateEstimator, WindowSecureEstimator)
from spacecraft_nodes.core.sensors import sensor_suite  # noqa: E402

SENSOR_COUNTS = (6, 9, 12, 15)
ATTACK_BUDGETS = (1, 2)
TARGET_US = 100.0
SEQUENCE_SEED = 4
SEQUENCE_LENGTH = 256
CHECK_STEPS = 64
ANGLE_SCALE_RAD = np.radians(5.0)
GENERIC_STATES = 6
GENERIC_SENSOR_COUNTS = (6, 9, 12, 15, 20, 25, 30, 35)
GENERIC_ATTACK_BUDGETS = (1, 2, 3)
MAX_BANK = 20_000
"""Default cap on the observers built for the generic table (memory and construction time)."""
RATE_SCALE_RAD_S = np.radians(0.5)


def bench_suite(n_sensors: int) -> tuple[str, np.ndarray]:
    """Description and C matrix of the benchmark suite with ``n_sensors`` rows."""
    nine = sensor_suite('nine').C
    diff = np.zeros((3, 6))
    diff[0, [3, 4]] = (1.0, -1.0)
    diff[1, [4, 5]] = (1.0, -1.0)
    diff[2, [5, 3]] = (1.0, -1.0)
    suites = {
        6: ('six: 3 gyros + 3 angles', sensor_suite('six').C),
        9: ('nine: six + 3 angle sums', nine),
        12: ('nine + 3 angle differences', np.vstack([nine, diff])),
        15: ('twelve + redundant gyro triad', np.vstack([nine, diff, np.eye(6)[:3]])),
    }
    return suites[n_sensors]


def measurement_sequence(C: np.ndarray, model: AttitudeModel, rng: np.random.Generator):
    """A short deterministic trajectory (rates ~0.5 deg/s, angles ~5 deg) and its inputs."""
    x = np.concatenate([RATE_SCALE_RAD_S * rng.standard_normal(3),
                        ANGLE_SCALE_RAD * rng.standard_normal(3)])
    U = 0.01 * rng.standard_normal((SEQUENCE_LENGTH, 3))
    Y = np.empty((SEQUENCE_LENGTH, C.shape[0]))
    for k in range(SEQUENCE_LENGTH):
        Y[k] = C @ x
        x = model.A_d @ x + model.B_d @ U[k]
    return Y, U


def time_steps(est, Y, U, reps: int, budget_s: float) -> tuple[float, int]:
    """Median microseconds per step over up to ``reps`` steps (stops after ``budget_s``)."""
    est.reset()
    for k in range(min(16, len(Y))):                      # warm-up
        est.step(Y[k], U[k])
    samples = []
    start = time.perf_counter()
    for r in range(reps):
        k = r % len(Y)
        t0 = time.perf_counter()
        est.step(Y[k], U[k])
        samples.append(time.perf_counter() - t0)
        if time.perf_counter() - start > budget_s and len(samples) >= 20:
            break
    return float(np.median(samples) * 1e6), len(samples)


def max_difference(a, b, Y, U) -> float:
    """Largest |x_hat| and |pi| difference of the two implementations over the first
    ``CHECK_STEPS`` samples (``inf`` if they ever trust different subsets)."""
    a.reset()
    b.reset()
    worst = 0.0
    for y, u in zip(Y[:CHECK_STEPS], U[:CHECK_STEPS]):
        ea, eb = a.step(y, u), b.step(y, u)
        worst = max(worst, float(np.max(np.abs(ea.x_hat - eb.x_hat))),
                    float(np.max(np.abs(ea.pi - eb.pi))))
        if ea.sigma_subset != eb.sigma_subset:
            return float('inf')
    return worst


def cpu_model() -> str:
    """The CPU model name from /proc/cpuinfo (or the platform's processor string)."""
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                return line.split(':', 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or 'unknown CPU'


def generic_system(n: int, n_sensors: int, rng: np.random.Generator):
    """Random marginally stable, cyclic ``A`` (rotations by distinct angles), ``B`` and
    ``n_sensors`` random single-row sensors."""
    A = np.zeros((n, n))
    for i in range(n // 2):
        th = 0.05 + 0.7 * i + 0.5 * rng.random()
        A[2 * i:2 * i + 2, 2 * i:2 * i + 2] = [[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]]
    if n % 2:
        A[-1, -1] = 0.97
    Q = np.linalg.qr(rng.standard_normal((n, n)))[0]
    return Q @ A @ Q.T, rng.standard_normal((n, 2)), rng.standard_normal((n_sensors, n))


def time_calls(call, reps: int, budget_s: float) -> float:
    """Median microseconds of ``call()`` over up to ``reps`` calls (stops after ``budget_s``)."""
    samples = []
    start = time.perf_counter()
    for _ in range(reps):
        t0 = time.perf_counter()
        call()
        samples.append(time.perf_counter() - t0)
        if time.perf_counter() - start > budget_s and len(samples) >= 20:
            break
    return float(np.median(samples) * 1e6)


def generic_table(reps: int, budget_s: float, max_bank: int) -> None:
    """Both modes against N and the bank size on generic systems (module docstring)."""
    n = GENERIC_STATES
    print(f'\ngeneric systems: random (A, C), n = {n} states, N single-row sensors; bank = '
          f'C(N, N-M) + C(N, N-2M); window T = n samples; not built above {max_bank} observers')
    head = (f"{'N':>3} {'M':>2} {'bank':>8} {'pairs':>9}  {'build s':>8} {'recursive us':>12} "
            f"{'window us':>10} {'window/rec':>10}")
    print(head)
    print('-' * len(head))
    for N in GENERIC_SENSOR_COUNTS:
        rng = np.random.default_rng(SEQUENCE_SEED + N)
        A, B, C = generic_system(n, N, rng)
        x = rng.standard_normal(n)
        Y = np.empty((SEQUENCE_LENGTH, N))
        U = 0.1 * rng.standard_normal((SEQUENCE_LENGTH, 2))
        for k in range(SEQUENCE_LENGTH):
            Y[k] = C @ x
            x = A @ x + B @ U[k]
        for M in GENERIC_ATTACK_BUDGETS:
            if N <= 2 * M:
                continue
            bank = comb(N, N - M) + comb(N, N - 2 * M)
            pairs = comb(N, N - M) * comb(N - M, N - 2 * M)
            if bank > max_bank:
                print(f'{N:>3} {M:>2} {bank:>8} {pairs:>9}  not built: bank above {max_bank}')
                continue
            t0 = time.perf_counter()
            rec = SecureStateEstimator(A, B, C, M)
            build = time.perf_counter() - t0
            win = WindowSecureEstimator(A, B, C, M)
            counter = iter(range(10**9))

            def step():
                k = next(counter) % SEQUENCE_LENGTH
                rec.step(Y[k], U[k])

            t_rec = time_calls(step, reps, budget_s)
            T = win.window
            t_win = time_calls(lambda: win.decide(Y[:T], U[:T]), reps, budget_s)
            print(f'{N:>3} {M:>2} {bank:>8} {pairs:>9}  {build:>8.2f} {t_rec:>12.1f} '
                  f'{t_win:>10.1f} {t_win / t_rec:>9.1f}x')


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--reps', type=int, default=2000, help='steps timed per estimator')
    parser.add_argument('--loop-budget-s', type=float, default=2.0,
                        help='wall-time cap per timing run (large loop banks stop early)')
    parser.add_argument('--max-bank', type=int, default=MAX_BANK,
                        help='largest bank (observers) built for the generic table')
    parser.add_argument('--generic-only', action='store_true',
                        help='only the generic-systems table (both modes)')
    args = parser.parse_args(argv)

    model = AttitudeModel()
    print(f'machine: {cpu_model()}, {platform.machine()}, {platform.system()}')
    print(f'secure estimator step cost - python {platform.python_version()}, numpy '
          f'{np.__version__}, {os.cpu_count()} CPU(s), OPENBLAS_NUM_THREADS='
          f'{os.environ["OPENBLAS_NUM_THREADS"]}, median of up to {args.reps} steps')
    head = (f"{'N':>3} {'M':>2}  {'suite':<30} {'Thm 1':<5} {'obs (S+P)':>11}  "
            f"{'batched us':>10} {'loop us':>10} {'loop/batched':>12}  {'max |diff|':>10}")
    if args.generic_only:
        generic_table(args.reps, args.loop_budget_s, args.max_bank)
        return 0
    print(head)
    print('-' * len(head))
    target = None
    for N in SENSOR_COUNTS:
        label, C = bench_suite(N)
        Y, U = measurement_sequence(C, model, np.random.default_rng(SEQUENCE_SEED))
        for M in ATTACK_BUDGETS:
            try:
                fast = SecureStateEstimator(model.A_d, model.B_d, C, M)
                slow = LoopSecureStateEstimator(model.A_d, model.B_d, C, M)
            except SecureEstimatorError:
                note = 'infeasible: no observable candidate subset'
                print(f'{N:>3} {M:>2}  {label:<30} {"no":<5} {"-":>11}  {note}')
                continue
            n1, n2 = len(fast.subsets), len(fast.level2_subsets)
            t_fast, _ = time_steps(fast, Y, U, args.reps, args.loop_budget_s)
            t_slow, _ = time_steps(slow, Y, U, args.reps, args.loop_budget_s)
            diff = max_difference(fast, slow, Y, U)
            thm = 'yes' if fast.report.theorem1_holds else 'no'
            print(f'{N:>3} {M:>2}  {label:<30} {thm:<5} {f"{n1}+{n2}":>11}  {t_fast:>10.1f} '
                  f'{t_slow:>10.1f} {t_slow / t_fast:>11.1f}x  {diff:>10.1e}')
            if (N, M) == (9, 1):
                target = t_fast
    if target is not None:
        verdict = 'meets' if target < TARGET_US else 'MISSES'
        print(f'\nN = 9, M = 1: {target:.1f} us per step (batched) - {verdict} the '
              f'{TARGET_US:.0f} us target')
    generic_table(args.reps, args.loop_budget_s, args.max_bank)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
