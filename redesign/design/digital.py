"""Digital redesign by point-by-point state matching (Kuo & Singh 1974, ch. 4-5).

Given a continuous law ``u = E(0) r - G(0) x`` for ``x' = A x + B u``, find a
digital law ``u(k) = E_W r - G_W x(k)`` (zero-order hold, period T) whose
state matches the continuous closed loop at the sampling instants, in the
directions weighted by H:

* ``phi = e^{AT}``, ``theta = int_0^T e^{As} ds B`` (:func:`~redesign.analysis.sampling.zoh`);
* state response: the continuous loop gives ``x(T) = e^{(A - BG0)T} x(0)``,
  the digital one ``(phi - theta G_W) x(0)``; matching is
  ``theta G_W = D(T) = e^{AT} - e^{(A - BG0)T}`` (eq. 5-2), solved in the
  weighted sense ``G_W = [H theta]^-1 H D`` (eq. 5-3);
* input response: the continuous loop adds ``theta_c(T) E0 r`` with
  ``theta_c = int_0^T e^{(A - BG0)s} ds B``, the digital one ``theta E_W r``;
  so ``E_W = [H theta]^-1 H theta_c E0``.

Why the seed's tables show ``E_W = G_W11``: when the first column of A is zero
(theta_V is the integral of the other states, as in the LST) and ``E0 = K0``,
``(A - BG0) e1 = -B K0``, hence ``D e1 = e1 - e^{(A-BG0)T} e1 =
theta_c(T) B``-integral ``= theta_c K0`` and ``G_W e1 = [H theta]^-1 H theta_c K0 = E_W``.
"""

import numpy as np

from ..analysis.sampling import zoh_stack
from ..errors import DimensionError, ParameterError




def redesign_matrices(A, B, G0, T):
    """phi(T), theta(T), D(T) and theta_c(T) of the state-matching redesign.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    G0 : array_like, shape (m, n)
        Continuous state-feedback gain, ``u = -G0 x``.
    T : float
        Sampling period, s.

    Returns
    -------
    dict
        ``phi``, ``theta``, ``D`` (eq. 5-9, computed by
        :func:`van_loan_difference`), ``theta_c`` (the closed loop's input
        integral), ``phi_c = e^{(A - BG0)T}``.
    """
    return {k: v[0] for k, v in redesign_matrices_stack(A, B, G0, [T]).items()}


def redesign_matrices_stack(A, B, G0, periods, closed_loop=True):
    """:func:`redesign_matrices` at many sampling periods, stacked along the first axis.

    Three stacked matrix exponentials in all (plant, closed loop, Van Loan
    block), whatever the number of periods; two with ``closed_loop=False``,
    which leaves out ``phi_c`` and ``theta_c`` (a local search that needs only
    phi, theta and D saves the third).
    """
    A = np.asarray(A, float)
    B = np.asarray(B, float)
    G0 = np.atleast_2d(np.asarray(G0, float))
    if G0.shape != (B.shape[1], A.shape[0]):
        raise DimensionError(f"G0 must be {B.shape[1]}x{A.shape[0]}; got {G0.shape}")
    periods = np.asarray(periods, float).ravel()
    phi, theta = zoh_stack(A, B, periods)
    # D by its integral form: the difference phi - phi_c loses digits to cancellation
    # at small T (the two exponentials agree to O(T)); the subtraction is kept as a check
    D = _van_loan_stack(A, B, G0, periods)
    if not closed_loop:
        return {"phi": phi, "theta": theta, "D": D}
    phi_c, theta_c = zoh_stack(A - B @ G0, B, periods)
    return {"phi": phi, "theta": theta, "D": D, "theta_c": theta_c, "phi_c": phi_c}


def _van_loan_stack(A, B, G0, periods):
    """D(T) of :func:`van_loan_difference` at each period (one stacked exponential)."""
    from scipy.linalg import expm

    A = np.asarray(A, float)
    BG = np.asarray(B, float) @ np.atleast_2d(np.asarray(G0, float))
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n], M[:n, n:], M[n:, n:] = A, BG, A - BG
    return expm(M[None] * np.asarray(periods, float).ravel()[:, None, None])[:, :n, n:]


def van_loan_difference(A, B, G0, T):
    """D(T) without the cancellation of ``e^{AT} - e^{(A-BG0)T}`` at small T.

    ``D(T) = int_0^T e^{A(T-s)} B G0 e^{(A-BG0)s} ds``, the top-right block of
    ``expm([[A, B G0], [0, A - B G0]] T)`` (Van Loan 1978). An independent
    route to the plain difference, used by :func:`redesign_matrices`.
    """
    return _van_loan_stack(A, B, G0, [T])[0]


def weighted_gains(mats, H, E0):
    """G_W and E_W for a weighting H (eq. 5-3 and the input matching).

    Parameters
    ----------
    mats : dict
        From :func:`redesign_matrices`.
    H : array_like, shape (m, n)
        Weighting (one row per input).
    E0 : array_like, shape (m, m) or scalar
        Continuous feed-forward gain.

    Returns
    -------
    G_W : ndarray, shape (m, n)
    E_W : ndarray, shape (m, m)

    Raises
    ------
    ParameterError
        If ``H theta(T)`` is singular (no solution for this H).
    """
    theta = mats["theta"]
    H = np.atleast_2d(np.asarray(H, float))
    m, n = theta.shape[1], theta.shape[0]
    if H.shape != (m, n):
        raise DimensionError(f"H must be {m}x{n}; got {H.shape}")
    Ht = H @ theta
    if np.linalg.cond(Ht) > 1e12:
        raise ParameterError("H theta(T) is singular: no state-matching gain for this H")
    E0 = np.atleast_2d(np.asarray(E0, float))
    G_W = np.linalg.solve(Ht, H @ mats["D"])
    E_W = np.linalg.solve(Ht, H @ mats["theta_c"] @ E0)
    return G_W, E_W


def digital_closed_loop(mats, G_W):
    """``phi - theta G_W`` and its eigenvalues (the z-plane roots)."""
    M = mats["phi"] - mats["theta"] @ np.atleast_2d(G_W)
    return M, np.linalg.eigvals(M)


def gains_for_weightings(mats, Hs):
    """G_W for many single-input weightings at once (rows of ``Hs``).

    For one input ``H theta`` is a scalar, so ``G_W = (H D) / (H theta)``.

    Returns
    -------
    G_W : ndarray, shape (N, n)
        NaN rows where ``H theta`` is exactly zero (no gain exists). Near-zero
        ``H theta`` is legitimate when ``H D`` is as small (the optimal
        weightings of the LST at small T are such): the closed-loop
        eigenvalues, not this function, judge the result.
    """
    Hs = np.atleast_2d(np.asarray(Hs, float))
    theta = mats["theta"]
    if theta.shape[1] != 1:
        raise DimensionError("gains_for_weightings is for single-input models")
    den = Hs @ theta[:, 0]
    num = Hs @ mats["D"]
    small = den == 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        G = num / den[:, None]
    G[small] = np.nan
    return G


def spectral_radii(mats, G_W):
    """Spectral radius of ``phi - theta G_W`` for stacked single-input gains (N, n)."""
    G_W = np.atleast_2d(G_W)
    M = mats["phi"][None, :, :] - mats["theta"][None, :, :] * G_W[:, None, :]
    out = np.full(G_W.shape[0], np.nan)
    ok = np.all(np.isfinite(G_W), axis=1)
    out[ok] = np.abs(np.linalg.eigvals(M[ok])).max(axis=-1)
    return out


def stability_limits(A, B, G0, H, T_range, points=400):
    """Sampling periods where the redesigned loop changes stability.

    Parameters
    ----------
    A, B, G0, H : array_like
        Plant, continuous law (m x n) and weighting (m x n; one row for one input).
    T_range : (float, float)
        Searched interval of T (s), log-spaced grid then Brent refinement.

    Returns
    -------
    list of dict
        ``{"T", "direction"}`` with direction ``"loses stability"`` or
        ``"regains stability"`` as T increases; the spectral radius is 1 at
        ``T`` to 1e-10 in T.
    """
    from scipy.optimize import brentq

    H = np.atleast_2d(np.asarray(H, float))

    def margins(periods):
        """rho - 1 of the redesigned loop at each period (one stacked evaluation)."""
        mats = redesign_matrices_stack(A, B, G0, periods)
        Ht = H @ mats["theta"]                                   # (k, m, m)
        ok = np.linalg.cond(Ht) < 1e12
        out = np.full(len(periods), np.nan)
        if ok.any():
            G_W = np.linalg.solve(Ht[ok], H @ mats["D"][ok])      # (k, m, n)
            M = mats["phi"][ok] - mats["theta"][ok] @ G_W
            out[ok] = np.abs(np.linalg.eigvals(M)).max(axis=-1) - 1.0
        return out

    def margin(T):
        return float(margins(np.array([T]))[0])

    Ts = np.geomspace(*T_range, points)
    values = margins(Ts)
    out = []
    for k in range(points - 1):
        a, b = values[k], values[k + 1]
        if np.isfinite(a) and np.isfinite(b) and (a < 0) != (b < 0):
            T = brentq(margin, Ts[k], Ts[k + 1], xtol=1e-12)
            out.append({"T": float(T), "direction": "loses stability" if a < 0 else
                        "regains stability"})
    return out


def weighting_line(mats):
    """Line ``a G1 + b G2 + c = 0`` of eq. 5-14 for a 2-state single-input model.

    ``det(theta G - D) = 0`` is affine in G for n = 2: only on this line does
    some H solve ``H (theta G - D) = 0`` (eq. 5-12).
    """
    th, D = mats["theta"][:, 0], mats["D"]
    if D.shape != (2, 2):
        raise DimensionError("the weighting line is for 2-state models")
    a = -th[0] * D[1, 1] + D[0, 1] * th[1]
    b = -D[0, 0] * th[1] + th[0] * D[1, 0]
    c = D[0, 0] * D[1, 1] - D[0, 1] * D[1, 0]
    return float(a), float(b), float(c)


def admissible_ratios(mats, points=20000):
    """Stable weightings of a 2-state single-input model, as arcs of H directions.

    ``H = [cos p, sin p]`` (p in [0, pi): H and -H give the same gain). The
    spectral radius of ``phi - theta G_W(p)`` is evaluated on a fine grid of p
    and every crossing of 1 refined by Brent's method.

    Returns
    -------
    dict
        ``boundaries``: list of ``{"angle", "h1_over_h2", "G"}`` where the
        loop is marginally stable; ``singular_angle`` where ``H theta = 0``;
        ``stable_fraction`` of directions; ``samples`` (p, rho) for plots.
    """
    from scipy.optimize import brentq

    p = np.linspace(0.0, np.pi, points, endpoint=False)
    Hs = np.stack([np.cos(p), np.sin(p)], axis=1)
    rho = spectral_radii(mats, gains_for_weightings(mats, Hs))

    def f(angle):
        H = np.array([[np.cos(angle), np.sin(angle)]])
        return float(spectral_radii(mats, gains_for_weightings(mats, H))[0]) - 1.0

    bounds = []
    for k in range(points):
        a, b = rho[k] - 1.0, rho[(k + 1) % points] - 1.0
        if np.isfinite(a) and np.isfinite(b) and (a < 0) != (b < 0) and abs(a - b) < 0.5:
            hi = p[k + 1] if k + 1 < points else np.pi
            angle = brentq(f, p[k], hi, xtol=1e-14)
            H = np.array([[np.cos(angle), np.sin(angle)]])
            bounds.append({"angle": float(angle),
                           "h1_over_h2": float(H[0, 0] / H[0, 1]) if H[0, 1] else float("inf"),
                           "G": gains_for_weightings(mats, H)[0].tolist()})
    th = mats["theta"][:, 0]
    singular = float(np.arctan2(-th[0], th[1]) % np.pi)  # H theta = 0
    return {"boundaries": bounds, "singular_angle": singular,
            "stable_fraction": float(np.mean(rho < 1.0)), "samples": (p, rho)}
