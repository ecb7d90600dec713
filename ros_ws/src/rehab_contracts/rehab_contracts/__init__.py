"""rehab_contracts: what every package of the stack shares and nothing else."""
