"""``limit-cycle`` on a user's plant: its linear part with one of the library's elements.

``[design]``: ``nonlinearity`` = {type = "saturation" | "dead-zone" | "relay" |
"coulomb" | "backlash", and its parameters (:data:`.nonlinear_loop.ELEMENTS`)},
``input``, ``output`` (names; default the first), ``box`` = {omega = [0.01, 100]
rad/s, amplitude = [1e-3, 1e3] times the element's size}, ``grid`` (160),
``initial`` = [omega0, a0] (optional), ``starts`` (iteration table),
``simulate`` = {periods = 60, tolerance = 0.1} or false.

The loop is ``u = -n(y)``; the kind finds every harmonic-balance solution in
the box (scan with the winding-number check), classifies each by Loeb's
criterion, re-evaluates it with the frequency response from python-control
and the element's sampled first harmonic, and simulates the nonlinear loop
from outside the stable cycle. The simulated fundamental must match the
prediction within ``tolerance`` (relative): the describing function's
approximation, not a numerical error, sets that tolerance.
"""

import math
import time

import numpy as np

from ..errors import ProblemFileError
from ..problems import fields
from ..problems.result import Result, table
from .common import check, result_base, verdict
from ..design import nonlinear_loop as nl

#: |1 + N L| of the cross-check: the sampled first harmonic is a 4096-point sum,
#: exact to ~1e-12 for continuous elements, ~1/4096 near a relay's switching jump.
CROSS_TOL = 1e-3
#: Amplitude ratio between the last two quarters of a run above which it is sustained.
SUSTAINED = 0.98


def validate(design, model, params, path, kind):
    """The validated design of a user's continuous loop (see the module docstring)."""
    from . import harmonic_balance as hb

    if getattr(model, "sampling_period", lambda p: None)(params) is not None:
        raise ProblemFileError(f"{kind} needs a continuous plant (this one has dt)", path,
                               "model.dt")
    fields.no_unknown(design, {"nonlinearity", "input", "output", "box", "grid", "initial",
                               "starts", "simulate"}, "design", path)
    out, size, hysteresis = _loop(design, model, path, kind)
    out.update({
        "box": hb.validate_box(design.get("box", {}),
                                {"omega": [0.01, 100.0],
                                 "amplitude": [max(1e-3 * size, 1.001 * hysteresis),
                                               1e3 * size]}, path),
        "grid": fields.integer(design.get("grid", 160), "design.grid", path, 8, 2000),
        "initial": (hb.validate_point(design["initial"], "design.initial", path)
                    if "initial" in design else None),
        "starts": [hb.validate_point(s, f"design.starts[{i}]", path)
                   for i, s in enumerate(hb.list_of(design.get("starts", []), "design.starts",
                                                   path))]})
    _hysteresis_below_box(out, hysteresis, path)
    sim = design.get("simulate", {})
    if sim is False:
        out["simulate"] = None
    else:
        sim = fields.table(sim, "design.simulate", path)
        fields.no_unknown(sim, {"periods", "tolerance"}, "design.simulate", path)
        out["simulate"] = {
            "periods": fields.integer(sim.get("periods", 60), "design.simulate.periods", path,
                                      8, 2000),
            "tolerance": fields.number(sim.get("tolerance", 0.1), "design.simulate.tolerance",
                                       path, 0.0, True, 1.0)}
    return out


def _loop(design, model, path, kind):
    """The element, input and output of a user's loop: (design entries, element size,
    relay hysteresis)."""
    from .lqr import require_state_space
    from ..design.nonlinear_loop import ELEMENTS, element_size

    require_state_space(model, kind, path)
    if "nonlinearity" not in design:
        raise ProblemFileError('missing: the element in the loop, e.g. {type = "saturation", '
                               'limit = 1.0} (the CMG friction loop needs model lst)', path,
                               "design.nonlinearity")
    spec = fields.table(design["nonlinearity"], "design.nonlinearity", path)
    element = fields.string(spec.get("type"), "design.nonlinearity.type", path, sorted(ELEMENTS))
    defaults = ELEMENTS[element][1]
    fields.no_unknown(spec, {"type", *defaults}, "design.nonlinearity", path)
    values = {}
    for key, default in defaults.items():
        zero_ok = key == "hysteresis"
        values[key] = fields.number(spec.get(key, default), f"design.nonlinearity.{key}", path,
                                    0.0, not zero_ok, 1e12)
    inputs = list(getattr(model, "INPUT_NAMES", ("u",)))
    outputs = list(getattr(model, "OUTPUTS", ()) or ())
    if not outputs:
        raise ProblemFileError(f"{kind} needs an output for the element to act on (give "
                               "C and outputs)", path, "model.C")
    out = {"nonlinearity": {"type": element, **values},
           "input": fields.string(design.get("input", inputs[0]), "design.input", path, inputs),
           "output": fields.string(design.get("output", outputs[0]), "design.output", path,
                                   outputs)}
    return out, element_size(element, values), values.get("hysteresis", 0.0)


def _hysteresis_below_box(out, hysteresis, path):
    if hysteresis > 0 and out["box"]["amplitude"][0] <= hysteresis:
        raise ProblemFileError(f"must exceed the relay's hysteresis {hysteresis:g} (its N "
                               "jumps there, so the winding-number check cannot count "
                               "across it)", path, "design.box.amplitude[0]")


def solve(problem, kind):
    from ..analysis import harmonic
    from . import harmonic_balance as hb
    from ..design.nonlinear_loop import balance

    d = problem.design
    base = result_base(problem, kind)
    t_start = time.perf_counter()
    A, b, c, dd = nl.loop_matrices(problem.model, problem.model_params, d["input"], d["output"])
    element = nl.make_element(d["nonlinearity"])
    eq = balance(A, b, c, dd, element)
    box = d["box"]
    sc = harmonic.scan(eq, box["omega"], box["amplitude"], d["grid"])
    loeb = [harmonic.loeb(eq, r) for r in sc.roots]
    tables = {"solutions": table(["omega", "amplitude", "stable", "dsigma_dA", "residual",
                                  "period_s"],
                                 [[r.x, r.amplitude, s, ds, r.residual, 2 * math.pi / r.x]
                                  for r, (s, ds) in zip(sc.roots, loeb)])}
    checks = [hb.degree_check(sc)]
    chosen = None
    if d["initial"] is not None:
        chosen, start_check = hb.from_initial(eq, d["initial"], sc.roots, "omega",
                                               [box["omega"], box["amplitude"]])
        checks.append(start_check)
    elif sc.roots:  # the first stable cycle, else the smallest unstable one (a threshold)
        chosen = next((i for i, (s, _) in enumerate(loeb) if s), 0)
    if d["starts"]:
        tables["iterations"] = table(hb.ITERATION_COLUMNS,
                                     hb.iteration_rows(eq, d["starts"], sc.roots))
    if sc.roots:
        checks.append(_cross_check(A, b, c, dd, element, sc.roots))
    simulated = (_simulation_check(A, b, c, element, sc.roots, loeb, d["simulate"])
                 if d["simulate"] and sc.roots else None)
    if simulated:
        tables["simulation"] = table(SIM_COLUMNS, simulated[0])
        checks.append(simulated[1])
    if chosen is None:
        return hb.unsolved(sc, tables, checks, t_start, base)
    root, (stable, dsigma) = sc.roots[chosen], loeb[chosen]
    return Result(
        **verdict(checks),
        gains={"omega": root.x, "amplitude": root.amplitude, "stable": stable},
        cases=hb.solution_cases(sc.roots, loeb),
        objective={"name": "|1 + N(a) L(j omega)| at the solution", "value": root.residual},
        closed_loop={"domain": "s", "dsigma_dA": dsigma, "solutions": len(sc.roots)},
        certificate={"winding_number": sc.winding, "signed_count": sc.degree,
                     "brackets": sc.brackets},
        tables=tables, verification=checks,
        solver={**hb.solver_record(t_start, sc), "element": d["nonlinearity"]["type"]}, **base)


def _cross_check(A, b, c, d, element, roots):
    """Each solution with L from python-control and N from the element driven by a sine."""
    import control

    from ..design.nonlinear_loop import sampled_describing_function

    sys = control.ss(A, b[:, None], c[None, :], [[d]])
    worst = 0.0
    for r in roots:
        L = complex(np.squeeze(sys(1j * r.x)))
        N = complex(sampled_describing_function(element, [r.amplitude])[0])
        worst = max(worst, abs(1 + N * L))
    return check("every solution satisfies 1 + N L = 0 with L from python-control and N "
                 "from the element driven by a sine (4096 samples)", worst <= CROSS_TOL, worst,
                 f"max |1 + N L| = {worst:.2e}")


SIM_COLUMNS = ["y0", "ending", "omega_sim", "amplitude_sim", "fundamental_sim",
               "omega_df", "amplitude_df", "omega_error_pct", "fundamental_error_pct"]


def _simulation_check(A, b, c, element, roots, loeb, options):
    """The nonlinear loop started just outside the largest stable cycle.

    The start is 1.2 times its amplitude, or the geometric mean with the next
    (unstable) cycle above it if that is lower, so that the run must come back
    to the stable cycle: its fundamental and frequency within ``tolerance``.
    Without a stable cycle, :func:`_threshold_check` instead.
    """
    from ..analysis.response import oscillation
    from ..design.nonlinear_loop import simulate

    stable = [r for r, (st, _) in zip(roots, loeb) if st]
    if not stable:
        # a threshold's simulated meaning depends on the element's initial memory
        # (relay side, backlash position): tested for static elements only
        static = element.kind in element.STATIC
        return _threshold_check(A, b, c, element, roots, options) if static else None
    target = max(stable, key=lambda r: r.amplitude)
    above = [r.amplitude for r in roots if r.amplitude > target.amplitude]
    y0 = min([1.2 * target.amplitude] + [math.sqrt(target.amplitude * a) for a in above])
    t, y = simulate(A, b, c, element, nl.cycle_state(A, b, element, target.x, target.amplitude, y0), target.x,
                    periods=options["periods"])
    osc = oscillation(t, y)
    sustained = bool(osc["ratio"] >= SUSTAINED and osc["amplitude"] > 1e-6 * y0)
    tol = options["tolerance"]
    w_err = osc["omega"] / target.x - 1 if sustained else None
    a_err = osc["fundamental"] / target.amplitude - 1 if sustained else None
    ok = sustained and abs(w_err) <= tol and abs(a_err) <= tol
    row = [y0, "sustained" if sustained else "decays", osc["omega"], osc["amplitude"],
           osc["fundamental"], target.x, target.amplitude,
           None if w_err is None else 100 * w_err, None if a_err is None else 100 * a_err]
    detail = (f"started at y = {y0:.4g}: " + (f"sustained, omega {100 * w_err:+.2f} %, "
                                              f"fundamental {100 * a_err:+.2f} %"
                                              if sustained else "decayed"))
    return [row], check(f"the simulated loop returns to the stable cycle (omega and "
                        f"fundamental within {100 * tol:g} %)", ok, a_err, detail)


def _threshold_check(A, b, c, element, roots, options):
    """Only unstable cycles: a run started at 0.8 times the smallest must not sustain
    an oscillation (inside the threshold the loop settles)."""
    from ..analysis.response import oscillation
    from ..design.nonlinear_loop import simulate

    target = min(roots, key=lambda r: r.amplitude)
    y0 = 0.8 * target.amplitude
    t, y = simulate(A, b, c, element, nl.cycle_state(A, b, element, target.x, target.amplitude, y0), target.x,
                    periods=options["periods"])
    osc = oscillation(t, y)
    settles = bool(osc["ratio"] < SUSTAINED or osc["amplitude"] <= 1e-6 * y0)
    row = [y0, "decays" if settles else "sustained", osc["omega"], osc["amplitude"],
           osc["fundamental"], target.x, target.amplitude, None, None]
    return [row], check("inside the unstable cycle the simulated loop settles", settles,
                        osc["ratio"], f"started at y = {y0:.4g}: amplitude ratio of the last "
                                      f"two quarters {osc['ratio']:.3g}")
