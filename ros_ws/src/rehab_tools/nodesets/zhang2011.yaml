# The default node set: the zhang2011 2-link leg tracking its 4 s foot circle
# under computed torque with RBF compensation (eqs. 14-20) on the nominal
# model, against the "real" plant (M, V, G 20 % low, viscous friction 1.2)
# with the patient supplying 20 % of the torque, estimated from the pedal and
# left out of the command. `--set law=computed_torque` is eq. 8 without RBF.
name: zhang2011
description: zhang2011 2-link leg, 4 s foot circle, computed torque + RBF, patient 20 %
duration_s: 15.0
nodes:
  plant:
    package: rehab_hw_sim
    executable: plant
    parameters:
      robot: zhang2011_leg
      # IK of the circle's start point (0.73, 0): the leg starts on the path.
      initial_positions: [0.4894678648443908, -0.991974178964503]
      wait_subscribers: 4      # controller, interpolator, recorder, robot_state
  controller:
    package: rehab_control
    executable: controller
    parameters:
      law: computed_torque_rbf
      kp: [16.0]
      kv: [8.0]
      compensate_voluntary: true
      wait_subscribers: 2      # plant, recorder
  interpolator:
    package: rehab_control
    executable: interpolator
    parameters:
      source: circle
      wait_subscribers: 3      # controller, plant, recorder
  robot_state:
    package: rehab_hw_sim
    executable: robot_state_broadcaster
    parameters:
      wait_subscribers: 1      # recorder (/tf at 20 Hz of stamp time, /tf_static once)
  recorder:
    package: rehab_bag
    executable: recorder
    parameters: {}
# The loop's nodes share one process (a container): each period runs
# plant -> controller -> plant without a DDS hop; every topic is still
# published for the recorder. `rehab up --distributed` runs one per node.
processes:
  loop: [recorder, plant, controller, interpolator, robot_state]
