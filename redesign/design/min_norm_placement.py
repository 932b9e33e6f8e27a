"""Minimum-norm state feedback with every closed-loop pole in a region.

The region is ``{Re s <= -alpha} ∩ {damping >= zeta} ∩ {|s| <= radius}``.
The LMI design of :func:`redesign.design.placement.region_placement` proves
the region reachable, but its gain minimises a bound of a convex surrogate,
not ``||G||``. This module minimises the Frobenius norm ``||G||_F`` (the
2-norm for one input) itself:

* **one input**: the gain is fixed by the poles (phase-variable form,
  Kuo & Singh 1974 eq. 2-37), and the region is simple in pole coordinates,
  so IPOPT works on the poles: ``k`` complex pairs ``sigma ± j omega`` and
  ``n - 2k`` real poles, for every ``k``;
* **several inputs**: from each start, two local searches, and the better
  answer kept: IPOPT on the entries of ``G`` under the smooth region conditions
  of ``|sI - A + BG|`` (:func:`redesign.analysis.stability.region_conditions`),
  and IPOPT on the closed-loop poles and their input directions,
  ``G = H V^-1`` (:func:`_eigen_solver`), where the region is simple bounds. The
  starts are the LMI gain, perturbations of it and gains placing random pole
  sets. The second search usually ends short of convergence, at poles about to
  coalesce (V singular); such a point is kept as a gain in the region, and the
  result is then not called a minimum (``stationary`` false).

The minimum sits on the region's boundary, often with several poles
coalescing at a corner (the LST's four poles all at ``s = -alpha``). Near an
m-fold root, rounding the gain to float64 moves the poles by about
``eps**(1/m)`` times their scale (1e-2 for the LST), out of the region. The
gain is therefore designed for the region contracted by a relative
``margin`` (:func:`contracted_region`), the smallest of a ladder whose
exported float64 gain has every pole inside the *original* region when the
poles are computed in 40 digits (:func:`redesign.analysis.extended.feedback_poles`).
The infimum (margin 0) is reported next to it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import RedesignError, SolverError
from .region import contracted_region, in_region_all, poles_inside

#: Margins tried, smallest first; 5e-2 still costs the LST under 0.1 % of norm.
MARGINS = (0.0, 1e-6, 1e-5, 1e-4, 1e-3, 3e-3, 1e-2, 3e-2, 5e-2, 0.1)
#: A verification point better than the optimum by more than this (relative) refutes it.
BETTER = 1e-6
#: Relative distance outside the region a local optimum's float64 poles may have
#: (a double pole split by IPOPT's 1e-12 tolerance: ~1e-6; the 40-digit check decides).
LOCAL_TOL = 1e-4
#: Converged verification runs needed before "nothing better found" means anything.
MIN_CONVERGED = 3


def gains_from_poles(T, open_loop, poles):
    """Single-input gains ``G = H T`` for a batch of pole sets (eq. 2-37).

    Parameters
    ----------
    T : ndarray, shape (n, n)
        Phase-variable transformation, ``y = T x``.
    open_loop : ndarray, shape (n + 1,)
        Coefficients of ``|sI - A|``, highest power first.
    poles : array_like of complex, shape (N, n)

    Returns
    -------
    ndarray, shape (N, n)
    """
    poles = np.atleast_2d(poles)
    N, n = poles.shape
    d = np.zeros((N, n + 1), complex)
    d[:, 0] = 1.0
    for j in range(n):              # multiply by (s - p_j), all sets at once
        d[:, 1:j + 2] -= poles[:, j:j + 1] * d[:, :j + 1]
    H = (d.real - open_loop)[:, n:0:-1]
    return H @ T


def _pole_vector(poles, pairs, region):
    """A start in the structure with ``pairs`` complex pairs, projected into the region.

    Poles are sorted by imaginary part; the ``pairs`` pole pairs of largest
    ``|Im|`` (or adjacent real poles, merged) become ``sigma ± j omega``.
    """
    alpha, zeta, radius = region
    poles = np.asarray(poles, complex)
    upper = sorted(poles[poles.imag > 0], key=lambda z: -z.imag)
    reals = sorted(poles[poles.imag == 0].real.tolist() +
                   [z.real for z in upper[pairs:] for _ in range(2)])
    pair_list = [(z.real, z.imag) for z in upper[:pairs]]
    while len(pair_list) < pairs:   # merge two real poles into a double one
        a, b = reals.pop(), reals.pop()
        pair_list.append((0.5 * (a + b), 0.0))
    return _project(np.array([v for pair in pair_list for v in pair] + reals), pairs, region)


def _project(x, pairs, region):
    """Move a structure vector into the region: real parts clipped, then |omega| cut."""
    alpha, zeta, radius = region
    x = np.array(x, float)
    real = np.r_[np.arange(0, 2 * pairs, 2), np.arange(2 * pairs, x.size)].astype(int)
    x[real] = np.clip(x[real], -radius, -alpha)
    slope = np.sqrt(1.0 - zeta ** 2) / zeta if zeta > 0 else np.inf
    for j in range(pairs):
        s, w = x[2 * j], x[2 * j + 1]
        x[2 * j + 1] = min(abs(w), -s * slope, np.sqrt(max(radius ** 2 - s ** 2, 0.0)))
    return x


def _poles(x, n, pairs):
    """Complex poles of a structure vector (numpy)."""
    out = []
    for j in range(pairs):
        out += [complex(x[2 * j], x[2 * j + 1]), complex(x[2 * j], -x[2 * j + 1])]
    return np.array(out + [complex(p) for p in x[2 * pairs:]])


def _pole_solver(T, open_loop, pairs):
    """IPOPT on the pole coordinates of one structure; region and scale as parameters."""
    import casadi

    from .nlp import ipopt_solver

    n = T.shape[0]
    x = casadi.SX.sym("x", n)
    p = casadi.SX.sym("p", 3)       # zeta', radius', objective scale
    d = [1.0]
    for j in range(pairs):          # s^2 - 2 sigma s + sigma^2 + omega^2
        s, w = x[2 * j], x[2 * j + 1]
        q = [1.0, -2.0 * s, s * s + w * w]
        d = [sum(d[i] * q[k - i] for i in range(len(d)) if 0 <= k - i < 3)
             for k in range(len(d) + 2)]
    for j in range(2 * pairs, n):
        d = [(d[k] if k < len(d) else 0.0) - (x[j] * d[k - 1] if k >= 1 else 0.0)
             for k in range(len(d) + 1)]
    H = [d[n - k] - float(open_loop[n - k]) for k in range(n)]
    G = [sum(H[k] * float(T[k, j]) for k in range(n)) for j in range(n)]
    f = sum(g * g for g in G) / p[2]
    g = []
    for j in range(pairs):
        s, w = x[2 * j], x[2 * j + 1]
        g += [(s * s + w * w) / p[1] ** 2 - 1.0,
              (w * w * p[0] ** 2 - s * s * (1.0 - p[0] ** 2)) / p[1] ** 2]
    return ipopt_solver(f"min_norm_poles_{pairs}", {"x": x, "p": p, "f": f,
                                                     "g": casadi.vertcat(*g)},
                        tol=1e-14, max_iter=3000)


class PoleProblem:
    """Minimum ``||G||`` over pole sets in a region, for one input.

    Parameters
    ----------
    A : ndarray, shape (n, n)
    B : ndarray, shape (n, 1)
    reference : ndarray, shape (1, n)
        A gain in the region (the LMI design): its squared norm scales the
        objective of every run alike, so that IPOPT's tolerance means the
        same thing whatever the start.
    """

    def __init__(self, A, B, reference):
        from ..analysis.canonical import phase_variable_form

        self.A, self.B = A, B
        self.scale = max(float(np.sum(np.square(reference))), 1e-300)
        self.T, _, _, self.open_loop = phase_variable_form(A, B)
        self.n = A.shape[0]
        self._solvers = {}

    def norms(self, poles):
        """``||G||`` of a batch of pole sets (shape (N, n))."""
        return np.linalg.norm(gains_from_poles(self.T, self.open_loop, poles), axis=1)

    def local(self, start, pairs, region):
        """IPOPT from one start: ``(norm, poles)`` or ``None`` when it found no point."""
        if pairs not in self._solvers:
            self._solvers[pairs] = _pole_solver(self.T, self.open_loop, pairs)
        solver = self._solvers[pairs]
        alpha, zeta, radius = region
        x0 = _pole_vector(start, pairs, region)
        lbx = [-radius, 0.0] * pairs + [-radius] * (self.n - 2 * pairs)
        ubx = [-alpha, radius] * pairs + [-alpha] * (self.n - 2 * pairs)
        sol = solver(x0=x0, p=[zeta, radius, self.scale], lbx=lbx, ubx=ubx,
                     lbg=-np.inf, ubg=0.0)
        if not self._solvers[pairs].stats()["success"]:
            return None
        # IPOPT meets the constraints to ~1e-9; the projection makes them exact
        poles = _poles(_project(np.asarray(sol["x"]).ravel(), pairs, region), self.n, pairs)
        return float(self.norms(poles[None])[0]), poles

    def best(self, starts, region, structures=None):
        """Best local optimum over the structures (default all) and starts:
        ``(norm, poles, pairs)``."""
        best = None
        for pairs in (range(self.n // 2 + 1) if structures is None else structures):
            for start in starts:
                found = self.local(start, pairs, region)
                if found and (best is None or found[0] < best[0]):
                    best = (*found, pairs)
        if best is None:
            raise SolverError("IPOPT found no pole set in the region")
        return best


def random_pole_sets(n, region, count, rng):
    """``count`` random conjugate-complete pole sets in the region (shape (count, n)).

    Each set has a random number of complex pairs; moduli are log-uniform
    between ``max(alpha, radius * 1e-6)`` and ``radius``, angles uniform in
    the damping cone, real parts clipped to ``<= -alpha``.
    """
    alpha, zeta, radius = region
    lo = max(alpha, radius * 1e-6)
    theta_max = np.arccos(zeta)
    modulus = np.exp(rng.uniform(np.log(lo), np.log(radius), (count, n)))
    angle = rng.uniform(0.0, theta_max, (count, n))
    z = -modulus * np.exp(1j * angle)
    z = np.minimum(z.real, -alpha) + 1j * z.imag
    pairs = rng.integers(0, n // 2 + 1, count)
    out = z.real.astype(complex)
    for i in range(count):
        k = pairs[i]
        out[i, 0:2 * k:2] = z[i, 0:2 * k:2]
        out[i, 1:2 * k:2] = np.conj(z[i, 0:2 * k:2])
    return out


def _gain_solver(A, B, region, frequency):
    """IPOPT on the entries of G under the region conditions (several inputs).

    The region ``(alpha', zeta', radius')`` is fixed when the solver is built
    (the conditions' structure depends on it). The polynomial is taken in
    ``s / frequency`` (coefficients ``c_k / frequency**k``), so that its
    roots, and the Hurwitz determinants, are of order one; the objective's
    and conditions' scales are parameters.
    """
    import casadi

    from ..analysis.extended import characteristic_coefficients
    from ..analysis.stability import region_conditions
    from .nlp import ipopt_solver

    n, m = B.shape
    x = casadi.SX.sym("G", m * n)
    closed = [[float(A[i, j]) - sum(float(B[i, k]) * x[k * n + j] for k in range(m))
               for j in range(n)] for i in range(n)]
    coeffs = [c / frequency ** k for k, c in enumerate(characteristic_coefficients(closed))]
    alpha, zeta, radius = region
    values, _ = region_conditions(coeffs, alpha / frequency, zeta, radius / frequency)
    g = casadi.vertcat(*values)
    p = casadi.SX.sym("p", g.shape[0] + 1)
    f = casadi.sumsqr(x) / p[0]
    conditions = casadi.Function("conditions", [x], [g])
    solver = ipopt_solver("min_norm_gain", {"x": x, "p": p, "f": f, "g": g / p[1:]},
                          tol=1e-12, max_iter=400, constr_viol_tol=1e-10)
    return solver, conditions


def pole_frequency(A, B, G):
    """Geometric mean of the closed-loop poles' moduli, rad/s: the time scale in which the
    searches work, so that the poles are of order one."""
    poles = np.linalg.eigvals(A - B @ np.asarray(G, float))
    return float(np.exp(np.mean(np.log(np.maximum(np.abs(poles), 1e-300)))))


class GainProblem:
    """Minimum ``||G||_F`` with every pole of ``A - BG`` in a region, any number of inputs."""

    def __init__(self, A, B, reference):
        self.A, self.B = A, B
        self.reference = np.asarray(reference, float).ravel()
        self.frequency = pole_frequency(A, B, reference)
        self._solvers = {}

    def local(self, G0, region):
        """IPOPT from the gain ``G0``: ``(norm, G, True)`` (converged) or ``None`` when it
        found no point."""
        key = tuple(region)
        if key not in self._solvers:
            self._solvers[key] = _gain_solver(self.A, self.B, region, self.frequency)
        solver, conditions = self._solvers[key]
        # objective and conditions scaled by their values at the reference gain, the
        # same for every start (a start's own values would loosen IPOPT's tolerance)
        x0 = np.asarray(G0, float).ravel()
        ref = self.reference
        scale = np.abs(np.asarray(conditions(ref)).ravel())
        p = [max(float(ref @ ref), 1e-300), *np.maximum(scale, 1e-12 * scale.max())]
        try:
            sol = solver(x0=x0, p=p, lbg=0.0, ubg=np.inf)
        except RuntimeError:
            return None
        if not solver.stats()["success"]:
            return None
        G = np.asarray(sol["x"]).reshape(self.B.shape[1], -1)
        # coalescing poles at the optimum split by ~sqrt(IPOPT's tolerance) in float64
        if not in_region_all(np.linalg.eigvals(self.A - self.B @ G), region, LOCAL_TOL):
            return None
        return float(np.linalg.norm(G)), G, True


def _eigen_solver(A, B, region, pairs):
    """IPOPT on closed-loop poles and input directions (several inputs).

    Every gain with distinct closed-loop poles ``lambda_i`` is ``G = H V^-1``
    with ``v_i = (A - lambda_i I)^-1 B h_i`` (so ``(A - BG) v_i = lambda_i v_i``) for
    some input directions ``h_i`` (Moore 1976; the parametrisation of robust
    placement, Kautsky, Nichols & Van Dooren 1985). In these variables the region
    is a set of simple bounds and two smooth inequalities per complex pair, and the
    objective ``||H V^-1||_F^2`` is smooth while V is invertible. ``pairs`` complex
    pairs ``sigma ± j omega`` (their directions ``hr ± j hi``), ``n - 2 pairs`` real
    poles; each direction normalised (``|h| = 1``, and ``hr . hi = 0`` for a pair:
    the scale and phase of an eigenvector are free). ``A`` and ``B`` come in time
    scaled so that the poles are of order one.
    """
    import casadi

    from .nlp import ipopt_solver

    n, m = B.shape
    real = n - 2 * pairs
    x = casadi.SX.sym("x", real + 2 * pairs + m * n)
    r, sigma, omega = x[:real], x[real:real + pairs], x[real + pairs:real + 2 * pairs]
    h = x[real + 2 * pairs:]
    A_, B_, I = casadi.DM(A), casadi.DM(B), casadi.DM.eye(n)
    columns, directions, g = [], [], []
    for i in range(real):
        hi = h[i * m:(i + 1) * m]
        columns.append(casadi.solve(A_ - r[i] * I, B_ @ hi))
        directions.append(hi)
        g.append(casadi.dot(hi, hi) - 1.0)
    for j in range(pairs):
        start = real * m + 2 * j * m
        hr, hi = h[start:start + m], h[start + m:start + 2 * m]
        block = casadi.vertcat(casadi.horzcat(A_ - sigma[j] * I, omega[j] * I),
                               casadi.horzcat(-omega[j] * I, A_ - sigma[j] * I))
        v = casadi.solve(block, casadi.vertcat(B_ @ hr, B_ @ hi))
        columns += [v[:n], v[n:]]
        directions += [hr, hi]
        g += [casadi.dot(hr, hr) + casadi.dot(hi, hi) - 1.0, casadi.dot(hr, hi)]
    equalities = len(g)
    alpha, zeta, radius = region
    for j in range(pairs):
        g.append(sigma[j] ** 2 + omega[j] ** 2 - radius ** 2)
        if zeta > 0:
            g.append(zeta * omega[j] + np.sqrt(1.0 - zeta ** 2) * sigma[j])
    V, H = casadi.horzcat(*columns), casadi.horzcat(*directions)
    G = casadi.solve(V.T, H.T).T
    f = casadi.sumsqr(G)
    solver = ipopt_solver("min_norm_eigen", {"x": x, "f": f, "g": casadi.vertcat(*g)},
                          tol=1e-12, max_iter=400, constr_viol_tol=1e-10)
    lbx = [-radius] * (real + pairs) + [1e-9 * radius] * pairs + [-np.inf] * (m * n)
    ubx = [-alpha] * (real + pairs) + [radius] * pairs + [np.inf] * (m * n)
    lbg = [0.0] * equalities + [-np.inf] * (len(g) - equalities)
    return solver, casadi.Function("gain", [x], [G]), (lbx, ubx, lbg, [0.0] * len(g))


def eigen_start(A, B, G0, region):
    """``(pairs, x0)`` of :func:`_eigen_solver` from a gain: the poles of A - B G0 (moved
    into the region), their eigenvectors and directions ``h = G0 v``, normalised."""
    alpha, zeta, radius = region
    n = B.shape[0]
    poles, vectors = np.linalg.eig(A - B @ G0)
    tiny = 1e-9 * max(radius, 1.0)
    real = [i for i in range(n) if abs(poles[i].imag) <= tiny]
    upper = [i for i in range(n) if poles[i].imag > tiny]
    if len(real) + 2 * len(upper) != n:
        return None
    r = [min(max(poles[i].real, -radius), -alpha) for i in real]
    h_real = []
    for i in real:
        hv = G0 @ vectors[:, i].real
        h_real += list(hv / max(np.linalg.norm(hv), 1e-300))
    sig, om, h_pair = [], [], []
    for i in upper:
        s = min(max(poles[i].real, -radius), -alpha)
        w = min(max(poles[i].imag, tiny), radius)
        if zeta > 0:
            w = min(w, -s * np.sqrt(1.0 - zeta ** 2) / zeta)
        sig.append(s)
        om.append(max(w, tiny))
        hv = G0 @ vectors[:, i]
        a, b = hv.real, hv.imag
        theta = 0.5 * np.arctan2(-2.0 * (a @ b), a @ a - b @ b)
        hv = hv * np.exp(1j * theta)
        hv = hv / max(np.linalg.norm(hv), 1e-300)
        h_pair += list(hv.real) + list(hv.imag)
    return len(upper), np.array(r + sig + om + h_real + h_pair)


class EigenProblem:
    """Minimum ``||G||_F`` over closed-loop poles and input directions (several inputs),
    the interface of :class:`GainProblem`."""

    def __init__(self, A, B, reference):
        self.frequency = pole_frequency(A, B, reference)
        self.A, self.B = A, B
        self._solvers = {}

    def local(self, G0, region):
        """IPOPT from the poles and directions of ``G0``: ``(norm, G, converged)`` or
        ``None``."""
        f = self.frequency
        scaled = (region[0] / f, region[1], region[2] / f)  # zeta has no time unit
        start = eigen_start(self.A / f, self.B / f, np.asarray(G0, float), scaled)
        if start is None:
            return None
        pairs, x0 = start
        key = (tuple(region), pairs)
        if key not in self._solvers:
            self._solvers[key] = _eigen_solver(self.A / f, self.B / f, scaled, pairs)
        solver, gain, (lbx, ubx, lbg, ubg) = self._solvers[key]
        try:
            sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        except RuntimeError:
            return None
        # IPOPT rarely converges here: the minimum has coalescing poles, where V is
        # singular. Its last point is a candidate whatever the status, if its gain is
        # finite and in the region: the margins and the 40-digit check judge it
        G = np.asarray(gain(sol["x"]))
        if not np.all(np.isfinite(G)) or not in_region_all(
                np.linalg.eigvals(self.A - self.B @ G), region, LOCAL_TOL):
            return None
        return float(np.linalg.norm(G)), G, bool(solver.stats()["success"])


class MultiInputProblem:
    """Several inputs: the better of :class:`GainProblem` (G under the region conditions)
    and :class:`EigenProblem` (poles and input directions) from each start."""

    def __init__(self, A, B, reference):
        self.gain, self.eigen = GainProblem(A, B, reference), EigenProblem(A, B, reference)

    def local(self, G0, region):
        """The better of the two searches from ``G0``: ``(norm, G, converged)`` or
        ``None``."""
        found = [f for f in (self.gain.local(G0, region), self.eigen.local(G0, region))
                 if f is not None]
        return min(found, key=lambda f: f[0]) if found else None

    def best(self, starts, region):
        """Best point over the starting gains, an unconverged one polished by the search
        on G (whose conditions stay smooth where poles coalesce): ``(norm, G,
        converged)``."""
        found = [f for f in (self.local(G0, region) for G0 in starts) if f is not None]
        if not found:
            raise SolverError("IPOPT found no gain with every pole in the region")
        best = min(found, key=lambda f: f[0])
        if not best[2]:
            polished = self.gain.local(best[1], region)
            if polished is not None and polished[0] <= best[0]:
                best = polished
        return best


def _random_gains(A, B, G_start, region, count, rng):
    """Starting gains: half the LMI gain with random factors, half placed random poles."""
    from .placement import place_poles

    out = [G_start * rng.uniform(0.1, 2.0, G_start.shape) for _ in range(count // 2)]
    for poles in random_pole_sets(A.shape[0], region, count - len(out), rng):
        try:
            out.append(place_poles(A, B, poles)[0])
        except RedesignError:   # a random pole repeated more often than rank(B)
            continue
    return out


def min_norm_region_gain(A: ArrayLike, B: ArrayLike, alpha: float, zeta: float, radius: float,
                         G_start: ArrayLike, margin: float | None = None, seed: int = 0,
                         random_starts: int = 8, samples: int = 20000) -> dict[str, Any]:
    """The minimum-norm gain with every pole in the region, verified by multistart.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    alpha, zeta, radius : float
        The region (1/s, -, rad/s), as in :func:`redesign.design.placement.region_placement`.
    G_start : array_like, shape (m, n)
        A gain with every pole in the region (the LMI design): a start, and
        the bound the optimum must beat.
    margin : float, optional
        Relative contraction of the region for the design (:func:`contracted_region`).
        Default: the smallest of :data:`MARGINS` whose exported float64 gain
        has every 40-digit pole strictly inside the original region.
    seed : int
        Seed of the verification's random starts and samples.
    random_starts : int
        Random starts of the verification multistart (per structure for one input).
    samples : int
        Random pole sets scored by the verification (one input).

    Returns
    -------
    dict
        ``G`` (m, n) float64, ``norm`` (``||G||_F`` of that G), ``infimum``
        (the norm at margin 0), ``margin``, ``poles`` (40-digit poles of
        ``A - BG``, as complex), ``inside`` (all strictly in the region),
        ``structure`` (text), ``verification`` (dict: ``best`` norm found,
        ``checked`` (what was run), ``refuted`` (something beat the design
        by :data:`BETTER`), ``conclusive`` (at least :data:`MIN_CONVERGED`
        runs converged)) and ``method``.
    """
    A = np.asarray(A, float)
    B = np.asarray(B, float)
    G_start = np.atleast_2d(np.asarray(G_start, float))
    n, m = B.shape
    original = (alpha, zeta, radius)
    search_rng, check_rng = (np.random.default_rng(s) for s in
                             np.random.SeedSequence(seed).spawn(2))
    single = m == 1
    problem: Any = (PoleProblem if single else MultiInputProblem)(A, B, G_start)

    # the infimum: a multistart over the original region; the margins continue from it
    if single:
        starts = [np.linalg.eigvals(A - B @ G_start), np.linalg.eigvals(A),
                  *random_pole_sets(n, original, random_starts, search_rng)]
        infimum, infimum_poles, pairs = problem.best(starts, original)
        infimum_G = gains_from_poles(problem.T, problem.open_loop, infimum_poles[None])
    else:
        starts = [G_start, *_random_gains(A, B, G_start, original, random_starts, search_rng)]
        infimum, infimum_G, stationary = problem.best(starts, original)
        infimum_poles = None

    for mu in (MARGINS if margin is None else (margin,)):
        region = contracted_region(alpha, zeta, radius, mu)
        if mu == 0.0:
            G, design_poles = infimum_G, infimum_poles
        elif single:
            _, design_poles, _ = problem.best([infimum_poles], region, structures=[pairs])
            G = gains_from_poles(problem.T, problem.open_loop, design_poles[None])
        else:
            _, G, stationary = problem.best([infimum_G, G_start], region)
            design_poles = None
        G = G.reshape(m, n)
        poles, inside = poles_inside(A, B, G, original)
        if inside:
            break
    norm = float(np.linalg.norm(G))
    # the best norm seen over the original region: a design in a contracted region that
    # beats the margin-0 multistart lowers it (several inputs: the searches are local)
    infimum = min(infimum, norm)

    # verification: local optima from fresh random starts and (one input) random
    # samples, in the same contracted region; none may beat the design by BETTER
    if single:
        found = [problem.local(s, k, region)
                 for s in random_pole_sets(n, region, random_starts, check_rng)
                 for k in range(n // 2 + 1)]
        sets = random_pole_sets(n, region, samples, check_rng)
        keep = np.array([in_region_all(s, region) for s in sets])
        sampled = float(problem.norms(sets[keep]).min()) if keep.any() else np.inf
        converged = [f[0] for f in found if f]
        best = min([sampled, *converged])
        checked = (f"{len(converged)} of {len(found)} IPOPT runs from random pole sets "
                   f"converged; {int(keep.sum())} random pole sets scored")
    else:
        found = [problem.local(G0, region)
                 for G0 in _random_gains(A, B, G_start, region, 2 * random_starts, check_rng)]
        # any gain in the region refutes a larger design; only converged runs confirm it
        converged = [f[0] for f in found if f and f[2]]
        best = min((f[0] for f in found if f), default=np.inf)
        checked = (f"{len(converged)} of {len(found)} IPOPT runs from perturbed LMI gains "
                   f"and placed random poles converged in the region, "
                   f"{sum(1 for f in found if f)} ended in it")
    refuted = bool(best < norm * (1.0 - BETTER))
    conclusive = len(converged) >= MIN_CONVERGED
    return {"G": G, "norm": norm, "infimum": infimum, "margin": float(mu), "poles": poles,
            "inside": inside, "design_poles": design_poles, "stationary": single or stationary,
            "structure": describe_structure(poles if design_poles is None else design_poles,
                                            region),
            "verification": {"best": float(best), "checked": checked, "refuted": refuted,
                             "conclusive": conclusive},
            "method": ("IPOPT on the closed-loop poles, gain by eq. 2-37" if single
                       else "IPOPT on G under the region conditions and on the closed-loop "
                            "poles with their input directions (G = H V^-1), from the LMI "
                            "gain and placed random poles")}


def describe_structure(poles, region, rel=1e-4):
    """Which poles lie on which side of the region, e.g. ``"4 poles at -1.02 on Re s = -alpha"``."""
    alpha, zeta, radius = region
    poles = np.asarray(poles, complex)
    parts, used = [], np.zeros(poles.size, bool)
    for i, z in enumerate(poles):
        if used[i] or z.imag < -rel * max(1, abs(z)):
            continue
        same = (np.abs(poles - z) <= 1e-4 * max(1.0, abs(z))) & ~used
        used |= same
        if z.imag > rel * max(1, abs(z)):
            used |= np.abs(poles - np.conj(z)) <= 1e-4 * max(1.0, abs(z))
        sides = []
        scale = rel * max(1.0, abs(z))
        if abs(z.real + alpha) <= scale:
            sides.append("Re s = -alpha")
        if zeta > 0 and abs(-z.real - zeta * abs(z)) <= scale:
            sides.append("damping = zeta")
        if abs(abs(z) - radius) <= scale:
            sides.append("|s| = radius")
        where = f"{z.real:.6g}" + (f" ± {abs(z.imag):.6g}j" if abs(z.imag) > scale else "")
        count = int(same.sum())
        noun = "pair" if abs(z.imag) > scale else "pole"
        parts.append(f"{count} {noun}{'s' if count > 1 else ''} at {where}"
                     + (f" on {' and '.join(sides)}" if sides else " inside"))
    return "; ".join(parts)
