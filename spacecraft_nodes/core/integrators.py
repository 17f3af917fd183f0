"""Fixed-step classical Runge-Kutta (RK4) integration, vectorised over numpy arrays.

Every continuous-time component of the encoding layer (plant, observer, Chua circuits, attacker
copy) is advanced with the same map so that two components fed identical inputs produce
bit-identical states::

    k1 = f(t, x)
    k2 = f(t + h/2, x + h/2 k1)
    k3 = f(t + h/2, x + h/2 k2)
    k4 = f(t + h, x + h k3)
    x(t + h) = x + h/6 (k1 + 2 k2 + 2 k3 + k4)

The state may carry any leading batch dimensions (``(..., n)``); ``f`` must then broadcast.
Sub-step instants are computed as ``t0 + k h`` (never accumulated), so the integration is
deterministic in simulation time.  RK4 is exact for solutions that are polynomials of degree
<= 4 in ``t``, in particular for the nilpotent attitude model driven by a held input.
"""
from __future__ import annotations

from functools import lru_cache
from typing import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray
from spacecraft_nodes.errors import IntegratorError

__all__ = ['IntegratorError', 'rk4_step', 'rk4_advance', 'rk4_advance_affine', 'substep_length']


def rk4_step(f: Callable[..., ArrayLike], t: float, x: ArrayLike, h: float,
             *args) -> NDArray[np.float64]:
    """Advance ``x' = f(t, x, *args)`` by one classical RK4 step of length ``h``.

    Parameters
    ----------
    f : callable
        Right-hand side ``f(t, x, *args)`` returning a float ndarray shaped like ``x``.
    t : float
        Time at the start of the step, s.
    x : array_like
        State at ``t``; any shape ``f`` accepts (leading batch dimensions allowed).
    h : float
        Step length, s (may be zero; negative steps integrate backwards).
    *args
        Extra arguments passed unchanged to ``f`` (held inputs, parameters).

    Returns
    -------
    ndarray
        The state at ``t + h``.
    """
    x = np.asarray(x, dtype=float)
    half = 0.5 * h
    k1 = f(t, x, *args)
    k2 = f(t + half, x + half * k1, *args)
    k3 = f(t + half, x + half * k2, *args)
    k4 = f(t + h, x + h * k3, *args)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def rk4_advance(f: Callable[..., ArrayLike], t0: float, x0: ArrayLike, duration: float,
                n_substeps: int, *args) -> NDArray[np.float64]:
    """Advance ``x' = f(t, x, *args)`` over ``[t0, t0 + duration]`` in ``n_substeps`` RK4 steps.

    The step is ``h = duration / n_substeps`` and step ``k`` starts at ``t0 + k h``.

    Raises
    ------
    IntegratorError
        If ``n_substeps`` is not a positive integer or ``duration`` is not finite.
    """
    h = substep_length(duration, n_substeps)
    x = np.asarray(x0, dtype=float)
    for k in range(int(n_substeps)):
        x = rk4_step(f, t0 + k * h, x, h, *args)
    return x


def substep_length(duration: float, n_substeps: int) -> float:
    """The RK4 step ``h = duration / n_substeps`` of :func:`rk4_advance`, s.

    Raises
    ------
    IntegratorError
        If ``n_substeps`` is not a positive integer or ``duration`` is not finite.
    """
    if isinstance(n_substeps, bool) or not isinstance(n_substeps, (int, np.integer)) \
            or n_substeps < 1:
        raise IntegratorError(f'n_substeps must be a positive integer, got {n_substeps!r}')
    if not np.isfinite(duration):
        raise IntegratorError(f'duration must be finite, got {duration}')
    return float(duration) / int(n_substeps)


#: States up to this size take the Python-float path of :func:`rk4_advance_affine`.
_FLOAT_PATH_MAX_STATES = 16


@lru_cache(maxsize=64)
def _columns(shape: tuple, octets: bytes) -> tuple:
    """Per column ``j`` of ``A_t``, the pairs ``(k, A_t[k, j])`` with a non-zero entry, ``k`` rising."""
    a = np.frombuffer(octets, dtype=float).reshape(shape).tolist()
    return tuple(tuple((k, row[j]) for k, row in enumerate(a) if row[j] != 0.0)
                 for j in range(shape[1]))


def _rk4_affine_on_floats(A_t, x, h: float, n: int, held) -> NDArray[np.float64]:
    """:func:`rk4_advance_affine` of one state on Python floats (numpy's per-call cost is most of
    the array version's time for a handful of states): each product ``(x A_t)_j`` summed from
    +0 over the column's non-zero entries in row order, then the held terms added one after the
    other, and the stages and the update as :func:`rk4_step` forms them.  Skipping the structural
    zeros changes no finite sum; a column with at most one non-zero entry (every column of the
    attitude model's ``A^T``) gives the single rounded product whatever the kernel, so the result
    is the array version's; a denser ``A`` may differ from it in the last bits (the kernels' sums
    differ among themselves), and is the same on every CPU."""
    A_t = np.ascontiguousarray(A_t, dtype=float)
    columns = _columns(A_t.shape, A_t.tobytes())
    held_terms = []
    for term in held:
        term = np.asarray(term, dtype=float)
        held_terms.append((term if term.shape == x.shape else np.broadcast_to(term, x.shape)).tolist())
    if all(len(col) <= 1 for col in columns) and len(held_terms) <= 2:
        f = _sparse_rhs(columns, held_terms)
    else:
        def f(z):
            out = []
            for j, col in enumerate(columns):
                s = 0.0   # accumulated from +0, as the matrix-product kernels do
                for k, a in col:
                    s = s + z[k] * a
                for t in held_terms:
                    s = s + t[j]
                out.append(s)
            return out

    half = 0.5 * h
    sixth = h / 6.0
    z = x.tolist()
    for _ in range(n):
        k1 = f(z)
        k2 = f([a + half * b for a, b in zip(z, k1)])
        k3 = f([a + half * b for a, b in zip(z, k2)])
        k4 = f([a + h * b for a, b in zip(z, k3)])
        z = [a + sixth * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
             for a, b1, b2, b3, b4 in zip(z, k1, k2, k3, k4)]
    return np.array(z)


def _sparse_rhs(columns, held_terms):
    """The right-hand side of :func:`_rk4_affine_on_floats` when every column of ``A_t`` has at
    most one non-zero entry: ``((0 + z_k a) + c1_j) + c2_j`` per column (an empty column as
    ``z_0 * 0``, the +0 sum a kernel forms), in one comprehension."""
    index = [col[0][0] if col else 0 for col in columns]
    coef = [col[0][1] if col else 0.0 for col in columns]
    if len(held_terms) == 2:
        c1, c2 = held_terms
        return lambda z: [((0.0 + z[k] * a) + b) + c for k, a, b, c in zip(index, coef, c1, c2)]
    if len(held_terms) == 1:
        (c1,) = held_terms
        return lambda z: [(0.0 + z[k] * a) + b for k, a, b in zip(index, coef, c1)]
    return lambda z: [0.0 + z[k] * a for k, a in zip(index, coef)]


def rk4_advance_affine(A_t: NDArray, x0: ArrayLike, duration: float, n_substeps: int,
                       *held: ArrayLike) -> NDArray[np.float64]:
    """:func:`rk4_advance` of the affine system ``x' = x A^T + c_1 + c_2 + ...`` with the terms
    ``c_i`` held over the interval (an LTI model with its held inputs, ``c = u B^T``).

    The same map as :func:`rk4_advance` with ``f = lambda t, x: ((x @ A_t + c_1) + c_2) ...``,
    operation for operation, so it reproduces that call bit for bit; the held terms are computed
    once by the caller rather than at each of the ``4 n_substeps`` evaluations.  ``A_t`` is the
    transposed system matrix as the caller's right-hand side uses it (its memory layout selects
    the matrix-product kernel, so pass the same array, e.g. ``A.T``).
    """
    h = substep_length(duration, n_substeps)
    x = np.asarray(x0, dtype=float)
    if x.ndim == 1 and A_t.shape == (x.size, x.size) and x.size <= _FLOAT_PATH_MAX_STATES:
        return _rk4_affine_on_floats(A_t, x, h, int(n_substeps), held)

    def f(x):
        dx = x @ A_t
        for c in held:
            dx = dx + c
        return dx

    half = 0.5 * h
    sixth = h / 6.0
    for _ in range(int(n_substeps)):
        k1 = f(x)
        k2 = f(x + half * k1)
        k3 = f(x + half * k2)
        k4 = f(x + h * k3)
        x = x + sixth * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x
