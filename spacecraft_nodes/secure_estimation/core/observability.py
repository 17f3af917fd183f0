"""Observability of ``(A, C_J)`` over sensor subsets, for secure state estimation.

Secure state estimation against ``M`` attacked sensors (Chong, Wakaiki, Hespanha, ACC 2015)
runs one observer for every ``(N - M)``-sensor subset ``S`` (level 1) and every
``(N - 2M)``-sensor subset ``P`` (level 2).  Its Theorem 1 states that the state can be
reconstructed whatever ``M`` sensors are attacked iff::

    N > 2M   and   (A, C_J) is observable for every J with |J| = N - 2M.

This module answers, for a given ``(A, C)`` and attack budget ``M``, which level-1 and
level-2 subsets are observable, whether Theorem 1 holds, and which single-sensor attacks the
decoder can isolate when it (as :mod:`.secure_estimator` does) keeps only the observable
subsets in its candidate pool.

Functions are named after the mathematics, python-control style: :func:`obsv` is the
observability matrix ``O = [C; C A; ...; C A^(n-1)]``, :func:`is_observable` tests
``rank O == n``.

Sensors and rows
----------------
By default every row of ``C`` is one sensor.  A sensor that delivers several rows (a
three-axis gyro package as one unit, say) is described by ``groups``: ``groups[i]`` lists the
0-based rows of sensor ``i``.  Subsets are sets of sensors; user-facing reports number sensors
from 1 (``sensor 4`` is the roll-angle sensor of the ``six`` suite), arrays index from 0.

Isolability (definition used in the report)
-------------------------------------------
Call a level-1 subset ``S`` a *candidate* when ``(A, C_S)`` is observable and ``S`` contains
at least one observable level-2 subset ``P`` (otherwise its score
``pi_S = max_P ||x_hat_S - x_hat_P||`` has nothing to compare against).  An attack on the
sensor set ``K`` (``|K| <= M``) is *isolable* iff

(I1) some candidate ``S`` excludes ``K`` (``S`` and ``K`` disjoint): a clean hypothesis is in
     the pool, its own observers and all its level-2 observers are attack free, so its score
     ``pi_S`` converges to zero; and
(I2) every candidate ``S'`` that contains a sensor of ``K`` contains an observable level-2
     subset ``P`` disjoint from ``K``: each contaminated hypothesis is cross-checked by a
     clean sub-observer converging to the true state, so ``pi_S'`` stays away from zero for
     any attack that moves the contaminated observer (every bias, ramp or sinusoid that is
     not annihilated by its gain).

``isolable_sensors`` lists the sensors ``i`` for which ``K = {i}`` is isolable;
``blind_sensors`` those that fail (I1) (every candidate uses them, so an attack on them is
never excluded - the six-sensor angle sensors).  Theorem 1 implies (I1) and (I2) for every
``K``; the converse is false, which is why the six-sensor suite still isolates a rate gyro.
The simpler rule "there is an observable ``S`` excluding ``i`` whose level-2 subsets are
*all* observable" is *not* used: it declares no sensor of the six-sensor suite isolable,
contrary to what the decoder does (report, "The headline finding").
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from itertools import combinations
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from spacecraft_nodes.errors import ObservabilityError

__all__ = [
    'ObservabilityError', 'obsv', 'observability_rank', 'is_observable', 'sensor_groups',
    'subset_rows', 'sensor_subsets', 'observability_index', 'observable_subsets',
    'SubsetObservability',
    'ObservabilityReport', 'attack_is_isolable', 'analyze_observability',
    'analyze_suite_observability',
]


def _as_system(A: ArrayLike, C: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    A = np.asarray(A, dtype=float)
    C = np.asarray(C, dtype=float)
    if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] == 0:
        raise ObservabilityError(f'A must be a non-empty square matrix, got shape {A.shape}')
    if C.ndim == 1:
        C = C.reshape(1, -1)
    if C.ndim != 2 or C.shape[1] != A.shape[0]:
        raise ObservabilityError(f'C must have one column per state ({A.shape[0]}), got shape '
                                 f'{C.shape}')
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(C))):
        raise ObservabilityError('A and C must contain only finite numbers (no NaN or Inf)')
    return A, C


def obsv(A: ArrayLike, C: ArrayLike) -> NDArray[np.float64]:
    """Observability matrix ``O = [C; C A; C A^2; ...; C A^(n-1)]``.

    Parameters
    ----------
    A : array_like (n, n)
    C : array_like (p, n)

    Returns
    -------
    ndarray (n p, n)
    """
    A, C = _as_system(A, C)
    blocks = [C]
    for _ in range(A.shape[0] - 1):
        blocks.append(blocks[-1] @ A)
    return np.vstack(blocks)


def observability_rank(A: ArrayLike, C: ArrayLike, rtol: float | None = None) -> int:
    """Rank of :func:`obsv` ``(A, C)``; an empty ``C`` (no rows) has rank 0.

    ``rtol`` is the singular-value threshold relative to the largest singular value
    (``None``: numpy's default ``max(shape) * eps``).
    """
    A, C = _as_system(A, C)
    if C.shape[0] == 0:
        return 0
    O = obsv(A, C)
    if rtol is None:
        return int(np.linalg.matrix_rank(O))
    if not rtol >= 0:
        raise ObservabilityError(f'rtol must be >= 0, got {rtol}')
    return int(np.linalg.matrix_rank(O, rtol=rtol))


def observability_index(A: ArrayLike, C_subsets: Sequence[ArrayLike], rtol: float | None = None
                        ) -> int:
    """Largest observability index over the subsets: the fewest samples ``T`` for which every
    ``O_J(T) = [C_J; C_J A; ...; C_J A^(T-1)]`` has rank ``n`` (at most ``n``; 1 with no
    subsets).  Fewer samples than this leave some subset unable to fix the state, so no
    attack set can be told apart yet."""
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    worst = 1
    for C_J in C_subsets:
        block = O = np.atleast_2d(np.asarray(C_J, dtype=float))
        T = 1
        while T < n and int(np.linalg.matrix_rank(O, rtol=rtol)) < n:
            block = block @ A
            O = np.vstack([O, block])
            T += 1
        worst = max(worst, T)
    return worst


def is_observable(A: ArrayLike, C: ArrayLike, rtol: float | None = None) -> bool:
    """``True`` iff ``rank obsv(A, C) == n`` (the pair ``(A, C)`` is observable)."""
    return observability_rank(A, C, rtol) == np.asarray(A).shape[0]


def sensor_groups(n_rows: int, groups: Sequence[Sequence[int]] | None = None
                  ) -> tuple[tuple[int, ...], ...]:
    """Validate and return the 0-based rows of every sensor (default: one row per sensor).

    Raises
    ------
    ObservabilityError
        If a row index is out of range, a row belongs to two sensors, a row belongs to none, or
        a sensor has no rows.
    """
    if groups is None:
        return tuple((i,) for i in range(n_rows))
    out = []
    seen: set[int] = set()
    for number, rows in enumerate(groups, start=1):
        rows = tuple(int(r) for r in rows)
        if not rows:
            raise ObservabilityError(f'sensor {number} has no rows of C')
        for r in rows:
            if not 0 <= r < n_rows:
                raise ObservabilityError(f'sensor {number} uses row {r}, but C has rows 0..'
                                         f'{n_rows - 1}')
            if r in seen:
                raise ObservabilityError(f'row {r} of C is assigned to more than one sensor')
            seen.add(r)
        out.append(rows)
    missing = sorted(set(range(n_rows)) - seen)
    if missing:
        raise ObservabilityError(f'rows {missing} of C belong to no sensor; list them in groups')
    return tuple(out)


def subset_rows(groups: Sequence[Sequence[int]], subset: Sequence[int]) -> list[int]:
    """Rows of ``C`` measured by the sensors in ``subset`` (0-based sensor indices)."""
    return sorted(r for i in subset for r in groups[i])


def sensor_subsets(n_sensors: int, size: int) -> list[tuple[int, ...]]:
    """All ``size``-sensor subsets of ``range(n_sensors)`` in lexicographic order (0-based)."""
    if size < 0 or size > n_sensors:
        return []
    return list(combinations(range(n_sensors), size))


def observable_subsets(A: ArrayLike, C: ArrayLike, size: int,
                       groups: Sequence[Sequence[int]] | None = None,
                       rtol: float | None = None) -> list[tuple[int, ...]]:
    """The ``size``-sensor subsets ``J`` (0-based) with ``(A, C_J)`` observable."""
    A, C = _as_system(A, C)
    grp = sensor_groups(C.shape[0], groups)
    return [J for J in sensor_subsets(len(grp), size)
            if is_observable(A, C[subset_rows(grp, J)], rtol)]


def _one_based(subset: Sequence[int]) -> tuple[int, ...]:
    return tuple(int(i) + 1 for i in subset)


def _fmt(subset: Sequence[int]) -> str:
    return '{' + ','.join(str(i) for i in subset) + '}'


@dataclass(frozen=True)
class SubsetObservability:
    """Observability of one sensor subset.

    Attributes
    ----------
    sensors : tuple of int
        1-based sensor numbers.
    rank : int
        ``rank obsv(A, C_J)``.
    observable : bool
        ``rank == n``.
    """

    sensors: tuple[int, ...]
    rank: int
    observable: bool

    def to_dict(self) -> dict:
        return {'sensors': list(self.sensors), 'rank': self.rank, 'observable': self.observable}


def _mask(subset: Sequence[int]) -> int:
    out = 0
    for i in subset:
        out |= 1 << int(i)
    return out


def attack_is_isolable(attacked: Sequence[int],
                       candidates: dict[tuple[int, ...], Sequence[tuple[int, ...]]]) -> bool:
    """Conditions (I1) and (I2) of the module docstring for the attack set ``K = attacked``.

    Parameters
    ----------
    attacked : sequence of int
        Sensor numbers of ``K`` (the same numbering as ``candidates``, e.g. 1-based).
    candidates : dict
        Maps every candidate level-1 subset ``S`` to its observable level-2 subsets ``P``.

    Returns
    -------
    bool
        (I1) some candidate is disjoint from ``K`` and (I2) every candidate meeting ``K``
        contains an observable level-2 subset disjoint from ``K``.
    """
    K = _mask(attacked)
    masks = [(_mask(S), [_mask(P) for P in children]) for S, children in candidates.items()]
    if not any(S & K == 0 for S, _ in masks):
        return False
    return all(any(P & K == 0 for P in children) for S, children in masks if S & K)


@dataclass(frozen=True)
class ObservabilityReport:
    """What the observability analysis found for ``(A, C)`` and attack budget ``M``.

    All sensor numbers are 1-based.  ``to_text()`` is the CLI's human-readable form,
    ``to_dict()`` / ``to_json()`` its ``--json`` form.

    Attributes
    ----------
    suite : str or None
        Name of the sensor suite, when built from one.
    n_states, n_sensors, attacks : int
        ``n``, ``N`` and ``M``.
    sensor_names : tuple of str
    fully_observable : bool
        ``(A, C)`` with all sensors is observable.
    level1, level2 : tuple of SubsetObservability
        Every ``(N - M)``- and every ``(N - 2M)``-sensor subset (empty when the size is < 1).
    candidates : tuple of tuple of int
        Observable level-1 subsets that contain at least one observable level-2 subset (the
        decoder's candidate pool).
    theorem1_holds : bool
        ``N > 2M`` and every ``(N - 2M)``-subset observable.
    theorem1_reason : str
        One sentence saying why it holds or fails.
    isolable_sensors, blind_sensors : tuple of int
        See the module docstring, (I1)-(I2).
    isolable_attack_sets : tuple of tuple of int
        Every ``M``-sensor attack set satisfying (I1)-(I2) (equal to the single sensors for
        ``M = 1``).
    """

    suite: str | None
    n_states: int
    n_sensors: int
    attacks: int
    sensor_names: tuple[str, ...]
    fully_observable: bool
    level1: tuple[SubsetObservability, ...]
    level2: tuple[SubsetObservability, ...]
    candidates: tuple[tuple[int, ...], ...]
    theorem1_holds: bool
    theorem1_reason: str
    isolable_sensors: tuple[int, ...]
    blind_sensors: tuple[int, ...]
    isolable_attack_sets: tuple[tuple[int, ...], ...] = field(default=())

    @property
    def level1_size(self) -> int:
        """``N - M``."""
        return self.n_sensors - self.attacks

    @property
    def level2_size(self) -> int:
        """``N - 2M``."""
        return self.n_sensors - 2 * self.attacks

    @property
    def observable_level1(self) -> tuple[tuple[int, ...], ...]:
        """Observable ``(N - M)``-subsets, 1-based."""
        return tuple(s.sensors for s in self.level1 if s.observable)

    @property
    def observable_level2(self) -> tuple[tuple[int, ...], ...]:
        """Observable ``(N - 2M)``-subsets, 1-based."""
        return tuple(s.sensors for s in self.level2 if s.observable)

    def to_dict(self) -> dict:
        """JSON-ready dictionary (lists instead of tuples)."""
        return {
            'suite': self.suite,
            'n_states': self.n_states,
            'n_sensors': self.n_sensors,
            'attacks': self.attacks,
            'sensor_names': list(self.sensor_names),
            'fully_observable': self.fully_observable,
            'level1_size': self.level1_size,
            'level2_size': self.level2_size,
            'level1': [s.to_dict() for s in self.level1],
            'level2': [s.to_dict() for s in self.level2],
            'observable_level1': [list(s) for s in self.observable_level1],
            'observable_level2': [list(s) for s in self.observable_level2],
            'candidates': [list(s) for s in self.candidates],
            'theorem1_holds': self.theorem1_holds,
            'theorem1_reason': self.theorem1_reason,
            'isolable_sensors': list(self.isolable_sensors),
            'blind_sensors': list(self.blind_sensors),
            'isolable_attack_sets': [list(s) for s in self.isolable_attack_sets],
        }

    def to_json(self, indent: int | None = 2) -> str:
        return json.dumps(self.to_dict(), indent=indent)

    def to_text(self, max_listed: int = 40) -> str:
        """Human-readable summary; subset lists longer than ``max_listed`` are shortened."""
        def listing(subsets: Sequence[Sequence[int]]) -> str:
            if not subsets:
                return 'none'
            shown = ' '.join(_fmt(s) for s in subsets[:max_listed])
            more = len(subsets) - max_listed
            return shown + (f' ... (+{more} more)' if more > 0 else '')

        def survey(subsets: Sequence[SubsetObservability]) -> str:
            good = [s.sensors for s in subsets if s.observable]
            bad = [s.sensors for s in subsets if not s.observable]
            head = f'{len(good)} of {len(subsets)} observable'
            if not bad:
                return head + ' (all)'
            if len(good) <= len(bad):
                return f'{head}: {listing(good)}'
            return f'{head}; unobservable: {listing(bad)}'

        title = f"suite '{self.suite}', " if self.suite else ''
        names = ', '.join(f'{i}={name}' for i, name in enumerate(self.sensor_names, start=1))
        lines = [
            f'Observability under sensor attacks: {title}N = {self.n_sensors} sensors, '
            f'n = {self.n_states} states, M = {self.attacks}',
            f'  sensors: {names}',
            '  all sensors together: '
            + ('observable' if self.fully_observable else 'NOT observable'),
            f'  (N-M) = {self.level1_size}-sensor subsets: {survey(self.level1)}',
            f'  (N-2M) = {self.level2_size}-sensor subsets: {survey(self.level2)}',
            f'  decoder candidates (observable S with an observable P inside): '
            f'{len(self.candidates)}: {listing(self.candidates)}',
            f'  Theorem 1 (N > 2M and every (N-2M)-subset observable): '
            f'{"HOLDS" if self.theorem1_holds else "FAILS"} - {self.theorem1_reason}',
            '  attack isolable on sensors: '
            + (', '.join(map(str, self.isolable_sensors)) or 'none'),
            '  blind sensors (every observable candidate uses them): '
            + (', '.join(map(str, self.blind_sensors)) or 'none'),
        ]
        if self.attacks > 1:
            lines.append(f'  isolable {self.attacks}-sensor attack sets: '
                         f'{listing(self.isolable_attack_sets)}')
        return '\n'.join(lines)


def analyze_observability(A: ArrayLike, C: ArrayLike, attacks: int = 1, *,
                          groups: Sequence[Sequence[int]] | None = None,
                          sensor_names: Sequence[str] | None = None,
                          suite: str | None = None,
                          rtol: float | None = None) -> ObservabilityReport:
    """Enumerate the level-1 and level-2 sensor subsets of ``(A, C)`` for ``M = attacks``.

    Parameters
    ----------
    A : array_like (n, n)
        Discrete state matrix (``A_d`` of the attitude model).
    C : array_like (rows, n)
        Output matrix, one row per sensor unless ``groups`` says otherwise.
    attacks : int
        Attack budget ``M``, ``0 <= M < N`` (``M = 0``: one level-1 subset, all sensors, which
        is its own only level-2 subset; no attack is isolable).
    groups : sequence of sequences of int, optional
        0-based rows of ``C`` belonging to each sensor.
    sensor_names : sequence of str, optional
        One name per sensor (default ``y1, y2, ...``).
    suite : str, optional
        Name printed in the report.
    rtol : float, optional
        Relative rank tolerance, see :func:`observability_rank`.

    Returns
    -------
    ObservabilityReport

    Raises
    ------
    ObservabilityError
        For bad shapes, non-finite entries, an attack budget outside ``0..N-1`` or a sensor name
        list of the wrong length.
    """
    A, C = _as_system(A, C)
    grp = sensor_groups(C.shape[0], groups)
    N = len(grp)
    n = A.shape[0]
    if isinstance(attacks, bool) or int(attacks) != attacks or not 0 <= int(attacks) < N:
        raise ObservabilityError(f'the attack budget M must be an integer in 0..{N - 1} for '
                                 f'{N} sensors, got {attacks!r}')
    M = int(attacks)
    if sensor_names is None:
        sensor_names = tuple(f'y{i}' for i in range(1, N + 1))
    sensor_names = tuple(str(s) for s in sensor_names)
    if len(sensor_names) != N:
        raise ObservabilityError(f'{len(sensor_names)} sensor names given for {N} sensors')

    rank_cache: dict[tuple[int, ...], int] = {}

    def rank_of(J: tuple[int, ...]) -> int:
        if J not in rank_cache:
            rank_cache[J] = observability_rank(A, C[subset_rows(grp, J)], rtol) if J else 0
        return rank_cache[J]

    def survey(size: int) -> tuple[SubsetObservability, ...]:
        return tuple(SubsetObservability(_one_based(J), rank_of(J), rank_of(J) == n)
                     for J in sensor_subsets(N, size) if size >= 1)

    level1 = survey(N - M)
    level2 = survey(N - 2 * M) if N - 2 * M >= 1 else ()
    obs2 = {s.sensors for s in level2 if s.observable}
    candidates: dict[tuple[int, ...], list[tuple[int, ...]]] = {}
    for s in level1:
        if s.observable:
            children = [P for P in combinations(s.sensors, N - 2 * M) if P in obs2] \
                if N - 2 * M >= 1 else []
            if children:
                candidates[s.sensors] = children

    if N <= 2 * M:
        holds = False
        reason = f'N = {N} is not larger than 2M = {2 * M}'
    else:
        bad = [s.sensors for s in level2 if not s.observable]
        holds = not bad
        if holds:
            reason = f'all {len(level2)} {N - 2 * M}-sensor subsets are observable'
        else:
            reason = (f'{len(bad)} of {len(level2)} {N - 2 * M}-sensor subsets are unobservable '
                      f'(e.g. {_fmt(bad[0])})')

    sensors = range(1, N + 1)
    masks = [(_mask(S), [_mask(P) for P in children]) for S, children in candidates.items()]

    def isolable_set(K: Sequence[int]) -> bool:
        k = _mask(K)
        return (any(S & k == 0 for S, _ in masks)
                and all(any(P & k == 0 for P in ch) for S, ch in masks if S & k))

    isolable = tuple(i for i in sensors if isolable_set((i,)))
    blind = tuple(i for i in sensors if not any(i not in S for S in candidates))
    attack_sets = tuple(K for K in combinations(sensors, M) if isolable_set(K))
    return ObservabilityReport(
        suite=suite, n_states=n, n_sensors=N, attacks=M, sensor_names=sensor_names,
        fully_observable=rank_of(tuple(range(N))) == n, level1=level1, level2=level2,
        candidates=tuple(candidates), theorem1_holds=holds, theorem1_reason=reason,
        isolable_sensors=isolable, blind_sensors=blind, isolable_attack_sets=attack_sets)


def analyze_suite_observability(suite, attacks: int = 1, A: ArrayLike | None = None,
                                rtol: float | None = None) -> ObservabilityReport:
    """:func:`analyze_observability` for a :class:`~.sensors.SensorSuite` (or its name).

    ``A`` defaults to ``A_d`` of the nominal :class:`~.model.AttitudeModel` at ``Ts = 0.1 s``.
    """
    from spacecraft_nodes.core.model import AttitudeModel
    from spacecraft_nodes.core.sensors import sensor_suite

    if isinstance(suite, str):
        suite = sensor_suite(suite)
    if A is None:
        A = AttitudeModel().A_d
    return analyze_observability(A, suite.C, attacks, sensor_names=suite.channel_names,
                                 suite=suite.name, rtol=rtol)
