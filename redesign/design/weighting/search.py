"""Global search for the minimum-radius weighting under a gain limit (single input).

Without a gain limit the optimal weighting is known in closed form
(:func:`.weighting.exact_min_radius_weighting`). With one (``|G_W,j| <=
limit``) the optimum is usually on the limit, and local searches from a few
starts miss it. This module searches the whole admissible set instead, in
coordinates where it is small and well scaled:

* The redesigned gains are exactly the G with ``G v = 1``, ``v = D^-1 theta``
  (``D - theta G = D (I - v G)`` is singular, so some H matches it). The
  closed-loop coefficients ``c = c_ol + Q G`` are affine in G, so the
  achievable polynomials form a hyperplane ``w' c = w0`` of coefficient
  space, of dimension n - 1.
* A polynomial with every root in the unit disc has ``|c_k| <= C(n, k)``, so
  the stable part of the hyperplane is bounded; the gain limit cuts it by
  slabs ``|G_j(c)| <= limit``.
* The slabs are thin in some directions (the LST's G_1 limit is a slab 0.02
  wide in coefficient units). The grid is laid in a frame whose first axes
  are the normals of the thinnest slabs, over the bounding box of the
  admissible polytope (one linear programme per axis), so that the grid
  resolves every slab.

The best grid points are refined by Nelder-Mead with an exact (L1) penalty on
the gain limit; the caller polishes the best onto its root coalescence
(:mod:`.polish`).
"""

from math import comb

import numpy as np

from ...analysis.stability import polynomial_roots
from . import column_scaling

#: Grid points of the search (split evenly over the n - 1 axes).
POINTS = 40 ** 3
#: Grid points refined by Nelder-Mead.
REFINED = 3


def _affine_family(mats):
    """c_ol, Q (c = c_ol + Q G) and the hyperplane (w, w0) of achievable coefficients."""
    phi, theta = mats["phi"], mats["theta"][:, 0]
    n = phi.shape[0]
    c_ol = np.real(np.poly(phi))[1:]
    Q = np.stack([np.real(np.poly(phi - np.outer(theta, e)))[1:] - c_ol for e in np.eye(n)], 1)
    Qi = np.linalg.inv(Q)
    v = np.linalg.solve(mats["D"], theta)
    w = Qi.T @ v  # G v = 1  <=>  v' Qi (c - c_ol) = 1
    return c_ol, Qi, w, 1.0 + w @ c_ol


def _frame(normals, dim):
    """Orthonormal rows: the given normals (thinnest slab first), completed to ``dim``."""
    frame = []
    for a in list(normals) + list(np.eye(dim)):
        for f in frame:
            a = a - (a @ f) * f
        if np.linalg.norm(a) > 1e-8 and len(frame) < dim:
            frame.append(a / np.linalg.norm(a))
    return np.array(frame)


def _polytope_grid(A_ub, b_ub, normals, points):
    """Grid points y with ``A_ub y <= b_ub``, laid in a frame led by ``normals``."""
    from scipy.optimize import linprog

    dim = A_ub.shape[1]
    frame = _frame(normals, dim)
    ends = []
    for f in frame:
        lo = linprog(f, A_ub=A_ub, b_ub=b_ub, bounds=[(None, None)] * dim)
        hi = linprog(-f, A_ub=A_ub, b_ub=b_ub, bounds=[(None, None)] * dim)
        if lo.status != 0 or hi.status != 0:  # empty (or unbounded: not for these sets)
            return np.zeros((0, dim))
        ends.append((lo.fun, -hi.fun))
    per_axis = max(3, int(round(points ** (1.0 / dim))))
    axes = [np.linspace(lo, hi, per_axis) for lo, hi in ends]
    Y = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, dim) @ frame
    return Y[np.all(Y @ A_ub.T <= b_ub + 1e-12 * (1 + np.abs(b_ub)), axis=1)]


def _thinnest_first(Ag):
    norms = np.linalg.norm(Ag, axis=1)
    return [Ag[j] / norms[j] for j in np.argsort(-norms) if norms[j] > 0]


def limited_weighting_candidates(mats, limit, free_gains=None, points=POINTS,
                                 refined=REFINED):
    """The best admissible weightings of grids over the gain-limited set, refined.

    Parameters
    ----------
    mats : dict
        From :func:`redesign.design.digital.redesign_matrices` (single input).
    limit : float
        Every |G_W,j| <= limit.
    free_gains : array_like, shape (n,), optional
        Gains of the optimum without the limit: each gain it takes beyond the
        limit names a face ``G_j = +-limit`` searched on its own (one
        dimension fewer, so a finer grid), where such optima usually lie.
    points : int
        Grid size of the whole set and of each face.
    refined : int
        How many of the best grid points Nelder-Mead refines, per grid.

    Returns
    -------
    dict
        ``H`` (k, n) unit weightings, best first, ``radius`` (k,) their
        float64 radii (roots of L H), ``grid_best`` (the best grid radius),
        ``grid_points`` (admissible points evaluated).
    """
    from scipy.linalg import lstsq, null_space

    from ...analysis import search_kernel
    from . import characteristic_map, radii_for_weightings

    c_ol, Qi, w, w0 = _affine_family(mats)
    n = c_ol.size
    N = null_space(w[None, :])  # the hyperplane: c = c0 + N y
    c0 = w * w0 / (w @ w)
    bound = np.array([comb(n, k) for k in range(1, n + 1)], float)
    Ag, bg = Qi @ N, Qi @ (c0 - c_ol)  # G = Ag y + bg
    A_ub = np.vstack([Ag, -Ag, N, -N])
    b_ub = np.concatenate([limit - bg, limit + bg, bound - c0, bound + c0])
    # grids: the whole set, then each face the unlimited optimum crosses (y = y0 + P z)
    grids = [(np.zeros(n - 1), np.eye(n - 1))]
    for j, g in enumerate(np.ravel(free_gains) if free_gains is not None else []):
        if abs(g) > limit and n > 2:
            y0 = lstsq(Ag[j][None, :], [np.sign(g) * limit - bg[j]])[0]
            grids.append((y0, null_space(Ag[j][None, :])))
    L = characteristic_map(mats)
    companion = search_kernel.companion_workspace(n)
    found, best, count = [], np.inf, 0
    for y0, P in grids:
        Z = _polytope_grid(A_ub @ P, b_ub - A_ub @ y0, _thinnest_first(Ag @ P), points)
        if not len(Z):
            continue
        C = c0 + (y0 + Z @ P.T) @ N.T
        rho = np.abs(polynomial_roots(np.hstack([np.ones((len(C), 1)), C]))).max(axis=1)
        best, count = min(best, float(rho.min())), count + len(Z)
        # the root radius on the face plus 10x the relative gain excess, by the compiled
        # Nelder-Mead (search_kernel.face_radius)
        vectors = tuple(np.ascontiguousarray(a, float) for a in (y0, c0, bg))
        matrices = tuple(np.ascontiguousarray(a, float) for a in (P, N, Ag)) + (companion,)
        for k in np.argsort(rho)[:refined]:
            x, _, _, _ = search_kernel.nelder_mead(search_kernel.FACE, vectors, matrices,
                                                   float(limit), np.array(Z[k], float), 1e-11,
                                                   1e-13, 3000)
            H = _weighting(L, c0 + N @ (y0 + P @ x))
            found.append((float(radii_for_weightings(L, H[None, :])[0]), H))
    found.sort(key=lambda item: item[0])
    return {"H": np.array([h for _, h in found]).reshape(len(found), n),
            "radius": np.array([r for r, _ in found]), "grid_best": best,
            "grid_points": count}


def _weighting(L, c):
    """A weighting H whose loop has the monic coefficients ``c``: ``L H = (theta' H) [1, c]``,
    i.e. the null vector of ``L[1:] - c theta'`` (no inverse of the near-singular D)."""
    M = L[1:] - np.outer(c, L[0])
    S = column_scaling(M)
    _, _, vt = np.linalg.svd(M * S[None, :])
    h = vt[-1] * S
    return h / np.linalg.norm(h)
