"""The plant's parameters: one table, declared up front (``rehab params plant``)."""
from __future__ import annotations

from rehab_contracts.common_params import RATE_HZ, wait_subscribers
from rehab_contracts.loop_manager import PUBLISH_RATE
from rehab_contracts.params import Param, params_of
from rehab_contracts.topics import JOINT_STATES, PEDAL_SENSOR
from rehab_hw_sim.core.simulation import PlantConfig

P = Param
PARAMETERS: list[Param] = [
    P("hardware", "sim", "the hardware component: sim (the simulated robot + patient) or a driver's "
      "'package.module:Class' (rehab_contracts.hardware_interface; docs/hardware.md)"),
    P("hardware_config", "", "a driver's YAML configuration file (its from_config gets the mapping); "
      "ignored by sim"),
    P("hardware_bus", "", "a driver's bus, overriding its configuration's 'bus' (e.g. socketcan:can0, "
      "loopback:PORT); empty = the configuration's; ignored by sim"),
    P("robot", "zhang2011_leg", "built-in robot name (urdf/<robot>.urdf of rehab_hw_sim) or a URDF file path"),
    P("mode", "lockstep", "lockstep: step when the command arrives; realtime: step on the wall clock",
      choices=("lockstep", "realtime")),
    RATE_HZ,
    P("duration_s", 0.0, "stop stepping after this much simulated time [s]; 0 = run until stopped", 0.0, 1e6),
    P("exit_when_finished", True, "the process exits when duration_s is reached"),
    P("wrench_sensor", PEDAL_SENSOR, "sensor name: the wrench goes to /rehab/wrench/<name>"),
    P("initial_positions", [0.0], "initial joint positions [rad]; [] or one 0 = all zero"),
    P("effort_limits", [0.0], "torque saturation per joint [N m]; [0] = the URDF's effort limits"),
    P("velocity_limits", [0.0], "overspeed limit per joint [rad/s]; [0] = the URDF's velocity limits"),
    P("lockstep_timeout_s", 5.0, "lockstep: wall time a live commander may stay silent before the plant steps "
      "with its hold torque (counted; a dead commander is detected from the graph at once)", 0.001, 600.0),
    P("reset_ramp_s", 0.5, "after a reset, the torque moves from the hold torque to the commander's over this "
      "long (bumpless re-entry) [s]", 0.0, 10.0),
    wait_subscribers("step 0 (both modes)", JOINT_STATES),
    P("start_timeout_s", 30.0, "lockstep: start anyway (with an ERROR) after this long waiting for the graph; "
      "also how long step 0 waits for its command", 0.001, 600.0),
    P("start_grace_s", 0.3, "wall time between the graph being ready and step 0 (discovery settles)", 0.0, 10.0),
    P("clock_every", 10, "publish /clock every N steps (nodes are driven by message stamps, /clock serves "
      "their timers and logs)", 1, 1000),
    P("safety_every", 100, "publish /rehab/safety every N steps (and on every change)", 1, 100000),
    P("limb_scenario", "", "akdogan2011: YAML file of the limb's scenario (simulated patient, therapist's hand, "
      "thigh and calf sensors: rehab_hw_sim.core.limb_interaction); publishes /rehab/wrench/thigh and "
      "/rehab/wrench/calf; needs patient_share > 0; empty = none"),
    PUBLISH_RATE,
    *params_of(PlantConfig),
]
