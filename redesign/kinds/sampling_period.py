"""Kind ``sampling-period``: the largest T with no predicted self-sustained oscillation (ch. 1).

The prediction is the smaller of two limits: where an equivalent linear loop,
with the friction replaced by a spring k in [0, gamma T0^2], loses stability, and
the smallest T of any discrete describing-function solution (two samplers,
n = 3 ... n_max). Simulations of both sampler models either side of T_max
confirm it.
"""

import math
import time

import numpy as np

from ..errors import ProblemFileError
from ..problems import fields
from ..analysis.response import oscillation
from ..problems.result import Result, table
from ..models.lst import limit_cycle as lc
from .common import KindBase, check, earned, gain_from_design, result_base, verdict
from .harmonic_balance import positive_interval, validate_gamma


class SamplingPeriodKind(KindBase):
    """``sampling-period``: the largest T with no predicted self-sustained oscillation.

    ``[design]``: ``gamma`` (default 1.38e5), ``samplers`` (1 or 2, default 2),
    ``G`` or ``law``, ``T_range`` (default [0.005, 1.0] s), ``n_max`` (highest
    order scanned, default 40), ``phi_points`` (default 7), ``amplitude`` =
    [low, high] rad (default [1e-11, 1e-2]), ``simulate`` = {t_end = 60,
    theta_v0 = 5e-8, margin = 0.05} (runs at (1 -/+ margin) T_max) or false.
    """

    KIND = "sampling-period"
    #: The CMG friction loop exists in the LST model only.
    MODELS = ("lst",)
    VERIFIED_STATUSES = ("optimal", "infeasible")

    @staticmethod
    def validate_design(design, model, params, path):
        fields.no_unknown(design, {"gamma", "samplers", "G", "law", "T_range", "n_max",
                                   "phi_points", "amplitude", "simulate"}, "design", path)
        G, law = gain_from_design(design, path, model=model)
        samplers = design.get("samplers", 2)
        if samplers not in (1, 2) or isinstance(samplers, bool):
            raise ProblemFileError(f"must be 1 or 2; got {samplers!r}", path, "design.samplers")
        T_range = positive_interval(design.get("T_range", [0.005, 1.0]), "design.T_range", path)
        amplitude = positive_interval(design.get("amplitude", [1e-11, 1e-2]), "design.amplitude",
                                      path)
        if T_range[1] > fields.LIMITS["time"]:
            raise ProblemFileError(f"must be <= {fields.LIMITS['time']:g} s", path,
                                   "design.T_range")
        sim = design.get("simulate", {})
        if sim is not False:
            s = fields.table(sim, "design.simulate", path)
            fields.no_unknown(s, {"t_end", "theta_v0", "margin"}, "design.simulate", path)
            sim = {"t_end": fields.number(s.get("t_end", 60.0), "design.simulate.t_end", path,
                                          0.0, True, fields.LIMITS["time"]),
                   "theta_v0": fields.number(s.get("theta_v0", 5e-8), "design.simulate.theta_v0",
                                             path, 0.0, True, 1.0),
                   "margin": fields.number(s.get("margin", 0.05), "design.simulate.margin", path,
                                           0.0, True, 0.5)}
        else:
            sim = None
        return {"gamma": validate_gamma(design, path, 1.38e5), "samplers": samplers, "G": G,
                "law": law, "T_range": T_range, "amplitude": amplitude,
                "n_max": fields.integer(design.get("n_max", 40), "design.n_max", path, 3, 1000),
                "phi_points": fields.integer(design.get("phi_points", 7), "design.phi_points",
                                             path, 1, 60),
                "simulate": sim}

    @staticmethod
    def solve(problem):
        from ..analysis import describing, harmonic

        params, d = problem.model_params, problem.design
        base = result_base(problem, SamplingPeriodKind.KIND)
        t_start = time.perf_counter()
        lo, hi = d["T_range"]
        unsafe = _unsafe_at_lower_end(params, d)
        if unsafe is not None:
            checks, message = unsafe
            return Result(**earned("infeasible", checks, message),
                          closed_loop={"domain": "z", "samplers": d["samplers"]},
                          verification=checks,
                          solver={"name": "linearised loop at the lower end of T_range",
                                  "time_s": time.perf_counter() - t_start}, **base)
        lin, grid_T, radius = _linear_thresholds(params, d, d["samplers"])
        other = _linear_thresholds(params, d, 3 - d["samplers"])[0]
        loop = lc.sampled_loop(params, d["G"])
        from ..progress import stage

        per_n, incomplete = [], 0
        for n in range(3, d["n_max"] + 1):
            stage("describing-function scans", f"n = {n}", d["n_max"] - 2)
            best = None
            for phi in np.linspace(0.0, describing.phi_range(n), d["phi_points"] + 1)[:-1]:
                sc = harmonic.scan(lc.discrete_balance(params, d["G"], d["gamma"], n, phi, loop),
                                   (lo, hi), d["amplitude"], 120)
                incomplete += not sc.complete
                for r in sc.roots:
                    if best is None or r.x < best[1]:
                        best = [n, r.x, r.amplitude, math.degrees(phi)]
            if best:
                per_n.append(best)
        t_df = min((row[1] for row in per_n), default=None)
        candidates = [(t, why) for t, why in (
            (lin["sector"], "an equivalent spring k in [0, gamma T0^2] destabilises the loop"),
            (t_df, "discrete describing-function solution")) if t is not None]
        tables = {"df_solutions": table(["n", "T_min", "amplitude", "phi_deg"], per_n),
                  "linearised": table(["T", "sector_radius"],
                                      [[t, r] for t, r in zip(grid_T, radius)])}
        this, that = f"{d['samplers']} sampler(s)", f"{3 - d['samplers']} sampler(s)"
        summary = [[f"small-amplitude loop (k = gamma T0^2), {this}", lin["small"]],
                   [f"saturated friction (k = 0), {this}", lin["free"]],
                   [f"worst k in [0, gamma T0^2], {this}", lin["sector"]],
                   [f"small-amplitude loop, {that}", other["small"]],
                   [f"worst k in [0, gamma T0^2], {that}", other["sector"]],
                   ["discrete describing function (two samplers), n = 3 .. "
                    f"{d['n_max']}", t_df]]
        checks = [check("every (n, phi) scan passed the degree check", incomplete == 0,
                        incomplete, f"{incomplete} incomplete scans")]
        if not candidates:
            tables["summary"] = table(["prediction", "T_s"], summary)
            return Result(**earned("infeasible", checks,
                                    f"no oscillation predicted for T in [{lo:g}, {hi:g}] s"),
                          tables=tables, verification=checks,
                          solver={"name": "linearised loop + discrete DF scans",
                                  "time_s": time.perf_counter() - t_start}, **base)
        t_max, reason = min(candidates)
        if d["simulate"]:
            rows, sim_checks = _sampling_simulations(params, d, t_max)
            tables["simulation"] = table(["T", "samplers", "ending", "amplitude_theta_v",
                                          "amplitude_theta_g", "omega", "ratio"], rows)
            checks += sim_checks
        tables["summary"] = table(["prediction", "T_s"], summary)
        return Result(
            **verdict(checks),
            gains={"T_max": t_max},
            objective={"name": "largest sampling period without predicted oscillation",
                       "value": t_max, "reason": reason},
            closed_loop={"domain": "z", "samplers": d["samplers"]},
            tables=tables, verification=checks,
            solver={"name": "linearised loop (brentq) + discrete DF scans",
                    "time_s": time.perf_counter() - t_start}, **base)


def _unsafe_at_lower_end(params, d):
    """Checks and message when the loop is already unsafe at the smallest T of the range.

    Then no T of the range is safe: the answer is "none", not the lower end.
    The sector radius (eigenvalues) decides; the Jury test on the
    characteristic polynomial of the same loop, with the conserved mode
    removed, confirms it. Returns None when the lower end is safe.
    """
    from ..analysis.stability import is_schur_stable
    from ..models import lst

    lo, hi = d["T_range"]
    rho, worst_k = lc.sector_radius(params, d["G"], d["gamma"], [lo], d["samplers"])
    if rho[0] < 1.0:
        return None
    F = lst.spring_loop(params, d["G"], float(worst_k[0]), d["samplers"], [lo])[0]
    Q = lc.momentum_free_basis(params)
    jury_unstable = not bool(is_schur_stable(np.real(np.poly(Q.T @ F @ Q)))[()])
    checks = [check("Jury test: the equivalent loop at the lower end of T_range is not "
                    "Schur stable", jury_unstable, float(rho[0]),
                    f"radius {rho[0]:.6g} with k = {worst_k[0]:.6g} ft lb/rad at T = {lo:g} s")]
    message = (f"no safe T in [{lo:g}, {hi:g}] s: at T = {lo:g} s the loop with an equivalent "
               f"spring k = {worst_k[0]:.4g} ft lb/rad already has radius {rho[0]:.4g} >= 1")
    return checks, message


def _threshold(radius, lo, hi):
    """First T in [lo, hi] where ``radius(T)`` (vectorised) reaches 1, by a grid and brentq; or None."""
    from scipy.optimize import brentq

    T = np.geomspace(lo, hi, 200)
    rho = radius(T)
    above = np.flatnonzero(rho >= 1.0)
    if not len(above):
        return None, T, rho
    i = above[0]
    if i == 0:
        return float(lo), T, rho
    return float(brentq(lambda t: radius([t])[0] - 1.0, T[i - 1], T[i], xtol=1e-12)), T, rho


def _linear_thresholds(params, d, samplers):
    """Stability limits in T of the equivalent linear loops (friction -> spring k).

    Returns {name: T or None} for the small-amplitude spring k = gamma T0^2, the
    saturated friction k = 0 and the worst k of the sector [0, gamma T0^2], and
    the grid of the sector radius for the table and plot.
    """
    lo, hi = d["T_range"]
    k_small = lc.small_amplitude_stiffness(params, d["gamma"])
    small = _threshold(lambda T: lc.linearised_radius(params, d["G"], k_small, T, samplers),
                       lo, hi)[0]
    free = _threshold(lambda T: lc.linearised_radius(params, d["G"], 0.0, T, samplers), lo, hi)[0]
    sector, T, rho = _threshold(lambda T: lc.sector_radius(params, d["G"], d["gamma"], T,
                                                           samplers)[0], lo, hi)
    return {"small": small, "free": free, "sector": sector}, T, rho


def _sampling_simulations(params, d, t_max):
    """Both sampler models just below and just above T_max, from theta_V(0)."""
    from ..models.lst import friction_sim

    s = d["simulate"]
    rows = []
    outcome = {}
    from ..progress import stage

    for factor in (1 - s["margin"], 1 + s["margin"]):
        for samplers in (d["samplers"], 3 - d["samplers"]):
            stage("simulations", f"{samplers} sampler(s), T = {t_max * factor:.4g} s", 4)
            T = t_max * factor
            sim = friction_sim.simulate(params, d["G"], d["gamma"], samplers=samplers, T=T,
                                        t_end=s["t_end"], theta_v0=s["theta_v0"])
            osc_v = oscillation(sim.t, sim.signals["theta_v"])
            osc_g = oscillation(sim.t, sim.signals["theta_g"])
            ending = friction_sim.outcome(sim, s["theta_v0"])
            outcome[(factor, samplers)] = ending != "decays"
            rows.append([T, samplers, ending, osc_v["amplitude"], osc_g["amplitude"],
                         osc_g["omega"], osc_g["ratio"]])
    below, above = 1 - s["margin"], 1 + s["margin"]
    return rows, [check(f"simulation ({d['samplers']} sampler(s)): the oscillation dies out at "
                        f"{below:g} T_max and not at {above:g} T_max",
                        not outcome[(below, d["samplers"])] and outcome[(above, d["samplers"])],
                        t_max, f"T_max = {t_max:.6g} s")]
