"""Problem kind ``min-spectral-radius``: tune model parameters for the smallest
closed-loop spectral radius, verified independently (see :mod:`redesign.design.spectral`).

``[design]`` keys
-----------------
variables : list of str
    Model parameters to tune (1 to 3), e.g. ``["lag_over_taurod", "tau_th"]``.
bounds : table
    ``{name = [low, high]}`` for every variable.
starts_per_axis : int, default 4
    IPOPT starts per variable (a lattice in the box); beyond 16 starts in
    all, 16 points of a Halton sequence instead. With one variable, IPOPT
    starts from the best ``starts_per_axis`` local minima of the dense grid.
grid : list of int, default 20001 (one variable) or 301 per axis
    Dense verification grid.
random_starts : int, default 6
    Random Nelder-Mead starts of the verification.
"""

import time

import numpy as np

from ..errors import ParameterError, ProblemFileError, SolverError
from ..problems import fields
from ..problems.result import Result, table
from .common import result_base, verdict
from ..design.sensitivity import recommended_rounding, sensitivity_table
from ..design import spectral

KIND = "min-spectral-radius"
#: The spectral-radius kinds tune parameters of a model with a closed-loop matrix F(x).
MODEL_NEEDS = ("characteristic_coefficients", "closed_loop_matrices")
KEYS = {"variables", "bounds", "starts_per_axis", "grid", "random_starts"}
DEFAULT_GRID = {1: 20001, 2: 301, 3: 41}


def validate_design(design, model, params, path):
    """Check the ``[design]`` table; return it with defaults filled in."""
    fields.no_unknown(design, KEYS, "design", path)
    variables = design.get("variables")
    if not isinstance(variables, list) or not 1 <= len(variables) <= 3:
        raise ProblemFileError("must be a list of 1 to 3 parameter names", path,
                               "design.variables")
    for i, name in enumerate(variables):
        fields.string(name, f"design.variables[{i}]", path, list(model.PARAMETERS))
    if len(set(variables)) != len(variables):
        raise ProblemFileError("lists a parameter twice", path, "design.variables")
    bounds_table = fields.table(design.get("bounds", {}), "design.bounds", path)
    fields.no_unknown(bounds_table, set(variables), "design.bounds", path)
    bounds = []
    for name in variables:
        if name not in bounds_table:
            raise ProblemFileError("missing bounds of a design variable", path,
                                   f"design.bounds.{name}")
        low, high = fields.interval(bounds_table[name], f"design.bounds.{name}", path)
        for end in (low, high):
            try:
                model.validate({**params, name: end})
            except ParameterError as exc:  # a bound outside the model's range
                raise ProblemFileError(f"bound {end:g} is invalid: {exc.args[0]}", path,
                                       f"design.bounds.{name}") from None
        bounds.append((low, high))
    n = len(variables)
    grid = design.get("grid", [DEFAULT_GRID[n]] * n)
    if not isinstance(grid, list) or len(grid) != n:
        raise ProblemFileError(f"must be a list of {n} integers", path, "design.grid")
    grid = [fields.integer(g, f"design.grid[{i}]", path, 3, 200001) for i, g in enumerate(grid)]
    if int(np.prod(grid)) > fields.BUDGETS["grid_points"]:
        raise ProblemFileError(f"more than {fields.BUDGETS['grid_points']:.0e} grid points",
                               path, "design.grid")
    return {
        "variables": list(variables),
        "bounds": bounds,
        "starts_per_axis": fields.integer(design.get("starts_per_axis", 4),
                                          "design.starts_per_axis", path, 1, 20),
        "grid": grid,
        "random_starts": fields.integer(design.get("random_starts", 6),
                                        "design.random_starts", path, 0, 100),
    }


def _closed_loop(model, params):
    F, _ = model.closed_loop_matrices(params)
    poles = np.linalg.eigvals(F)
    poles = poles[np.lexsort((poles.imag, -np.abs(poles)))]
    return poles


def evaluate(problem, at):
    """Closed loop of ``problem`` at fixed parameter values ``at`` (no optimisation)."""
    params = problem.model.validate({**problem.model_params, **at})
    poles = _closed_loop(problem.model, params)
    rho = float(np.abs(poles).max())
    base = result_base(problem, KIND)
    base["model"]["parameters"] = params
    return Result(
        status="feasible", gains={v: params[v] for v in problem.design["variables"]},
        objective={"name": "spectral_radius", "value": rho},
        closed_loop={"domain": "z", "poles": poles.tolist(), "spectral_radius": rho},
        message="evaluated at fixed values", **base)


def _interval_table(model, params, variable, bounds, x_opt):
    from ..analysis.loci import affine_family, stable_intervals, unit_circle_crossings

    def coefficients(k):
        return model.characteristic_polynomial({**params, variable: k})

    try:
        a, b = affine_family(coefficients)
    except ParameterError:  # not affine in this parameter: no exact interval
        return None, None
    crossings = {round(c["k"], 12): c for c in unit_circle_crossings(a, b)}

    def describe(k):
        c = crossings.get(round(k, 12))
        if c is None:
            return "range end"
        if np.isinf(c["z"].real):
            return "root through infinity"
        if abs(c["z"].imag) < 1e-12:
            return f"real root at z = {c['z'].real:+.0f}"
        return f"complex pair at angle {abs(c['omega']):.4f} rad"

    intervals = stable_intervals(a, b, *bounds)
    rows = [[lo, hi, describe(lo), describe(hi)] for lo, hi in intervals]
    # Closed intervals: an optimum on a bound of the box is inside the (clipped) interval.
    slack = 1e-9 * (bounds[1] - bounds[0])
    inside = any(lo - slack <= x_opt <= hi + slack for lo, hi in intervals)
    return table(["lower", "upper", "crossing_at_lower", "crossing_at_upper"], rows), inside


def mp_coefficients(model, fixed, variables, point):
    """The model's characteristic coefficients in mpmath, ``variables`` set to ``point``."""
    import mpmath

    p = {k: (mpmath.mpf(v) if isinstance(v, float) else v) for k, v in fixed.items()}
    p.update(zip(variables, point))
    return [mpmath.mpf(c) if not isinstance(c, mpmath.mpf) else c
            for c in model.characteristic_coefficients(p, exp=mpmath.exp)]


def extended_radius_at(model, params, variables, x):
    """40-digit spectral radius of the model at ``params`` with ``variables`` = ``x``
    (float64 numbers, as exported)."""
    import mpmath

    from ..analysis.extended import polynomial_radius

    fixed = {k: v for k, v in params.items() if k not in variables}
    with mpmath.workdps(40):
        return float(polynomial_radius(mp_coefficients(
            model, fixed, variables, [mpmath.mpf(float(v)) for v in x])))


def polished_optimum(model, fixed, variables, bounds, x, radius):
    """The optimum polished onto its root coalescence, and the radius of its float64 numbers.

    Returns a dict: ``x`` (float64 gains, polished where the active-root
    structure gives a square system, else the solver's), ``radius`` (the
    spectral radius of exactly those numbers, from their characteristic
    polynomial in 40-digit arithmetic), ``limit`` (the radius at the exact
    coalescence, None without a polish), ``structure``, ``groups``,
    ``resolution`` (relative float64 resolution of the leading root) and a
    ``check`` that the exported numbers reach the limit.
    """
    import mpmath

    from ..analysis.extended import polynomial_radius
    from ..design.polish import coalescence_system, polish

    def coefficients(point):
        return mp_coefficients(model, fixed, variables, point)

    groups = spectral.leading_root_groups(_closed_loop(model, {**fixed, **dict(zip(
        variables, x.tolist()))}))
    free = [name not in {n for n, _, _ in active_bounds(variables, bounds, x)}
            for name in variables]
    structure = "; ".join(f"{g['kind']} x{g['multiplicity']}" for g in groups)
    result = polish(coefficients, x.tolist(), free, radius, groups)
    conditions, unknowns = coalescence_system(groups, sum(free))
    limit, x_out = None, x
    note = (f"not polished: {conditions} coalescence conditions for {unknowns} unknowns"
            if conditions != unknowns else "not polished: Newton did not converge")
    if result is not None:
        candidate = np.array([float(v) for v in result["x"]])
        inside = all(lo <= v <= hi for v, (lo, hi) in zip(candidate, bounds))
        if inside and float(result["radius"]) <= radius * (1 + 1e-6) + 1e-12:
            x_out, limit = candidate, float(result["radius"])
            note = (f"Newton on the coalescence conditions in {50} digits, residual "
                    f"{float(result['residual']):.1e}")
        else:
            note = "polish rejected: it left the box or raised the radius"
    with mpmath.workdps(40):  # the coefficients too: 15-digit ones would split the root
        rho = float(polynomial_radius(coefficients([mpmath.mpf(v) for v in x_out])))
    m = max((g["multiplicity"] for g in groups), default=1)
    # float64 gains cannot sit exactly on an m-fold root: the rounding of the
    # coefficients splits it by about (2.2e-16)**(1/m) (times a constant of order
    # 10 here); that is the resolution of the radius of any float64 numbers
    resolution = 10.0 * 2.2e-16 ** (1.0 / m) if m > 1 else 0.0
    if limit is None:
        check = {"name": "40-digit radius of the exported gains agrees with the solver's",
                 "value": rho, "passed": abs(rho - radius) <= max(1e-6, 3 * resolution) * radius,
                 "detail": f"{rho:.10g} vs {radius:.10g}; {note}"}
    else:
        check = {"name": "40-digit radius of the exported gains is the coalescence limit to "
                         "float64 resolution",
                 "value": rho, "passed": limit <= rho <= limit * (1 + max(1e-9, 3 * resolution)),
                 "detail": f"{rho:.10g} vs limit {limit:.10g} ({structure}; resolution "
                           f"{resolution:.0e})"}
    return {"x": x_out, "radius": rho, "limit": limit, "structure": structure,
            "groups": groups, "resolution": resolution, "check": check, "note": note}


def active_bounds(variables, bounds, x, rel=1e-8):
    """(name, value, "lower" | "upper") of every variable at a bound of the box."""
    out = []
    for name, (lo, hi), value in zip(variables, bounds, np.ravel(x)):
        slack = rel * (hi - lo)
        if value <= lo + slack:
            out.append((name, lo, "lower"))
        elif value >= hi - slack:
            out.append((name, hi, "upper"))
    return out


def solve(problem):
    """Minimise the spectral radius and verify the optimum (status ``optimal`` only then)."""
    model, params, design = problem.model, problem.model_params, problem.design
    variables, bounds = design["variables"], design["bounds"]
    fixed = {k: v for k, v in params.items() if k not in variables}
    base = result_base(problem, KIND)
    t0 = time.perf_counter()
    lattice, starts, grid = design["starts_per_axis"], [], None
    if len(variables) == 1:
        # the dense grid brackets every minimum the verification will look at: IPOPT
        # starts from its best local minima instead of a lattice's cell centres
        grid, starts = spectral.grid_starts(model, fixed, variables[0], bounds[0], lattice,
                                            design["grid"][0])
        lattice = 0 if starts else lattice  # no finite radius on the grid: the lattice
    extra = []
    for attempt in range(2):
        try:
            opt = spectral.minimise_spectral_radius(
                model, fixed, variables, bounds, lattice, extra_starts=starts + extra)
        except SolverError as exc:
            return Result(status="failed", message=str(exc), **base)
        x = np.array([opt.x[v] for v in variables])
        polished = polished_optimum(model, fixed, variables, bounds, x, opt.radius)
        x = polished["x"]
        # the competitors (grid, Nelder-Mead, eigenvalues) are judged against the exact
        # coalescence value where there is one: they evaluate float64 points by eig
        checks, better = spectral.verify_optimum(
            model, fixed, variables, bounds, x, polished["limit"] or polished["radius"],
            design["grid"], design["random_starts"], resolution=polished["resolution"],
            grid=grid)
        checks.append(polished["check"])
        if all(c["passed"] for c in checks) or attempt == 1:
            break
        extra = [better]  # the verification found a better point: restart IPOPT there
    gains = dict(zip(variables, x.tolist()))
    full = {**params, **gains}
    poles = _closed_loop(model, full)
    tables = {"sensitivity": sensitivity_table(
        lambda points: spectral.spectral_radius_at(model, fixed, variables, points), x)}
    recommended = recommended_rounding(tables["sensitivity"], radius := polished["radius"])
    if len(variables) == 1:
        tab, inside = _interval_table(model, fixed, variables[0], bounds[0], x[0])
        if tab is not None:
            tables["stable_interval"] = tab
            if opt.radius < 1.0:
                checks.append({"name": "optimum lies inside an exact stable interval",
                               "value": float(x[0]), "passed": bool(inside),
                               "detail": "unit-circle crossings of the affine family"})
    bound_text = [f"{name} at its {side} bound {value:g}"
                  for name, value, side in active_bounds(variables, bounds, x)]
    outcome = verdict(checks)
    notes = []
    if bound_text:
        notes.append("constrained optimum: " + ", ".join(bound_text))
    if opt.radius >= 1.0:
        notes.append(f"no point of the box is stable: the smallest spectral radius is "
                     f"{opt.radius:.6g} >= 1, the loop is unstable for every choice")
    outcome["message"] = "; ".join(filter(None, [outcome["message"], *notes]))
    return Result(
        **outcome,
        gains=gains,
        objective={"name": "spectral_radius", "value": radius, "limit": polished["limit"],
                   "structure": polished["structure"], "recommended": recommended},
        closed_loop={"domain": "z", "poles": poles.tolist(), "spectral_radius": radius,
                     "active_roots": polished["groups"]},
        certificate={"active_constraints": opt.active_constraints,
                     "active_roots": polished["groups"], "polish": polished["note"],
                     "active_bounds": [{"variable": name, "bound": side, "value": value}
                                       for name, value, side in active_bounds(variables, bounds,
                                                                              x)],
                     "stable": bool(opt.radius < 1.0)},
        tables=tables,
        solver={"name": "ipopt", "time_s": time.perf_counter() - t0,
                "iterations": opt.iterations, "status": opt.solver_status,
                "starts": len(opt.runs), "confirmed_starts": sum(r["confirmed"] for r in opt.runs)},
        verification=checks, **base)


class MinSpectralRadiusKind:
    """``min-spectral-radius``: the smallest closed-loop spectral radius over 1 to 3 tunable
    parameters (module functions :func:`validate_design`, :func:`solve`, :func:`evaluate`)."""

    KIND = KIND
    MODEL_NEEDS = MODEL_NEEDS
    validate_design = staticmethod(validate_design)
    solve = staticmethod(solve)
    evaluate = staticmethod(evaluate)
