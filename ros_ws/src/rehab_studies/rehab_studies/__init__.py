"""Research on the stack, not tooling: the papers' reproductions
(:mod:`rehab_studies.repro`), the claim maps over what the papers leave
open (:mod:`rehab_studies.claim_map`), and the batches of independent runs
behind them on Dask distributed (:mod:`rehab_studies.batch`), cached by
content (:mod:`rehab_studies.run_cache`) with progress on stderr
(:mod:`rehab_studies.progress`).

Dependencies run one way: this package uses ``rehab_tools``' runners (the
in-process runner, the node-set runner); ``rehab_tools``' CLI imports it only
inside the study commands (``rehab repro``, ``rehab bench --studies``,
``rehab compare``).
"""
