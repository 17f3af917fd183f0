# Every number and figure of the source report (../shared/reference/000_*.txt, "Fault Diagnostics
# & Cyber-Security for a Spacecraft Attitude System"), in report order.  `spacecraft report`
# puts each beside the value this testbed measures (spacecraft_nodes/report/measure.py, key
# `measure`) and judges it with `check`:
#   close:    |measured - value| <= tolerance (absolute, in `unit`)
#   at_most:  measured <= value;  at_least: measured >= value
#   equal:    measured == value (lists, sets, integers, booleans)
#   claim:    the measurement returns true when the report's statement holds
#   figure:   a figure of the report, redrawn (no verdict beyond "drawn")
# `where` is the report's heading; `quote` its words.  `why_if_differs`, when given, is the
# known reason a difference is not an error of either side.
items:
  - id: spectral_radius
    where: "System and model / Discretisation"
    quote: "The closed-loop A_cl has spectral radius |z| ~ 0.992 < 1"
    value: 0.992
    unit: ""
    check: close
    tolerance: 0.0005
    measure: spectral_radius

  - id: zoh_equals_tustin
    where: "System and model / Discretisation"
    quote: "A_c is nilpotent (A_c^2 = 0) ... the discretisation is exact, and ZOH and Tustin happen to coincide"
    value: true
    check: claim
    measure: zoh_equals_tustin

  - id: overshoot_pct
    where: "System and model / Output-feedback PD controller"
    quote: "(omega_n, zeta) = (0.1, 0.8) gives ... about 1.5 % overshoot"
    value: 1.5
    unit: "%"
    check: close
    tolerance: 0.15
    measure: overshoot_pct

  - id: settling_s
    where: "System and model / Output-feedback PD controller"
    quote: "a +/-2 % settling time near 38 s"
    value: 38.0
    unit: s
    check: close
    tolerance: 1.0
    measure: settling_s

  - id: step_response_figure
    where: "System and model / Output-feedback PD controller (figure)"
    quote: "Closed-loop step response per axis for (omega_n, zeta) = (0.1, 0.8): all three axes track the same response"
    check: figure
    measure: step_response_figure

  - id: fault_matrix_full_column_rank
    where: "Tasks 1-2 / Fault model"
    quote: "the stacked fault matrix always keeps full column rank -- any combination of simultaneous sensor faults is separable"
    value: true
    check: claim
    measure: fault_matrix_full_column_rank

  - id: uio_collapses
    where: "Tasks 1-2 / The UIO that collapses to a physics simulator"
    quote: "L = 0, S = 0, G = 0 ... F = 0, E = A_cl, x_hat(k+1) = A_cl x_hat(k)"
    value: true
    check: claim
    measure: uio_collapses

  - id: uio_lock_samples
    where: "Tasks 1-2 / Scenario 1 (figure)"
    quote: "The reconstructed fault a_hat locks onto the true bias within a sample or two"
    value: 2
    unit: samples
    check: at_most
    measure: uio_lock_samples

  - id: uio_rmse_deg_s
    where: "Tasks 1-2 / Scenario 1 (figure)"
    quote: "steady-state RMSE of 0.051 deg/s sits exactly at the sensor noise floor"
    value: 0.051
    unit: deg/s
    check: close
    tolerance: 0.004
    measure: uio_rmse_deg_s

  - id: uio_all_scenarios
    where: "Tasks 1-2 / Scenario 1"
    quote: "single gyro fault, single angle-sensor fault, and two simultaneous faults: a_hat followed each bias within one to two samples, RMSE at the noise floor on every channel"
    value: true
    check: claim
    measure: uio_all_scenarios

  - id: fault_reconstruction_figure
    where: "Tasks 1-2 / Scenario 1 (figure)"
    quote: "pitch-gyro fault (+0.3 deg/s at t = 40 s): measurement, UIO estimate, true pitch rate; a_hat vs the bias"
    check: figure
    measure: fault_reconstruction_figure

  - id: inertia_no_false_alarm
    where: "Tasks 1-2 / Robustness to inertia uncertainty"
    quote: "Sweeping delta from -60 % to +60 %, the worst-case fault-free residual ... never crosses the detection threshold mu"
    value: 1.0
    unit: "x mu"
    check: at_most
    measure: inertia_worst_residual_over_mu

  - id: inertia_overshoot_at_plus_60
    where: "Tasks 1-2 / Robustness to inertia uncertainty (figure)"
    quote: "a heavier spacecraft overshoots more, up to about 8 percent at plus 60 percent"
    value: 8.0
    unit: "%"
    check: close
    tolerance: 1.0
    measure: inertia_overshoot_at_plus_60

  - id: inertia_all_stable
    where: "Tasks 1-2 / Robustness to inertia uncertainty (figure)"
    quote: "the loop stays stable and always settles"
    value: true
    check: claim
    measure: inertia_all_stable

  - id: inertia_sweep_figure
    where: "Tasks 1-2 / Robustness to inertia uncertainty (figure)"
    quote: "Left: step responses per delta. Right: the worst-case fault-free residual against mu"
    check: figure
    measure: inertia_sweep_figure

  - id: observable_subsets_six
    where: "Task 3 / The headline finding"
    quote: "Checking all C(6,4) = 15 subsets, only three are observable: {1,4,5,6}, {2,4,5,6}, {3,4,5,6}"
    value: [[1, 4, 5, 6], [2, 4, 5, 6], [3, 4, 5, 6]]
    check: equal
    measure: observable_subsets_six

  - id: two_attacks_infeasible
    where: "Task 3 / Secure state estimation under sensor attacks"
    quote: "for M = 2 no two-sensor subset of this six-state plant is observable, so the algorithm is infeasible"
    value: 0
    unit: observable 2-sensor subsets
    check: equal
    measure: observable_pairs_six

  - id: rate_attacks_decoded
    where: "Task 3 / The headline finding"
    quote: "rate-sensor attacks decode correctly from 0.05 to 10 deg/s"
    value: true
    check: claim
    measure: rate_attacks_decoded

  - id: roll_angle_attack_fooled
    where: "Task 3 / The headline finding"
    quote: "a roll-angle attack is decoded wrong from 0.5 to 90 deg"
    value: true
    check: claim
    measure: roll_angle_attack_fooled

  - id: sse_failure_figure
    where: "Task 3 / Failure mode (figure)"
    quote: "roll-angle-sensor attack (sensor 4): the decoder picks a wrong subset, the estimate follows the attack"
    check: figure
    measure: sse_failure_figure

  - id: nine_sensor_subsets
    where: "Task 3 / Restoring one-fault observability"
    quote: "With N = 9, every one of the C(9,7) = 36 subsets becomes observable"
    value: 36
    unit: observable 7-sensor subsets
    check: equal
    measure: nine_sensor_observable_subsets

  - id: nine_sensor_roll_rejected
    where: "Task 3 / Restoring one-fault observability (figure)"
    quote: "the same roll-angle attack with N = 9: the decoder rejects the corrupted sensor"
    value: true
    check: claim
    measure: nine_sensor_roll_rejected

  - id: compact_suite
    where: "Task 3 / Restoring one-fault observability"
    quote: "a compact 6 x 6 variant hits the same rank condition without adding any sensors"
    value: 15
    unit: observable 4-channel subsets of 15
    check: equal
    measure: compact_observable_subsets

  - id: sse_success_figure
    where: "Task 3 / Restoring one-fault observability (figure)"
    quote: "the N = 9 architecture: the secure estimate stays locked on the true roll trajectory"
    check: figure
    measure: sse_success_figure

  - id: sync_time_s
    where: "Task 4 / Chaos from Chua's circuit (figure)"
    quote: "error below 10^-2 by ~0.3 s"
    value: 0.3
    unit: s
    check: at_most
    measure: sync_below_1e_2_from_s

  - id: lc_threshold
    where: "Task 4 / Chaos from Chua's circuit"
    quote: "the slave's tracking error decays exponentially once l_c exceeds a threshold (~2.14 here)"
    value: 2.14
    unit: ""
    check: close
    tolerance: 0.1
    measure: lc_threshold
    why_if_differs: >-
      The worst-case bound alpha max(-(1 + m0), -(1 + m1)) = alpha/7 = 2.229 for alpha = 15.6;
      the report's 2.14 is alpha/7 for alpha = 15 (a common rounding of the circuit).  The lc
      sweep below shows that with the Pecora-Carroll drive the slave synchronises for every lc
      >= 0, so the threshold is a sufficient bound, not where synchronisation starts.

  - id: lc_sweep_figure
    where: "Task 4 / Chaos from Chua's circuit (no figure in the report)"
    quote: "(a sweep of lc, which has no command in the testbed otherwise)"
    check: figure
    measure: lc_sweep_figure

  - id: sync_figure
    where: "Task 4 / Chaos from Chua's circuit (figure)"
    quote: "master xi and slave copy; |xi - xi_hat| on a log scale"
    check: figure
    measure: sync_figure

  - id: zero_cost
    where: "Task 4 / Nonlinear encoding and decoding"
    quote: "the factors cancel exactly and the plant receives precisely -K x_hat: zero performance cost"
    value: 1.0e-12
    unit: relative trajectory difference
    check: at_most
    measure: zero_cost_relative_difference

  - id: classical_residual_flat
    where: "Task 4 / Catching the attack T3 missed (figure)"
    quote: "The classical residual never moves"
    value: true
    check: claim
    measure: classical_residual_below_mu

  - id: residual_jump_decades
    where: "Task 4 / Try it yourself"
    quote: "the encoded residual leap(s) eleven decades at the injection instant"
    value: 11.0
    unit: decades
    check: close
    tolerance: 1.0
    measure: residual_jump_decades
    why_if_differs: >-
      The jump is measured against the pre-attack residual floor, which is the rounding level of
      the simulation (it shrinks as the attitude settles, so a later attack shows a larger jump);
      the report's browser demo has its own floor.  What does not depend on the floor: the peak
      stands decades above mu, and the classical residual stays below mu.

  - id: encoding_comparison_figure
    where: "Task 4 / Catching the attack T3 missed (figure)"
    quote: "Encoding off vs on: residual (log) with mu; the attitude; the deceived estimate"
    check: figure
    measure: encoding_comparison_figure

  - id: eps_detection_delay_s
    where: "Task 4 / Results (epsilon sweep)"
    quote: "deeper encoding ... shrinks the detection delay (down to ~0.05 s), with eps = 0.15 in the fast-detection region"
    value: 0.05
    unit: s
    check: at_most
    measure: eps_detection_delay_at_default_s
    why_if_differs: >-
      Here the loop is noise-free and mu is calibrated from the un-attacked residual, so every
      eps from 1e-6 up is detected at the first link sample (1 ms); the report's 0.05 s is the
      edge of its fast region, a bound this testbed beats.

  - id: eps_guard
    where: "Task 4 / Nonlinear encoding and decoding"
    quote: "eps |xi_hat| <= 0.5 ... the encoding depth is eps = 0.15, respecting the safety bound"
    value: true
    check: claim
    measure: eps_default_within_guard

  - id: epsilon_sweep_figure
    where: "Task 4 / Results (epsilon sweep)"
    quote: "peak residual and detection delay against eps"
    check: figure
    measure: epsilon_sweep_figure

  - id: iss_linear
    where: "Task 4 / Results (ISS)"
    quote: "the peak attitude deviation grows linearly with the attack magnitude r_a"
    value: 0.999
    unit: R^2 of the linear fit
    check: at_least
    measure: iss_r_squared

  - id: attack_magnitude_figure
    where: "Task 4 / Results (ISS)"
    quote: "peak attitude deviation against r_a"
    check: figure
    measure: attack_magnitude_figure

  - id: attacker_u_a_decays
    where: "Task 4 / Try it yourself"
    quote: "the attacker's internal model self-stabilises (u_a -> 0), so the encoded residual decays back after firing"
    value: true
    check: claim
    measure: attacker_u_a_decays

  - id: pitch_setpoint_deg
    where: "Task 4 / Try it yourself"
    quote: "the true pitch being dragged toward r_a/K_p ~ 2865 deg"
    value: 2865.0
    unit: deg
    check: close
    tolerance: 5.0
    measure: attack_setpoint_deg
    why_if_differs: >-
      r_a/K_p = 2865 deg is 50 rad, i.e. r_a = 6 N m against K_p = omega_n^2 I_y = 0.12 N m/rad;
      this testbed's shipped attack uses r_a = 1 N m (8.3 rad).  Either way the set-point lies
      far outside the small-angle validity of the linear model.

  - id: recovery_after_attack
    where: "Task 4 / Try it yourself"
    quote: "Untick the attack to watch the controller recover once the sensor mask disappears"
    value: true
    check: claim
    measure: recovery_after_attack
