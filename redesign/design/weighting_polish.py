"""An optimal weighting H polished onto its exact root coalescence, in 50 digits.

The minimum-radius weighting of the state-matching redesign (single input,
:mod:`.weighting`) puts several roots of ``phi - theta G_W(H)`` on one circle
|z| = r, and often holds one gain at its limit. The search ends within its
tolerance of that point; near an m-fold root that leaves the exported gains
with a radius up to ~1e-3 above the optimum. Here the active structure (the
leading root clusters, the gains at the limit) becomes a square system of
equations in (H, r) -- H up to scale, so its largest entry is held fixed --
solved by Newton in 50 digits (:func:`redesign.design.polish.polish`); G_W is
computed from the polished H in 50 digits and rounded to float64 once.

The radius reported is the one of the exported float64 G_W, rebuilt in 40
digits (:func:`redesign.analysis.extended.sampled_loop_radius`).
"""

import numpy as np

from ..analysis.extended import characteristic_coefficients, sampled_loop_radius, zoh
from .polish import DIGITS, coalescence_system, polish
from .spectral import leading_root_groups

#: A gain counts as held at its limit within this relative distance.
AT_LIMIT = 1e-6


def _matrices(A, B, G0, T):
    """phi, theta (column), D = phi - phi_c in 50 digits (lists of mpmath numbers)."""
    import mpmath as mp

    A = np.asarray(A, float)
    B = np.asarray(B, float)
    G0 = np.atleast_2d(np.asarray(G0, float))
    with mp.workdps(DIGITS + 20):  # D loses digits to the cancellation at small T
        phi, theta = zoh(A, B, T, DIGITS + 20)
        phi_c, _ = zoh(A - B @ G0, B, T, DIGITS + 20)
        D = [[phi[i][j] - phi_c[i][j] for j in range(len(phi))] for i in range(len(phi))]
    return phi, [row[0] for row in theta], D


def _gains(theta, D, H):
    """G_W = H D / (H theta) for a single input (any number type)."""
    lead = sum(h * t for h, t in zip(H, theta))
    n = len(D)
    return [sum(H[i] * D[i][j] for i in range(n)) / lead for j in range(n)]


def _loop_coefficients(phi, theta, D, H):
    G = _gains(theta, D, H)
    n = len(phi)
    F = [[phi[i][j] - theta[i] * G[j] for j in range(n)] for i in range(n)]
    return characteristic_coefficients(F)


def polished_weighting(A, B, G0, T, H, limit):
    """The weighting H polished onto its coalescence; radius of the exported G_W.

    Parameters
    ----------
    A, B : array_like
        Continuous plant, single input.
    G0 : array_like, shape (1, n)
        Continuous law.
    T : float
        Sampling period, s.
    H : array_like, shape (n,)
        The search's optimal weighting.
    limit : float
        Gain limit: every |G_W,j| <= limit.

    Returns
    -------
    dict
        ``H`` (unit norm), ``G_W`` (float64, rounded once from 50 digits),
        ``radius`` (40-digit radius of exactly that G_W), ``limit`` (the
        radius at the exact coalescence, None without a polish),
        ``structure``, ``groups``, ``gains_at_limit`` (indices), ``note``,
        ``resolution`` (relative float64 resolution of the leading root).
    """
    import mpmath as mp

    H = np.asarray(H, float).ravel()
    H = H / np.linalg.norm(H)
    phi, theta, D = _matrices(A, B, G0, T)
    phi_f = np.array([[float(v) for v in row] for row in phi])
    theta_f = np.array([float(v) for v in theta])

    def exported(h):
        with mp.workdps(DIGITS):
            return np.array([float(g) for g in _gains(theta, D, [mp.mpf(v) for v in h])])

    G_W = exported(H)
    roots = np.linalg.eigvals(phi_f - np.outer(theta_f, G_W))
    groups = leading_root_groups(roots)
    structure = "; ".join(f"{g['kind']} x{g['multiplicity']}" for g in groups)
    at_limit = [j for j, g in enumerate(G_W) if abs(g) >= limit * (1 - AT_LIMIT)]
    fixed = int(np.argmax(np.abs(H)))
    free = [i != fixed for i in range(H.size)]
    extra = [(lambda point, j=j, s=np.sign(G_W[j]): _gains(theta, D, point)[j] - s * limit)
             for j in at_limit]
    radius = sampled_loop_radius(A, B, T, G_W[None, :])
    result = polish(lambda point: _loop_coefficients(phi, theta, D, point), H.tolist(), free,
                    float(np.abs(roots).max()), groups, extra=extra)
    conditions, unknowns = coalescence_system(groups, sum(free), len(extra))
    note = (f"not polished: {conditions} conditions (coalescence, gains at the limit) for "
            f"{unknowns} unknowns" if conditions != unknowns
            else "not polished: Newton did not converge")
    limit_radius = None
    if result is not None:
        h = np.array([float(v) for v in result["x"]])
        candidate = exported(h)
        rho = sampled_loop_radius(A, B, T, candidate[None, :])
        if np.abs(candidate).max() <= limit * (1 + AT_LIMIT) and rho <= radius:
            H, G_W, radius, limit_radius = h / np.linalg.norm(h), candidate, rho, float(
                result["radius"])
            note = (f"Newton on the coalescence conditions in {DIGITS} digits, residual "
                    f"{float(result['residual']):.1e}")
        else:
            note = "polish rejected: it broke the gain limit or raised the radius"
    m = max((g["multiplicity"] for g in groups), default=1)
    resolution = 10.0 * 2.2e-16 ** (1.0 / m) if m > 1 else 0.0
    return {"H": H, "G_W": G_W, "radius": radius, "limit": limit_radius,
            "structure": structure, "groups": groups, "gains_at_limit": at_limit,
            "note": note, "resolution": resolution}
