"""Emulated CiA 402 drives on a CAN bus, whose motor is the simulated plant."""
