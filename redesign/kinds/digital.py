"""Problem kinds of digital redesign (Kuo & Singh 1974, ch. 4-5).

``digital-redesign`` (state matching for a law, a weighting H and sampling
periods T) and ``h-bounds`` (the admissible weightings of a 2-state example);
the weighting chosen by optimisation is :mod:`.optimal_h`. The design keys
they share (``law``/``G0``/``E0``, ``T``, the continuous plant) are read here.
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
