"""The P66 loop's spectral radius compiled for Nelder-Mead (the verification's search).

The P66 verification runs 11 Nelder-Mead searches of the loop's radius (about
8000 evaluations with three variables); compiled, each evaluation costs about a
twentieth of the Python one. The objective compiles the model's own arithmetic
(:func:`redesign.models.p66.terms` and its neighbours: one source) and is the
Python objective of :func:`redesign.design.spectral.verify_optimum` bit for bit:
its two exponentials depend on the engine and the sampling period only, so unless
those are variables they are taken by numpy beforehand (:func:`p66_search_data`).
numpy's ``exp`` is not the C library's on every CPU (with AVX-512 it has its own
vectorised one, and about 5 % of values differ in the last bit), so where the
engine is a variable the compiled ``math.exp`` may put the two routes one
rounding apart. The method is :func:`redesign.analysis.search_kernel.nelder_mead_of`.
"""

import math

import numpy as np

from ...analysis.compiled import compiled
from ...analysis.search_kernel import companion_workspace, matrix_radius, nelder_mead_of
from .. import p66


_p66_exponents = compiled()(p66.exponents)
_p66_terms = compiled()(p66.terms)
_p66_coefficients = compiled()(p66.coefficients)
#: The P66 loop inputs, in the order of :func:`p66_search_data`'s parameter vector.
P66_INPUTS = ("tau_e", "delta_d", "dt", "tau_th", "taurod", "lag_over_taurod")
#: Where that vector holds 1 if the three exponentials of
#: :func:`redesign.models.p66.exponentials` follow (taken by numpy), else 0.
P66_GIVEN = len(P66_INPUTS)


def p66_search_data(params, variables, lo, hi):
    """``(vectors, matrices)`` of the ``P66`` objective: the P66 parameters ``params``
    (:data:`P66_INPUTS` but the variables, floats) with ``variables`` (a subset of
    them) set from x, clipped to the box [lo, hi]. Unless the engine or the sampling
    period is a variable, the parameter vector ends with 1 and the three exponentials of
    :func:`redesign.models.p66.exponentials` by numpy (else with four zeros)."""
    base = [0.0 if k in variables else float(params[k]) for k in P66_INPUTS]
    if {"tau_e", "delta_d", "dt"} & set(variables):
        base += [0.0, 0.0, 0.0, 0.0]  # the kernel takes the exponentials itself
    else:  # numpy's, as the Python objective takes them
        base += [1.0, *(float(v) for v in p66.exponentials(*base[:3], np.exp, np.expm1))]
    base = np.array(base)
    where = np.array([[float(P66_INPUTS.index(v)) for v in variables]])
    unused = np.zeros((1, 1))
    return ((base, np.asarray(lo, float), np.asarray(hi, float)),
            (where, unused, unused, companion_workspace(4)))


@compiled()
def p66_radius(x, vectors, matrices):
    """Spectral radius of the P66 loop (Appendix B, eq. 3) at x clipped to the box, plus
    10x the distance (1-norm) of x outside it: ``objective`` of
    :func:`redesign.design.spectral.verify_optimum`, with the same operations.

    ``vectors = (base, lo, hi)``, ``matrices = (where, -, -, companion)``: the
    parameters :data:`P66_INPUTS` (and the exponentials, :func:`p66_search_data`),
    the box, the row of parameter indices of the variables, the 4 x 4 companion
    work matrix.
    """
    base, lo, hi = vectors
    where, companion = matrices[0], matrices[3]
    p = base.copy()
    penalty = 0.0
    for i in range(x.shape[0]):
        inside = min(max(x[i], lo[i]), hi[i])
        penalty += abs(x[i] - inside)
        p[int(where[0, i])] = inside
    tau_e, dd, dt = p[0], p[1], p[2]
    if p[P66_GIVEN] == 1.0:
        late, lead, gap = p[P66_GIVEN + 1], p[P66_GIVEN + 2], p[P66_GIVEN + 3]
    else:
        a_late, a_gap = _p66_exponents(tau_e, dd, dt)
        late, lead, gap = math.exp(a_late), math.expm1(a_late), math.expm1(a_gap)
    K1, K2, K3, C1, C2, d, e = _p66_terms(tau_e, dd, dt, p[3], p[4], p[5], late, lead, gap)
    c = _p66_coefficients(C1, C2, K3, d, e, dt)
    radius = np.inf
    if np.isfinite(c[0]) and np.isfinite(c[1]) and np.isfinite(c[2]) and \
            np.isfinite(c[3]) and np.isfinite(c[4]) and c[0] != 0.0:
        for k in range(4):
            companion[0, k] = -c[k + 1] / c[0]
        radius = matrix_radius(companion)
    return radius + 10.0 * penalty


@compiled()
def objective(mode, x, vectors, matrices, limit):
    """:func:`p66_radius` at x, in the signature of
    :func:`redesign.analysis.search_kernel.nelder_mead_of` (``mode``, ``limit`` unused)."""
    return p66_radius(x, vectors, matrices)


#: Nelder-Mead on :func:`objective`, the method of scipy's step for step.
nelder_mead = nelder_mead_of(objective)


def radius_search(params, variables, lo, hi, xatol, fatol, maxiter):
    """``x0 -> (x, value)``: the compiled Nelder-Mead of the penalised radius over the box
    [lo, hi] in ``variables``, the other P66 inputs from ``params``; None where the
    variables or the parameters are not the loop inputs :data:`P66_INPUTS`."""
    if not set(variables) <= set(P66_INPUTS) or \
            not all(k in params or k in variables for k in P66_INPUTS):
        return None
    vectors, matrices = p66_search_data(params, variables, lo, hi)

    def search(x0):
        x, value, _, _ = nelder_mead(0, vectors, matrices, 1.0, np.array(x0, float), xatol,
                                     fatol, maxiter)
        return x, value

    return search
