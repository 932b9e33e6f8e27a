"""``limit-cycle-discrete`` on a user's plant: the element on the samples, its output held.

``[design]``: ``nonlinearity``, ``input``, ``output`` (as for ``limit-cycle``,
:mod:`.nonlinear_loop`), ``n`` (samples per period, >= 3; a number or a list,
default 4), ``phi_deg`` (phase of the samples, a number or a list, default 0),
``box`` = {T = [0.01, 10] times the plant's fastest time constant, s;
amplitude = [1e-3, 1e3] times the element's size}, ``grid`` (160),
``initial`` = [T0, a0] (one n and one phi only).

A plant given in discrete time (``dt``, or ``zoh`` = {T, delay}) has its period
fixed: then for every n the kind finds the amplitudes a and sample phases phi
that balance, 1 + N(a, phi, n) L(e^{j 2 pi/n}) = 0
(:class:`redesign.design.nonlinear_loop.PhaseBalance`: one window of phases,
2 pi/n wide, holds them all); ``phi_deg`` is then an unknown, ``box`` has only
``amplitude``, and ``initial`` = [phi0_deg, a0].

The loop is ``u(t) = -n(y(kT))`` held over each period T. For every (n, phi)
the kind finds each sampling period T at which a period-nT oscillation
``y_k = a cos(2 pi k/n + phi)`` balances, 1 + N(a, phi, n) L(T, e^{j 2 pi/n}) =
0 (:func:`redesign.design.nonlinear_loop.sampled_balance`), with the degree
check of the scan, and re-evaluates each solution with L from python-control
(``c2d``, zoh) and N from the element stepped through the samples until its
output repeats. The answer is the solution at the smallest T: where the
continuous loop has no limit cycle, the first oscillation met as the sampling
period grows; where it has one, the sampled cycle nearest to it.
"""

import math
import time
from dataclasses import dataclass

import numpy as np

from ..errors import ProblemFileError
from ..problems import fields
from ..problems.result import Result, table
from .common import check, result_base, verdict

KIND = "limit-cycle-discrete"
#: |1 + N L| of the cross-check: c2d's matrix exponential against the stacked one
#: (~1e-13 relative) and the stepped element (repeats to 1e-14); 1e-8 leaves room
#: for the conditioning of L near a resonance.
CROSS_TOL = 1e-8


def _orders(value, path):
    values = value if isinstance(value, list) else [value]
    if not values:
        raise ProblemFileError("must name at least one order", path, "design.n")
    out = [fields.integer(v, "design.n", path, 3, 1000) for v in values]
    if len(set(out)) != len(out):
        raise ProblemFileError(f"orders repeat: {values!r}", path, "design.n")
    return out


def _phases(value, path):
    values = value if isinstance(value, list) else [value]
    if not values:
        raise ProblemFileError("must name at least one phase", path, "design.phi_deg")
    return [fields.number(v, "design.phi_deg", path, -360.0, maximum=360.0) for v in values]


def default_period_box(A):
    """[0.01, 10] times the fastest time constant 1/max|lambda(A)| (s); 1 s without a
    nonzero eigenvalue."""
    speeds = np.abs(np.linalg.eigvals(np.asarray(A, float)))
    speeds = speeds[speeds > 1e-12]
    tau = 1.0 / speeds.max() if speeds.size else 1.0
    return [1e-2 * tau, 1e1 * tau]


def validate(design, model, params, path):
    """The validated design of a user's sampled loop (see the module docstring)."""
    from . import harmonic_balance as hb
    from .nonlinear_loop import _loop

    dt = getattr(model, "sampling_period", lambda p: None)(params)
    if dt is not None:
        fixed = "the plant is sampled (model.dt): its period is fixed"
        if "phi_deg" in design:
            raise ProblemFileError(f"{fixed}, and the phase of the samples is an unknown "
                                   "(reported per solution)", path, "design.phi_deg")
        if isinstance(design.get("box"), dict) and "T" in design["box"]:
            raise ProblemFileError(f"{fixed}, so the box has only amplitude", path,
                                   "design.box.T")
    fields.no_unknown(design, {"nonlinearity", "input", "output", "n", "phi_deg", "box", "grid",
                               "initial"}, "design", path)
    out, size, hysteresis = _loop(design, model, path, KIND)
    if hysteresis > 0:
        raise ProblemFileError("a relay with hysteresis on samples has a describing function "
                               "that jumps wherever a sample crosses the hysteresis, so no "
                               "scan can count its solutions; give hysteresis = 0 here, or "
                               "use limit-cycle on the continuous loop", path,
                               "design.nonlinearity.hysteresis")
    A, B = model.state_space(params)
    C, D = model.output_matrix(params, [out["output"]])
    j = list(getattr(model, "INPUT_NAMES", ("u",))).index(out["input"])
    if float(np.asarray(D, float)[0, j]) != 0.0:
        raise ProblemFileError("the sampled loop needs no feedthrough from the input to the "
                               "output (D = 0): the element's output would act on its own "
                               "sample", path, "model.D")
    amplitudes = [max(1e-3 * size, 1.001 * hysteresis), 1e3 * size]
    out.update({
        "dt": dt,
        "n": _orders(design.get("n", 4), path),
        "phi_deg": None if dt is not None else _phases(design.get("phi_deg", 0.0), path),
        "box": hb.validate_box(design.get("box", {}),
                                {"amplitude": amplitudes} if dt is not None else
                                {"T": default_period_box(A), "amplitude": amplitudes}, path),
        "grid": fields.integer(design.get("grid", 160), "design.grid", path, 8, 2000),
        "initial": None})
    if "initial" in design:
        if dt is None:
            out["initial"] = hb.validate_point(design["initial"], "design.initial", path)
        else:  # [phi0 in degrees (any sign), a0 > 0]
            phi0, a0 = fields.number_list(design["initial"], "design.initial", path, 2)
            if a0 <= 0:
                raise ProblemFileError(f"the amplitude must be > 0; got {a0:g}", path,
                                       "design.initial[1]")
            out["initial"] = [phi0, a0]
    if dt is None and out["box"]["T"][1] > fields.LIMITS["time"]:
        raise ProblemFileError(f"must be <= {fields.LIMITS['time']:g} s", path, "design.box.T")
    if out["initial"] is not None and len(out["n"]) * len(out["phi_deg"] or [0]) > 1:
        raise ProblemFileError("design.initial needs one order n" + (
            " and one phase phi_deg" if dt is None else ""), path, "design.initial")
    return out


def solve(problem):
    from ..analysis import harmonic
    from . import harmonic_balance as hb
    from ..design.nonlinear_loop import loop_matrices, make_element
    from ..analysis.sampling import response_at
    from ..design.nonlinear_loop import PhaseBalance, sampled_balance, sampled_response

    d = problem.design
    base = result_base(problem, KIND)
    t_start = time.perf_counter()
    A, b, c, _ = loop_matrices(problem.model, problem.model_params, d["input"], d["output"])
    element = make_element(d["nonlinearity"])
    box, dt = d["box"], d["dt"]
    found, scans, balances, checks = [], [], [], []
    if dt is None:
        response = sampled_response(A, b, c)
        x_box, unknown = box["T"], "T"
        for n in d["n"]:
            for phi_deg in d["phi_deg"]:
                eq = sampled_balance(response, element, n, math.radians(phi_deg))
                sc = harmonic.scan(eq, x_box, box["amplitude"], d["grid"])
                scans.append((n, f"phi {phi_deg:g} deg", sc))
                balances.append(eq)
                found += [Solution(n, phi_deg, r.x, r) for r in sc.roots]
    else:  # the period is the plant's: the phase of the samples is the other unknown
        x_box, unknown = (1.0, 2.0), "phase coordinate"
        for n in d["n"]:
            eq = PhaseBalance(element, n, response_at(A, b, c, np.exp(2j * math.pi / n)))
            sc = harmonic.scan(eq, x_box, box["amplitude"], d["grid"])
            scans.append((n, "phase window", sc))
            balances.append(eq)
            found += [Solution(n, math.degrees(float(eq.phase(r.x))), dt, r) for r in sc.roots]
    found.sort(key=lambda s: (s.T, s.n, s.phi_deg, s.root.amplitude))
    tables = {"solutions": table(
        ["n", "phi_deg", "T", "amplitude", "frequency_rad_s", "residual"],
        [[s.n, s.phi_deg, s.T, s.root.amplitude, 2 * math.pi / (s.n * s.T), s.root.residual]
         for s in found])}
    complete = all(sc.complete for _, _, sc in scans)
    checks.append(check("for every " + ("(n, phi)" if dt is None else "n") + ", the signed "
                        "count of the solutions equals the winding number around the box",
                        complete, sum(sc.degree for _, _, sc in scans),
                        "; ".join(f"n {n}, {what}: winding {sc.winding}, "
                                  f"{len(sc.roots)} solutions" for n, what, sc in scans)))
    chosen = None
    if d["initial"] is not None:
        sc = scans[0][2]  # validation allows one (n, phi) with design.initial
        start = list(d["initial"])
        if dt is not None:  # [phi0_deg, a0] in the scan's coordinates, within the window
            width = 360.0 / d["n"][0]
            offset = (start[0] - math.degrees(balances[0].phi_0)) % width
            start[0] = 1.0 + offset / width
        index, start_check = hb.from_initial(balances[0], start, sc.roots, unknown,
                                              [x_box, box["amplitude"]])
        checks.append(start_check)
        if index is not None:
            chosen = next(i for i, s in enumerate(found) if s.root is sc.roots[index])
    elif found:
        chosen = 0
    if found:
        checks.append(_cross_check(A, b, c, dt, d["nonlinearity"], found))
    solver = {"name": "scan (log grid) + damped Newton; MINPACK hybr cross-check",
              "time_s": time.perf_counter() - t_start,
              "brackets": sum(sc.brackets for _, _, sc in scans)}
    if chosen is None:
        status = "infeasible" if not found and complete else "failed"
        message = ("no solution in the box for any (n, phi) (winding numbers 0)"
                   if status == "infeasible" else "the start reached no solution in the box"
                   if found else "no solution found, and the degree check is inconclusive")
        return Result(status=status, message=message, tables=tables, verification=checks,
                      solver=solver, **base)
    best = found[chosen]
    return Result(
        **verdict(checks),
        gains=_gains(best),
        cases=[{"case": f"solution {i} (n = {s.n}, phi = {s.phi_deg:g} deg)", "T": s.T,
                "gains": _gains(s)} for i, s in enumerate(found)],
        objective={"name": "|1 + N(a, phi, n) L(T, e^{j 2 pi/n})| at the solution",
                   "value": best.root.residual},
        closed_loop={"domain": "z", "n": best.n, "phi_deg": best.phi_deg,
                     "solutions": len(found)},
        certificate={"winding_numbers": [sc.winding for _, _, sc in scans],
                     "signed_counts": [sc.degree for _, _, sc in scans]},
        tables=tables, verification=checks,
        solver={**solver, "element": d["nonlinearity"]["type"]}, **base)


@dataclass
class Solution:
    """One period-nT oscillation: order, sample phase (deg), period (s), scan root."""

    n: int
    phi_deg: float
    T: float
    root: object


def _gains(s):
    return {"T": s.T, "amplitude": s.root.amplitude, "frequency": 2 * math.pi / (s.n * s.T),
            "n": s.n, "phi_deg": s.phi_deg}


def _cross_check(A, b, c, dt, spec, found):
    """Each solution with L from python-control (the continuous plant discretised by
    ``c2d`` at its T, or the discrete plant evaluated at z) and N from the element
    stepped through the samples until its output repeats."""
    import control

    from ..design.nonlinear_loop import make_element
    from ..design.nonlinear_loop import stepped_sequence_describing_function

    plant = control.ss(A, b[:, None], c[None, :], 0.0, *([dt] if dt is not None else []))
    worst = 0.0
    for s in found:
        sysd = plant if dt is not None else control.c2d(plant, s.T, "zoh")
        L = complex(np.squeeze(sysd(np.exp(2j * math.pi / s.n))))
        N = stepped_sequence_describing_function(make_element(spec), s.root.amplitude,
                                                 math.radians(s.phi_deg), s.n)
        worst = max(worst, abs(1 + N * L))
    route = "the discrete plant at z" if dt is not None else "c2d, zoh"
    return check(f"every solution satisfies 1 + N L = 0 with L from python-control ({route}) "
                 "and N from the element stepped through the samples", worst <= CROSS_TOL,
                 worst, f"max |1 + N L| = {worst:.2e}")
