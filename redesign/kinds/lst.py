"""Problem kinds of the LST continuous-data design (Kuo & Singh 1974, ch. 2-3).

``lqr``, ``lqr-sweep``, ``inverse-lqr``, ``pole-placement`` and
``region-placement``. Each class provides ``validate_design``, ``solve`` and
``evaluate`` for the registry (:mod:`redesign.problems.registry`); the maths
lives in :mod:`redesign.design.lqr`, :mod:`redesign.design.placement` and :mod:`redesign.analysis`.
"""


import numpy as np

from ..errors import (InfeasibleDesignError, ParameterError, ProblemFileError, RedesignError,
                      SolverError)
from ..problems import fields
from ..problems.result import Result, table
from .common import (KindBase, check, gain_from_design, plant, poles_sorted, result_base,
                     verdict)
from .lqr import continuous_lqr_checks

#: Step command of chapter 3: chi = STEP * K0 gives theta_V -> STEP rad.
STEP = 5e-8


class LqrSweepKind(KindBase):
    """``lqr-sweep``: LQR gains for a list of diagonal weights, tabulated.

    On the LST, the rows of Table 2-1: ``rows`` = [[q1, q2], ...], ``q34`` =
    [1, 1] (Q = diag(q1, q2, q3, q4)), ``r`` = 1. On any other continuous plant:
    ``rows`` = [[q1, ..., qn], ...] (the diagonal of Q) and ``r`` (a number, or
    m numbers: the diagonal of R); the table gives the gain, the slowest decay,
    the smallest damping and the step metrics of the first output.
    """

    KIND = "lqr-sweep"

    @staticmethod
    def validate_design(design, model, params, path):
        from .lqr import plant_shape, require_state_space

        require_state_space(model, LqrSweepKind.KIND, path)
        lst = model.NAME == "lst"
        fields.no_unknown(design, {"rows", "q34", "r"} if lst else {"rows", "r"}, "design",
                          path)
        n, m = plant_shape(model)
        width = 2 if lst else n
        rows = design.get("rows")
        if not isinstance(rows, list) or not rows:
            raise ProblemFileError(f"must be a non-empty list of {width}-number rows (the "
                                   "diagonal of Q" + (", q1 and q2" if lst else "") + ")", path,
                                   "design.rows")
        if getattr(model, "sampling_period", lambda p: None)(params) is not None:
            raise ProblemFileError("lqr-sweep is for continuous plants (this one has dt)", path,
                                   "model.dt")
        W = fields.LIMITS["weight"]
        out = {"rows": [fields.number_list(r, f"design.rows[{i}]", path, width, 0.0, maximum=W)
                        for i, r in enumerate(rows)]}
        r = design.get("r", 1.0)
        if isinstance(r, list):
            fields.number_list(r, "design.r", path, m)
            out["r"] = [fields.number(v, f"design.r[{i}]", path, 0.0, exclusive=True,
                                      maximum=W) for i, v in enumerate(r)]
        else:
            out["r"] = fields.number(r, "design.r", path, 0.0, exclusive=True, maximum=W)
        if lst:
            out["q34"] = fields.number_list(design.get("q34", [1.0, 1.0]), "design.q34", path,
                                            2, 0.0, maximum=W)
        return out

    @staticmethod
    def solve(problem):
        if problem.model.NAME != "lst":
            return LqrSweepKind._solve_any(problem)
        from ..analysis.response import step_metrics
        from ..design.lqr import lqr_gain

        A, B = plant(problem)
        d = problem.design
        R = np.array([[d["r"]]])
        columns = ["q1", "q2", "K0", "K1", "K2", "K3", "pole_fast", "pole_real",
                   "pole_pair_re", "pole_pair_im", "overshoot_pct", "rise_time_s",
                   "settling_time_s", "overshoot_two_gains_pct"]
        rows, checks, cases = [], [], []
        base = result_base(problem, LqrSweepKind.KIND)
        for q1, q2 in d["rows"]:
            Q = np.diag([q1, q2, *d["q34"]])
            try:
                G, _ = lqr_gain(A, B, Q, R)
            except SolverError as exc:
                checks.append(check(f"q = ({q1:g}, {q2:g}): Riccati", False, None, str(exc)))
                continue
            poles = np.linalg.eigvals(A - B @ G)
            real = np.sort(poles[np.abs(poles.imag) < 1e-9].real)
            pair = poles[poles.imag > 1e-9]
            if real.size != 2 or pair.size != 1:
                pole_cols = [None] * 4
            else:
                pole_cols = [real[0], real[1], pair[0].real, pair[0].imag]
            m = step_metrics(A, B, G, STEP * G[0, 0])
            # the seed's simulations feed back theta_V and omega_V only (ch. 3)
            two = G.copy()
            two[0, 2:] = 0.0
            m2 = step_metrics(A, B, two, STEP * G[0, 0])
            rows.append([q1, q2, *G.ravel().tolist(), *pole_cols, m["overshoot_pct"],
                         m["rise_time_s"], m["settling_time_s"], m2["overshoot_pct"]])
            cases.append({"case": f"q1={q1:g}, q2={q2:g}", "T": None,
                          "gains": {"G": G.ravel().tolist()}})
            checks += [{**c, "name": f"q = ({q1:g}, {q2:g}): {c['name']}"}
                       for c in continuous_lqr_checks(A, B, G, Q, R)]
        return LqrSweepKind._result(base, "table2_1", columns, rows, cases, checks)



    @staticmethod
    def _solve_any(problem):
        """The sweep on a user's plant: one LQR per row of diagonal weights."""
        from ..design.lqr import lqr_gain
        from .lqr import gain_columns, gain_value, output_step

        A, B = plant(problem)
        n, m = B.shape
        d = problem.design
        R = np.diag(np.broadcast_to(np.asarray(d["r"], float), (m,)))
        base = result_base(problem, LqrSweepKind.KIND)
        columns = [*(f"q{j + 1}" for j in range(n)), *gain_columns(n, m), "slowest_decay",
                   "min_damping", "overshoot_pct", "rise_time_s", "settling_time_s"]
        rows, checks, cases = [], [], []
        for q in d["rows"]:
            label = "q = (" + ", ".join(f"{v:g}" for v in q) + ")"
            Q = np.diag(q)
            try:
                G, _ = lqr_gain(A, B, Q, R)
            except (SolverError, ParameterError) as exc:
                checks.append(check(f"{label}: Riccati", False, None, str(exc)))
                continue
            poles = np.linalg.eigvals(A - B @ G)
            step = output_step(problem.model, problem.model_params, A, B, G)
            metrics = step[1] if step else {"overshoot_pct": None, "rise_time_s": None,
                                            "settling_time_s": None}
            rows.append([*q, *G.ravel().tolist(), float(-poles.real.max()),
                         float((-poles.real / np.abs(poles)).min()), metrics["overshoot_pct"],
                         metrics["rise_time_s"], metrics["settling_time_s"]])
            cases.append({"case": label, "T": None, "gains": {"G": gain_value(G)}})
            checks += [{**c, "name": f"{label}: {c['name']}"}
                       for c in continuous_lqr_checks(A, B, G, Q, R)]
        return LqrSweepKind._result(base, "sweep", columns, rows, cases, checks)

    @staticmethod
    def _result(base, name, columns, rows, cases, checks):
        """The sweep's Result: optimal only with rows and every row's checks passed."""
        ok = bool(rows) and all(c["passed"] for c in checks)
        return Result(status="optimal" if ok else "failed",
                      message="" if ok else "verification failed", gains={}, cases=cases,
                      tables={name: table(columns, rows)},
                      solver={"name": "scipy.linalg.solve_continuous_are"},
                      verification=checks, **base)


#: The certificate is proved by Q >= 0 and the Riccati residual at (P, Q) with a
#: stabilising P (unique stabilising solution). B'P = RG is built into the SDP's
#: parametrisation, so the residual is round-off (below 1e-14 seen); 1e-8.
#: Q's smallest eigenvalue in normalised coordinates (largest about 1) may dip to
#: Clarabel's tolerance below zero: -1e-9.
RESIDUAL_TOL = 1e-8
PSD_TOL = 1e-9
#: Solving the LQR afresh from the certificate's Q is the second route. Its error
#: is the Riccati solver's conditioning for a nearly singular Q: 1e-12 ... 2e-7 over
#: random Q = diag(10^-2 ... 10^8), 2e-5 for q4 = 1e6 (K3 ~ 1000, a pole near
#: -1e7). Four significant digits, more than the seed prints: 1e-4.
RECOVERY_TOL = 1e-4


def inverse_lqr_verdict(A, B, G, R):
    """SDP verdict for one gain, with the frequency-domain witness and their agreement.

    Returns a dict with ``stable``, ``sdp`` (feasible / infeasible / None when
    unstable), ``margin``, ``kalman_min``, ``omega``, ``agree``,
    ``recovery_error`` and the certificate (``Q``) when feasible.
    """
    from ..design.lqr import (inverse_lqr_certificate, recover_gain, return_difference_minimum,
                      riccati_certificate_check)

    G = np.atleast_2d(np.asarray(G, float))
    stable = bool(np.linalg.eigvals(A - B @ G).real.max() < 0)
    kalman, omega = return_difference_minimum(A, B, G, R=R)
    out = {"stable": stable, "kalman_min": kalman, "omega": omega, "sdp": None,
           "margin": None, "Q": None, "recovery_error": None}
    if not stable:
        out["agree"] = True  # no SDP: the structural reason decides
        out["reason"] = "closed loop A - BG is not asymptotically stable, and every LQR gain is"
        return out
    cert = inverse_lqr_certificate(A, B, G, R)
    out["sdp"] = "feasible" if cert["feasible"] else "infeasible"
    out["margin"] = cert["margin"]
    # Kalman: optimal iff |1 + L(jw)| >= 1 for all w; 1e-6 covers the grid search's
    # resolution near the high-frequency limit 1.
    out["agree"] = cert["feasible"] == (kalman >= 1.0 - 1e-6)
    if cert["feasible"]:
        out["Q"] = cert["Q"]
        out["residual"] = cert["residual"]
        out["riccati_residual"], out["closed_loop_max_re"] = riccati_certificate_check(cert)
        out["q_min_eig"] = float(np.linalg.eigvalsh(cert["Q_normalised"]).min())
        Gr = recover_gain(cert)
        out["recovery_error"] = float(np.linalg.norm(Gr - G) / np.linalg.norm(G))
    return out


def _certificate_checks(verdict, prefix):
    """Checks of a feasible verdict's certificate (none when infeasible)."""
    if verdict["recovery_error"] is None:
        return []
    return [
        check(f"{prefix}certificate Q is positive semidefinite",
               verdict["q_min_eig"] >= -PSD_TOL, verdict["q_min_eig"],
               f"smallest eigenvalue of the normalised Q {verdict['q_min_eig']:.2e}"),
        check(f"{prefix}certificate (P, Q) solves the Riccati equation with a stabilising P",
               verdict["riccati_residual"] <= RESIDUAL_TOL and verdict["closed_loop_max_re"] < 0,
               verdict["riccati_residual"],
               f"relative residual {verdict['riccati_residual']:.1e}, closed-loop max Re "
               f"{verdict['closed_loop_max_re']:.3g} (scaled)"),
        check(f"{prefix}LQR solved afresh with the certificate Q recovers G",
               verdict["recovery_error"] <= RECOVERY_TOL, verdict["recovery_error"],
               f"relative error {verdict['recovery_error']:.1e}"),
    ]


class InverseLqrKind(KindBase):
    """``inverse-lqr``: is a given gain LQR-optimal for some Q >= 0?

    ``[design]``: ``G`` = [g1, g2, g3, g4] or ``law`` = "A" | "B" | "C"
    (default law A), ``r`` = 1, ``table_rows`` = Table 2-1 weights [[q1, q2], ...]
    to test as well, ``scan`` = [n0, n1] grid of stabilising (K0, K1, 0, 0)
    gains used to test condition 2-34.
    """

    KIND = "inverse-lqr"
    VERIFIED_STATUSES = ("feasible", "infeasible")

    @staticmethod
    def validate_design(design, model, params, path):
        from .lqr import plant_shape, require_state_space

        require_state_space(model, InverseLqrKind.KIND, path)
        fields.no_unknown(design, {"G", "law", "r", "R", "table_rows", "scan"}, "design", path)
        n, m = plant_shape(model)
        lst = model.NAME == "lst"
        if m > 1:
            return InverseLqrKind._validate_multi_input(design, path, n, m)
        for key in ("table_rows", "scan"):
            if key in design and not lst:
                raise ProblemFileError("is about the LST's Table 2-1 and condition 2-34; "
                                       "other plants test design.G", path, f"design.{key}")
        G, law = gain_from_design(design, path, model=model)
        rows = design.get("table_rows", [])
        if not isinstance(rows, list):
            raise ProblemFileError("must be a list of [q1, q2]", path, "design.table_rows")
        scan = design.get("scan", [6, 6] if lst else [0, 0])
        if not isinstance(scan, list) or len(scan) != 2:
            raise ProblemFileError(f"must be [n0, n1]; got {scan!r}", path, "design.scan")
        return {"G": G, "law": law,
                "r": fields.number(design.get("r", 1.0), "design.r", path, 0.0, exclusive=True,
                                   maximum=fields.LIMITS["weight"]),
                "table_rows": [fields.number_list(r, f"design.table_rows[{i}]", path, 2, 0.0,
                                                  maximum=fields.LIMITS["weight"])
                               for i, r in enumerate(rows)],
                "scan": [fields.integer(v, f"design.scan[{i}]", path, 0, 40)
                         for i, v in enumerate(scan)]}

    @staticmethod
    def _validate_multi_input(design, path, n, m):
        """``G`` (m rows of n) and ``r`` (R = r I) or ``R`` (m x m, positive definite)."""
        for key in ("law", "table_rows", "scan"):
            if key in design:
                raise ProblemFileError("is for single-input plants; give design.G as m rows",
                                       path, f"design.{key}")
        if "G" not in design:
            raise ProblemFileError(f"missing: the gain to test ({m} rows of {n})", path,
                                   "design.G")
        if "r" in design and "R" in design:
            raise ProblemFileError("give either design.r or design.R, not both", path,
                                   "design.R")
        G = fields.matrix(design["G"], "design.G", path, (m, n), maximum=fields.LIMITS["gain"])
        if "R" in design:
            R = np.array(fields.matrix(design["R"], "design.R", path, (m, m),
                                       maximum=fields.LIMITS["weight"]))
            if not np.allclose(R, R.T) or np.linalg.eigvalsh((R + R.T) / 2).min() <= 0:
                raise ProblemFileError("must be symmetric positive definite", path, "design.R")
        else:
            r = fields.number(design.get("r", 1.0), "design.r", path, 0.0, exclusive=True,
                              maximum=fields.LIMITS["weight"])
            R = r * np.eye(m)
        return {"G": G, "law": None, "R": R.tolist(), "table_rows": [], "scan": [0, 0]}

    @staticmethod
    def solve(problem):
        from ..design.lqr import lqr_gain

        A, B = plant(problem)
        d = problem.design
        R = np.array(d["R"]) if "R" in d else np.array([[d["r"]]])
        base = result_base(problem, InverseLqrKind.KIND)
        G = np.atleast_2d(np.array(d["G"], float))
        try:
            main = inverse_lqr_verdict(A, B, G, R)
        except (SolverError, ParameterError) as exc:
            return Result(status="failed", message=str(exc), **base)

        cases = ([(f"law {k}", np.array([v[0]])) for k, v in problem.model.CONTROL_LAWS.items()]
                 if B.shape[1] == 1 else [])
        for q1, q2 in d["table_rows"]:
            cases.append((f"Table 2-1 q=({q1:g},{q2:g})",
                          lqr_gain(A, B, np.diag([q1, q2, 1.0, 1.0]), R)[0]))
        from .lqr import gain_columns, gain_value

        lst = problem.model.NAME == "lst"
        columns = ["case", *gain_columns(*B.shape), "stable", "sdp", "margin",
                   "kalman_min", "omega_rad_s", "agree", "recovery_error",
                   *(["K0_ge_102.86K1"] if lst else [])]
        rows, checks = [], []
        for name, Gc in cases:
            try:
                v = inverse_lqr_verdict(A, B, Gc, R)
            except (SolverError, ParameterError) as exc:
                checks.append(check(f"{name}: SDP", False, None, str(exc)))
                continue
            rows.append([name, *Gc.ravel().tolist(), v["stable"], v["sdp"], v["margin"],
                         v["kalman_min"], v["omega"], v["agree"], v["recovery_error"],
                         *([bool(Gc[0, 0] >= 102.86 * Gc[0, 1]) if not Gc[0, 2:].any()
                            else None] if lst else [])])
            checks.append(check(f"{name}: SDP verdict agrees with Kalman's frequency test",
                                 v["agree"], v["kalman_min"]))
            checks += _certificate_checks(v, f"{name}: ")
        tables = {"cases": table(columns, rows)} if rows else {}
        scan_rows = InverseLqrKind._scan(A, B, R, d["scan"], checks)
        if scan_rows is not None:
            tables["condition_2_34_scan"] = scan_rows

        measure = "|1 + L(jw)|" if B.shape[1] == 1 else "sigma_min(R^1/2 (I + L(jw)) R^-1/2)"
        checks.insert(0, check("SDP verdict agrees with Kalman's frequency test", main["agree"],
                                main["kalman_min"],
                                f"min {measure} = {main['kalman_min']:.6f} at "
                                f"{main['omega']:.4g} rad/s"))
        checks[1:1] = _certificate_checks(main, "")
        ok = all(c["passed"] for c in checks)
        if main["sdp"] == "feasible":
            status, certificate = "feasible", {
                "Q": main["Q"], "margin": main["margin"],
                "riccati_residual": main["riccati_residual"],
                "recovery_error": main["recovery_error"]}
        elif main["sdp"] == "infeasible":
            status = "infeasible"
            certificate = {"omega": main["omega"], "return_difference": main["kalman_min"],
                           "margin": main["margin"]}
        else:
            status, certificate = "infeasible", {"reason": main["reason"]}
        if not ok:
            status = "failed"
        return Result(status=status, message="" if ok else "verification failed: " + "; ".join(
                          c["name"] for c in checks if not c["passed"]),
                      gains={"G": gain_value(G)}, certificate=certificate,
                      closed_loop={"domain": "s", "poles": poles_sorted(
                          np.linalg.eigvals(A - B @ G)).tolist()},
                      tables=tables, solver={"name": "clarabel (cvxpy)"},
                      verification=checks, **base)

    @staticmethod
    def _scan(A, B, R, counts, checks):
        """Condition 2-34 on a grid of (K0, K1, 0, 0): how many stable gains satisfy it,
        and how many the SDP finds optimal."""
        n0, n1 = counts
        if n0 == 0 or n1 == 0:
            return None
        rows = []
        for K0 in np.geomspace(10.0, 1e5, n0):
            for K1 in np.geomspace(10.0, 1e5, n1):
                G = np.array([[K0, K1, 0.0, 0.0]])
                v = inverse_lqr_verdict(A, B, G, R)
                rows.append([K0, K1, v["stable"], bool(K0 >= 102.86 * K1),
                             v["sdp"] or "unstable", v["kalman_min"], v["agree"]])
        checks.append(check("scan of (K0, K1, 0, 0): SDP agrees with Kalman wherever stable",
                             all(r[-1] for r in rows), len(rows)))
        return table(["K0", "K1", "stable", "satisfies_2_34", "sdp", "kalman_min", "agree"],
                     rows)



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
            rows.append([case["label"], ", ".join(_pole_text(p) for p in case["poles"]),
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


def _pole_text(p):
    p = complex(p)
    return f"{p.real:g}" if p.imag == 0 else f"{p.real:g}{p.imag:+g}j"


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
        from ..design.placement import in_region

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
        from ..design.min_norm_placement import min_norm_region_gain, poles_inside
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
