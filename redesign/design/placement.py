"""Pole placement: exact (phase-variable / Ackermann) and by LMI regions.

Exact single-input placement follows Kuo & Singh 1974, eq. 2-35 ... 2-37: in
phase-variable coordinates the closed-loop characteristic polynomial is
``s^n + (a_1 + H_{n-1}) s^{n-1} + ... + (a_n + H_0)``, so ``H_k = d_{n-k} -
a_{n-k}`` for the desired coefficients ``d``, and ``G = H T``
(:mod:`redesign.analysis.canonical`).

Region placement finds a gain whose closed-loop poles all lie in
``{Re s <= -alpha} ∩ {|s| <= radius} ∩ {damping >= zeta}``, an LMI region
(Chilali & Gahinet 1996), with the smallest bound on ``||G||_2``.

References
----------
M. Chilali and P. Gahinet, "H-infinity design with pole placement
constraints: an LMI approach", IEEE Trans. Automat. Control 41 (1996) 358-367.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..analysis.canonical import phase_variable_form
from ..errors import DimensionError, InfeasibleDesignError, ParameterError, SolverError


def check_pole_set(poles, n):
    """Complex poles as an array; conjugate pairs complete, ``n`` of them."""
    poles = np.asarray(poles, dtype=complex).ravel()
    if poles.size != n:
        raise DimensionError(f"need {n} poles; got {poles.size}")
    if not np.all(np.isfinite(poles)):
        raise ParameterError("poles must be finite")
    rest = list(poles[np.abs(poles.imag) > 0])
    while rest:
        z = rest.pop()
        partner = [i for i, w in enumerate(rest) if abs(w - np.conj(z)) <= 1e-9 * max(1, abs(z))]
        if not partner:
            raise ParameterError(f"pole {z.real:g}{z.imag:+g}j has no conjugate in the set")
        rest.pop(partner[0])
    return poles


def pole_scale(poles):
    """The modulus of the largest pole of a set (1 for an empty or all-zero set): the
    unit in which placement errors are measured, so that they do not depend on the
    units of time."""
    largest = float(np.max(np.abs(np.asarray(poles, complex)), initial=0.0))
    return largest if largest > 0 else 1.0


#: Poles nearer the origin than this fraction of :func:`pole_scale` have their errors
#: measured against it rather than against their own modulus.
NEAR_ORIGIN = 1e-3


def largest_multiplicity(poles, rel=1e-9):
    """How often the most repeated pole of a set occurs (poles within ``rel`` of their
    modulus, or of ``NEAR_ORIGIN`` times the set's scale, count as equal)."""
    poles = np.asarray(poles, complex).ravel()
    floor = NEAR_ORIGIN * pole_scale(poles)
    return max((int(np.sum(np.abs(poles - p) <= rel * max(floor, abs(p)))) for p in poles),
               default=0)


def pole_tolerance(poles, coefficient_error=1e-15):
    """Relative pole error to accept after an exact placement of ``poles``.

    A simple root moves by about the relative error of the characteristic
    coefficients, far below 1e-6 for the plants here; a root of multiplicity
    m moves by the m-th root of it. The bound is therefore
    ``max(1e-6, 10 * coefficient_error**(1/m))``: with coefficients right to
    1e-9, 2e-2 for a fourfold root.
    """
    m = max(largest_multiplicity(poles), 1)
    return max(1e-6, 10.0 * max(coefficient_error, 1e-16) ** (1.0 / m))


def pole_set_distance(achieved, target):
    """Largest relative distance between two pole sets matched greedily.

    Each achieved pole is paired with the nearest unused target pole; the
    distance is relative to ``max(|target|, NEAR_ORIGIN * pole_scale(target))``.
    """
    rest = list(np.asarray(target, complex).ravel())
    floor = NEAR_ORIGIN * pole_scale(rest)
    worst = 0.0
    for z in sorted(np.asarray(achieved, complex).ravel(), key=lambda z: (z.real, z.imag)):
        j = int(np.argmin([abs(z - w) for w in rest]))
        worst = max(worst, abs(z - rest[j]) / max(floor, abs(rest[j])))
        rest.pop(j)
    return float(worst)


def placement_errors(A, B, G, poles):
    """How well the float64 gain ``G`` places ``poles``, judged in 40 digits.

    The characteristic polynomial of A - BG is formed from the exact float64 numbers in
    ball arithmetic (:func:`redesign.analysis.extended.feedback_coefficients`), so the
    errors are those of the gain itself, not of a float64 eigenvalue routine (the
    companion-like loops of a chain of integrators have eigenvalues that float64 cannot
    resolve although the gain is exact).

    Returns
    -------
    achieved : ndarray of complex
        The 40-digit poles of A - BG, rounded to complex128.
    coefficient_error : float
        Largest error of the characteristic coefficients with the poles scaled by
        :func:`pole_scale` (s -> s / scale, so every coefficient of the target is of
        order 1), relative to ``max(1, |target coefficient|)``.
    pole_error : float
        :func:`pole_set_distance` of the achieved poles from the target.
    """
    from ..analysis.extended import DIGITS, feedback_coefficients, polynomial_roots

    import mpmath

    poles = np.asarray(poles, complex).ravel()
    coeffs = feedback_coefficients(A, B, G)
    with mpmath.workdps(DIGITS):
        scale = mpmath.mpf(pole_scale(poles))
        target = [mpmath.mpf(1)]
        for w in poles:  # multiply out prod (s - w/scale)
            w = mpmath.mpc(w.real, w.imag) / scale
            target = [a - w * b for a, b in zip(target + [0], [0] + target)]
        error = max(abs(c / scale ** k - mpmath.re(d)) / max(1, abs(d))
                    for k, (c, d) in enumerate(zip(coeffs, target)))
        achieved = np.array([complex(z) for z in polynomial_roots(coeffs)])
    return achieved, float(error), pole_set_distance(achieved, poles)


def place_phase_variable(A, B, poles):
    """Exact single-input pole placement through the phase-variable form.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, 1)
    poles : array_like of complex, length n
        Desired closed-loop poles (conjugate pairs complete).

    Returns
    -------
    G : ndarray, shape (1, n)
        Physical-state gain, ``u = -G x``.
    H : ndarray, shape (1, n)
        Phase-variable gain ``[H_0, ..., H_{n-1}]`` (eq. 2-37).
    T : ndarray, shape (n, n)
        ``y = T x``, with ``G = H T``.
    """
    from ..analysis.canonical import physical_gain

    T, _, _, open_loop = phase_variable_form(A, B)
    n = T.shape[0]
    desired = np.real(np.poly(check_pole_set(poles, n)))
    H = np.array([[desired[n - k] - open_loop[n - k] for k in range(n)]])
    return physical_gain(H, T), H, T


#: Relative contractions of the region (:func:`~redesign.design.region.contracted_region`)
#: the LMIs are solved for, smallest first, until the gain's poles are inside the region.
LMI_MARGINS = (0.0, 1e-3, 1e-2, 5e-2)
#: Cap on X of the feasibility LMIs (identity-Gramian coordinates, where X ~ I).
X_CAP = 1e3


def region_placement(A: ArrayLike, B: ArrayLike, alpha: float, zeta: float,
                     radius: float) -> dict[str, Any]:
    """A gain with every closed-loop pole in an LMI region (convex feasibility).

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    alpha : float
        Decay rate: ``Re s <= -alpha`` (1/s, >= 0).
    zeta : float
        Minimum damping ratio, in [0, 1).
    radius : float
        Largest pole modulus (rad/s, > alpha).

    Returns
    -------
    dict
        ``G`` (m, n), ``solver_status``, ``margin`` (the contraction the
        LMIs were solved for, one of :data:`LMI_MARGINS`) and ``problem``
        ("smallest gain bound", or "feasibility" where that stalled).

    Raises
    ------
    InfeasibleDesignError
        No gain places the poles in the region (or the solver proves none).
    SolverError
        Clarabel gave no verdict, or no margin gave a gain whose poles are
        strictly inside the region.

    Notes
    -----
    With ``X > 0`` and ``Y = G X`` and ``M = A X - B Y`` (so that the closed
    loop ``A - BG`` is similar to ``M X^-1``), the region is (Chilali &
    Gahinet 1996)::

        M + M' + 2 alpha X < 0
        [[-radius X, M], [M', -radius X]] < 0
        [[sin(t)(M + M'), cos(t)(M - M')], [cos(t)(M' - M), sin(t)(M + M')]] < 0,
        t = arccos(zeta)

    and minimising ``k`` with ``[[k I, Y], [Y', X]] >= 0`` keeps the gain
    small (``G X G' <= k``). The LMIs are solved in the coordinates where the
    closed loop of :func:`reference_gain` has identity controllability
    Gramian (:func:`~redesign.design.lqr.gramian_coordinates`): in the
    physical or diagonally balanced LST coordinates Clarabel reports this
    feasible region infeasible. The result is a feasible point, not a
    minimum-norm gain (the norm is nonconvex in X, Y): it is the start of
    :func:`min_norm_region_gain`.

    Where Clarabel stalls on minimising ``k`` (InsufficientProgress, seen on a
    5-state, 2-input plant), the LMIs are solved as a feasibility problem
    instead (``problem`` says which), whose interior-point solution lies well
    inside the region; its gain is larger, and only the start of the
    minimum-norm search.

    Minimising ``k`` drives the poles onto the region's boundary, and
    Clarabel ends these problems "optimal_inaccurate" (its duality gap stalls
    near 1e-6): the LST's two slow poles land 2e-4 on either side of
    ``Re s = -alpha`` depending on the CPU's rounding. So the gain is
    accepted only if its 40-digit poles are strictly inside the region;
    otherwise the LMIs are solved again for the region contracted by the
    next of :data:`LMI_MARGINS`. The verdict "infeasible" is the one for
    the region itself (margin 0).
    """
    from .lqr import gramian_coordinates
    from .region import contracted_region, poles_inside

    A = np.asarray(A, float)
    B = np.asarray(B, float)
    if not 0.0 <= zeta < 1.0:
        raise ParameterError(f"zeta must be in [0, 1); got {zeta}")
    if not 0.0 <= alpha < radius:
        raise ParameterError(f"need 0 <= alpha < radius; got alpha {alpha}, radius {radius}")
    try:
        L, sigma = gramian_coordinates(A, B, reference_gain(A, B, alpha, zeta, radius))
    except ParameterError as exc:
        raise SolverError(f"no well-conditioned coordinates for this region ({exc}); "
                          "a narrower region (smaller radius) avoids it") from None
    Li = np.linalg.inv(L)
    As = Li @ A @ L
    Bs = Li @ B * sigma
    for margin in LMI_MARGINS:
        region = contracted_region(alpha, zeta, radius, margin)
        problem = "smallest gain bound"
        try:
            Gs, status = _region_lmi(As, Bs, *region)
        except InfeasibleDesignError:
            if margin == 0.0:
                raise
            break  # the contraction removed every gain: the margin-0 gain is all there is
        except SolverError:  # the bound's minimisation stalled: a central feasible point
            problem = "feasibility"
            try:
                Gs, status = _region_lmi(As, Bs, *region, bound_gain=False)  # type: ignore[misc]
            except InfeasibleDesignError:  # X is capped there: not a proof
                raise SolverError("region-placement SDP: Clarabel made no progress on the "
                                  "gain bound, and found no feasible point with X <= "
                                  f"{X_CAP:g} I") from None
        G = sigma * Gs @ Li
        if poles_inside(A, B, G, (alpha, zeta, radius))[1]:
            return {"G": G, "solver_status": status, "margin": margin, "problem": problem}
    raise SolverError("region-placement SDP: no LMI gain (region contracted by up to "
                      f"{margin:g}) has every pole strictly inside the region; Clarabel "
                      f"returned {status}")


def _region_lmi(As, Bs, alpha, zeta, radius, bound_gain=True):
    """The LMIs of :func:`region_placement` in its coordinates: ``(G, status)``.

    With ``bound_gain`` the gain bound ``k`` is minimised; without, the LMIs are
    a feasibility problem with ``X <= X_CAP I`` (they are homogeneous in X, Y:
    the cap bounds the set, so the interior-point method ends at a central point
    of it, well inside the region).

    Raises
    ------
    InfeasibleDesignError, SolverError
        As :func:`region_placement`.
    """
    import cvxpy as cp

    from .lqr import _solve

    n, m = Bs.shape
    X = cp.Variable((n, n), symmetric=True)
    Y = cp.Variable((m, n))
    k = cp.Variable()
    M = As @ X - Bs @ Y
    theta = np.arccos(zeta)
    eps = 1e-7
    I2n = np.eye(2 * n)
    lmis = [
        M + M.T + 2.0 * alpha * X << -eps * np.eye(n),
        cp.bmat([[-radius * X, M], [M.T, -radius * X]]) << -eps * I2n,
        cp.bmat([[np.sin(theta) * (M + M.T), np.cos(theta) * (M - M.T)],
                 [np.cos(theta) * (M.T - M), np.sin(theta) * (M + M.T)]]) << -eps * I2n,
        X >> 1e-3 * np.eye(n),
    ]
    if bound_gain:
        lmis.append(cp.bmat([[k * np.eye(m), Y], [Y.T, X]]) >> 0)
    else:
        lmis.append(X << X_CAP * np.eye(n))
    status = _solve(cp.Problem(cp.Minimize(k if bound_gain else 0), lmis))
    if status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
        raise InfeasibleDesignError("no state feedback puts every pole in the region "
                                    f"(alpha {alpha:g}, zeta {zeta:g}, radius {radius:g})")
    if status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        raise SolverError(f"region-placement SDP: Clarabel returned {status}")
    return Y.value @ np.linalg.inv(X.value), status


def reference_gain(A, B, alpha, zeta, radius):
    """A gain placing the poles well inside the region (sets the LMI coordinates).

    Poles on the real axis, spread geometrically between ``2 alpha + 1`` and
    half the radius, or up to ``max(100 (2 alpha + 1), 10 |eig A|_max)`` where the
    radius is larger (a radius that does not bind, 1e9 say, would otherwise ask for
    poles at 5e8 and a closed-loop Gramian singular to working precision); placed
    exactly for a single input, by ``control.place`` otherwise.
    """
    n = np.shape(A)[0]
    lo = min(2.0 * alpha + 1.0, 0.25 * radius)
    plant = float(np.abs(np.linalg.eigvals(np.asarray(A, float))).max(initial=0.0))
    hi = min(0.5 * radius, max(100.0 * lo, 10.0 * plant))
    return place_poles(A, B, -np.geomspace(lo, hi, n))[0]


def place_poles(A: ArrayLike, B: ArrayLike, poles: ArrayLike
                ) -> tuple[np.ndarray, np.ndarray | None]:
    """State feedback with the given closed-loop poles, any number of inputs.

    Single input: :func:`place_phase_variable` (exact, also returns H).
    Several inputs: ``control.place`` (scipy's robust Kautsky-Nichols / Tits-Yang
    method); the gain is not unique there and no phase-variable H exists.

    Returns
    -------
    G : ndarray, shape (m, n)
    H : ndarray or None
    """
    B = np.asarray(B, float)
    poles = check_pole_set(poles, np.shape(A)[0])
    if B.shape[1] == 1:
        G, H, _ = place_phase_variable(A, B, poles)
        return G, H
    import control

    # control.place needs B of full column rank (a zero or repeated column fails in
    # scipy): place with B V_r = U_r S_r, the independent input directions of
    # B = U S V^T, and map back by G = V_r K, so that B G = (B V_r) K.
    U, S, Vt = np.linalg.svd(B, full_matrices=False)
    rank = int(np.sum(S > S[0] * max(B.shape) * np.finfo(float).eps)) if S[0] > 0 else 0
    if rank == 0:
        raise ParameterError("B is zero: no input reaches the plant")
    if rank < B.shape[1]:
        K, H = place_poles(A, B @ Vt[:rank].T, poles)
        return Vt[:rank].T @ K, None
    if largest_multiplicity(poles) > rank:
        raise ParameterError(f"a pole repeated more than rank(B) = {rank} times cannot be "
                             "placed with several inputs by control.place; separate the "
                             "poles slightly")
    try:
        return np.atleast_2d(np.asarray(control.place(A, B, poles))), None
    except ValueError as exc:  # scipy's place_poles refuses (e.g. a pole it cannot reach)
        raise ParameterError(f"control.place cannot place these poles ({exc})") from None
