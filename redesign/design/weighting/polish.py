"""An optimal weighting H polished onto its exact root coalescence, in 50 digits.

The minimum-radius weighting of the state-matching redesign (:mod:`.weighting`,
:mod:`.weighting_inputs`) puts several roots of ``phi - theta G_W(H)`` on one circle
|z| = r, and often holds one gain at its limit. The search ends within its
tolerance of that point; near an m-fold root that leaves the exported gains
with a radius up to ~1e-3 above the optimum. Here the active structure (the
leading root clusters, the gains at the limit) becomes a square system of
equations in (H, r) -- H matters up to a left factor, so an invertible m x m
block of it (for one input its largest entry) is held fixed -- solved by Newton in 50 digits (:func:`redesign.design.polish.polish`); G_W is
computed from the polished H in 50 digits and rounded to float64 once.

The radius reported is the one of the exported float64 G_W, rebuilt in 40
digits (:func:`redesign.analysis.extended.loop_radii`, from the phi and theta
formed here).
"""

import numpy as np

from ...analysis.extended import characteristic_coefficients, float64_neighbours, loop_radii, zoh
from ..polish import DIGITS, coalescence_system, polish
from ..spectral import leading_root_groups

#: A gain within this relative distance of its limit is taken as held there (Newton decides).
NEAR_LIMIT = 1e-3
#: Relative excess over the limit admitted in a polished float64 gain (rounding only).
OVER_LIMIT = 1e-9


def _matrices(A, B, G0, T):
    """phi, theta, D = phi - phi_c in 50 digits (lists of rows of mpmath numbers)."""
    import mpmath as mp

    A = np.asarray(A, float)
    B = np.asarray(B, float)
    G0 = np.atleast_2d(np.asarray(G0, float))
    with mp.workdps(DIGITS + 20):  # D loses digits to the cancellation at small T
        phi, theta = zoh(A, B, T, DIGITS + 20)
        phi_c, _ = zoh(A - B @ G0, B, T, DIGITS + 20)
        D = [[phi[i][j] - phi_c[i][j] for j in range(len(phi))] for i in range(len(phi))]
    return phi, theta, D


def _gains(theta, D, H):
    """G_W = (H theta)^-1 H D (rows; any number type), H given as m rows."""
    import mpmath as mp

    n, m = len(D), len(H)
    HD = [[sum(h[i] * D[i][j] for i in range(n)) for j in range(n)] for h in H]
    Ht = [[sum(h[i] * theta[i][k] for i in range(n)) for k in range(m)] for h in H]
    if m == 1:
        return [[v / Ht[0][0] for v in HD[0]]]
    G = mp.inverse(mp.matrix(Ht)) * mp.matrix(HD)
    return [[G[i, j] for j in range(n)] for i in range(m)]


def _loop_coefficients(phi, theta, D, H):
    G = _gains(theta, D, H)
    n, m = len(phi), len(H)
    F = [[phi[i][j] - sum(theta[i][k] * G[k][j] for k in range(m)) for j in range(n)]
         for i in range(n)]
    return characteristic_coefficients(F)


def _scale_block(H):
    """Flat indices of the m x m block of H held fixed in the polish.

    G_W depends on H only up to a left factor; holding an invertible block
    (columns chosen by QR with column pivoting: for one input, the largest
    entry) removes that freedom.
    """
    from scipy.linalg import qr

    m, n = H.shape
    _, _, piv = qr(H, pivoting=True, mode="economic")
    return {i * n + j for i in range(m) for j in piv[:m]}


def polished_weighting(A, B, G0, T, H, limit):
    """The weighting H polished onto its coalescence; radius of the exported G_W.

    Parameters
    ----------
    A, B : array_like
        Continuous plant, m inputs.
    G0 : array_like, shape (m, n)
        Continuous law.
    T : float
        Sampling period, s.
    H : array_like, shape (n,) or (m, n)
        The search's optimal weighting (a row for one input).
    limit : float
        Gain limit: every |G_W,ij| <= limit.

    Returns
    -------
    dict
        ``H`` (unit norm, shaped as given), ``G_W`` (float64, rounded once from
        50 digits, shaped as H), ``radius`` (40-digit radius of exactly that
        G_W), ``limit`` (the radius at the exact coalescence, None without a
        polish), ``structure``, ``groups``, ``gains_at_limit`` (flat indices
        of G_W), ``note``, ``resolution`` (how far above ``limit`` the radius
        of the exported gains' float64 neighbours lies, relative; 0 without a
        polish).

    Notes
    -----
    The unknowns are the entries of H outside an invertible m x m block (held
    fixed: G_W depends on H only up to a left factor) and r; the conditions
    are the coalescence of the leading roots and the gains found at the limit.
    """
    import mpmath as mp

    shape = np.shape(H)
    H = np.atleast_2d(np.asarray(H, float))
    H = H / np.linalg.norm(H)
    m, n = H.shape
    phi, theta, D = _matrices(A, B, G0, T)
    phi_f = np.array([[float(v) for v in row] for row in phi])
    theta_f = np.array([[float(v) for v in row] for row in theta])

    def rows(point):
        return [list(point[i * n:(i + 1) * n]) for i in range(m)]

    def exported(h):
        """G_W of h (float64 or the polish's 50-digit numbers), rounded to float64 once."""
        with mp.workdps(DIGITS):
            h = [v if isinstance(v, mp.mpf) else mp.mpf(float(v)) for v in h]
            return np.array([[float(g) for g in row] for row in _gains(theta, D, rows(h))])

    G_W = exported(H.ravel())
    roots = np.linalg.eigvals(phi_f - theta_f @ G_W)
    groups = leading_root_groups(roots)
    structure = "; ".join(f"{g['kind']} x{g['multiplicity']}" for g in groups)
    at_limit = [k for k, g in enumerate(G_W.ravel()) if abs(g) >= limit * (1 - NEAR_LIMIT)]
    fixed = _scale_block(H)
    free = [k not in fixed for k in range(H.size)]
    signs = np.sign(G_W.ravel())
    extra = [(lambda point, k=k: _gains(theta, D, rows(point))[k // n][k % n]
              - signs[k] * limit) for k in at_limit]

    def exported_radii(gains):  # 40-digit radii of float64 gains, from phi, theta above
        return loop_radii(phi, theta, gains)

    radius = exported_radii([G_W])[0]
    result = polish(lambda point: _loop_coefficients(phi, theta, D, rows(point)),
                    H.ravel().tolist(), free, float(np.abs(roots).max()), groups, extra=extra)
    conditions, unknowns = coalescence_system(groups, sum(free), len(extra))
    note = (f"not polished: {conditions} conditions (coalescence, gains at the limit) for "
            f"{unknowns} unknowns" if conditions != unknowns
            else "not polished: Newton did not converge")
    limit_radius = None
    if result is not None:
        h = np.array([float(v) for v in result["x"]]).reshape(m, n)
        candidate = exported(result["x"])
        rho = exported_radii([candidate])[0]
        exact = float(result["radius"])
        if np.abs(candidate).max() <= limit * (1 + OVER_LIMIT) and exact <= radius:
            limit_radius = exact
            note = (f"Newton on the coalescence conditions in {DIGITS} digits, residual "
                    f"{float(result['residual']):.1e}")
            if rho <= radius:  # else the search's float64 point is the closer one: kept
                H, G_W, radius = h / np.linalg.norm(h), candidate, rho
        else:
            note = (f"polish rejected: max |G_W| / limit - 1 = "
                    f"{np.abs(candidate).max() / limit - 1:.1e}, coalescence radius "
                    f"{exact:.10g} vs {radius:.10g} at the search's point")
    # resolution: how far above the exact optimum the radius of float64 gains must be,
    # measured on the exported gains' float64 neighbours (one rounding step away)
    resolution = 0.0
    if limit_radius is not None:
        spread = exported_radii(float64_neighbours(G_W))
        resolution = max(0.0, (max(spread) - limit_radius) / limit_radius)
    return {"H": H.reshape(shape), "G_W": G_W.reshape(shape), "radius": radius,
            "limit": limit_radius, "structure": structure, "groups": groups,
            "gains_at_limit": at_limit, "note": note, "resolution": resolution}


def weighting_radius(A, B, G0, T, H):
    """40-digit spectral radius of the redesign with weighting ``H`` (as exported) at T.

    G_W = (H theta)^-1 H D and the loop's coefficients are formed in 50 digits
    from the float64 H, A, B, G0 and T, so nothing but those numbers enters.
    """
    import mpmath as mp

    from ...analysis.extended import polynomial_radius

    phi, theta, D = _matrices(A, B, G0, T)
    with mp.workdps(DIGITS):
        H = np.atleast_2d(np.asarray(H, float))
        coeffs = _loop_coefficients(phi, theta, D, [[mp.mpf(float(h)) for h in row] for row in H])
        return float(polynomial_radius(coeffs))
