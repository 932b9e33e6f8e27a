"""Problem kinds of the LST loop with CMG Dahl friction (Kuo & Singh 1974, chapters 1, 7).

``limit-cycle``
    All solutions (omega, A) of 1 + N(A) G(j omega) = 0 in a box, each
    classified by Loeb's criterion, the iterations from given starts (Figs.
    7-1, 7-2), continuation in gamma (Fig. 7-4) and a nonlinear simulation
    against the prediction.
``limit-cycle-discrete``
    The same for 1 + N(A, phi, n) G(T, n) = 0 with both samplers, continuation
    in n and phi (Figs. 7-5 ... 7-11) and the curves of Figs. 7-12, 7-13.

Shared design keys: ``gamma`` (1/(ft lb rad)) and the gains, ``G`` (4 numbers)
or ``law`` (A, B, C). The sampling-period kind is in :mod:`.sampling_period`,
the simulation kind in :mod:`.friction_simulation`.
"""

import math
import time

import numpy as np

from ..errors import ProblemFileError
from ..problems import fields
from ..analysis.response import oscillation
from ..problems.result import Result, table
from .common import KindBase, check, earned, gain_from_design, result_base, verdict
from ..models.lst import limit_cycle as lc
from .harmonic_balance import (ITERATION_COLUMNS, SAME_ROOT, degree_check, from_initial,
                               iteration_rows, list_of, solution_cases,
                               solver_record, unsolved, validate_box, validate_gamma,
                               validate_point)

class LimitCycleKind(KindBase):
    """``limit-cycle``: continuous describing-function solutions of the LST friction loop.

    ``[design]``: ``gamma`` (default 1.38e7), ``G`` or ``law``, ``initial`` =
    [omega0, A0] (optional), ``box`` = {omega = [0.01, 100] rad/s, amplitude =
    [1e-12, 1e-3] rad}, ``grid`` (points per axis of the scan, default 160),
    ``starts`` = [[omega0, A0], ...] (iteration table), ``gammas`` (continuation
    from the stable solution), ``simulate`` = {t_end = 30, theta_v0 = [1e-10,
    5e-8]} (initial attitudes, rad) or false.
    """

    KIND = "limit-cycle"
    VERIFIED_STATUSES = ("optimal", "infeasible")

    @staticmethod
    def validate_design(design, model, params, path):
        if "nonlinearity" in design or model.NAME != "lst":
            from . import nonlinear_loop

            return nonlinear_loop.validate(design, model, params, path,
                                                LimitCycleKind.KIND)
        fields.no_unknown(design, {"gamma", "G", "law", "initial", "box", "grid", "starts",
                                   "gammas", "simulate"}, "design", path)
        G, law = gain_from_design(design, path, model=model)
        out = {"gamma": validate_gamma(design, path, 1.38e7), "G": G, "law": law,
               "box": validate_box(design.get("box", {}),
                                   {"omega": [0.01, 100.0], "amplitude": [1e-12, 1e-3]}, path),
               "grid": fields.integer(design.get("grid", 160), "design.grid", path, 8, 2000),
               "initial": (validate_point(design["initial"], "design.initial", path)
                           if "initial" in design else None),
               "starts": [validate_point(s, f"design.starts[{i}]", path)
                          for i, s in enumerate(list_of(design.get("starts", []), "design.starts",
                                                      path))],
               "gammas": [fields.number(g, f"design.gammas[{i}]", path, 0.0, True, 1e15)
                          for i, g in enumerate(list_of(design.get("gammas", []), "design.gammas",
                                                      path))]}
        out["simulate"] = _validate_simulate(design.get("simulate", {}), path)
        return out

    @staticmethod
    def solve(problem):
        from ..analysis import harmonic

        if "nonlinearity" in problem.design:
            from . import nonlinear_loop

            return nonlinear_loop.solve(problem, LimitCycleKind.KIND)
        params, d = problem.model_params, problem.design
        base = result_base(problem, LimitCycleKind.KIND)
        t_start = time.perf_counter()
        balance = lc.continuous_balance(params, d["G"], d["gamma"])
        box = d["box"]
        sc = harmonic.scan(balance, box["omega"], box["amplitude"], d["grid"])
        loeb = [harmonic.loeb(balance, r) for r in sc.roots]
        solutions = [[r.x, r.amplitude, s, ds, r.residual, 2 * math.pi / r.x]
                     for r, (s, ds) in zip(sc.roots, loeb)]
        tables = {"solutions": table(["omega", "amplitude", "stable", "dsigma_dA", "residual",
                                      "period_s"], solutions)}
        checks = [degree_check(sc)]
        chosen = None
        if d["initial"] is not None:
            chosen, start_check = from_initial(balance, d["initial"], sc.roots, "omega",
                                               [box["omega"], box["amplitude"]])
            checks.append(start_check)
        elif any(s for s, _ in loeb):
            chosen = next(i for i, (s, _) in enumerate(loeb) if s)
        if d["starts"]:
            tables["iterations"] = table(ITERATION_COLUMNS,
                                         iteration_rows(balance, d["starts"], sc.roots))
        if sc.roots:
            checks.append(_independent_check(params, d, sc.roots))
        if chosen is None:
            return unsolved(sc, tables, checks, t_start, base)
        root, (stable, dsigma) = sc.roots[chosen], loeb[chosen]
        if d["gammas"]:
            tables["continuation_gamma"] = table(
                ["gamma", "omega", "amplitude", "converged", "iterations"],
                [[g, r.x, r.amplitude, r.converged, r.iterations] for g, r in harmonic.continuation(
                    lambda g: lc.continuous_balance(params, d["G"], g), d["gammas"],
                    [root.x, root.amplitude])])
        if d["simulate"]:
            sim_rows, sim_checks = _simulation_check(params, d, sc.roots, loeb)
            tables["simulation"] = table(SIM_COLUMNS, sim_rows)
            checks += sim_checks
        return Result(
            **verdict(checks),
            gains={"omega": root.x, "amplitude": root.amplitude, "stable": stable},
            cases=solution_cases(sc.roots, loeb),
            objective={"name": "|1 + N(A) G(j omega)| at the solution", "value": root.residual},
            closed_loop={"domain": "s", "dsigma_dA": dsigma, "solutions": len(sc.roots),
                         "linearised_poles": lc.linearised_poles(params, d["G"], d["gamma"])},
            certificate={"winding_number": sc.winding, "signed_count": sc.degree,
                         "brackets": sc.brackets},
            tables=tables, verification=checks, solver=solver_record(t_start, sc), **base)


def _validate_simulate(value, path):
    if value is False:
        return None
    table_ = fields.table(value, "design.simulate", path)
    fields.no_unknown(table_, {"t_end", "theta_v0"}, "design.simulate", path)
    return {"t_end": fields.number(table_.get("t_end", 30.0), "design.simulate.t_end", path,
                                   0.0, True, fields.LIMITS["time"]),
            "theta_v0": fields.number_list(list_of(table_.get("theta_v0", [1e-10, 5e-8]),
                                                 "design.simulate.theta_v0", path),
                                           "design.simulate.theta_v0", path, None, 1e-300, 1.0)}


def _independent_check(params, d, roots):
    """Each solution again with G from python-control and N by quadrature."""
    import control

    from ..analysis import describing
    from ..models import lst

    A_cl, b, c = lst.friction_loop(params, d["G"])
    sys = control.ss(A_cl, b[:, None], c[None, :], 0.0)
    worst = 0.0
    for r in roots:
        g = complex(np.squeeze(sys(1j * r.x)))
        n = complex(describing.dahl_quadrature(r.amplitude, d["gamma"], params["t_gfo"], 200)[0])
        worst = max(worst, abs(1 + n * g))
    return check("every solution satisfies 1 + N G = 0 with G from python-control and N by "
                 "quadrature", worst <= 1e-8, worst, f"max |1 + N G| = {worst:.2e}")


SIM_COLUMNS = ["theta_v0", "peak_theta_g", "expected", "ending", "omega_sim",
               "amplitude_sim", "fundamental_sim", "third_harmonic", "omega_df", "amplitude_df",
               "omega_error_pct", "fundamental_error_pct"]


def _simulation_check(params, d, roots, loeb):
    """The nonlinear loop from each theta_V(0) against the describing-function picture.

    Expected: a run whose gimbal excursion stays below the smallest unstable cycle
    dies out (the small-amplitude loop is stable inside it); any other run ends on
    the stable cycle if one is predicted. The stable cycle's (omega, A) are compared
    with the simulated theta_G oscillation (amplitude and rate of the last quarter).
    """
    from ..models.lst import friction_sim

    s = d["simulate"]
    stable = [r for r, (st, _) in zip(roots, loeb) if st]
    unstable = [r.amplitude for r, (st, _) in zip(roots, loeb) if not st]
    threshold = min(unstable, default=math.inf)
    rows, ok = [], True
    t_end = lc.simulation_length(params, d["G"], d["gamma"], s["t_end"])
    for theta_v0 in s["theta_v0"]:
        sim = friction_sim.simulate(params, d["G"], d["gamma"], t_end=t_end, theta_v0=theta_v0,
                                    points=max(4001, int(200 * t_end)))
        osc = oscillation(sim.t, sim.signals["theta_g"])
        peak = float(np.abs(sim.signals["theta_g"]).max())
        ending = friction_sim.outcome(sim, theta_v0)
        sustained = ending == "sustained"
        expected = "sustained" if stable and peak >= threshold else "decays"
        ok &= ending == expected
        ref = stable[0] if stable else None
        rows.append([theta_v0, peak, expected, ending, osc["omega"], osc["amplitude"],
                     osc["fundamental"], osc["third_harmonic"],
                     ref.x if ref else None, ref.amplitude if ref else None,
                     100 * (osc["omega"] / ref.x - 1) if ref and sustained else None,
                     100 * (osc["fundamental"] / ref.amplitude - 1) if ref and sustained
                     else None])
    return rows, [check("each simulation ends as the describing function predicts (decays inside "
                        "the unstable cycle, else reaches the stable one)", ok, len(rows),
                        "; ".join(f"theta_V(0) = {r[0]:g}: {r[3]}" for r in rows))]


class LimitCycleDiscreteKind(KindBase):
    """``limit-cycle-discrete``: discrete describing-function solutions (two samplers).

    ``[design]``: ``gamma``, ``G`` or ``law``, ``n`` (>= 2), ``phi_deg`` (default
    0), ``initial`` = [T0, A0] (optional), ``box`` = {T = [0.005, 3] s, amplitude
    = [1e-10, 1e-3] rad}, ``grid`` (default 160), ``continuation`` = [{n, phi_deg,
    initial}, ...] (n or phi_deg a list: the sequence followed), ``curves`` =
    {n_phi = [3, 10], phi_points = 9, n_zero = [10, 100]} (Figs. 7-12, 7-13; optional).

    With ``nonlinearity`` (or on another model than ``lst``): a user's sampled
    loop, :mod:`.sampled_nonlinear_loop`.
    """

    KIND = "limit-cycle-discrete"
    VERIFIED_STATUSES = ("optimal", "infeasible")

    @staticmethod
    def validate_design(design, model, params, path):
        if "nonlinearity" in design or model.NAME != "lst":
            from . import sampled_nonlinear_loop

            return sampled_nonlinear_loop.validate(design, model, params, path)
        fields.no_unknown(design, {"gamma", "G", "law", "n", "phi_deg", "initial", "box", "grid",
                                   "continuation", "curves"}, "design", path)
        G, law = gain_from_design(design, path, model=model)
        out = {"gamma": validate_gamma(design, path, 1.38e7), "G": G, "law": law,
               "n": _order(design.get("n", 20), "design.n", path),
               "phi_deg": fields.number(design.get("phi_deg", 0.0), "design.phi_deg", path,
                                        maximum=360.0),
               "box": validate_box(design.get("box", {}),
                                   {"T": [0.005, 3.0], "amplitude": [1e-10, 1e-3]}, path),
               "grid": fields.integer(design.get("grid", 160), "design.grid", path, 8, 2000),
               "initial": (validate_point(design["initial"], "design.initial", path)
                           if "initial" in design else None)}
        if out["box"]["T"][1] > fields.LIMITS["time"]:
            raise ProblemFileError(f"must be <= {fields.LIMITS['time']:g} s", path, "design.box.T")
        if out["n"] == 2 and abs(math.cos(math.radians(out["phi_deg"]))) < 1e-9:
            raise ProblemFileError("n = 2 with phi = 90 deg samples the input at its zeros",
                                   path, "design.phi_deg")
        runs = []
        for i, item in enumerate(fields.table_list(design.get("continuation", []),
                                                   "design.continuation", path)):
            key = f"design.continuation[{i}]"
            fields.no_unknown(item, {"n", "phi_deg", "initial"}, key, path)
            ns = item.get("n", out["n"])
            phis = item.get("phi_deg", 0.0)
            ns = [_order(v, f"{key}.n", path) for v in (ns if isinstance(ns, list) else [ns])]
            phis = [fields.number(v, f"{key}.phi_deg", path, maximum=360.0)
                    for v in (phis if isinstance(phis, list) else [phis])]
            if len(ns) > 1 and len(phis) > 1:
                raise ProblemFileError("continue in n or in phi_deg, not both", path, key)
            runs.append({"n": ns, "phi_deg": phis,
                         "initial": validate_point(item.get("initial"), f"{key}.initial", path)})
        out["continuation"] = runs
        curves = design.get("curves")
        if curves is not None:
            c = fields.table(curves, "design.curves", path)
            fields.no_unknown(c, {"n_phi", "phi_points", "n_zero"}, "design.curves", path)
            n_phi = [_order(v, "design.curves.n_phi", path) for v in c.get("n_phi", [3, 10])]
            n_zero = [_order(v, "design.curves.n_zero", path) for v in c.get("n_zero", [10, 100])]
            if len(n_phi) != 2 or len(n_zero) != 2 or n_phi[0] < 3 or n_zero[0] < 3:
                raise ProblemFileError("n_phi and n_zero are [first, last] orders >= 3", path,
                                       "design.curves")
            out["curves"] = {"n_phi": n_phi, "n_zero": n_zero,
                             "phi_points": fields.integer(c.get("phi_points", 9),
                                                          "design.curves.phi_points", path, 2, 60)}
        else:
            out["curves"] = None
        return out

    @staticmethod
    def solve(problem):
        from ..analysis import harmonic

        if "nonlinearity" in problem.design:
            from . import sampled_nonlinear_loop

            return sampled_nonlinear_loop.solve(problem)
        params, d = problem.model_params, problem.design
        base = result_base(problem, LimitCycleDiscreteKind.KIND)
        t_start = time.perf_counter()
        loop = lc.sampled_loop(params, d["G"])
        phi = math.radians(d["phi_deg"])
        tables, checks = {}, []
        if d["n"] == 2:
            return _order_two(problem, loop, base, t_start)
        balance = lc.discrete_balance(params, d["G"], d["gamma"], d["n"], phi, loop)
        box = d["box"]
        sc = harmonic.scan(balance, box["T"], box["amplitude"], d["grid"])
        tables["solutions"] = table(["T", "amplitude", "frequency_rad_s", "residual"],
                                    [[r.x, r.amplitude, 2 * math.pi / (d["n"] * r.x), r.residual]
                                     for r in sc.roots])
        checks.append(degree_check(sc))
        chosen = None
        if d["initial"] is not None:
            chosen, start_check = from_initial(balance, d["initial"], sc.roots, "T",
                                               [box["T"], box["amplitude"]])
            checks.append(start_check)
        elif sc.roots:
            chosen = 0  # the smallest T: the first oscillation met as T grows
        if sc.roots:
            checks.append(_independent_discrete_check(params, d, sc.roots, phi))
        if d["continuation"]:
            rows = []
            for i, run in enumerate(d["continuation"]):
                seq = ([(n, run["phi_deg"][0]) for n in run["n"]] if len(run["n"]) > 1 else
                       [(run["n"][0], p) for p in run["phi_deg"]])
                path = harmonic.continuation(
                    lambda k: lc.discrete_balance(params, d["G"], d["gamma"], seq[k][0],
                                                  math.radians(seq[k][1]), loop),
                    list(range(len(seq))), run["initial"], substeps=1)
                for k, r in path:
                    rows.append([i, seq[k][0], seq[k][1], r.history[0][0], r.history[0][1], r.x,
                                 r.amplitude, r.converged, r.iterations])
            tables["continuation"] = table(["run", "n", "phi_deg", "T0", "A0", "T", "amplitude",
                                            "converged", "iterations"], rows)
            hybr_worst = _continuation_cross_check(params, d, loop, rows)
            checks.append(check("the quasi-Newton method from each continuation start reaches "
                                "the same solution", hybr_worst <= SAME_ROOT, hybr_worst,
                                f"largest relative difference {hybr_worst:.2e}"))
        if d["curves"]:
            tables.update(_curves(params, d, loop))
        if chosen is None:
            return unsolved(sc, tables, checks, t_start, base)
        root = sc.roots[chosen]
        return Result(
            **verdict(checks),
            gains={"T": root.x, "amplitude": root.amplitude,
                   "frequency": 2 * math.pi / (d["n"] * root.x)},
            cases=solution_cases(sc.roots, n=d["n"]),
            objective={"name": "|1 + N(A, phi, n) G(T, n)| at the solution",
                       "value": root.residual},
            closed_loop={"domain": "z", "n": d["n"], "phi_deg": d["phi_deg"],
                         "solutions": len(sc.roots)},
            certificate={"winding_number": sc.winding, "signed_count": sc.degree,
                         "brackets": sc.brackets},
            tables=tables, verification=checks, solver=solver_record(t_start, sc), **base)


def _order(value, key, path):
    return fields.integer(value, key, path, 2, 10000)


def _independent_discrete_check(params, d, roots, phi):
    """Each solution again: G(z) from python-control's ZOH discretisation, N from the
    stateful Dahl element stepped to its steady loop (:func:`_stepped_discrete_df`)."""
    import control

    from ..models import lst

    A, B = lst.friction_plant(params)
    L, k_f = lst.friction_feedback(params, d["G"])
    n, worst = d["n"], 0.0
    z = np.exp(2j * math.pi / n)
    for r in roots:
        sysd = control.c2d(control.ss(A, B, np.eye(5), 0.0), r.x, "zoh")
        Phi = sysd.A - sysd.B[:, :1] @ L[None, :]
        gam = -(sysd.B[:, 1] + sysd.B[:, 0] * k_f)
        g = control.ss(Phi, gam[:, None], np.eye(5)[2:3], 0.0, r.x)
        G = complex(np.squeeze(g(z)))
        N = complex(_stepped_discrete_df(r.amplitude, phi, n, d["gamma"], params["t_gfo"]))
        worst = max(worst, abs(1 + N * G))
    return check("every solution satisfies 1 + N G = 0 with G from python-control (c2d, zoh) "
                 "and N from the stepped Dahl element", worst <= 1e-7, worst,
                 f"max |1 + N G| = {worst:.2e}")


def _stepped_discrete_df(amplitude, phi, n, gamma, t0, periods=200):
    """N(A, phi, n) from the stateful Dahl element (independent of the steady-loop formula).

    The element is rate independent, so stepping it through the sample phases and the
    turning points psi = 0, pi of each period is exact; 200 periods from rest reach the
    steady loop (the transient shrinks by ((T0 - T_m)/(T0 + T_m))^2 per half period).
    """
    from ..analysis import describing

    samples = (2 * math.pi * np.arange(n) / n + phi) % (2 * math.pi)
    phases = np.unique(np.concatenate([samples, [0.0, math.pi]]))
    element = describing.DahlElement(gamma, t0)
    out = {}
    for period in range(periods):
        for p in phases:
            y = element(amplitude * math.cos(p))
            if period == periods - 1:
                out[p] = y
    x = amplitude * np.cos(2 * math.pi * np.arange(n) / n + phi)
    y = np.array([out[p] for p in samples])
    return describing.sampled_ratio(y, x)


def _continuation_cross_check(params, d, loop, rows):
    from ..analysis import harmonic

    worst = 0.0
    for _, n, phi_deg, T0, A0, T, A, converged, _ in rows:
        if not converged:
            continue
        balance = lc.discrete_balance(params, d["G"], d["gamma"], n, math.radians(phi_deg), loop)
        q = harmonic.quasi_newton(balance, [T0, A0])
        worst = max(worst, abs(q.x / T - 1), abs(q.amplitude / A - 1)) if q.converged else 1.0
    return worst


def _curves(params, d, loop):
    """Figs. 7-12 (n_phi orders, phi over its range) and 7-13 (n_zero orders, phi = 0)."""
    from ..analysis import describing, harmonic

    box, c = d["box"], d["curves"]
    rows_phi, rows_zero = [], []
    for n in range(c["n_phi"][0], c["n_phi"][1] + 1):
        for phi in np.linspace(0.0, describing.phi_range(n), c["phi_points"]):
            sc = harmonic.scan(lc.discrete_balance(params, d["G"], d["gamma"], n, phi, loop),
                               box["T"], box["amplitude"], 120)
            rows_phi += [[n, math.degrees(phi), r.x, r.amplitude, 2 * math.pi / (n * r.x)]
                         for r in sc.roots]
    for parity in (0, 1):
        first = c["n_zero"][0] + ((c["n_zero"][0] + parity) % 2)
        sc = harmonic.scan(lc.discrete_balance(params, d["G"], d["gamma"], first, 0.0, loop),
                           box["T"], box["amplitude"], 120)
        if not sc.roots:
            continue
        top = max(sc.roots, key=lambda r: r.amplitude)
        orders = list(range(first, c["n_zero"][1] + 1, 2))
        for n, r in harmonic.continuation(
                lambda n: lc.discrete_balance(params, d["G"], d["gamma"], n, 0.0, loop), orders,
                [top.x, top.amplitude], substeps=1):
            if r.converged:
                rows_zero.append([n, r.x, r.amplitude, 2 * math.pi / (n * r.x)])
    rows_zero.sort()
    columns = ["T", "amplitude", "frequency_rad_s"]
    return {"curve_phi": table(["n", "phi_deg", *columns], rows_phi),
            "curve_n": table(["n", *columns], rows_zero)}


def _order_two(problem, loop, base, t_start):
    """n = 2: N and G(T, -1) are real, so the solutions form curves in (T, A).

    A solution exists at T exactly when -1/G(T, -1) lies in the range (0, gamma T0^2)
    of N; the intervals of T where it does are reported, with A at the interval's
    lower end (the onset, where A -> 0 as the small-amplitude loop loses stability
    through z = -1).
    """
    from scipy.optimize import brentq

    params, d = problem.model_params, problem.design
    k = lc.small_amplitude_stiffness(params, d["gamma"])
    response = loop.response(2)
    lo, hi = d["box"]["T"]
    T = np.geomspace(lo, hi, d["grid"] * 4)
    margin = -k * response(T).real - 1.0  # > 0 where a solution exists
    edges = np.flatnonzero(np.diff(np.sign(margin)) != 0)
    crossings = [brentq(lambda t: -k * response([t])[0].real - 1.0, T[i], T[i + 1], xtol=1e-14)
                 for i in edges]
    rows = [[t, "onset" if margin[i + 1] > 0 else "end"] for t, i in zip(crossings, edges)]
    tables = {"intervals": table(["T", "edge"], rows)}
    onsets = [t for t, kind in rows if kind == "onset"] + ([lo] if margin[0] > 0 else [])
    solver = {"name": "grid + brentq", "time_s": time.perf_counter() - t_start}
    if not onsets:
        # the grid said never; a 4 times denser grid, offset from it, must agree
        dense = np.geomspace(lo, hi, d["grid"] * 16 + 1)
        worst = float(np.max(-k * response(dense).real - 1.0))
        checks = [check("a denser T grid finds no T where -1/G(T, -1) is in the range of N",
                        worst <= 0.0, worst, f"largest margin {worst:.3g}")]
        return Result(**earned("infeasible", checks, "n = 2: no T in the box where "
                                "-1/G(T, -1) is in the range of N"),
                      tables=tables, verification=checks, solver=solver, **base)
    onset = min(onsets)
    if onset == lo and margin[0] > 0:
        # solutions from the lower end of the box on: confirm the margin there directly
        at_lo = float(-k * response([lo])[0].real - 1.0)
        checks = [check("solutions exist at the lower end of the box: -1/G(T, -1) is in the "
                        "range of N", at_lo > 0, at_lo, f"margin {at_lo:.3g} at T = {lo:g} s")]
    else:
        # independent route: eigenvalues of the two-sampler loop with the small-amplitude
        # spring k = gamma T0^2 (conserved mode removed) have a root at z = -1
        from ..models import lst

        F = lst.spring_loop(params, d["G"], k, 2, [onset])[0]
        Q = lc.momentum_free_basis(params)
        distance = float(np.min(np.abs(np.linalg.eigvals(Q.T @ F @ Q) + 1.0)))
        checks = [check("the onset is where the small-amplitude loop has a root at z = -1 "
                        "(eigenvalues)", distance <= 1e-6, distance,
                        f"min |z + 1| = {distance:.1e} at T = {onset:.6g} s")]
    return Result(**earned("optimal", checks, "n = 2: the solutions form curves; T is the "
                            "onset (A -> 0)"),
                  gains={"T": onset, "amplitude": 0.0, "frequency": math.pi / onset},
                  tables=tables, solver=solver, verification=checks, **base)
