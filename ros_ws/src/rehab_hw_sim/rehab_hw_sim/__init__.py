"""rehab_hw_sim."""
