"""Compiled integration of the LST friction loop over one segment of a hybrid run.

Between two events of :func:`redesign.models.lst.friction_sim.run` (a sampling
instant, a gimbal-rate reversal) the state y = [theta_V, omega_V, theta_G,
omega_G, z, T_GF] obeys::

    y[:5]' = P y + q,     T_GF' = gamma (T0 - d T_GF)^2 omega_G,

with the held input, command and friction torque folded into the affine part
(P, q) and the direction d = +-1 frozen. :func:`segment` integrates this from
one event to the next in compiled code:

* Dormand-Prince 5(4) with local extrapolation (Dormand & Prince 1980, J.
  Comput. Appl. Math. 6, 19-26, Table 2), the step-size control of Hairer,
  Norsett & Wanner, *Solving ODEs I*, 2nd ed., sec. II.4 (error norm eq. 4.11,
  safety 0.9, factors in [0.2, 10], no increase after a rejection) and their
  starting step (ibid., "Starting step size");
* between the ends of a step, the quintic Hermite interpolant of y, y' and
  y'' = J(y) y' at both ends (J the exact Jacobian), accurate to O(h^6): the
  states on the output grid and the event are read from it;
* the event: omega_G crossing zero against d (d omega_G from >= 0 to <= 0 over
  a step, the convention of ``scipy.integrate.solve_ivp`` with ``direction=-1``),
  located on the interpolant by the Illinois method to 4 eps (1 + |t|) s.

A one-step method restarts at no cost, which matters here: a sampled run is a
new initial-value problem every T seconds, and LSODA, which this replaces,
begins each with first-order steps. Compiled on first use and cached on disk
(:mod:`redesign.analysis.compiled`); import this module only where a run is made.
"""

import numpy as np

from .compiled import compiled

#: Outcomes of :func:`segment`.
END, EVENT, BUDGET, DIVERGED, STEP_TOO_SMALL = 0, 1, 2, 3, 4

# Dormand & Prince (1980), Table 2. Row s of TABLEAU gives stage s + 1 as
# y + h sum_j TABLEAU[s, j] k_j; its last row is the fifth-order solution (the
# last stage is f at the new point). ERROR: fifth- minus fourth-order weights.
TABLEAU = np.array([
    [0, 0, 0, 0, 0, 0],
    [1 / 5, 0, 0, 0, 0, 0],
    [3 / 40, 9 / 40, 0, 0, 0, 0],
    [44 / 45, -56 / 15, 32 / 9, 0, 0, 0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0, 0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656, 0],
    [35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84]])
ERROR = np.array([71 / 57600, 0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40])
SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0
#: Interior points at which a step that starts at a reversal is probed for an
#: excursion in the direction d (see :func:`_crossing`).
PROBES = 16
EPS = np.finfo(float).eps


@compiled()
def derivative(y, P, q, gamma, t0, d, out):
    """y' of the segment's equations into ``out``: P y + q and the Dahl torque rate."""
    for i in range(5):
        acc = q[i]
        for j in range(6):
            acc += P[i, j] * y[j]
        out[i] = acc
    w = t0 - d * y[5]
    out[5] = gamma * w * w * y[3]


@compiled()
def _second_derivative(y, f, P, gamma, t0, d, out):
    """y'' = J(y) y' into ``out``, with the exact Jacobian J of :func:`derivative`."""
    for i in range(5):
        acc = 0.0
        for j in range(6):
            acc += P[i, j] * f[j]
        out[i] = acc
    w = t0 - d * y[5]
    out[5] = gamma * (w * w * f[3] - 2.0 * d * w * y[3] * f[5])


@compiled()
def _copy(source, target):
    for i in range(6):
        target[i] = source[i]


@compiled()
def _norm(v, y0, y1, rtol, atol):
    """RMS of v over the weights atol + rtol max(|y0|, |y1|) (Hairer et al., eq. 4.11)."""
    acc = 0.0
    for i in range(6):
        s = atol[i] + rtol * max(abs(y0[i]), abs(y1[i]))
        acc += (v[i] / s) ** 2
    return np.sqrt(acc / 6.0)


@compiled()
def _hermite(theta, h, y0, f0, a0, y1, f1, a1, out):
    """The quintic Hermite interpolant at t0 + theta h into ``out`` (exact at 0 and 1)."""
    t2 = theta * theta
    t3 = t2 * theta
    t4 = t3 * theta
    t5 = t4 * theta
    h0 = 1.0 - 10.0 * t3 + 15.0 * t4 - 6.0 * t5
    h1 = theta - 6.0 * t3 + 8.0 * t4 - 3.0 * t5
    h2 = 0.5 * (t2 - 3.0 * t3 + 3.0 * t4 - t5)
    h3 = 10.0 * t3 - 15.0 * t4 + 6.0 * t5
    h4 = -4.0 * t3 + 7.0 * t4 - 3.0 * t5
    h5 = 0.5 * (t3 - 2.0 * t4 + t5)
    hh = h * h
    for i in range(6):
        out[i] = (h0 * y0[i] + h * h1 * f0[i] + hh * h2 * a0[i]
                  + h3 * y1[i] + h * h4 * f1[i] + hh * h5 * a1[i])


@compiled()
def _crossing(t, h, g0, g1, d, y0, f0, a0, y1, f1, a1, work):
    """theta in [0, 1] where d omega_G of the interpolant first falls to zero; g0 >= 0 >= g1.

    A step that starts at a reversal (g0 = 0) and ends with g1 <= 0 may have moved in
    the direction d first and come back (a stuck gimbal's excursion): its crossing is
    after the first of :data:`PROBES` interior points where g > 0. With none, the motion
    goes against d from the start and the crossing is theta = 0.
    """
    a, b, ga, gb = 0.0, 1.0, g0, g1
    if g0 == 0.0:
        inside = False
        for i in range(1, PROBES):
            m = i / PROBES
            _hermite(m, h, y0, f0, a0, y1, f1, a1, work)
            gm = d * work[3]
            if not inside:
                if gm > 0.0:
                    inside, a, ga = True, m, gm
            elif gm > 0.0:
                a, ga = m, gm
            else:
                b, gb = m, gm
                break
        if not inside:
            return 0.0
    if gb == 0.0:
        return b
    tol = 4.0 * EPS * (1.0 + abs(t)) / h
    for _ in range(200):
        if b - a <= tol:
            break
        m = b - gb * (b - a) / (gb - ga)
        if not a < m < b:
            m = 0.5 * (a + b)
        _hermite(m, h, y0, f0, a0, y1, f1, a1, work)
        gm = d * work[3]
        if gm == 0.0:
            return m
        if (gm > 0.0) == (ga > 0.0):
            a, ga = m, gm
            gb *= 0.5  # Illinois: the end that stays is weighted down
        else:
            b, gb = m, gm
            ga *= 0.5
    return a if abs(ga) < abs(gb) else b


@compiled()
def _starting_step(y, f, t, t_end, P, q, gamma, t0, d, rtol, atol, work, f1):
    """Hairer et al.'s starting step for a fifth-order method (two evaluations: one here)."""
    d0 = _norm(y, y, y, rtol, atol)
    d1 = _norm(f, y, y, rtol, atol)
    h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
    h0 = min(h0, t_end - t)
    for i in range(6):
        work[i] = y[i] + h0 * f[i]
    derivative(work, P, q, gamma, t0, d, f1)
    for i in range(6):
        work[i] = f1[i] - f[i]
    d2 = _norm(work, y, y, rtol, atol) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 5.0)
    return min(100.0 * h0, h1)


@compiled()
def segment(y, t, t_end, d, P, q, gamma, t0, rtol, atol, limit, grid, out, budget):
    """Integrate one segment from (t, y) to ``t_end`` or to the first reversal of omega_G.

    Parameters
    ----------
    y : ndarray, shape (6,)
        The state at t; overwritten with the state where the segment ends.
    t, t_end : float
        Start and end of the segment (s).
    d : float
        The frozen direction of the gimbal rate (+1 or -1).
    P : ndarray, shape (5, 6); q : ndarray, shape (5,)
        The affine part: y[:5]' = P y + q.
    gamma, t0 : float
        Dahl law: gamma (1/rad) and T0, the running friction torque (ft lb).
    rtol : float; atol : ndarray, shape (6,)
        Error tolerances of a step.
    limit : float
        |theta_V| beyond which the run diverges (rad).
    grid : ndarray, shape (k,)
        Ascending output instants in (t, t_end]; ``out[i]`` receives y(grid[i]) for
        every instant reached.
    budget : int
        Right-hand-side evaluations allowed.

    Returns
    -------
    status : int
        :data:`END`, :data:`EVENT` (omega_G reached zero: y[3] is that of the
        interpolant, about 0), :data:`BUDGET`, :data:`DIVERGED` (an accepted step
        left |theta_V| <= ``limit``, or the steps shrank to rounding of t and the
        last trial was not finite; y is the state before) or :data:`STEP_TOO_SMALL`
        (the steps shrank to 10 eps max(|t|, |t_end|)).
    t : float
        Where the segment ended (s).
    filled : int
        Output instants written.
    evaluations : int
        Right-hand-side evaluations used.
    """
    k = np.empty((7, 6))
    y1, a0, a1, work, point = (np.empty(6), np.empty(6), np.empty(6), np.empty(6),
                               np.empty(6))
    derivative(y, P, q, gamma, t0, d, k[0])
    h = _starting_step(y, k[0], t, t_end, P, q, gamma, t0, d, rtol, atol, work, k[1])
    evaluations = 2
    _second_derivative(y, k[0], P, gamma, t0, d, a0)
    g0 = d * y[3]
    filled, rejected, nonfinite = 0, False, False
    h_min = 10.0 * EPS * max(abs(t), abs(t_end))
    while True:
        if evaluations + 6 > budget:
            return BUDGET, t, filled, evaluations
        if h < h_min:
            return (DIVERGED if nonfinite else STEP_TOO_SMALL), t, filled, evaluations
        last = t + h >= t_end
        if last:
            h = t_end - t
        for stage in range(1, 7):
            for i in range(6):
                acc = 0.0
                for j in range(stage):
                    acc += TABLEAU[stage, j] * k[j, i]
                y1[i] = y[i] + h * acc
            derivative(y1, P, q, gamma, t0, d, k[stage])
        evaluations += 6
        for i in range(6):
            acc = 0.0
            for j in range(7):
                acc += ERROR[j] * k[j, i]
            work[i] = h * acc
        error = _norm(work, y, y1, rtol, atol)
        if not error <= 1.0:  # rejected, or not finite
            nonfinite = not np.isfinite(error)
            h *= MIN_FACTOR if nonfinite else max(MIN_FACTOR, SAFETY * error ** -0.2)
            rejected = True
            continue
        if abs(y1[0]) > limit:
            return DIVERGED, t, filled, evaluations
        _second_derivative(y1, k[6], P, gamma, t0, d, a1)
        g1 = d * y1[3]
        theta_end = 1.0
        status = END if last else -1
        if g0 >= 0.0 and g1 <= 0.0:
            theta_end = _crossing(t, h, g0, g1, d, y, k[0], a0, y1, k[6], a1, work)
            status = EVENT
        t_stop = t + theta_end * h if theta_end < 1.0 else (t_end if last else t + h)
        while filled < grid.shape[0] and grid[filled] <= t_stop:
            if grid[filled] >= t + h:
                _copy(y1, out[filled])
            else:
                _hermite((grid[filled] - t) / h, h, y, k[0], a0, y1, k[6], a1, out[filled])
            filled += 1
        if status == EVENT:
            if theta_end < 1.0:
                _hermite(theta_end, h, y, k[0], a0, y1, k[6], a1, point)
                _copy(point, y)
            else:
                _copy(y1, y)
            return EVENT, t_stop, filled, evaluations
        _copy(y1, y)
        t = t_stop
        if status == END:
            return END, t, filled, evaluations
        _copy(k[6], k[0])
        _copy(a1, a0)
        g0 = g1
        factor = MAX_FACTOR if error == 0.0 else min(MAX_FACTOR, SAFETY * error ** -0.2)
        if rejected:
            factor = min(1.0, factor)
        h *= factor
        rejected = False
