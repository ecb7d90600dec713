"""The stand-in study must reach Dask's worker processes, which do not have
this directory on their path: its functions travel by value."""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import cloudpickle  # noqa: E402
import fake_study  # noqa: E402

cloudpickle.register_pickle_by_value(fake_study)
