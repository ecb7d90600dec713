# pan2013, one concern a module: config (the experiment, the paper's tables), readings (what the
# paper leaves open), summary (one session's figures), runs (one in-process session, a worker's job),
# claims (the claims over seeds), maps (the claim-map hooks), graph (the recorded graph runs, their
# check and Fig. 8), calibration, report and study (the command). Imports run one way:
# config <- summary <- readings <- runs <- maps <- study (no module imports this package's __init__).
from __future__ import annotations

from rehab_studies.repro.pan2013.config import STUDY
from rehab_studies.repro.pan2013.maps import (
    MAP_AXES,
    MAP_NODE_PARAMS,
    MAP_SEEDS,
    MAP_TIE_SEEDS,
    map_base,
    map_claims,
    map_jobs,
    map_run_job,
)
from rehab_studies.repro.pan2013.study import __doc__, add_arguments, run  # noqa: F401  (the study's description)

__all__ = ["MAP_AXES", "MAP_NODE_PARAMS", "MAP_SEEDS", "MAP_TIE_SEEDS", "STUDY", "add_arguments", "map_base",
           "map_claims", "map_jobs", "map_run_job", "run"]
