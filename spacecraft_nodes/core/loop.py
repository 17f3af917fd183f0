"""The closed loop of the node graph as one plain function: the reference for graph tests and
the benchmark's "pure core loop".

Per tick ``k`` it does exactly what the nodes do, in the same order and with the same random
streams: the plant samples ``y(k) = C x(k) + n(k)``, the controller computes
``u(k) = -K (C^+ y(k) - x_ref(k))`` and the plant integrates ``x(k) -> x(k+1)`` under ``u(k)``.
With an ideal link the graph's recorded samples equal this function's bit for bit.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from spacecraft_nodes.core.control import pd_gains, pd_torque
from spacecraft_nodes.core.noise import SensorNoise, channel_sigmas
from spacecraft_nodes.core.plant import make_plant
from spacecraft_nodes.core.rng import stream
from spacecraft_nodes.core.sensors import sensor_suite

__all__ = ['LoopResult', 'simulate_loop']


@dataclass
class LoopResult:
    t_s: np.ndarray        # (n,)
    x: np.ndarray          # (n, 6) true state at t_k
    y: np.ndarray          # (n, N) measurement at t_k
    u: np.ndarray          # (n, 3) torque computed at t_k


def simulate_loop(plant_params: dict, controller_params: dict, n_ticks: int, sample_time_s: float,
                  reference_by_tick: dict[int, np.ndarray] | None = None) -> LoopResult:
    """Run the ideal-link loop from the nodes' parameter dicts (see ``scenario.node_parameters``).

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
    C_pinv = np.linalg.pinv(sensor_suite(c['plant.sensors']).C)
    x_ref = np.zeros(6)
    refs = reference_by_tick or {}
    xs = np.empty((n_ticks, 6))
    ys = np.empty((n_ticks, suite.size))
    us = np.empty((n_ticks, 3))
    for k in range(n_ticks):
        if k in refs:
            x_ref[3:] = refs[k]
        xs[k] = plant.x
        ys[k] = suite.C @ plant.x + noise.sample()
        us[k] = pd_torque(K, C_pinv @ ys[k], x_ref)
        if k < n_ticks - 1:
            plant.step(us[k])
    return LoopResult(np.arange(n_ticks) * sample_time_s, xs, ys, us)
