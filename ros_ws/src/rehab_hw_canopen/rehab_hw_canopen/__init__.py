"""CANopen (CiA 402) drives behind the hardware contract (rehab_contracts.hardware_interface)."""
