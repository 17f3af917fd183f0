"""Twin Chua circuits: the plant-side master that generates ``xi`` and the controller-side slave.

Master (report, "Chaos from Chua's circuit"; NOTES, "Chua's circuit and synchronisation"), in
circuit time ``tau``::

    x' = alpha (y - x - g(x)),   y' = x - y + z,   z' = -beta y,
    g(v) = m1 v + 1/2 (m0 - m1) (|v + Bp| - |v - Bp|),   m0 = -8/7, m1 = -5/7, Bp = 1,

on the double-scroll attractor (alpha = 15.6, beta = 28); ``xi`` is the first state ``x``.  The
circuit runs on its own time scale: ``tau = time_scale * t`` with ``t`` the plant time in seconds,
so every right-hand side below is multiplied by ``time_scale`` (1/s).

Slave (Pecora-Carroll coupling with gain ``lc``, report "Chaos from Chua's circuit") driven only
by the scalar ``xi`` it receives over the link.  The link is sampled: at each link instant
``t_n`` the slave receives ``xi_n`` and forms the *innovation*

    e_n = xi_n - x_hat1(t_n),

which it holds until the next sample.  Over ``[t_n, t_n+1)`` it integrates::

    x_hat1' = alpha (y_hat - x_hat1 - g(x_hat1)) + lc e_n
    y_hat'  = (x_hat1 + e_n) - y_hat + z_hat      # Pecora-Carroll drive: x_hat1(t) + e_n ~ xi(t)
    z_hat'  = -beta y_hat

(all multiplied by ``time_scale``; evaluated as the master's right-hand side plus
``time_scale [lc, 1, 0] e_n``, see :func:`slave_rhs`).

Holding the *error* rather than the received *value* makes ``e = 0`` an exact fixed point of the
sampled slave: once ``x_hat == x`` at a sample, ``e_n = 0`` and the slave integrates the master's
own right-hand side with the same RK4 map, step and sample instants, so it stays on the master --
bit for bit when master and slave states have the same shape (one arithmetic path).  A batch of
slaves goes through another matrix-product kernel than the single master, whose last bits may
differ; the error then stays at the rounding floor (about 1e-15) instead of exactly 0.
Holding the value instead leaves an error floor of the order of the change of ``xi`` within a link
period, which would spoil the zero-cost property of the encoding.

Coupling threshold (sufficient condition, Joo et al. Lemma 2 specialised to this coupling).  In
the continuous limit the receiver drive is ``xi`` itself, so with ``e = x - x_hat``::

    e_y' = -e_y + e_z,   e_z' = -beta e_y                        (autonomous, linear)
    e_x' = -alpha (1 + s(t)) e_x - lc e_x + alpha e_y,
    s(t) = (g(x) - g(x_hat)) / (x - x_hat)  in [m0, m1].

The ``(e_y, e_z)`` pair has the characteristic polynomial ``lambda^2 + lambda + beta``: poles
``-1/2 +/- j sqrt(beta - 1/4)`` (``-0.5 +/- 5.27j`` for beta = 28), so it decays for *any* ``lc``
at the rate 1/2 per unit circuit time.  With ``V = e_x^2 / 2``,
``V' <= -(lc - lc_star) e_x^2 + alpha e_x e_y`` where

    lc_star = alpha * max(0, -(1 + m0), -(1 + m1)) = -alpha (1 + m0) = alpha / 7,

so for ``lc > lc_star`` the x-error is input-to-state stable with respect to the decaying ``e_y``
and the slave synchronises exponentially.  For alpha = 15.6 this gives ``lc_star = 2.229``
(the report's 2.14 is 15/7, i.e. alpha = 15).  The bound is worst-case (frozen slope ``m0`` of
the inner segment); on the attractor ``x`` spends only about a quarter of the time in the inner
segment, so the attractor-averaged (conditional-Lyapunov) threshold is lower -- see
:func:`conditional_lyapunov_exponent`.  The overall synchronisation rate is
``min(1/2, lc - lc_star)`` per unit circuit time (for ``lc = 8`` it is limited by the
Pecora-Carroll pair), which is why the circuit runs faster than the plant
(``time_scale = 50``: ``e^{-25 t}``, below 1e-2 by 0.3 s).

Coupling the slave on ``x`` alone (``y_hat' = x_hat1 - y_hat + z_hat``, no Pecora-Carroll drive)
can fail at moderate ``lc`` (NOTES); ``coupling='x_only'`` is provided to check it numerically.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from spacecraft_nodes.errors import ChuaError
from spacecraft_nodes.core.integrators import rk4_advance, rk4_step, substep_length

__all__ = [
    'ChuaError', 'ChuaParameters', 'COUPLINGS', 'DEFAULT_LC', 'DEFAULT_TIME_SCALE',
    'chua_diode', 'chua_diode_slope', 'chua_rhs', 'slave_rhs', 'coupling_threshold',
    'pecora_carroll_poles', 'MASTER_INITIAL_STATE', 'attractor_state', 'integrate_to_attractor',
    'ChuaMaster', 'ChuaSlave', 'SyncResult',
    'simulate_sync', 'x_error_contraction_rate', 'conditional_lyapunov_exponent',
    'check_step_resolution',
]

DEFAULT_LC = 8.0
DEFAULT_TIME_SCALE = 50.0
COUPLINGS = ('pecora_carroll', 'x_only')


@dataclass(frozen=True)
class ChuaParameters:
    """Dimensionless Chua-circuit parameters and the circuit time scale.

    Attributes
    ----------
    alpha, beta : float
        Double-scroll values by default (15.6, 28).
    m0, m1 : float
        Inner and outer slopes of the diode characteristic ``g`` (-8/7, -5/7).
    bp : float
        Breakpoint ``Bp`` of ``g`` (1).
    time_scale : float
        Circuit time units per second of plant time (``tau = time_scale * t``), 1/s.  50 by
        default so the slave locks within 0.3 s (see the module docstring).
    """

    alpha: float = 15.6
    beta: float = 28.0
    m0: float = -8.0 / 7.0
    m1: float = -5.0 / 7.0
    bp: float = 1.0
    time_scale: float = DEFAULT_TIME_SCALE

    def __post_init__(self):
        for name in ('alpha', 'beta', 'bp', 'time_scale'):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0:
                raise ChuaError(f'Chua parameter {name} must be finite and > 0, got {value}')
        for name in ('m0', 'm1'):
            if not np.isfinite(getattr(self, name)):
                raise ChuaError(f'Chua slope {name} must be finite, got {getattr(self, name)}')
        if self.beta <= 0.25:
            raise ChuaError(f'beta must exceed 1/4 for the oscillatory Pecora-Carroll pair, '
                            f'got {self.beta}')


def chua_diode(v: ArrayLike, params: ChuaParameters = ChuaParameters()) -> NDArray[np.float64]:
    """``g(v) = m1 v + 1/2 (m0 - m1)(|v + Bp| - |v - Bp|)`` (piecewise linear, slopes m0/m1)."""
    v = np.asarray(v, dtype=float)
    return params.m1 * v + 0.5 * (params.m0 - params.m1) * (np.abs(v + params.bp)
                                                            - np.abs(v - params.bp))


def chua_diode_slope(v: ArrayLike,
                     params: ChuaParameters = ChuaParameters()) -> NDArray[np.float64]:
    """``g'(v)``: ``m0`` for ``|v| < Bp``, ``m1`` outside."""
    v = np.asarray(v, dtype=float)
    return np.where(np.abs(v) < params.bp, params.m0, params.m1)


def _linear_part(params: ChuaParameters) -> NDArray[np.float64]:
    """``time_scale * [[-alpha (1 + m1), alpha, 0], [1, -1, 1], [0, -beta, 0]]``."""
    a, b = params.alpha, params.beta
    return params.time_scale * np.array([[-a * (1.0 + params.m1), a, 0.0],
                                         [1.0, -1.0, 1.0],
                                         [0.0, -b, 0.0]])


@lru_cache(maxsize=64)
def _rhs_constants(params: ChuaParameters):
    lin_t = _linear_part(params).T.copy()
    lin_t.setflags(write=False)
    kink = -params.time_scale * params.alpha * 0.5 * (params.m0 - params.m1)
    return lin_t, kink


def chua_rhs(t: float, state: NDArray, params: ChuaParameters) -> NDArray[np.float64]:
    """Master right-hand side in plant time, ``time_scale * [alpha(y-x-g(x)), x-y+z, -beta y]``.

    Evaluated as the linear part (outer slope ``m1``) plus the kink of ``g`` on the first row,
    ``-time_scale alpha 1/2 (m0 - m1)(|x + Bp| - |x - Bp|)``.  ``state`` has shape ``(..., 3)``;
    ``t`` is unused (the circuit is autonomous).

    The product with the linear part is written out, ``f_j = x a_0j + y a_1j + z a_2j`` with each
    product and sum rounded on its own, as :func:`_advance_one_circuit` computes it: a BLAS
    product (``state @ lin_t``) may fuse them (FMA kernels such as OpenBLAS's SkylakeX do), and a
    last-bit difference between a batch of circuits and a single one grows with the chaos.
    """
    lin_t, kink = _rhs_constants(params)
    out = state[..., 0:1] * lin_t[0] + state[..., 1:2] * lin_t[1] + state[..., 2:3] * lin_t[2]
    x = state[..., 0]
    out[..., 0] += kink * (np.abs(x + params.bp) - np.abs(x - params.bp))
    return out


def _advance_one_circuit(state: NDArray, duration: float, n_substeps: int, params: ChuaParameters,
                         drive: NDArray | None = None) -> NDArray[np.float64]:
    """:func:`rk4_advance` of one circuit (``state`` of shape ``(3,)``) on Python floats.

    The master's :func:`chua_rhs`, or with ``drive = e_n * coupling_vector`` the slave's
    :func:`slave_rhs`, integrated by the same RK4 map operation for operation (the product with
    ``lin_t`` summed over its rows in order, then the kink, then the drive; the stages and the
    update as in :func:`~spacecraft_nodes.core.integrators.rk4_step`).  A single circuit is three
    numbers, for which numpy's per-call overhead is most of the cost of the array version; a batch
    of circuits takes the array path.
    """
    h = substep_length(duration, n_substeps)
    lin_t, kink = _rhs_constants(params)
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = lin_t.tolist()
    kink = float(kink)
    bp = float(params.bp)
    d0, d1, d2 = (0.0, 0.0, 0.0) if drive is None else drive.tolist()
    driven = drive is not None

    def rhs(x, y, z):
        f0 = x * a00 + y * a10 + z * a20
        f1 = x * a01 + y * a11 + z * a21
        f2 = x * a02 + y * a12 + z * a22
        f0 = f0 + kink * (abs(x + bp) - abs(x - bp))
        if driven:
            return f0 + d0, f1 + d1, f2 + d2
        return f0, f1, f2

    half = 0.5 * h
    sixth = h / 6.0
    x, y, z = state.tolist()
    for _ in range(int(n_substeps)):
        k1x, k1y, k1z = rhs(x, y, z)
        k2x, k2y, k2z = rhs(x + half * k1x, y + half * k1y, z + half * k1z)
        k3x, k3y, k3z = rhs(x + half * k2x, y + half * k2y, z + half * k2z)
        k4x, k4y, k4z = rhs(x + h * k3x, y + h * k3y, z + h * k3z)
        x = x + sixth * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
        y = y + sixth * (k1y + 2.0 * k2y + 2.0 * k3y + k4y)
        z = z + sixth * (k1z + 2.0 * k2z + 2.0 * k3z + k4z)
    return np.array((x, y, z))


def _coupling_vector(lc, coupling: str, params: ChuaParameters) -> NDArray[np.float64]:
    lc = np.asarray(lc, dtype=float)
    drive = 1.0 if coupling == 'pecora_carroll' else 0.0
    w = np.zeros(lc.shape + (3,))
    w[..., 0] = params.time_scale * lc
    w[..., 1] = params.time_scale * drive
    return w


def slave_rhs(t: float, state: NDArray, e_held: ArrayLike, coupling_vector: NDArray,
              params: ChuaParameters) -> NDArray[np.float64]:
    """Slave right-hand side: the master's own right-hand side plus the held-innovation term.

    ``pecora_carroll`` (``coupling_vector = time_scale [lc, 1, 0]``)::

        x_hat1' = s [alpha (y_hat - x_hat1 - g(x_hat1)) + lc e_n]
        y_hat'  = s [(x_hat1 - y_hat + z_hat) + e_n]        # drive x_hat1(t) + e_n ~ xi(t)
        z_hat'  = s [-beta y_hat]

    ``x_only`` (``coupling_vector = time_scale [lc, 0, 0]``) drops the ``y`` drive.  The term is
    added after :func:`chua_rhs`, so with ``e_n = 0`` the slave reproduces the master bit for bit.
    :attr:`ChuaSlave.coupling_vector` holds it.
    """
    return chua_rhs(t, state, params) + np.asarray(e_held)[..., None] * coupling_vector


def coupling_threshold(params: ChuaParameters = ChuaParameters()) -> float:
    """Worst-case Pecora-Carroll coupling threshold ``lc_star = alpha max(0, -(1+m0), -(1+m1))``.

    Derived from ``e_x' = -alpha (1 + g'(.)) e_x - lc e_x + alpha e_y`` with the slope of ``g``
    between ``m0`` and ``m1`` (module docstring); ``lc > lc_star`` makes ``V = e_x^2/2`` strictly
    decreasing whenever ``e_y = 0``.  Dimensionless (``lc`` lives in circuit time).
    ``alpha / 7 = 2.229`` for the defaults.
    """
    return float(params.alpha * max(0.0, -(1.0 + params.m0), -(1.0 + params.m1)))


def pecora_carroll_poles(params: ChuaParameters = ChuaParameters()) -> NDArray[np.complex128]:
    """Poles of the driven ``(e_y, e_z)`` pair, roots of ``lambda^2 + lambda + beta``.

    In circuit time (multiply by ``time_scale`` for 1/s); independent of ``lc``.
    """
    return np.roots([1.0, 1.0, params.beta])


def x_error_contraction_rate(lc: float, params: ChuaParameters = ChuaParameters()) -> float:
    """Guaranteed decay rate of ``|e_x|`` with the ``(y, z)`` pair synchronised: ``lc - lc_star``.

    Negative means ``|e_x|`` may grow while both circuits sit on the inner segment of ``g``.
    Circuit time (multiply by ``time_scale`` for 1/s).
    """
    return float(lc) - coupling_threshold(params)


#: The master circuit's default initial state, a point on the double-scroll attractor of the
#: default circuit (alpha = 15.6, beta = 28, m0 = -8/7, m1 = -5/7, Bp = 1), dimensionless.
#: Made once by ``integrate_to_attractor(ChuaParameters())`` -- (0.7, 0, 0) integrated for 100 units
#: of circuit time with RK4 at step 0.01 -- with numpy 2.4 and OpenBLAS's SkylakeX kernel.  It is a
#: literal because that integration is chaotic: a last-bit difference in the matrix product (another
#: BLAS kernel or CPU) grows into another point of the attractor, e.g. (-1.575, -0.134, 1.196)
#: with the Haswell kernel.  Every point of the attractor serves; a literal one makes the master
#: start from the same state on every machine.
MASTER_INITIAL_STATE = (0.7066421751857339, 0.10477500532338185, -1.5406055629535413)


@lru_cache(maxsize=16)
def _integrate_to_attractor_cached(alpha, beta, m0, m1, bp, warmup_units, step_units, seed):
    params = ChuaParameters(alpha=alpha, beta=beta, m0=m0, m1=m1, bp=bp, time_scale=1.0)
    n = int(round(warmup_units / step_units))
    state = rk4_advance(chua_rhs, 0.0, np.asarray(seed, dtype=float), n * step_units, n, params)
    return tuple(float(v) for v in state)


def integrate_to_attractor(params: ChuaParameters = ChuaParameters(),
                           warmup_units: float = 100.0, step_units: float = 0.01,
                           seed: tuple = (0.7, 0.0, 0.0)) -> NDArray[np.float64]:
    """``seed`` integrated for ``warmup_units`` of circuit time: a point on the attractor.

    Fixed RK4 step ``step_units``, cached, independent of ``time_scale``.  Repeatable on one
    machine; on another (another BLAS kernel or CPU) the chaotic flow turns last-bit differences
    into another point of the same attractor, so nothing may depend on *which* point it is.
    """
    return np.array(_integrate_to_attractor_cached(
        params.alpha, params.beta, params.m0, params.m1, params.bp, float(warmup_units),
        float(step_units), tuple(float(v) for v in seed)))


def _default_circuit(params: ChuaParameters) -> bool:
    d = ChuaParameters()
    return (params.alpha, params.beta, params.m0, params.m1, params.bp) == \
        (d.alpha, d.beta, d.m0, d.m1, d.bp)


def attractor_state(params: ChuaParameters = ChuaParameters()) -> NDArray[np.float64]:
    """The master's default initial state: a point on the attractor of ``params``' circuit.

    :data:`MASTER_INITIAL_STATE` for the default circuit (any ``time_scale``), the same on every
    machine; :func:`integrate_to_attractor` for any other circuit.
    """
    if _default_circuit(params):
        return np.array(MASTER_INITIAL_STATE)
    return integrate_to_attractor(params)


def check_step_resolution(params: ChuaParameters, substep_s: float, link_period_s: float,
                          lc: float = DEFAULT_LC, max_h_lambda: float = 0.5,
                          max_hold_gain: float = 1.0) -> None:
    """Raise :class:`ChuaError` if the RK4 sub-step does not resolve the (time-scaled) circuit.

    Two documented limits:

    * ``substep_s * time_scale * |lambda|max <= max_h_lambda`` where ``|lambda|max`` is the
      largest eigenvalue modulus of the slave Jacobian over both slopes of ``g`` (includes
      ``-lc``).  0.5 keeps RK4 accurate and far inside its stability region (|h lambda| < 2.78).
    * ``link_period_s * time_scale * lc <= max_hold_gain``: the held innovation corrects the
      slave by ``lc e_n`` over a whole link period; a gain-period product above 1 overshoots.
    """
    lam = 0.0
    for m in (params.m0, params.m1):
        jac = np.array([[-params.alpha * (1.0 + m) - lc, params.alpha, 0.0],
                        [1.0, -1.0, 1.0],
                        [0.0, -params.beta, 0.0]])
        lam = max(lam, float(np.max(np.abs(np.linalg.eigvals(jac)))))
    h_lambda = substep_s * params.time_scale * lam
    if h_lambda > max_h_lambda:
        raise ChuaError(
            f'RK4 sub-step {substep_s:g} s does not resolve the Chua circuit at time_scale '
            f'{params.time_scale:g}: h*scale*|lambda|max = {h_lambda:.3g} > {max_h_lambda}; use '
            f'more sub-steps per link period or a smaller time_scale')
    hold = link_period_s * params.time_scale * lc
    if hold > max_hold_gain:
        raise ChuaError(
            f'link period {link_period_s:g} s is too long for lc = {lc:g} at time_scale '
            f'{params.time_scale:g}: period*scale*lc = {hold:.3g} > {max_hold_gain}; raise the '
            f'link rate or lower lc')


class ChuaMaster:
    """Plant-side master circuit; ``xi`` is its first state.

    Parameters
    ----------
    params : ChuaParameters
    state0 : array_like (3,), optional
        Initial state; a point on the attractor (:func:`attractor_state`) by default.
    """

    def __init__(self, params: ChuaParameters = ChuaParameters(), state0: ArrayLike | None = None):
        self.params = params
        self.state = attractor_state(params) if state0 is None else np.array(state0, dtype=float)
        if self.state.shape[-1:] != (3,):
            raise ChuaError(f'Chua state must end in a dimension of 3, got {self.state.shape}')

    @property
    def xi(self):
        """The chaotic encoding signal ``xi = x`` (first state)."""
        return self.state[..., 0]

    def advance(self, t: float, duration: float, n_substeps: int) -> None:
        """Integrate over ``[t, t + duration]`` with ``n_substeps`` RK4 steps."""
        if self.state.shape == (3,):
            self.state = _advance_one_circuit(self.state, duration, n_substeps, self.params)
        else:
            self.state = rk4_advance(chua_rhs, t, self.state, duration, n_substeps, self.params)


class ChuaSlave:
    """Controller-side slave circuit, driven only by the received scalar ``xi``.

    Parameters
    ----------
    params : ChuaParameters
        Must equal the master's (shared secret).
    lc : float or array
        Coupling gain (dimensionless, circuit time); 8 by default.  An array broadcasts over a
        batch of slaves.
    state0 : array_like (..., 3)
        Initial state; the origin by default (the slave does not know the master's state).
    coupling : {'pecora_carroll', 'x_only'}

    Notes
    -----
    Use per link sample: read :attr:`xi_hat` (state at ``t_n``), call :meth:`receive` with the
    scalar from the link (latches ``e_n``), then :meth:`advance` over the link period.
    """

    def __init__(self, params: ChuaParameters = ChuaParameters(), lc: ArrayLike = DEFAULT_LC,
                 state0: ArrayLike = (0.0, 0.0, 0.0), coupling: str = 'pecora_carroll'):
        if coupling not in COUPLINGS:
            raise ChuaError(f'unknown coupling {coupling!r}; known: {", ".join(COUPLINGS)}')
        lc = np.asarray(lc, dtype=float)
        if not np.all(np.isfinite(lc)):
            raise ChuaError(f'coupling gain lc must be finite, got {lc}')
        self.params = params
        self.lc = lc if lc.ndim else float(lc)
        self.coupling = coupling
        state = np.array(state0, dtype=float)
        if state.shape[-1:] != (3,):
            raise ChuaError(f'Chua state must end in a dimension of 3, got {state.shape}')
        self.state = np.broadcast_to(state, np.broadcast_shapes(state.shape,
                                                                np.shape(lc) + (3,))).copy()
        self.e_held = np.zeros(self.state.shape[:-1])
        self.coupling_vector = _coupling_vector(self.lc, coupling, params)

    @property
    def xi_hat(self):
        """The slave's copy ``xi_hat = x_hat1`` at the current instant."""
        return self.state[..., 0]

    def receive(self, xi_received: ArrayLike):
        """Latch the innovation ``e_n = xi_received - x_hat1(t_n)``; return it."""
        self.e_held = np.asarray(xi_received, dtype=float) - self.state[..., 0]
        return self.e_held

    def advance(self, t: float, duration: float, n_substeps: int) -> None:
        """Integrate over ``[t, t + duration]`` with the latched ``e_n`` held."""
        if self.state.shape == (3,) and self.coupling_vector.shape == (3,):
            drive = np.asarray(self.e_held)[..., None] * self.coupling_vector
            self.state = _advance_one_circuit(self.state, duration, n_substeps, self.params,
                                              drive)
        else:
            self.state = rk4_advance(slave_rhs, t, self.state, duration, n_substeps, self.e_held,
                                     self.coupling_vector, self.params)


@dataclass(frozen=True)
class SyncResult:
    """Sampled master/slave record at the link instants.

    ``t`` (N+1,), ``xi`` (N+1,), ``xi_hat`` (N+1, ...) and ``error = |xi - xi_hat|``.
    """

    t: NDArray[np.float64]
    xi: NDArray[np.float64]
    xi_hat: NDArray[np.float64]
    error: NDArray[np.float64] = field(repr=False)


def simulate_sync(duration_s: float = 1.0, params: ChuaParameters = ChuaParameters(),
                  lc: ArrayLike = DEFAULT_LC, link_period_s: float = 1e-3, n_substeps: int = 4,
                  master_state0: ArrayLike | None = None,
                  slave_state0: ArrayLike = (0.0, 0.0, 0.0),
                  coupling: str = 'pecora_carroll') -> SyncResult:
    """Run master and slave over a sampled link (the ``chua_sync`` scenario's core).

    At each link instant ``t_n = n T`` the slave receives ``xi(t_n)``; both circuits are then
    advanced over ``[t_n, t_n + T]`` with ``n_substeps`` RK4 steps.  ``lc`` may be an array to run
    a batch of slaves against one master.

    Raises
    ------
    ChuaError
        If the sub-step or link period does not resolve the circuit (:func:`check_step_resolution`).
    """
    if not duration_s > 0 or not link_period_s > 0:
        raise ChuaError(f'duration and link period must be > 0 s, got {duration_s}, '
                        f'{link_period_s}')
    check_step_resolution(params, link_period_s / n_substeps, link_period_s,
                          float(np.max(np.abs(lc))))
    n = int(round(duration_s / link_period_s))
    master = ChuaMaster(params, master_state0)
    slave = ChuaSlave(params, lc, slave_state0, coupling)
    t = np.arange(n + 1) * link_period_s
    xi = np.empty(n + 1)
    xi_hat = np.empty((n + 1,) + slave.state.shape[:-1])
    for k in range(n + 1):
        xi[k] = master.xi
        xi_hat[k] = slave.xi_hat
        if k == n:
            break
        slave.receive(master.xi)
        slave.advance(t[k], link_period_s, n_substeps)
        master.advance(t[k], link_period_s, n_substeps)
    with np.errstate(invalid='ignore', over='ignore'):
        error = np.abs(xi.reshape((-1,) + (1,) * (xi_hat.ndim - 1)) - xi_hat)
    return SyncResult(t, xi, xi_hat, error)


def conditional_lyapunov_exponent(lc: ArrayLike, params: ChuaParameters = ChuaParameters(),
                                  duration_units: float = 200.0, step_units: float = 0.01,
                                  master_state0: ArrayLike | None = None) -> NDArray[np.float64]:
    """Conditional Lyapunov exponent of the x-error with the ``(y, z)`` pair synchronised.

    Integrates, along a master trajectory, the variational equation of the slave's first state,
    ``d(de_x)/dtau = -(alpha (1 + g'(x(tau))) + lc) de_x``, i.e.
    ``lambda(lc) = -lc - alpha <1 + g'(x)>`` (time average on the attractor), in circuit time.
    Negative means the x-error decays on average; its zero crossing is the attractor-averaged
    threshold, below the worst-case :func:`coupling_threshold`.
    """
    lc = np.asarray(lc, dtype=float)
    scaled = ChuaParameters(params.alpha, params.beta, params.m0, params.m1, params.bp, 1.0)
    state = attractor_state(params) if master_state0 is None else np.asarray(master_state0, float)
    n = int(round(duration_units / step_units))
    slope_sum = 0.0
    for _ in range(n):
        # left-endpoint time average of g'(x) along the master trajectory
        slope_sum += float(chua_diode_slope(state[0], scaled))
        state = rk4_step(chua_rhs, 0.0, state, step_units, scaled)
    mean_slope = slope_sum / n
    return -lc - params.alpha * (1.0 + mean_slope)
