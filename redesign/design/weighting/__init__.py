"""Choosing the weighting H of the state-matching redesign by optimisation.

For one input the redesigned loop ``M(H) = phi - theta (H D)/(H theta)`` is a
rank-one update of ``phi``, and its characteristic polynomial, multiplied by
``H theta``, is *linear* in H (:func:`characteristic_map`)::

    (H theta) |zI - M(H)| = (H theta) |zI - phi| + H D adj(zI - phi) theta.

So the Schur-Cohn conditions "all roots inside radius r" are polynomials in
(H, r), and the epigraph problem ``min r`` (or a response-matching objective
under a radius margin) is a smooth NLP for CasADi/IPOPT. Verified outside the
solver by eigenvalues and by sampling H on the unit sphere.
"""

import numpy as np

from ...analysis.stability import is_schur_stable, polynomial_roots, schur_margin_conditions
from ...errors import DimensionError, SolverError
from ..nlp import ipopt_solver


def characteristic_map(mats):
    """Matrix L with ``L @ h = (h theta) * coefficients of |zI - M(h)|``.

    Parameters
    ----------
    mats : dict
        From :func:`redesign.design.digital.redesign_matrices` (single input).

    Returns
    -------
    ndarray, shape (n + 1, n)
        Row 0 is ``theta'``; row k+1 is ``c_{k+1} theta' + (D N_k theta)'``
        with ``adj(zI - phi) = sum_k z^(n-1-k) N_k`` (Faddeev-LeVerrier:
        ``N_0 = I``, ``N_k = phi N_{k-1} + c_k I``, c the coefficients of
        ``|zI - phi|``).
    """
    phi, theta, D = mats["phi"], mats["theta"], mats["D"]
    if theta.shape[1] != 1:
        raise DimensionError("the weighting optimisation is for single-input models")
    n = phi.shape[0]
    th = theta[:, 0]
    c = np.real(np.poly(phi))
    L = np.zeros((n + 1, n))
    L[0] = th
    N = np.eye(n)
    for k in range(n):
        if k > 0:
            N = phi @ N + c[k] * np.eye(n)
        L[k + 1] = c[k + 1] * th + D @ N @ th
    return L


def column_scaling(L):
    """``S`` with ``S_j = 1 / ||column j of L||`` (1e300 for a zero column): a weighting
    H = S h is searched through h, on whose unit sphere the columns weigh alike (those
    of the LST's L differ by five orders of magnitude)."""
    return 1.0 / np.maximum(np.linalg.norm(L, axis=0), 1e-300)


def radii_for_weightings(L, Hs):
    """Spectral radius of ``M(h)`` for stacked weightings, from the linear map."""
    return radii_of_coefficients(np.atleast_2d(Hs) @ L.T)


def radii_of_coefficients(coeffs):
    """Largest root modulus of each row of ``(h theta) |zI - M(h)|`` coefficients; NaN
    where the leading coefficient vanishes (H theta = 0 to rounding: no loop)."""
    out = np.full(coeffs.shape[0], np.nan)
    ok = np.abs(coeffs[:, 0]) > 1e-14 * np.abs(coeffs).max(axis=1)
    out[ok] = np.abs(polynomial_roots(coeffs[ok])).max(axis=-1)
    return out


#: Smallest |H theta| admitted, as a fraction of ||theta|| in scaled coordinates.
LEAD_FRACTION = 1e-2
#: A run counts only if the achieved radius is within this factor of the epigraph
#: bound: a quadruple root split by the solver's tolerance (1e-12) spreads by about
#: its fourth root relative to the coefficients, seen up to 30 % on the LST; a
#: larger gap means the NLP stopped at a degenerate point of the conditions.
SPLIT_LIMIT = 1.5


def _starts(n, seed_choices, random_starts, seed):
    rng = np.random.default_rng(seed)
    starts = [np.asarray(h, float) / np.linalg.norm(h) for h in seed_choices]
    starts += list(rng.normal(size=(random_starts, n)))
    return [s / np.linalg.norm(s) for s in starts]


def optimise_weighting(mats, objective="spectral_radius", r_max=0.99, horizon=20,
                       seed_choices=(), random_starts=8, seed=0, gain_limit=None):
    """Best unit-norm H for one sampling period (IPOPT multistart).

    Parameters
    ----------
    mats : dict
        Redesign matrices (single input).
    objective : {"spectral_radius", "matching"}
        (a) smallest spectral radius of ``M(H)``; (b) smallest state-matching
        error ``sum_k ||M(H)^k - phi_c^k||_F^2 / sum_k ||phi_c^k||_F^2`` over
        ``horizon`` steps (the digital transition matrices against the
        continuous closed loop's at the sampling instants, every initial
        state at once), subject to every root in ``|z| <= r_max``.
    r_max : float
        Radius margin (< 1) of the Schur-Cohn constraints.
    gain_limit : float, optional
        Bound on every element of G_W: ``|G_W,j| <= gain_limit``. Without it
        the smallest spectral radius is a deadbeat design with gains that grow
        without bound as ``H theta -> 0`` (see :func:`exact_min_radius_weighting`).

    Returns
    -------
    dict
        ``H`` (1, n), ``value`` (objective at H: for (a) the spectral radius
        by eigenvalues), ``radius`` (by eigenvalues), ``bound`` (the epigraph
        variable r for (a): the optimum is a multiple root that the returned H
        approaches; roots of a quadruple root split like the fourth root of
        the solver's tolerance, so ``radius`` can exceed ``bound`` by tens of
        percent), ``runs``, ``solver_status``.

    Raises
    ------
    SolverError
        No run converged to a point whose eigenvalues confirm it.
    """
    import casadi

    L = characteristic_map(mats)
    n = L.shape[1]
    # Only the direction of H matters (G_W is invariant to scaling H). The columns
    # of L differ by five orders of magnitude for the LST, so the search runs on
    # the unit sphere of hs with H = S hs, S = diag(1 / ||L column||).
    S = column_scaling(L)
    Ls = L * S[None, :]
    h = casadi.SX.sym("h", n)
    r = casadi.SX.sym("r")
    q = casadi.mtimes(Ls, h)
    lead = q[0]
    constraints = [casadi.dot(h, h) - 1.0, lead]
    # H theta = 0 makes G_W infinite; weightings within 1 % of that (in the scaled
    # coordinates) give huge gains and degenerate Schur conditions, and are excluded
    lbg, ubg = [0.0, LEAD_FRACTION * np.linalg.norm(Ls[0])], [0.0, np.inf]
    if objective == "spectral_radius":
        values, _ = schur_margin_conditions([q[i] for i in range(n + 1)], r,
                                            scale_by_radius=True)
        x = casadi.vertcat(h, r)
        f = r
    else:
        values, _ = schur_margin_conditions([q[i] for i in range(n + 1)], r_max)
        phi, theta, D, phi_c = mats["phi"], mats["theta"], mats["D"], mats["phi_c"]
        G = casadi.mtimes((h * S).T, D) / casadi.mtimes((h * S).T, theta)
        M = casadi.DM(phi) - casadi.mtimes(casadi.DM(theta), G)
        f, Mk, Pk, total = 0.0, casadi.DM.eye(n), np.eye(n), 0.0
        for _ in range(horizon):
            Mk = casadi.mtimes(M, Mk)
            Pk = phi_c @ Pk
            f = f + casadi.sumsqr(Mk - casadi.DM(Pk))
            total += float(np.sum(Pk ** 2))
        f = f / max(total, 1e-300)
        x = h
    if gain_limit is not None:
        # |h D_j| <= gain_limit |h theta|, squared: polynomial in h
        SD = mats["D"] * S[:, None]
        Sth = mats["theta"][:, 0] * S
        for j in range(n):
            values.append((gain_limit * casadi.dot(h, Sth)) ** 2 - casadi.dot(h, SD[:, j]) ** 2)
    g = casadi.vertcat(*constraints, *values)
    lbg += [0.0] * len(values)
    ubg += [np.inf] * len(values)
    solver = ipopt_solver("weighting", {"x": x, "f": f, "g": g}, max_iter=600)
    runs, best = [], None
    starts = _starts(n, seed_choices, random_starts, seed)
    exact = closed_form_infimum(L) if objective == "spectral_radius" else None
    if exact is not None:
        He = exact["H"][0]
        G_e = (He @ mats["D"]) / (He @ mats["theta"][:, 0])
        rho_e = float(radii_for_weightings(L, He[None, :])[0])
        if gain_limit is None or np.abs(G_e).max() <= gain_limit:
            # the closed-form infimum is admissible: it is the optimum
            runs.append({"start": "closed form", "H": He.tolist(), "value": rho_e,
                         "bound": exact["radius"], "rho": rho_e, "status": "closed form",
                         "confirmed": True})
            best = runs[-1]
            # The infimum is attained and admissible: it is the optimum (Blondel et al.
            # 2012), and no local search can improve on it.
            starts = []
        else:
            starts.append(He)
    for H0 in starts:
        h0 = H0 / S
        h0 /= np.linalg.norm(h0)
        if h0 @ Ls[0] < 0:
            h0 = -h0
        rho0 = float(radii_for_weightings(Ls, h0[None, :])[0])
        if objective == "spectral_radius":
            x0 = np.append(h0, min(1.02 * rho0 + 1e-3, 1e3) if np.isfinite(rho0) else 10.0)
            lbx, ubx = [-1.0] * n + [1e-6], [1.0] * n + [1e3]
        else:
            x0, lbx, ubx = h0, [-1.0] * n, [1.0] * n
        sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        stats = solver.stats()
        z = np.asarray(sol["x"]).ravel()
        H = z[:n] * S
        H /= np.linalg.norm(H)
        rho = float(radii_for_weightings(L, H[None, :])[0])
        bound = float(z[-1]) if objective == "spectral_radius" else None
        value = rho if objective == "spectral_radius" else float(sol["f"])
        G_W = (H @ mats["D"]) / (H @ mats["theta"][:, 0])
        within = gain_limit is None or np.abs(G_W).max() <= gain_limit * (1 + 1e-6)
        if objective == "spectral_radius":
            # the epigraph bound r is a lower bound of what H achieves; at a coalesced
            # optimum the achieved radius (eigenvalues) is what the user gets
            confirmed = (stats["success"] and np.isfinite(rho) and rho >= bound - 1e-9
                         and rho <= SPLIT_LIMIT * bound + 1e-6 and within)
        else:
            confirmed = stats["success"] and rho <= r_max * (1 + 1e-6) and within
        run = {"start": H0.tolist(), "H": H.tolist(), "value": value, "bound": bound,
               "rho": rho, "status": stats["return_status"], "confirmed": bool(confirmed)}
        runs.append(run)
        if confirmed and (best is None or value < best["value"]):
            best = run
    if best is None:
        raise SolverError("IPOPT found no confirmed weighting "
                          f"(statuses: {sorted({r['status'] for r in runs})})")
    return {"H": np.array([best["H"]]), "value": best["value"], "radius": best["rho"],
            "bound": best["bound"], "runs": runs, "solver_status": best["status"], "L": L,
            "infimum": exact["radius"] if exact else None}


def sample_weightings(L, count=20000, seed=1, radii=None):
    """Spectral radii of ``count`` random unit weightings (verification sample).

    ``radii(Hs)`` scores them (default: :func:`radii_for_weightings` of ``L``)."""
    rng = np.random.default_rng(seed)
    Hs = rng.normal(size=(count, L.shape[1]))
    Hs /= np.linalg.norm(Hs, axis=1)[:, None]
    return Hs, (radii_for_weightings(L, Hs) if radii is None else radii(Hs))


def stable_weighting_fraction(L, count=20000, seed=1):
    """Fraction of unit-sphere directions H that give a Schur-stable loop (Jury)."""
    rng = np.random.default_rng(seed)
    Hs = rng.normal(size=(count, L.shape[1]))
    coeffs = Hs @ L.T
    coeffs *= np.sign(coeffs[:, :1])
    return float(np.mean(is_schur_stable(coeffs)))


def closed_form_infimum(L):
    """:func:`exact_min_radius_weighting`, or None where float64 cannot tell the hyperplane.

    At short sampling periods the smallest singular value of the (column-scaled)
    map L falls with a high power of T, below float64 resolution (1e-16 at T =
    0.02 s on a four-state aircraft's aileron loop): the left null space
    then looks two-dimensional and no single constraint w' c = 0 is known.
    The search goes on without the closed form and its infimum check.
    """
    try:
        return exact_min_radius_weighting(L)
    except DimensionError:
        return None


def exact_min_radius_weighting(L):
    """Weighting with the smallest spectral radius, in closed form.

    The achievable characteristic polynomials ``L h`` span a hyperplane
    ``w' c = 0`` of coefficient space (w spans the left null space of L).
    Over monic polynomials in a hyperplane, the infimum of the root radius is
    attained by ``(z - g)^(n-k) (z + g)^k`` for some k and real ``g >= 0``
    (Blondel, Gurbuzbalaban, Megretski & Overton 2012), so it suffices to take,
    for each k, the smallest non-negative real root g_k of
    ``w' coeffs((z - g)^(n-k) (z + g)^k) = 0`` and the least of them.

    Returns
    -------
    dict
        ``radius`` (the infimum g*), ``k`` (roots at -g*), ``H`` (1, n) unit
        norm with ``L H`` proportional to the optimal polynomial, ``polynomial``.

    References
    ----------
    V. D. Blondel, M. Gurbuzbalaban, A. Megretski and M. L. Overton, "Explicit
    solutions for root optimization of a polynomial family with one affine
    constraint", IEEE Trans. Automat. Control 57 (2012) 3078-3089.
    """
    from numpy.polynomial import polynomial as P
    from scipy.linalg import null_space

    n = L.shape[1]
    S = column_scaling(L)
    Ls = L * S[None, :]
    w = null_space(Ls.T)
    if w.shape[1] != 1:
        raise DimensionError(f"expected a hyperplane of polynomials; null space has "
                             f"dimension {w.shape[1]}")
    w = w[:, 0]
    best = None
    for k in range(n + 1):
        # coefficients of prod (z - s_i g) as polynomials in g (ascending powers)
        coeffs = [np.array([1.0])]  # highest z power first, each entry a poly in g
        for sign in [-1.0] * (n - k) + [1.0] * k:
            new = [np.zeros(1) for _ in range(len(coeffs) + 1)]
            for j, c in enumerate(coeffs):
                new[j] = P.polyadd(new[j], c)
                new[j + 1] = P.polyadd(new[j + 1], P.polymulx(c) * sign)
            coeffs = new
        g_poly = np.zeros(1)
        for j, c in enumerate(coeffs):
            g_poly = P.polyadd(g_poly, w[j] * c)
        roots = P.polyroots(P.polytrim(g_poly, 1e-14 * np.abs(g_poly).max()))
        real = [r.real for r in roots if abs(r.imag) <= 1e-9 * max(1, abs(r)) and r.real >= 0]
        if real and (best is None or min(real) < best[0]):
            best = (min(real), k)
    if best is None:
        raise SolverError("no real root radius candidate in the weighting hyperplane")
    g, k = best
    target = np.real(np.poly([g] * (n - k) + [-g] * k))
    hs, *_ = np.linalg.lstsq(Ls, target, rcond=None)
    H = hs * S
    H /= np.linalg.norm(H)
    return {"radius": float(g), "k": int(k), "H": H[None, :], "polynomial": target}
