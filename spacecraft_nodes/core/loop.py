"""The discrete closed loop of the node graph as one plain function: the reference every layer's
numpy loop, graph test and benchmark is built on.

Per tick ``k`` (``t_k = k Ts``) :func:`simulate_discrete_loop` does exactly what the nodes do, in
the same order and with the same random streams::

    y(k)   = C x(k) + n(k)                  plant node: sensors and seeded noise
    y(k)  <- corrupt(k, t_k, y(k))          sensor faults or attacks on the sample (optional)
    x_fb   = estimate(k, t_k, y(k), u(k-1)) estimator in the loop (default x_fb = C^+ y(k))
    u(k)   = -K (x_fb - x_ref(k))           controller node, the PD law of core.control
    monitor(k, t_k, y(k), u(k))             a detector hearing the link (optional, e.g. the UIO)
    x(k+1) = plant.step(u(k))               truth dynamics (core.plant)

The layers plug into these points and nothing else: the fault-diagnosis loop corrupts ``y`` with
its fault schedule and monitors with the UIO; the secure-estimation loop corrupts ``y`` with its
attack schedule and closes the loop on the secure estimate.  With an ideal link the graph's
recorded samples equal this function's bit for bit, so every change here keeps that order.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from spacecraft_nodes.core.control import pd_gains, pd_torque
from spacecraft_nodes.core.noise import SensorNoise, channel_sigmas
from spacecraft_nodes.core.plant import make_plant
from spacecraft_nodes.core.rng import stream
from spacecraft_nodes.core.sensors import sensor_suite

__all__ = ['DiscreteLoopResult', 'simulate_discrete_loop', 'simulate_loop', 'reference_tick']

Corrupt = Callable[[int, float, NDArray], NDArray]
Estimate = Callable[[int, float, NDArray, NDArray], NDArray]
Monitor = Callable[[int, float, NDArray, NDArray], None]


@dataclass
class DiscreteLoopResult:
    """Arrays of one discrete closed-loop run, one row per tick (SI units).

    The continuous-time encoding loop has its own result
    (:class:`~spacecraft_nodes.encoding.core.continuous_loop.ContinuousLoopResult`): it records
    link samples of a loop integrated between them.
    """

    t_s: NDArray           # (n,)
    x: NDArray             # (n, 6) true state at t_k
    y: NDArray             # (n, N) measurement at t_k, after corruption (what the controller gets)
    u: NDArray             # (n, 3) torque computed at t_k, applied over [t_k, t_k+1)
    x_ref: NDArray         # (n, 6) reference in force at t_k


def reference_tick(time_s: NDArray, start_s: float, tolerance_s: float = 1e-9) -> int:
    """First tick ``k`` with ``t_k >= start_s`` (``len(time_s)`` if none): when a timed
    reference step takes effect."""
    reached = np.asarray(time_s) >= start_s - tolerance_s
    return int(np.argmax(reached)) if reached.any() else len(reached)


def simulate_discrete_loop(plant, C: ArrayLike, K: ArrayLike, n_ticks: int, sample_time_s: float,
                           *, noise: SensorNoise | None = None,
                           reference_by_tick: Mapping[int, ArrayLike] | None = None,
                           output_to_state: ArrayLike | None = None,
                           corrupt: Corrupt | None = None, estimate: Estimate | None = None,
                           monitor: Monitor | None = None) -> DiscreteLoopResult:
    """Run the discrete closed loop of the module docstring for ``n_ticks`` samples.

    Parameters
    ----------
    plant : LinearPlant or NonlinearPlant
        Truth dynamics with its initial state (:func:`~spacecraft_nodes.core.plant.make_plant`).
    C : array_like (N, 6)
        Sensor matrix of the plant's suite.
    K : array_like (3, 6)
        PD gain (:func:`~spacecraft_nodes.core.control.pd_gains`).
    n_ticks : int
        Number of samples; the plant is stepped between them (``n_ticks - 1`` times).
    sample_time_s : float
        ``Ts``; ``t_k = k Ts``.
    noise : SensorNoise, optional
        The plant node's noise source; ``None`` for exact measurements ``y = C x``.
    reference_by_tick : mapping int -> array_like (3,), optional
        Attitude reference (rad) that applies from that tick on; zero before the first.
    output_to_state : array_like (6, N), optional
        Map of the default feedback ``x_fb = output_to_state @ y`` (default ``C^+``).
    corrupt : callable, optional
        ``corrupt(k, t_k, y) -> y``: faults or attacks applied to the sample.
    estimate : callable, optional
        ``estimate(k, t_k, y, u_prev) -> x_fb``: an estimator in the loop, fed ``u(k-1)`` (zero at
        ``k = 0``); replaces ``C^+ y``.
    monitor : callable, optional
        ``monitor(k, t_k, y, u)``: a component hearing the measurement and the command.

    Returns
    -------
    DiscreteLoopResult
    """
    C = np.asarray(C, dtype=float)
    pinv = np.linalg.pinv(C) if output_to_state is None else np.asarray(output_to_state)
    refs = reference_by_tick or {}
    x_ref = np.zeros(6)
    time_s = np.arange(n_ticks) * sample_time_s
    xs, ys = np.empty((n_ticks, 6)), np.empty((n_ticks, C.shape[0]))
    us, refs_rec = np.empty((n_ticks, 3)), np.empty((n_ticks, 6))
    u_prev = np.zeros(3)
    for k in range(n_ticks):
        t = time_s[k]
        if k in refs:
            x_ref[3:] = refs[k]
        x = plant.x
        y = C @ x if noise is None else C @ x + noise.sample()
        if corrupt is not None:
            y = corrupt(k, t, y)
        x_fb = pinv @ y if estimate is None else estimate(k, t, y, u_prev)
        u = pd_torque(K, x_fb, x_ref)
        if monitor is not None:
            monitor(k, t, y, u)
        xs[k], ys[k], us[k], refs_rec[k] = x, y, u, x_ref
        if k < n_ticks - 1:
            plant.step(u)
        u_prev = u
    return DiscreteLoopResult(time_s, xs, ys, us, refs_rec)


def simulate_loop(plant_params: dict, controller_params: dict, n_ticks: int, sample_time_s: float,
                  reference_by_tick: dict[int, np.ndarray] | None = None) -> DiscreteLoopResult:
    """The ideal-link base graph from the nodes' parameter dicts (``scenario.node_parameters``).

    ``reference_by_tick`` maps a tick to the attitude reference (rad, 3) that applies from it on.
    """
    p, c = plant_params, controller_params
    x0 = list(p['plant.initial_rate_rad_s']) + list(p['plant.initial_attitude_rad'])
    plant = make_plant(p['plant.model'], p['plant.inertia_kg_m2'], sample_time_s, x0,
                       int(p['plant.integration_substeps']))
    suite = sensor_suite(p['plant.sensors'])
    noise = SensorNoise(channel_sigmas(suite, p['noise.gyro_sigma_rad_s'], p['noise.angle_sigma_rad']),
                        stream(int(p['seed']), 'plant/sensor_noise'), bool(p['noise.enabled']))
    K = pd_gains(c['controller.model_inertia_kg_m2'], c['controller.natural_frequency_rad_s'],
                 c['controller.damping_ratio'])
    return simulate_discrete_loop(plant, suite.C, K, n_ticks, sample_time_s, noise=noise,
                                  reference_by_tick=reference_by_tick,
                                  output_to_state=np.linalg.pinv(sensor_suite(c['plant.sensors']).C))
