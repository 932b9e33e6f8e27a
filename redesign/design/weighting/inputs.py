"""The weighting H of the state-matching redesign for a plant with several inputs.

With m inputs the redesigned gain ``G_W = (H theta)^-1 H D`` (eq. 5-3) depends
on H only through ``P = (H theta)^-1 H``, which satisfies ``P theta = I_m``;
conversely every P with ``P theta = I_m`` is such a weighting (itself). So the
weightings are searched in the coordinates of that affine set::

    H = P0 + Z N',   P0 = theta^+ (pseudo-inverse),  N = basis of null(theta'),

with Z of shape m x (n - m), free: ``H theta_ref = I`` for the reference
period (and scenario), and ``G_W = P D`` is affine in Z there. The
characteristic polynomial of ``phi - theta G_W`` is then a polynomial in Z
(of degree m: a rank-m update), and ``min r`` subject to the Schur-Cohn
conditions of ``p(r z)`` (:func:`redesign.analysis.stability.schur_margin_conditions`),
the gain limit ``|G_W,ij| <= cap`` and ``det(H theta_s) > 0`` is a smooth NLP
for IPOPT. For other scenarios s (another T, other plant parameters) the
same H gives ``G_s = (H theta_s)^-1 H D_s``, rational in Z; the robust problem
takes the worst over a scenario set (:mod:`.robust`).

For one input this is the hyperplane of :mod:`.weighting` in other
coordinates, which the tests use as a cross-check. Unlike that case, no closed
form of the unlimited optimum is known for several inputs, and with
``m (n - m) >= n`` free entries a deadbeat design is usually reachable, so the
gain limit is what makes the problem well posed.

Candidates and the verification sample are uniform points of the admissible
polytope ``{Z : |G_W(Z)| <= cap}`` (hit-and-run, :func:`polytope_samples`).
"""

import numpy as np

from ...analysis.extended import characteristic_coefficients
from ...analysis.stability import schur_margin_conditions
from ...errors import SolverError
from ..nlp import ipopt_solver
from . import SPLIT_LIMIT

#: ``det(H theta_s)`` admitted (it is 1 at the reference scenario): a sign change
#: of it inside the scenario box would pass through infinite gains.
DET_MIN = 1e-2
#: ``H theta`` with a larger condition number gives no gain (NaN).
COND_MAX = 1e12
#: IPOPT iterations per start: the runs that converge here take at most ~400
#: (the aircraft's scenario exchange); the others are better cut short.
MAX_ITER = 500


class WeightingFrame:
    """Coordinates ``z`` (length m (n - m)) of the weightings with ``H theta = I``.

    Parameters
    ----------
    theta : array_like, shape (n, m)
        Input matrix of the reference sampling period.
    D : array_like, shape (n, n)
        ``e^{AT} - e^{(A - B G0) T}`` of that period: each column of Z is scaled
        so that a unit step moves G_W by about one (the raw sensitivities differ
        by orders of magnitude at small T, where D is nearly of rank m).
    """

    def __init__(self, theta, D):
        from scipy.linalg import null_space

        theta = np.asarray(theta, float)
        n, m = theta.shape
        self.P0 = np.linalg.pinv(theta)
        self.N = null_space(theta.T)
        self.shape = (m, n - m)
        self.scale = 1.0 / np.maximum(np.linalg.norm(self.N.T @ np.asarray(D, float), axis=1),
                                      1e-300)

    @property
    def size(self):
        return self.shape[0] * self.shape[1]

    def weighting(self, z):
        """H for coordinates ``z`` (stacked: shape (..., size) gives (..., m, n))."""
        z = np.asarray(z, float)
        Z = z.reshape(z.shape[:-1] + self.shape) * self.scale
        return self.P0 + Z @ self.N.T

    def symbolic_weighting(self, z):
        """H (CasADi, m x n) for a symbol ``z`` of length :attr:`size` (row-major as numpy)."""
        import casadi

        m, k = self.shape
        Z = casadi.reshape(z, k, m).T
        return casadi.DM(self.P0) + casadi.mtimes(casadi.mtimes(Z, casadi.diag(self.scale)),
                                                  casadi.DM(self.N.T))

    def coordinates(self, H, theta):
        """``z`` of a weighting H (any scale: ``(H theta)^-1 H`` is what counts)."""
        H = np.atleast_2d(np.asarray(H, float))
        P = np.linalg.solve(H @ theta, H)
        return ((P - self.P0) @ self.N / self.scale).ravel()


def orthonormal_rows(H):
    """The weighting with orthonormal rows spanning H's row space: the same G_W (G_W
    depends on H only up to a left factor) from a well-conditioned representative."""
    Q, R = np.linalg.qr(np.asarray(H, float).T)
    return (Q * np.sign(np.diag(R))[None, :]).T


def gains(H, theta, D):
    """``G_W = (H theta)^-1 H D`` for stacked weightings (..., m, n); NaN where singular."""
    H = np.asarray(H, float)
    Ht = H @ theta
    G = np.full(H.shape[:-2] + (theta.shape[1], theta.shape[0]), np.nan)
    ok = np.linalg.cond(Ht) < COND_MAX
    if np.any(ok):
        G[ok] = np.linalg.solve(Ht[ok], (H @ D)[ok])
    return G


def radii(G, phi, theta):
    """Spectral radii of ``phi - theta G`` for stacked gains (..., m, n); NaN rows stay NaN."""
    G = np.asarray(G, float)
    out = np.full(G.shape[:-2], np.nan)
    ok = np.all(np.isfinite(G), axis=(-2, -1))
    if np.any(ok):
        out[ok] = np.abs(np.linalg.eigvals(phi - theta @ G[ok])).max(axis=-1)
    return out


def stack_scenarios(frame, scenarios):
    """phi, theta, D of the scenarios stacked, and each ``det(P0 theta_s)`` (the
    reference of :data:`DET_MIN`), for :func:`worst_radius`."""
    phi, theta, D = (np.stack([s[k] for s in scenarios]) for k in ("phi", "theta", "D"))
    return phi, theta, D, np.linalg.det(frame.P0 @ theta)


def worst_radius(frame, scenarios, z, cap):
    """Worst radius over the scenarios at ``z`` and the gain excess ``max |G| / cap - 1``.

    ``scenarios`` is a list of redesign matrices, or their :func:`stack_scenarios`
    (the optimiser's inner loop: one batched solve and eigenvalue call for all).
    """
    if isinstance(scenarios, list):
        scenarios = stack_scenarios(frame, scenarios)
    phi, theta, D, det_ref = scenarios
    H = frame.weighting(z)
    Ht = H @ theta
    if np.any(np.linalg.det(Ht) < DET_MIN * det_ref):
        return np.inf, np.inf
    G = np.linalg.solve(Ht, H @ D)
    if not np.all(np.isfinite(G)):
        return np.inf, np.inf
    rho = float(np.abs(np.linalg.eigvals(phi - theta @ G)).max())
    return rho, float(np.abs(G).max()) / cap - 1.0


def gain_map(frame, mats):
    """``(A_G, g0)`` with ``vec(G_W(z)) = g0 + A_G z`` for one scenario (affine where
    ``H theta = I``, i.e. at the frame's own reference)."""
    theta, D = mats["theta"], mats["D"]
    g0 = gains(frame.weighting(np.zeros(frame.size))[None], theta, D)[0].ravel()
    cols = [gains(frame.weighting(e)[None], theta, D)[0].ravel() - g0
            for e in np.eye(frame.size)]
    return np.array(cols).T, g0


def polytope_samples(A_ub, b_ub, count, seed=0, chains=200, burn=30):
    """Points spread uniformly over ``{y : A_ub y <= b_ub}`` (bounded), by hit-and-run.

    ``chains`` walks start at the Chebyshev centre (a linear programme) and
    take ``burn`` steps before their states are kept: each step picks a random
    direction and a uniform point of the chord through the polytope.

    Returns
    -------
    ndarray, shape (count, dim)
        Empty (0, dim) when the polytope has no interior.
    """
    from scipy.optimize import linprog

    dim = A_ub.shape[1]
    norms = np.linalg.norm(A_ub, axis=1)
    lp = linprog(np.r_[np.zeros(dim), -1.0], A_ub=np.hstack([A_ub, norms[:, None]]),
                 b_ub=b_ub, bounds=[(None, None)] * dim + [(0, None)])
    if lp.status != 0 or lp.x[-1] <= 0:
        return np.zeros((0, dim))
    rng = np.random.default_rng(seed)
    X = np.repeat(lp.x[:dim][None, :], chains, axis=0)
    kept, steps = [], burn + int(np.ceil(count / chains))
    for step in range(steps):
        d = rng.normal(size=X.shape)
        d /= np.linalg.norm(d, axis=1)[:, None]
        Ad = d @ A_ub.T
        slack = np.maximum(b_ub - X @ A_ub.T, 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = slack / Ad
        hi = np.where(Ad > 0, ratio, np.inf).min(axis=1)
        lo = np.where(Ad < 0, ratio, -np.inf).max(axis=1)
        X = X + (lo + (hi - lo) * rng.random(chains))[:, None] * d
        if step >= burn:
            kept.append(X.copy())
    return np.concatenate(kept)[:count]


def admissible_sample(frame, mats, cap, count, seed):
    """Uniform admissible coordinates z of one scenario and their radii.

    Returns
    -------
    Z : ndarray, shape (count, size)
    rho : ndarray, shape (count,)
        Float64 eigenvalue radii of ``phi - theta G_W(z)``.
    """
    A_G, g0 = gain_map(frame, mats)
    A_ub = np.vstack([A_G, -A_G])
    b_ub = np.concatenate([cap - g0, cap + g0])
    Z = polytope_samples(A_ub, b_ub, count, seed)
    if not len(Z):
        return Z, np.zeros(0)
    G = (g0 + Z @ A_G.T).reshape(len(Z), *frame.shape[:1], mats["theta"].shape[0])
    return Z, radii(G, mats["phi"], mats["theta"])


def _nlp(frame, scenarios, cap, objective, r_max, horizon):
    import casadi

    z = casadi.SX.sym("z", frame.size)
    t = casadi.SX.sym("t")
    H = frame.symbolic_weighting(z)
    g, lbg, ubg = [], [], []
    m, n = frame.shape[0], scenarios[0]["phi"].shape[0]
    for s in scenarios:
        Ht = casadi.mtimes(H, casadi.DM(s["theta"]))
        ref = float(np.linalg.det(frame.P0 @ s["theta"]))
        G = casadi.solve(Ht, casadi.mtimes(H, casadi.DM(s["D"])))
        M = casadi.DM(s["phi"]) - casadi.mtimes(casadi.DM(s["theta"]), G)
        coeffs = characteristic_coefficients([[M[i, j] for j in range(n)] for i in range(n)])
        if objective == "spectral_radius":
            values, _ = schur_margin_conditions(coeffs, t, scale_by_radius=True)
        else:
            values, _ = schur_margin_conditions(coeffs, r_max)
        g += [casadi.det(Ht) / ref, *values, casadi.vec(G) / cap]
        lbg += [DET_MIN, *[0.0] * len(values), *[-1.0] * (m * n)]
        ubg += [np.inf, *[np.inf] * len(values), *[1.0] * (m * n)]
    if objective == "spectral_radius":
        x, f = casadi.vertcat(z, t), t
    else:  # the state-matching error of the one scenario over the horizon (as .weighting)
        s = scenarios[0]
        f, Mk, Pk, total = 0.0, casadi.DM.eye(n), np.eye(n), 0.0
        for _ in range(horizon):
            Mk = casadi.mtimes(M, Mk)
            Pk = s["phi_c"] @ Pk
            f = f + casadi.sumsqr(Mk - casadi.DM(Pk))
            total += float(np.sum(Pk ** 2))
        x, f = z, f / max(total, 1e-300)
    solver = ipopt_solver("weighting_inputs", {"x": x, "f": f, "g": casadi.vertcat(*g)},
                          max_iter=MAX_ITER)
    return solver, lbg, ubg, (casadi.Function("f", [x], [f]) if objective != "spectral_radius"
                              else None)


def minimise_weighting(frame, scenarios, cap, starts, objective="spectral_radius",
                       r_max=0.99, horizon=20):
    """The weighting with the smallest worst radius (or matching error) over scenarios.

    Parameters
    ----------
    frame : WeightingFrame
        Coordinates of the weightings (built on the reference scenario).
    scenarios : list of dict
        ``phi``, ``theta``, ``D`` (and ``phi_c`` for matching, one scenario) of
        :func:`redesign.design.digital.redesign_matrices`.
    cap : float
        Gain limit: every ``|G_W,ij| <= cap`` in every scenario.
    starts : list of array_like
        Starting coordinates z (IPOPT multistart).
    objective : {"spectral_radius", "matching"}
        As :func:`redesign.design.weighting.optimise_weighting`.

    Returns
    -------
    dict
        ``z``, ``H`` (m, n), ``value`` (worst float64 eigenvalue radius, or the
        matching error), ``radius``, ``bound`` (IPOPT's epigraph t), ``runs``,
        ``solver_status``.

    Notes
    -----
    The epigraph optimum is a coalesced root, which floating point splits; the
    best confirmed IPOPT points are then polished by Nelder-Mead on the
    achieved worst radius with an exact (L1) penalty on the gain limit, so the
    value returned is what the weighting achieves.

    Where IPOPT confirms no point, the admissible starts are polished instead
    (``bound`` is then None).

    Raises
    ------
    SolverError
        No start led to a point whose eigenvalues confirm it, and no start is
        admissible.
    """
    from scipy.optimize import minimize

    solver, lbg, ubg, f_match = _nlp(frame, scenarios, cap, objective, r_max, horizon)
    radius_only = objective == "spectral_radius"
    stacked = stack_scenarios(frame, scenarios)
    runs, at_start = [], []
    for z0 in starts:
        rho0, excess0 = worst_radius(frame, stacked, z0, cap)
        at_start.append((rho0, excess0))
        if radius_only:
            t0 = min(1.02 * rho0 + 1e-3, 10.0) if np.isfinite(rho0) else 2.0
            x0, lbx, ubx = np.append(z0, t0), [-1e6] * frame.size + [1e-6], [1e6] * (frame.size
                                                                                  + 1)
        else:
            x0, lbx, ubx = np.asarray(z0, float), [-1e6] * frame.size, [1e6] * frame.size
        sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        stats = solver.stats()
        x = np.asarray(sol["x"]).ravel()
        z = x[:frame.size]
        rho, excess = worst_radius(frame, stacked, z, cap)
        within = excess <= 1e-6
        bound = float(x[-1]) if radius_only else None
        if radius_only:
            confirmed = (stats["success"] and np.isfinite(rho) and within
                         and rho <= SPLIT_LIMIT * bound + 1e-6)
            value = rho
        else:
            confirmed = stats["success"] and within and rho <= r_max * (1 + 1e-6)
            value = float(sol["f"])
        runs.append({"z": z, "value": value, "rho": rho, "bound": bound,
                     "status": stats["return_status"], "confirmed": bool(confirmed)})
    confirmed = sorted((r for r in runs if r["confirmed"]), key=lambda r: r["value"])
    if not confirmed:
        # IPOPT can fail at a coalesced point, where the conditions' gradients vanish
        # (seen in scenario exchange); an admissible start is then polished alone
        admissible = []
        for z0, (rho0, excess0) in zip(starts, at_start):
            if np.isfinite(rho0) and excess0 <= 1e-9 and (radius_only or rho0 <= r_max):
                admissible.append({"z": np.asarray(z0, float), "rho": rho0, "bound": None,
                                   "value": rho0 if radius_only else float(f_match(z0)),
                                   "status": "start (IPOPT: " + ", ".join(
                                       sorted({r["status"] for r in runs})) + ")"})
        if not admissible:
            raise SolverError("IPOPT found no confirmed weighting "
                              f"(statuses: {sorted({r['status'] for r in runs})})")
        confirmed = sorted(admissible, key=lambda r: r["value"])
    best = dict(confirmed[0])

    def penalised(z):
        rho, excess = worst_radius(frame, stacked, z, cap)
        if not np.isfinite(rho):
            return 1e3
        if radius_only:
            return rho + 10.0 * max(0.0, excess - 1e-9)
        return (float(f_match(z)) + 10.0 * max(0.0, excess - 1e-9)
                + 10.0 * max(0.0, rho / r_max - 1.0))

    if radius_only or f_match is not None:
        for run in confirmed[:2]:
            res = minimize(penalised, run["z"], method="Nelder-Mead",
                           options={"xatol": 1e-11, "fatol": 1e-13,
                                    "maxiter": 400 * frame.size})
            rho, excess = worst_radius(frame, stacked, res.x, cap)
            ok = np.isfinite(rho) and excess <= 1e-9 and (radius_only or rho <= r_max)
            value = rho if radius_only else float(f_match(res.x))
            if ok and value < best["value"]:
                best = {**best, "z": res.x, "value": value, "rho": rho,
                        "status": best["status"] + " + Nelder-Mead"}
    return {"z": best["z"], "H": frame.weighting(best["z"]), "value": best["value"],
            "radius": best["rho"], "bound": best["bound"], "runs": runs,
            "solver_status": best["status"]}
