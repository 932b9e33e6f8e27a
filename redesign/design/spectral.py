"""Minimise the closed-loop spectral radius over tunable model parameters.

Kind ``min-spectral-radius``. The spectral radius ``rho(x) = max |z_i(x)|`` is
not differentiable where two roots share the largest modulus, which is where
its minimum usually lies. It is therefore never optimised directly. The
smooth epigraph form is solved instead::

    minimise    r
    subject to  every root of p(z; x) inside |z| <= r
                x in the box

where the root condition is :func:`~redesign.analysis.stability.schur_margin_conditions`
(the Lienard-Chipart conditions of the bilinear image of ``p(r z)``), each a
polynomial in ``r`` and the coefficients. CasADi builds the exact derivatives
and IPOPT solves from a lattice of starts in the box (with one variable, from
the dense grid's best local minima: :func:`grid_radii`, :func:`grid_minima`).

Every optimum is then checked outside the solver (:func:`verify_optimum`):

1. eigenvalues of the model's matrix ``F`` at the optimum give ``rho = r``
   (as the mean modulus of the leading root cluster: optima have coalesced
   roots, whose individual values are ill-conditioned but whose mean is not);
2. the Jury test says ``p(r(1 +/- eps) z)`` is stable / not stable;
3. no point of a dense grid over the box has a smaller ``rho``;
4. a derivative-free multistart (Nelder-Mead on ``rho`` itself) from the best
   grid points and random points finds nothing smaller.
"""

from dataclasses import dataclass, field
import threading
import time

import numpy as np

from ..analysis.stability import is_schur_stable, schur_margin_conditions
from ..errors import SolverError
from .nlp import ipopt_solver

#: Relative agreement required between r* and the eigenvalue spectral radius.
#: IPOPT stops at constraint violation <= 1e-10 on conditions of order
#: 1e-3..1, which moves the boundary by well under 1e-7 in r.
RADIUS_TOL = 1e-6


#: Relative noise of the float64 Jury recursion: the margin of its check at an
#: m-fold leading root is at least this to the power 1/m (see verify_optimum).
#: 1e-10 was too little: with OpenBLAS's Haswell kernels a double root at
#: 1 - 1e-5 (a servo of tests/test_sampled_spectral.py) was judged unstable.
JURY_NOISE = 1e-8

#: Roots closer than this fraction of the radius form one cluster. A root of
#: multiplicity m perturbed by e splits by about e**(1/m): 1e-11**(1/3) is
#: 2e-4, so a coalesced optimum shows as a cluster well inside 2 %.
CLUSTER_REL = 0.02


def leading_root_groups(roots):
    """Group the largest-modulus roots into clusters of coalesced roots.

    Parameters
    ----------
    roots : array_like of complex

    Returns
    -------
    list of dict
        Each ``{"root": [re, im] of the cluster mean, "modulus", "multiplicity",
        "kind"}``; only clusters whose mean modulus is within
        :data:`CLUSTER_REL` of the largest. The mean of a cluster is a smooth
        function of the coefficients even where single roots are not, so it
        is the quantity to compare with an optimal radius.
    """
    roots = np.asarray(roots, dtype=complex)
    scale = max(float(np.abs(roots).max()), 1e-3)
    unassigned = list(np.argsort(-np.abs(roots)))
    groups = []
    while unassigned:
        members = [unassigned.pop(0)]
        grew = True
        while grew:
            grew = False
            for i in list(unassigned):
                if np.min(np.abs(roots[i] - roots[members])) <= CLUSTER_REL * scale:
                    members.append(i)
                    unassigned.remove(i)
                    grew = True
        groups.append(roots[members])
    top = max(abs(g.mean()) for g in groups)
    out = []
    for g in groups:
        mean = g.mean()
        if abs(mean) < (1 - CLUSTER_REL) * top or mean.imag < -CLUSTER_REL * scale:
            continue
        if abs(mean.imag) <= CLUSTER_REL * scale:
            kind = "real root at z = +r" if mean.real > 0 else "real root at z = -r"
            mean = complex(mean.real, 0.0)
        else:
            kind = "complex pair on |z| = r"
        out.append({"root": [mean.real, mean.imag], "modulus": abs(mean),
                    "multiplicity": int(g.size), "kind": kind})
    return out


def leading_radius(model, params, variables, x):
    """Mean modulus of the leading root cluster and the leading groups at x."""
    p = dict(params)
    p.update(zip(variables, np.asarray(x, float)))
    F, _ = model.closed_loop_matrices(p)
    groups = leading_root_groups(np.linalg.eigvals(F))
    return max(g["modulus"] for g in groups), groups


@dataclass
class SpectralOptimum:
    """Outcome of :func:`minimise_spectral_radius`."""

    x: dict
    radius: float
    solver_status: str
    iterations: int
    time_s: float
    runs: list = field(default_factory=list)
    active_constraints: list = field(default_factory=list)


def spectral_radius_at(model, params, variables, points):
    """Eigenvalue spectral radius of ``F`` at stacked points.

    Parameters
    ----------
    model : module
        A model with ``closed_loop_matrices``.
    params : dict
        Fixed parameter values.
    variables : list of str
        Names of the columns of ``points``.
    points : ndarray, shape (N, len(variables))

    Returns
    -------
    ndarray, shape (N,)
    """
    points = np.atleast_2d(points)
    p = dict(params)
    for j, name in enumerate(variables):
        p[name] = points[:, j]
    F, _ = model.closed_loop_matrices(p)
    return np.abs(np.linalg.eigvals(F)).max(axis=-1)


def _grid(bounds, counts):
    axes = [np.linspace(lo, hi, n) for (lo, hi), n in zip(bounds, counts)]
    mesh = np.meshgrid(*axes, indexing="ij")
    return axes, np.stack([m.ravel() for m in mesh], axis=-1)


#: Built spectral NLPs, newest last: ``key -> (model, solver, condition names)``.
#: The fixed numeric parameters enter as CasADi parameters, so a sweep over them
#: (``redesign sweep``, a robust scenario list) builds one NLP per process and
#: thread (a CasADi function's work buffers are not to be shared between threads).
_NLP_CACHE = {}
NLP_CACHE_SIZE = 8


def _nlp_parameters(params):
    """(names of the fixed parameters that enter as CasADi parameters, their values)."""
    names = sorted(k for k, v in params.items()
                   if isinstance(v, (int, float)) and not isinstance(v, bool))
    return names, np.array([float(params[k]) for k in names])


def _build_nlp(model, params, variables):
    """IPOPT on the epigraph form (cached), the names of its conditions, and the values
    of its CasADi parameters at ``params``."""
    names, fixed_values = _nlp_parameters(params)
    others = tuple(sorted((k, repr(v)) for k, v in params.items() if k not in names))
    key = (threading.get_ident(), id(model), tuple(variables), tuple(names), others)
    entry = _NLP_CACHE.pop(key, None)
    if entry is None or entry[0] is not model:  # the model is held: its id stays its own
        import casadi

        x = casadi.SX.sym("x", len(variables))
        r = casadi.SX.sym("r")
        fixed = casadi.SX.sym("p", len(names))
        p = dict(params)
        p.update({name: fixed[j] for j, name in enumerate(names)})
        for j, name in enumerate(variables):
            p[name] = x[j]
        coeffs = model.characteristic_coefficients(p, exp=casadi.exp)
        values, conditions = schur_margin_conditions(coeffs, r, scale_by_radius=True)
        nlp = {"x": casadi.vertcat(x, r), "p": fixed, "f": r, "g": casadi.vertcat(*values)}
        entry = (model, ipopt_solver("spectral", nlp, max_iter=500, constr_viol_tol=1e-11),
                 conditions)
    _NLP_CACHE[key] = entry
    while len(_NLP_CACHE) > NLP_CACHE_SIZE:
        _NLP_CACHE.pop(next(iter(_NLP_CACHE)))
    return entry[1], entry[2], fixed_values


#: Most lattice starts of an IPOPT multistart: beyond, a Halton sample of this size.
MAX_LATTICE = 16


def start_lattice(dimension, per_axis):
    """Starting points in the unit cube: the lattice of ``per_axis`` cell centres per
    axis, or, where that exceeds :data:`MAX_LATTICE` points (3 variables at 4 per axis
    make 64 IPOPT runs), the first :data:`MAX_LATTICE` points of a Halton sequence."""
    if per_axis == 0:
        return np.empty((0, dimension))
    if per_axis ** dimension <= MAX_LATTICE:
        frac = (np.arange(per_axis) + 0.5) / per_axis
        return np.stack([m.ravel() for m in np.meshgrid(*([frac] * dimension),
                                                        indexing="ij")], -1)
    return halton(dimension, MAX_LATTICE + 1)[1:]  # skip 0


def halton(dimension, count):
    """The first ``count`` points of the unscrambled Halton sequence: the radical
    inverses of 0, 1, ... in the first ``dimension`` primes.

    Bit for bit ``scipy.stats.qmc.Halton(dimension, scramble=False).random(count)``
    (the same digit sums in the same order), without importing ``scipy.stats``,
    which takes longer than a P66 solve (1.2 s on a 2-core machine).
    """
    primes, k = [], 2
    while len(primes) < dimension:
        if all(k % p for p in primes):
            primes.append(k)
        k += 1
    points = np.zeros((count, dimension))
    for j, base in enumerate(primes):
        q = np.arange(count)
        weight = 1.0 / base
        while q.any():
            points[:, j] += (q % base) * weight
            weight /= base
            q //= base
    return points


def minimise_spectral_radius(model, params, variables, bounds, starts_per_axis=4,
                             radius_bounds=(1e-3, 10.0), extra_starts=()):
    """Minimise the spectral radius of ``F(x)`` over a box, by IPOPT multistart.

    Parameters
    ----------
    model : module
        Provides ``characteristic_coefficients(params, exp)`` and
        ``closed_loop_matrices(params)``.
    params : dict
        Validated values of the fixed parameters.
    variables : list of str
        Parameters to tune.
    bounds : list of (float, float)
        Box for each variable (same order).
    starts_per_axis : int
        Lattice of ``starts_per_axis ** len(variables)`` interior starts, at
        most :data:`MAX_LATTICE` (:func:`start_lattice`); 0 for none (the
        ``extra_starts`` only).
    radius_bounds : (float, float)
        Bounds on the radius variable ``r``.
    extra_starts : sequence of array_like
        Further starting points (e.g. the best points of a grid).

    Returns
    -------
    SpectralOptimum
        The best run whose ``r`` the eigenvalues confirm (see
        :data:`RADIUS_TOL`).

    Raises
    ------
    SolverError
        If no run ends with a confirmed radius.
    """
    solver, names, fixed_values = _build_nlp(model, params, variables)
    lo = np.array([b[0] for b in bounds])
    hi = np.array([b[1] for b in bounds])
    lattice = start_lattice(len(variables), starts_per_axis)
    starts = list(lo + lattice * (hi - lo)) + [np.asarray(s, float) for s in extra_starts]
    r_lo, r_hi = radius_bounds
    runs, best, t0 = [], None, time.perf_counter()
    rho_starts = spectral_radius_at(model, params, variables, np.array(starts))
    for x0, rho0 in zip(starts, rho_starts.tolist()):
        r0 = min(max(1.02 * rho0 + 1e-3, r_lo), r_hi)
        sol = solver(x0=np.append(x0, r0), p=fixed_values, lbx=np.append(lo, r_lo),
                     ubx=np.append(hi, r_hi), lbg=0.0, ubg=np.inf)
        stats = solver.stats()
        z = np.asarray(sol["x"]).ravel()
        r = float(z[-1])
        rho, _ = leading_radius(model, params, variables, z[:-1])
        confirmed = stats["success"] and abs(rho - r) <= RADIUS_TOL * max(1.0, r)
        run = {"start": x0.tolist(), "x": z[:-1].tolist(), "r": r, "rho_eig": rho,
               "status": stats["return_status"], "iterations": int(stats["iter_count"]),
               "confirmed": bool(confirmed), "lam_g": np.asarray(sol["lam_g"]).ravel()}
        runs.append(run)
        if confirmed and (best is None or r < best["r"]):
            best = run
    elapsed = time.perf_counter() - t0
    if best is None:
        raise SolverError("IPOPT found no optimum that the eigenvalues confirm "
                          f"({len(runs)} starts; statuses: "
                          f"{sorted({run['status'] for run in runs})})")
    lam = np.abs(best["lam_g"])
    active = [names[i] for i in range(len(names)) if lam.max() > 0 and lam[i] > 1e-6 * lam.max()]
    for run in runs:
        run.pop("lam_g")
    return SpectralOptimum(
        x=dict(zip(variables, best["x"])), radius=best["r"], solver_status=best["status"],
        iterations=sum(run["iterations"] for run in runs), time_s=elapsed, runs=runs,
        active_constraints=active)


def _radius_function(model, params, variables):
    """``x -> spectral radius`` at one point (1-D array over ``variables``).

    From the closed-form characteristic coefficients where the model has them
    (``characteristic_coefficients``: the P66 loop, parametric discrete plants)
    and the eigenvalues of their companion matrix, about seven times cheaper
    than building F; else by eigenvalues of F.
    """
    coefficients = getattr(model, "characteristic_coefficients", None)
    if coefficients is None:
        return lambda x: float(spectral_radius_at(model, params, variables,
                                                  np.atleast_2d(x))[0])
    base = dict(params)

    def radius(x):
        p = dict(base)
        p.update(zip(variables, np.atleast_1d(x).tolist()))
        c = np.array([float(v) for v in coefficients(p)])  # plain floats: ~2 us
        if not np.all(np.isfinite(c)) or c[0] == 0.0:
            return np.inf
        n = c.size - 1
        companion = np.zeros((n, n))
        companion[0] = -c[1:] / c[0]
        companion[np.arange(1, n), np.arange(n - 1)] = 1.0
        # hypot of the parts (the C library's), not numpy's vectorised complex abs: the
        # compiled route (search_kernel.matrix_radius) takes the same moduli
        e = np.linalg.eigvals(companion)
        return float(np.hypot(e.real, e.imag).max())
    return radius


def penalised_radius(radius_at, lo, hi):
    """``x -> radius_at(x clipped to [lo, hi]) + 10 * ||x - clipped||_1``: the objective
    of :func:`verify_optimum`'s Nelder-Mead, defined on all of R^n."""
    def objective(x):
        inside_box = np.clip(x, lo, hi)
        return radius_at(inside_box) + 10.0 * np.abs(x - inside_box).sum()
    return objective


#: Variables from which the P66 verification's Nelder-Mead is compiled even in a process
#: that has not imported numba: with two, importing it and loading the kernel (about
#: 0.7 s here) costs what the 11 runs save; with three the runs cost 1.3 s in Python.
COMPILED_SEARCH_FROM = 3


#: Nelder-Mead options of :func:`verify_optimum` (its ``fatol`` follows the tolerance).
NM_XATOL, NM_MAXITER = 1e-9, 4000


def _nelder_mead(objective, model, params, variables, lo, hi, fatol):
    """``x0 -> (x, value)``: Nelder-Mead on ``objective`` (:func:`penalised_radius`).

    Where the model compiles its own search of the same objective
    (``compiled_radius_search``, as the P66 loop's
    :func:`redesign.models.p66.compiled_radius_search`: the same operations, about 20
    times cheaper), that one, with fewer than :data:`COMPILED_SEARCH_FROM` variables only
    where numba is already imported; else scipy's. The two routes agree bit for bit
    (``tests/test_search_kernel.py``) unless the engine or the sampling period is a
    variable: then the compiled route's exponentials are the C library's, which on some
    CPUs differ from numpy's in the last bit.
    """
    import sys

    def by_scipy(x0):
        from scipy.optimize import minimize

        res = minimize(objective, x0, method="Nelder-Mead",
                       options={"xatol": NM_XATOL, "fatol": fatol, "maxiter": NM_MAXITER})
        return res.x, res.fun

    compiled_search = getattr(model, "compiled_radius_search", None)
    if compiled_search is None:
        return by_scipy
    if len(variables) < COMPILED_SEARCH_FROM and "numba" not in sys.modules:
        return by_scipy  # importing numba and loading the kernel would cost what it saves
    return compiled_search(params, variables, lo, hi, NM_XATOL, fatol, NM_MAXITER) or by_scipy


def grid_radii(model, params, variables, bounds, counts):
    """Spectral radii over the dense grid of a box: ``(points, rho, coeffs)``.

    With a closed-form characteristic polynomial (``characteristic_polynomial``)
    the radii come from bisection on Schur tests
    (:func:`redesign.analysis.stability.radius_brackets`, to ~1e-7 of Cauchy's
    bound: they rank the grid's minima) and ``coeffs`` are the grid's
    polynomials; else from eigenvalues of F, and ``coeffs`` is None.
    """
    _, points = _grid(bounds, counts)
    poly = getattr(model, "characteristic_polynomial", None)
    if poly is None:
        return points, spectral_radius_at(model, params, variables, points), None
    from ..analysis.stability import radius_brackets

    p = dict(params)
    p.update({v: points[:, j] for j, v in enumerate(variables)})
    coeffs = np.asarray(poly(p), float).reshape(len(points), -1)
    lower, upper = radius_brackets(coeffs)
    rho = np.where(np.all(np.isfinite(coeffs), axis=-1), 0.5 * (lower + upper), np.inf)
    return points, rho, coeffs


def _nothing_below(model, params, variables, grid, level):
    """Whether no point of ``grid`` (from :func:`grid_radii`) has a radius below ``level``,
    and the grid's radii with every point found below confirmed by eigenvalues.

    With coefficients: one exact Schur test of every ``p(level z)``, and any point
    it flags re-checked by eigenvalues (a Schur verdict near coalescing roots can
    err); else the eigenvalue radii themselves.
    """
    points, rho, coeffs = grid
    if coeffs is None or level <= 0:
        return bool(level <= 0 or np.nanmin(rho) >= level), rho
    finite = np.all(np.isfinite(coeffs), axis=-1)
    below = np.zeros(len(points), bool)
    below[finite] = is_schur_stable(coeffs[finite] / level ** np.arange(coeffs.shape[-1]))
    rho = rho.copy()
    if below.any():
        exact = spectral_radius_at(model, params, variables, points[below])
        rho[below] = exact
        below[below] = exact < level
    return not bool(below.any()), rho


def grid_minima(rho, count):
    """Indices of the ``count`` best local minima of 1-D grid radii, best first."""
    inner = np.r_[True, rho[1:] <= rho[:-1]] & np.r_[rho[:-1] <= rho[1:], True]
    minima = np.flatnonzero(inner & np.isfinite(rho))
    return minima[np.argsort(rho[minima], kind="stable")][:count]


def grid_starts(model, params, variable, bounds, count, points):
    """One variable: the dense grid (:func:`grid_radii`) and the starts at its ``count``
    best local minima, for :func:`minimise_spectral_radius` and then
    :func:`verify_optimum` on the same grid. ``(grid, starts)``; no starts where no
    grid radius is finite."""
    grid = grid_radii(model, params, [variable], [bounds], [points])
    return grid, list(grid[0][grid_minima(grid[1], count)])


def _refine_grid_minima(radius_at, grid, rho_grid, count=5):
    """The ``count`` best local minima of a 1-D grid, each refined by bounded Brent
    between its two neighbours: (best radius, its point, check name)."""
    from scipy.optimize import minimize_scalar

    minima = grid_minima(rho_grid, count)
    best, best_x = np.inf, grid[int(np.nanargmin(rho_grid))]
    for i in minima:
        a, b = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
        res = minimize_scalar(lambda v: radius_at(np.array([v])), bounds=(a, b),
                              method="bounded", options={"xatol": 1e-13})
        at_grid = radius_at(np.array([grid[i]]))  # exact: rho_grid may be a bracket's mid
        value, x = (float(res.fun), float(res.x)) if res.fun < at_grid else \
            (at_grid, float(grid[i]))
        if value < best:
            best, best_x = value, x
    return best, np.array([best_x]), (f"bounded 1-D refinement of the {len(minima)} best grid "
                                      "minima finds nothing better")


def verify_optimum(model, params, variables, bounds, x_opt, radius, grid_counts,
                   random_starts=6, seed=0, tol=1e-7, resolution=0.0, grid=None):
    """Independent checks of a spectral-radius optimum.

    Parameters
    ----------
    model, params, variables, bounds
        As for :func:`minimise_spectral_radius`.
    x_opt : array_like
        Claimed optimum.
    radius : float
        Claimed optimal spectral radius.
    grid_counts : list of int
        Points per axis of the dense grid.
    random_starts : int
        Random Nelder-Mead starts besides the five best grid points (two or
        more variables; with one, the dense grid's five best local minima are
        refined by bounded Brent instead, :func:`_refine_grid_minima`).
    seed : int
        Seed of the random starts (reproducible verification).
    tol : float
        How much lower than ``radius`` a competitor must be to refute it. The
        grid and Nelder-Mead evaluate ``rho`` by eigenvalues to ~1e-13, so
        1e-7 is far above noise yet far below any meaningful improvement.
    resolution : float
        Relative resolution of the radius in float64 at this optimum: an
        m-fold root of a polynomial whose coefficients are rounded to double
        precision splits by about ``(2.2e-16)**(1/m)`` of r, so float64
        parameters near the coalescence have radii spread over that much
        (6e-6 for a triple root). It widens ``tol`` and the Jury margin.
    grid : tuple, optional
        The dense grid's :func:`grid_radii` over ``bounds`` and ``grid_counts``,
        where the caller has it already (a 1-D solve starts IPOPT from its minima).

    Returns
    -------
    checks : list of dict
        ``{"name", "passed", "value", "detail"}`` for each check.
    best_point : ndarray
        The best point any check found (``x_opt`` if none beat it).
    """
    x_opt = np.asarray(x_opt, dtype=float)
    lo = np.array([b[0] for b in bounds])
    hi = np.array([b[1] for b in bounds])
    checks = []
    rho, groups = leading_radius(model, params, variables, x_opt)
    checks.append({"name": "eigenvalues of F: leading root cluster has modulus r*",
                   "value": rho,
                   "passed": abs(rho - radius) <= max(RADIUS_TOL * max(1.0, radius),
                                                      resolution * radius),
                   "detail": f"|cluster modulus - r*| = {abs(rho - radius):.2e}; "
                             + "; ".join(f"{g['kind']} x{g['multiplicity']}" for g in groups)})

    p = dict(params)
    p.update(zip(variables, x_opt))
    coeffs = np.stack(np.broadcast_arrays(*model.characteristic_coefficients(
        {k: np.asarray(v, float) if isinstance(v, (int, float, np.ndarray)) else v
         for k, v in p.items()})), -1)
    F, _ = model.closed_loop_matrices(p)
    rho_max = float(np.abs(np.linalg.eigvals(F)).max())
    n = coeffs.size - 1
    # The Jury determinants of an m-fold root at eps from the circle scale like
    # eps**m, and their float64 recursion carries up to ~1e-10 of relative noise: a
    # double root at 1e-5 was judged unstable (the servo of tests/test_sampled_spectral.py),
    # so the margin keeps the determinants 100 times above it (JURY_NOISE)
    multiplicity = max((g["multiplicity"] for g in groups), default=1)
    eps = max(1e-6, 2.0 * resolution, JURY_NOISE ** (1.0 / multiplicity))
    scaled = [coeffs / (rho_max * s) ** np.arange(n + 1) for s in (1 + eps, 1 - eps)]
    outer, inner = is_schur_stable(np.stack(scaled))
    checks.append({"name": f"Jury test on |zI - F| agrees with eig(F): stable in "
                   f"|z| < rho(1+{eps:.0e}), not in |z| < rho(1-{eps:.0e})",
                   "value": rho_max, "passed": bool(outer and not inner),
                   "detail": f"rho = {rho_max:.8f}"})
    tol = max(tol, resolution * radius)

    if grid is None:
        grid = grid_radii(model, params, variables, bounds, grid_counts)
    points = grid[0]
    nothing_below, rho_grid = _nothing_below(model, params, variables, grid, radius - tol)
    i_best = int(np.nanargmin(rho_grid))
    checks.append({"name": f"dense grid ({'x'.join(map(str, grid_counts))} points) finds "
                   "nothing better", "value": float(rho_grid[i_best]),
                   "passed": bool(nothing_below),
                   "detail": f"grid minimum {rho_grid[i_best]:.6f} at {points[i_best].round(5).tolist()}"})

    radius_at = _radius_function(model, params, variables)
    if len(variables) == 1:
        best_nm, best_x, name = _refine_grid_minima(radius_at, points[:, 0], rho_grid)
    else:
        objective = penalised_radius(radius_at, lo, hi)
        order = np.argsort(rho_grid)
        seeds = [points[i] for i in order[:5]]
        rng = np.random.default_rng(seed)
        seeds += list(lo + rng.random((random_starts, len(variables))) * (hi - lo))
        best_nm, best_x = np.inf, x_opt
        # converged once the radius is known to a tenth of the margin a competitor
        # must beat (tol): finer tolerances only prolong the runs around a kink
        search = _nelder_mead(objective, model, params, variables, lo, hi, 0.1 * tol)
        for x0 in seeds:
            x_end, f_end = search(x0)
            if f_end < best_nm:
                best_nm, best_x = float(f_end), np.clip(x_end, lo, hi)
        name = f"Nelder-Mead multistart ({len(seeds)} starts) finds nothing better"
    checks.append({"name": name,
                   "value": best_nm, "passed": bool(best_nm >= radius - tol),
                   "detail": f"best {best_nm:.8f} at {np.atleast_1d(best_x).round(6).tolist()}"})
    candidates = [(radius, x_opt), (float(rho_grid[i_best]), points[i_best]), (best_nm, best_x)]
    return checks, min(candidates, key=lambda c: c[0])[1]
