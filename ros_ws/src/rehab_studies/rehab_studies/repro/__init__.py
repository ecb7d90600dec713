"""Reproduction studies: one module per paper, run by ``rehab repro STUDY``.

A study is a module of this package that defines

- ``STUDY = "<id>"`` (the study id of docs/papers.md, e.g. ``pan2013``),
- ``add_arguments(parser)``: its own options (``rehab repro`` adds the common
  ``--json``, ``--set NAME=VALUE`` (repeatable), ``--seeds N`` and the batch
  options of :mod:`rehab_studies.batch` itself),
- ``run(args) -> int``: the exit code (0 = ran; a claim that is not
  reproduced is reported, not an error).

:data:`STUDIES` maps each id to its ``run`` and :data:`MODULES` to its
module; both are filled by importing every module (or subpackage) of the package that has
all three. Modules import their heavy dependencies inside ``run`` so that
``rehab --help`` stays fast.
"""
from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Callable
from types import ModuleType

STUDIES: dict[str, Callable] = {}
MODULES: dict[str, ModuleType] = {}


def discover() -> dict[str, Callable]:
    """(Re)fill :data:`STUDIES` and :data:`MODULES` from this package."""
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        mod = importlib.import_module(f"{__name__}.{info.name}")
        study = getattr(mod, "STUDY", None)
        if isinstance(study, str) and callable(getattr(mod, "run", None)) \
                and callable(getattr(mod, "add_arguments", None)):
            STUDIES[study] = mod.run
            MODULES[study] = mod
    return STUDIES


discover()
