"""Realising a state feedback u = -G x by a dynamic output-feedback controller.

Kuo & Singh 1974, chapter 6. The controller ``U = -H Y`` has elements whose
series expansions, truncated after p terms, feed back the outputs and their
first p-1 derivatives (continuous data, eq. 6-13) or their p-1 past samples
(discrete data, eq. 6-50)::

    u = -F [y; y'; ...; y^(p-1)]            F = [F_0 F_1 ... F_(p-1)]  (r x mp)
    u(k) = -F [y(k); y(k-1); ...; y(k-p+1)]

Along the state-feedback trajectory ``y^(k) = (C - DG)(A - BG)^k x`` and
``y(k - j) = (C - DG)(A - BG)^-j x(k)``, so ``F O = G`` with the stack ``O``
of eq. 6-18 / 6-58. Element (i, j) of the truncated controller is the
polynomial ``c_ij(s) = sum_k F_k[i, j] s^k`` (``sum_k F_k[i, j] z^-k``); in
the seed's notation ``K_ij = c_ij0`` and ``d_ijk = c_ijk / K_ij``.

Realisable poles are added by a denominator ``b(s) = 1 + beta_1 s + ... +
beta_q s^q`` (``z^q + beta_1 z^(q-1) + ... + beta_q``) and the numerator that
keeps the first q + 1 series terms (eq. 6-9, 6-31, 6-48)::

    a_k = sum_{v=0..k} beta_(k-v) c_v,  k = 0..q,  beta_0 = 1.

Two departures from the printed text, both checked in the tests and listed
in docs/errata.md: the discrete stack uses ``(A - BG)^-k`` also when D = 0
(eq. 6-60 prints ``A^-k``, E18), and an element needs only as many poles as
its truncated series has terms beyond the constant (q = p - 1 at most; eq.
6-6 and 6-22 print order p and n).
"""

from dataclasses import dataclass

import numpy as np

from ..errors import DimensionError, ParameterError

#: Relative size below which a series coefficient counts as zero (rounding of G O^-1).
ZERO_TOL = 1e-12


def derivative_stack(A, B, C, D, G, p, discrete=False):
    """The (mp x n) matrix O of eq. 6-18 (continuous) or 6-58 (discrete).

    Block k (rows ``k m ... k m + m - 1``) is ``(C - DG)(A - BG)^k``, or
    ``(C - DG)(A - BG)^-k`` for discrete data.

    Raises
    ------
    ParameterError
        Discrete data with a singular ``A - BG`` (past outputs cannot be
        expressed through x(k); eq. 6-54 needs the inverse).
    """
    A, B, C, D, G = (np.atleast_2d(np.asarray(M, float)) for M in (A, B, C, D, G))
    closed = A - B @ G
    if discrete:
        if np.linalg.cond(closed) > 1e12:
            raise ParameterError("A - BG is singular: a state-feedback pole at z = 0 makes the "
                                 "past outputs independent of x(k) (eq. 6-54 needs (A - BG)^-1)")
        closed = np.linalg.inv(closed)
    row = C - D @ G
    blocks = []
    for _ in range(p):
        blocks.append(row)
        row = row @ closed
    return np.vstack(blocks)


def independent_rows(O, n):
    """Rows of O, taken in order (lowest derivative or delay first), that have rank n.

    A row is kept when it raises the rank: the coefficients of the rows left
    out are the r(mp - n) free elements of eq. 6-20, set to zero. This keeps
    every output's controller element of the lowest order that works (e.g.
    with theta and omega = theta' both measured, theta' is never used).
    """
    chosen = []
    scale = max(np.abs(O).max(), 1e-300)
    for i in range(O.shape[0]):
        trial = O[chosen + [i]] / scale
        if np.linalg.matrix_rank(trial, tol=1e-10 * np.sqrt(len(chosen) + 1)) > len(chosen):
            chosen.append(i)
        if len(chosen) == n:
            break
    return chosen


@dataclass(frozen=True)
class Series:
    """Truncated-series realisation of u = -G x (eq. 6-12, 6-19).

    Attributes
    ----------
    F : ndarray, shape (r, m p)
        Coefficient matrix ``[F_0 ... F_(p-1)]``.
    coefficients : ndarray, shape (r, m, p)
        ``coefficients[i, j, k] = F_k[i, j]``: element (i, j) of the truncated
        controller is ``sum_k coefficients[i, j, k] s^k`` (or ``z^-k``).
    p : int
        Number of series terms.
    rows : list of int
        Rows of the stack O used (the others are the free elements, zero).
    free : int
        Number of free elements r(mp - n) of eq. 6-20.
    discrete : bool
    """

    F: np.ndarray
    coefficients: np.ndarray
    p: int
    rows: list
    free: int
    discrete: bool

    def order(self, i, j):
        """Order q of element (i, j): index of its last non-zero coefficient."""
        c = self.coefficients[i, j]
        big = np.flatnonzero(np.abs(c) > ZERO_TOL * max(np.abs(self.F).max(), 1e-300))
        return int(big[-1]) if big.size else 0


def truncated_series(A, B, C, D, G, p=None, discrete=False):
    """Solve F O = G for the coefficient matrix F (eq. 6-19, 6-59).

    Parameters
    ----------
    A, B, C, D : array_like
        Plant, ``x' = Ax + Bu`` (or ``x(k+1) = ...``), ``y = Cx + Du``.
    G : array_like, shape (r, n)
        State-feedback gain, ``u = -Gx``.
    p : int, optional
        Series terms. Default: the smallest p >= n/m (eq. 6-20) whose stack
        has rank n.
    discrete : bool

    Raises
    ------
    DimensionError
        Inconsistent shapes, or ``p < n/m`` (eq. 6-20 cannot hold).
    ParameterError
        No realisation: the stack of outputs and derivatives (or delays) has
        rank < n for every admissible p (the outputs do not determine x), or
        for the given p.
    """
    A, B, C, D, G = (np.atleast_2d(np.asarray(M, float)) for M in (A, B, C, D, G))
    n, r, m = A.shape[0], B.shape[1], C.shape[0]
    if A.shape != (n, n) or B.shape[0] != n or C.shape[1] != n or D.shape != (m, r) \
            or G.shape != (r, n):
        raise DimensionError(f"shapes A {A.shape}, B {B.shape}, C {C.shape}, D {D.shape}, "
                             f"G {G.shape} do not fit one plant of order {n}")
    p_min = -(-n // m)
    if p is not None and p < p_min:
        raise DimensionError(f"p = {p} series terms with m = {m} outputs give mp = {m * p} < "
                             f"n = {n}: eq. 6-20 needs p >= n/m = {n / m:g}")
    for terms in ([p] if p is not None else range(p_min, n + 1)):
        O = derivative_stack(A, B, C, D, G, terms, discrete)
        rows = independent_rows(O, n)
        if len(rows) == n:
            break
    else:
        what = "delays" if discrete else "derivatives"
        tried = f"p = {p}" if p is not None else f"any p from {p_min} to {n}"
        raise ParameterError(f"the outputs and their {what} do not determine the state "
                             f"(rank {len(rows)} < n = {n} for {tried}): no output-feedback "
                             "realisation of this state feedback")
    F = np.zeros((r, m * terms))
    F[:, rows] = np.linalg.solve(O[rows].T, G.T).T
    coefficients = F.reshape(r, terms, m).transpose(0, 2, 1)
    return Series(F, coefficients, terms, rows, r * (m * terms - n), discrete)


def numerator(series, beta):
    """Numerator coefficients a_0..a_q keeping the first q + 1 series terms (eq. 6-9).

    Parameters
    ----------
    series : array_like, length >= q + 1
        Truncated-series coefficients c_0, c_1, ... of one element.
    beta : array_like, length q
        Denominator coefficients beta_1..beta_q.

    Returns
    -------
    ndarray, length q + 1
        ``a_k = sum_{v=0..k} beta_(k-v) c_v`` with ``beta_0 = 1`` (so that
        ``alpha_k = a_k / K``, eq. 6-31).
    """
    b = np.concatenate([[1.0], np.asarray(beta, float)])
    c = np.asarray(series, float)[:b.size]
    c = np.pad(c, (0, b.size - c.size))
    return np.convolve(b, c)[:b.size]


def series_of(a, b, count):
    """First ``count`` series coefficients of a(x)/b(x), both ascending, b_0 != 0.

    The recursion of eq. 6-9 read the other way: ``d_k = (a_k - sum_{v<k}
    b_(k-v) d_v) / b_0``. With x = s this is the Taylor series about s = 0;
    with x = 1/z the expansion in powers of z^-1 (eq. 6-47).
    """
    a = np.pad(np.asarray(a, float), (0, count))[:count]
    b = np.pad(np.asarray(b, float), (0, count))[:count]
    d = np.zeros(count)
    for k in range(count):
        d[k] = (a[k] - np.dot(b[1:k + 1][::-1], d[:k])) / b[0]
    return d


@dataclass(frozen=True)
class Element:
    """One controller element H_ij as polynomials in ascending powers of s (or 1/z)."""

    numerator: np.ndarray
    denominator: np.ndarray

    def transfer(self, discrete):
        """(num, den), highest power first, as ``control.tf`` takes them.

        Continuous: ``a(s) / b(s)``. Discrete: ``a(1/z) / b(1/z)`` multiplied
        through by ``z^q`` (eq. 6-46), so the ascending coefficients in 1/z
        are the descending ones in z.
        """
        num, den = self.numerator, self.denominator
        if not discrete:
            num, den = num[::-1], den[::-1]
        return trim(num), trim(den)


def trim(poly):
    """Drop leading zeros of a highest-first polynomial (keep at least one term)."""
    poly = np.asarray(poly, float)
    nz = np.flatnonzero(poly != 0)
    return poly[nz[0]:] if nz.size else poly[-1:]


def controller_elements(series, betas):
    """The realised elements H_ij for the given denominator coefficients.

    Parameters
    ----------
    series : Series
    betas : nested sequence, ``betas[i][j]`` = [beta_1, ..., beta_q]
        One coefficient list per element; its length q is the element's
        order and must be at least the order of its truncated series.

    Raises
    ------
    DimensionError
        Wrong nesting, or fewer poles than the element's series needs.
    ParameterError
        A continuous element that is improper (``beta_q = 0`` while its
        numerator has degree q): not realisable.
    """
    r, m, _ = series.coefficients.shape
    if len(betas) != r or any(len(row) != m for row in betas):
        raise DimensionError(f"beta must give one coefficient list per element ({r} x {m})")
    elements = []
    for i in range(r):
        row = []
        for j in range(m):
            beta = np.asarray(betas[i][j], float)
            need = series.order(i, j)
            if beta.size < need:
                raise DimensionError(f"element ({i + 1}, {j + 1}) keeps {need + 1} series "
                                     f"terms and needs {need} denominator coefficient(s); "
                                     f"got {beta.size}")
            a = numerator(series.coefficients[i, j], beta)
            b = np.concatenate([[1.0], beta])
            if not series.discrete and beta.size and b[-1] == 0 and a[-1] != 0:
                raise ParameterError(f"element ({i + 1}, {j + 1}): beta_{beta.size} = 0 leaves "
                                     "a numerator of higher degree than the denominator "
                                     "(improper, not realisable)")
            row.append(Element(a, b))
        elements.append(row)
    return elements


def betas_from_poles(series, poles):
    """Denominator coefficients placing each element's poles (continuous, b(0) = 1).

    ``poles[i][j]`` lists the poles of element (i, j) (s-plane, real or in
    conjugate pairs, non-zero); b(s) = prod (1 - s / pole).
    """
    betas = []
    for i, row in enumerate(poles):
        out = []
        for j, roots in enumerate(row):
            roots = np.asarray(roots, complex)
            if np.any(roots == 0):
                raise ParameterError(f"element ({i + 1}, {j + 1}): a pole at s = 0 has no "
                                     "b(0) = 1 form")
            coeffs = np.real(np.poly(roots))[::-1] if roots.size else np.array([1.0])
            out.append(list(coeffs[1:] / coeffs[0]))
        betas.append(out)
    return betas


def controller_system(elements, dt=None):
    """``control.StateSpace`` of the controller (inputs y, outputs H y): the matrices of
    :func:`controller_arrays`."""
    import control

    return control.ss(*controller_arrays(elements, dt), dt if dt is not None else 0)


def controller_arrays(elements, dt=None):
    """``(Ac, Bc, Cc, Dc)`` of the controller (inputs y, outputs H y), element by element.

    Each element is realised on its own (``scipy.signal.tf2ss``) and the
    blocks are stacked, so no MIMO transfer-function conversion is needed.
    """
    from scipy.signal import tf2ss

    from ..analysis.realisation import stack_blocks

    discrete = dt is not None
    blocks = []
    for row in elements:
        out = []
        for element in row:
            num, den = element.transfer(discrete)
            if den.size == 1:  # a pure gain (tf2ss would add a spurious state at 0)
                gain = num[-1] / den[0] if num.size == 1 else np.inf
                out.append((np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[gain]]))
            else:
                out.append(_balanced(*tf2ss(num, den)))
        blocks.append(out)
    return stack_blocks(blocks, len(elements[0]))


def _balanced(a, b, c, d):
    """Diagonal similarity equilibrating a companion realisation (poles unchanged).

    ``tf2ss`` gives entries up to 1e21 for a third-order lead with poles at
    hundreds of rad/s; balancing brings them to comparable sizes, which
    keeps the expm-based responses and any ODE integration well scaled.
    """
    from scipy.linalg import matrix_balance

    if not a.size:
        return a, b, c, d
    _, (scale, _) = matrix_balance(a, permute=False, separate=True)
    return a * (1 / scale)[:, None] * scale[None, :], b / scale[:, None], c * scale[None, :], d


def closed_loop(A, B, C, D, controller, dt=None):
    """Plant with ``u = r - H y``: state [x; controller state], input r, output y.

    ``controller`` is a ``control.StateSpace`` (inputs y, outputs H y).

    Returns
    -------
    control.StateSpace
    """
    import control

    parts = (controller.A, controller.B, controller.C, controller.D)
    return control.ss(*feedback_arrays((A, B, C, D), parts), dt if dt is not None else 0)


def feedback_arrays(plant, controller):
    """``(A, B, C, D)`` of the negative-feedback loop ``u = r - H y`` of two systems given
    as matrix tuples: the formulas of python-control's ``StateSpace.feedback`` (sign -1),
    in the same order, without building its objects (the output-feedback search forms
    thousands of loops).

    Raises
    ------
    ParameterError
        ``I + D_H D`` is singular: the loop is not well posed.
    """
    A1, B1, C1, D1 = (np.atleast_2d(np.asarray(M, float)) for M in plant)
    A2, B2, C2, D2 = (np.asarray(M, float) for M in controller)
    F = np.eye(B1.shape[1]) + D2 @ D1
    if np.linalg.matrix_rank(F) != B1.shape[1]:
        raise ParameterError("I + D_H D is singular: the loop with this controller is not "
                             "well posed")
    E_D2_C2 = np.linalg.solve(F, np.concatenate((D2, C2), axis=1))
    E_D2, E_C2 = E_D2_C2[:, :D2.shape[1]], E_D2_C2[:, D2.shape[1]:]
    T1 = np.eye(C1.shape[0]) - D1 @ E_D2
    T2 = np.eye(B1.shape[1]) - E_D2 @ D1
    A = np.concatenate((np.concatenate((A1 - B1 @ E_D2 @ C1, -B1 @ E_C2), axis=1),
                        np.concatenate((B2 @ T1 @ C1, A2 - B2 @ D1 @ E_C2), axis=1)), axis=0)
    B = np.concatenate((B1 @ T2, B2 @ D1 @ T2), axis=0)
    C = np.concatenate((T1 @ C1, -D1 @ E_C2), axis=1)
    return A, B, C, D1 @ T2


def truncated_poles(A, B, C, D, series):
    """Closed-loop poles with the truncated series itself as controller.

    Continuous data: u = -sum F_k y^(k) is not proper, so the poles are the
    finite roots of the polynomial matrix ``[sI - A, -B; sum_k s^k F_k C,
    I + sum_k s^k F_k D]``, found from its block-companion pencil
    (scipy.linalg.eig). Discrete data: the series is a proper FIR
    controller and the closed loop is an ordinary state-space system.
    These poles contain the state-feedback poles exactly (eq. 6-18) when the
    loop is well posed.

    Raises
    ------
    ParameterError
        The polynomial matrix is singular for every s (e.g. y = x2 of a double
        integrator: y' = u, and the series can feed u back onto itself).
    """
    A, B, C, D = (np.atleast_2d(np.asarray(M, float)) for M in (A, B, C, D))
    n, r = B.shape
    r_, m, p = series.coefficients.shape
    if series.discrete:
        zeros = [[[0.0] * (p - 1) for _ in range(m)] for _ in range(r)]
        ctrl = controller_system(controller_elements(series, zeros), dt=1.0)
        return np.linalg.eigvals(np.asarray(closed_loop(A, B, C, D, ctrl, dt=1.0).A))
    from scipy.linalg import eig

    N = n + r
    degree = max(1, p - 1)
    P = np.zeros((degree + 1, N, N))
    P[0, :n, :n], P[0, :n, n:] = -A, -B
    P[0, n:, n:] = np.eye(r)
    P[1, :n, :n] = np.eye(n)
    for k in range(p):
        Fk = series.coefficients[:, :, k]
        P[k, n:, :n] += Fk @ C
        P[k, n:, n:] += Fk @ D
    # det P(s) = det(sI - A) det(I + H_p(s) G(s)): ill-posed iff the second factor
    # (dimensionless) vanishes identically; probe it on the scale of the closed loop.
    rng = np.random.default_rng(0)
    rho = max(np.abs(np.linalg.eigvals(A - B @ np.zeros((r, n)))).max(), 1.0)
    vanishes = []
    for z in rho * (rng.normal(size=3) + 1j * rng.normal(size=3)):
        Gs = C @ np.linalg.solve(z * np.eye(n) - A, B) + D
        Hs = sum(series.coefficients[:, :, k] * z ** k for k in range(p))
        M = np.eye(r) + Hs @ Gs
        vanishes.append(abs(np.linalg.det(M)) <= 1e-10 * (1 + np.linalg.norm(Hs @ Gs)) ** r)
    if all(vanishes):
        raise ParameterError("the truncated series makes the closed loop ill-posed (its "
                             "characteristic polynomial vanishes identically: an output "
                             "derivative fed back depends on u itself)")
    X = np.eye(N * degree)
    X[-N:, -N:] = P[degree]
    Y = np.zeros((N * degree, N * degree))
    Y[:-N, N:] = np.eye(N * (degree - 1))
    for k in range(degree):
        Y[-N:, k * N:(k + 1) * N] = -P[k]
    alpha, beta = eig(Y, X, right=False, homogeneous_eigvals=True)
    scale = max(np.abs(alpha).max(), 1.0)
    finite = np.abs(beta) > 1e-9 * np.abs(alpha) + 1e-300 * scale
    return alpha[finite] / beta[finite]


def cascade_controller(plant_tf, H_tf):
    """Forward-path controller G_c = 1 / (1 + G (H - 1)) with the same Y/R (eq. 6-32)."""
    import control

    return control.minreal(1 / (1 + plant_tf * (H_tf - 1)), verbose=False)


def contains_poles(poles, target):
    """Largest distance from each target pole to the nearest of ``poles``, relative to |target|."""
    poles = np.asarray(poles, complex)
    target = np.asarray(target, complex)
    dist = [np.abs(poles - t).min() / max(abs(t), 1.0) for t in target]
    return float(max(dist))
