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


@lru_cache(maxsize=64)
def _single_entry_columns(shape: tuple, octets: bytes):
    """Per column ``j`` of ``A_t`` (C order, ``octets``), its one non-zero entry ``(k, A_t[k, j])``
    (``(0, 0.0)`` for an empty column), or None if a column has more than one."""
    a = np.frombuffer(octets, dtype=float).reshape(shape).tolist()
    columns = []
    for j in range(shape[1]):
        entries = [(k, row[j]) for k, row in enumerate(a) if row[j] != 0.0]
        if len(entries) > 1:
            return None
        columns.append(entries[0] if entries else (0, 0.0))
    return tuple(columns)


def _rk4_affine_on_floats(columns, x, h: float, n: int, held) -> NDArray[np.float64]:
    """:func:`rk4_advance_affine` of one state on Python floats, when every column of ``A_t`` has
    at most one non-zero entry (every column of the attitude model's ``A^T``); numpy's per-call
    cost is most of the array version's time for a handful of states.  Each product
    ``(x A_t)_j`` is ``0 + x_k a`` (an empty column as ``x_0 * 0``): the single rounded product,
    summed from +0 as every matrix-product kernel sums it, so the result is the array version's
    on any CPU; then the held terms are added one after the other, and the stages and the update
    are formed as :func:`rk4_step` forms them."""
    index = [k for k, _ in columns]
    coef = [a for _, a in columns]
    held = [np.asarray(term, dtype=float) for term in held]
    held = [(c if c.shape == x.shape else np.broadcast_to(c, x.shape)).tolist() for c in held]
    if len(held) == 2:
        c1, c2 = held
        def f(z):
            return [((0.0 + z[k] * a) + b) + c for k, a, b, c in zip(index, coef, c1, c2)]
    elif len(held) == 1:
        (c1,) = held
        def f(z):
            return [(0.0 + z[k] * a) + b for k, a, b in zip(index, coef, c1)]
    else:
        def f(z):
            return [0.0 + z[k] * a for k, a in zip(index, coef)]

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


def rk4_advance_affine(A_t: NDArray, x0: ArrayLike, duration: float, n_substeps: int,
                       *held: ArrayLike) -> NDArray[np.float64]:
    """:func:`rk4_advance` of the affine system ``x' = x A^T + c_1 + c_2 + ...`` with the terms
    ``c_i`` held over the interval (an LTI model with its held inputs, ``c = u B^T``).

    The same map as :func:`rk4_advance` with ``f = lambda t, x: ((x @ A_t + c_1) + c_2) ...``,
    operation for operation, so it reproduces that call bit for bit; the held terms are computed
    once by the caller rather than at each of the ``4 n_substeps`` evaluations.  ``A_t`` is the
    transposed system matrix as the caller's right-hand side uses it (its memory layout selects
    the matrix-product kernel, so pass the same array, e.g. ``A.T``).  One state of a model whose
    ``A_t`` has at most one non-zero entry per column, with at most two held terms, is stepped on
    Python floats (:func:`_rk4_affine_on_floats`, the same result); anything else on arrays.
    """
    h = substep_length(duration, n_substeps)
    x = np.asarray(x0, dtype=float)
    if x.ndim == 1 and A_t.shape == (x.size, x.size) and len(held) <= 2:
        a = np.ascontiguousarray(A_t, dtype=float)
        columns = _single_entry_columns(a.shape, a.tobytes())
        if columns is not None:
            return _rk4_affine_on_floats(columns, x, h, int(n_substeps), held)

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
