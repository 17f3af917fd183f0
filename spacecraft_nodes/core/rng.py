"""Named, reproducible random streams derived from the scenario's seed.

Every component draws from its own stream, ``stream(seed, 'plant/noise')``, so adding a draw
in one component never shifts another's numbers, and the same scenario and seed always give the
same samples.  The stream name is hashed with SHA-256 (Python's ``hash`` is salted per process).
"""
from __future__ import annotations

import hashlib

import numpy as np

__all__ = ['stream']


def stream(seed: int, name: str) -> np.random.Generator:
    """Return an independent ``numpy.random.Generator`` for component ``name`` under ``seed``."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f'seed must be a non-negative integer, got {seed!r}')
    digest = hashlib.sha256(name.encode('utf-8')).digest()
    key = tuple(int.from_bytes(digest[i:i + 4], 'little') for i in range(0, 16, 4))
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(int(seed), spawn_key=key)))
