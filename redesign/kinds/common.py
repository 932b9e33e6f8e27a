"""Pieces shared by the problem kinds: result header, plant, checks, pole ordering."""

import numpy as np

from ..errors import ProblemFileError
from ..problems import fields
from ..problems.result import provenance


def result_base(problem, kind):
    """The Result fields every kind fills the same way (problem, model, provenance)."""
    from .._version import __version__

    model = problem.model
    described = {key: list(getattr(model, attr)) for key, attr in
                 (("states", "STATES"), ("inputs", "INPUT_NAMES")) if getattr(model, attr, None)}
    if getattr(model, "UNITS", None):
        described["units"] = dict(model.UNITS)
    return {"problem": problem.name, "title": problem.title, "kind": kind,
            "model": {"name": problem.model_name, "parameters": problem.model_params,
                      **described},
            "provenance": provenance(problem, __version__)}


def plant(problem):
    """A and B of the problem's model at its validated parameters."""
    return problem.model.state_space(problem.model_params)


def poles_sorted(poles):
    """Poles ordered by real part, then imaginary part."""
    poles = np.asarray(poles, dtype=complex)
    return poles[np.lexsort((poles.imag, poles.real))]


def pole_text(p, spec="g"):
    """A pole as text, ``-4`` or ``-4+4j``, its parts in the format ``spec``."""
    p = complex(p)
    return f"{p.real:{spec}}" if p.imag == 0 else f"{p.real:{spec}}{p.imag:+{spec}}j"


def matrix_columns(name, rows, cols):
    """Table column names of a matrix's entries, row-major and 1-based: ``G_W1_1`` ..."""
    return [f"{name}{i}_{j}" for i in range(1, rows + 1) for j in range(1, cols + 1)]


def check(name, passed, value=None, detail=""):
    """One verification entry of a Result (``detail`` defaults to the value)."""
    if not detail and isinstance(value, float):
        detail = f"{value:.3g}"
    return {"name": name, "passed": bool(passed), "value": value, "detail": detail}


class KindBase:
    """Base of the kinds whose references address the solved result, not an ``at`` point."""

    KIND = ""

    @classmethod
    def evaluate(cls, problem, at):
        raise ProblemFileError(f"{cls.KIND} references use the solved result or its tables, "
                               "not `at`", str(problem.path), "reference.at")


def gain_from_design(design, path, key="G", default_law="A", model=None):
    """A gain row from ``design.G`` (``model.ORDER`` numbers) or ``design.law`` (A, B, C)."""
    if key in design and "law" in design:
        raise ProblemFileError(f"give either design.{key} or design.law, not both", path,
                               "design.law")
    if key in design:
        return fields.number_list(design[key], f"design.{key}", path, model.ORDER,
                                  maximum=fields.LIMITS["gain"]), None
    if not model.CONTROL_LAWS:
        raise ProblemFileError(f"missing: the gain ({model.ORDER} numbers; this model has no "
                               "named laws)", path, f"design.{key}")
    law = fields.string(design.get("law", default_law), "design.law", path,
                        sorted(model.CONTROL_LAWS))
    return list(model.CONTROL_LAWS[law][0]), law


def verdict(checks):
    """``status`` and ``message`` of a Result from its checks: optimal only if all passed."""
    failed = [c["name"] + (f" ({c['detail']})" if c.get("detail") else "")
              for c in checks if not c["passed"]]
    return {"status": "failed" if failed else "optimal",
            "message": "verification failed: " + "; ".join(failed) if failed else ""}


def earned(status, checks, message=""):
    """``status`` and ``message`` when every check passed, else ``failed`` naming the checks.

    For verdicts other than ``optimal`` (``infeasible``, ``feasible``): the
    status is earned by checks that can fail, never set without them.
    """
    if checks and all(c["passed"] for c in checks):
        return {"status": status, "message": message}
    if not checks:
        return {"status": "failed", "message": "no check confirms the verdict " + repr(status)}
    return verdict(checks)
