"""Zero-order-hold sampling of continuous state-space models."""

import numpy as np

from ..errors import ParameterError


def zoh(A, B, T):
    """phi(T) = e^{AT} and theta(T) = int_0^T e^{A s} ds B by one matrix exponential.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    T : float
        Sampling period, s (> 0).

    Returns
    -------
    phi : ndarray, shape (n, n)
    theta : ndarray, shape (n, m)

    Notes
    -----
    ``expm([[A, B], [0, 0]] T) = [[phi, theta], [0, I]]`` (Van Loan 1978); no
    inverse of A is needed, so singular A (integrators) is fine. This is eq.
    5-5, 5-6 of Kuo & Singh 1974.
    """
    from scipy.linalg import expm

    if not np.isfinite(T) or T <= 0:
        raise ParameterError(f"sampling period must be > 0 s; got {T}")
    A = np.asarray(A, float)
    B = np.asarray(B, float)
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    E = expm(M * T)
    return E[:n, :n], E[:n, n:]
