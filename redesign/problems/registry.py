"""Registry of design kinds: kind name -> module implementing it.

A kind module (or a class in one, named ``module:Class``) provides ``validate_design(design, model, params, path)``,
``solve(problem)`` returning a :class:`~redesign.problems.result.Result`, and
``evaluate(problem, at)`` (the closed loop at fixed parameter values, for
``[[reference]]`` entries with ``at``). Modules are imported on first use so
that ``redesign list`` does not pay for solver imports.
"""

import importlib

_KINDS = {
    "min-spectral-radius": "redesign.design.spectral_problem",
    "lag-sweep": "redesign.design.lag_sweep",
    "lqr": "redesign.design.lst_kinds:LqrKind",
    "lqr-sweep": "redesign.design.lst_kinds:LqrSweepKind",
    "inverse-lqr": "redesign.design.lst_kinds:InverseLqrKind",
    "pole-placement": "redesign.design.lst_kinds:PolePlacementKind",
    "region-placement": "redesign.design.lst_kinds:RegionPlacementKind",
    "digital-redesign": "redesign.design.digital_kinds:DigitalRedesignKind",
    "h-bounds": "redesign.design.digital_kinds:HBoundsKind",
    "optimal-h": "redesign.design.digital_kinds:OptimalHKind",
}


def verified_statuses(kind):
    """Statuses that mean a verified answer for ``kind`` (others give exit code 1).

    A kind declares them as ``VERIFIED_STATUSES``; the default is ``("optimal",)``.
    Decision problems (inverse LQR, region placement) have two verified answers.
    """
    return getattr(kind_module(kind), "VERIFIED_STATUSES", ("optimal",))


def kind_names():
    """Registered design kinds, sorted."""
    return sorted(_KINDS)


def kind_module(kind):
    """Module (or class, for ``"module:Class"`` entries) implementing ``kind``."""
    module, _, name = _KINDS[kind].partition(":")
    target = importlib.import_module(module)
    return getattr(target, name) if name else target
