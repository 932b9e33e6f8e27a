"""Root loci of one-parameter polynomial families and their stable intervals.

For a family ``p(z; k) = a(z) + k b(z)`` (coefficients affine in a real gain
``k``) the gains where a root crosses the unit circle are found exactly:

* at ``z = +1`` or ``z = -1``: ``k = -a(z)/b(z)``;
* at ``z = exp(j w)``, ``0 < w < pi``: ``k`` real requires
  ``Im[a(e^{jw}) conj(b(e^{jw}))] = sum_m s_m sin(m w) = 0``. With
  ``sin(m w) = sin(w) U_{m-1}(cos w)`` (Chebyshev polynomials of the second
  kind) this is a polynomial equation in ``x = cos w`` whose roots in
  ``(-1, 1)`` give the crossing frequencies, and ``k = -a(z)/b(z)``.

Between consecutive crossings the number of roots outside the circle is
constant, so one Jury test per segment classifies it: the stable intervals
come out exact to root-finding precision rather than to a grid step.
"""

import numpy as np
from numpy.polynomial import polynomial as P

from ..errors import DimensionError, ParameterError
from .stability import is_schur_stable


def _chebyshev_u_power(m):
    """Power-series coefficients (ascending) of U_m(x)."""
    u_prev, u = np.array([1.0]), np.array([0.0, 2.0])
    if m == 0:
        return u_prev
    for _ in range(m - 1):
        u_prev, u = u, P.polysub(P.polymulx(2.0 * u), u_prev)
    return u


def affine_family(coefficient_function, k0=0.0, k1=1.0):
    """Split ``coefficient_function(k)`` into ``a + k b``, checking it is affine.

    Parameters
    ----------
    coefficient_function : callable
        Maps a gain ``k`` (float) to coefficients (highest power first).

    Returns
    -------
    a, b : ndarray
        Coefficients of ``p(z; k) = a(z) + k b(z)``.

    Raises
    ------
    ParameterError
        If the coefficients are not affine in ``k`` (checked at a third point
        to 1e-9 relative accuracy).
    """
    c0 = np.asarray(coefficient_function(k0), dtype=float)
    c1 = np.asarray(coefficient_function(k1), dtype=float)
    b = (c1 - c0) / (k1 - k0)
    a = c0 - k0 * b
    k2 = 0.5 * (k0 + k1) + 1.7
    c2 = np.asarray(coefficient_function(k2), dtype=float)
    if not np.allclose(c2, a + k2 * b, rtol=1e-9, atol=1e-12):
        raise ParameterError("the characteristic polynomial is not affine in this parameter")
    return a, b


def unit_circle_crossings(a, b, tol=1e-9):
    """Gains ``k`` at which ``a(z) + k b(z)`` has a root on ``|z| = 1``.

    Parameters
    ----------
    a, b : array_like, shape (n+1,)
        Coefficients, highest power first (``b`` is the gain direction).
    tol : float
        Relative tolerance for accepting a numerically real ``k`` or a
        ``cos w`` inside ``[-1, 1]``.

    Returns
    -------
    list of dict
        Sorted by ``k``; each ``{"k", "z" (complex root on the circle),
        "omega" (rad/sample)}``. Gains where the leading coefficient vanishes
        (a root through infinity) are included with ``z = inf``.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.shape != b.shape or a.ndim != 1:
        raise DimensionError(f"a and b must be 1-D of one length; got {a.shape}, {b.shape}")
    n = a.size - 1
    found = []

    def add(z):
        bz = np.polyval(b, z)
        if abs(bz) <= tol * max(1.0, np.abs(b).max()):
            return
        k = -np.polyval(a, z) / bz
        if abs(k.imag) <= 1e-6 * max(1.0, abs(k.real)):
            found.append({"k": float(k.real), "z": complex(z), "omega": float(np.angle(z))})

    add(1.0 + 0j)
    add(-1.0 + 0j)
    # s_m = sum over (i, l) with l - i = m of a_i b_l; Im = sum_{m>0} (s_m - s_-m) sin(m w)
    s = np.correlate(b, a, mode="full")  # index m + n  <->  lag m = l - i
    poly_x = np.zeros(1)
    for m in range(1, n + 1):
        weight = s[n + m] - s[n - m]
        if weight != 0.0:
            poly_x = P.polyadd(poly_x, weight * _chebyshev_u_power(m - 1))
    poly_x = P.polytrim(poly_x, tol * max(1e-300, np.abs(poly_x).max()))
    if poly_x.size > 1:
        for x in P.polyroots(poly_x):
            if abs(x.imag) < 1e-7 and -1.0 < x.real < 1.0:
                x = x.real
                add(complex(x, np.sqrt(max(0.0, 1.0 - x * x))))
    if b[0] != 0.0:
        found.append({"k": float(-a[0] / b[0]), "z": complex(np.inf), "omega": float("nan")})
    found.sort(key=lambda c: c["k"])
    return found


def stable_intervals(a, b, lower, upper):
    """Exact intervals of ``k`` in ``[lower, upper]`` with ``a + k b`` Schur stable.

    Parameters
    ----------
    a, b : array_like, shape (n+1,)
    lower, upper : float
        Range of the gain searched.

    Returns
    -------
    list of (float, float)
        Disjoint open intervals (endpoints are unit-circle crossings, or the
        range ends when the family is stable there), in increasing order.
    """
    if not lower < upper:
        raise ParameterError(f"need lower < upper; got [{lower}, {upper}]")
    cuts = [c["k"] for c in unit_circle_crossings(a, b) if lower < c["k"] < upper]
    edges = [lower] + sorted(set(cuts)) + [upper]
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    mids = np.array([0.5 * (lo + hi) for lo, hi in zip(edges[:-1], edges[1:])])
    stable = is_schur_stable(a[None, :] + mids[:, None] * b[None, :])
    intervals = []
    for (lo, hi), ok in zip(zip(edges[:-1], edges[1:]), stable):
        if not ok:
            continue
        if intervals and intervals[-1][1] == lo:
            intervals[-1] = (intervals[-1][0], hi)
        else:
            intervals.append((lo, hi))
    return intervals
