"""Minimal state-space realisations of transfer-function matrices (no SLICOT needed).

python-control realises a transfer function with several inputs or outputs only
through SLICOT (slycot); this module does it with numpy and scipy:

1. every element n_ij(s)/d_ij(s) is realised on its own (``scipy.signal.tf2ss``,
   controllable canonical form) and the blocks are stacked: input j drives the
   blocks of column j, output i sums the blocks of row i;
2. the stacked realisation is cut to its controllable part and then to the
   observable part of that, each by an orthogonal Krylov (staircase) basis
   (Kalman decomposition; Van Dooren 1981), so the result is minimal and its
   order is the McMillan degree of the matrix.

Rank decisions use the tolerance :data:`RANK_TOL` relative to the size of the
matrices: modes closer than that to cancelling are removed.

References
----------
P. Van Dooren, "The generalized eigenstructure problem in linear system theory",
IEEE Trans. Automat. Control 26 (1981) 111-129.
"""

import numpy as np

#: Singular values below this fraction of the largest matrix norm count as zero.
RANK_TOL = 1e-10


def stacked_realisation(num, den):
    """Realisation of a p x m transfer matrix, element by element (not minimal).

    Parameters
    ----------
    num, den : nested lists, ``num[i][j]`` and ``den[i][j]`` the coefficients of
        element (output i, input j), highest power first; every element proper.

    Returns
    -------
    A, B, C, D : ndarray
    """
    from scipy.signal import tf2ss

    blocks = []
    for num_row, den_row in zip(num, den):
        row = []
        for n, d in zip(num_row, den_row):
            n = np.trim_zeros(np.asarray(n, float), "f")  # scipy warns on a leading 0
            row.append(tf2ss(n, np.asarray(d, float)) if n.size else None)  # None: zero
        blocks.append(row)
    return stack_blocks(blocks, len(num[0]))


def stack_blocks(blocks, m):
    """One state-space system from a realisation of every element of a p x m matrix.

    ``blocks[i][j]`` is ``(a, b, c, d)`` of element (output i, input j), one input and
    one output, or None for a zero element: input j drives the blocks of column j,
    output i sums the blocks of row i, the direct terms form D.

    Returns
    -------
    A, B, C, D : ndarray
    """
    from scipy.linalg import block_diag

    p = len(blocks)
    states, B_cols, C_rows = [], [], []
    D = np.zeros((p, m))
    for i, row in enumerate(blocks):
        for j, block in enumerate(row):
            if block is None:
                continue
            a, b, c, d = (np.atleast_2d(np.asarray(M, float)) for M in block)
            D[i, j] = d[0, 0] if d.size else 0.0
            if a.size:
                states.append(a)
                Bj = np.zeros((a.shape[0], m))
                Bj[:, j] = b[:, 0]
                B_cols.append(Bj)
                Ci = np.zeros((p, a.shape[0]))
                Ci[i] = c[0]
                C_rows.append(Ci)
    if not states:
        return np.zeros((0, 0)), np.zeros((0, m)), np.zeros((p, 0)), D
    return block_diag(*states), np.vstack(B_cols), np.hstack(C_rows), D


def controllable_basis(A, B, tol):
    """Orthonormal basis (columns) of the controllable subspace of (A, B)."""
    n = A.shape[0]
    U, s, _ = np.linalg.svd(B, full_matrices=False)
    basis = U[:, s > tol]
    newest = basis
    while newest.shape[1] and basis.shape[1] < n:
        W = A @ newest
        for _ in range(2):  # Gram-Schmidt twice: orthogonal to working precision
            W = W - basis @ (basis.T @ W)
        U, s, _ = np.linalg.svd(W, full_matrices=False)
        newest = U[:, s > tol]
        basis = np.hstack([basis, newest])
    return basis


def minimal(A, B, C, D):
    """The controllable and observable part of (A, B, C, D), in orthonormal coordinates."""
    A, B, C, D = (np.atleast_2d(np.asarray(M, float)) for M in (A, B, C, D))
    scale = max(np.linalg.norm(A), np.linalg.norm(B), np.linalg.norm(C), 1e-300)
    tol = RANK_TOL * scale
    T = controllable_basis(A, B, tol)
    A, B, C = T.T @ A @ T, T.T @ B, C @ T
    T = controllable_basis(A.T, C.T, tol)  # observability, by duality
    return T.T @ A @ T, T.T @ B, C @ T, D


def minimal_realisation(num, den):
    """Minimal ``(A, B, C, D)`` of a p x m transfer matrix (see the module docstring)."""
    return minimal(*stacked_realisation(num, den))
