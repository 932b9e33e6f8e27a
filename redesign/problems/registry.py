"""Registry of design kinds: kind name -> module implementing it.

Every kind is a class named ``"module:Class"``, providing ``validate_design(design,
model, params, path)``, ``solve(problem)`` returning a
:class:`~redesign.problems.result.Result`, and ``evaluate(problem, at)`` (the closed loop
at fixed parameter values, for ``[[reference]]`` entries with ``at``). Modules are
imported on first use so that ``redesign list`` does not pay for solver imports.
"""

import importlib

_KINDS = {
    "min-spectral-radius": "redesign.kinds.spectral:MinSpectralRadiusKind",
    "lag-sweep": "redesign.kinds.lag_sweep:LagSweepKind",
    "lqr": "redesign.kinds.lqr:LqrKind",
    "lqr-sweep": "redesign.kinds.lqr_sweep:LqrSweepKind",
    "inverse-lqr": "redesign.kinds.inverse_lqr:InverseLqrKind",
    "pole-placement": "redesign.kinds.placement:PolePlacementKind",
    "region-placement": "redesign.kinds.placement:RegionPlacementKind",
    "digital-redesign": "redesign.kinds.digital:DigitalRedesignKind",
    "h-bounds": "redesign.kinds.digital:HBoundsKind",
    "optimal-h": "redesign.kinds.optimal_h:OptimalHKind",
    "dynamic-controller": "redesign.kinds.dynamic:DynamicControllerKind",
    "output-feedback": "redesign.kinds.dynamic:OutputFeedbackKind",
    "robust-spectral-radius": "redesign.kinds.robust:RobustSpectralKind",
    "robust-weighting": "redesign.kinds.robust:RobustWeightingKind",
    "limit-cycle": "redesign.kinds.limit_cycle:LimitCycleKind",
    "limit-cycle-discrete": "redesign.kinds.limit_cycle:LimitCycleDiscreteKind",
    "sampling-period": "redesign.kinds.sampling_period:SamplingPeriodKind",
    "friction-simulation": "redesign.kinds.friction_simulation:FrictionSimulationKind",
    "tune": "redesign.kinds.tune:TuneKind",
}


#: Named problems that take longest (1 s or more each, one process, in the order of their
#: times in docs/performance.md), first in a pool's queue so that the workers finish
#: together (longest processing time first).
LONGEST_FIRST = ("dc-motor-multi-model-tune", "lst-robust-h-weighting", "he1-order1-hinf-tune",
                 "aircraft-lateral-region", "lst-optimal-h-weighting", "pid-four-lags-tune",
                 "dc-motor-optimal-h", "p66-robust-redesign", "he1-static-hinf-tune",
                 "aircraft-lateral-optimal-h", "p66-min-spectral-radius",
                 "lst-limit-cycle-discrete", "lst-sampling-period", "p66-robust-tune",
                 "dc-motor-delay-radius", "lst-simulate", "lst-region-placement",
                 "lst-output-feedback", "lst-inverse-lqr")


def longest_first(names):
    """``names`` with the :data:`LONGEST_FIRST` problems at the front, in that order."""
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    return sorted(names, key=lambda n: rank.get(n, len(rank)))


def verified_statuses(kind):
    """Statuses that mean a verified answer for ``kind`` (others give exit code 1).

    A kind declares them as ``VERIFIED_STATUSES``; the default is ``("optimal",)``.
    Decision problems (inverse LQR, region placement) have two verified answers.
    """
    return getattr(kind_module(kind), "VERIFIED_STATUSES", ("optimal",))


def check_applies(kind, model_name, model, path):
    """Raise ProblemFileError (exit 2) when ``kind`` cannot work on the model.

    A kind declares ``MODELS`` (the model names it is written for; absent:
    any) and ``MODEL_NEEDS`` (attributes the model must provide, e.g.
    ``characteristic_coefficients`` for the spectral-radius kinds).
    """
    from ..errors import ProblemFileError

    target = kind_module(kind)
    models = getattr(target, "MODELS", None)
    if models is not None and model_name not in models:
        raise ProblemFileError(f"kind {kind} works on the model(s) {', '.join(models)}, not "
                               f"{model_name} (the kinds for each model: "
                               "docs/problem-files.md)", path, "model.name")
    missing = [a for a in getattr(target, "MODEL_NEEDS", ()) if not hasattr(model, a)]
    if missing:
        raise ProblemFileError(f"kind {kind} needs a model with {', '.join(missing)}; "
                               f"{model_name} has none (the kinds for each model: "
                               "docs/problem-files.md)", path, "model.name")


def kind_names():
    """Registered design kinds, sorted."""
    return sorted(_KINDS)


def kind_module(kind):
    """The class implementing ``kind`` (``"module:Class"`` in the registry)."""
    module, _, name = _KINDS[kind].partition(":")
    return getattr(importlib.import_module(module), name)


def figure_data(problem, result):
    """What the figure of ``result`` draws beyond the result itself, computed by its kind
    (the kind's ``figure_data(problem, result)``: a simulation, a step response). Figures
    reach a kind only through here (docs/develop.md)."""
    return kind_module(problem.kind).figure_data(problem, result)


def earned_status(result):
    """The result, its verified status withdrawn (``failed``) unless its checks earn it.

    A kind sets its own status from its checks; this is the rule every kind
    obeys, enforced once: a verified status (:func:`verified_statuses`) needs at
    least one check, and every check passed.
    """
    if result.status not in verified_statuses(result.kind):
        return result
    failed = [c["name"] for c in result.verification if not c["passed"]]
    if result.verification and not failed:
        return result
    import dataclasses

    return dataclasses.replace(
        result, status="failed",
        message=("verification failed: " + "; ".join(failed) if failed
                 else f"no check confirms the answer ({result.message or 'no message'})"))


def solve_problem(problem):
    """Solve a validated problem with its kind; numerical breakdowns become SolverError.

    Valid but extreme inputs (a sampling period of 1e300 s, weights of 1e308)
    can overflow inside the linear algebra. That is a failed solve, reported
    with one line and exit code 1, not a crash. Floating-point warnings are
    silenced here: a non-finite intermediate shows up in the verification,
    which then fails. So are the libraries' warnings (python-control's
    "Convergence was not reached" from ``control.place``, scipy's, ...) unless
    ``REDESIGN_VERBOSE`` is set (``redesign --verbose``): the verification judges
    the answer, and its checks say what did not hold.
    """
    import os
    import warnings

    import numpy as np

    from ..design.nlp import VERBOSE_ENV
    from ..errors import RedesignError, SolverError

    try:
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            if not os.environ.get(VERBOSE_ENV):
                warnings.simplefilter("ignore")
            return earned_status(kind_module(problem.kind).solve(problem))
    except (np.linalg.LinAlgError, FloatingPointError, OverflowError) as exc:
        raise SolverError(f"{problem.name}: numerical failure ({type(exc).__name__}: {exc})") from None
    except ValueError as exc:
        # a toolkit error says what it is; only a bare ValueError may be a numerical one
        if isinstance(exc, RedesignError):
            raise
        if "inf" in str(exc).lower() or "nan" in str(exc).lower() or "finite" in str(exc).lower():
            raise SolverError(f"{problem.name}: numerical failure ({exc})") from None
        raise
