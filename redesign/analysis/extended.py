"""Closed loops in extended precision (mpmath, with Arb for roots and matrix exponentials):
the check of numbers as exported.

Near an m-fold root a relative change e of the coefficients moves the roots
by about e**(1/m), so float64 arithmetic (e ~ 1e-16) cannot tell the spectral
radius of a loop at a quadruple root better than ~1e-4. These functions
rebuild the loop from float64 gains and model data with every operation in
``digits`` decimal digits, so that the radius they return is the radius of
exactly those numbers.
"""

import numpy as np

#: Digits of the extended-precision rebuild (enough for a quadruple root of float64 data).
DIGITS = 40


def _mp():
    import mpmath

    return mpmath


def characteristic_coefficients(A):
    """Coefficients of ``|zI - A|``, highest power first, by Faddeev-LeVerrier.

    Only sums and products: ``A`` is a list of rows of any numbers (floats,
    mpmath numbers, CasADi symbols), and so are the coefficients. With mpmath numbers
    each sum of products is one ``mpmath.fdot`` (rounded once, at the working
    precision), several times faster than the products and sums one at a time.
    """
    n = len(A)
    mp = _mp()
    if any(isinstance(v, (mp.mpf, mp.mpc)) for row in A for v in row):
        dot, total = mp.fdot, mp.fsum
    else:
        def dot(row, column):
            return sum(a * b for a, b in zip(row, column))
        total = sum
    coeffs = [1.0]
    columns = [[0.0] * n for _ in range(n)]  # M_{k-1}, column by column
    for k in range(1, n + 1):
        # M_k = A M_{k-1} + c_{k-1} I;  c_k = -trace(A M_k) / k
        M = [[dot(A[i], columns[j]) + (coeffs[-1] if i == j else 0.0) for j in range(n)]
             for i in range(n)]
        columns = [list(column) for column in zip(*M)]
        coeffs.append(-total(dot(A[i], columns[i]) for i in range(n)) / k)
    return coeffs


def polynomial_roots(coeffs, digits=DIGITS):
    """Roots of a polynomial, each to ``digits`` digits.

    The roots are isolated in ball arithmetic (python-flint's
    ``acb_poly.roots``, Arb): every returned root is the centre of a ball
    proven to hold exactly one root, refined to radius 10^-digits (relative
    to the largest root). Exact zero roots (trailing zero coefficients) are
    taken out first. Arb cannot isolate an exact multiple root; there
    (structural repeats only: coefficients rounded from float64 data split a
    cluster) mpmath's Durand-Kerner iteration (``mpmath.polyroots``) is used.

    Parameters
    ----------
    coeffs : sequence
        Coefficients, highest power first (floats or mpmath numbers).

    Returns
    -------
    list of mpmath.mpc
    """
    mp = _mp()
    with mp.workdps(digits):
        values = [c if isinstance(c, (mp.mpf, mp.mpc)) else mp.mpf(c) for c in coeffs]
        zeros = 0
        while len(values) > 1 and values[-1] == 0:
            values.pop()
            zeros += 1
        roots = _isolated_roots(values, digits) if len(values) > 1 else []
        if roots is None:
            try:  # mpmath >= 1.4 takes the coefficients lowest power first (asc=True)
                roots = list(mp.polyroots(values[::-1], maxsteps=400, extraprec=4 * digits,
                                          asc=True))
            except TypeError:
                roots = list(mp.polyroots(values, maxsteps=400, extraprec=4 * digits))
        return roots + [mp.mpc(0)] * zeros


def _ball(x):
    """An mpmath real as an Arb ball of radius 0, exactly (an mpf is a binary fraction;
    its ``man_exp`` drops the sign)."""
    import flint

    man, exp = x.man_exp
    return flint.arb(flint.arf((-man if x < 0 else man, exp))) if x else flint.arb(0)


def _centre(x):
    """The centre of an Arb ball as an mpmath real (exact, then rounded to mpmath's
    working precision)."""
    mp = _mp()
    mid = x.mid()
    return mp.mpf(tuple(int(v) for v in mid.man_exp())) if mid != 0 else mp.mpf(0)


def expm(M):
    """Matrix exponential at mpmath's working precision, computed by Arb.

    Parameters
    ----------
    M : sequence of sequences
        A square matrix as rows of mpmath reals or floats (converted exactly).

    Returns
    -------
    list of lists of mpmath.mpf
        ``e^M``, each entry the centre of Arb's enclosing ball (computed with
        16 guard bits) rounded to the working precision. On the LST's ZOH blocks
        at 70 digits it equals ``mpmath.expm`` entry for entry, 30 times faster.
    """
    import flint

    mp = _mp()
    n = len(M)
    with flint.ctx.workprec(mp.mp.prec + 16):
        E = flint.arb_mat([[_ball(v if isinstance(v, mp.mpf) else mp.mpf(v)) for v in row]
                           for row in M]).exp()
    return [[_centre(E[i, j]) for j in range(n)] for i in range(n)]


def _isolated_roots(values, digits):
    """Roots of the polynomial ``values`` (highest power first, mpmath numbers, no zero
    root) isolated and refined by Arb; None where isolation fails (a multiple root)."""
    import flint

    mp = _mp()
    bits = int(digits * 3.33) + 16
    with flint.ctx.workprec(bits):
        poly = flint.acb_poly([flint.acb(_ball(mp.re(v)), _ball(mp.im(v)))
                               for v in values[::-1]])
        # no root exceeds the Cauchy bound 1 + max |c_k / c_n|; refine to digits relative to it
        bound = 1 + max(abs(v / values[0]) for v in values[1:])
        try:
            balls = poly.roots(tol=float(bound) * 10.0 ** -digits, maxprec=16 * bits)
        except ValueError:
            return None
    real = all(mp.im(v) == 0 for v in values)
    # a real polynomial's root whose ball reaches the real axis is real to the digits
    # asked (as mpmath.polyroots' clean-up): its imaginary part is set to 0
    return [mp.mpc(_centre(b.real), 0 if real and b.imag.contains(0) else _centre(b.imag))
            for b in balls]


def polynomial_radius(coeffs, digits=DIGITS):
    """Largest root modulus of a polynomial, its roots found in ``digits`` digits.

    Parameters
    ----------
    coeffs : sequence
        Coefficients, highest power first (floats or mpmath numbers).

    Returns
    -------
    mpmath.mpf
    """
    mp = _mp()
    with mp.workdps(digits):
        return max(abs(z) for z in polynomial_roots(coeffs, digits))


def feedback_coefficients(A, B, G, digits=DIGITS):
    """Coefficients of ``|sI - A + BG|`` from float64 data, in ``digits`` digits.

    The float64 entries are taken exactly (as Arb balls of radius 0); A - BG and
    its characteristic polynomial are computed in ball arithmetic (python-flint's
    ``arb_mat.charpoly``) with ``digits`` decimal digits and 16 guard bits, and
    the balls' centres returned. O(n^3) in C: a 30-state loop in 7 ms, a
    200-state one in about 7 s.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    G : array_like, shape (m, n)
        State feedback ``u = -G x``, taken exactly as the float64 numbers given.

    Returns
    -------
    list of mpmath.mpf
        Highest power first.
    """
    import flint

    mp = _mp()
    A = np.atleast_2d(np.asarray(A, float))
    B = np.asarray(B, float).reshape(A.shape[0], -1)
    G = np.asarray(G, float).reshape(B.shape[1], A.shape[0])

    def ball_matrix(M):
        return flint.arb_mat([[flint.arb(float(v)) for v in row] for row in M])

    with flint.ctx.workprec(int(digits * 3.33) + 16):
        poly = (ball_matrix(A) - ball_matrix(B) * ball_matrix(G)).charpoly()
    with mp.workdps(digits):
        return [+_centre(c) for c in poly.coeffs()[::-1]]


def feedback_poles(A, B, G, digits=DIGITS):
    """Roots of ``|sI - A + BG|`` (:func:`feedback_coefficients`) in ``digits`` digits."""
    return polynomial_roots(feedback_coefficients(A, B, G, digits), digits)


def zoh(A, B, T, digits=DIGITS):
    """phi = e^{AT} and theta = int_0^T e^{As} ds B in ``digits`` digits (mpmath matrices).

    The Van Loan block exponential of :func:`redesign.analysis.delay.zoh_delayed_terms`
    (no delay) on the float64 data taken exactly, exponentiated by Arb (:func:`expm`).
    """
    from .delay import zoh_delayed_terms

    mp = _mp()
    A = np.atleast_2d(np.asarray(A, float))
    B = np.asarray(B, float).reshape(A.shape[0], -1)
    with mp.workdps(digits):
        return zoh_delayed_terms([[mp.mpf(v) for v in row] for row in A],
                                 [[mp.mpf(v) for v in row] for row in B], T, 0.0, expm,
                                 mp.mpf)


def sampled_loop_radius(A, B, T, G, digits=DIGITS):
    """Spectral radius of ``phi(T) - theta(T) G`` with every step in ``digits`` digits.

    Parameters
    ----------
    A, B : array_like
        Continuous plant (float64, as the model gives it).
    T : float
        Sampling period, s.
    G : array_like, shape (m, n)
        Digital state-feedback gain, exactly as exported.

    Returns
    -------
    float
    """
    return sampled_loop_radii(A, B, T, [G], digits)[0]


def sampled_loop_radii(A, B, T, gains, digits=DIGITS):
    """:func:`sampled_loop_radius` of several gains (one 40-digit ZOH for all)."""
    mp = _mp()
    with mp.workdps(digits):
        phi, theta = zoh(A, B, T, digits)
        return loop_radii(phi, theta, gains, digits)


def loop_radii(phi, theta, gains, digits=DIGITS):
    """Spectral radii of ``phi - theta G`` for float64 gains G, in ``digits`` digits.

    ``phi`` (n x n) and ``theta`` (n x m) are lists of rows of mpmath numbers,
    as :func:`zoh` returns them.
    """
    mp = _mp()
    out = []
    with mp.workdps(digits):
        n = len(phi)
        for G in gains:
            G = np.atleast_2d(np.asarray(G, float))
            F = [[phi[i][j] - sum(theta[i][k] * mp.mpf(G[k, j]) for k in range(G.shape[0]))
                  for j in range(n)] for i in range(n)]
            out.append(float(polynomial_radius(characteristic_coefficients(F), digits)))
    return out


def float64_neighbours(G, count=6, seed=0):
    """``count`` gains one rounding step (2.2e-16 relative) from ``G``, in random directions.

    The spread of the radius over them is the resolution of the radius of any
    float64 gains near ``G``: nothing stored in float64 can do better.
    """
    G = np.asarray(G, float)
    signs = np.random.default_rng(seed).choice([-1.0, 1.0], size=(count,) + G.shape)
    return G[None] * (1.0 + 2.2e-16 * signs)
