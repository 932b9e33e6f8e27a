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

from .sampling import zoh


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
    A = np.asarray(A, float)
    B = np.asarray(B, float)
    n, m = B.shape
    l, s, q = delay_registers(T, delay)
    if s > 0:
        phi_a, gamma_0 = zoh(A, B, T - s)
        phi_b, gamma_b = zoh(A, B, s)
        phi, gamma_1 = phi_a @ phi_b, phi_a @ gamma_b
    else:
        phi, gamma_0 = zoh(A, B, T)
        gamma_1 = None
    size = n + q * m
    F = np.zeros((size, size))
    G = np.zeros((size, m))
    F[:n, :n] = phi

    def into_x(j, block):
        """The term of u(k - j) in the x equation: G for j = 0, else register j."""
        if j == 0:
            G[:n] += block
        else:
            F[:n, n + (j - 1) * m:n + j * m] += block

    into_x(l, gamma_0)
    if gamma_1 is not None:
        into_x(l + 1, gamma_1)
    if q:
        G[n:n + m] = np.eye(m)                      # w_1(k+1) = u(k)
        for j in range(1, q):                       # w_{j+1}(k+1) = w_j(k)
            F[n + j * m:n + (j + 1) * m, n + (j - 1) * m:n + j * m] = np.eye(m)
    return F, G
