"""rehab_analysis: every index of a session, computed once, from a bag or from arrays."""
