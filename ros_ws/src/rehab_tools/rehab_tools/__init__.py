"""rehab_tools: the rehab CLI, node sets and their runners, benchmarks, reproduction studies."""
