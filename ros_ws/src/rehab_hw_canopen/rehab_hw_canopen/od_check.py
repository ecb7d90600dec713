"""Checking a drive type's object dictionary (its EDS) before anything is
written to the drive: every object the driver maps or configures exists,
with the size, access and PDO-mappability the layout needs."""
from __future__ import annotations

from pathlib import Path

import canopen
from canopen.objectdictionary import ObjectDictionary, ODVariable

from rehab_hw_canopen import cia402 as od
from rehab_hw_canopen.pdo_layout import LAYOUT

#: objects the driver writes or reads by SDO at configure time
CONFIGURED = (od.DEVICE_TYPE, od.COMMUNICATION_CYCLE_PERIOD, od.PRODUCER_HEARTBEAT_TIME, od.CONTROLWORD,
              od.STATUSWORD, od.MODES_OF_OPERATION, od.MAX_TORQUE, od.MOTOR_RATED_TORQUE, od.ERROR_CODE,
              od.SUPPORTED_DRIVE_MODES, od.QUICK_STOP_OPTION_CODE)


def load_od(eds: Path, node_id: int) -> ObjectDictionary:
    try:
        return canopen.import_od(str(eds), node_id)
    except Exception as exc:  # noqa: BLE001 - any parse error is the file's
        raise ValueError(f"EDS {eds}: cannot be read: {exc}") from exc


def _variable(dictionary: ObjectDictionary, index: int, sub: int) -> ODVariable | None:
    if index not in dictionary:
        return None
    obj = dictionary[index]
    if isinstance(obj, ODVariable):
        return obj if sub == 0 else None
    return obj[sub] if sub in obj else None


def check_od(dictionary: ObjectDictionary) -> list[str]:
    """What the object dictionary lacks for the driver's layout (empty: fine)."""
    problems = []
    for index in CONFIGURED:
        if _variable(dictionary, index, 0) is None:
            problems.append(f"object 0x{index:04X} missing")
    if od.CONSUMER_HEARTBEAT_TIME not in dictionary or _variable(dictionary, od.CONSUMER_HEARTBEAT_TIME, 1) is None:
        problems.append("consumer heartbeat time 0x1016:01 missing (the drive cannot watch the master)")
    for pdo in LAYOUT:
        kind = "RPDO" if pdo.receive else "TPDO"
        for index in (pdo.communication_index, pdo.mapping_index):
            if index not in dictionary:
                problems.append(f"{kind}{pdo.number} record 0x{index:04X} missing")
        if pdo.mapping_index in dictionary and len(pdo.objects) > 0 and \
                _variable(dictionary, pdo.mapping_index, len(pdo.objects)) is None:
            problems.append(f"{kind}{pdo.number} mapping 0x{pdo.mapping_index:04X} has fewer than "
                            f"{len(pdo.objects)} entries")
        for index, sub, bits in pdo.objects:
            var = _variable(dictionary, index, sub)
            where = f"{kind}{pdo.number} object 0x{index:04X}:{sub:02X}"
            if var is None:
                problems.append(f"{where} missing")
                continue
            if not var.pdo_mappable:
                problems.append(f"{where} ({var.name}) is not PDO-mappable")
            if len(var) != bits:
                problems.append(f"{where} ({var.name}) is {len(var)} bits, the layout maps {bits}")
            if pdo.receive and not var.writable:
                problems.append(f"{where} ({var.name}) is not writable")
            if not pdo.receive and not var.readable:
                problems.append(f"{where} ({var.name}) is not readable")
    return problems
