#!/usr/bin/env python3
"""Cost of sealing and opening one SDLS-style link frame, beside the tick periods.

Usage::

    .venv/bin/python scripts/bench_sdls.py [--reps 20000]

For the payloads that cross the link -- a six- and a nine-channel sensor sample and a torque
command (:mod:`spacecraft_nodes.core.link_payload`) -- it measures the median wall time of one
``FrameSender.seal`` (time and security headers, AES-256-GCM encryption and tag) and of one ``FrameReceiver.open``
(length and SPI checks, tag verification, decryption, anti-replay window), each timed with
``time.perf_counter`` around batches of 100 calls, and prints them as microseconds and as a share
of the 100 ms tick (the attitude scenarios) and of the 1 ms tick (the encoding scenarios).  Each
tick seals and opens one sensor frame and one torque frame.
"""
from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from spacecraft_nodes.core.link_payload import TIME_HEADER_OCTETS, pack_values, time_header  # noqa: E402
from spacecraft_nodes.core.sdls import (  # noqa: E402
    OVERHEAD_OCTETS, FrameReceiver, FrameSender, SecurityAssociation,
)

BATCH = 100
PAYLOADS = {'measurement (six)': 6, 'measurement (nine)': 9, 'torque command': 3}
TICKS_S = {'100 ms': 0.1, '1 ms': 0.001}


def _median_us(fn, reps: int) -> float:
    times = []
    for _ in range(max(reps // BATCH, 5)):
        t0 = time.perf_counter()
        for _ in range(BATCH):
            fn()
        times.append((time.perf_counter() - t0) / BATCH)
    return statistics.median(times) * 1e6


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--reps', type=int, default=20000)
    args = ap.parse_args(argv)
    sa = SecurityAssociation(1, os.urandom(32))
    print(f'python {platform.python_version()}, {platform.machine()}, {os.cpu_count()} CPUs; '
          f'median of batches of {BATCH}, {args.reps} calls each')
    print(f'{"payload":20s} {"frame_B":>7s} {"seal_us":>8s} {"open_us":>8s} '
          + ' '.join(f'{"share of " + k:>14s}' for k in TICKS_S))
    per_tick_us = 0.0
    for name, n in PAYLOADS.items():
        payload, header = pack_values([0.1] * n), time_header(123_400_000)
        tx = FrameSender(sa)
        seal_us = _median_us(lambda: tx.seal(payload, header), args.reps)
        frames = iter([tx.seal(payload, header) for _ in range(args.reps + 10 * BATCH)])
        rx = FrameReceiver(sa, window=1 << 30, primary_header_octets=TIME_HEADER_OCTETS)
        open_us = _median_us(lambda: rx.open(next(frames)), args.reps)
        assert rx.counters.rejected == 0
        if name != 'measurement (nine)':
            per_tick_us += seal_us + open_us
        shares = ' '.join(f'{(seal_us + open_us) * 1e-6 / s:14.2e}' for s in TICKS_S.values())
        print(f'{name:20s} {len(payload) + TIME_HEADER_OCTETS + OVERHEAD_OCTETS:7d} {seal_us:8.2f} {open_us:8.2f} {shares}')
    print('one tick (six-channel sample + torque, sealed and opened): '
          f'{per_tick_us:.1f} us = ' + ', '.join(f'{per_tick_us * 1e-6 / s:.2e} of the {k} tick'
                                                 for k, s in TICKS_S.items()))
    return 0


if __name__ == '__main__':
    sys.exit(main())
