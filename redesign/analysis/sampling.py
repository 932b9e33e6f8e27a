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
    if not np.isfinite(T) or T <= 0:
        raise ParameterError(f"sampling period must be > 0 s; got {T}")
    phi, theta = zoh_stack(A, B, np.array([T]))
    return phi[0], theta[0]


def zoh_stack(A, B, periods):
    """:func:`zoh` at many sampling periods at once (stacked matrix exponentials).

    Parameters
    ----------
    periods : ndarray, shape (k,)
        Sampling periods, s (> 0).

    Returns
    -------
    phi : ndarray, shape (k, n, n)
    theta : ndarray, shape (k, n, m)
    """
    from scipy.linalg import expm

    periods = np.asarray(periods, float)
    if not np.all(np.isfinite(periods)) or np.any(periods <= 0):
        raise ParameterError(f"sampling periods must be > 0 s; got {periods}")
    A = np.asarray(A, float)
    B = np.asarray(B, float)
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    E = expm(M[None] * periods[:, None, None])
    return E[:, :n, :n], E[:, :n, n:]
