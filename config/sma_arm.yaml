# Parameters of the SMA-actuated arm (docs/sma_model.md), one section per node.
#
# The same file feeds the core runner (`sma-levitation run sma --engine core`) and the
# nodes (`ros2 run sma_levitation_ros <node> --ros-args --params-file config/sma_arm.yaml`).
# Sections are keyed /**/NODE so they apply in any namespace (default: sma_arm).
# SI units and radians; temperatures in degC. Each entry states unit and range; values
# outside the range are refused with a reason, unknown keys are reported by name.
#
# The estimator (sma_ekf) and the sliding-mode controller (sma_sliding_mode) carry their
# own copy of the model: by default equal to the plant's (sma_arm_sim). Change one copy
# to study robustness, e.g. `--set sma_sliding_mode.arm.inertia=1.706e-3` (2 I_e), or a
# bare key (`--set arm.inertia=...`) to change the plant and every copy together.
#
# Calibration of the assumed values (the papers' tables were lost); the figures below
# are computed from the sma_arm_sim section (docs/sma_model.md derives them):
# - Wire: 150 um NiTi, 50.8 ohm/m, l0 = 0.5 m: R = 25.4 ohm, cooling time
#   constant m c_p/(h A_c) = 1.69 s at ambient. Steady temperature 87.8 degC at 7.0 V,
#   91.7 degC at 7.2 V; the stress-shifted A_s..A_f band at the resting stress
#   (169.5 MPa) is 84.5..94.5 degC. What 7.0 and 7.2 V do (Fig. 4): README,
#   `sma-levitation figures sma`.
# - Transmission: n = 1, r_p = 20 mm: 60 deg needs 4.2 % strain
#   (63 % of eps_L = 6.7 %; the seed's n = 2, r_p = 25 mm would need 10.5 %).
#   Static stress sigma_s = 169.5 MPa at 0 deg, maximum 185.9 MPa at 27.1 deg (Fig. 2).
# - Arm: I_e, c, M g L_c, k_t, tau_s0 as in docs/sma_model.md.

/**/sma_arm_sim:
  ros__parameters:
    arm:
      # effective moment of inertia I_e [kg m^2]; range [1e-06, 1]
      inertia: 0.000853
      # torsional damping c [N m s/rad]; range [0, 10]
      damping: 0.01
      # M g L_c: gravity torque at theta = 0 [N m]; range [0, 10]
      gravity_torque: 0.0549
      # bias spring k_t [N m/rad]; range [0, 10]
      spring_stiffness: 0.025
      # bias spring torque at theta = 0, tau_s0 [N m]; range [-10, 10]
      spring_preload: 0.005
    transmission:
      # pulley radius r_p [m]; range [0.001, 0.5]
      pulley_radius: 0.02
      # transmission factor n (seed eq. 2); range [0.5, 4]
      wire_count: 1.0
      # wire diameter d [m]; range [1e-05, 0.002]
      wire_diameter: 0.00015
    wire:
      # wire length l0 [m]; range [0.01, 10]
      length: 0.5
      # wire density [kg/m^3]; range [1000, 20000]
      density: 6450.0
      # electrical resistance per metre [ohm/m]; range [0.1, 10000]
      resistance_per_length: 50.8
      # specific heat c_p [J/(kg degC)]; range [1, 10000]
      specific_heat: 837.4
      # convection coefficient h(T) = h0 + h2 T^2, constant part [W/(m^2 degC)]; range [1, 10000]
      h0: 120.0
      # convection coefficient, quadratic part [W/(m^2 degC^3)]; range [0, 1]
      h2: 0.0001
      # ambient temperature T_inf [degC]; range [-40, 60]
      ambient_temperature: 20.0
      # Young modulus of austenite D_A [Pa]; range [1e+09, 5e+11]
      modulus_austenite: 75000000000.0
      # Young modulus of martensite D_M [Pa]; range [1e+09, 5e+11]
      modulus_martensite: 28000000000.0
      # thermoelastic tensor Theta [Pa/degC]; range [0, 1e+08]
      thermal_coefficient: 550000.0
      # maximum recoverable strain eps_L; range [0.001, 0.2]
      max_recoverable_strain: 0.067
      # A_s at zero stress [degC]; range [-100, 300]
      austenite_start: 68.0
      # A_f at zero stress [degC]; range [-100, 300]
      austenite_finish: 78.0
      # M_s at zero stress [degC]; range [-100, 300]
      martensite_start: 52.0
      # M_f at zero stress [degC]; range [-100, 300]
      martensite_finish: 42.0
      # C_A: stress shift of A_s, A_f [Pa/degC]; range [100000, 1e+09]
      stress_influence_austenite: 10300000.0
      # C_M: stress shift of M_s, M_f [Pa/degC]; range [100000, 1e+09]
      stress_influence_martensite: 10300000.0
      # reversal rule: return_point retraces a minor loop without transformation; reset restarts the cosine through the reversal point (may ratchet); range one of return_point, reset
      minor_loops: "return_point"
    sensor:
      # standard deviation of angle noise (0.1 deg) [rad]; range [0, 0.1]
      angle_noise_std: 0.001745
      # noise random seed; range [0, 2.14748e+09]
      seed: 1
      # amplifier output limit [V]; range [0, 100], read-only
      max_voltage: 20.0
      # RK4 steps per sample period; range [1, 1000]
      substeps: 2
      # wire temperature cut-off: above it the amplifier gives 0 V until the wire has cooled by cutoff_hysteresis [degC]; range [30, 300], read-only
      max_temperature: 110.0
      # cooling needed to re-enable the amplifier [degC]; range [0, 50], read-only
      cutoff_hysteresis: 5.0
      # encoder resolution: the measured angle is rounded to a multiple of 2 pi / counts (after the noise); 0: no quantisation; range [0, 2.14748e+09]
      encoder_counts_per_turn: 0
      # amplifier DAC step: the applied voltage is rounded to a multiple of it; 0: ideal [V]; range [0, 5]
      dac_resolution: 0.0
      # the amplifier applies each command this many samples late; 0: at once [samples]; range [0, 100]
      transport_delay: 0
    # sample (and control) rate [Hz]; range [10, 100000]
    sample_rate: 1000.0
    node:
      # advance one sample only when the command for the last one has arrived, and publish /clock (all other nodes use_sim_time); range any
      lockstep: false
      # lockstep: wall time to wait for a command before counting a missed deadline and holding the last command [s]; range [0.001, 60]
      lockstep_timeout: 1.0
      # lockstep: wall time the first sample waits for its command before lockstep_timeout applies (the nodes may still be matching their endpoints; the sample reaches each reader when it matches) [s]; range [0.001, 600]
      lockstep_start_timeout: 10.0
      # lockstep: after a missed deadline, publish the same sample again this many times (a message lost while a node was still matching is recovered, and the run stays deterministic) before advancing with the last command; range [0, 1000]
      lockstep_resends: 3
      # start at once; false: wait for a call of the ~/start service (std_srvs/Trigger); range any
      autostart: true
      # stop advancing at this simulated time (0: never) [s]; range [0, 1e+06]
      stop_time: 0.0
      # real time: a command older than this is replaced by the simulator's safe command (arm: 0 V; plate: its fallback) [s]; range [0.001, 10]
      command_timeout: 0.02
    # joint name of the arm in JointState; range any
    joint_name: "arm"

/**/sma_ekf:
  ros__parameters:
    arm:
      # effective moment of inertia I_e [kg m^2]; range [1e-06, 1]
      inertia: 0.000853
      # torsional damping c [N m s/rad]; range [0, 10]
      damping: 0.01
      # M g L_c: gravity torque at theta = 0 [N m]; range [0, 10]
      gravity_torque: 0.0549
      # bias spring k_t [N m/rad]; range [0, 10]
      spring_stiffness: 0.025
      # bias spring torque at theta = 0, tau_s0 [N m]; range [-10, 10]
      spring_preload: 0.005
    transmission:
      # pulley radius r_p [m]; range [0.001, 0.5]
      pulley_radius: 0.02
      # transmission factor n (seed eq. 2); range [0.5, 4]
      wire_count: 1.0
      # wire diameter d [m]; range [1e-05, 0.002]
      wire_diameter: 0.00015
    wire:
      # wire length l0 [m]; range [0.01, 10]
      length: 0.5
      # wire density [kg/m^3]; range [1000, 20000]
      density: 6450.0
      # electrical resistance per metre [ohm/m]; range [0.1, 10000]
      resistance_per_length: 50.8
      # specific heat c_p [J/(kg degC)]; range [1, 10000]
      specific_heat: 837.4
      # convection coefficient h(T) = h0 + h2 T^2, constant part [W/(m^2 degC)]; range [1, 10000]
      h0: 120.0
      # convection coefficient, quadratic part [W/(m^2 degC^3)]; range [0, 1]
      h2: 0.0001
      # ambient temperature T_inf [degC]; range [-40, 60]
      ambient_temperature: 20.0
      # Young modulus of austenite D_A [Pa]; range [1e+09, 5e+11]
      modulus_austenite: 75000000000.0
      # Young modulus of martensite D_M [Pa]; range [1e+09, 5e+11]
      modulus_martensite: 28000000000.0
      # thermoelastic tensor Theta [Pa/degC]; range [0, 1e+08]
      thermal_coefficient: 550000.0
      # maximum recoverable strain eps_L; range [0.001, 0.2]
      max_recoverable_strain: 0.067
      # A_s at zero stress [degC]; range [-100, 300]
      austenite_start: 68.0
      # A_f at zero stress [degC]; range [-100, 300]
      austenite_finish: 78.0
      # M_s at zero stress [degC]; range [-100, 300]
      martensite_start: 52.0
      # M_f at zero stress [degC]; range [-100, 300]
      martensite_finish: 42.0
      # C_A: stress shift of A_s, A_f [Pa/degC]; range [100000, 1e+09]
      stress_influence_austenite: 10300000.0
      # C_M: stress shift of M_s, M_f [Pa/degC]; range [100000, 1e+09]
      stress_influence_martensite: 10300000.0
      # reversal rule: return_point retraces a minor loop without transformation; reset restarts the cosine through the reversal point (may ratchet); range one of return_point, reset
      minor_loops: "return_point"
    ekf:
      # assumed angle measurement noise (R = std^2) [rad]; range [1e-06, 0.1]
      angle_noise_std: 0.001745
      # process noise density on theta [rad^2/s]; range [0, 1]
      q_angle: 1.0e-08
      # process noise density on omega [rad^2/s^3]; range [0, 10000]
      q_velocity: 0.01
      # process noise density on sigma [Pa^2/s]; range [0, 1e+18]
      q_stress: 10000000000000.0
      # process noise density on T [degC^2/s]; range [0, 10000]
      q_temperature: 1.0
      # process noise density on xi [1/s]; range [0, 100]
      q_fraction: 1.0e-05
      # initial standard deviation of sigma [Pa]; range [0, 1e+09]
      initial_std_stress: 5000000.0
      # initial standard deviation of T [degC]; range [0, 100]
      initial_std_temperature: 2.0
      # initial standard deviation of xi; range [0, 1]
      initial_std_fraction: 0.001
      # process noise density on beta, the relative error of the convective loss [1/s]; range [0, 10]
      q_loss: 0.001
      # process noise density on delta, the offset of the ambient temperature [degC^2/s]; range [0, 100]
      q_ambient: 0.01
      # initial standard deviation of beta (the convective loss is h (1 + beta)); range [0, 2]
      initial_std_loss: 0.15
      # initial standard deviation of delta (the ambient temperature is ambient_temperature + delta); the wire starts at it [degC]; range [0, 30]
      initial_std_ambient: 0.0
      # the first transformation from fully martensitic measures T on the heating curve with this standard deviation (0: off) [degC]; range [0, 50]
      onset_std: 1.0
      # process noise density on xi before the first transformation once T-hat is past the heating curve's start (the filter predicts no transformation until it sees one) [1/s]; range [0, 100]
      onset_q_fraction: 0.0001
      # how far xi must fall below 1, unexplained by the model, to count as that first transformation; range [0.0001, 0.5]
      onset_fraction: 0.005
      # largest correction of T by one measurement (the whole correction is scaled down to it); 0: unbounded [degC]; range [0, 100]
      max_temperature_step: 0.2
      # innovation gate in standard deviations; range [1, 1000]
      gate_sigma: 6.0
      # after this many gated measurements in a row the filter re-acquires (covariance inflated by the innovation); range [0, 10000]
      gate_max_consecutive: 5
    governor:
      # fastest heating, in the estimator's heat balance, once T may have reached the heating curve (its estimate plus margin_std combined standard deviations) [degC/s]; range [1, 10000]
      rate: 38.0
      # before the first transformation: uncertainty of where the heating curve lies, beyond the estimate's own (ambient, transformation temperatures, stress influence) [degC]; range [0, 100]
      kinetics_std: 12.0
      # the same after the first transformation has located the curve [degC]; range [0, 100]
      calibrated_std: 2.0
      # margin in combined standard deviations before the heating curve; range [0, 10]
      margin_std: 2.0
      # while the arm holds its set-point, T is kept this far below the heating curve (no further transformation); 0: off [degC]; range [0, 50]
      hold_margin: 1.0
      # time in which the hold limit brings T back to hold_margin below the curve [s]; range [0.001, 10]
      hold_time: 0.05
    # amplifier limit: a wire_voltage command is clamped to [0, max_voltage] before the prediction, as the amplifier clamps it [V]; range [0, 100], read-only
    max_voltage: 20.0
    # real time, a measurement without effort: a command older than this is predicted as 0 V, as the amplifier (sma_arm_sim's node.command_timeout) applies it [s]; range [0.001, 10]
    command_timeout: 0.02
    loop:
      # wait for inputs with equal stamps before computing (deterministic with a lockstep simulator); range any
      lockstep: false
      # a measurement more than this after the previous one finds the estimate stale: the filter restarts instead of predicting through the gap (WARN diagnostic) [s]; range [0.001, 60]
      input_timeout: 1.0
      # real time: the rate of the node's per-sample input (the simulator's sample_rate); below 90 % of it the diagnostics WARN; 0: not checked [Hz]; range [0, 100000]
      expected_rate: 1000.0
      # an input stamped more than this ahead of this node's clock is refused (ERROR diagnostic and log line naming the offset): the clocks disagree, or the node is on sim time without /clock; ages are judged on arrival and need no synchronised clocks [s]; range [0.01, 1e+06]
      max_clock_offset: 5.0
      # joint name of the arm in JointState; range any
      joint_name: "arm"

/**/sma_sliding_mode:
  ros__parameters:
    arm:
      # effective moment of inertia I_e [kg m^2]; range [1e-06, 1]
      inertia: 0.000853
      # torsional damping c [N m s/rad]; range [0, 10]
      damping: 0.01
      # M g L_c: gravity torque at theta = 0 [N m]; range [0, 10]
      gravity_torque: 0.0549
      # bias spring k_t [N m/rad]; range [0, 10]
      spring_stiffness: 0.025
      # bias spring torque at theta = 0, tau_s0 [N m]; range [-10, 10]
      spring_preload: 0.005
    transmission:
      # pulley radius r_p [m]; range [0.001, 0.5]
      pulley_radius: 0.02
      # transmission factor n (seed eq. 2); range [0.5, 4]
      wire_count: 1.0
      # wire diameter d [m]; range [1e-05, 0.002]
      wire_diameter: 0.00015
    smc:
      # lambda in s = de/dt + lambda e [1/s]; range [0.01, 100]
      surface_slope: 4.0
      # K: discontinuity gain on the desired torque [N m]; range [0, 1]
      gain: 0.01
      # Phi: boundary-layer width of sat(s/Phi) [rad/s]; range [0.0001, 100]
      boundary_layer: 0.3
      # upper clamp of the stress set-point [Pa]; range [1e+06, 2e+09]
      max_stress: 400000000.0
      # the arm holds (the heating governor's hold limit applies too) while its estimate is at most this far below the set-point [rad]; range [0, 1]
      hold_error: 0.0017
      # the arm this far above the set-point gets the zero stress set-point (no heating: the wire can only lift it further); 0: off [rad]; range [0, 3]
      over_travel: 0.087
    # join each state estimate with sma_ekf's heating_limit and publish voltage_limit (the approach limit, and the hold limit while holding); false: neither; range any, read-only
    use_heating_limit: true
    loop:
      # wait for inputs with equal stamps before computing (deterministic with a lockstep simulator); range any
      lockstep: false
      # real time: no fresh input for this long (by arrival, on this node's clock) is stale: safe output and an ERROR diagnostic; an input that took this much longer to come than its stream's fastest is late and not acted on [s]; range [0.001, 10]
      input_timeout: 0.05
      # real time: the rate of the node's per-sample input (the simulator's sample_rate); below 90 % of it the diagnostics WARN; 0: not checked [Hz]; range [0, 100000]
      expected_rate: 1000.0
      # an input stamped more than this ahead of this node's clock is refused (ERROR diagnostic and log line naming the offset): the clocks disagree, or the node is on sim time without /clock; ages are judged on arrival and need no synchronised clocks [s]; range [0.01, 1e+06]
      max_clock_offset: 5.0
      # joint name of the arm in JointState; range any
      joint_name: "arm"

/**/sma_stress_pid:
  ros__parameters:
    pid:
      # proportional gain (output units per error unit); range [0, inf]
      kp: 5.0e-07
      # integral gain (output units per error unit and second) [1/s]; range [0, inf]
      ki: 2.0e-05
      # derivative gain on -measurement (output units per error unit/s) [s]; range [0, inf]
      kd: 0.0
      # time constant of the first-order low-pass on the derivative (0: none) [s]; range [0, inf]
      derivative_filter_tau: 0.005
      # back-calculation gain kb; 0 selects conditional integration [1/s]; range [0, inf]
      antiwindup_gain: 10.0
      # lower output limit (output units); range any
      out_min: 0.0
      # upper output limit (output units); range any
      out_max: 20.0
    # amplifier limit; the PID output must lie within [V]; range [0, 100], read-only
    max_voltage: 20.0
    # join each stress set-point with sma_sliding_mode's voltage_limit and cap the output by it; false: the PID alone; range any, read-only
    use_heating_limit: true
    loop:
      # wait for inputs with equal stamps before computing (deterministic with a lockstep simulator); range any
      lockstep: false
      # real time: no fresh input for this long (by arrival, on this node's clock) is stale: 0 V and an ERROR diagnostic; an input that took this much longer to come than its stream's fastest is late and not acted on [s]; range [0.001, 10]
      input_timeout: 0.05
      # real time: the rate of the node's per-sample input (the simulator's sample_rate); below 90 % of it the diagnostics WARN; 0: not checked [Hz]; range [0, 100000]
      expected_rate: 1000.0
      # an input stamped more than this ahead of this node's clock is refused (ERROR diagnostic and log line naming the offset): the clocks disagree, or the node is on sim time without /clock; ages are judged on arrival and need no synchronised clocks [s]; range [0.01, 1e+06]
      max_clock_offset: 5.0

/**/sma_position_pid:
  ros__parameters:
    pid:
      # proportional gain (output units per error unit); range [0, inf]
      kp: 20.0
      # integral gain (output units per error unit and second) [1/s]; range [0, inf]
      ki: 10.0
      # derivative gain on -measurement (output units per error unit/s) [s]; range [0, inf]
      kd: 4.0
      # time constant of the first-order low-pass on the derivative (0: none) [s]; range [0, inf]
      derivative_filter_tau: 0.02
      # back-calculation gain kb; 0 selects conditional integration [1/s]; range [0, inf]
      antiwindup_gain: 0.5
      # lower output limit (output units); range any
      out_min: 0.0
      # upper output limit (output units); range any
      out_max: 20.0
    # amplifier limit; the PID output must lie within [V]; range [0, 100], read-only
    max_voltage: 20.0
    loop:
      # wait for inputs with equal stamps before computing (deterministic with a lockstep simulator); range any
      lockstep: false
      # real time: no fresh input for this long (by arrival, on this node's clock) is stale: safe output and an ERROR diagnostic; an input that took this much longer to come than its stream's fastest is late and not acted on [s]; range [0.001, 10]
      input_timeout: 0.05
      # real time: the rate of the node's per-sample input (the simulator's sample_rate); below 90 % of it the diagnostics WARN; 0: not checked [Hz]; range [0, 100000]
      expected_rate: 1000.0
      # an input stamped more than this ahead of this node's clock is refused (ERROR diagnostic and log line naming the offset): the clocks disagree, or the node is on sim time without /clock; ages are judged on arrival and need no synchronised clocks [s]; range [0.01, 1e+06]
      max_clock_offset: 5.0
      # joint name of the arm in JointState; range any
      joint_name: "arm"

/**/sma_setpoint:
  ros__parameters:
    # step:DEG | steps:DEG1,DEG2@PERIOD_S | ramp:DEG0,DEG1@SLOPE_DEG_PER_S | sine:MEAN_DEG,AMP_DEG,OMEGA_RAD_PER_S; range any
    reference: "step:40"
    # publication rate in real time (lockstep: every /clock); the sliding mode uses the latest set-point [Hz]; range [1, 100000]
    rate: 100.0
    # largest angle the reference may reach [rad]; range [0.1, 3]
    max_angle: 1.5707963267948966
    # start the trajectory (t = 0) at once; false: at a call of ~/start (std_srvs/Trigger), so a real-time run starts it with the simulator; range any
    autostart: true
    loop:
      # publish one set-point per /clock tick, stamped with it (use_sim_time); range any
      lockstep: false
      # joint name of the arm in JointState; range any
      joint_name: "arm"

/**/sma_excitation:
  ros__parameters:
    # steps:V1,V2,...@PERIOD_S | ramp:V0,V1,...@SLOPE_V_PER_S | pulses:V_FIRST,V_LAST,V_STEP@ON_S,OFF_S | prbs:MEAN_V,AMP_V@BIT_S,DURATION_S[,SEED] | SPEC+SPEC; 0 V once it has ended; range any
    programme: "pulses:4,10.5,0.5@4,4"
    # amplifier limit; every programme level must lie within [V]; range [0, 100], read-only
    max_voltage: 20.0
    # safety stop (0 V) when the measured angle is below this [rad]; range [-3, 3]
    min_angle: -0.08726646259971647
    # safety stop (0 V) when the measured angle is above this; the heat stored in the wire lifts the arm further, so leave a margin to the mechanical limit [rad]; range [-3, 3]
    max_angle: 1.0471975511965976
    # after a stop the programme resumes once the arm is back below this angle (and the temperature below max_temperature - temperature_hysteresis) [rad]; range [-3, 3]
    resume_angle: 0.08726646259971647
    # safety stop (0 V) when temperature_estimate passes this (not checked without one) [degC]; range [0, 300]
    max_temperature: 105.0
    # cooling below max_temperature needed before the programme resumes [degC]; range [0, 100]
    temperature_hysteresis: 5.0
    # a stop holds 0 V for the rest of the programme instead of resuming; range any
    latch: false
    loop:
      # wait for inputs with equal stamps before computing (deterministic with a lockstep simulator); range any
      lockstep: false
      # real time: no fresh input for this long (by arrival, on this node's clock) is stale: safe output and an ERROR diagnostic; an input that took this much longer to come than its stream's fastest is late and not acted on [s]; range [0.001, 10]
      input_timeout: 0.05
      # real time: the rate of the node's per-sample input (the simulator's sample_rate); below 90 % of it the diagnostics WARN; 0: not checked [Hz]; range [0, 100000]
      expected_rate: 1000.0
      # an input stamped more than this ahead of this node's clock is refused (ERROR diagnostic and log line naming the offset): the clocks disagree, or the node is on sim time without /clock; ages are judged on arrival and need no synchronised clocks [s]; range [0.01, 1e+06]
      max_clock_offset: 5.0
      # joint name of the arm in JointState; range any
      joint_name: "arm"
