"""H-infinity and H2 norms of linear systems, each by two independent routes.

* H-infinity: the level-set iteration of Boyd & Balakrishnan (1990) and Bruinsma &
  Steinbuch (1990): at a level gamma the Hamiltonian (here its even pencil, which is
  better conditioned where gamma is near ||D||) has an eigenvalue on the imaginary
  axis at j w exactly where gamma is a singular value of G(j w); the
  midpoints between those frequencies raise the lower bound, which converges
  quadratically. A discrete system is taken through the bilinear map
  z = (1 + s) / (1 - s), which keeps the norm and sends z = e^{j theta} to
  s = j tan(theta / 2). The second route is :func:`frequency_peak`: the largest
  singular value on a dense logarithmic grid, every frequency in one stacked solve.
* H2: the controllability Gramian (a Lyapunov equation), ``trace(C P C')``
  (``+ trace(D D')`` for a discrete system); the second route is
  :func:`h2_norm_by_impulse`, the impulse response's energy summed exactly over a
  fine time grid.

None of these need slycot; python-control's ``norm(sys, p="inf")`` without it fails
on systems with more outputs than inputs (a broadcasting error in its Hamiltonian).

References
----------
S. Boyd and V. Balakrishnan, "A regularity result for the singular values of a
transfer matrix and a quadratically convergent algorithm for computing its
L-infinity norm", Systems & Control Letters 15 (1990) 1-7.
N. A. Bruinsma and M. Steinbuch, "A fast algorithm to compute the H-infinity norm of
a transfer function matrix", Systems & Control Letters 14 (1990) 287-293.
"""

import numpy as np

#: Relative accuracy of the H-infinity iteration (upper / lower bound - 1).
HINF_TOL = 1e-10
#: Real parts below this fraction of an eigenvalue's modulus count as imaginary.
AXIS_TOL = 1e-8


def _matrices(A, B, C, D):
    A = np.atleast_2d(np.asarray(A, float))
    n = A.shape[0]
    B = np.asarray(B, float).reshape(n, -1)
    C = np.asarray(C, float).reshape(-1, n)
    D = np.zeros((C.shape[0], B.shape[1])) if D is None else \
        np.asarray(D, float).reshape(C.shape[0], B.shape[1])
    return A, B, C, D


def frequency_response(A, B, C, D, omega, dt=None):
    """G at ``s = j omega`` (or ``z = e^{j omega dt}``) for every omega: shape (k, p, m),
    all frequencies in one stacked solve."""
    A, B, C, D = _matrices(A, B, C, D)
    omega = np.atleast_1d(np.asarray(omega, float))
    return stacked_response(A[None], B[None], C[None], D[None], omega[None], dt)[0]


def stacked_response(A, B, C, D, omega, dt=None):
    """:func:`frequency_response` of every system of a stack (A of shape (M, n, n), B
    (M, n, m), C (M, p, n), D (M, p, m)) at its own row of ``omega`` (M, k): shape
    (M, k, p, m), one stacked solve."""
    points = np.exp(1j * omega * dt) if dt is not None else 1j * omega
    n = A.shape[-1]
    M = points[..., None, None] * np.eye(n) - A[:, None]
    X = np.linalg.solve(M, np.broadcast_to(B[:, None], M.shape[:2] + B.shape[1:]))
    return C[:, None] @ X + D[:, None]


def frequency_peak(A, B, C, D, dt=None, omega=None, points=2000):
    """Largest singular value of G on a frequency grid: ``(value, omega)``.

    The default grid spans three decades beyond the system's slowest and fastest
    poles (continuous), or (0, pi/dt] (discrete), ``points`` log-spaced values, plus 0.
    """
    A, B, C, D = _matrices(A, B, C, D)
    if omega is None:
        if dt is not None:
            omega = np.concatenate([[0.0], np.pi / dt * np.geomspace(1e-5, 1.0, points)])
        else:
            moduli = np.abs(np.linalg.eigvals(A)) if A.size else np.array([1.0])
            moduli = moduli[moduli > 0] if np.any(moduli > 0) else np.array([1.0])
            omega = np.concatenate([[0.0], np.geomspace(moduli.min() * 1e-3,
                                                        moduli.max() * 1e3, points)])
    sigma = np.linalg.svd(frequency_response(A, B, C, D, omega, dt), compute_uv=False)[:, 0]
    k = int(np.argmax(sigma))
    return float(sigma[k]), float(omega[k])


def _to_continuous(A, B, C, D):
    """The bilinear image of a discrete system (same H-infinity norm; systems stacked along
    a leading axis alike)."""
    n = A.shape[-1]
    F = np.linalg.inv(A + np.eye(n))
    return F @ (A - np.eye(n)), np.sqrt(2.0) * F @ B, np.sqrt(2.0) * C @ F, D - C @ F @ B


def _level_crossings(A, B, C, D, gamma):
    """Finite eigenvalues of the even pencil whose imaginary ones are the j w at which
    gamma is a singular value of G(j w): with x' = A x + B v, y' = -A' y - C' u,
    0 = C x + D v - gamma u, 0 = B' y + D' u - gamma v (QZ on the pencil, which never
    inverts gamma^2 I - D'D: near ||D|| that matrix is nearly singular, and the
    Hamiltonian built from its inverse loses the crossings)."""
    from scipy.linalg import eigvals

    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    M = np.zeros((2 * n + p + m, 2 * n + p + m))
    M[:n, :n], M[:n, 2 * n:2 * n + m] = A, B
    M[n:2 * n, n:2 * n], M[n:2 * n, 2 * n + m:] = -A.T, -C.T
    M[2 * n:2 * n + p, :n], M[2 * n:2 * n + p, 2 * n:2 * n + m] = C, D
    M[2 * n:2 * n + p, 2 * n + m:] = -gamma * np.eye(p)
    M[2 * n + p:, n:2 * n], M[2 * n + p:, 2 * n:2 * n + m] = B.T, -gamma * np.eye(m)
    M[2 * n + p:, 2 * n + m:] = D.T
    N = np.zeros_like(M)
    N[:2 * n, :2 * n] = np.eye(2 * n)
    alpha, beta = eigvals(M, N, homogeneous_eigvals=True, check_finite=False)
    finite = np.abs(beta) > 1e-12 * np.maximum(np.abs(alpha), 1.0)
    return alpha[finite] / beta[finite]


def hinf_norm(A, B, C, D=None, dt=None, tol=HINF_TOL, max_iter=100, omega_hint=None):
    """H-infinity norm of ``C (sI - A)^-1 B + D`` (or of the discrete system, period dt).

    ``omega_hint`` (rad/s), a frequency near the peak (the last one of a search that
    moves little between calls), joins the starting candidates: the iteration then
    usually needs one eigenvalue problem of the pencil to confirm the level.

    Returns
    -------
    norm : float
        ``inf`` if A is not stable (Hurwitz, or Schur for dt), else the peak gain to a
        relative ``tol``.
    omega : float
        A frequency at which it is reached, rad/s (for dt: of the discrete system).
    """
    A, B, C, D = _matrices(A, B, C, D)
    norms, omegas = hinf_norms(A[None], B[None], C[None], D[None], dt, tol, max_iter,
                               [omega_hint])
    return float(norms[0]), float(omegas[0])


def hinf_norms(A, B, C, D, dt=None, tol=HINF_TOL, max_iter=100, omega_hints=None):
    """:func:`hinf_norm` of every system of a stack (A of shape (M, n, n), B (M, n, m), C
    (M, p, n), D (M, p, m); ``omega_hints`` one per system or None), the level
    iterations in lockstep: the poles, the gains at the candidate frequencies and at the
    midpoints of each level's crossings are found for all systems at once (stacked
    eigenvalues, solves and singular values); the pencil of each level is one QZ per
    system (LAPACK's QZ has no stacked form). Each norm is the one the system would have
    alone. Returns ``(norms, omegas)``, arrays of M."""
    A, B, C, D = (np.asarray(X, float) for X in (A, B, C, D))
    count = A.shape[0]
    hints = [None] * count if omega_hints is None else list(omega_hints)
    norms, omegas = np.full(count, np.inf), np.full(count, np.nan)
    if A.shape[-1] == 0:
        return np.linalg.norm(D, 2, axis=(1, 2)), np.zeros(count)
    poles = np.linalg.eigvals(A)
    live = np.flatnonzero(~((np.abs(poles).max(axis=1) >= 1.0) if dt is not None else
                            (poles.real.max(axis=1) >= 0.0)))
    if not live.size:
        return norms, omegas
    if dt is not None:
        Ac, Bc, Cc, Dc = _to_continuous(A[live], B[live], C[live], D[live])
        cont = [None if hints[m] is None or not np.isfinite(hints[m]) else
                float(np.tan(hints[m] * dt / 2.0)) for m in live]
        values, w = hinf_norms(Ac, Bc, Cc, Dc, None, tol, max_iter, cont)
        norms[live], omegas[live] = values, 2.0 * np.arctan(w) / dt
        return norms, omegas
    # lower bound: the gains at 0, infinity and at every pole's modulus (any lower bound
    # serves: the level iteration finds every crossing above it)
    candidates = []
    for m in live:
        mods = np.abs(poles[m][np.abs(poles[m]) > 0])
        row = [0.0, *mods.tolist()]
        if hints[m] is not None and np.isfinite(hints[m]) and hints[m] >= 0:
            row.append(float(hints[m]))
        candidates.append(row)
    lower, w_best = _largest_gains(A[live], B[live], C[live], D[live], candidates)
    d_norm = np.linalg.norm(D[live], 2, axis=(1, 2))
    beyond = d_norm > lower
    lower, w_best = np.where(beyond, d_norm, lower), np.where(beyond, np.inf, w_best)
    norms[live], omegas[live] = lower, w_best
    zero = lower == 0.0
    norms[live[zero]], omegas[live[zero]] = 0.0, 0.0
    live = live[~zero]
    for _ in range(max_iter):
        if not live.size:
            break
        moving, mids = [], []
        for m in live:
            eig = _level_crossings(A[m], B[m], C[m], D[m], (1.0 + 2.0 * tol) * norms[m])
            on_axis = np.sort(np.abs(eig[(np.abs(eig.real) <= AXIS_TOL * np.maximum(
                np.abs(eig), 1.0)) & (eig.imag >= 0)].imag))
            if on_axis.size:
                moving.append(m)
                mids.append(((on_axis[:-1] + on_axis[1:]) / 2.0 if on_axis.size > 1 else
                             on_axis).tolist())
        live = np.array(moving, int)
        if not live.size:
            break
        sig, w = _largest_gains(A[live], B[live], C[live], D[live], mids)
        rising = sig > norms[live]  # else no progress: the level is the norm to rounding
        norms[live[rising]], omegas[live[rising]] = sig[rising], w[rising]
        live = live[rising]
    return norms, omegas


def _largest_gains(A, B, C, D, frequencies):
    """(largest singular value, its frequency) of each stacked system over its own list of
    frequencies (rows of unequal length, padded by their first entry, which keeps each
    row's first maximum)."""
    width = max(len(row) for row in frequencies)
    omega = np.array([row + [row[0]] * (width - len(row)) for row in frequencies])
    sig = np.linalg.svd(stacked_response(A, B, C, D, omega), compute_uv=False)[..., 0]
    k = np.argmax(sig, axis=1)
    rows = np.arange(len(omega))
    return sig[rows, k], omega[rows, k]


def h2_norm(A, B, C, D=None, dt=None):
    """H2 norm by the controllability Gramian: ``sqrt(trace(C P C' (+ D D')))``.

    ``inf`` for an unstable A, or a continuous system with D != 0.
    """
    from scipy.linalg import solve_continuous_lyapunov, solve_discrete_lyapunov

    A, B, C, D = _matrices(A, B, C, D)
    poles = np.linalg.eigvals(A)
    if dt is None:
        if poles.real.max(initial=-np.inf) >= 0.0 or np.any(D != 0):
            return np.inf
        P = solve_continuous_lyapunov(A, -B @ B.T)
        return float(np.sqrt(max(np.trace(C @ P @ C.T), 0.0)))
    if np.abs(poles).max(initial=0.0) >= 1.0:
        return np.inf
    P = solve_discrete_lyapunov(A, B @ B.T)
    return float(np.sqrt(max(np.trace(C @ P @ C.T + D @ D.T), 0.0)))


def h2_norm_by_impulse(A, B, C, D=None, dt=None, horizon=None, steps=200_000):
    """H2 norm from the impulse response: ``sum_k |C A^k B|_F^2 (+ |D|^2)`` (discrete),
    or ``int |C e^{At} B|_F^2 dt`` (continuous) by the exact integral over each step of
    a fine grid (the Gramian increment of one step, from one matrix exponential of the
    Van Loan block matrix), summed over ``horizon`` (default: 40 slowest time constants).
    An independent route to :func:`h2_norm`: no Lyapunov solver."""
    from scipy.linalg import expm

    A, B, C, D = _matrices(A, B, C, D)
    n = A.shape[0]
    if dt is not None:
        total, X = float(np.sum(D ** 2)), B.copy()
        for _ in range(steps):
            Y = C @ X
            total += float(np.sum(Y ** 2))
            X = A @ X
            if np.abs(X).max(initial=0.0) < 1e-17 * np.abs(B).max(initial=1.0):
                break
        return float(np.sqrt(total))
    slowest = -np.linalg.eigvals(A).real.max()
    horizon = 40.0 / slowest if horizon is None else horizon
    h = horizon / 4000
    # Van Loan: expm([[-A, B B'], [0, A']] h) gives the Gramian increment of one step
    M = np.block([[-A, B @ B.T], [np.zeros((n, n)), A.T]]) * h
    E = expm(M)
    Phi_T = E[n:, n:]                    # e^{A' h}
    W_step = Phi_T.T @ E[:n, n:]         # int_0^h e^{A t} B B' e^{A' t} dt
    total, Phi = np.zeros((n, n)), np.eye(n)
    for _ in range(4000):
        total += Phi @ W_step @ Phi.T
        Phi = Phi @ Phi_T.T
    return float(np.sqrt(max(np.trace(C @ total @ C.T), 0.0)))
