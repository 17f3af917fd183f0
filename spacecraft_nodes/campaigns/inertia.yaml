# Inertia error: the true inertia is (1 + delta) I_nom, the controller and the UIO keep I_nom.
# Per delta: a 10 deg step on every axis at 20 s, fault-free, once without noise (stability,
# settling, model error) and once with noise (the residual the detector sees, against mu).
name: inertia
description: robustness of the loop and of the UIO to inertia error delta
base: fault_diagnosis.inertia
runner: core
seeds: [0]
vary:
  grid:
    delta: [-0.6, -0.5, -0.4, -0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6]
metrics: [spectral_radius, stable, settled, overshoot_pct, settling_time_s, worst_residual_over_mu, worst_residual_over_mu_noise_free,
  false_alarms, eta_hat.1]
retention: {bags: drop}
