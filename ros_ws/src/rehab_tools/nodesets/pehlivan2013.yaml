# pehlivan2013: the RiceWrist's flexion/extension axis tracking a 0.95 Hz,
# 0.3 rad sinusoid for 9 s under Slotine-Li adaptive control with an RBF
# model of the patient; the relaxed hand is a 1 kg load at the handle that
# the controller's model does not know (the plant adds it as a payload).
# The gains were tuned once, on this nominal case, for the paper's 0.6 deg
# (README: "pehlivan2013"); `rehab repro pehlivan2013` compares PD with the
# same feedback gains (Kp = K_D Lambda, Kd = K_D) and with three times them,
# and changes the load to 0.5 and 2 kg without re-tuning.
name: pehlivan2013
description: pehlivan2013 wrist flexion/extension, 0.95 Hz 0.3 rad sinusoid, Slotine-Li + RBF, 1 kg hand
duration_s: 9.0
nodes:
  plant:
    package: rehab_hw_sim
    executable: plant
    parameters:
      robot: pehlivan2013_wrist
      initial_positions: [0.0]
      mass_scale: 1.0
      coriolis_scale: 1.0
      gravity_scale: 1.0
      viscous_friction: 0.02
      patient_share: 0.0
      pedal_frame: ""
      payload_frame: hand_load
      payload_kg: 1.0
      wait_subscribers: 4      # controller, interpolator, recorder, robot_state
  controller:
    package: rehab_control
    executable: controller
    parameters:
      law: slotine_li_rbf
      compensate_voluntary: false
      wrench_topic: ""
      sensor_frame: ""
      sl_lambda: [10.0]
      sl_kd: [0.1]
      sl_gamma_a: 0.05
      sl_gamma_v: 0.05
      sl_gamma_rbf: 0.5
      sl_rbf_count: 80
      sl_rbf_sigma: 0.03
      sl_rbf_min: [-0.4]
      sl_rbf_max: [0.4]
      wait_subscribers: 2      # plant, recorder
  interpolator:
    package: rehab_control
    executable: interpolator
    parameters:
      source: sine
      sine_amplitude_rad: 0.3
      sine_frequency_hz: 0.95
      end_frame: hand_load
      max_velocity: [1.9373]   # pehlivan2013 Fig. 3: ~111 deg/s ceiling (eq. 11)
      wait_subscribers: 2      # controller, recorder (the plant reads the reference only for a patient model)
  robot_state:
    package: rehab_hw_sim
    executable: robot_state_broadcaster
    parameters:
      wait_subscribers: 1      # recorder (/tf at 20 Hz of stamp time, /tf_static once)
  recorder:
    package: rehab_bag
    executable: recorder
    parameters: {}
# The loop in one process (direct in-process delivery; rehab up --distributed: one per node).
processes:
  loop: [recorder, plant, controller, interpolator, robot_state]
