"""The plant's parameters: one table, declared up front (``rehab params plant``)."""
from __future__ import annotations

import math

from rehab_contracts.params import Param

P = Param
PARAMETERS: list[Param] = [
    P("robot", "zhang2011_leg", "built-in robot name (urdf/<robot>.urdf of rehab_hw_sim) or a URDF file path"),
    P("mode", "lockstep", "lockstep: step when the command arrives; realtime: step on the wall clock",
      choices=("lockstep", "realtime")),
    P("rate_hz", 1000.0, "control and simulation rate [Hz]", 10.0, 10000.0),
    P("duration_s", 0.0, "stop stepping after this much simulated time [s]; 0 = run until stopped", 0.0, 1e6),
    P("exit_when_finished", True, "the process exits when duration_s is reached"),
    P("mass_scale", 0.8, "real plant M = mass_scale * M0 (zhang2011: 0.8)", 0.01, 10.0),
    P("coriolis_scale", 0.8, "real plant V = coriolis_scale * V0 (zhang2011: 0.8)", 0.0, 10.0),
    P("gravity_scale", 0.8, "real plant G = gravity_scale * G0 (zhang2011: 0.8)", 0.0, 10.0),
    P("viscous_friction", 1.2, "viscous friction k_r [N m s/rad] (zhang2011: 1.2)", 0.0, 1000.0),
    P("patient_share", 0.2, "share of the reference's inverse-dynamics torque the patient supplies (zhang2011: 0.2)",
      0.0, 1.0),
    P("encoder_resolution_rad", 2 * math.pi / 2**17, "encoder quantum [rad]; 0 = ideal", 0.0, 0.1),
    P("pedal_frame", "foot", "URDF frame of the pedal force sensor; empty = no sensor"),
    P("wrench_sensor", "pedal", "sensor name: the wrench goes to /rehab/wrench/<name>"),
    P("pedal_noise_std_n", 0.5, "pedal force noise standard deviation [N]", 0.0, 100.0),
    P("pedal_bias_n", [0.0, 0.0, 0.0], "pedal force bias x, y, z [N] (removed by /rehab/tare)"),
    P("thigh_mass_kg", 15.2, "m_t of zhang2011 eq. 6 (not given: m1)", 0.0, 200.0),
    P("crus_mass_kg", 12.51, "m_c of zhang2011 eq. 6 (not given: m2)", 0.0, 200.0),
    P("seed", 0, "seed of every random source of the plant", 0, 2**31 - 1),
    P("initial_positions", [0.0], "initial joint positions [rad]; [] or one 0 = all zero"),
    P("effort_limits", [0.0], "torque saturation per joint [N m]; [0] = the URDF's effort limits"),
    P("velocity_limits", [0.0], "overspeed limit per joint [rad/s]; [0] = the URDF's velocity limits"),
    P("watchdog_s", 0.05, "no valid command for this long (simulated time) -> latched safe hold [s]", 0.001, 10.0),
    P("hold_kp", 2000.0, "safe-hold stiffness [N m/rad]", 1.0, 1e5),
    P("hold_kd", 100.0, "safe-hold damping [N m s/rad]", 0.0, 1e4),
    P("lockstep_timeout_s", 5.0, "lockstep: wall time a live commander may stay silent before the plant steps "
      "with its hold torque (counted; a dead commander is detected from the graph at once)", 0.001, 600.0),
    P("reset_ramp_s", 0.5, "after a reset, the torque moves from the hold torque to the commander's over this "
      "long (bumpless re-entry) [s]", 0.0, 10.0),
    P("wait_subscribers", 1, "start stepping (both modes) once /joint_states has this many matched subscribers",
      0, 100),
    P("start_timeout_s", 30.0, "lockstep: start anyway (with an ERROR) after this long waiting for the graph; "
      "also how long step 0 waits for its command", 0.001, 600.0),
    P("start_grace_s", 0.3, "wall time between the graph being ready and step 0 (discovery settles)", 0.0, 10.0),
    P("clock_every", 10, "publish /clock every N steps (nodes are driven by message stamps, /clock serves "
      "their timers and logs)", 1, 1000),
    P("safety_every", 100, "publish /rehab/safety every N steps (and on every change)", 1, 100000),
    P("force_sensor", "pedal", "force sensor model at pedal_frame: pedal (zhang2011 eq. 6, 2-link leg) or "
      "contact (any robot: what the patient's torque adds, plus the resting limb's weight)",
      choices=("pedal", "contact")),
    P("contact_mass_kg", 0.0, "contact sensor: mass of the limb resting on the support [kg]", 0.0, 200.0),
    P("payload_frame", "", "frame of a payload the published URDF (the controller's model) does not have; "
      "empty = none"),
    P("payload_kg", 0.0, "payload mass at payload_frame [kg] (pehlivan2013: the relaxed hand, 1 kg)", 0.0, 100.0),
    P("disturbances", "", "patient disturbance episodes 'kind start_s duration_s size_nm; ...', kind twitch, "
      "tremor or push (against the motion); empty = none (pan2013)"),
    P("disturbance_scale", 1.0, "multiplies every episode's size (a session's small vs large)", 0.0, 100.0),
    P("disturbance_joint", 0, "joint index the disturbance acts on", 0, 64),
    P("disturbance_jitter", 0.2, "relative seeded jitter of each episode's and pulse's size", 0.0, 0.99),
    P("twitch_pulse_s", 0.05, "duration of one twitch half-sine pulse [s]", 0.001, 10.0),
    P("twitch_rate_hz", 3.0, "mean rate of twitch pulses inside a twitch episode [Hz]", 0.01, 1000.0),
    P("tremor_hz", [5.0, 7.0], "tremor frequency range [Hz]: each burst draws one uniformly"),
    P("disturbance_ramp_s", 0.15, "raised-cosine ramp of tremor and push episodes [s]", 0.0, 10.0),
    P("push_velocity_scale", 0.02, "push against the motion: -size tanh(qdot / this) [rad/s]", 1e-6, 100.0),
    P("limb_scenario", "", "akdogan2011: YAML file of the limb's scenario (simulated patient, therapist's hand, "
      "thigh and calf sensors: rehab_hw_sim.core.limb_interaction); publishes /rehab/wrench/thigh and "
      "/rehab/wrench/calf; needs patient_share > 0; empty = none"),
]
