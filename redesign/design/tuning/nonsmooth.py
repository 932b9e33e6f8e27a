"""Minimisation of a nonsmooth, locally Lipschitz function: BFGS, then gradient sampling.

BFGS with an inexact (weak Wolfe) line search works well on nonsmooth functions such
as the maximum of eigenvalue real parts or of singular values: it converges, typically
linearly, to points where the function is not differentiable (Lewis & Overton 2013).
Its end point is then polished, and judged, by gradient sampling (Burke, Lewis &
Overton 2005): the gradients at points sampled in a ball of radius eps around x span a
convex hull whose smallest element d approximates the eps-steepest descent; when
||d|| is small for a small eps, x is approximately Clarke stationary. That ||d|| is the
stationarity measure reported.

References
----------
A. S. Lewis and M. L. Overton, "Nonsmooth optimization via quasi-Newton methods",
Mathematical Programming 141 (2013) 135-163.
J. V. Burke, A. S. Lewis and M. L. Overton, "A robust gradient sampling algorithm for
nonsmooth, nonconvex optimization", SIAM J. Optimization 15 (2005) 751-779.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Minimum:
    """The end of a run: ``x``, ``f``, iterations, evaluations, the stationarity measure
    (||d|| of gradient sampling at radius ``radius``) and why it stopped."""

    x: np.ndarray
    f: float
    iterations: int
    evaluations: int
    stationarity: float
    radius: float
    reason: str


def weak_wolfe(fg, x, f, g, d, c1=1e-4, c2=0.9, max_steps=40):
    """A step t along d with f(x + t d) <= f + c1 t g'd and g(x + t d)'d >= c2 g'd,
    by doubling and bisection (Lewis & Overton's line search). Returns (t, f, g, count)
    or None where no step decreases f.

    ``fg(x, gradient)`` gives ``(f, g)``, with g None when ``gradient`` is False: a trial
    step is first judged by f alone, and the gradient is computed only where the
    sufficient decrease holds (the curvature test needs it there only)."""
    slope = float(g @ d)
    if not slope < 0:
        return None
    lo, hi, t = 0.0, np.inf, 1.0
    best = None
    for count in range(1, max_steps + 1):
        ft, _ = fg(x + t * d, False)
        if np.isfinite(ft) and ft <= f + c1 * t * slope:
            ft, gt = fg(x + t * d, True)
        if not np.isfinite(ft) or ft > f + c1 * t * slope or gt is None:
            hi = t
        else:
            best = (t, ft, gt, count)
            if gt @ d >= c2 * slope:
                return best
            lo = t
        t = 2.0 * lo if not np.isfinite(hi) else 0.5 * (lo + hi)
        if hi - lo < 1e-16 * max(1.0, t):
            break
    return best


def bfgs(fg, x0, max_iter=400, f_tol=1e-9, window=5):
    """BFGS with the weak Wolfe line search from x0 (f(x0) finite; ``fg(x, gradient)`` as
    :func:`weak_wolfe` calls it); it stops when f fell
    by less than ``f_tol`` relative over the last ``window`` iterations. Returns
    ``(x, f, iterations, evaluations, reason)``."""
    x = np.asarray(x0, float).copy()
    f, g = fg(x, True)
    evaluations = 1
    n = x.size
    H = np.eye(n)
    if g is None or not np.isfinite(f):
        return x, f, 0, evaluations, "start not finite"
    history = [f]
    for it in range(1, max_iter + 1):
        d = -H @ g
        if not g @ d < 0:  # lost positive definiteness: restart with the gradient
            H = np.eye(n)
            d = -g
        step = weak_wolfe(fg, x, f, g, d)
        if step is None and not np.allclose(H, np.eye(n)):
            # the metric learnt so far misleads at a kink: start again from the gradient
            H = np.eye(n)
            d = -g
            step = weak_wolfe(fg, x, f, g, d)
        if step is None:
            return x, f, it, evaluations, "line search found no decrease"
        t, f_new, g_new, count = step
        evaluations += count
        s, y = t * d, g_new - g
        x, f, g = x + s, f_new, g_new
        history.append(f)
        sy = float(s @ y)
        if sy > 1e-300:
            if it == 1:
                H = np.eye(n) * sy / float(y @ y)
            rho = 1.0 / sy
            V = np.eye(n) - rho * np.outer(s, y)
            H = V @ H @ V.T + rho * np.outer(s, s)
        if len(history) > window and history[-window - 1] - f <= f_tol * abs(f) + 1e-300:
            return x, f, it, evaluations, "no further decrease"
    return x, f, max_iter, evaluations, "iteration limit"


def min_norm_in_hull(G):
    """The smallest-norm point of the convex hull of the rows of G (and its weights):
    an active-set solve of min ||G' lam||^2, lam >= 0, sum lam = 1 (Wolfe's method by
    projected Newton steps on the simplex)."""
    from scipy.optimize import minimize

    m = G.shape[0]
    if m == 1:
        return G[0].copy(), np.ones(1)
    Q = G @ G.T
    scale = max(float(np.abs(Q).max()), 1e-300)
    res = minimize(lambda lam: lam @ Q @ lam / scale, np.full(m, 1.0 / m),
                   jac=lambda lam: 2 * Q @ lam / scale, method="SLSQP",
                   bounds=[(0.0, 1.0)] * m,
                   constraints=[{"type": "eq", "fun": lambda lam: lam.sum() - 1.0,
                                 "jac": lambda lam: np.ones(m)}],
                   options={"ftol": 1e-15, "maxiter": 200})
    lam = np.clip(res.x, 0.0, None)
    lam /= lam.sum()
    return G.T @ lam, lam


def ball_points(x, radius, count, rng, scale=1.0):
    """``count`` points uniform in the ball of ``radius`` around x (coordinates multiplied
    by ``scale``)."""
    points = []
    for _ in range(count):
        v = rng.standard_normal(x.size)
        v *= radius * rng.random() ** (1.0 / x.size) / np.linalg.norm(v)
        points.append(x + v * scale)
    return points


def sampled_gradients(fg, x, radius, count, rng):
    """Gradients at x and at ``count`` points uniform in the ball of ``radius`` (finite
    ones only)."""
    points = [x, *ball_points(x, radius, count, rng)]
    grads = []
    for p in points:
        fp, gp = fg(p, True)
        if gp is not None and np.isfinite(fp):
            grads.append(gp)
    return np.array(grads)


def stationarity(fg, x, radius, rng, count=None):
    """Gradient sampling's measure at x: ``(||d||, d, gradients)``, d the smallest element
    of the hull of the gradients at x and at ``count`` points within ``radius`` (default
    2 n, as the iterations use; ||d|| inf and d None where none is finite)."""
    G = sampled_gradients(fg, x, radius, 2 * x.size if count is None else count, rng)
    if len(G) == 0:
        return np.inf, None, 0
    d, _ = min_norm_in_hull(G)
    return float(np.linalg.norm(d)), d, len(G)


def gradient_sampling(fg, x, f, radii=(1e-4, 1e-6), max_iter=5, seed=0,
                      tol=1e-6):
    """Gradient-sampling iterations from x at each sampling radius in turn (Burke, Lewis &
    Overton): step along -d (the min-norm element of the sampled gradients' hull) with an
    Armijo backtracking search, until ||d|| <= tol or no step decreases f. Returns
    ``(x, f, evaluations, ||d|| at the last radius)``."""
    rng = np.random.default_rng(seed)
    n = x.size
    evaluations = 0
    norm_d = np.inf
    for radius in radii:
        for _ in range(max_iter):
            measured, d, count = stationarity(fg, x, radius, rng)
            evaluations += 2 * n + 1
            if not count:
                break
            norm_d = measured
            if norm_d <= tol:
                break
            t, moved = 1.0, False
            while t > 1e-10:
                trial = x - t * d
                ft, _ = fg(trial, False)
                evaluations += 1
                if np.isfinite(ft) and ft < f - 1e-6 * t * norm_d ** 2:
                    x, f, moved = trial, ft, True
                    break
                t *= 0.5
            if not moved:
                break
    return x, f, evaluations, norm_d


def minimise(fg, x0, max_iter=100, seed=0):
    """BFGS from x0, polished by gradient sampling: a :class:`Minimum`."""
    x, f, iterations, evaluations, reason = bfgs(fg, x0, max_iter)
    if not np.isfinite(f):
        return Minimum(x, f, iterations, evaluations, np.inf, 0.0, reason)
    x, f, more, stationarity = gradient_sampling(fg, x, f, seed=seed)
    return Minimum(x, f, iterations, evaluations + more, stationarity, 1e-6, reason)
