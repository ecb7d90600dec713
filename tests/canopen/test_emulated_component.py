"""The component with its emulated drives in-process (what `--can virtual`
runs), built the way the plant builds every component:
``Cls.from_config(model, config, period_s)``."""
from __future__ import annotations

import numpy as np
import pytest
from rig import MODEL, START, drives_yaml

from rehab_contracts.hardware_interface import HardwareCommand, HardwareInterface, HardwareState, Lifecycle
from rehab_hw_canopen.cia402 import State
from rehab_hw_canopen.emulated import EmulatedCanopenHardware


def test_from_config_runs_the_drives_and_the_patient() -> None:
    config = drives_yaml()
    config["plant"] = {"initial_positions": list(START), "seed": 3}
    hw = EmulatedCanopenHardware.from_config(MODEL, config, 0.001)
    assert isinstance(hw, HardwareInterface)
    assert hw.info.joint_names == tuple(MODEL.joint_names) and hw.info.force_sensors == ("pedal",)
    state, command = HardwareState.for_info(hw.info), HardwareCommand.for_info(hw.info)
    try:
        hw.on_configure()
        hw.on_activate()
        assert [d.state for d in hw.robot.drives] == [State.OPERATION_ENABLED] * 2
        qd = np.array(START)
        for _ in range(30):
            hw.read(0.0, 0.001, state)
            command.effort[:] = MODEL.gravity(state.position)
            command.reference = (qd, np.zeros(2), np.zeros(2))
            hw.write(0.0, 0.001, command)
        np.testing.assert_allclose(state.position, hw.robot.q, atol=2 * np.pi / 2**17)
        # the patient follows the reference (20 % of its inverse dynamics), the pedal reads the limb
        np.testing.assert_allclose(hw.robot.sim.patient_torque, 0.2 * MODEL.gravity(qd), rtol=1e-9)
        assert np.linalg.norm(state.forces["pedal"]) > 1.0
    finally:
        hw.shutdown()
    assert hw.lifecycle == Lifecycle.FINALIZED


def test_bad_plant_settings_are_refused() -> None:
    config = drives_yaml()
    config["plant"] = {"initial_positions": [0.1]}
    with pytest.raises(ValueError, match="plant: .*initial_positions needs 2 values"):
        EmulatedCanopenHardware.from_config(MODEL, config, 0.001)
