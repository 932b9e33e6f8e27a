"""Stability tests on real polynomial coefficients (discrete time).

Three independent routes, used to check one another:

* :func:`jury_conditions` / :func:`is_schur_stable` -- the Schur-Cohn-Jury
  reduction (reflection coefficients), vectorised over stacked polynomials.
  Used for fast classification of large sweeps.
* :func:`schur_margin_conditions` -- the bilinear map ``z = (1 + w)/(1 - w)``
  followed by the Lienard-Chipart conditions on the resulting Hurwitz
  problem. Every condition is a polynomial in the coefficients (no divisions),
  so it serves as a smooth constraint set in an NLP, and each boundary has a
  meaning: a root at ``z = -1``, a root at ``z = +1``, or a complex pair on
  the circle.
* :func:`spectral_radius` -- eigenvalues of stacked companion matrices.

All coefficient arrays are ordered highest power first, as :func:`numpy.roots`.

References
----------
E. I. Jury, *Theory and Application of the z-Transform Method*, Wiley, 1964.
A. Lienard and M. H. Chipart, "Sur le signe de la partie reelle des racines
d'une equation algebrique", J. Math. Pures Appl. 10 (1914) 291-346.
"""

from functools import lru_cache
from math import comb

import numpy as np

from ..errors import DimensionError


def _as_coefficients(coeffs):
    coeffs = np.asarray(coeffs, dtype=float)
    if coeffs.ndim < 1 or coeffs.shape[-1] < 2:
        raise DimensionError(f"coefficients need shape (..., n+1) with n >= 1; got {coeffs.shape}")
    return coeffs


def jury_conditions(coeffs):
    """Schur-Cohn-Jury inequality values; all positive iff Schur stable.

    Parameters
    ----------
    coeffs : array_like, shape (..., n+1)
        Real polynomial coefficients, highest power first; leading coefficient
        non-zero.

    Returns
    -------
    ndarray, shape (..., n)
        ``v_m = 1 - k_m**2`` for the reflection coefficients ``k_n, ..., k_1``
        of the Schur-Cohn reduction ``p_{m-1}(z) = (p_m(z) - k_m p_m*(z))/z``,
        ``k_m = p_m(0)/lead(p_m)``. The polynomial has every root strictly
        inside the unit circle iff every ``v_m > 0``. Once a ``v_m <= 0``
        the later values are meaningless and set to ``-inf``.

    Notes
    -----
    A polynomial is Schur stable iff ``|k_n| < 1`` and ``p_{n-1}`` is Schur
    stable (Schur-Cohn theorem); applying it ``n`` times gives the ``n``
    conditions. Cost: ``O(n**2)`` array operations, no root finding.

    Examples
    --------
    >>> jury_conditions([1.0, -0.5]).tolist()
    [0.75]
    """
    c = _as_coefficients(coeffs)
    n = c.shape[-1] - 1
    lead = c[..., :1]
    with np.errstate(divide="ignore", invalid="ignore"):
        c = c / np.where(lead == 0.0, np.nan, lead)
    values = np.empty(c.shape[:-1] + (n,))
    failed = np.zeros(c.shape[:-1], dtype=bool)
    for i, m in enumerate(range(n, 0, -1)):
        with np.errstate(divide="ignore", invalid="ignore"):  # failed rows give inf/NaN
            k = c[..., m:m + 1] / c[..., :1]
        v = np.where(failed, -np.inf, 1.0 - k[..., 0] ** 2)
        values[..., i] = v
        failed |= ~(v > 0.0)  # NaN (zero leading coefficient) counts as failure
        c = c[..., :m] - k * c[..., m:0:-1]
    return values


#: Polynomials per block of the numpy classification: 16384 x 8 bytes per coefficient
#: row keeps a block's working rows in the L2 cache (measured best of 4096 ... 32768).
SCHUR_BLOCK = 1 << 14
#: Polynomial-tests (polynomials x Schur tests) a process does in numpy before it loads
#: the compiled kernel: about 0.5 s of numpy work, what importing numba and loading the
#: kernel cost, so that a one-off solve never pays more than twice the cheaper route.
KERNEL_AFTER = 2e7
_route = {"numpy_work": 0.0, "compiled": False}


def use_compiled_kernel():
    """Send this process's later Schur tests to the compiled kernel at once.

    For processes that will classify many grids (a sweep's workers): they
    would reach :data:`KERNEL_AFTER` within their first points anyway.
    """
    _route["compiled"] = True


def _kernel_serves(work):
    """Whether a call of ``work`` polynomial-tests goes to the compiled kernel
    (:mod:`redesign.analysis.schur_kernel`) rather than the numpy recursion;
    the two give bitwise the same verdicts and brackets."""
    if not _route["compiled"]:
        _route["numpy_work"] += work
        _route["compiled"] = _route["numpy_work"] > KERNEL_AFTER
    return _route["compiled"]


class _SchurBlocks:
    """Work arrays of the blocked numpy Schur-Cohn reduction, reused block after block."""

    def __init__(self, n1, size):
        self.rows = np.empty((n1, size))
        self.k, self.t, self.u = np.empty(size), np.empty(size), np.empty(size)
        self.ok, self.test = np.empty(size, bool), np.empty(size, bool)

    def reduce(self, L):
        """Verdicts of the ``L`` polynomials in ``rows[:, :L]`` (overwritten): a view."""
        n1 = self.rows.shape[0]
        b, kk, tt, uu = self.rows[:, :L], self.k[:L], self.t[:L], self.u[:L]
        good, tm = self.ok[:L], self.test[:L]
        good[...] = True
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            for m in range(n1 - 1, 0, -1):
                np.divide(b[m], b[0], out=kk)           # k_m = p_m(0) / lead(p_m)
                np.multiply(kk, kk, out=tt)
                np.less(tt, 1.0, out=tm)                # NaN compares False: unstable
                good &= tm
                if m == 1:
                    break
                # p_{m-1, i} = p_i - k p_{m-i}, i = 0 ... m-1, pairs (i, m-i) at once
                np.multiply(kk, b[m], out=tt)
                b[0] -= tt
                for i in range(1, m // 2 + 1):
                    j = m - i
                    np.multiply(kk, b[j], out=tt)
                    if i < j:
                        np.multiply(kk, b[i], out=uu)
                        b[j] -= uu
                    b[i] -= tt
        return good


def _verdicts_numpy(flat, out):
    """Schur verdicts of the rows of ``flat`` (N, n+1) into ``out``, in numpy blocks."""
    size = min(SCHUR_BLOCK, max(flat.shape[0], 1))
    work = _SchurBlocks(flat.shape[1], size)
    for start in range(0, flat.shape[0], size):
        stop = min(start + size, flat.shape[0])
        work.rows[:, :stop - start] = flat[start:stop].T  # the only copy of the block
        out[start:stop] = work.reduce(stop - start)


def _brackets_numpy(c, lower, upper, steps):
    """:func:`radius_brackets` of the rows of ``c`` into ``lower``, ``upper``, in numpy."""
    N, n1 = c.shape
    with np.errstate(divide="ignore", invalid="ignore"):
        upper[...] = 1.0 + np.max(np.abs(c[:, 1:] / c[:, :1]), axis=-1)
    bad = ~np.isfinite(upper)
    upper[bad] = 1.0
    lower[...] = 0.0
    rows = np.ascontiguousarray(c.T)  # one coefficient per row, as the blocks hold them
    size = min(SCHUR_BLOCK, max(N, 1))
    work = _SchurBlocks(n1, size)
    inv, factor, inside = np.empty(size), np.empty(size), np.empty(N, bool)
    for _ in range(steps):
        mid = 0.5 * (lower + upper)
        for start in range(0, N, size):
            stop = min(start + size, N)
            L = stop - start
            # a_i / mid^i by running products of 1/mid (a power per entry cost
            # twice the Schur test itself)
            iv, f = inv[:L], factor[:L]
            np.divide(1.0, np.maximum(mid[start:stop], 1e-300), out=iv)
            f[...] = iv
            work.rows[0, :L] = rows[0, start:stop]
            for i in range(1, n1):
                np.multiply(rows[i, start:stop], f, out=work.rows[i, :L])
                f *= iv
            inside[start:stop] = work.reduce(L)
        np.copyto(upper, mid, where=inside)
        np.copyto(lower, mid, where=~inside)
    lower[bad] = upper[bad] = np.nan


def is_schur_stable(coeffs):
    """True where every root lies strictly inside the unit circle.

    The Schur-Cohn reduction of :func:`jury_conditions`, stopped at the
    verdict (only whether every ``|k_m| < 1``, no values kept): in numpy, in
    blocks of :data:`SCHUR_BLOCK` polynomials held one coefficient per row and
    updated in place, or, once the process has done :data:`KERNEL_AFTER`
    polynomial-tests, by the compiled kernel
    (:func:`redesign.analysis.schur_kernel.schur_verdicts`), bitwise the same.

    Parameters
    ----------
    coeffs : array_like, shape (..., n+1)
        Highest power first; a zero leading coefficient or a NaN gives False.

    Returns
    -------
    ndarray of bool, shape (...)
    """
    c = _as_coefficients(coeffs)
    flat = np.ascontiguousarray(c.reshape(-1, c.shape[-1]))
    out = np.empty(flat.shape[0], bool)
    if _kernel_serves(flat.shape[0]):
        from .schur_kernel import schur_verdicts

        schur_verdicts(flat, out)
    else:
        _verdicts_numpy(flat, out)
    return out.reshape(c.shape[:-1])


def radius_brackets(coeffs, steps=24):
    """Brackets ``[lower, upper]`` of the largest root modulus, by bisection on Schur tests.

    ``p(r z)`` (coefficients ``a_i r^-i`` after division by ``r^n``) is Schur
    stable iff every root has modulus below ``r``, so each step is one
    Schur-Cohn classification of the whole stack (as :func:`is_schur_stable`,
    numpy or compiled: :func:`redesign.analysis.schur_kernel.bisect_radii`).
    Starts from ``[0, 1 + max |a_i / a_0|]`` (Cauchy's bound); after ``steps``
    halvings the width is that bound times ``2**-steps``. Where the leading
    root is m-fold the Schur-Cohn reduction cancels digits: its verdict, and
    so the bracket, is right only to about ``eps**(1/(m+1))`` relative (6e-6
    for a double root), as eigenvalues are to ``eps**(1/m)``.

    Parameters
    ----------
    coeffs : array_like, shape (N, n+1)
    steps : int

    Returns
    -------
    lower, upper : ndarray, shape (N,)
        NaN rows (non-finite coefficients or a zero leading one) give NaN.
    """
    c = _as_coefficients(coeffs)
    c = np.ascontiguousarray(c.reshape(-1, c.shape[-1]))
    lower, upper = np.empty(len(c)), np.empty(len(c))
    if _kernel_serves(len(c) * int(steps)):
        from .schur_kernel import bisect_radii

        bisect_radii(c, lower, upper, int(steps))
    else:
        _brackets_numpy(c, lower, upper, int(steps))
    return lower, upper


def spectral_radius(coeffs):
    """Largest root modulus of stacked polynomials, by companion eigenvalues.

    Parameters
    ----------
    coeffs : array_like, shape (..., n+1)

    Returns
    -------
    ndarray, shape (...)
    """
    return np.abs(polynomial_roots(coeffs)).max(axis=-1)


def polynomial_roots(coeffs):
    """Roots of stacked polynomials, shape ``(..., n)`` (complex)."""
    c = _as_coefficients(coeffs)
    n = c.shape[-1] - 1
    companion = np.zeros(c.shape[:-1] + (n, n))
    companion[..., 0, :] = -c[..., 1:] / c[..., :1]
    if n > 1:
        companion[..., np.arange(1, n), np.arange(n - 1)] = 1.0
    if companion.size == n * n:  # one polynomial: LAPACK without the stacking machinery
        return eigenvalues(companion.reshape(n, n)).reshape(c.shape[:-1] + (n,))
    return np.linalg.eigvals(companion)


_dgeev = None  # scipy's LAPACK dgeev, imported on first use (scipy loads slowly)


def eigenvalues(M):
    """Eigenvalues of one real square matrix (complex array).

    The routine :func:`numpy.linalg.eigvals` calls (LAPACK ``dgeev``, no
    eigenvectors), called directly: the same values (bitwise, checked on 20 000
    companion matrices of degree 3 to 6) in about 4 us instead of 14 us at
    4 x 4, which matters in local searches that score one matrix at a time.
    Non-finite entries go to numpy, which raises ``LinAlgError``.
    """
    global _dgeev
    if _dgeev is None:
        from scipy.linalg import lapack

        _dgeev = lapack.dgeev
    M = np.asarray(M, float)
    if not np.isfinite(M).all():
        return np.linalg.eigvals(M).astype(complex)
    wr, wi, _, _, info = _dgeev(M, compute_vl=0, compute_vr=0)
    if info != 0:
        raise np.linalg.LinAlgError("eigenvalues did not converge")
    return wr + 1j * wi


@lru_cache(maxsize=None)
def bilinear_matrix(n):
    """Integer matrix ``M`` with ``q = M @ p`` for ``q(w) = (1-w)^n p((1+w)/(1-w))``.

    Parameters
    ----------
    n : int
        Polynomial degree.

    Returns
    -------
    ndarray, shape (n+1, n+1)
        Both ``p`` and ``q`` highest power first. ``p`` is Schur stable iff
        ``q`` is Hurwitz (and has degree ``n``).
    """
    M = np.zeros((n + 1, n + 1))
    for i in range(n + 1):  # p_i multiplies z^(n-i) -> (1+w)^(n-i) (1-w)^i
        plus = [comb(n - i, j) for j in range(n - i + 1)]           # ascending powers
        minus = [comb(i, j) * (-1) ** j for j in range(i + 1)]
        col = np.convolve(plus, minus)                               # ascending in w
        M[:, i] = col[::-1]                                          # highest first
    return M


def _det(rows):
    """Determinant of a square matrix given as nested lists of terms.

    Laplace expansion up to 4 x 4 and for symbols (CasADi); larger numeric
    matrices by elimination (mpmath for extended-precision numbers, numpy for
    floats and stacked arrays).
    """
    if len(rows) > 4:
        numeric = _numeric_det(rows)
        if numeric is not None:
            return numeric
    return _laplace(rows)


def _laplace(rows):
    """Laplace expansion along the first row, recursively, with every minor computed once.

    A minor is fixed by its columns (its rows are always the last ones), so an
    n x n determinant has at most 2^n of them: about n 2^n products instead of
    the n! of the plain recursion. That made the Hurwitz minors of a 5-state
    plant's damping-cone polynomial (9 x 9, symbolic) take 12.6 s to build, and
    their expression graph share nothing. The operations, and so the values, are
    the plain recursion's.
    """
    n = len(rows)
    minors = {}

    def minor(columns):
        r = n - len(columns)
        if len(columns) == 1:
            return rows[r][columns[0]]
        if len(columns) == 2:
            a, b = columns
            return rows[r][a] * rows[r + 1][b] - rows[r][b] * rows[r + 1][a]
        if columns not in minors:
            total = 0.0
            for i, j in enumerate(columns):
                term = rows[r][j] * minor(columns[:i] + columns[i + 1:])
                total = total + term if i % 2 == 0 else total - term
            minors[columns] = total
        return minors[columns]

    return minor(tuple(range(n)))


def _numeric_det(rows):
    """The determinant by elimination, or None for symbolic entries."""
    import mpmath

    entries = [v for row in rows for v in row]
    if any(isinstance(v, mpmath.mpf) for v in entries) and all(
            isinstance(v, (mpmath.mpf, int, float)) for v in entries):
        return mpmath.det(mpmath.matrix(rows))
    if all(isinstance(v, (int, float, np.floating, np.ndarray)) for v in entries):
        stacked = np.stack(np.broadcast_arrays(*[np.asarray(v, float) for v in entries]), -1)
        return np.linalg.det(stacked.reshape(stacked.shape[:-1] + (len(rows), len(rows))))
    return None


def hurwitz_determinant(b, k):
    """k-th leading principal minor of the Hurwitz matrix of ``b``.

    ``b`` is a sequence of coefficient terms (floats, numpy arrays or CasADi
    symbols), highest power first.
    """
    n = len(b) - 1

    def coef(i):
        return b[i] if 0 <= i <= n else 0.0

    rows = [[coef(2 * (r + 1) - (c + 1)) for c in range(k)] for r in range(k)]
    return _det(rows)


def schur_margin_conditions(coeffs, radius=1.0, scale_by_radius=False):
    """Smooth conditions for all roots inside the circle ``|z| < radius``.

    Parameters
    ----------
    coeffs : sequence of terms, length n+1
        Coefficients ``a_0 .. a_n`` of ``p(z)`` (highest power first; floats,
        numpy arrays or CasADi symbols), ``a_0 > 0``.
    radius : term
        Radius ``r > 0`` of the circle (may be a decision variable).
    scale_by_radius : bool
        Use ``p(r z) / r^n`` (coefficients ``a_i / r^i``) instead of ``p(r z)``.
        The signs are the same; the values stay of order one when the roots
        are of order r, however small r is (deadbeat-like optima).

    Returns
    -------
    values : list of terms
        All strictly positive iff every root of ``p`` has modulus ``< r``.
    names : list of str
        What each value's vanishing means, e.g. ``"root at z = -r"``.

    Notes
    -----
    ``p(r z)`` has coefficients ``a_i r^(n-i)``; the bilinear map turns them
    into ``b = M a'`` (:func:`bilinear_matrix`), with ``b_0 = (-1)^n p(-r)``
    and ``b_n = p(r)``. Lienard-Chipart: ``q`` is Hurwitz iff all ``b_i > 0``
    and the Hurwitz determinants ``Delta_{n-1}, Delta_{n-3}, ...`` are
    positive. On the boundary of the stable set exactly the condition of the
    root that reached the circle vanishes: ``b_0`` (real root at ``-r``),
    ``b_n`` (real root at ``+r``) or ``Delta_{n-1}`` (a complex pair).
    """
    n = len(coeffs) - 1
    if scale_by_radius:
        scaled = [coeffs[i] / radius ** i for i in range(n + 1)]
    else:
        scaled = [coeffs[i] * radius ** (n - i) for i in range(n + 1)]
    b = _linear_map(bilinear_matrix(n), scaled)
    values, names = lienard_chipart_conditions(b)
    names[0] = "root at z = -r"
    names[n] = "root at z = +r"
    names = [name.replace("complex pair on the imaginary axis", "complex pair on |z| = r")
             for name in names]
    return values, names


def _linear_map(M, terms):
    """``M @ terms`` for a constant matrix and a list of generic terms."""
    out = []
    for j in range(M.shape[0]):
        term = 0.0
        for i in range(M.shape[1]):
            if M[j, i] != 0.0:
                term = term + float(M[j, i]) * terms[i]
        out.append(term)
    return out


def lienard_chipart_conditions(b):
    """Conditions for ``b_0 s^n + ... + b_n`` to be Hurwitz (``b_0 > 0``).

    Parameters
    ----------
    b : sequence of terms
        Coefficients, highest power first (floats, arrays or CasADi symbols).

    Returns
    -------
    values : list of terms
        All positive iff every root has negative real part: every
        coefficient, and the Hurwitz determinants ``Delta_{n-1},
        Delta_{n-3}, ...`` (Lienard & Chipart 1914).
    names : list of str
        Meaning of each value's vanishing on the stability boundary.
    """
    n = len(b) - 1
    values = list(b)
    names = ["root at infinity (leading coefficient)"]
    names += [f"coefficient b{j}" for j in range(1, n)]
    names.append("root at s = 0")
    for k in range(n - 1, 1, -2):
        values.append(hurwitz_determinant(b, k))
        names.append("complex pair on the imaginary axis" if k == n - 1
                     else f"Hurwitz determinant {k}")
    return values, names


@lru_cache(maxsize=None)
def shift_matrix(n, alpha):
    """Matrix ``S`` with ``S @ p`` the coefficients of ``p(s - alpha)`` (degree n)."""
    S = np.zeros((n + 1, n + 1))
    for i in range(n + 1):          # p_i s^(n-i) -> p_i (s - alpha)^(n-i)
        d = n - i
        for j in range(d + 1):      # coefficient of s^(d-j)
            S[n - d + j, i] = comb(d, j) * (-alpha) ** j
    return S


def region_conditions(coeffs, alpha=None, zeta=None, radius=None):
    """Smooth conditions for every root of a real polynomial to lie in a region.

    The region is ``{Re s < -alpha} ∩ {damping > zeta} ∩ {|s| < radius}``
    (any part may be omitted).

    Parameters
    ----------
    coeffs : sequence of terms, length n+1
        Highest power first, positive leading coefficient.

    Returns
    -------
    values : list of terms
        All positive iff every root is strictly inside the region.
    names : list of str

    Notes
    -----
    * decay: ``p(s - alpha)`` Hurwitz (:func:`shift_matrix`);
    * damping cone of half-angle ``t = arccos(zeta)``: the real polynomial
      ``q(s) = p(s e^{jb}) p(s e^{-jb})``, ``b = pi/2 - t``, is Hurwitz iff
      every root of ``p`` has ``|arg(-s)| < t``; its coefficients are
      ``conv(c_re, c_re) + conv(c_im, c_im)`` with ``c = a_i e^{jb(n-i)}``;
    * disk: :func:`schur_margin_conditions` with ``radius``.
    """
    n = len(coeffs) - 1
    values, names = [], []
    if alpha is not None:
        v, nm = lienard_chipart_conditions(_linear_map(shift_matrix(n, float(alpha)), list(coeffs)))
        values += v
        names += [f"decay alpha: {x}" for x in nm]
    if zeta is not None:
        beta = np.pi / 2 - np.arccos(zeta)
        re = [coeffs[i] * float(np.cos(beta * (n - i))) for i in range(n + 1)]
        im = [coeffs[i] * float(np.sin(beta * (n - i))) for i in range(n + 1)]
        q = []
        for k in range(2 * n + 1):
            term = 0.0
            for i in range(max(0, k - n), min(k, n) + 1):
                term = term + re[i] * re[k - i] + im[i] * im[k - i]
            q.append(term)
        v, nm = lienard_chipart_conditions(q)
        values += v
        names += [f"damping zeta: {x}" for x in nm]
    if radius is not None:
        v, nm = schur_margin_conditions(list(coeffs), radius)
        values += v
        names += [f"radius: {x}" for x in nm]
    return values, names
