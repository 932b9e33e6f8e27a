"""Registry of design kinds: kind name -> module implementing it.

A kind module provides ``validate_design(design, model, params, path)``,
``solve(problem)`` returning a :class:`~redesign.problems.result.Result`, and
``evaluate(problem, at)`` (the closed loop at fixed parameter values, for
``[[reference]]`` entries with ``at``). Modules are imported on first use so
that ``redesign list`` does not pay for solver imports.
"""

import importlib

_KINDS = {
    "min-spectral-radius": "redesign.design.spectral_problem",
    "lag-sweep": "redesign.design.lag_sweep",
}


def kind_names():
    """Registered design kinds, sorted."""
    return sorted(_KINDS)


def kind_module(kind):
    """Module implementing ``kind``."""
    return importlib.import_module(_KINDS[kind])
