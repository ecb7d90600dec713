"""rehab_hmi."""
