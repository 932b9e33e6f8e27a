"""Phase-variable (controllable canonical) form of single-input models.

For a controllable pair (A, b) with characteristic polynomial
``s^n + a_1 s^(n-1) + ... + a_n``, the transformation ``y = T x`` gives

    A1 = T A T^-1 = companion form (last row -a_n ... -a_1),  B1 = T b = e_n,

and a state feedback ``u = -G x`` is ``u = -H y`` with ``G = H T`` (Kuo & Singh
1974, eq. 2-11 ... 2-19, where T is printed for the LST as
diag(0.036, 0.036, 0.000216, 0.000103)). T is unique:
``T = W1 W^-1`` with W and W1 the controllability matrices of (A, b) and
(A1, B1).
"""

import numpy as np

from ..errors import DimensionError, ParameterError


def controllability_matrix(A, B):
    """``[B, AB, ..., A^(n-1) B]``."""
    A = np.asarray(A, float)
    B = np.asarray(B, float).reshape(A.shape[0], -1)
    blocks = [B]
    for _ in range(A.shape[0] - 1):
        blocks.append(A @ blocks[-1])
    return np.hstack(blocks)


def phase_variable_form(A, B, cond_limit=1e14):
    """Transformation to phase-variable canonical form.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, 1)
    cond_limit : float
        Largest acceptable condition number of the controllability matrix
        after diagonal scaling; above it the pair is treated as uncontrollable.

    Returns
    -------
    T : ndarray, shape (n, n)
        ``y = T x``.
    A1 : ndarray, shape (n, n)
        Companion matrix, last row ``[-a_n, ..., -a_1]``.
    B1 : ndarray, shape (n, 1)
        ``e_n``.
    coeffs : ndarray, shape (n+1,)
        Open-loop characteristic polynomial, highest power first.

    Raises
    ------
    DimensionError
        If B is not a single column.
    ParameterError
        If (A, B) is not controllable.
    """
    A = np.asarray(A, float)
    B = np.asarray(B, float)
    n = A.shape[0]
    if A.shape != (n, n) or B.shape != (n, 1):
        raise DimensionError(f"need A (n, n) and B (n, 1); got {A.shape}, {B.shape}")
    W = controllability_matrix(A, B)
    scale = np.abs(W).max(axis=0)
    if np.any(scale == 0.0) or np.linalg.cond(W / scale) > cond_limit:
        raise ParameterError("(A, B) is not controllable: no phase-variable form")
    coeffs = np.real(np.poly(A))
    A1 = np.eye(n, k=1)
    A1[-1, :] = -coeffs[:0:-1]
    B1 = np.zeros((n, 1))
    B1[-1, 0] = 1.0
    W1 = controllability_matrix(A1, B1)
    T = W1 @ np.linalg.inv(W)
    return T, A1, B1, coeffs


def phase_variable_gain(G, T):
    """Phase-variable gain ``H = G T^-1`` of a physical gain ``G`` (eq. 2-18 inverted)."""
    return np.atleast_2d(np.asarray(G, float)) @ np.linalg.inv(np.asarray(T, float))


def physical_gain(H, T):
    """Physical gain ``G = H T`` of a phase-variable gain ``H`` (eq. 2-18)."""
    return np.atleast_2d(np.asarray(H, float)) @ np.asarray(T, float)
