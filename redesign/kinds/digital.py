"""Problem kinds of digital redesign (Kuo & Singh 1974, ch. 4-5).

``digital-redesign`` (state matching for a law, a weighting H and sampling
periods T) and ``h-bounds`` (the admissible weightings of a 2-state example).
"""

import numpy as np

from ..errors import DimensionError, ParameterError, ProblemFileError, RedesignError
from ..problems import fields
from ..problems.result import Result, table
from .common import KindBase, check, matrix_columns, plant, poles_sorted, result_base


def _times(value, key, path):
    """``T`` as a list of positive sampling periods (a number gives one)."""
    values = value if isinstance(value, list) else [value]
    if not values:
        raise ProblemFileError("must be a number or a non-empty list", path, key)
    return [fields.number(v, f"{key}[{i}]" if isinstance(value, list) else key, path, 0.0,
                          exclusive=True, maximum=fields.LIMITS["time"])
            for i, v in enumerate(values)]


def continuous_plant_shape(model, params, path, kind):
    """(states, inputs) of the continuous plant a digital-redesign kind starts from;
    a state-space plant given in discrete time (``dt`` or ``zoh``) is an input error."""
    from .lqr import plant_shape, require_state_space

    require_state_space(model, kind, path)
    if getattr(model, "sampling_period", lambda p: None)(params) is not None:
        raise ProblemFileError(f"{kind} starts from a continuous plant and law; this plant is "
                               "discrete (model.dt or model.zoh)", path, "model.dt")
    return plant_shape(model)


def _law(design, path, model, n):
    """Continuous law (G0, E0, label) from ``law`` or ``G0``/``E0``."""
    if "G0" in design:
        if "law" in design:
            raise ProblemFileError("give either design.G0 or design.law, not both", path,
                                   "design.law")
        G0 = fields.number_list(design["G0"], "design.G0", path, n,
                                maximum=fields.LIMITS["gain"])
        E0 = fields.number(design.get("E0", G0[0]), "design.E0", path,
                           maximum=fields.LIMITS["gain"])
        return G0, E0, "user"
    if "E0" in design:
        raise ProblemFileError("design.E0 goes with design.G0", path, "design.E0")
    if not model.CONTROL_LAWS:
        raise ProblemFileError(f"missing: the continuous law G0 ({n} gains; this model has no "
                               "named laws)", path, "design.G0")
    name = fields.string(design.get("law", "A"), "design.law", path, sorted(model.CONTROL_LAWS))
    G0, E0, _ = model.CONTROL_LAWS[name]
    return list(G0), float(E0), name


def _multi_input_law(d, prefix, path, n, m):
    """``G0`` (m x n rows) and ``E0`` (m x m, default the identity) of a plant with m inputs."""
    if "law" in d:
        raise ProblemFileError("named laws are single-input; give G0 as m rows", path,
                               f"{prefix}law")
    if "G0" not in d:
        raise ProblemFileError(f"missing: the continuous law G0 ({m} rows of {n} gains)", path,
                               f"{prefix}G0")
    G0 = fields.matrix(d["G0"], f"{prefix}G0", path, (m, n), maximum=fields.LIMITS["gain"])
    E0 = fields.matrix(d.get("E0", np.eye(m).tolist()), f"{prefix}E0", path, (m, m),
                       maximum=fields.LIMITS["gain"])
    return G0, E0, "user"


def redesign_row(A, B, G0, E0, H, T, fed_back=None):
    """One row of a redesign table: gains, roots and the stability verdicts.

    ``fed_back``: when given, the number of leading states the loop is also
    judged with (the LST's simulations feed back theta_V and omega_V only, 2).
    """
    from ..design.digital import digital_closed_loop, redesign_matrices, weighted_gains

    from ..analysis.stability import is_schur_stable

    mats = redesign_matrices(A, B, G0, T)
    G_W, E_W = weighted_gains(mats, H, E0)
    M, roots = digital_closed_loop(mats, G_W)
    rho = float(np.abs(roots).max())
    # this row's own checks: the matching condition H (phi - theta G_W) = H phi_c as a
    # matrix identity (1e-8 relative: rounding of the closed form), and the Jury verdict
    # on |zI - M| against the eigenvalues' (not decidable within 1e-9 of the circle)
    target = np.atleast_2d(H) @ mats["phi_c"]
    matching = float(np.abs(np.atleast_2d(H) @ M - target).max() / max(1.0, np.abs(target).max()))
    jury = bool(is_schur_stable(np.real(np.poly(M))))
    agree = abs(rho - 1.0) <= 1e-9 or jury == (rho < 1.0)
    single = G_W.shape[0] == 1
    row = {"G_W": G_W.ravel().tolist() if single else G_W.tolist(),
           "E_W": float(E_W[0, 0]) if single else E_W.tolist(), "roots": roots,
           "rho": rho, "stable": rho < 1.0, "rho_two_gains": None, "stable_two_gains": None,
           "matching_residual": matching, "verified": bool(matching <= 1e-8 and agree)}
    if fed_back is not None:
        two = G_W.copy()
        two[:, fed_back:] = 0.0
        _, roots_two = digital_closed_loop(mats, two)
        rho_two = float(np.abs(roots_two).max())
        row.update(rho_two_gains=rho_two, stable_two_gains=rho_two < 1.0)
    return row


def _roots_text(roots):
    roots = poles_sorted(roots)
    parts, skip = [], set()
    for i, z in enumerate(roots):
        if i in skip:
            continue
        if abs(z.imag) > 1e-9:
            parts.append(f"{z.real:.3g} ± j{abs(z.imag):.3g}")
            skip.update(j for j in range(i + 1, len(roots))
                        if abs(roots[j] - np.conj(z)) < 1e-9 * max(1, abs(z)))
        else:
            parts.append(f"{z.real:.3g}")
    return ", ".join(parts)


class DigitalRedesignKind(KindBase):
    """``digital-redesign``: G_W(T), E_W(T) and z-plane roots (Tables 4-1 ... 4-6).

    ``[design]``: ``law`` (A, B, C) or ``G0`` with ``E0``; ``H``; ``T`` (a number
    or a list); ``cases`` (array of tables with ``label``, ``law`` or ``G0``/``E0``,
    ``H``, ``T``) tabulated alike; ``T_range`` = [lo, hi] searched for the
    stability limits (default [1e-3, 5] s).
    """

    KIND = "digital-redesign"

    @staticmethod
    def validate_design(design, model, params, path):
        n, m = continuous_plant_shape(model, params, path, DigitalRedesignKind.KIND)
        if m == 1:
            default_H = [1.0] if n == 1 else [1.0, 1.0] + [0.0] * (n - 2)
        else:  # match the first m states
            default_H = np.eye(m, n).tolist()

        def one(d, prefix, label):
            fields.no_unknown(d, {"law", "G0", "E0", "H", "T", "label"}, prefix.rstrip("."),
                              path)
            if m == 1:
                G0, E0, law = _law(d, path, model, n)
                H = fields.number_list(d.get("H", default_H), f"{prefix}H", path, n)
            else:
                G0, E0, law = _multi_input_law(d, prefix, path, n, m)
                H = fields.matrix(d.get("H", default_H), f"{prefix}H", path, (m, n))
                if np.linalg.matrix_rank(np.array(H)) < m:
                    raise ProblemFileError(f"must have rank {m} (one independent row per "
                                           "input)", path, f"{prefix}H")
            if not np.any(H):
                raise ProblemFileError("must not be all zero", path, f"{prefix}H")
            return {"label": label, "law": law, "G0": G0, "E0": E0, "H": H,
                    "T": _times(d.get("T", 0.1), f"{prefix}T", path)}

        top = {k: v for k, v in design.items() if k not in ("cases", "T_range")}
        main = one(top, "design.", "main")
        cases = []
        for i, case in enumerate(fields.table_list(design.get("cases", []), "design.cases",
                                                   path)):
            fields.table(case, f"design.cases[{i}]", path)
            label = fields.string(case.get("label"), f"design.cases[{i}].label", path)
            cases.append(one(case, f"design.cases[{i}].", label))
        T_range = fields.interval(design.get("T_range", [1e-3, 5.0]), "design.T_range", path)
        if T_range[0] <= 0:
            raise ProblemFileError("must be > 0", path, "design.T_range")
        return {"main": main, "cases": cases, "T_range": T_range}

    @staticmethod
    def solve(problem):
        from ..design.digital import stability_limits

        A, B = plant(problem)
        base = result_base(problem, DigitalRedesignKind.KIND)
        d = problem.design
        fed_back = getattr(problem.model, "SIMULATED_FEEDBACK", None)
        n, m = B.shape
        if m == 1:
            gain_cols = [*(f"G_W{j + 1}" for j in range(n)), "E_W", "E_W_minus_G_W1"]
        else:  # G_Wi_j: input i, state j; E_Wi_k: input i, command k
            gain_cols = [*matrix_columns("G_W", m, n), *matrix_columns("E_W", m, m)]
        columns = ["case", "law", "H", "T", "status", *gain_cols, "rho", "stable", "roots",
                   "rho_two_gains", "stable_two_gains", "matching_residual", "verified"]
        rows, limits, checks = [], [], []
        main_row, unverified, cases = None, 0, []
        for case in [d["main"]] + d["cases"]:
            G0 = np.atleast_2d(np.array(case["G0"], float))
            H = np.atleast_2d(np.array(case["H"], float))
            for T in case["T"]:
                try:
                    r = redesign_row(A, B, G0, case["E0"], H, T, fed_back)
                except (ParameterError, DimensionError) as exc:
                    rows.append([case["label"], case["law"], case["H"], T, str(exc)]
                                + [None] * (len(columns) - 5))
                    continue
                entries = ([*r["G_W"], r["E_W"], r["E_W"] - r["G_W"][0]] if m == 1 else
                           [*np.ravel(r["G_W"]).tolist(), *np.ravel(r["E_W"]).tolist()])
                rows.append([case["label"], case["law"], case["H"], T, "ok", *entries,
                             r["rho"], r["stable"],
                             _roots_text(r["roots"]), r["rho_two_gains"], r["stable_two_gains"],
                             r["matching_residual"], r["verified"]])
                unverified += not r["verified"]
                cases.append({"case": f"{case['label']}, law {case['law']}", "T": T,
                              "gains": {"G_W": r["G_W"], "E_W": r["E_W"]}})
                if case is d["main"] and main_row is None:
                    main_row = r
            for k, lim in enumerate(stability_limits(A, B, G0, H, d["T_range"]), 1):
                limits.append([case["label"], case["law"], case["H"], k, lim["T"],
                               lim["direction"]])
        checks += DigitalRedesignKind._checks(A, B, d)
        checks.append(check("every table row verified (matching condition as a matrix "
                            "identity, Jury verdict = eigenvalue verdict)", unverified == 0,
                            unverified, f"{unverified} of {len(rows)} rows not verified"))
        ok = all(c["passed"] for c in checks)
        single = len(d["main"]["T"]) == 1 and main_row is not None
        return Result(
            status="optimal" if ok else "failed",
            message="" if ok else "verification failed",
            gains={"G_W": main_row["G_W"], "E_W": main_row["E_W"]} if single else {},
            cases=cases,
            closed_loop={"domain": "z", "T": d["main"]["T"][0],
                         "poles": poles_sorted(main_row["roots"]).tolist(),
                         "spectral_radius": main_row["rho"]} if single else None,
            tables={"redesign": table(columns, rows),
                    "stability_limits": table(["case", "law", "H", "crossing", "T", "direction"],
                                              limits)},
            solver={"name": "state matching (closed form)"}, verification=checks, **base)

    @staticmethod
    def _checks(A, B, d):
        """Independent checks on the main case's first sampling period."""
        from scipy.integrate import solve_ivp

        from ..design.digital import (digital_closed_loop, redesign_matrices, van_loan_difference,
                              weighted_gains)

        case, T = d["main"], d["main"]["T"][0]
        G0 = np.atleast_2d(np.array(case["G0"], float))
        mats = redesign_matrices(A, B, G0, T)
        try:
            G_W, E_W = weighted_gains(mats, np.atleast_2d(np.array(case["H"], float)),
                                      case["E0"])
        except RedesignError as exc:
            return [check("main case solvable", False, None, str(exc))]
        # 1. phi, theta against a numerical integration of the plant under a held input
        Acl = A - B @ G0
        x0 = np.zeros(A.shape[0])
        x0[0] = 1e-8
        # DOP853 (explicit, accurate) while its step count T |lambda_max| stays small;
        # beyond, the stiff-switching LSODA (the state has long decayed by then)
        stiff = T * float(np.abs(np.linalg.eigvals(Acl)).max()) > 1e4
        sol = solve_ivp(lambda t, x: Acl @ x, (0.0, T), x0, rtol=1e-12, atol=1e-22,
                        method="LSODA" if stiff else "DOP853")
        cont = sol.y[:, -1]
        err_c = float(np.abs(mats["phi_c"] @ x0 - cont).max() / np.abs(x0).max())
        # 2. the weighted matching condition H x_digital(T) = H x_continuous(T) holds
        M, _ = digital_closed_loop(mats, G_W)
        H = np.atleast_2d(np.array(case["H"], float))
        match = float(np.abs(H @ (M @ x0) - H @ cont).max()
                      / (np.abs(H).sum(axis=1).max() * np.abs(x0).max()))
        D_vl = van_loan_difference(A, B, G0, T)
        D_sub = mats["phi"] - mats["phi_c"]
        err_d = float(np.abs(D_vl - D_sub).max() / max(np.abs(D_vl).max(), 1e-300))
        checks = [
            # DOP853 at rtol 1e-12 accumulates ~1e-9 of |x0| over the step here
            check("e^{(A-BG0)T} x0 equals a numerical integration "
                  f"({'LSODA' if stiff else 'DOP853'})", err_c <= 1e-7, err_c),
            # the subtraction loses about eps ||phi|| / ||D|| to cancellation
            check("D(T) by its integral form equals e^{AT} - e^{(A-BG0)T}",
                   err_d <= 1e-9, err_d),
            check("H x_digital(T) = H x_continuous(T) (the matching condition, eq. 5-10)",
                   match <= 1e-9, match),
        ]
        # 3. E_W = G_W11 when the first column of A is zero and E0 = K0 (derivation)
        if B.shape[1] == 1 and not A[:, 0].any() and abs(case["E0"] - case["G0"][0]) == 0.0:
            diff = float(abs(E_W[0, 0] - G_W[0, 0]) / max(1.0, abs(G_W[0, 0])))
            checks.append(check("E_W = G_W11 (first column of A zero, E0 = K0)", diff <= 1e-9,
                                 diff))
        return checks


class HBoundsKind(KindBase):
    """``h-bounds``: which weightings H stabilise the redesigned loop (ch. 5, n = 2).

    ``[design]``: ``G0`` = [g1, g2] (default [2, 3]), ``E0``, ``T`` (default 1 s).
    """

    KIND = "h-bounds"

    @staticmethod
    def validate_design(design, model, params, path):
        fields.no_unknown(design, {"G0", "E0", "T", "law"}, "design", path)
        if model.ORDER != 2:
            raise ProblemFileError("h-bounds needs a 2-state model", path, "model.name")
        G0, E0, _ = _law({**design, "law": design.get("law", "example")}
                         if "G0" not in design else design, path, model, 2)
        return {"G0": G0, "E0": E0, "T": fields.number(design.get("T", 1.0), "design.T", path,
                                                       0.0, exclusive=True,
                                                       maximum=fields.LIMITS["time"])}

    @staticmethod
    def solve(problem):
        from ..design.digital import (admissible_ratios, gains_for_weightings, redesign_matrices,
                              spectral_radii, weighting_line)

        A, B = plant(problem)
        d = problem.design
        base = result_base(problem, HBoundsKind.KIND)
        mats = redesign_matrices(A, B, np.array([d["G0"]]), d["T"])
        a, b, c = weighting_line(mats)
        res = admissible_ratios(mats)
        checks = []
        ends = res["boundaries"]
        for e in ends:
            G = np.array(e["G"])
            on_line = abs(a * G[0] + b * G[1] + c) / (abs(a) + abs(b) + abs(c))
            rho = float(spectral_radii(mats, G[None, :])[0])
            checks.append(check(f"end point {np.round(G, 4).tolist()} lies on the line 5-14",
                                 on_line <= 1e-9, on_line))
            checks.append(check(f"end point {np.round(G, 4).tolist()} is marginally stable",
                                 abs(rho - 1.0) <= 1e-9, rho))
        # the stable part of the line is the set of G_W(H): sample H and compare with the
        # Jury region in the (G1, G2) plane (eq. 5-20 ... 5-22 in general form)
        from ..analysis.stability import is_schur_stable

        p, rho = res["samples"]
        Hs = np.stack([np.cos(p), np.sin(p)], axis=1)
        G = gains_for_weightings(mats, Hs)
        ok = np.all(np.isfinite(G), axis=1)
        coeffs = np.array([np.real(np.poly(mats["phi"] - mats["theta"] @ g[None, :]))
                           for g in G[ok][::50]])
        agree = np.mean(is_schur_stable(coeffs) == (rho[ok][::50] < 1.0))
        checks.append(check("Jury test on |zI - phi + theta G_W| agrees with eigenvalues "
                             "along the line", agree == 1.0, float(agree)))
        ok_all = all(x["passed"] for x in checks) and len(ends) == 2
        ratios = sorted(e["h1_over_h2"] for e in ends)
        segment = [e["G"] for e in sorted(ends, key=lambda e: e["G"][0])]
        stable_mid = float(spectral_radii(mats, gains_for_weightings(
            mats, np.array([[np.mean(ratios), 1.0]])))[0]) < 1.0 if len(ends) == 2 else None
        if ok_all:
            status, message = "optimal", ""
        elif not ends and res["stable_fraction"] == 0.0:
            status, message = "infeasible", ("no weighting H gives a stable loop (every "
                                             "sampled direction of H is unstable)")
        else:
            status, message = "failed", "expected two end points on the stability boundary"
        return Result(
            status=status, message=message,
            gains={"segment": segment,
                   "h1_over_h2": ratios,
                   "h1_over_h2_between_is_stable": stable_mid},
            certificate={"line": {"a": a, "b": b, "c": c, "equation": "a G1 + b G2 + c = 0",
                              "slope": -a / b if b else None,  # a vertical line has none
                                  "intercept": -c / b if b else None},
                         "singular_h1_over_h2": float(-mats["theta"][1, 0] / mats["theta"][0, 0]),
                         "stable_fraction_of_directions": res["stable_fraction"]},
            tables={"matrices": table(["name", "m11", "m12", "m21", "m22"],
                                      [["phi", *mats["phi"].ravel().tolist()],
                                       ["theta", *mats["theta"].ravel().tolist(), None, None],
                                       ["D", *mats["D"].ravel().tolist()]]),
                    "end_points": table(["G1", "G2", "h1_over_h2", "angle_rad"],
                                        [[*e["G"], e["h1_over_h2"], e["angle"]] for e in ends])},
            solver={"name": "closed form + Brent root finding"}, verification=checks, **base)


class OptimalHKind(KindBase):
    """``optimal-h``: the weighting H chosen by optimisation (ch. 5 posed as an NLP).

    ``[design]``: ``law`` (or ``G0``/``E0``; for m inputs G0 is m rows and E0
    m x m), ``T`` (number or list), ``objective`` = "spectral_radius" |
    "matching", ``r_max`` (0.99), ``gain_limit`` (multiple of max |G0|,
    default 2), ``horizon_s`` (5 s, for matching), ``random_starts`` (8),
    ``samples`` (10000 verification points). One input:
    :mod:`redesign.design.weighting`; several: :mod:`redesign.design.weighting_inputs`.
    """

    KIND = "optimal-h"

    @staticmethod
    def seed_choices(n, m=1):
        """The fixed weightings compared with. One input (the seed's for n = 4): the
        first two states, the first state, every state, columns ``rho_H_1100`` ... by
        their digits; m inputs: the first m states (H = [I 0]), column ``rho_H_I``."""
        if m > 1:
            return (np.eye(m, n).tolist(),)
        first_two = [1.0, 1.0] + [0.0] * (n - 2) if n >= 2 else [1.0]
        return (first_two, [1.0] + [0.0] * (n - 1), [1.0] * n)

    @staticmethod
    def columns(n, m=1):
        """Schedule columns of an n-state, m-input plant (H and G_W entries, then the checks'
        quantities); for m > 1 the entries are named row_column, ``H1_1`` ... ``G_W2_4``."""
        if m == 1:
            seeds = ["rho_H_" + "".join(str(int(v)) for v in h)
                     for h in OptimalHKind.seed_choices(n)]
            entries = [*(f"H{j}" for j in range(1, n + 1)), *(f"G_W{j}" for j in range(1, n + 1))]
        else:
            seeds = ["rho_H_I"]
            entries = [*matrix_columns("H", m, n), *matrix_columns("G_W", m, n)]
        return ["law", "T", "status", *entries, "objective", "rho", "rho_limit",
                "structure", "infimum_rho", "sample_best", *dict.fromkeys(seeds),
                "stable_fraction", "recommended_digits", "rho_recommended"]

    @staticmethod
    def validate_design(design, model, params, path):
        n, m = continuous_plant_shape(model, params, path, OptimalHKind.KIND)
        fields.no_unknown(design, {"law", "G0", "E0", "T", "objective", "r_max", "gain_limit",
                                   "horizon_s", "random_starts", "samples"}, "design", path)
        if m > 1:
            laws = [_multi_input_law(design, "design.", path, n, m)]
        elif isinstance(design.get("law"), list):
            if not design["law"] or "G0" in design:
                raise ProblemFileError("a non-empty list of laws, without G0", path, "design.law")
            laws = [_law({"law": name}, path, model, n) for name in design["law"]]
        else:
            laws = [_law(design, path, model, n)]
        r_max = fields.number(design.get("r_max", 0.99), "design.r_max", path, 0.0,
                              exclusive=True)
        if r_max >= 1.0:
            raise ProblemFileError(f"must be < 1; got {r_max:g}", path, "design.r_max")
        return {"laws": laws, "T": _times(design.get("T", 0.1), "design.T", path),
                "objective": fields.string(design.get("objective", "spectral_radius"),
                                           "design.objective", path,
                                           ["spectral_radius", "matching"]),
                "r_max": r_max,
                "gain_limit": fields.number(design.get("gain_limit", 2.0), "design.gain_limit",
                                            path, 0.0, exclusive=True),
                "horizon_s": fields.number(design.get("horizon_s", 5.0), "design.horizon_s", path,
                                           0.0, exclusive=True),
                "random_starts": fields.integer(design.get("random_starts", 8),
                                                "design.random_starts", path, 0, 100),
                "samples": fields.integer(design.get("samples", 10000), "design.samples", path,
                                          100, 10 ** 6)}

    @staticmethod
    def solve(problem):
        A, B = plant(problem)
        d = problem.design
        base = result_base(problem, OptimalHKind.KIND)
        rows, checks, solved = [], [], []
        from ..progress import stage

        for G0, _, law in d["laws"]:
            for T in d["T"]:
                row, row_checks, info = OptimalHKind._one(A, B, np.atleast_2d(G0), law, T, d)
                stage("schedule", f"law {law}, T = {T:g}", len(d["laws"]) * len(d["T"]))
                if info is not None:  # each row's status comes from its own checks
                    failed = [c["name"] for c in row_checks if not c["passed"]]
                    row[2] = "optimal" if not failed else "failed: " + "; ".join(failed)
                    solved.append(info)
                rows.append(row + OptimalHKind._rounding(info, d))
                checks += row_checks
        ok = all(c["passed"] for c in checks) and bool(solved)
        single = len(d["T"]) == 1 and len(d["laws"]) == 1 and bool(solved)
        n, m = B.shape
        columns = OptimalHKind.columns(n, m)
        col = {name: i for i, name in enumerate(columns)}
        ok_rows = [r for r in rows if r[2] == "optimal"]
        certificate = {"stabilising_H_exists": {
            f"{r[0]} T={r[1]:g}": bool(min(v for v in (r[col["rho"]], r[col["infimum_rho"]])
                                           if v is not None) < 1.0) for r in ok_rows}}
        tables = {"schedule": table(columns, rows)}
        objective = closed_loop = None
        if single:
            info = solved[0]
            objective = {"name": d["objective"], "value": info["value"]}
            if d["objective"] == "spectral_radius":
                from ..design.sensitivity import recommended_rounding

                tables["sensitivity"] = info["sensitivity"]
                objective.update(limit=info["limit"], structure=info["structure"],
                                 recommended=recommended_rounding(tables["sensitivity"],
                                                                  info["rho"]))
                certificate["polish"] = info["note"]
            closed_loop = {"domain": "z", "T": d["T"][0], "spectral_radius": info["rho"]}
        k = n * m
        return Result(
            status="optimal" if ok else "failed",
            message="" if ok else "verification failed: " + "; ".join(
                c["name"] for c in checks if not c["passed"]),
            gains={"H": solved[0]["H"], "G_W": solved[0]["G_W"]} if single else {},
            cases=[{"case": f"law {r[0]}", "T": r[1],
                    "gains": {"H": _shaped(r[3:3 + k], m, n),
                              "G_W": _shaped(r[3 + k:3 + 2 * k], m, n)}} for r in ok_rows],
            objective=objective, closed_loop=closed_loop, certificate=certificate,
            tables=tables,
            solver={"name": "ipopt (casadi) + closed-form infimum + 50-digit polish" if m == 1
                    else "ipopt (casadi) + Nelder-Mead + 50-digit polish"},
            verification=checks, **base)

    @staticmethod
    def _rounding(info, d):
        """``recommended_digits`` and ``rho_recommended`` of one schedule row: the
        shortest rounding of G_W within 1 % of its radius (:mod:`redesign.design.sensitivity`)."""
        if info is None or d["objective"] != "spectral_radius":
            return [None, None]
        from ..design.sensitivity import recommended_rounding, sensitivity_table
        from ..design.weighting_inputs import radii

        mats = info["mats"]
        shape = mats["theta"].shape[::-1]
        info["sensitivity"] = sensitivity_table(
            lambda points: radii(np.reshape(points, (-1, *shape)), mats["phi"], mats["theta"]),
            info["G_W"])
        rec = recommended_rounding(info["sensitivity"], info["rho"])
        return [None, None] if rec is None else [rec["digits"], rec["spectral_radius"]]

    @staticmethod
    def _one(A, B, G0, law, T, d):
        """One (law, T): optimised H, its checks, and the table row."""
        from ..analysis.extended import sampled_loop_radius
        from ..design.digital import redesign_matrices

        tag = f"law {law}, T = {T:g}"
        mats = redesign_matrices(A, B, G0, T)
        limit = d["gain_limit"] * float(np.abs(G0).max())
        horizon = int(min(200, max(5, np.ceil(d["horizon_s"] / T))))
        search = _search_one_input if B.shape[1] == 1 else _search_inputs
        found = search(mats, limit, horizon, d)
        res = found["result"]
        if res is None:
            n, m = A.shape[0], B.shape[1]
            row = ([law, T, f"failed: {found['failure']}"] + [None] * (2 * n * m + 6)
                   + found["seed_rho"] + [found["fraction"]])
            return row, [check(f"{tag}: optimisation", False, None, found["failure"])], None
        if d["objective"] == "spectral_radius":
            from ..design.weighting_polish import polished_weighting

            pol = polished_weighting(A, B, G0, T, res["H"] if B.shape[1] > 1 else res["H"][0],
                                     limit)
            H, G_W = np.atleast_2d(pol["H"]), pol["G_W"]
            rho, value = pol["radius"], pol["radius"]
            if H.shape[0] > 1:
                from ..design.weighting_inputs import orthonormal_rows

                H = orthonormal_rows(H)
        else:
            H, G_W = res["H"], res["G_W"]
            pol = {"limit": None, "structure": "", "note": "", "resolution": 0.0}
            rho, value = sampled_loop_radius(A, B, T, np.atleast_2d(G_W)), res["value"]
        best_sample, infimum = found["verify"](), found["infimum"]
        checks = []
        if d["objective"] == "spectral_radius":
            # the sample's radii are float64 roots: below the optimum only beyond resolution
            checks.append(check(f"{tag}: no sampled admissible H has a smaller spectral radius",
                                 not best_sample < (pol["limit"] or rho) - 1e-7,
                                 best_sample))
            if infimum is not None:
                checks.append(check(f"{tag}: radius not below the closed-form infimum",
                                     rho >= infimum - 1e-9, infimum))
            if pol["limit"] is not None:
                checks.append(check(
                    f"{tag}: 40-digit radius of the exported G_W is the coalescence limit to "
                    "float64 resolution",
                    pol["limit"] <= rho <= pol["limit"] * (1 + max(1e-9, 3 * pol["resolution"])),
                    rho, f"{rho:.10g} vs limit {pol['limit']:.10g} ({pol['structure']}); "
                         f"float64 neighbours of G_W reach {pol['resolution']:.1e} above"))
        else:
            checks.append(check(f"{tag}: every root inside r_max (40 digits)",
                                 rho <= d["r_max"] * (1 + 1e-6), rho))
        M = mats["phi"] - mats["theta"] @ np.atleast_2d(G_W)
        rho_eig = float(np.abs(np.linalg.eigvals(M)).max())
        # An n-fold root of M is resolved by eigenvalues only to c (eps ||M||)^(1/n), c of
        # order one (up to about 4 seen on the LST): 6e-4 ... 8e-3 for its quadruple roots.
        resolution = 4.0 * (1e-15 * np.linalg.norm(M, 2)) ** (1.0 / M.shape[0])
        checks.append(check(f"{tag}: eigenvalues of phi - theta G_W agree with the 40-digit "
                             "radius", abs(rho_eig - rho) <= 1e-6 * max(1.0, rho) + resolution,
                             rho_eig, f"eig {rho_eig:.6g}, 40 digits {rho:.6g}, eigenvalue "
                                      f"resolution {resolution:.1e}"))
        checks.append(check(f"{tag}: every |G_W| within the gain limit",
                             float(np.abs(G_W).max()) <= limit * (1 + 1e-6),
                             float(np.abs(G_W).max())))
        row = [law, T, "ok", *H.ravel().tolist(), *np.ravel(G_W).tolist(), value, rho,
               pol["limit"], pol["structure"], infimum, best_sample, *found["seed_rho"],
               found["fraction"]]
        return row, checks, {"H": H.ravel().tolist() if H.shape[0] == 1 else H.tolist(),
                             "G_W": np.asarray(G_W).tolist(), "value": value, "rho": rho,
                             "limit": pol["limit"], "structure": pol["structure"],
                             "note": pol["note"], "mats": mats}


def _shaped(entries, m, n):
    """Table entries of a gain back as the Result's gains: a row (one input) or m rows."""
    return list(entries) if m == 1 else [list(entries[i * n:(i + 1) * n]) for i in range(m)]


def _search_one_input(mats, limit, horizon, d):
    """The single-input search: IPOPT on the hyperplane of L H, the closed-form infimum,
    a sample, walks and Nelder-Mead (:func:`_polish_radius`); verification sample seed 2."""
    from ..design.digital import gains_for_weightings
    from ..design.weighting import (exact_min_radius_weighting, optimise_weighting,
                                    radii_for_weightings, sample_weightings,
                                    stable_weighting_fraction)

    L = _map(mats)
    n = L.shape[1]
    seeds = list({tuple(h): h for h in OptimalHKind.seed_choices(n)}.values())
    seed_rho = [float(radii_for_weightings(L, np.array([h]))[0]) for h in seeds]
    fraction = stable_weighting_fraction(L, d["samples"])
    res, failure = None, ""
    try:
        res = optimise_weighting(mats, d["objective"], d["r_max"], horizon, seeds,
                                 d["random_starts"], gain_limit=limit)
    except RedesignError as exc:
        failure = str(exc)
    if d["objective"] == "spectral_radius":
        res = _polish_radius(mats, L, res, limit, d["samples"])
    elif res is not None:
        res["G_W"] = gains_for_weightings(mats, res["H"])[0]

    def verify():
        # verification sample: a different seed from the search's
        Hs, rho_s = sample_weightings(L, d["samples"], seed=2)
        admissible = (np.all(np.abs(gains_for_weightings(mats, Hs)) <= limit, axis=1)
                      & np.isfinite(rho_s))
        return (float(np.nanmin(np.where(admissible, rho_s, np.nan)))
                if admissible.any() else float("nan"))

    infimum = None
    if res is not None:
        infimum = res.get("infimum")
        if infimum is None:
            infimum = exact_min_radius_weighting(L)["radius"]
    return {"result": res, "failure": failure, "seed_rho": seed_rho, "fraction": fraction,
            "verify": verify, "infimum": infimum}


def _search_inputs(mats, limit, horizon, d):
    """The search for m inputs (:mod:`redesign.design.weighting_inputs`): IPOPT from
    H = [I 0], the best and random points of an admissible sample (seed 1); the
    verification sample is another (seed 2). ``stable_fraction`` is over admissible H."""
    from ..design import weighting_inputs as wi

    theta = mats["theta"]
    m, n = theta.shape[1], theta.shape[0]
    frame = wi.WeightingFrame(theta, mats["D"])
    H_I = np.array(OptimalHKind.seed_choices(n, m)[0])
    seed_rho = [float(wi.radii(wi.gains(H_I[None], theta, mats["D"]), mats["phi"], theta)[0])]
    Z, rho = wi.admissible_sample(frame, mats, limit, d["samples"], seed=1)
    fraction = float(np.mean(rho < 1.0)) if len(Z) else 0.0
    starts = []
    if np.linalg.cond(H_I @ theta) < wi.COND_MAX:
        starts.append(frame.coordinates(H_I, theta))
    if len(Z):
        rng = np.random.default_rng(0)
        order = np.argsort(rho)
        starts += [Z[i] for i in order[:3]]
        starts += [Z[i] for i in rng.choice(len(Z), min(d["random_starts"], len(Z)),
                                            replace=False)]
    res, failure = None, ""
    if not starts:
        failure = "no admissible weighting: every |G_W| within the gain limit is impossible"
    else:
        try:
            res = wi.minimise_weighting(frame, [mats], limit, starts, d["objective"],
                                        d["r_max"], horizon)
            res["G_W"] = wi.gains(res["H"][None], theta, mats["D"])[0]
        except RedesignError as exc:
            failure = str(exc)

    def verify():
        _, rho_v = wi.admissible_sample(frame, mats, limit, d["samples"], seed=2)
        return float(np.nanmin(rho_v)) if len(rho_v) else float("nan")

    return {"result": res, "failure": failure, "seed_rho": seed_rho, "fraction": fraction,
            "verify": verify, "infimum": None}


def _within(mats, h, limit):
    """G_W(h) is finite and within the gain limit (to the 1e-9 of float64 gains that a
    50-digit polish places exactly on it)."""
    from ..design.digital import gains_for_weightings

    G = gains_for_weightings(mats, (np.asarray(h) / np.linalg.norm(h))[None, :])[0]
    return bool(np.all(np.isfinite(G)) and np.abs(G).max() <= limit * (1 + 1e-9))


def _polish_radius(mats, L, res, limit, samples):
    """Best achieved spectral radius among IPOPT's answer, a sample, and a direct search.

    The epigraph optimum is a coalesced root that floating point splits, so the H
    IPOPT returns can achieve less than its bound promises; the smallest radius a
    weighting *achieves* (roots of L H) is what is delivered. Search sample: seed 1
    (the verification uses seed 2). Where the gain limit excludes the closed-form
    optimum, a grid over the whole admissible set adds its best points
    (:mod:`redesign.design.weighting_search`). Nelder-Mead on the sphere polishes the best.
    """
    from scipy.optimize import minimize

    from ..design.digital import gains_for_weightings
    from ..design.weighting import exact_min_radius_weighting, radii_for_weightings, sample_weightings

    theta, D = mats["theta"][:, 0], mats["D"]
    n = L.shape[1]
    companion = np.zeros((n, n))
    companion[np.arange(1, n), np.arange(n - 1)] = 1.0

    def achieved(h):
        # gains_for_weightings and radii_for_weightings of one h, written out: the
        # same floating-point operations without the stacking (Nelder-Mead calls this
        # ~1e5 times per schedule; the stacked calls' overhead was most of its cost)
        h = (np.asarray(h, float) / np.linalg.norm(h))[None, :]
        den = (h @ theta)[0]
        if den == 0.0:
            return np.inf
        G = (h @ D)[0] / den
        if not np.all(np.isfinite(G)):
            return np.inf
        excess = max(0.0, float(np.abs(G).max()) / limit - 1.0 - 1e-9)  # as _within
        c = (h @ L.T)[0]
        if not abs(c[0]) > 1e-14 * np.abs(c).max():
            return np.nan
        companion[0] = -c[1:] / c[:1]
        return float(np.abs(np.linalg.eigvals(companion)).max()) + 10.0 * excess

    Hs, rho_s = sample_weightings(L, samples, seed=1)
    G_s = gains_for_weightings(mats, Hs)
    ok = np.all(np.abs(G_s) <= limit, axis=1) & np.isfinite(rho_s)
    groups = [[] if res is None else [res["H"][0]], []]
    if ok.any():
        order = np.argsort(np.where(ok, rho_s, np.inf))
        groups[1] = [Hs[i] for i in order[:4] if ok[i]]
    if not any(groups):
        return res
    # the closed-form (unlimited-gain) optimum is usually just outside the gain limit:
    # walk from each candidate towards it as far as the limit allows
    H_exact = exact_min_radius_weighting(L)["H"][0]
    walks = []
    for start in groups[0] + groups[1]:
        lo, hi = 0.0, 1.0
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            trial = (1 - mid) * start + mid * H_exact
            if np.isfinite(achieved(trial)) and _within(mats, trial, limit):
                lo = mid
            else:
                hi = mid
        walks.append((1 - lo) * start + lo * H_exact)
    groups.append(walks)
    search = None
    if not _within(mats, H_exact, limit):  # the limit binds: search the whole admissible set
        from ..design.weighting_search import limited_weighting_candidates

        search = limited_weighting_candidates(mats, limit,
                                              gains_for_weightings(mats, H_exact[None, :])[0])
        groups.append(list(search["H"][:3]))
    # narrow valleys: polish the best candidate of each kind (IPOPT, sample, walk)
    groups = [[c for c in g if _within(mats, c, limit)] for g in groups]
    if not any(groups):
        return res
    best = min((c for g in groups for c in g), key=achieved)
    # the two best kinds of start: polishing the others has never won (30 rows of the
    # LST schedule, 3 of the DC motor's), and each polish is ~1000 radius evaluations
    starts = sorted((min(g, key=achieved) for g in groups if g), key=achieved)[:2]
    for start in starts:
        polished = minimize(achieved, start, method="Nelder-Mead",
                            options={"xatol": 1e-10, "fatol": 1e-12, "maxiter": 500})
        if polished.fun < achieved(best) and _within(mats, polished.x, limit):
            best = polished.x
    best = best / np.linalg.norm(best)
    value = float(radii_for_weightings(L, best[None, :])[0])
    if not np.isfinite(value) or not _within(mats, best, limit):
        return res  # the polish left the admissible set: keep IPOPT's answer
    infimum = exact_min_radius_weighting(L)["radius"]
    return {"H": best[None, :], "value": value, "radius": value, "infimum": infimum,
            "bound": None if res is None else res["bound"],
            "grid_best": None if search is None else search["grid_best"],
            "solver_status": "ipopt + sample + Nelder-Mead" if res else "sample + Nelder-Mead"}


def _map(mats):
    from ..design.weighting import characteristic_map

    return characteristic_map(mats)
