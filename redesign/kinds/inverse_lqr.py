"""Kind ``inverse-lqr``: an SDP certificate Q that makes a given gain LQR-optimal, checked
by Kalman's frequency condition, on any plant (Kuo & Singh 1974, ch. 2-3).

The class provides ``validate_design`` and ``solve`` for the registry
(:mod:`redesign.problems.registry`); the maths lives in :mod:`redesign.design.lqr`.
"""

import numpy as np

from ..errors import ParameterError, ProblemFileError, SolverError
from ..problems import fields
from ..problems.result import Result, table
from .common import KindBase, check, gain_from_design, plant, poles_sorted, result_base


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
