"""Names of the CiA 301 / CiA 402 emergency error codes (EMCY, 0x603F).

The table holds the codes a servo drive commonly reports; a code not in it
is named by its group (the high byte's class, CiA 301 table "emergency
error codes")."""
from __future__ import annotations

#: error code -> name (CiA 402 annex "error codes", the common ones)
ERROR_CODES: dict[int, str] = {
    0x0000: "no error",
    0x1000: "generic error",
    0x2310: "continuous over-current",
    0x2320: "short circuit at outputs",
    0x3210: "DC link over-voltage",
    0x3220: "DC link under-voltage",
    0x4210: "drive over-temperature",
    0x4310: "motor over-temperature",
    0x5113: "supply low voltage",
    0x5441: "enable input inactive (safe torque off)",
    0x6010: "software reset (watchdog)",
    0x7121: "motor blocked",
    0x7305: "incremental encoder 1 fault",
    0x8110: "CAN overrun (objects lost)",
    0x8120: "CAN in error passive mode",
    0x8130: "heartbeat or life guard error",
    0x8140: "recovered from bus off",
    0x8210: "PDO not processed due to length error",
    0x8400: "velocity speed controller (overspeed)",
    0x8611: "following error",
    0x8612: "reference limit",
    0xFF00: "device specific",
}

_GROUPS: dict[int, str] = {
    0x10: "generic", 0x20: "current", 0x30: "voltage", 0x40: "temperature", 0x50: "device hardware",
    0x60: "device software", 0x70: "additional modules", 0x80: "monitoring", 0x90: "external error",
    0xF0: "additional functions", 0xFF: "device specific",
}


def error_name(code: int) -> str:
    """'0x2310 continuous over-current', or the code's group for one not in the table."""
    name = ERROR_CODES.get(code)
    if name is None:
        group = _GROUPS.get((code >> 8) & 0xFF) or _GROUPS.get((code >> 8) & 0xF0, "unknown")
        name = f"{group} error"
    return f"0x{code:04X} {name}"
