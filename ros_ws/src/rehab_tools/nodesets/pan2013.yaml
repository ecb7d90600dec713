# pan2013: horizontal shoulder flexion/extension between -0.45 and 0.45 rad,
# 18.1 s, on the Barrett WAM's joint 3 (reduced model with the subject's arm
# on its support, rehab_hw_sim/core/pan2013_arm.py), under the paper's PID
# (eq. 5: Kp 300, Ki 0.5, Kd 1.5) fed by position-based impedance (eq. 4),
# with the PSTIL evaluator (eqs. 1-2, Table 1) and the interpolator's method
# set by `interpolator.method` (lspb, linear, pulse_linear, dynamic).
# The small-disturbance session; `--set plant.disturbance_scale=2.5` is the
# large one (the `pan2013` block at the end; `rehab repro pan2013` runs both
# for every method). The impedance, the chi scales and the rho thresholds
# were fixed once on calibration seed 1000 (docs/pan2013.md) and not changed.
name: pan2013
description: pan2013 WAM J3 shoulder flexion/extension +-0.45 rad 18.1 s, PID + admittance, PSTIL, small disturbances
duration_s: 18.1
nodes:
  plant:
    package: rehab_hw_sim
    executable: plant
    parameters:
      robot: pan2013_wam_j3
      initial_positions: [-0.45]
      effort_limits: [50.0]           # the URDF's (for one joint, [0] would mean 0 N m)
      velocity_limits: [3.0]
      mass_scale: 1.0
      coriolis_scale: 1.0
      gravity_scale: 1.0
      viscous_friction: 0.91          # WAM J3 drive 0.41 + relaxed shoulder 0.5 [N m s/rad]
      patient_share: 0.0              # passive exercise: only the disturbances
      encoder_resolution_rad: 9.587379924285257e-06   # 655360 counts / rev (libbarrett)
      force_sensor: contact
      pedal_frame: handle
      wrench_sensor: handle
      pedal_noise_std_n: 0.2
      contact_mass_kg: 1.65           # forearm + hand resting on the support
      # twitch pulses in sweep 1, a tremor burst in sweep 2, a push against
      # the motion in sweep 3 (kind start_s duration_s size_nm)
      disturbances: "twitch 3.0 1.0 2.0; tremor 6.0 1.5 1.0; push 10.5 2.0 2.0"
      disturbance_scale: 1.0
      seed: 1
      # A late message on a loaded 2-core machine must not make the plant step
      # with its hold torque: the graph runs are compared with the in-process
      # runs to round-off (a real timeout still ends in the hold).
      lockstep_timeout_s: 5.0
      wait_subscribers: 5             # controller, interpolator, evaluator, recorder, robot_state
  controller:
    package: rehab_control
    executable: controller
    parameters:
      law: admittance_pid
      kp: [300.0]
      ki: [0.5]
      kv: [1.5]
      impedance_mass: [0.58899]
      impedance_damping: [26.5287]
      impedance_stiffness: [298.718]
      compensate_voluntary: false
      wrench_topic: /rehab/wrench/handle
      sensor_frame: handle
      wait_subscribers: 2             # plant, recorder
  interpolator:
    package: rehab_control
    executable: interpolator
    parameters:
      source: plan
      method: lspb
      plan_id: pan2013_shoulder
      # two flexion/extension cycles in 18.1 s, starting and ending at rest
      plan_positions: [-0.45, 0.45, -0.45, 0.45, -0.45]
      plan_times_s: [0.0, 4.525, 9.05, 13.575, 18.1]
      plan_blend_time_s: 0.5
      dwell_s: 0.5
      method_switch_s: 0.5
      pstil_timeout_s: 5.0            # (as the plant's lockstep timeout)
      wait_subscribers: 3             # controller, evaluator, recorder (the plant reads no reference here)
  pstil_evaluator:
    package: rehab_control
    executable: pstil_evaluator
    parameters:
      window: 10
      k_p: 0.3
      k_v: 10.0
      chi_p_scale: 549.42
      chi_v_scale: 35.436
      rho_small: 0.2
      rho_large: 0.4
      rho_hysteresis: 0.02
      wait_subscribers: 2             # interpolator, recorder
  robot_state:
    package: rehab_hw_sim
    executable: robot_state_broadcaster
    parameters:
      wait_subscribers: 1      # recorder (/tf at 20 Hz of stamp time, /tf_static once)
  recorder:
    package: rehab_bag
    executable: recorder
    parameters:
      topics: [/joint_states, /rehab/command, /rehab/reference, /rehab/wrench/handle, /rehab/patient/effort,
               /rehab/pstil, /rehab/mode, /rehab/plan, /rehab/safety, /diagnostics, /robot_description, /clock,
               /tf, /tf_static]

# The loop in one process (direct in-process delivery; rehab up --distributed: one per node).
processes:
  loop: [recorder, plant, controller, interpolator, pstil_evaluator, robot_state]

# Read by `rehab repro pan2013` (the node-set loader ignores it).
pan2013:
  methods: [linear, pulse_linear, lspb, dynamic]
  sessions:
    small: [plant.disturbance_scale=1.0]
    large: [plant.disturbance_scale=2.5]
  segment_tail_s: 0.5        # a disturbed segment = each episode + this much recovery
  calibration_seed: 1000     # never among the reported seeds (1..N)
