"""Compiled Schur-Cohn kernels: stability verdicts and radius bisection of stacked polynomials.

The arithmetic is that of :func:`redesign.analysis.stability.jury_conditions`
(the reflection coefficients ``k_m = p_m(0) / lead(p_m)`` and the reduction
``p_{m-1, i} = p_i - k_m p_{m-i}``), kept as verdicts only: a polynomial is
Schur stable iff every ``k_m**2 < 1``. The polynomials are worked through
:data:`LANES` at a time, one coefficient per row of a small block, so that
every inner loop runs over independent polynomials and compiles to vector
instructions; the operations and their order are those of a numpy recursion
over stacked rows, without fused multiply-adds, so the verdicts are the same
bit for bit.

Compiled by numba for their one signature (C-contiguous float64 arrays) when
this module is imported, and cached on disk (:mod:`redesign.analysis.compiled`):
an installation compiles them once (about 1 s). Import this module
only where a kernel is called: importing numba and loading the kernels cost
about 0.5 s (:func:`redesign.analysis.stability.is_schur_stable` decides when
that pays).
"""

import numpy as np

from .compiled import compiled

#: Polynomials reduced side by side (one coefficient row of 32 doubles is four
#: 512-bit vector registers). Measured on 20 001 quartics x 24 bisection steps:
#: 8 and 16 lanes take twice as long, 64 the same.
LANES = 32


@compiled()
def _reduce(b, good, k):
    """Schur-Cohn reduction of the ``LANES`` polynomials in ``b`` (rows: coefficients).

    ``b`` is overwritten; ``good[l]`` becomes True iff polynomial ``l`` is
    Schur stable. A NaN, or a zero leading coefficient, compares False: unstable.
    """
    n1 = b.shape[0]
    for lane in range(LANES):
        good[lane] = True
    for m in range(n1 - 1, 0, -1):
        for lane in range(LANES):
            k[lane] = b[m, lane] / b[0, lane]
            good[lane] &= k[lane] * k[lane] < 1.0
        if m == 1:
            break
        for lane in range(LANES):
            b[0, lane] -= k[lane] * b[m, lane]
        for i in range(1, m // 2 + 1):
            j = m - i
            if i < j:
                for lane in range(LANES):
                    t = k[lane] * b[j, lane]
                    b[j, lane] -= k[lane] * b[i, lane]
                    b[i, lane] -= t
            else:
                for lane in range(LANES):
                    b[i, lane] -= k[lane] * b[j, lane]


@compiled()
def _load(coeffs, start, a):
    """Copy polynomials ``start ...`` of ``coeffs`` (N, n+1) into the columns of ``a``;
    columns past the end repeat polynomial ``start`` (their verdicts are not used)."""
    N, n1 = coeffs.shape
    for lane in range(LANES):
        row = start + lane if start + lane < N else start
        for i in range(n1):
            a[i, lane] = coeffs[row, i]


@compiled("void(float64[:, ::1], boolean[::1])")
def schur_verdicts(coeffs, out):
    """``out[j]`` = every root of polynomial ``j`` of ``coeffs`` (N, n+1) has modulus < 1."""
    N, n1 = coeffs.shape
    b = np.empty((n1, LANES))
    good = np.empty(LANES, np.bool_)
    k = np.empty(LANES)
    for start in range(0, N, LANES):
        _load(coeffs, start, b)
        _reduce(b, good, k)
        for lane in range(min(LANES, N - start)):
            out[start + lane] = good[lane]


@compiled("void(float64[:, ::1], float64[::1], float64[::1], int64)")
def bisect_radii(coeffs, lower, upper, steps):
    """Brackets ``[lower[j], upper[j]]`` of the largest root modulus of every polynomial.

    Each starts as ``[0, 1 + max_i |a_i / a_0|]`` (Cauchy's bound) and is halved
    ``steps`` times: a step tests ``p(mid z)``, the coefficients ``a_i mid**-i``
    formed by running products of ``1 / mid``; Schur stable means every root is
    below ``mid`` (``upper = mid``), else ``lower = mid``. A polynomial whose
    bound is not finite (a NaN or infinite coefficient, a zero leading one) gets
    NaN for both.
    """
    N, n1 = coeffs.shape
    a, b = np.empty((n1, LANES)), np.empty((n1, LANES))
    lo, hi = np.empty(LANES), np.empty(LANES)
    mid, inv, factor, k = np.empty(LANES), np.empty(LANES), np.empty(LANES), np.empty(LANES)
    good, finite = np.empty(LANES, np.bool_), np.empty(LANES, np.bool_)
    for start in range(0, N, LANES):
        _load(coeffs, start, a)
        for lane in range(LANES):
            bound, finite[lane] = 0.0, True
            for i in range(1, n1):
                ratio = abs(a[i, lane] / a[0, lane])
                if not np.isfinite(ratio):
                    finite[lane] = False
                elif ratio > bound:
                    bound = ratio
            lo[lane], hi[lane] = 0.0, (1.0 + bound if finite[lane] else 1.0)
        for _ in range(steps):
            for lane in range(LANES):
                mid[lane] = 0.5 * (lo[lane] + hi[lane])
                inv[lane] = 1.0 / max(mid[lane], 1e-300)
                factor[lane] = inv[lane]
                b[0, lane] = a[0, lane]
            for i in range(1, n1):
                for lane in range(LANES):
                    b[i, lane] = a[i, lane] * factor[lane]
                    factor[lane] *= inv[lane]
            _reduce(b, good, k)
            for lane in range(LANES):
                if good[lane]:
                    hi[lane] = mid[lane]
                else:
                    lo[lane] = mid[lane]
        for lane in range(min(LANES, N - start)):
            if finite[lane]:
                lower[start + lane], upper[start + lane] = lo[lane], hi[lane]
            else:
                lower[start + lane] = upper[start + lane] = np.nan
