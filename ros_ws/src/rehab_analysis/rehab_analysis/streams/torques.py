"""Robot and patient torque statistics and work per joint, each stream on its own samples.

- command: ``/rehab/command`` (what the controller asked);
- applied: ``JointState.effort`` (what the plant applied);
- robot_interaction, patient_estimated: ``/rehab/interaction`` (the
  controller's robot torque and its estimate of the patient's voluntary torque);
- patient: ``/rehab/patient/effort`` (the simulated patient's voluntary torque);
- work Σ τ q̇ dt [J]: the robot's with the applied effort on every state
  sample, the patient's with the patient torque on the state samples it has
  a stamp for (dt from the previous state sample).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, TypedDict

import numpy as np
from numpy.typing import NDArray

from rehab_analysis.streaming import RunningStats, StatsSummary

__all__ = ["JointTorques", "JointTorquesSummary", "TorqueSummary", "TorqueStats"]


class TorqueSummary(TypedDict):
    """A torque's statistics [N m] (:class:`~rehab_analysis.streaming.StatsSummary`) as JSON."""

    peak_nm: float
    rms_nm: float
    mean_nm: float
    mean_abs_nm: float
    samples: int


class JointTorquesSummary(TypedDict):
    """:class:`JointTorques` as JSON."""

    command: TorqueSummary | None
    applied: TorqueSummary | None
    robot_interaction: TorqueSummary | None
    patient: TorqueSummary | None
    patient_estimated: TorqueSummary | None
    robot_work_j: float | None
    patient_work_j: float | None


@dataclass(frozen=True)
class JointTorques:
    """One joint's torque statistics [N m] (None without samples) and work [J]."""

    command: StatsSummary | None
    applied: StatsSummary | None
    robot_interaction: StatsSummary | None
    patient: StatsSummary | None
    patient_estimated: StatsSummary | None
    robot_work_j: float | None
    patient_work_j: float | None

    def to_dict(self) -> JointTorquesSummary:
        def d(s: StatsSummary | None) -> TorqueSummary | None:
            return None if s is None else {"peak_nm": s.peak, "rms_nm": s.rms, "mean_nm": s.mean,
                                           "mean_abs_nm": s.mean_abs, "samples": s.samples}

        return {"command": d(self.command), "applied": d(self.applied),
                "robot_interaction": d(self.robot_interaction), "patient": d(self.patient),
                "patient_estimated": d(self.patient_estimated), "robot_work_j": self.robot_work_j,
                "patient_work_j": self.patient_work_j}


def _add(stats: list[RunningStats], x: NDArray[Any]) -> None:
    for j, s in enumerate(stats):
        s.add(x[:, j])


class TorqueStats:
    """The torque streams of a session, per joint."""

    def __init__(self, joints: int) -> None:
        self.command = [RunningStats() for _ in range(joints)]
        self.applied = [RunningStats() for _ in range(joints)]
        self.robot_interaction = [RunningStats() for _ in range(joints)]
        self.patient = [RunningStats() for _ in range(joints)]
        self.patient_estimated = [RunningStats() for _ in range(joints)]
        self.work_robot = np.zeros(joints)
        self.work_patient = np.zeros(joints)
        self._work_patient_n = 0

    def add_command(self, tau: NDArray[Any]) -> None:
        """/rehab/command efforts (n, J) [N m]."""
        _add(self.command, tau)

    def add_patient(self, tau_p: NDArray[Any]) -> None:
        """/rehab/patient/effort (n, J) [N m]."""
        _add(self.patient, tau_p)

    def add_interaction(self, voluntary: NDArray[Any], robot: NDArray[Any]) -> None:
        """/rehab/interaction estimated voluntary and robot torque (n, J) [N m]."""
        _add(self.patient_estimated, voluntary)
        _add(self.robot_interaction, robot)

    def add_states(self, effort: NDArray[Any], qdot: NDArray[Any], dt: NDArray[Any]) -> None:
        """Final state rows: applied effort [N m], velocity [rad/s] (n, J), dt [s] (n,)."""
        _add(self.applied, effort)
        self.work_robot += np.nansum(effort * qdot * dt[:, None], axis=0)

    def add_patient_work(self, tau_p: NDArray[Any], qdot: NDArray[Any], dt: NDArray[Any], matched: int) -> None:
        """Patient torque on the final state rows (NaN where it has no stamp), ``matched`` rows with one."""
        self.work_patient += np.nansum(tau_p * qdot * dt[:, None], axis=0)
        self._work_patient_n += matched

    def result(self) -> list[JointTorques]:
        out = []
        for j in range(self.work_robot.size):
            out.append(JointTorques(
                self.command[j].summary(), self.applied[j].summary(), self.robot_interaction[j].summary(),
                self.patient[j].summary(), self.patient_estimated[j].summary(),
                float(self.work_robot[j]) if self.applied[j].n else None,
                float(self.work_patient[j]) if self._work_patient_n else None))
        return out
