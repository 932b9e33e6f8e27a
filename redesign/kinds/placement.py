"""Kinds ``pole-placement`` (exact placement, Kuo & Singh 1974 eq. 2-35 ... 2-37) and
``region-placement`` (the minimum-norm gain with every pole in a region), on any plant.

Each class provides ``validate_design`` and ``solve`` for the registry
(:mod:`redesign.problems.registry`); the maths lives in :mod:`redesign.design.placement`
and :mod:`redesign.design.min_norm_placement`.
"""

import numpy as np

from ..errors import InfeasibleDesignError, ProblemFileError, RedesignError, SolverError
from ..problems import fields
from ..problems.result import Result, table
from .common import KindBase, check, plant, pole_text, poles_sorted, result_base, verdict


class PolePlacementKind(KindBase):
    """``pole-placement``: state feedback with given closed-loop poles, on any plant.

    ``[design]``: ``poles`` = [[re, im], ...] (n of them; default for the LST
    -500, -10, -4 +/- j4, Table 2-2), ``cases`` = array of tables
    ``{label, poles}`` tabulated like Table 2-2. One input: exact placement
    through the phase-variable form (eq. 2-35 ... 2-37, repeated poles
    included), cross-checked with ``control.acker`` and ``control.place``.
    Several inputs: ``control.place`` (the gain is not unique; no H).
    """

    KIND = "pole-placement"

    @staticmethod
    def validate_design(design, model, params, path):
        from .lqr import require_state_space
        from ..design.placement import check_pole_set, largest_multiplicity

        require_state_space(model, PolePlacementKind.KIND, path)
        fields.no_unknown(design, {"poles", "cases"}, "design", path)
        A, B = model.state_space(params)
        rank = _controllable_rank(A, B)
        if rank < A.shape[0]:
            raise ProblemFileError(f"(A, B) is not controllable to working precision: its "
                                   f"controllable subspace has dimension {rank} < "
                                   f"{A.shape[0]}, so not every pole can be placed",
                                   path, "model")

        def poles_of(value, key):
            poles = fields.complex_list(value, key, path)
            try:
                poles = list(check_pole_set(poles, model.ORDER))
            except RedesignError as exc:
                raise ProblemFileError(str(exc), path, key) from None
            if B.shape[1] > 1 and largest_multiplicity(poles) > np.linalg.matrix_rank(B):
                raise ProblemFileError("a pole repeated more than rank(B) times cannot be "
                                       "placed with several inputs; separate them slightly",
                                       path, key)
            return poles

        cases = []
        for i, case in enumerate(fields.table_list(design.get("cases", []), "design.cases",
                                                   path)):
            key = f"design.cases[{i}]"
            fields.table(case, key, path)
            fields.no_unknown(case, {"label", "poles"}, key, path)
            cases.append({"label": fields.string(case.get("label"), f"{key}.label", path),
                          "poles": poles_of(case.get("poles"), f"{key}.poles")})
        default = getattr(model, "DEFAULT_POLES", None)
        if "poles" not in design and default is None:
            raise ProblemFileError(f"missing: the {model.ORDER} closed-loop poles", path,
                                   "design.poles")
        return {"poles": poles_of(design.get("poles", default), "design.poles"),
                "cases": cases}

    @staticmethod
    def _place(A, B, poles):
        import control

        from ..design.placement import (largest_multiplicity, place_poles, placement_errors,
                                        pole_tolerance)

        G, H = place_poles(A, B, poles)
        # Judged in 40 digits from the float64 gain (placement_errors): the coefficients
        # of |sI - A + BG| with s scaled by the largest target modulus, to 1e-6 (the
        # float64 rounding of the LST's gain moves them by up to 3e-9: its phase-variable
        # transformation spans 1e-2 .. 1e5); the poles matched as sets, with the
        # tolerance that repeated roots need.
        achieved, coeff, err = placement_errors(A, B, G, poles)
        tol = pole_tolerance(poles, min(coeff, 1e-6))  # what the coefficient check allows
        largest = float(np.max(np.abs(G)))
        checks = [check("characteristic polynomial of A - BG has the target coefficients",
                        coeff <= 1e-6, coeff, f"largest scaled coefficient error {coeff:.1e}"),
                  check("eigenvalues of A - BG are the target poles", err <= tol, err,
                        f"largest relative pole error {err:.1e} (tolerance {tol:.0e})"),
                  check(f"gain within the {fields.LIMITS['gain']:g} limit",
                        largest <= fields.LIMITS["gain"],
                        largest, f"largest |G| entry {largest:.3g}")]
        if np.all(np.real(poles) < 0):
            worst = float(np.max(achieved.real))
            checks.append(check("the closed loop is stable, as the target poles are",
                                worst < 0, worst, f"largest Re s of A - BG: {worst:.3g}"))
        if B.shape[1] == 1:
            routes = [("control.acker", control.acker)]
            if largest_multiplicity(poles) == 1:  # control.place refuses repeated poles
                routes.insert(0, ("control.place", control.place))
            for route, function in routes:
                try:
                    other = np.atleast_2d(function(A, B, poles))
                except (ValueError, np.linalg.LinAlgError):
                    continue  # the route refuses these poles: no cross-check from it
                rel = float(np.linalg.norm(other - G) / np.linalg.norm(G))
                # a different gain passes only if it places the poles no better (40 digits)
                worse = rel > 1e-6 and placement_errors(A, B, other, poles)[2] >= err
                checks.append(check(f"{route} gives the same gain or a less accurate one",
                                    rel <= 1e-6 or worse, rel,
                                    f"relative difference {rel:.1e}" +
                                    (" (its poles are further from the target)" if worse
                                     else "")))
        return G, H, achieved, checks

    @staticmethod
    def solve(problem):
        from .lqr import gain_value

        A, B = plant(problem)
        n, m = B.shape
        d = problem.design
        base = result_base(problem, PolePlacementKind.KIND)
        try:
            G, H, achieved, checks = PolePlacementKind._place(A, B, d["poles"])
        except RedesignError as exc:
            return Result(status="failed", message=str(exc), **base)
        rows = []
        for case in d["cases"]:
            Gc, Hc, _, case_checks = PolePlacementKind._place(A, B, case["poles"])
            checks += [{**c, "name": f"{case['label']}: {c['name']}"} for c in case_checks]
            rows.append([case["label"], ", ".join(pole_text(p) for p in case["poles"]),
                         *([] if Hc is None else Hc.ravel().tolist()), *Gc.ravel().tolist(),
                         *([] if Hc is None else [bool(np.all(Hc > 0))])])
        tables = {}
        if rows:
            if m == 1:
                columns = [*(f"H{j}" for j in range(n)), *(f"K{j}" for j in range(n)),
                           "H_positive"]
            else:
                columns = [f"G{i}{j}" for i in range(m) for j in range(n)]
            tables["cases"] = table(["label", "poles", *columns], rows)
        gains = {"G": gain_value(G)}
        if H is not None:
            gains["H"] = H.ravel().tolist()
        return Result(**verdict(checks),
                      gains=gains,
                      closed_loop={"domain": "s", "poles": poles_sorted(achieved).tolist()},
                      # ch. 2: every H_i > 0 means negative feedback on each phase variable;
                      # a property of the design, not a check of the placement
                      certificate=None if H is None else {"H_positive": bool(np.all(H > 0))},
                      tables=tables,
                      solver={"name": "phase-variable placement (eq. 2-37)" if m == 1
                              else "control.place (Kautsky-Nichols / Tits-Yang)"},
                      verification=checks, **base)


def _controllable_rank(A, B):
    """Dimension of the controllable subspace of (A, B): an orthogonal Krylov basis of
    the pair scaled to unit largest entries (scaling leaves the subspace as it is; no
    powers of A are formed, so entries up to 1e308 do not overflow)."""
    from ..analysis.realisation import controllable_basis

    A, B = (np.asarray(M, float) for M in (A, B))
    A = A / max(float(np.abs(A).max(initial=0.0)), 1e-300)
    B = B / max(float(np.abs(B).max(initial=0.0)), 1e-300)
    return int(controllable_basis(A, B, 1e-10).shape[1])


class RegionPlacementKind(KindBase):
    """``region-placement``: the minimum-norm gain with every pole in a region.

    ``[design]``: ``region`` = {alpha = 1.0, zeta = 0.7, radius = 600.0} (all three
    required)
    (Re s <= -alpha, damping >= zeta, |s| <= radius), ``margin`` (optional
    relative contraction of the region for the design; default: the
    smallest that keeps the exported gain's poles inside, see
    :mod:`redesign.design.min_norm_placement`).

    The LMI design (:func:`redesign.design.placement.region_placement`) proves the region
    reachable and starts the minimisation of ``||G||_F``
    (:func:`redesign.design.min_norm_placement.min_norm_region_gain`). Statuses:
    ``optimal`` (every pole of the exported gain inside the region in 40
    digits, and the verification multistart finds no smaller norm),
    ``feasible`` (the gain is in the region, but the multistart found a
    smaller norm or the minimisation failed: the message says which),
    ``infeasible`` (the LMIs prove the region unreachable), ``failed``.
    """

    KIND = "region-placement"
    VERIFIED_STATUSES = ("optimal", "feasible", "infeasible")

    @staticmethod
    def validate_design(design, model, params, path):
        from .lqr import require_state_space

        require_state_space(model, RegionPlacementKind.KIND, path)
        fields.no_unknown(design, {"region", "margin"}, "design", path)
        if "region" not in design:
            raise ProblemFileError("missing: the region {alpha, zeta, radius}", path,
                                   "design.region")
        region = fields.table(design["region"], "design.region", path)
        fields.no_unknown(region, {"alpha", "zeta", "radius"}, "design.region", path)
        missing = [k for k in ("alpha", "zeta", "radius") if k not in region]
        if missing:  # no silent defaults: a partial table is usually a slip
            raise ProblemFileError(f"missing {' and '.join(missing)}: give alpha, zeta and "
                                   "radius (alpha = 0, zeta = 0 or a radius far beyond the "
                                   "poles leave that bound free)", path, "design.region")
        out = {"alpha": fields.number(region["alpha"], "design.region.alpha", path, 0.0),
               "zeta": fields.number(region["zeta"], "design.region.zeta", path, 0.0),
               "radius": fields.number(region["radius"], "design.region.radius",
                                       path, 0.0, exclusive=True,
                                       maximum=fields.LIMITS["pole"])}
        if out["zeta"] >= 1.0:
            raise ProblemFileError(f"must be < 1; got {out['zeta']:g}", path,
                                   "design.region.zeta")
        if out["alpha"] >= out["radius"]:
            raise ProblemFileError("must be < design.region.radius", path, "design.region.alpha")
        margin = None
        if "margin" in design:
            margin = fields.number(design["margin"], "design.margin", path, 0.0, maximum=0.5)
        return {"region": out, "margin": margin}

    @staticmethod
    def _region_checks(A, B, G, reg, label):
        """Poles of A - BG inside the region, by 40-digit roots and by the region
        conditions on the 40-digit characteristic coefficients (two routes)."""
        import mpmath

        from ..analysis.extended import DIGITS, feedback_coefficients, polynomial_roots
        from ..analysis.stability import region_conditions
        from ..design.region import in_region

        coeffs = feedback_coefficients(A, B, G)
        poles = np.array([complex(z) for z in polynomial_roots(coeffs)])
        inside = in_region(poles, reg["alpha"], reg["zeta"], reg["radius"], tol=0.0)
        with mpmath.workdps(DIGITS):
            values, _ = region_conditions(coeffs, reg["alpha"], reg["zeta"], reg["radius"])
            smallest = float(min(values))
        return poles, [
            check(f"{label}: 40-digit poles of A - BG strictly inside the region", inside.all(),
                  int(inside.sum()), f"{int(inside.sum())} of {poles.size} inside"),
            check(f"{label}: region conditions (Lienard-Chipart) on the 40-digit "
                  "|sI - A + BG| hold", smallest > 0, smallest, f"smallest {smallest:.3g}")]

    @staticmethod
    def solve(problem):
        from .lqr import gain_columns, gain_value, output_step
        from ..design.min_norm_placement import min_norm_region_gain
        from ..design.region import poles_inside
        from ..design.placement import region_placement

        A, B = plant(problem)
        n, m = B.shape
        d = problem.design
        reg = d["region"]
        base = result_base(problem, RegionPlacementKind.KIND)
        try:
            sol = region_placement(A, B, reg["alpha"], reg["zeta"], reg["radius"])
        except SolverError as exc:
            status = "infeasible" if isinstance(exc, InfeasibleDesignError) else "failed"
            return Result(status=status, message=str(exc), **base)
        G_lmi = sol["G"]
        _, checks = RegionPlacementKind._region_checks(A, B, G_lmi, reg, "LMI design")
        lmi_norm = float(np.linalg.norm(G_lmi))
        try:
            best = min_norm_region_gain(A, B, reg["alpha"], reg["zeta"], reg["radius"], G_lmi,
                                        margin=d["margin"])
        except SolverError as exc:
            best, note = None, f"minimum-norm search failed ({exc}); the LMI gain is exported"
        if best is not None:
            G = best["G"]
            poles, more = RegionPlacementKind._region_checks(A, B, G, reg, "minimum-norm gain")
            checks += more
            checks.append(check("minimum-norm gain is no larger than the LMI gain",
                                best["norm"] <= lmi_norm, best["norm"],
                                f"||G||_F {best['norm']:.6g} against {lmi_norm:.6g}"))
            v = best["verification"]
            if v["refuted"]:
                note = (f"the verification found a gain with ||G||_F {v['best']:.10g}, smaller "
                        f"than {best['norm']:.10g}: the exported gain is in the region but not "
                        "the minimum")
            elif not v["conclusive"]:
                note = (f"the verification is inconclusive ({v['checked']}): the exported "
                        "gain is in the region, its minimality unconfirmed")
            elif not best["stationary"]:
                note = (f"the best gain found (||G||_F {best['norm']:.10g}) is in the region, "
                        "but the search ended short of a stationary point (its poles "
                        "coalesce, where the parametrisation by poles and input directions "
                        "is singular): a smaller gain may exist")
            else:
                note = ""
        else:
            G = G_lmi
            poles = np.linalg.eigvals(A - B @ G)
        columns = ["design", *gain_columns(n, m), "norm_G", "poles_in_region",
                   "slowest_decay", "min_damping", "overshoot_pct", "settling_time_s"]
        rows = []
        designs = ([("minimum-norm design", G)] if best is not None else []) + [
            ("LMI region design", G_lmi)] + [
            (f"law {k}", np.array([v[0]])) for k, v in problem.model.CONTROL_LAWS.items()]
        for name, Gc in designs:
            pc = np.linalg.eigvals(A - B @ Gc)
            step = output_step(problem.model, problem.model_params, A, B, Gc)
            metrics = step[1] if step else {"overshoot_pct": None, "settling_time_s": None}
            # in 40 digits: float64 eigenvalues of coalescing poles carry ~1e-4 error
            rows.append([name, *Gc.ravel().tolist(), float(np.linalg.norm(Gc)),
                         poles_inside(A, B, Gc, (reg["alpha"], reg["zeta"], reg["radius"]))[1],
                         float(-pc.real.max()), float((-pc.real / np.abs(pc)).min()),
                         metrics["overshoot_pct"], metrics["settling_time_s"]])
        ok = all(c["passed"] for c in checks)
        if not ok:
            status = "failed"
        elif best is None or note:
            status = "feasible"
        else:
            status = "optimal"
        objective = {"name": "gain_norm_frobenius", "value": float(np.linalg.norm(G)),
                     "lmi_value": lmi_norm}
        certificate = {"lmi_G": gain_value(G_lmi), "lmi_norm": lmi_norm,
                       "lmi_margin": sol["margin"], "lmi_problem": sol["problem"]}
        if best is not None:
            objective.update(limit=best["infimum"], margin=best["margin"],
                             structure=best["structure"])
            certificate["multistart"] = best["verification"]
        message = note if ok else "verification failed: " + "; ".join(
            c["name"] for c in checks if not c["passed"])
        return Result(status=status, message=message,
                      gains={"G": gain_value(G)}, objective=objective,
                      certificate=certificate,
                      closed_loop={"domain": "s", "poles": poles_sorted(poles).tolist(),
                                   "region": dict(reg)},
                      tables={"comparison": table(columns, rows)},
                      solver={"name": "clarabel (cvxpy) + IPOPT (casadi)",
                              "status": sol["solver_status"],
                              **({"method": best["method"]} if best else {})},
                      verification=checks, **base)
