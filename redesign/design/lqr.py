"""Linear-quadratic regulators, continuous and sampled, and the inverse problem.

Conventions: ``u = -G x``, cost ``int x'Qx + u'Ru dt`` (Kuo & Singh 1974,
eq. 2-5 ... 2-7) or ``sum x'Qx + u'Ru`` for the sampled model.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..errors import DimensionError, InfeasibleDesignError, ParameterError, SolverError


def _check_weights(A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    A = np.asarray(A, float)
    B = np.asarray(B, float)
    n, m = B.shape
    Q = np.asarray(Q, float)
    R = np.atleast_2d(np.asarray(R, float))
    if A.shape != (n, n) or Q.shape != (n, n) or R.shape != (m, m):
        raise DimensionError(f"need A {n}x{n}, Q {n}x{n}, R {m}x{m}; "
                             f"got {A.shape}, {Q.shape}, {R.shape}")
    if not np.allclose(Q, Q.T) or np.linalg.eigvalsh(Q).min() < -1e-12 * max(1, np.abs(Q).max()):
        raise ParameterError("Q must be symmetric positive semidefinite")
    if not np.allclose(R, R.T) or np.linalg.eigvalsh(R).min() <= 0:
        raise ParameterError("R must be symmetric positive definite")
    return A, B, Q, R


def _cross(N: ArrayLike | None, n: int, m: int) -> np.ndarray:
    if N is None:
        return np.zeros((n, m))
    N = np.atleast_2d(np.asarray(N, float))
    if N.shape != (n, m):
        raise DimensionError(f"need N {n}x{m}; got {N.shape}")
    return N


def lqr_gain(A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike,
             N: ArrayLike | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Continuous LQR gain ``G = R^-1 (B'P + N')`` (eq. 2-6, 2-7 with N = 0).

    Parameters
    ----------
    A, B : array_like, shapes (n, n), (n, m)
    Q, R : array_like, shapes (n, n), (m, m)
        State and input weights (Q >= 0, R > 0).
    N : array_like, shape (n, m), optional
        Cross weight of the cost ``x'Qx + u'Ru + 2 x'N u``.

    Returns
    -------
    G : ndarray, shape (m, n)
    P : ndarray, shape (n, n)
        Stabilising solution of the algebraic Riccati equation.

    Raises
    ------
    SolverError
        If the Riccati equation has no stabilising solution.
    """
    from scipy.linalg import solve_continuous_are

    A, B, Q, R = _check_weights(A, B, Q, R)
    N = _cross(N, *B.shape)
    try:
        P = solve_continuous_are(A, B, Q, R, s=N)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise SolverError(f"continuous Riccati equation: {exc}") from None
    return np.linalg.solve(R, B.T @ P + N.T), P


def dlqr_gain(phi: ArrayLike, theta: ArrayLike, Q: ArrayLike, R: ArrayLike,
              N: ArrayLike | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Discrete LQR gain ``G = (R + theta'P theta)^-1 (theta'P phi + N')`` of a sampled model."""
    from scipy.linalg import solve_discrete_are

    phi, theta, Q, R = _check_weights(phi, theta, Q, R)
    N = _cross(N, *theta.shape)
    try:
        P = solve_discrete_are(phi, theta, Q, R, s=N)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise SolverError(f"discrete Riccati equation: {exc}") from None
    return np.linalg.solve(R + theta.T @ P @ theta, theta.T @ P @ phi + N.T), P


def return_difference_minimum(A, B, G, omega=None, R=None):
    """Smallest return difference over frequency: ``|1 + G (jw I - A)^-1 B|`` for one input.

    Kalman (1964): a stabilising single-input ``G`` is optimal for some
    ``Q >= 0`` (any ``R > 0``) iff this is ``>= 1`` at every frequency. With m
    inputs the condition is ``(I + L)^H R (I + L) >= R`` for ``L(jw) = G (jw I
    - A)^-1 B`` (the Kalman-Yakubovich-Popov lemma turns it into the SDP of
    :func:`inverse_lqr_certificate`), so the value returned is the smallest
    singular value of ``R^{1/2} (I + L) R^{-1/2}``, again ``>= 1`` iff optimal.

    Parameters
    ----------
    A, B, G : array_like
        ``B`` shape (n, m), ``G`` shape (m, n).
    omega : array_like, optional
        Frequencies (rad/s) to search; default 4000 log-spaced points from
        1/100 of the smallest to 100 times the largest non-zero modulus among
        the open- and closed-loop eigenvalues, refined around the minimum by
        bounded scalar search.
    R : array_like, shape (m, m), optional
        Input weight (default the identity; irrelevant for one input).

    Returns
    -------
    (float, float)
        The minimum and the frequency (rad/s) where it occurs.
    """
    from scipy.linalg import sqrtm
    from scipy.optimize import minimize_scalar

    A = np.asarray(A, float)
    B = np.asarray(B, float)
    G = np.atleast_2d(np.asarray(G, float))
    n, m = B.shape
    if G.shape != (m, n):
        raise DimensionError(f"G must be {m}x{n}; got {G.shape}")
    R = np.eye(m) if R is None else np.atleast_2d(np.asarray(R, float))
    Rh = np.real(sqrtm(R))
    Rh_inv = np.linalg.inv(Rh)
    lam, V = np.linalg.eig(A)
    Vi_B = np.linalg.solve(V, B.astype(complex))
    G_V = G @ V

    defective = np.linalg.cond(V) > 1e10

    def magnitudes(w):
        """The return difference at each frequency of ``w`` (array), stacked."""
        w = np.atleast_1d(np.asarray(w, float))
        if defective:  # solve directly
            L = G @ np.linalg.solve(1j * w[:, None, None] * np.eye(n) - A, B)
        else:
            L = (G_V[None] / (1j * w[:, None, None] - lam)) @ Vi_B
        M = np.eye(m) + L
        if m == 1:
            return np.abs(M[:, 0, 0])
        return np.linalg.svd(Rh @ M @ Rh_inv, compute_uv=False).min(axis=-1)

    def magnitude(w):
        return float(magnitudes(w)[0])

    if omega is None:
        moduli = np.abs(np.concatenate([lam, np.linalg.eigvals(A - B @ G)]))
        moduli = moduli[moduli > 1e-12 * max(1.0, moduli.max())]
        low, high = (moduli.min() / 100, moduli.max() * 100) if moduli.size else (1e-3, 1e3)
        grid = np.logspace(np.log10(low), np.log10(high), 4000)
    else:
        grid = np.asarray(omega, float)
    values = magnitudes(grid)
    i = int(np.argmin(values))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    if hi > lo:
        res = minimize_scalar(lambda lw: magnitude(10 ** lw), bounds=(np.log10(lo), np.log10(hi)),
                              method="bounded", options={"xatol": 1e-10})
        if res.fun < values[i]:
            return float(res.fun), float(10 ** res.x)
    return float(values[i]), float(grid[i])


def gramian_coordinates(A, B, G):
    """Coordinates in which the closed-loop controllability Gramian is the identity.

    ``x = L xs`` with ``L`` the Cholesky factor of the Gramian ``W`` of
    ``(A - BG, B)``; the input is scaled to unit norm of ``L^-1 B``.

    Returns
    -------
    L : ndarray, shape (n, n)
    sigma : float
        ``u = sigma us``.

    Raises
    ------
    ParameterError
        If ``A - BG`` is not Hurwitz or the Gramian is singular (an
        uncontrollable closed loop).

    Notes
    -----
    Why these coordinates: by Kalman's identity
    ``|1 + G(jwI - A)^-1 B|^2 - 1 = v(w)* Q v(w)`` with
    ``v = (jwI - A)^-1 B`` (R = 1), the SDP has to resolve ``Q`` along the
    directions the input excites. For the LST those span twelve orders of
    magnitude in physical units (Gramian condition number about 1e12), and
    in diagonally balanced coordinates Clarabel accepted gains that fail
    Kalman's condition at 2.8 rad/s. With ``W = I`` every direction is
    excited equally and the verdicts agree with the frequency test (see
    ``tests/test_lqr.py``).
    """
    from scipy.linalg import cholesky, solve_continuous_lyapunov

    A = np.asarray(A, float)
    B = np.asarray(B, float)
    G = np.atleast_2d(np.asarray(G, float))
    Acl = A - B @ G
    if np.linalg.eigvals(Acl).real.max() >= 0.0:
        raise ParameterError("closed loop A - BG is not asymptotically stable")
    W = solve_continuous_lyapunov(Acl, -B @ B.T)
    try:
        L = cholesky((W + W.T) / 2.0, lower=True)
    except np.linalg.LinAlgError:
        raise ParameterError("closed-loop controllability Gramian is singular "
                             "(uncontrollable pair)") from None
    sigma = 1.0 / np.linalg.norm(np.linalg.solve(L, B))
    return L, float(sigma)


#: Non-positive margin above which the best-conditioned SDP cannot decide on its
#: own (a positive margin is a certificate, checked afterwards); the plain
#: feasibility SDP is then solved. The margin is the smallest
#: eigenvalue of Q in normalised coordinates (largest eigenvalue of G'RG = 1),
#: so 1e-9 is at the level of Clarabel's default tolerances (1e-8).
MARGIN_TOL = 1e-9


#: Clarabel tolerances, tighter than its defaults (1e-8): the certificate's Q is
#: handed to a Riccati solver whose error grows like tolerance / margin, and the
#: margins of the LST's LQR designs are 1e-8 ... 1e-4.
CLARABEL_SETTINGS = {"tol_gap_abs": 1e-11, "tol_gap_rel": 1e-11, "tol_feas": 1e-11,
                     "max_iter": 400}


def _solve(problem):
    import warnings

    import cvxpy as cp

    try:
        with warnings.catch_warnings():  # "may be inaccurate": the status says so, and is handled
            warnings.simplefilter("ignore", UserWarning)
            problem.solve(solver=cp.CLARABEL, **CLARABEL_SETTINGS)
    except cp.error.SolverError as exc:
        raise SolverError(f"Clarabel: {exc}") from None
    except BaseException as exc:  # the Rust core can panic (pyo3 PanicException)
        if isinstance(exc, (KeyboardInterrupt, SystemExit)):
            raise
        raise SolverError(f"Clarabel failed: {exc}") from None
    return problem.status


def _affine_solutions(B, RG):
    """All symmetric P with ``B'P = RG``: a particular solution and a basis of the rest.

    The equality constraint is eliminated before the SDP (rather than passed
    to the solver), so the certificate satisfies it to round-off.

    Raises
    ------
    InfeasibleDesignError
        If no symmetric P satisfies ``B'P = RG``.
    """
    from scipy.linalg import null_space

    n, m = B.shape
    elementary = []
    for i in range(n):
        for j in range(i, n):
            E = np.zeros((n, n))
            E[i, j] = E[j, i] = 1.0
            elementary.append(E)
    M = np.stack([(B.T @ E).ravel() for E in elementary], axis=1)
    coef, *_ = np.linalg.lstsq(M, RG.ravel(), rcond=None)
    if np.linalg.norm(M @ coef - RG.ravel()) > 1e-12 * max(1.0, np.linalg.norm(RG)):
        raise InfeasibleDesignError("no symmetric P satisfies B'P = RG")
    P0 = sum(c * E for c, E in zip(coef, elementary))
    basis = [sum(c * E for c, E in zip(col, elementary)) for col in null_space(M).T]
    return P0, basis


def inverse_lqr_certificate(A, B, G, R=1.0):
    """Decide by SDP whether ``u = -G x`` is LQR-optimal for some ``Q >= 0``.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    G : array_like, shape (m, n)
    R : array_like, shape (m, m)
        Positive definite input weight.

    Returns
    -------
    dict
        ``feasible`` (bool), ``margin`` (best smallest eigenvalue of the
        normalised Q), ``Q`` and ``P`` in physical coordinates (None when
        infeasible), ``solver_status``, ``residual`` (of ``B'P = RG``,
        relative), ``coordinates`` (how the SDP was scaled).

    Raises
    ------
    ParameterError
        Closed loop not stable (then no Q >= 0 makes G optimal: the LQR gain
        is stabilising), or shapes/weights invalid.
    SolverError
        Clarabel failed or gave no verdict.

    Notes
    -----
    Unknown symmetric ``P`` on the affine set ``B'P = RG`` (parametrised
    exactly, :func:`_affine_solutions`); constraint
    ``Q = G'RG - A'P - PA >= t I``; maximise ``t`` ("best-conditioned Q"),
    in the coordinates of :func:`gramian_coordinates`, with ``R`` scaled so
    that ``||G'RG|| = 1`` (Q, P, R scale together). ``t* > 0``: feasible with
    ``Q > 0``. ``t* < -MARGIN_TOL``: infeasible. In between, the
    feasibility problem ``Q >= 0`` (minimum trace) decides. ``P >= 0``
    follows from ``Q >= 0`` and stability (Lyapunov) and is checked after.
    """
    import cvxpy as cp

    A, B, _, R = _check_weights(A, B, np.zeros((np.shape(A)[0],) * 2), R)
    G = np.atleast_2d(np.asarray(G, float))
    n, m = B.shape
    if G.shape != (m, n):
        raise DimensionError(f"G must be {m}x{n}; got {G.shape}")
    L, sigma = gramian_coordinates(A, B, G)
    As = np.linalg.solve(L, A @ L)
    Bs = np.linalg.solve(L, B) * sigma
    Gs = G @ L / sigma
    c = 1.0 / np.linalg.norm(Gs.T @ (R * sigma ** 2) @ Gs, 2)
    Rs = R * sigma ** 2 * c

    P0, basis = _affine_solutions(Bs, Rs @ Gs)
    z = cp.Variable(len(basis)) if basis else None
    P = P0 + sum(z[k] * E for k, E in enumerate(basis)) if basis else cp.Constant(P0)
    Q = Gs.T @ Rs @ Gs - As.T @ P - P @ As
    Q = (Q + Q.T) / 2
    t = cp.Variable()
    status = _solve(cp.Problem(cp.Maximize(t), [Q >> t * np.eye(n), t <= 1.0]))
    if status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        raise SolverError(f"best-conditioned inverse-LQR SDP: Clarabel returned {status}")
    margin = float(t.value)
    feasible = margin > 0.0
    if -MARGIN_TOL <= margin <= 0.0:
        status = _solve(cp.Problem(cp.Minimize(cp.trace(Q)), [Q >> 0]))
        if status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
            feasible = False
        elif status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            feasible = True
        else:
            raise SolverError(f"inverse-LQR feasibility SDP: Clarabel returned {status}")
    coordinates = {"method": "closed-loop controllability Gramian = I", "input_scale": sigma,
                   "R_scale": c}
    out = {"feasible": feasible, "margin": margin, "solver_status": status, "Q": None,
           "P": None, "residual": None, "coordinates": coordinates}
    if feasible:
        Ps = P0 + sum(float(z.value[k]) * E for k, E in enumerate(basis)) if basis else P0
        Qs = Gs.T @ Rs @ Gs - As.T @ Ps - Ps @ As
        Li = np.linalg.inv(L)
        out["Q"] = Li.T @ ((Qs + Qs.T) / 2) @ Li / c
        out["P"] = Li.T @ Ps @ Li / c
        out["Q_normalised"] = (Qs + Qs.T) / 2
        out["P_normalised"] = Ps
        out["residual"] = float(np.linalg.norm(Bs.T @ Ps - Rs @ Gs) / np.linalg.norm(Rs @ Gs))
        out["scaled"] = (As, Bs, Rs, L, sigma)
    return out


def riccati_certificate_check(certificate):
    """Residual of the Riccati equation at the certificate's (P, Q), and stability.

    The stabilising solution of ``A'P + PA - P B R^-1 B' P + Q = 0`` is unique,
    so a symmetric P that solves it with ``A - B R^-1 B' P`` Hurwitz *is*
    the LQR solution for Q, and ``R^-1 B' P = G`` is the LQR gain. Checked in
    the SDP's normalised coordinates, where every term is of order one.

    Returns
    -------
    (float, float)
        Relative residual, and the largest real part of the closed-loop
        eigenvalues (negative: stabilising).
    """
    As, Bs, Rs, _, _ = certificate["scaled"]
    Qs = certificate["Q_normalised"]
    Ps = certificate["P_normalised"]
    K = np.linalg.solve(Rs, Bs.T @ Ps)
    residual = As.T @ Ps + Ps @ As - Ps @ Bs @ K + Qs
    scale = max(np.abs(Qs).max(), np.abs(Ps @ Bs @ K).max())
    return (float(np.abs(residual).max() / scale),
            float(np.linalg.eigvals(As - Bs @ K).real.max()))


def recover_gain(certificate):
    """LQR gain of a feasible certificate's Q (solved in the SDP's coordinates)."""
    As, Bs, Rs, L, sigma = certificate["scaled"]
    Qs = certificate["Q_normalised"]
    eig_min = np.linalg.eigvalsh(Qs).min()
    if eig_min < 0:  # round-off below zero in a borderline case: clip to the PSD cone
        Qs = Qs + (-eig_min) * np.eye(Qs.shape[0])
    Gs, _ = lqr_gain(As, Bs, Qs, Rs)
    return sigma * Gs @ np.linalg.inv(L)
