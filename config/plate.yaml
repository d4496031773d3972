# Parameters of the levitated flexible steel plate, one section per node.
#
# Regenerate with `python -m sma_levitation_ros.levitation.config > config/plate.yaml`.
# Sections are keyed /**/NODE so they apply in any namespace. SI units and radians.
# Each entry states unit and range; values outside the range are refused with a reason,
# unknown keys are reported by name. The controllers (plate_modal_lqr, plate_one_dof)
# carry their own copy of the five-mode design model (plate, units, magnet): by default
# equal to plate_sim's. A bare key (`--set magnet.tilt=0.1222`) changes the plant and
# every copy. plate_sim.model selects the simulated plate: 'shell' (default; a von
# Karman plate whose bend stiffens it, docs/plate_shell.md), 'kirchhoff' (the same modes,
# a linear plate) or 'five-mode' (the controllers' model).
#
# Derived from these values (levitation.modal, .model, .shell), not stored:
# - plate mass 1.017 kg, D = E h^3 / 12(1 - nu^2) = 0.371 N m; five-mode free
#   modes 0, 0, 0, 1.97 Hz (twist X2 Y2), 4.14 Hz (first bending X1 Y3).
# - five-mode, flat: corner F0 = 1.585 N, centre 3.640 N (I0 = 0.758 A);
#   k = 1.59e-04 N m^2/A^2, L0 = 63 mH, L_eff = 93 mH; open-loop unstable
#   poles 44.5 .. 56.2 1/s.
# - magnet.tilt bends the five-mode plate so its slope at the outer units matches the
#   faces; the centre unit's share falls (1.52 N at 5 deg, 0.66 N at 7 deg) and
#   reaches zero at the natural deflection angle 8.53 deg; past it there is no
#   equilibrium.
# - shell plate (16 x 16 functions), held at the five-mode plate's unit
#   heights: flat corner F0 = 1.810 N, centre 2.739 N; at 7 deg
#   2.270 / 0.968 N, 16 modes up to 30 Hz; the first x-bending
#   mode (X3 Y1) 2.23 Hz in the flat linear plate, 9.72 Hz in the shell plate
#   bent 7 deg.
#
# Choices for the assumed values:
# - sample_rate 1 kHz (Ts = 1 ms, inside the seed's 0.1..1 ms): the closed-loop modes
#   (< 75 Hz, besides the modal LQR observer's near 500 Hz) get > 13 samples per period,
#   L_eff/R = 9.3 ms gets
#   9; lqrd accounts for the hold exactly. The core engine is compiled
#   (levitation/kernels.py); the rate is not chosen for speed (./dev bench --only core).
# - model.max_frequency 30 Hz: the loops' band. The bent plate's modes above it are
#   not simulated; with them, at 0.005 modal damping, the controllers (designed on
#   five modes) destabilise a mode between 56 and 174 Hz: the 1-DOF loop with modes up to
#   40 Hz at 7 deg, the modal LQR with modes up to 60 Hz at 5 deg (README "Plate
#   (measured)").
# - plate_one_dof: lqr.q = 5e6, q_s = 1e3 (1e5..1e7 keeps the first elastic mode inside
#   the bandwidth; with q_s = 1e4 the 1-DOF loop is unstable at 8.5 deg on the shell plant).
# - plate_modal_lqr: lqr.q = 7e7, q_s = 2e5; observer.force_std = 5 N,
#   gap_std = 3e-06 m, voltage_std = 1 V.
#   The design model knows five of the shell plate's modes; the large force noise stands
#   for the others' forces, so the observer trusts the gaps more than its model, and the
#   heavy velocity weight damps what it cannot model. The gap and voltage noise, above the
#   sensors' and the amplifiers', slow the observer so that it follows a command the
#   amplifiers held because it came late (real time): with 5 % of the
#   commands held, the flat shell plate's std at sensor 1 is 8.4 um against
#   3.0 um (closed_loop.linear_held_gap_std; 49 um with the
#   sensors' noise levels).
#   With the 1-DOF's weights and noise levels the modal LQR's linear loop on the shell
#   plant is unstable near 0.25 and 4.7..5 deg; with these it is stable at every tilt
#   0..8.5 deg (modes up to 30 and 40 Hz) and below the 1-DOF's at every tilt
#   (`modal_lqr_design` in figures.json sweeps q, q_s and the force noise).
# - both: `sma-levitation figures plate` sweeps q = 1e5..1e7,
#   q_s = 1e2..1e4 on the five-mode model (elastic_mode in figures.json): no weight of the
#   grid gives the 1-DOF loop a resonance on the flat plate. Flat, each unit's static
#   share of the weight (0.162 / 0.371 kg, corner / centre) is close to the
#   mass it drives (0.173 / 0.411 kg), so the lumped models are nearly right;
#   bent 7 deg, the centre unit is designed for 0.067 kg and drives
#   0.411 kg, and the 1-DOF loop resonates.
# - disturbance: 0.2 N white force at the plate centre, held per sample
#   (2.0 % of the weight per sample). A coloured force would not make a
#   flat-plate resonance: the pole is the loop's, and for one force input the 1-DOF /
#   modal LQR ratio at each frequency is the same.

/**/plate_sim:
  ros__parameters:
    plate:
      # plate length a along x (seed: 800 mm) [m]; range [0.05, 10]
      length_x: 0.8
      # plate width b along y (seed: 600 mm) [m]; range [0.05, 10]
      length_y: 0.6
      # plate thickness h (seed: 0.27 mm) [m]; range [1e-05, 0.01]
      thickness: 0.00027
      # Young modulus E (seed Table 1) [Pa]; range [1e+09, 1e+12]
      youngs_modulus: 206000000000.0
      # Poisson ratio nu (seed Table 1); range [0, 0.5)
      poisson_ratio: 0.3
      # density rho (seed Table 1) [kg/m^3]; range [100, 30000]
      density: 7850.0
      # gravitational acceleration g [m/s^2]; range [9.7, 9.9]
      gravity: 9.81
      # internal damping as a ratio of the free elastic modes (assumed 0.5 %); rigid modes are undamped; range [0, 1]
      modal_damping: 0.005
    model:
      # 'shell': the bent plate as a von Karman plate (bending couples to stretching, so a bend stiffens it) with modes_x x modes_y beam functions; 'kirchhoff': the same basis as a linear plate (no membrane field); 'five-mode': the seed's five modes (the controllers' design model); range one of shell, kirchhoff, five-mode
      kind: "shell"
      # beam functions along x (1, 2 rigid, then free-free bending), shell and kirchhoff; range [2, 24]
      modes_x: 16
      # beam functions along y (1, 2 rigid, then free-free bending), shell and kirchhoff; range [3, 24]
      modes_y: 16
      # bent free-plate modes up to this frequency are simulated (shell and kirchhoff; with the shipped weights modes up to 40 Hz destabilise the 1-DOF loop, up to 60 Hz the modal LQR) [Hz]; range [1, 500]
      max_frequency: 30.0
    units:
      # unit 1 x (155 mm) [m]; range [0, 10]
      x1: 0.155
      # unit 1 y (85 mm) [m]; range [0, 10]
      y1: 0.085
      # unit 2 x (645 mm) [m]; range [0, 10]
      x2: 0.645
      # unit 2 y (85 mm) [m]; range [0, 10]
      y2: 0.085
      # unit 3 x (155 mm) [m]; range [0, 10]
      x3: 0.155
      # unit 3 y (515 mm) [m]; range [0, 10]
      y3: 0.515
      # unit 4 x (645 mm) [m]; range [0, 10]
      x4: 0.645
      # unit 4 y (515 mm) [m]; range [0, 10]
      y4: 0.515
      # unit 5 x (400 mm) [m]; range [0, 10]
      x5: 0.4
      # unit 5 y (300 mm) [m]; range [0, 10]
      y5: 0.3
    magnet:
      # equilibrium gap Z0 of every unit (assumed) [m]; range [0.0001, 0.05]
      nominal_gap: 0.005
      # equilibrium current I0 of the corner units on the flat plate (assumed); fixes the magnet constant k = F0 Z0^2 / I0^2 shared by all units [A]; range [0.01, 20]
      corner_current: 0.5
      # coil resistance R of one unit (assumed) [ohm]; range [0.1, 1000]
      resistance: 10.0
      # leakage inductance L_leak (assumed) [H]; range [0, 10]
      leakage_inductance: 0.03
      # tilt theta of the outer units 1-4 towards the plate centre in the y-z plane (seed Fig. 4: 0, 5, 7, 10 deg); the plate is bent to match it [rad]; range [0, 0.174533]
      tilt: 0.0
    amplifier:
      # bipolar limit of the total coil voltage R I0 + v (assumed) [V]; range [0, 200], read-only
      max_voltage: 24.0
    limits:
      # gap at which the plate touches the magnet cover (assumed 0.5 mm); the force law is never evaluated below it [m]; range (0, 0.05]
      min_gap: 0.0005
      # gap beyond which the plate has fallen off [m]; range [0.0001, 0.5]
      max_gap: 0.015
    sensor:
      # standard deviation of gap noise (assumed) [m]; range [0, 0.001]
      gap_noise_std: 1.0e-06
      # standard deviation of current noise (assumed) [A]; range [0, 1]
      current_noise_std: 0.001
      # noise random seed; range [0, 2.14748e+09]
      seed: 2
      # RK4 steps per sample period; range [1, 1000]
      substeps: 2
    disturbance:
      # standard deviation of the force, a new Gaussian value each sample (assumed) [N]; range [0, 10]
      force_std: 0.2
      # x of the point of application [m]; range [0, 10]
      x: 0.4
      # y of the point of application [m]; range [0, 10]
      y: 0.3
      # disturbance random seed; range [0, 2.14748e+09]
      seed: 3
    # sample (and control) rate: 1 kHz resolves the closed-loop modes (< 75 Hz) with > 13 samples and the coil time constant with 9 [Hz]; range [1000, 10000]
    sample_rate: 1000.0
    # real time: the amplifiers' behaviour while the command is stale: 'one-dof' holds the plate with a local 1-DOF loop per unit on its own gap and current (the baseline design, default weights) until commands return; 'bias' applies the bias currents only (the plate is unstable and touches down within about 0.1 s); range one of one-dof, bias
    fallback: "one-dof"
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

/**/plate_modal_lqr:
  ros__parameters:
    plate:
      # plate length a along x (seed: 800 mm) [m]; range [0.05, 10]
      length_x: 0.8
      # plate width b along y (seed: 600 mm) [m]; range [0.05, 10]
      length_y: 0.6
      # plate thickness h (seed: 0.27 mm) [m]; range [1e-05, 0.01]
      thickness: 0.00027
      # Young modulus E (seed Table 1) [Pa]; range [1e+09, 1e+12]
      youngs_modulus: 206000000000.0
      # Poisson ratio nu (seed Table 1); range [0, 0.5)
      poisson_ratio: 0.3
      # density rho (seed Table 1) [kg/m^3]; range [100, 30000]
      density: 7850.0
      # gravitational acceleration g [m/s^2]; range [9.7, 9.9]
      gravity: 9.81
      # internal damping as a ratio of the free elastic modes (assumed 0.5 %); rigid modes are undamped; range [0, 1]
      modal_damping: 0.005
    units:
      # unit 1 x (155 mm) [m]; range [0, 10]
      x1: 0.155
      # unit 1 y (85 mm) [m]; range [0, 10]
      y1: 0.085
      # unit 2 x (645 mm) [m]; range [0, 10]
      x2: 0.645
      # unit 2 y (85 mm) [m]; range [0, 10]
      y2: 0.085
      # unit 3 x (155 mm) [m]; range [0, 10]
      x3: 0.155
      # unit 3 y (515 mm) [m]; range [0, 10]
      y3: 0.515
      # unit 4 x (645 mm) [m]; range [0, 10]
      x4: 0.645
      # unit 4 y (515 mm) [m]; range [0, 10]
      y4: 0.515
      # unit 5 x (400 mm) [m]; range [0, 10]
      x5: 0.4
      # unit 5 y (300 mm) [m]; range [0, 10]
      y5: 0.3
    magnet:
      # equilibrium gap Z0 of every unit (assumed) [m]; range [0.0001, 0.05]
      nominal_gap: 0.005
      # equilibrium current I0 of the corner units on the flat plate (assumed); fixes the magnet constant k = F0 Z0^2 / I0^2 shared by all units [A]; range [0.01, 20]
      corner_current: 0.5
      # coil resistance R of one unit (assumed) [ohm]; range [0.1, 1000]
      resistance: 10.0
      # leakage inductance L_leak (assumed) [H]; range [0, 10]
      leakage_inductance: 0.03
      # tilt theta of the outer units 1-4 towards the plate centre in the y-z plane (seed Fig. 4: 0, 5, 7, 10 deg); the plate is bent to match it [rad]; range [0, 0.174533]
      tilt: 0.0
    lqr:
      # weight on displacements (assumed; the two controllers ship different weights, the header of config/plate.yaml says why) [1/m^2]; range [0, 1e+12]
      q: 70000000.0
      # weight on velocities (assumed) [s^2/m^2]; range [0, 1e+09]
      q_s: 200000.0
      # weight on dynamic coil currents (assumed) [1/A^2]; range [0, 1e+09]
      q_i: 1.0
      # weight on dynamic coil voltages (assumed) [1/V^2]; range (0, 1e+09]
      r: 1.0
    observer:
      # assumed force noise per unit and sample [N]; range [0, 100]
      force_std: 5.0
      # assumed coil voltage noise per sample [V]; range [0, 100]
      voltage_std: 1.0
      # assumed gap measurement noise [m]; range [1e-09, 0.01]
      gap_std: 3.0e-06
      # assumed current measurement noise [A]; range [1e-09, 10]
      current_std: 0.001
    # design sample rate 1/Ts (equal to the plant's) [Hz]; range [1000, 10000]
    sample_rate: 1000.0
    # amplifier limit of the total coil voltage [V]; range [0, 200], read-only
    max_voltage: 24.0
    loop:
      # wait for the sample of every sensor before computing (deterministic with a lockstep simulator); range any
      lockstep: false
      # real time: while no fresh gap input has arrived for this long (by this node's clock) the node stops commanding (the amplifiers' command timeout takes over, plate_sim: its fallback) and raises an ERROR diagnostic; a sample that took this much longer to come than its stream's fastest is late and not computed; lockstep: a jump of the sample stamps by more than this restarts the estimator [s]; range [0.0001, 10]
      input_timeout: 0.01
      # an input stamped more than this ahead of this node's clock is refused (ERROR diagnostic and log line naming the offset): the clocks disagree, or the node is on sim time without /clock; ages are judged on arrival and need no synchronised clocks [s]; range [0.01, 1e+06]
      max_clock_offset: 5.0

/**/plate_one_dof:
  ros__parameters:
    plate:
      # plate length a along x (seed: 800 mm) [m]; range [0.05, 10]
      length_x: 0.8
      # plate width b along y (seed: 600 mm) [m]; range [0.05, 10]
      length_y: 0.6
      # plate thickness h (seed: 0.27 mm) [m]; range [1e-05, 0.01]
      thickness: 0.00027
      # Young modulus E (seed Table 1) [Pa]; range [1e+09, 1e+12]
      youngs_modulus: 206000000000.0
      # Poisson ratio nu (seed Table 1); range [0, 0.5)
      poisson_ratio: 0.3
      # density rho (seed Table 1) [kg/m^3]; range [100, 30000]
      density: 7850.0
      # gravitational acceleration g [m/s^2]; range [9.7, 9.9]
      gravity: 9.81
    units:
      # unit 1 x (155 mm) [m]; range [0, 10]
      x1: 0.155
      # unit 1 y (85 mm) [m]; range [0, 10]
      y1: 0.085
      # unit 2 x (645 mm) [m]; range [0, 10]
      x2: 0.645
      # unit 2 y (85 mm) [m]; range [0, 10]
      y2: 0.085
      # unit 3 x (155 mm) [m]; range [0, 10]
      x3: 0.155
      # unit 3 y (515 mm) [m]; range [0, 10]
      y3: 0.515
      # unit 4 x (645 mm) [m]; range [0, 10]
      x4: 0.645
      # unit 4 y (515 mm) [m]; range [0, 10]
      y4: 0.515
      # unit 5 x (400 mm) [m]; range [0, 10]
      x5: 0.4
      # unit 5 y (300 mm) [m]; range [0, 10]
      y5: 0.3
    magnet:
      # equilibrium gap Z0 of every unit (assumed) [m]; range [0.0001, 0.05]
      nominal_gap: 0.005
      # equilibrium current I0 of the corner units on the flat plate (assumed); fixes the magnet constant k = F0 Z0^2 / I0^2 shared by all units [A]; range [0.01, 20]
      corner_current: 0.5
      # coil resistance R of one unit (assumed) [ohm]; range [0.1, 1000]
      resistance: 10.0
      # leakage inductance L_leak (assumed) [H]; range [0, 10]
      leakage_inductance: 0.03
      # tilt theta of the outer units 1-4 towards the plate centre in the y-z plane (seed Fig. 4: 0, 5, 7, 10 deg); the plate is bent to match it [rad]; range [0, 0.174533]
      tilt: 0.0
    lqr:
      # weight on displacements (assumed; the two controllers ship different weights, the header of config/plate.yaml says why) [1/m^2]; range [0, 1e+12]
      q: 5000000.0
      # weight on velocities (assumed) [s^2/m^2]; range [0, 1e+09]
      q_s: 1000.0
      # weight on dynamic coil currents (assumed) [1/A^2]; range [0, 1e+09]
      q_i: 1.0
      # weight on dynamic coil voltages (assumed) [1/V^2]; range (0, 1e+09]
      r: 1.0
    observer:
      # assumed force noise per unit and sample [N]; range [0, 100]
      force_std: 0.2
      # assumed coil voltage noise per sample [V]; range [0, 100]
      voltage_std: 0.01
      # assumed gap measurement noise [m]; range [1e-09, 0.01]
      gap_std: 1.0e-06
      # assumed current measurement noise [A]; range [1e-09, 10]
      current_std: 0.001
    # design sample rate 1/Ts (equal to the plant's) [Hz]; range [1000, 10000]
    sample_rate: 1000.0
    # amplifier limit of the total coil voltage [V]; range [0, 200], read-only
    max_voltage: 24.0
    loop:
      # wait for the sample of every sensor before computing (deterministic with a lockstep simulator); range any
      lockstep: false
      # real time: while no fresh gap input has arrived for this long (by this node's clock) the node stops commanding (the amplifiers' command timeout takes over, plate_sim: its fallback) and raises an ERROR diagnostic; a sample that took this much longer to come than its stream's fastest is late and not computed; lockstep: a jump of the sample stamps by more than this restarts the estimator [s]; range [0.0001, 10]
      input_timeout: 0.01
      # an input stamped more than this ahead of this node's clock is refused (ERROR diagnostic and log line naming the offset): the clocks disagree, or the node is on sim time without /clock; ages are judged on arrival and need no synchronised clocks [s]; range [0.01, 1e+06]
      max_clock_offset: 5.0
