"""Runs cached by content: a run's result is stored under a key made of what
decides it — the run function (the study), the job (reading, parameters,
seed) and the code version (a hash of the project's sources) — so a map that
adds a column reruns only that column, and any change of code reruns all.

The cache is a directory of pickles (``--cache-dir``, default
``bags/cache/runs`` of the working directory; ``--no-cache`` runs everything).
"""
from __future__ import annotations

import hashlib
import importlib.util
import os
import pickle
from collections.abc import Callable
from functools import lru_cache
from pathlib import Path
from typing import Any

#: the project's packages whose sources decide a run's result
SOURCE_PACKAGES = ("rehab_contracts", "rehab_control", "rehab_hw_sim", "rehab_hmi", "rehab_bag",
                   "rehab_analysis", "rehab_tools", "rehab_studies")
SOURCE_SUFFIXES = (".py", ".yaml", ".yml", ".urdf", ".xml")


@lru_cache(maxsize=1)
def code_version() -> str:
    """A hash of every source file (code, node sets, URDFs) of :data:`SOURCE_PACKAGES`."""
    h = hashlib.sha256()
    for name in SOURCE_PACKAGES:
        spec = importlib.util.find_spec(name)
        if spec is None or not spec.origin:
            h.update(f"{name}: absent".encode())
            continue
        root = Path(spec.origin).resolve().parent.parent
        for f in sorted(p for p in root.rglob("*") if p.suffix in SOURCE_SUFFIXES and p.is_file()
                        and "__pycache__" not in p.parts and "test" not in p.parts):
            h.update(f"{name}/{f.relative_to(root)}\0".encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def default_dir() -> Path:
    return Path(os.environ["REHAB_CACHE_DIR"]) if os.environ.get("REHAB_CACHE_DIR") else \
        Path.cwd() / "bags" / "cache" / "runs"


class RunCache:
    """Results of ``fn(job)`` by content key; ``version`` defaults to :func:`code_version`."""

    def __init__(self, root: Path | str, version: str | None = None) -> None:
        self.root = Path(root)
        self.version = version if version is not None else code_version()
        self.hits = 0
        self.stores = 0

    def key(self, fn: Callable[[Any], Any], job: Any) -> str:
        text = repr((fn.__module__, fn.__qualname__, job, self.version))
        return hashlib.sha256(text.encode()).hexdigest()

    def _path(self, key: str) -> Path:
        return self.root / key[:2] / f"{key}.pkl"

    def get(self, key: str) -> tuple[bool, Any]:
        """(True, result) when stored, else (False, None); an unreadable entry is a miss."""
        path = self._path(key)
        try:
            with path.open("rb") as f:
                value = pickle.load(f)
        except (OSError, EOFError, pickle.UnpicklingError):
            return False, None
        self.hits += 1
        return True, value

    def put(self, key: str, value: Any) -> None:
        path = self._path(key)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        with tmp.open("wb") as f:
            pickle.dump(value, f, protocol=pickle.HIGHEST_PROTOCOL)
        tmp.replace(path)     # atomic: a reader never sees half a result
        self.stores += 1
