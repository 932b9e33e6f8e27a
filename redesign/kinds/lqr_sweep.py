"""Kind ``lqr-sweep``: LQR gains for a list of diagonal weights, with decay, damping
and step metrics, on any continuous plant; on the LST, Table 2-1 (Kuo & Singh 1974, ch. 2-3).

The class provides ``validate_design`` and ``solve`` for the registry
(:mod:`redesign.problems.registry`); the maths lives in :mod:`redesign.design.lqr`.
"""

import numpy as np

from ..errors import ParameterError, ProblemFileError, SolverError
from ..problems import fields
from ..problems.result import Result, table
from .common import KindBase, check, plant, result_base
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
