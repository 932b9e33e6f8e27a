"""Exact zero-order-hold sampling of a continuous plant whose input arrives late.

The input ``u(t) = u_k`` for ``kT <= t < (k+1)T`` reaches the plant ``tau``
seconds later. With ``tau = l T + s``, ``0 <= s < T`` (Astrom & Wittenmark,
*Computer-Controlled Systems*, sec. 2.3)::

    x(k+1) = Phi x(k) + Gamma_0 u(k-l) + Gamma_1 u(k-l-1),
    Gamma_0 = int_0^{T-s} e^{A r} dr B,   Gamma_1 = e^{A(T-s)} int_0^s e^{A r} dr B

(``Gamma_1 = 0`` when ``s = 0``). The past inputs become states: the plant is
augmented with ``q = l + (s > 0)`` input registers ``w_j = u(k-j)``, so that
the sampled plant is again ``z(k+1) = F z(k) + G u(k)``.
"""

import math

import numpy as np


def delay_registers(T, delay):
    """``(l, s, q)``: whole periods, remainder (s) and input registers of a delay."""
    l = int(math.floor(delay / T + 1e-12))
    s = max(delay - l * T, 0.0)
    if s <= 1e-12 * T:
        s = 0.0
    return l, s, l + (1 if s > 0 else 0)


def zoh_delayed(A, B, T, delay=0.0):
    """Sampled plant ``(F, G)`` of ``x' = A x + B u(t - delay)`` under a zero-order hold.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    T : float
        Sampling period, s (> 0).
    delay : float
        Input delay, s (>= 0).

    Returns
    -------
    F : ndarray, shape (n + q m, n + q m)
    G : ndarray, shape (n + q m, m)
        The state is ``[x; u(k-1); ...; u(k-q)]`` (:func:`delay_registers`).
    """
    from scipy.linalg import expm

    A = np.asarray(A, float)
    B = np.asarray(B, float)
    F, G = zoh_delayed_terms(A.tolist(), B.tolist(), T, delay,
                             lambda M: expm(np.array(M, float)).tolist())
    return np.array(F, float), np.array(G, float)


def zoh_delayed_terms(A, B, T, delay, expm, number=float):
    """:func:`zoh_delayed` on matrices of terms: numbers, stacked arrays, CasADi or mpmath.

    Parameters
    ----------
    A, B : list of lists
        Entries of any type with + and * (a float, an ndarray of parameter
        points, a CasADi symbol, an mpmath number).
    T, delay : float
        Sampling period and input delay, s.
    expm : callable
        Matrix exponential on lists of lists of such terms (:func:`numpy_expm`,
        :func:`casadi_expm`, :func:`redesign.analysis.extended.expm`).
    number : callable
        The number type the durations T - s and s are formed in (``mpmath.mpf`` for
        the extended-precision loop: in float64 their rounding, 1e-19 s, would move
        a triple root by its cube root).

    Returns
    -------
    F, G : list of lists
    """
    n, m = len(A), len(B[0])
    l, s, q = delay_registers(T, delay)
    if s > 0:
        s = number(delay) - l * number(T)

    def sampled(tau):  # expm([[A, B], [0, 0]] tau) = [[phi, gamma], [0, I]] (Van Loan)
        M = ([[A[i][j] * tau for j in range(n)] + [B[i][j] * tau for j in range(m)]
              for i in range(n)] + [[0.0] * (n + m) for _ in range(m)])
        E = expm(M)
        return [row[:n] for row in E[:n]], [row[n:n + m] for row in E[:n]]

    if s > 0:
        phi_a, gamma_0 = sampled(number(T) - s)
        phi_b, gamma_b = sampled(s)
        phi, gamma_1 = matmul(phi_a, phi_b), matmul(phi_a, gamma_b)
    else:
        phi, gamma_0 = sampled(T)
        gamma_1 = None
    size = n + q * m
    F = [[0.0] * size for _ in range(size)]
    G = [[0.0] * m for _ in range(size)]
    for i in range(n):
        F[i][:n] = phi[i]

    def into_x(j, block):
        """The term of u(k - j) in the x equation: G for j = 0, else register j."""
        for i in range(n):
            for c in range(m):
                if j == 0:
                    G[i][c] = G[i][c] + block[i][c]
                else:
                    col = n + (j - 1) * m + c
                    F[i][col] = F[i][col] + block[i][c]

    into_x(l, gamma_0)
    if gamma_1 is not None:
        into_x(l + 1, gamma_1)
    for c in range(m if q else 0):
        G[n + c][c] = 1.0                           # w_1(k+1) = u(k)
        for j in range(1, q):                       # w_{j+1}(k+1) = w_j(k)
            F[n + j * m + c][n + (j - 1) * m + c] = 1.0
    return F, G


def matmul(X, Y):
    """Product of two matrices given as lists of lists of terms."""
    return [[sum(X[i][k] * Y[k][j] for k in range(len(Y))) for j in range(len(Y[0]))]
            for i in range(len(X))]


def stack_terms(M):
    """Lists of lists of numbers or parameter arrays -> ndarray (..., rows, cols)."""
    shape = np.broadcast_shapes(*(np.shape(x) for row in M for x in row))
    return np.stack([np.stack([np.broadcast_to(np.asarray(x, float), shape) for x in row], -1)
                     for row in M], -2)


def unstack_terms(M):
    """ndarray (..., rows, cols) -> lists of lists of parameter arrays (or floats)."""
    return [[M[..., i, j] for j in range(M.shape[-1])] for i in range(M.shape[-2])]


def numpy_expm(M):
    """Matrix exponential of terms that are numbers or parameter arrays (stacked scipy)."""
    from scipy.linalg import expm

    return unstack_terms(expm(stack_terms(M)))


#: Taylor order of :func:`casadi_expm`: with ||X||_1 <= 1/4 the remainder is below
#: (1/4)^19 / 19! = 2e-23, far under double precision.
TAYLOR_ORDER = 18


def casadi_expm(norm_bound):
    """Matrix exponential of CasADi terms by scaling and squaring a Taylor polynomial.

    Parameters
    ----------
    norm_bound : float
        An upper bound of ||M||_1 over the parameters the optimiser may visit:
        M is scaled by 2^-s so that ||M 2^-s||_1 <= 1/4, then the polynomial of
        degree :data:`TAYLOR_ORDER` is squared s times. The expression graph is
        exact arithmetic, so IPOPT gets exact derivatives of an approximation
        accurate to rounding.

    Returns
    -------
    callable
        Lists of lists of terms -> lists of lists of CasADi SX entries.
    """
    import casadi

    s = max(0, int(np.ceil(np.log2(max(norm_bound, 1e-300) / 0.25))))

    def expm(M):
        size = len(M)
        X = casadi.SX(size, size)
        for i in range(size):
            for j in range(size):
                X[i, j] = M[i][j]
        X = X / 2.0 ** s
        E = casadi.SX.eye(size) + X
        term = X
        for k in range(2, TAYLOR_ORDER + 1):
            term = casadi.mtimes(term, X) / k
            E = E + term
        for _ in range(s):
            E = casadi.mtimes(E, E)
        return [[E[i, j] for j in range(size)] for i in range(size)]
    return expm
