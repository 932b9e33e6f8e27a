"""Kind ``lqr``: one LQR design on any linear plant, continuous or sampled, verified.

``[design]`` keys
-----------------
q : list of n numbers, or Q : n x n matrix
    State weight (diagonal, or full and symmetric positive semidefinite).
    Default: the identity.
r : number or list of m numbers, or R : m x m matrix
    Input weight (positive definite). Default 1 (the identity).
N : n x m matrix, optional
    Cross weight of the cost ``x'Qx + u'Ru + 2 x'N u``.
T : number, optional
    Sampling period (s) of a discrete design of the ZOH-sampled continuous
    plant. A plant given with ``dt`` is already discrete and takes no ``T``.

The gain is ``u = -G x``, G of shape (inputs, states); ``gains.G`` is a flat
list for one input and a list of rows otherwise. Verification: the same gain
from python-control (``control.lqr`` / ``control.dlqr``), closed-loop
stability by eigenvalues, the Riccati residual and, for one input with no
cross weight, Kalman's return-difference inequality. Without slycot,
python-control solves the Riccati equation with the same scipy routine as the
design, so its agreement guards the set-up of the weights (Q, R, N, the
sampling) rather than the solver; the residual and Kalman's inequality are the
independent checks, and ``tests/test_lqr.py`` compares the gains with value
iteration and Kleinman's Newton iteration, which share nothing with scipy's
solvers.
"""

import time

import numpy as np

from ..errors import ParameterError, ProblemFileError, SolverError
from ..models import first_output
from ..problems import fields
from ..problems.result import Result, table
from .common import KindBase, check, plant, poles_sorted, result_base

KIND = "lqr"
KEYS = {"q", "Q", "r", "R", "N", "T"}


def plant_shape(model):
    """(states, inputs) of a model that has ``state_space``."""
    return int(model.ORDER), int(getattr(model, "INPUTS", 1))


def require_state_space(model, kind, path):
    """Kinds on a general linear plant need ``state_space``: a clear error otherwise."""
    if not hasattr(model, "state_space"):
        raise ProblemFileError(f"kind {kind} needs a state-space plant; model "
                               f"{model.NAME} has none", path, "model.name")


def weights_from_design(design, n, m, path):
    """Q (n x n), R (m x m) and N (n x m or None) from ``q``/``Q``, ``r``/``R``, ``N``."""
    W = fields.LIMITS["weight"]
    if "q" in design and "Q" in design:
        raise ProblemFileError("give either design.q or design.Q, not both", path, "design.Q")
    if "r" in design and "R" in design:
        raise ProblemFileError("give either design.r or design.R, not both", path, "design.R")
    if "Q" in design:
        Q = np.array(fields.matrix(design["Q"], "design.Q", path, (n, n), W))
    else:
        q = fields.number_list(design.get("q", [1.0] * n), "design.q", path, n, 0.0, maximum=W)
        Q = np.diag(q)
    if "R" in design:
        R = np.array(fields.matrix(design["R"], "design.R", path, (m, m), W))
    else:
        r = design.get("r", 1.0)
        if isinstance(r, list):
            R = np.diag(fields.number_list(r, "design.r", path, m, 0.0, maximum=W))
        else:
            value = fields.number(r, "design.r", path, 0.0, exclusive=True, maximum=W)
            R = value * np.eye(m)
    scale = max(np.abs(Q).max(), 1.0)
    if not np.allclose(Q, Q.T, rtol=0, atol=1e-12 * scale) or \
            np.linalg.eigvalsh(0.5 * (Q + Q.T)).min() < -1e-12 * scale:
        raise ProblemFileError("must be symmetric positive semidefinite", path,
                               "design.Q" if "Q" in design else "design.q")
    if not np.allclose(R, R.T, rtol=0, atol=1e-12 * max(np.abs(R).max(), 1.0)) or \
            np.linalg.eigvalsh(0.5 * (R + R.T)).min() <= 0:
        raise ProblemFileError("must be symmetric positive definite", path,
                               "design.R" if "R" in design else "design.r")
    N = None
    if "N" in design:
        N = np.array(fields.matrix(design["N"], "design.N", path, (n, m), W))
        # the cost must stay convex: [[Q, N], [N', R]] >= 0
        block = np.block([[Q, N], [N.T, R]])
        if np.linalg.eigvalsh(0.5 * (block + block.T)).min() < -1e-12 * scale:
            raise ProblemFileError("makes the cost indefinite ([[Q, N], [N', R]] must be "
                                   "positive semidefinite)", path, "design.N")
    return Q, R, N


def gain_value(G):
    """``gains.G`` as exported: a flat list for one input, rows otherwise."""
    G = np.atleast_2d(G)
    return G.ravel().tolist() if G.shape[0] == 1 else G.tolist()


def output_step(model, params, A, B, G):
    """Step metrics of the first output under ``u = chi - G x`` (command on the first input).

    The command is scaled so that the output settles at the model's
    ``STEP_OUTPUT`` (1 by default; the LST's chapter 3 step is 5e-8 rad).

    Returns
    -------
    (str, dict) or None
        The output's name and :func:`redesign.analysis.response.step_metrics`;
        None when the loop is not stable or the output does not see the command.
    """
    from ..analysis.response import step_metrics

    n = A.shape[0]
    Acl = A - B @ np.atleast_2d(G)
    if not np.all(np.isfinite(Acl)) or np.linalg.eigvals(Acl).real.max() >= 0:
        return None
    row, name = first_output(model, params, n)
    dc = float(row @ -np.linalg.solve(Acl, B[:, 0]))
    if not dc:
        return None
    return name, step_metrics(A, B, G, getattr(model, "STEP_OUTPUT", 1.0) / dc, row)


def gain_columns(n, m):
    """Column names of a gain's entries in tables: K0 .. for one input, Gij for several."""
    return [f"K{j}" for j in range(n)] if m == 1 else [f"G{i}{j}" for i in range(m)
                                                       for j in range(n)]


def _same_gain(which, Gc, G):
    rel = float(np.linalg.norm(Gc - G) / max(np.linalg.norm(G), 1e-300))
    return check(f"python-control {which} gives the same gain", rel <= 1e-8, rel,
                 f"relative difference {rel:.1e}")


def continuous_lqr_checks(A, B, G, Q, R, N=None):
    """Independent checks of a continuous LQR gain: python-control's gain, stability, Kalman.

    Kalman's return-difference inequality is checked for one input and no cross weight.
    """
    import control

    from ..design.lqr import return_difference_minimum

    n, m = np.shape(B)
    Gc = np.atleast_2d(control.lqr(A, B, Q, R, np.zeros((n, m)) if N is None else N)[0])
    poles = np.linalg.eigvals(A - B @ G)
    checks = [_same_gain("lqr", Gc, G),
              check("closed loop stable (eigenvalues of A - BG)", poles.real.max() < 0,
                    float(poles.real.max()))]
    if m == 1 and N is None:
        rd, omega = return_difference_minimum(A, B, G)
        checks.append(check("Kalman return difference |1 + G(jwI - A)^-1 B| >= 1",
                            rd >= 1 - 1e-6, rd, f"minimum {rd:.7f} at {omega:.3g} rad/s"))
    return checks


class LqrKind(KindBase):
    """``lqr``: one LQR design of any linear plant (see the module notes)."""

    KIND = KIND

    @staticmethod
    def validate_design(design, model, params, path):
        fields.no_unknown(design, KEYS, "design", path)
        require_state_space(model, KIND, path)
        n, m = plant_shape(model)
        Q, R, N = weights_from_design(design, n, m, path)
        T = None
        if "T" in design:
            if model.sampling_period(params) if hasattr(model, "sampling_period") else None:
                raise ProblemFileError("the plant is already discrete (model.dt): no T",
                                       path, "design.T")
            T = fields.number(design["T"], "design.T", path, 0.0, exclusive=True,
                              maximum=fields.LIMITS["time"])
        return {"Q": Q.tolist(), "R": R.tolist(), "N": None if N is None else N.tolist(),
                "T": T}

    @staticmethod
    def solve(problem):
        import control

        from ..analysis.sampling import zoh
        from ..design.lqr import dlqr_gain, lqr_gain

        model, params, d = problem.model, problem.model_params, problem.design
        A, B = plant(problem)
        n, m = B.shape
        Q, R = np.array(d["Q"]), np.array(d["R"])
        N = None if d["N"] is None else np.array(d["N"])
        Nz = np.zeros((n, m)) if N is None else N
        dt = model.sampling_period(params) if hasattr(model, "sampling_period") else None
        period = d["T"] if d["T"] is not None else dt
        t0 = time.perf_counter()
        base = result_base(problem, KIND)
        tables = {}
        try:
            if period is None:
                G, P = lqr_gain(A, B, Q, R, N)
                poles = np.linalg.eigvals(A - B @ G)
                residual = A.T @ P + P @ A - (P @ B + Nz) @ np.linalg.solve(R, B.T @ P + Nz.T) + Q
                checks = continuous_lqr_checks(A, B, G, Q, R, N)
                step = output_step(model, params, A, B, G)
                if step is not None:
                    output, metrics = step
                    tables["step"] = table(["output", *metrics],
                                           [[output, *metrics.values()]])
                domain = "s"
            else:
                phi, theta = (A, B) if d["T"] is None else zoh(A, B, period)
                G, P = dlqr_gain(phi, theta, Q, R, N)
                Gc = np.atleast_2d(control.dlqr(phi, theta, Q, R, Nz)[0])
                poles = np.linalg.eigvals(phi - theta @ G)
                K = R + theta.T @ P @ theta
                cross = phi.T @ P @ theta + Nz
                residual = phi.T @ P @ phi - P - cross @ np.linalg.solve(K, cross.T) + Q
                checks = [_same_gain("dlqr", Gc, G),
                          check("closed loop Schur stable (|eig| < 1)",
                                np.abs(poles).max() < 1, float(np.abs(poles).max()))]
                domain = "z"
        except (SolverError, ParameterError, np.linalg.LinAlgError) as exc:
            return Result(status="failed", message=str(exc), **base)
        rel_res = float(np.abs(residual).max() / max(np.abs(Q).max(), np.abs(P).max()))
        checks.append(check("Riccati residual", rel_res <= 1e-8, rel_res,
                            f"max |residual| / scale = {rel_res:.1e}"))
        ok = all(c["passed"] for c in checks)
        names = {"states": list(getattr(model, "STATES", [f"x{i + 1}" for i in range(n)])),
                 "inputs": list(getattr(model, "INPUT_NAMES", [f"u{j + 1}" for j in range(m)]))}
        return Result(
            status="optimal" if ok else "failed",
            message="" if ok else "verification failed",
            gains={"G": gain_value(G)},
            closed_loop={"domain": domain, "poles": poles_sorted(poles).tolist(), "T": period,
                         "gain_rows": names["inputs"], "gain_columns": names["states"]},
            tables=tables,
            solver={"name": "scipy.linalg.solve_%s_are" % ("continuous" if period is None
                                                          else "discrete"),
                    "time_s": time.perf_counter() - t0},
            verification=checks, **base)
