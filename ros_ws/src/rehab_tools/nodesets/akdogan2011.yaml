# Physiotherobot (akdogan2011): the hmi's rule engine drives an exercise on the simulated robot.
# `rehab session start` fills in the patient's URDF (limb from Winter's table), the start pose, the
# simulated patient's scenario, the controller's force sensor and the hmi's patient and exercise.
# The hmi is the reference source (the impedance modes' reference follows the limb), so there is no
# interpolator in this set. The plant has no model error (scales 1) and the mechanism's friction of the
# rules (0.5 N m s/rad, compensated by the laws).
name: akdogan2011
description: Physiotherobot + the hmi's exercise modes (passive, isometric, isotonic, ...), thigh and calf sensors
duration_s: 20.0
nodes:
  plant:
    package: rehab_hw_sim
    executable: plant
    parameters:
      robot: physiotherobot
      initial_positions: [0.03490658503988659, 0.6981317007977318, 0.3490658503988659]
      mass_scale: 1.0
      coriolis_scale: 1.0
      gravity_scale: 1.0
      viscous_friction: 0.5
      patient_share: 1.0       # enables the limb scenario's patient torque (it has its own intent)
      pedal_frame: ""
      wait_subscribers: 4      # controller, hmi, recorder, robot_state
  controller:
    package: rehab_control
    executable: controller
    parameters:
      law: pid_gravity
      kp: [2000.0]
      ki: [200.0]
      kv: [60.0]
      compensate_voluntary: false
      wrench_topic: /rehab/wrench/calf
      sensor_frame: calf_sensor
      wait_subscribers: 2      # plant, recorder
  hmi:
    package: rehab_hmi
    executable: hmi
    parameters:
      wait_subscribers: 3      # controller, plant, recorder
  robot_state:
    package: rehab_hw_sim
    executable: robot_state_broadcaster
    parameters:
      wait_subscribers: 1      # recorder (/tf at 20 Hz of stamp time, /tf_static once)
  recorder:
    package: rehab_bag
    executable: recorder
    parameters:
      topics: [/joint_states, /rehab/command, /rehab/reference, /rehab/wrench/thigh, /rehab/wrench/calf,
               /rehab/patient/effort, /rehab/mode, /rehab/plan, /rehab/safety, /diagnostics,
               /robot_description, /clock, /tf, /tf_static]
