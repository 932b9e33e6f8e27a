"""Compiled Nelder-Mead and the spectral-radius objectives it polishes most.

The weighting searches (``lst-optimal-h-weighting``'s schedule, the
limited-gain search) polish the spectral radius of a small closed loop by
Nelder-Mead, about 1e5 evaluations per schedule, and the P66 verification
runs 11 Nelder-Mead searches of the loop's radius (about 8000 evaluations with
three variables). In Python each evaluation costs the interpreter's overhead
several times over the 4 x 4 eigenvalue problem it solves; here the method and
the objective are compiled together. A plant may compile its own objective
into the same method (:func:`nelder_mead_of`; the P66 loop's is
:mod:`redesign.models.p66.kernel`).

:func:`nelder_mead` is the method of ``scipy.optimize.minimize(method="Nelder-Mead")``
without bounds or adaptive coefficients (reflection 1, expansion 2, contraction
1/2, shrink 1/2; initial simplex x0 with one coordinate at a time scaled by
1.05, or set to 2.5e-4 where it is zero; stop when every vertex is within
``xatol`` of the best in every coordinate and every value within ``fatol``, or
after ``maxiter`` iterations), step for step: the same vertices in the same
order, ties and NaN sorted as numpy's ``argsort`` sorts them (stable, NaN last).
The eigenvalues are LAPACK's ``dgeev`` through numba, the routine that
:func:`redesign.analysis.stability.eigenvalues` calls (by numba's internal
binding, the one behind its ``np.linalg.eigvals``, which for real input
refuses complex eigenvalues with numpy < 2.5; ``tests/test_search_kernel.py``
checks the values against scipy's bit for bit); the objectives' sums and
products are written out in a fixed order, so they may differ from numpy's
BLAS-backed ones in the last bit. Compiled on first use and cached on disk
(:mod:`redesign.analysis.compiled`).
"""

import math
import types

import numpy as np
from numba.extending import overload
from numba.np.linalg import _LAPACK, _copy_to_fortran_order, _dummy_liveness_func
from numba.np.linalg import ensure_lapack, get_blas_kind

from .compiled import compiled

NONZDELT, ZDELT = 0.05, 0.00025  # scipy's initial simplex
RHO, CHI, PSI, SIGMA = 1.0, 2.0, 0.5, 0.5


def eigen_parts(a):
    """(wr, wi, info) of LAPACK dgeev of the real square matrix ``a`` (compiled code only)."""
    raise NotImplementedError("called from compiled code only")


@overload(eigen_parts)
def _eigen_parts(a):
    ensure_lapack()
    rgeev = _LAPACK().numba_ez_rgeev(a.dtype)
    kind = ord(get_blas_kind(a.dtype, "eigvals"))
    job = ord("N")

    def impl(a):
        n = a.shape[-1]
        acpy = _copy_to_fortran_order(a)
        wr, wi = np.empty(n), np.empty(n)
        vl, vr = np.empty(1), np.empty(1)
        info = rgeev(kind, job, job, n, acpy.ctypes, n, wr.ctypes, wi.ctypes, vl.ctypes, 1,
                     vr.ctypes, 1)
        _dummy_liveness_func([acpy.size, vl.size, vr.size, wr.size, wi.size])
        return wr, wi, info
    return impl


@compiled()
def matrix_radius(M):
    """Largest eigenvalue modulus of M (inf where an entry is not finite or dgeev fails)."""
    for i in range(M.shape[0]):
        for j in range(M.shape[1]):
            if not np.isfinite(M[i, j]):
                return np.inf
    wr, wi, info = eigen_parts(M)
    if info != 0:
        return np.inf
    r = 0.0
    for i in range(wr.shape[0]):
        r = max(r, math.hypot(wr[i], wi[i]))
    return r


@compiled()
def weighting_radius(h, vectors, matrices, limit, by_map):
    """The radius a weighting achieves, with 10x the relative gain excess as penalty.

    ``vectors = (theta, -, -)``, ``matrices = (D, phi, L, companion)``: the gains are
    G = (h' D) / (h' theta) for the unit h; the radius is that of phi - theta G
    or, with ``by_map``, of the roots of L h (NaN where its leading coefficient
    vanishes). As ``_polish_radius.achieved`` in :mod:`redesign.kinds.optimal_h`.
    """
    theta = vectors[0]
    D, phi, L, companion = matrices
    n = h.shape[0]
    norm = 0.0
    for i in range(n):
        norm += h[i] * h[i]
    norm = np.sqrt(norm)
    u = np.empty(n)
    for i in range(n):
        u[i] = h[i] / norm
    den = 0.0
    for i in range(n):
        den += u[i] * theta[i]
    if den == 0.0:
        return np.inf
    m = D.shape[1]
    G = np.empty(m)
    worst = 0.0
    for j in range(m):
        acc = 0.0
        for i in range(n):
            acc += u[i] * D[i, j]
        G[j] = acc / den
        if not np.isfinite(G[j]):
            return np.inf
        worst = max(worst, abs(G[j]))
    excess = max(0.0, worst / limit - 1.0 - 1e-9)
    if not by_map:
        M = np.empty((m, m))
        for i in range(m):
            for j in range(m):
                M[i, j] = phi[i, j] - theta[i] * G[j]
        return matrix_radius(M) + 10.0 * excess
    k = L.shape[0]
    c = np.empty(k)
    largest = 0.0
    for r in range(k):
        acc = 0.0
        for i in range(n):
            acc += u[i] * L[r, i]
        c[r] = acc
        largest = max(largest, abs(acc))
    if not abs(c[0]) > 1e-14 * largest:
        return np.nan
    for r in range(1, k):
        companion[0, r - 1] = -c[r] / c[0]
    return matrix_radius(companion) + 10.0 * excess


@compiled()
def face_radius(z, vectors, matrices, limit):
    """Root radius of the monic loop polynomial on an affine face of the limited set,
    with 10x the relative gain excess as penalty.

    ``vectors = (y0, c0, bg)``, ``matrices = (P, N, Ag, companion)``: y = y0 + P z, the monic
    coefficients c0 + N y, the gains Ag y + bg. As ``limited_weighting_candidates``
    in :mod:`redesign.design.weighting.search`.
    """
    y0, c0, bg = vectors
    P, N, Ag, companion = matrices
    y = np.empty(y0.shape[0])
    for i in range(y.shape[0]):
        acc = 0.0
        for j in range(z.shape[0]):
            acc += P[i, j] * z[j]
        y[i] = y0[i] + acc
    worst = 0.0
    for r in range(Ag.shape[0]):
        acc = 0.0
        for i in range(y.shape[0]):
            acc += Ag[r, i] * y[i]
        worst = max(worst, abs(acc + bg[r]))
    for r in range(c0.shape[0]):
        acc = 0.0
        for i in range(y.shape[0]):
            acc += N[r, i] * y[i]
        companion[0, r] = -(c0[r] + acc)
    return matrix_radius(companion) + 10.0 * max(0.0, worst / limit - 1.0)


def companion_workspace(n):
    """The n x n companion matrix whose first row the ``BY_MAP`` and ``FACE`` objectives
    fill (ones on the subdiagonal), passed as the last of their ``matrices``."""
    companion = np.zeros((n, n))
    companion[np.arange(1, n), np.arange(n - 1)] = 1.0
    return companion


#: Objectives of :func:`nelder_mead` (``mode``).
PHI, BY_MAP, FACE = 0, 1, 2


@compiled()
def objective(mode, x, vectors, matrices, limit):
    """:func:`weighting_radius` (``PHI``: from phi - theta G, ``BY_MAP``: from the roots
    of L h) or :func:`face_radius` (``FACE``) at x."""
    if mode == FACE:
        return face_radius(x, vectors, matrices, limit)
    return weighting_radius(x, vectors, matrices, limit, mode == BY_MAP)


@compiled()
def _sort(sim, fsim, row):
    """Stable insertion sort of the vertices by value, NaN last (numpy's argsort of
    fewer than 17 values); ``row`` is work space."""
    m, n = sim.shape
    for i in range(1, m):
        f = fsim[i]
        for c in range(n):
            row[c] = sim[i, c]
        j = i - 1
        while j >= 0 and (fsim[j] > f or (np.isnan(fsim[j]) and not np.isnan(f))):
            fsim[j + 1] = fsim[j]
            for c in range(n):
                sim[j + 1, c] = sim[j, c]
            j -= 1
        fsim[j + 1] = f
        for c in range(n):
            sim[j + 1, c] = row[c]


@compiled()
def _replace_worst(sim, fsim, x, value):
    """The last vertex becomes x, with its value."""
    last = sim.shape[0] - 1
    for c in range(sim.shape[1]):
        sim[last, c] = x[c]
    fsim[last] = value


@compiled()
def _converged(sim, fsim, xatol, fatol):
    """scipy's test: max |sim[1:] - sim[0]| <= xatol and max |fsim[0] - fsim[1:]| <= fatol
    (False where a NaN enters either maximum)."""
    dx = 0.0
    for i in range(1, sim.shape[0]):
        for j in range(sim.shape[1]):
            d = abs(sim[i, j] - sim[0, j])
            if np.isnan(d):
                return False
            dx = max(dx, d)
    df = 0.0
    for i in range(1, fsim.shape[0]):
        d = abs(fsim[0] - fsim[i])
        if np.isnan(d):
            return False
        df = max(df, d)
    return dx <= xatol and df <= fatol


@compiled()
def _combine(p, u, q, v, out):
    """out = p u + q v, elementwise (numpy's p * u - |q| * v for q < 0, bit for bit)."""
    for i in range(out.shape[0]):
        out[i] = p * u[i] + q * v[i]


def _nelder_mead(mode, vectors, matrices, limit, x0, xatol, fatol, maxiter):
    """Minimise ``objective`` from x0; returns (x, fun, iterations, evaluations).

    ``fun`` is the smallest vertex value, NaN if any vertex value is NaN (as
    scipy's ``np.min``); ``iterations`` counts from 1, as scipy's ``nit``. The
    template of :func:`nelder_mead_of`, which binds the global ``objective``.
    """
    n = x0.shape[0]
    sim = np.empty((n + 1, n))
    for k in range(n + 1):
        for i in range(n):
            sim[k, i] = x0[i]
        if k and x0[k - 1] != 0:
            sim[k, k - 1] = (1 + NONZDELT) * x0[k - 1]
        elif k:
            sim[k, k - 1] = ZDELT
    fsim = np.empty(n + 1)
    for k in range(n + 1):
        fsim[k] = objective(mode, sim[k], vectors, matrices, limit)
    evaluations = n + 1
    xbar, trial, other = np.empty(n), np.empty(n), np.empty(n)
    _sort(sim, fsim, xbar)
    iterations = 1
    while iterations < maxiter:
        if _converged(sim, fsim, xatol, fatol):
            break
        for i in range(n):
            acc = sim[0, i]
            for k in range(1, n):
                acc += sim[k, i]
            xbar[i] = acc / n
        worst = sim[n]
        _combine(1 + RHO, xbar, -RHO, worst, trial)  # reflection
        f_trial = objective(mode, trial, vectors, matrices, limit)
        evaluations += 1
        shrink = False
        if f_trial < fsim[0]:
            _combine(1 + RHO * CHI, xbar, -(RHO * CHI), worst, other)  # expansion
            f_other = objective(mode, other, vectors, matrices, limit)
            evaluations += 1
            if f_other < f_trial:
                _replace_worst(sim, fsim, other, f_other)
            else:
                _replace_worst(sim, fsim, trial, f_trial)
        elif f_trial < fsim[n - 1]:
            _replace_worst(sim, fsim, trial, f_trial)
        else:
            if f_trial < fsim[n]:
                _combine(1 + PSI * RHO, xbar, -(PSI * RHO), worst, other)  # outside
                f_other = objective(mode, other, vectors, matrices, limit)
                evaluations += 1
                if f_other <= f_trial:
                    _replace_worst(sim, fsim, other, f_other)
                else:
                    shrink = True
            else:
                _combine(1 - PSI, xbar, PSI, worst, other)  # inside contraction
                f_other = objective(mode, other, vectors, matrices, limit)
                evaluations += 1
                if f_other < fsim[n]:
                    _replace_worst(sim, fsim, other, f_other)
                else:
                    shrink = True
            if shrink:
                for j in range(1, n + 1):
                    for i in range(n):
                        sim[j, i] = sim[0, i] + SIGMA * (sim[j, i] - sim[0, i])
                    fsim[j] = objective(mode, sim[j], vectors, matrices, limit)
                evaluations += n
        iterations += 1
        _sort(sim, fsim, xbar)
    fun = fsim[0]
    for v in fsim:
        if np.isnan(v):
            fun = np.nan
    return sim[0].copy(), fun, iterations, evaluations


def nelder_mead_of(objective):
    """The compiled Nelder-Mead of the compiled ``objective(mode, x, vectors, matrices,
    limit)``: ``nelder_mead(mode, vectors, matrices, limit, x0, xatol, fatol, maxiter)``.
    A plant's own compiled objective (:mod:`redesign.models.p66.kernel`) gets its
    search here, without this module knowing the plant.

    Each search is :func:`_nelder_mead`'s code with ``objective`` bound as a global,
    named after the objective, so that numba's disk cache finds it again in the next
    process. (A closure over ``objective`` would not be found: numba keys a closure's
    cache entry by a pickle of its cells, and a compiled function pickles differently
    in every process, so each process compiled the search again, about 2 s, and added
    an entry to the cache.) Numba stamps the entry with this file: after editing the
    objective's module, remove the ``__pycache__/*.nb[ic]`` files (docs/develop.md).
    """
    search = types.FunctionType(_nelder_mead.__code__, dict(globals(), objective=objective),
                                "nelder_mead")
    search.__qualname__ = f"nelder_mead_of.{objective.__module__}.{objective.__name__}"
    search.__doc__ = _nelder_mead.__doc__
    return compiled()(search)


#: The Nelder-Mead of :func:`objective` (the weighting searches).
nelder_mead = nelder_mead_of(objective)
