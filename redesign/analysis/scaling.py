"""Diagonal state and input scaling for badly scaled models.

The LST model has entries from 6e-3 to 9.7e3 and eigenvalues from -9700 to 0;
interior-point SDP solvers work to a relative accuracy of about 1e-8, so in
raw coordinates a certificate can be lost in the round-off. With
``x = S xs`` and ``u = sigma us``:

    As = S^-1 A S,   Bs = S^-1 B sigma,   Gs = G S / sigma,   Rs = sigma^2 R,

and for the quadratic forms ``Qs = S Q S``, ``Ps = S P S``. Eigenvalues,
stability and LQR optimality are unchanged by the change of coordinates.
"""

import numpy as np


def balancing_scales(A, B):
    """State scales S (diagonal, as a vector) and input scale sigma.

    S is the diagonal similarity of :func:`scipy.linalg.matrix_balance`
    (powers of two, so scaling is exact in floating point), and ``sigma``
    the power of two that brings the largest entry of ``S^-1 B`` near one.
    """
    from scipy.linalg import matrix_balance

    A = np.asarray(A, float)
    _, (s, _) = matrix_balance(A, permute=False, separate=True)
    Bs = np.asarray(B, float) / s[:, None]
    big = np.abs(Bs).max()
    sigma = 2.0 ** -np.round(np.log2(big)) if big > 0 else 1.0
    return s, float(sigma)
