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
per complex cluster. The Jacobian is exact in r and the angles (the next
derivative of p) and takes forward differences of the coefficients alone in
the design variables. Newton runs only when the system is square (as many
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


class CoalescenceConditions:
    """The coalescence conditions of ``groups`` as a function of the unknowns, and their
    Jacobian (mpmath numbers; build and call inside the working precision).

    The unknowns ``u`` are the free design variables, r and one angle per complex
    cluster, in that order; ``base`` gives the values of the variables held fixed.
    """

    def __init__(self, coefficients, groups, free, base, extra=()):
        self.coefficients, self.groups, self.free = coefficients, groups, list(free)
        self.base, self.extra = list(base), list(extra)
        self.order = max(g["multiplicity"] for g in groups) - 1
        self._last = {}  # the coefficients at the latest point: Newton asks J there

    def unpack(self, u):
        """(full point, r, angles) of the unknowns ``u``."""
        point = list(self.base)
        for k, i in enumerate(self.free):
            point[i] = u[k]
        return point, u[len(self.free)], u[len(self.free) + 1:]

    def _coefficients_at(self, point):
        key = tuple(point)
        if self._last.get("key") != key:
            self._last.update(key=key, value=self.coefficients(point))
        return self._last["value"]

    def equations(self, *u):
        """The conditions at ``u``: Re, Im p^(j)(r e^{i theta}) or p^(j)(+-r), then extra."""
        mp = _mp()
        point, r, thetas = self.unpack(list(u))
        derivs = _derivatives(self._coefficients_at(point), self.order)
        out, t = [], 0
        for g in self.groups:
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
        return out + [f(point) for f in self.extra]

    def jacobian(self, *u):
        """d equations / d u: exact in r and the angles (through p^(j+1)); in the design
        variables, forward differences of the coefficients alone (mpmath's step sqrt(eps)),
        where mpmath's own Jacobian would difference every condition."""
        mp = _mp()
        point, r, thetas = self.unpack(list(u))
        base = self._coefficients_at(point)
        derivs = _derivatives(base, self.order + 1)
        h = mp.sqrt(mp.eps)
        shifted = []
        for i in self.free:
            moved = list(point)
            moved[i] = moved[i] + h
            shifted.append(moved)
        steps = [_derivatives([(a - b) / h for a, b in zip(self.coefficients(moved), base)],
                              self.order) for moved in shifted]
        n_x, rows, t = len(self.free), [], 0
        for g in self.groups:
            m = g["multiplicity"]
            if g["kind"].startswith("complex"):
                e = mp.cos(thetas[t]) + 1j * mp.sin(thetas[t])
                z = r * e
                for j in range(m):
                    slope = _horner(derivs[j + 1], z)
                    row = [_horner(d[j], z) for d in steps] + [slope * e] + [0] * len(thetas)
                    row[n_x + 1 + t] = slope * 1j * z
                    rows += [[mp.re(v) for v in row], [mp.im(v) for v in row]]
                t += 1
            else:
                sign = 1 if g["root"][0] > 0 else -1
                z = sign * r
                for j in range(m):
                    rows.append([_horner(d[j], z) for d in steps]
                                + [sign * _horner(derivs[j + 1], z)] + [0] * len(thetas))
        for f in self.extra:
            value = f(point)
            rows.append([(f(moved) - value) / h for moved in shifted] + [0] * (1 + len(thetas)))
        return mp.matrix(rows)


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
    with mp.workdps(digits):
        base = [mp.mpf(v) for v in x]
        system = CoalescenceConditions(coefficients, groups, free, base, extra)
        start = [base[i] for i in free] + [mp.mpf(radius)] + [
            mp.mpf(abs(np.angle(complex(*g["root"])))) for g in complex_groups]
        try:
            u = mp.findroot(system.equations, start, tol=mp.mpf(10) ** (-2 * digits // 3),
                            maxsteps=60, J=system.jacobian)
        except (ValueError, ZeroDivisionError, ArithmeticError):
            return None
        u = list(u) if hasattr(u, "__len__") else [u]
        point, r, _ = system.unpack(u)
        residual = max(abs(v) for v in system.equations(*u))
        return {"x": point, "radius": r, "residual": residual}
