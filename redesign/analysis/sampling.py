"""Zero-order-hold sampling of continuous state-space models."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ParameterError


def zoh(A: ArrayLike, B: ArrayLike, T: float) -> tuple[np.ndarray, np.ndarray]:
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


def response_at(A, b, c, s):
    """c (sI - A)^-1 b at each complex ``s`` by stacked solves; ``A`` may be stacked like ``s``.

    Parameters
    ----------
    A : ndarray, shape (n, n) or (k, n, n)
    b : ndarray, shape (n,) or (k, n)
    c : ndarray, shape (n,)
    s : complex ndarray, shape (k,)

    Returns
    -------
    complex ndarray, shape (k,)
    """
    s = np.asarray(s, complex)
    n = len(c)
    M = s[..., None, None] * np.eye(n) - A
    rhs = np.broadcast_to(b, M.shape[:-1])[..., None]
    return np.linalg.solve(M, rhs)[..., 0] @ c


class SampledResponse:
    """T -> c (zI - Phi(T))^-1 gamma(T) at z = e^{j 2 pi/n}: a sampled loop's response to a
    period-nT oscillation, as a function of the sampling period.

    Scans over many (n, phi) evaluate the same grid and boundary periods: the
    matrices are computed once per T (stacked) and the responses once per
    (n, array of T); both are cached.

    Parameters
    ----------
    matrices : callable
        ndarray of periods T (s) -> (Phi, gamma), shapes (k, n, n) and (k, n).
    c : ndarray, shape (n,)
        Output row.
    """

    #: Arrays of periods at least this long have their matrices and responses kept
    #: whole (a scan's grid and boundary: reused by every (n, phi) of the box).
    WHOLE = 64
    #: At most this many whole arrays are kept (oldest dropped).
    KEPT = 256

    def __init__(self, matrices, c):
        self._matrices, self.c = matrices, np.asarray(c, float)
        self._cache = {}
        self._whole = {}

    def _kept(self, key, make):
        """``make()``, remembered under ``key`` (bounded, first in first out)."""
        if key not in self._whole:
            if len(self._whole) >= self.KEPT:
                self._whole.pop(next(iter(self._whole)))
            self._whole[key] = make()
        return self._whole[key]

    def _computed(self, T):
        missing = np.unique([t for t in T if t not in self._cache])
        if len(missing):
            Phi, g = self._matrices(missing)
            self._cache.update({float(t): (P, q) for t, P, q in zip(missing, Phi, g)})
        return (np.stack([self._cache[float(t)][0] for t in T]),
                np.stack([self._cache[float(t)][1] for t in T]))

    def matrices(self, T):
        """(Phi, gamma) at the periods ``T`` (s), shapes (k, n, n) and (k, n); read only."""
        T = np.atleast_1d(np.asarray(T, float))
        if len(T) < self.WHOLE:
            return self._computed(T)
        return self._kept(("matrices", T.tobytes()), lambda: self._matrices(T))

    def response(self, n):
        """T (s, array) -> the response at z = e^{j 2 pi/n} (complex array)."""
        from .describing import check_order

        n = check_order(n)
        z = np.exp(2j * np.pi / n)

        def compute(T):
            Phi, g = self.matrices(T)
            return response_at(Phi, g, self.c, np.full(len(Phi), z))

        def response(T):
            T = np.atleast_1d(np.asarray(T, float))
            if len(T) < self.WHOLE:
                return compute(T)
            return self._kept(("response", n, T.tobytes()), lambda: compute(T)).copy()
        return response


def sampled_plant(A, b):
    """ndarray of T -> (Phi(T), gamma(T)) of ``x' = A x + b u`` with u held (stacked ZOH)."""
    b = np.asarray(b, float).reshape(-1, 1)

    def matrices(T):
        Phi, G = zoh_stack(A, b, T)
        return Phi, G[..., 0]
    return matrices
