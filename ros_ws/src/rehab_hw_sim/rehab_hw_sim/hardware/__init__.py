"""Hardware components of the plant (rehab_contracts.hardware_interface):
the simulated robot + patient, and the loader of any other component."""
