"""The pole region Re s <= -alpha, damping >= zeta, |s| <= radius: membership in float64
(relative tolerance) and in 40 digits, and the region contracted by a margin.

Shared by the LMI region placement (:mod:`.placement`) and the minimum-norm search
(:mod:`.min_norm_placement`).
"""

import numpy as np


def in_region(poles, alpha=None, zeta=None, radius=None, tol=1e-9):
    """Which poles satisfy ``Re s <= -alpha``, ``damping >= zeta``, ``|s| <= radius``.

    ``tol`` is relative to ``max(1, |s|)``; returns an array of bool.
    """
    s = np.asarray(poles, dtype=complex)
    scale = tol * np.maximum(1.0, np.abs(s))
    ok = np.ones(s.shape, dtype=bool)
    if alpha is not None:
        ok &= s.real <= -alpha + scale
    if radius is not None:
        ok &= np.abs(s) <= radius + scale
    if zeta is not None:
        ok &= -s.real >= zeta * np.abs(s) - scale
    return ok


def in_region_all(poles, region, tol=0.0):
    """Every pole inside ``region = (alpha, zeta, radius)`` (relative ``tol``)."""
    return bool(in_region(poles, *region, tol=tol).all())


def contracted_region(alpha, zeta, radius, margin):
    """The region shrunk by a relative ``margin`` on each of its three sides.

    ``alpha' = alpha + margin * max(alpha, 1)``, ``zeta' = zeta + margin (1 - zeta)``,
    ``radius' = radius (1 - margin)``.
    """
    return (alpha + margin * max(alpha, 1.0), zeta + margin * (1.0 - zeta),
            radius * (1.0 - margin))


def poles_inside(A, B, G, region):
    """40-digit poles of ``A - BG`` and whether all are strictly inside the region.

    Strictly, and in 40 digits: Re s < -alpha, -Re s > zeta |s|, |s| < radius for
    each root of the 40-digit characteristic polynomial. Their float64 values
    cannot decide it: a double pole 1e-25 inside Re s = -alpha rounds onto the
    boundary, and one exactly on it passed a float64 test with tol 0. (The
    kind checks the same by the region conditions, another route.)
    """
    import mpmath

    from ..analysis.extended import DIGITS, feedback_coefficients, polynomial_roots

    alpha, zeta, radius = region
    with mpmath.workdps(DIGITS):
        roots = polynomial_roots(feedback_coefficients(A, B, G))
        inside = all((alpha is None or mpmath.re(z) < -alpha)
                     and (radius is None or abs(z) < radius)
                     and (zeta is None or -mpmath.re(z) > zeta * abs(z)) for z in roots)
    return np.array([complex(z) for z in roots]), bool(inside)
