# The zhang2011 2-link leg on two CiA 402 servo drives (node ids 1, 2).
# Motor encoder 4096 increments per turn behind a 32:1 gear: 131072
# increments per joint turn, the simulated plant's encoder (2^17). A rated
# motor torque of 2 N m gives 0.064 N m of joint torque per mille; the
# URDF's 200 N m effort limit is 3125 per mille (0x6072).
bus: virtual
master_node_id: 127
heartbeat:
  master_period_ms: 10
  drive_period_ms: 10
  drive_timeout_ms: 100    # the drives quick-stop 100 ms after the master's last heartbeat
  master_timeout_ms: 100
sdo_timeout_s: 0.5
drives:
  - joint: hip_flexion
    node_id: 1
    eds: cia402_servo.eds
    encoder_counts_per_rev: 4096
    gear_ratio: 32
    rated_torque_mnm: 2000
    direction: 1
    offset_counts: 0
  - joint: knee_flexion
    node_id: 2
    eds: cia402_servo.eds
    encoder_counts_per_rev: 4096
    gear_ratio: 32
    rated_torque_mnm: 2000
    direction: -1
    offset_counts: 0
