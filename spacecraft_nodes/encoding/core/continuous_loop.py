"""The continuous-time encoding layer as per-component step objects and a pure-numpy simulation.

Components (each a small object a ROS node can own; the simulation only composes them):

* :class:`AttitudePlant` -- ``x' = A_c x + B_c u_rx`` integrated with RK4 at ``h = T / n_substeps``
  with the last received torque held over the link period ``T``.
* :class:`~.chua.ChuaMaster` (plant side, ``xi``) and :class:`~.encoding.Decoder`.
* :class:`StealthyAttacker` (network, :mod:`.stealthy_attack`), optional.
* :class:`ObserverPD` -- continuous-time observer ``x_hat' = A x_hat + B u + L (y - C x_hat)`` and
  the PD law ``u = -K x_hat`` (:func:`.control.pd_gains`).
* :class:`~.chua.ChuaSlave` and :class:`~.encoding.Encoder` (controller side).
* :class:`~spacecraft_nodes.core.detector.Detector` with the mu rule -- latching alarm on
  ``r = ||y - C x_hat||`` against ``mu``.

Link schedule (deterministic, ``t_n = n T``).  At every link sample ``t_n``:

1. the plant measures ``y_n = C x(t_n)``; the master provides ``xi_n = x_1(t_n)``;
2. the network attacker (if any) latches ``u_a,n, y_a,n``; the controller receives
   ``y_rx = y_n + y_a,n`` and the sync scalar ``xi_rx`` (``xi_n``, or tampered);
3. the controller forms the innovation ``nu_n = y_rx - C x_hat(t_n)``, the residual
   ``r_n = ||nu_n||`` and ``u_n = -K x_hat(t_n)``; the slave offers ``xi_hat_n = x_hat1(t_n)``
   and latches its own innovation ``xi_rx - xi_hat_n``; the encoder sends
   ``u_tx = (1 + eps xi_hat_n) u_n``;
4. the detector compares ``r_n`` with ``mu``;
5. the plant receives ``u_rx = (u_tx + u_a,n) / (1 + eps xi_n)`` and holds it (framed link,
   ``F > 1``: it holds ``u_rx,n = (u_tx,n-D + u_a,n) / (1 + eps xi_n-D)`` with ``D = F - 1``,
   the command of sample ``n - D`` decoded with the ``xi`` of its stamp, zero torque for
   ``n < D``; the attacker adds its ``u_a,n`` to the command that acts in slot ``n``, and the
   observer integrates ``u_n-D``, so both stay exact copies of the plant);
6. every component integrates over ``[t_n, t_n + T]`` (plant, master, observer and slave with
   ``n_substeps`` RK4 steps; the attacker copy with its own RK4 step count).

Sample-and-hold innovation.  Inside a link period the observer holds ``nu_n`` (not ``y_n``):
``x_hat' = A x_hat + B u_n + L nu_n``.  Like the slave's held error, this makes ``x_hat = x`` an
exact fixed point (with ``nu_n = 0`` the observer integrates the plant's right-hand side with the
plant's RK4 map), so the un-attacked residual sits at the float64 floor and a perfectly stealthy
attack leaves it there, while any model mismatch shows up at once.

Defaults and why.  Link 1 kHz with 4 RK4 sub-steps (``h = 0.25 ms``): the Chua circuits run
50 times faster than the plant (``time_scale = 50``, fastest slave mode about 13.5 per circuit
unit, so ``h * 50 * 13.5 = 0.17``) and the held coupling needs ``T * 50 * lc = 0.4 < 1``
(:func:`~.chua.check_step_resolution`).  The attitude model is a double integrator, so RK4 is
exact for it with any step.  Observer poles ``A - L C = diag(-5, -5, -5, -4, -4, -4)`` rad/s
(rates, angles): 40-50 times the PD bandwidth (0.1 rad/s) and 200 times slower than the link,
placed exactly by :func:`~spacecraft_nodes.core.control.diagonal_observer_gain`,
``L = (A - Lambda) C^+`` (``C`` has full column rank for both sensor suites).  Encoding starts at
``encoding_start_s = 2.0 s``, after the slave has synchronised (with the held-error coupling the
two circuits become bit-identical), so encoded and unencoded runs share the transient.

Detector threshold ``mu``: the calibrated rule of :class:`~spacecraft_nodes.core.detector.CalibratedThreshold`
(by default calibrated in the first 0.5 s after the encoding starts); the attacker's copy
self-stabilises, so the encoded residual decays back after the alarm latched.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field, fields, replace
from typing import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from spacecraft_nodes.errors import LoopConfigError
from spacecraft_nodes.encoding.core.chua import DEFAULT_LC, ChuaMaster, ChuaParameters, ChuaSlave, check_step_resolution
from spacecraft_nodes.core.control import (DAMPING_RATIO, DEFAULT_OBSERVER_POLES, NATURAL_FREQUENCY_RAD_S,
                                          diagonal_observer_gain, pd_gains)
from spacecraft_nodes.core.detector import CalibratedThreshold, Detector
from spacecraft_nodes.encoding.core.encoding import TIME_TOLERANCE_S, Decoder, Encoder, EncodingParameters
from spacecraft_nodes.core.integrators import rk4_advance_affine
from spacecraft_nodes.core.link import DEFAULT_FRAME_SAMPLES, actuation_latency_samples
from spacecraft_nodes.core.model import NOMINAL_INERTIA_KG_M2, continuous_model
from spacecraft_nodes.core.sensors import sensor_suite
from spacecraft_nodes.encoding.core.stealthy_attack import StealthyAttacker, StealthyAttackParameters

__all__ = [
    'LoopConfigError', 'DEFAULT_LINK_RATE_HZ', 'DEFAULT_SUBSTEPS', 'DEFAULT_OBSERVER_POLES',
    'DEFAULT_ENCODING_START_S', 'observer_rhs', 'AttitudePlant', 'ObserverPD',
    'ContinuousLoopConfig', 'ContinuousLoopResult',
    'simulate_continuous_loop', 'simulate_batch', 'BATCH_FIELDS',
]

DEFAULT_LINK_RATE_HZ = 1000.0
DEFAULT_SUBSTEPS = 4
DEFAULT_ENCODING_START_S = 2.0
BATCH_FIELDS = ('encoding_enabled', 'encoding', 'attack', 'sync_tamper')
"""Configuration fields that may differ between the members of one :func:`simulate_batch`."""


def observer_rhs(t: float, x_hat: NDArray, A: NDArray, B: NDArray, u: NDArray, L: NDArray,
                 nu: NDArray) -> NDArray[np.float64]:
    """``x_hat' = A x_hat + B u + L nu`` with the held input ``u`` and held innovation ``nu``.

    The first two terms are evaluated exactly as in :func:`~.stealthy_attack.linear_rhs` (the
    plant), so ``nu = 0`` reproduces the plant's RK4 map bit for bit.  :class:`ObserverPD`
    integrates it with :func:`~spacecraft_nodes.core.integrators.rk4_advance_affine` (the same
    map, the held ``u B^T`` and ``nu L^T`` computed once per period), as :class:`AttitudePlant`
    and the attacker's copy integrate :func:`~.stealthy_attack.linear_rhs`.
    """
    return (x_hat @ A.T + u @ B.T) + nu @ L.T


class AttitudePlant:
    """The plant: ``x' = A_c x + B_c u_rx`` with ``u_rx`` held between link samples.

    Parameters
    ----------
    A, B, C : arrays
        Continuous model and sensor matrix.
    x0 : array (..., 6)
        Initial state (rad/s, rad); leading batch dimensions allowed.
    n_substeps : int
        RK4 steps per link period.
    """

    def __init__(self, A: ArrayLike, B: ArrayLike, C: ArrayLike, x0: ArrayLike,
                 n_substeps: int = DEFAULT_SUBSTEPS):
        self.A = np.asarray(A, dtype=float)
        self.B = np.asarray(B, dtype=float)
        self.C = np.asarray(C, dtype=float)
        self.x = np.array(x0, dtype=float)
        self.n_substeps = int(n_substeps)
        self.u_held = np.zeros(self.x.shape[:-1] + (self.B.shape[1],))

    def measure(self) -> NDArray[np.float64]:
        """``y = C x`` at the current instant."""
        return self.x @ self.C.T

    def hold(self, u_rx: ArrayLike) -> None:
        """Latch the decoded torque ``u_rx`` (N m) until the next sample."""
        self.u_held = np.asarray(u_rx, dtype=float)

    def advance(self, t: float, duration: float) -> None:
        """Integrate over ``[t, t + duration]`` with the held torque."""
        self.x = rk4_advance_affine(self.A.T, self.x, duration, self.n_substeps,
                                    self.u_held @ self.B.T)


class ObserverPD:
    """Controller: continuous-time observer with sample-and-hold innovation and the PD law.

    Per link sample call :meth:`sample` with the received measurement (returns ``u = -K x_hat``
    and the residual ``||y - C x_hat||``), then :meth:`advance` over the link period.

    ``latency_samples = D`` is the actuation latency of a framed link (:func:`actuation_latency_samples`):
    the plant holds over ``[t_n, t_n+1]`` the command of sample ``n - D`` (zero torque before the
    first one arrives), so the model input the observer integrates is that command, not ``u_n``.
    A period :meth:`advance`-d without a :meth:`sample` (a lost sample) sends no command: the
    plant holds the previous one, and so does the model.  ``D = 0`` is the unframed loop.
    """

    def __init__(self, A: ArrayLike, B: ArrayLike, C: ArrayLike, K: ArrayLike, L: ArrayLike,
                 x_hat0: ArrayLike, n_substeps: int = DEFAULT_SUBSTEPS, latency_samples: int = 0):
        self.A = np.asarray(A, dtype=float)
        self.B = np.asarray(B, dtype=float)
        self.C = np.asarray(C, dtype=float)
        self.K = np.asarray(K, dtype=float)
        self.L = np.asarray(L, dtype=float)
        self.x_hat = np.array(x_hat0, dtype=float)
        self.n_substeps = int(n_substeps)
        batch = self.x_hat.shape[:-1]
        self.u_cmd = np.zeros(batch + (self.B.shape[1],))
        self.nu = np.zeros(batch + (self.C.shape[0],))
        self.residual = np.zeros(batch)
        self.latency_samples = int(latency_samples)
        if self.latency_samples < 0:
            raise LoopConfigError(f'latency_samples must be >= 0, got {latency_samples!r}')
        # the commands of the last D + 1 periods, newest last (one per period, module docstring)
        self._sent: deque = deque(maxlen=self.latency_samples + 1)
        self._sampled = False

    def sample(self, y_rx: ArrayLike):
        """Latch ``nu_n = y_rx - C x_hat`` and ``u_n = -K x_hat``; return ``(u_n, r_n)``."""
        self.nu = np.asarray(y_rx, dtype=float) - self.x_hat @ self.C.T
        self.residual = np.sqrt(np.sum(self.nu * self.nu, axis=-1))
        self.u_cmd = -(self.x_hat @ self.K.T)
        self._sent.append(self.u_cmd)
        self._sampled = True
        return self.u_cmd, self.residual

    def applied_input(self) -> NDArray[np.float64]:
        """The command the plant holds over the current period: ``u_{n-D}`` (zeros before one)."""
        if self.latency_samples == 0:
            return self.u_cmd
        if len(self._sent) <= self.latency_samples:
            return np.zeros_like(self.u_cmd)
        return self._sent[0]

    def advance(self, t: float, duration: float) -> None:
        """Integrate the observer over ``[t, t + duration]`` with the applied command and ``nu_n``
        held (the applied command is ``u_n`` without latency)."""
        if not self._sampled and self._sent:
            self._sent.append(self._sent[-1])   # no command of this period: the plant holds
        self._sampled = False
        self.x_hat = rk4_advance_affine(self.A.T, self.x_hat, duration, self.n_substeps,
                                        self.applied_input() @ self.B.T, self.nu @ self.L.T)


@dataclass(frozen=True)
class ContinuousLoopConfig:
    """Everything one run of the continuous-time encoding layer needs (SI units, radians).

    Attributes
    ----------
    duration_s : float
        Horizon (80 s: attack at 40 s as in the report when ``attack`` is set with defaults).
    link_rate_hz, n_substeps : float, int
        Link rate (1 kHz) and RK4 sub-steps per link period (4).
    inertia_kg_m2, natural_frequency_rad_s, damping_ratio, sensor_suite
        Plant, PD design and sensors (report values, ``six`` sensors).
    initial_attitude_deg, initial_rates_rad_s
        Initial plant state (an edge, hence degrees for the angles).
    observer_starts_at_truth : bool
        ``x_hat(0) = x(0)`` (True) or ``x_hat(0) = 0``.
    observer_poles : tuple of 6 float
        Eigenvalues of ``A - L C``, rad/s (rates first).
    chua, lc, coupling, slave_state0, master_state0
        Circuits (:mod:`.chua`); ``master_state0=None`` is a point on the attractor.
    encoding_enabled, encoding, encoding_start_s
        Encoding on/off, depth and guard, and the shared start time (2 s, after sync).
    attack : StealthyAttackParameters or None
    detector : CalibratedThreshold
    sync_tamper : callable or None
        ``xi_rx = sync_tamper(t, xi)`` (floats): what the network delivers to the slave; the sync
        scalar crosses the link like any other message, so an attacker can tamper with it.
    record_every : int
        Keep every k-th link sample in the result.
    frame_samples : int
        Link samples per radio frame ``F`` (:mod:`spacecraft_nodes.core.link`, "Frames"): the
        plant holds the command of sample ``n - (F - 1)`` over ``[t_n, t_n+1]``, the observer
        models that input and the attacker injects on the command that will act at its slot.
        1 (the default) is the unframed loop.
    """

    duration_s: float = 80.0
    link_rate_hz: float = DEFAULT_LINK_RATE_HZ
    n_substeps: int = DEFAULT_SUBSTEPS
    inertia_kg_m2: tuple = NOMINAL_INERTIA_KG_M2
    natural_frequency_rad_s: float = NATURAL_FREQUENCY_RAD_S
    damping_ratio: float = DAMPING_RATIO
    sensor_suite: str = 'six'
    initial_attitude_deg: tuple = (5.0, -3.0, 2.0)
    initial_rates_rad_s: tuple = (0.0, 0.0, 0.0)
    observer_starts_at_truth: bool = True
    observer_poles: tuple = DEFAULT_OBSERVER_POLES
    chua: ChuaParameters = field(default_factory=ChuaParameters)
    lc: float = DEFAULT_LC
    coupling: str = 'pecora_carroll'
    slave_state0: tuple = (0.0, 0.0, 0.0)
    master_state0: tuple | None = None
    encoding_enabled: bool = True
    encoding: EncodingParameters = field(default_factory=EncodingParameters)
    encoding_start_s: float = DEFAULT_ENCODING_START_S
    attack: StealthyAttackParameters | None = None
    detector: CalibratedThreshold = field(default_factory=CalibratedThreshold)
    sync_tamper: Callable | None = None
    record_every: int = 1
    frame_samples: int = DEFAULT_FRAME_SAMPLES

    def __post_init__(self):
        if not (np.isfinite(self.duration_s) and self.duration_s > 0):
            raise LoopConfigError(f'duration must be finite and > 0 s, got {self.duration_s}')
        if not (np.isfinite(self.link_rate_hz) and self.link_rate_hz > 0):
            raise LoopConfigError(f'link rate must be finite and > 0 Hz, got {self.link_rate_hz}')
        if isinstance(self.n_substeps, bool) or not isinstance(self.n_substeps, (int, np.integer)) \
                or self.n_substeps < 1:
            raise LoopConfigError(f'n_substeps must be a positive integer, got {self.n_substeps!r}')
        if isinstance(self.record_every, bool) or not isinstance(self.record_every,
                                                                 (int, np.integer)) \
                or self.record_every < 1:
            raise LoopConfigError(f'record_every must be a positive integer, got '
                                  f'{self.record_every!r}')
        if isinstance(self.frame_samples, bool) or not isinstance(self.frame_samples,
                                                                  (int, np.integer)) \
                or self.frame_samples < 1:
            raise LoopConfigError(f'frame_samples must be a positive integer, got '
                                  f'{self.frame_samples!r}')
        if not (np.isfinite(self.encoding_start_s) and self.encoding_start_s >= 0):
            raise LoopConfigError(f'encoding start must be >= 0 s, got {self.encoding_start_s}')
        if len(self.initial_attitude_deg) != 3 or len(self.initial_rates_rad_s) != 3:
            raise LoopConfigError('initial attitude and rates need 3 values each')
        check_step_resolution(self.chua, self.substep_s, self.link_period_s, self.lc)
        if self.attack is not None and self.detector.mu is None \
                and self.attack.start_time_s < self.detector_armed_from_s - TIME_TOLERANCE_S:
            raise LoopConfigError(
                f'the attack starts at {self.attack.start_time_s:g} s, before the detector has '
                f'calibrated mu and armed ({self.detector_armed_from_s:g} s); start the attack '
                f'later or give CalibratedThreshold(mu=...)')

    @property
    def link_period_s(self) -> float:
        return 1.0 / self.link_rate_hz

    @property
    def latency_samples(self) -> int:
        """Actuation latency ``D = F - 1`` of the framed link, in link periods."""
        return actuation_latency_samples(self.frame_samples)

    @property
    def substep_s(self) -> float:
        return self.link_period_s / self.n_substeps

    @property
    def n_samples(self) -> int:
        """Number of link periods in the horizon."""
        return int(round(self.duration_s * self.link_rate_hz))

    @property
    def calibration_start_s(self) -> float:
        d = self.detector
        return self.encoding_start_s if d.calibration_start_s is None else d.calibration_start_s

    @property
    def detector_armed_from_s(self) -> float:
        return self.calibration_start_s + self.detector.calibration_window_s

    def x0(self) -> NDArray[np.float64]:
        """Initial plant state ``[p, q, r, phi, theta, psi]`` in rad/s and rad."""
        return np.concatenate([np.asarray(self.initial_rates_rad_s, dtype=float),
                               np.deg2rad(np.asarray(self.initial_attitude_deg, dtype=float))])


@dataclass(frozen=True)
class ContinuousLoopResult:
    """Arrays recorded at the link samples (time first; batched runs add a member axis).

    ``t (N,)``; ``x, x_hat, x_a (N, [B,] 6)``; ``y (N, [B,] ny)`` as received by the controller;
    ``y_a (N, [B,] ny)``; ``u_cmd, u_tx, u_rx, u_a (N, [B,] 3)``; ``xi (N,)``,
    ``xi_hat (N, [B])``; ``residual (N, [B])``; ``alarm (N, [B])``; ``encoder_guard`` and
    ``decoder_guard`` (bool, clip active at the sample).  Per member: ``mu``, ``alarm_time_s``
    (NaN if never), ``encoder_guard_count``, ``decoder_guard_count``, ``attack_start_s`` (NaN if
    no attack).  ``configs`` holds the configuration(s); ``K`` and ``L`` the gains.
    """

    t: NDArray
    x: NDArray
    x_hat: NDArray
    y: NDArray
    y_a: NDArray
    x_a: NDArray
    u_cmd: NDArray
    u_tx: NDArray
    u_rx: NDArray
    u_a: NDArray
    xi: NDArray
    xi_hat: NDArray
    residual: NDArray
    alarm: NDArray
    encoder_guard: NDArray
    decoder_guard: NDArray
    mu: NDArray
    alarm_time_s: NDArray
    encoder_guard_count: NDArray
    decoder_guard_count: NDArray
    attack_start_s: NDArray
    encoding_start_s: float
    detector_armed_from_s: float
    K: NDArray
    L: NDArray
    configs: tuple
    batched: bool = True

    @property
    def size(self) -> int:
        """Number of batch members."""
        return len(self.configs)

    def member(self, i: int) -> 'ContinuousLoopResult':
        """The ``i``-th member of a batched result as an un-batched result."""
        if not self.batched:
            if i != 0:
                raise IndexError('un-batched result has only member 0')
            return self
        values = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in ('t', 'xi'):
                values[f.name] = v
            elif f.name in ('mu', 'alarm_time_s', 'encoder_guard_count', 'decoder_guard_count',
                            'attack_start_s'):
                values[f.name] = v[i]
            elif f.name == 'configs':
                values[f.name] = (v[i],)
            elif f.name == 'batched':
                values[f.name] = False
            elif isinstance(v, np.ndarray) and v.ndim >= 2 and f.name not in ('K', 'L'):
                values[f.name] = v[:, i]
            else:
                values[f.name] = v
        return ContinuousLoopResult(**values)


def _check_batch(configs: Sequence[ContinuousLoopConfig]) -> ContinuousLoopConfig:
    configs = list(configs)
    if not configs or not all(isinstance(c, ContinuousLoopConfig) for c in configs):
        raise LoopConfigError('simulate_batch needs a non-empty sequence of ContinuousLoopConfig')
    ref = configs[0]
    neutral = {name: getattr(ref, name) for name in BATCH_FIELDS}
    for i, c in enumerate(configs[1:], start=1):
        if replace(c, **neutral) != ref:
            differing = [f.name for f in fields(c) if f.name not in BATCH_FIELDS
                         and getattr(c, f.name) != getattr(ref, f.name)]
            raise LoopConfigError(f'batch member {i} differs from member 0 in {differing}; only '
                                  f'{", ".join(BATCH_FIELDS)} may vary within a batch')
    return ref


def simulate_batch(configs: Sequence[ContinuousLoopConfig]) -> ContinuousLoopResult:
    """Simulate several runs that differ only in :data:`BATCH_FIELDS`, vectorised.

    Each member gets its own plant, observer, slave, encoder/decoder, attacker and detector
    state (a leading batch axis); they share the master circuit, which no member can influence.
    Returns a batched :class:`ContinuousLoopResult` (member axis after time).
    """
    ref = _check_batch(configs)
    configs = tuple(configs)
    B = len(configs)
    A, Bc, _ = continuous_model(ref.inertia_kg_m2)
    C = np.asarray(sensor_suite(ref.sensor_suite).C)
    K = pd_gains(ref.inertia_kg_m2, ref.natural_frequency_rad_s, ref.damping_ratio)
    L = diagonal_observer_gain(A, C, ref.observer_poles)
    T = ref.link_period_s
    n_sub = ref.n_substeps
    x0 = np.tile(ref.x0(), (B, 1))
    x_hat0 = x0.copy() if ref.observer_starts_at_truth else np.zeros_like(x0)

    plant = AttitudePlant(A, Bc, C, x0, n_sub)
    master = ChuaMaster(ref.chua, ref.master_state0)
    decoder = Decoder([c.encoding for c in configs], ref.encoding_start_s,
                      [c.encoding_enabled for c in configs])
    D = ref.latency_samples
    controller = ObserverPD(A, Bc, C, K, L, x_hat0, n_sub, D)
    slave = ChuaSlave(ref.chua, ref.lc, np.tile(np.asarray(ref.slave_state0, float), (B, 1)),
                      ref.coupling)
    encoder = Encoder([c.encoding for c in configs], ref.encoding_start_s,
                      [c.encoding_enabled for c in configs])
    attack_params = [c.attack if c.attack is not None else
                     StealthyAttackParameters(r_a_n_m=0.0, start_time_s=0.0) for c in configs]
    attacker = StealthyAttacker(attack_params, A, Bc, C, K, n_substeps=1)
    attacker.start_time_s = np.array([np.inf if c.attack is None else c.attack.start_time_s
                                      for c in configs])
    detector = Detector.calibrated(ref.detector, B, ref.encoding_start_s)

    N = ref.n_samples
    keep = np.arange(0, N + 1, ref.record_every)
    n_rec = len(keep)
    ny = C.shape[0]
    rec = {name: np.empty((n_rec, B, width)) for name, width in
           (('x', 6), ('x_hat', 6), ('y', ny), ('y_a', ny), ('x_a', 6), ('u_cmd', 3),
            ('u_tx', 3), ('u_rx', 3), ('u_a', 3))}
    rec.update({name: np.empty((n_rec, B)) for name in ('xi_hat', 'residual')})
    rec.update({name: np.empty((n_rec, B), dtype=bool) for name in
                ('alarm', 'encoder_guard', 'decoder_guard')})
    rec['xi'] = np.empty(n_rec)
    tampers = [c.sync_tamper for c in configs]
    any_tamper = any(f is not None for f in tampers)
    # the commands sent and the master's xi of the last D + 1 samples (framed link, D > 0)
    sent = deque(maxlen=D + 1)
    j = 0
    for n in range(N + 1):
        t = n * T
        y = plant.measure()
        xi = master.xi
        x_now = plant.x
        u_a, y_a = attacker.inject(t)
        x_a_now = attacker.x_a          # after the latch: 0 outside the attack window
        y_rx = y + y_a
        if any_tamper:
            xi_rx = np.array([float(xi) if f is None else float(f(t, float(xi)))
                              for f in tampers])
        else:
            xi_rx = xi
        u_cmd, r = controller.sample(y_rx)
        xi_hat = slave.xi_hat.copy()
        slave.receive(xi_rx)
        u_tx = encoder.encode(t, u_cmd, xi_hat)
        detector.update(t, r)
        alarm = detector.latched
        if D == 0:
            u_rx = decoder.decode(t, u_tx + u_a, xi)
        else:   # the command of sample n - D acts now; u_a was added to it for this slot
            sent.append((t, u_tx, xi))
            if len(sent) > D:
                t_cmd, u_tx_cmd, xi_cmd = sent[0]
                u_rx = decoder.decode(t_cmd, u_tx_cmd + u_a, xi_cmd)
            else:
                u_rx = np.zeros_like(u_tx)
                decoder.last_guard_active = np.zeros(np.shape(decoder.eps), dtype=bool)
        plant.hold(u_rx)
        if j < n_rec and keep[j] == n:
            rec['x'][j] = x_now
            rec['x_hat'][j] = controller.x_hat
            rec['y'][j] = y_rx
            rec['y_a'][j] = y_a
            rec['x_a'][j] = x_a_now
            rec['u_cmd'][j] = u_cmd
            rec['u_tx'][j] = u_tx
            rec['u_rx'][j] = u_rx
            rec['u_a'][j] = u_a
            rec['xi'][j] = xi
            rec['xi_hat'][j] = xi_hat
            rec['residual'][j] = r
            rec['alarm'][j] = alarm
            rec['encoder_guard'][j] = encoder.last_guard_active
            rec['decoder_guard'][j] = decoder.last_guard_active
            j += 1
        if n == N:
            break
        plant.advance(t, T)
        master.advance(t, T, n_sub)
        controller.advance(t, T)
        slave.advance(t, T, n_sub)
        attacker.advance(t, T)

    return ContinuousLoopResult(
        t=keep * T, **rec, mu=detector.thresholds, alarm_time_s=detector.alarm_time_s,
        encoder_guard_count=encoder.guard_count, decoder_guard_count=decoder.guard_count,
        attack_start_s=np.array([np.nan if c.attack is None else c.attack.start_time_s
                                 for c in configs]),
        encoding_start_s=ref.encoding_start_s, detector_armed_from_s=ref.detector_armed_from_s,
        K=K, L=L, configs=configs, batched=True)


def simulate_continuous_loop(config: ContinuousLoopConfig = ContinuousLoopConfig()) -> ContinuousLoopResult:
    """Simulate one run of the continuous-time encoding layer (see the module docstring)."""
    return simulate_batch([config]).member(0)
