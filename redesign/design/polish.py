"""Polish a spectral-radius optimum onto its exact root coalescence, in extended precision.

At a minimum of the spectral radius several roots usually share the largest
modulus r (a triple real root, a real root and a complex pair, ...). IPOPT
stops within its tolerance of that point, and near an m-fold root a change
delta in the parameters moves the roots by delta**(1/m): a 1e-9 error in the
gains splits a triple root by 1e-3 of r. The optimum is therefore refined
by Newton's method (``mpmath.findroot``, 50 digits) on the conditions that
say the active roots coalesce on |z| = r:

* a real root of multiplicity m at z = s r (s = +1 or -1):
  ``p(s r) = p'(s r) = ... = p^(m-1)(s r) = 0``;
* a complex pair of multiplicity m at z = r e^{+-i theta}:
  ``Re, Im p^(j)(r e^{i theta}) = 0`` for j < m (theta is one more unknown).

The unknowns are the design variables not held at a bound, r and one angle
per complex cluster. Newton runs only when the system is square (as many
conditions as unknowns: the optimum is a vertex of the active-root
structure); the result is then rounded to float64 once, at the end.

The radius that matters is the one of the numbers a user gets:
:func:`redesign.analysis.extended.polynomial_radius` evaluates it from the
rounded parameters in 40-digit arithmetic.
"""

import numpy as np

#: Working precision of the polish and of the radius of the exported numbers (digits).
DIGITS = 50


def _mp():
    import mpmath

    return mpmath


def mp_functions():
    """The expression functions of :mod:`redesign.models.expressions`, from mpmath."""
    mp = _mp()
    return {"exp": mp.exp, "log": mp.log, "sqrt": mp.sqrt, "sin": mp.sin, "cos": mp.cos}


def _derivatives(coeffs, order):
    """Coefficient lists of p, p', ..., p^(order) (highest power first)."""
    out = [list(coeffs)]
    for _ in range(order):
        c = out[-1]
        n = len(c) - 1
        out.append([c[i] * (n - i) for i in range(n)])
    return out


def _horner(coeffs, z):
    value = 0
    for c in coeffs:
        value = value * z + c
    return value


def coalescence_system(groups, free, extra=0):
    """(number of conditions, number of unknowns) of the active-root structure ``groups``.

    ``groups`` as :func:`redesign.design.spectral.leading_root_groups` gives them;
    ``free`` the number of design variables not held at a bound; ``extra`` the
    number of other active equality conditions (e.g. a gain at its limit).
    """
    conditions = extra + sum(g["multiplicity"] * (2 if g["kind"].startswith("complex") else 1)
                     for g in groups)
    unknowns = free + 1 + sum(1 for g in groups if g["kind"].startswith("complex"))
    return conditions, unknowns


def polish(coefficients, x, free_mask, radius, groups, digits=DIGITS, extra=()):
    """Newton on the coalescence conditions; returns the polished point or None.

    Parameters
    ----------
    coefficients : callable
        ``coefficients(x_list)`` -> coefficients of p(z), highest power first,
        computed with mpmath numbers (the model's characteristic polynomial).
    x : sequence of float
        The solver's optimum (all design variables).
    free_mask : sequence of bool
        Which variables Newton may move (not held at a bound).
    radius : float
        The solver's radius r.
    groups : list of dict
        The active roots (kind, multiplicity, root) at ``x``.
    extra : sequence of callable
        Further active conditions ``f(point) = 0`` (mpmath values of the full
        point), e.g. a gain held at its limit.

    Returns
    -------
    dict or None
        ``{"x": [mpf], "radius": mpf, "residual": mpf}``; None when the system
        is not square or Newton does not converge.
    """
    mp = _mp()
    free = [i for i, f in enumerate(free_mask) if f]  # the variables Newton moves
    conditions, unknowns = coalescence_system(groups, len(free), len(extra))
    if conditions != unknowns or not groups:
        return None
    complex_groups = [g for g in groups if g["kind"].startswith("complex")]
    order = max(g["multiplicity"] for g in groups) - 1
    with mp.workdps(digits):
        base = [mp.mpf(v) for v in x]

        def unpack(u):
            point = list(base)
            for k, i in enumerate(free):
                point[i] = u[k]
            return point, u[len(free)], u[len(free) + 1:]

        def equations(*u):
            point, r, thetas = unpack(list(u))
            derivs = _derivatives(coefficients(point), order)
            out, t = [], 0
            for g in groups:
                m = g["multiplicity"]
                if g["kind"].startswith("complex"):
                    z = r * (mp.cos(thetas[t]) + 1j * mp.sin(thetas[t]))
                    t += 1
                    for j in range(m):
                        value = _horner(derivs[j], z)
                        out += [mp.re(value), mp.im(value)]
                else:
                    z = r if g["root"][0] > 0 else -r
                    out += [_horner(derivs[j], z) for j in range(m)]
            return out + [f(point) for f in extra]

        start = [base[i] for i in free] + [mp.mpf(radius)] + [
            mp.mpf(abs(np.angle(complex(*g["root"])))) for g in complex_groups]
        try:
            u = mp.findroot(equations, start, tol=mp.mpf(10) ** (-2 * digits // 3),
                            maxsteps=60)
        except (ValueError, ZeroDivisionError, ArithmeticError):
            return None
        u = list(u) if hasattr(u, "__len__") else [u]
        point, r, _ = unpack(u)
        residual = max(abs(v) for v in equations(*u))
        return {"x": point, "radius": r, "residual": residual}
