"""rehab_control."""
