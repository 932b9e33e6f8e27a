"""The step goal: overshoot and settling time of a closed-loop step response.

A unit step enters at one exogenous input w and the response y(t) is read at one
performance output z. With y_inf the final value (the DC gain of the channel),

    peak ratio  p = max_t y(t) / y_inf              (overshoot = 100 (p - 1) %)
    deviation   e = max_{t >= Ts} |y(t) / y_inf - 1|

the goal's normalised value is the larger of p / (1 + overshoot/100) and e / band
(each where its target is given): 1 exactly where the overshoot target or the settling
time Ts within the band is just met. The second piece is the envelope form of a
settling time (the response stays in the band from Ts on), continuous in the tunables
where the settling time itself jumps.

The response is sampled exactly on t_k = k h, k = 0 ... N, over the goal's horizon:
with Phi = e^{A h} and Gamma = int_0^h e^{A s} ds b (one matrix exponential of the
augmented [[A, b], [0, 0]] h; for a discrete loop Phi = A, Gamma = b, h = dt),
x_k = sum_{j < k} Phi^j Gamma, whose terms Phi^j Gamma are formed by doubling
([V, Phi^m V] from V, about log2 N products, no loop per sample). Ts is a grid point.
Every local maximum inside the grid is refined by the parabola through it and its
neighbours (error O(h^3) for a smooth peak instead of O(h^2)), so that a peak between
samples is not missed by more than that.
"""

from __future__ import annotations

import numpy as np

#: Samples of a continuous response over the horizon (with Ts on the grid).
SAMPLES = 4000
#: Most samples of a discrete response (horizon / dt).
MAX_SAMPLES = 200_000


def grid(goal, dt):
    """(h, N, k_settle) of the goal's sampling: step h (s), N + 1 samples, Ts = k_settle h."""
    if dt is not None:
        N = int(np.ceil(goal.horizon / dt - 1e-9))
        if N > MAX_SAMPLES:
            raise ValueError(f"a step horizon of {goal.horizon:g} s is {N} samples of "
                             f"{dt:g} s (at most {MAX_SAMPLES})")
        k = int(np.ceil(goal.settling_time / dt - 1e-9)) if goal.settling_time else N
        return dt, max(N, 1), min(k, N)
    if goal.settling_time:
        k = max(1, int(round(SAMPLES * goal.settling_time / goal.horizon)))
        h = goal.settling_time / k
        return h, int(np.ceil(goal.horizon / h - 1e-9)), k
    return goal.horizon / SAMPLES, SAMPLES, SAMPLES


def final_value(A, b, c, d, discrete):
    """y_inf of the unit step response of the SISO (A, b, c, d): its DC gain, d - c A^-1 b
    (discrete: d + c (I - A)^-1 b). LinAlgError where A has a pole at s = 0 (z = 1)."""
    n = A.shape[0]
    b, c, d = _siso(b, c, d, n)
    if discrete:
        return d + float(c @ np.linalg.solve(np.eye(n) - A, b))
    return d - float(c @ np.linalg.solve(A, b))


def _siso(b, c, d, n):
    """b and c as vectors of n, d as a float (0 where empty)."""
    return (np.asarray(b, float).reshape(n), np.asarray(c, float).reshape(n),
            float(np.asarray(d).reshape(-1)[0]) if np.size(d) else 0.0)


def response(A, b, c, d, h, N, discrete):
    """(y_k for k = 0 ... N, y_inf) of the unit step response of the SISO (A, b, c, d)."""
    from scipy.linalg import expm

    n = A.shape[0]
    final = final_value(A, b, c, d, discrete)
    b, c, d = _siso(b, c, d, n)
    b, c = b.reshape(n, 1), c.reshape(1, n)
    if discrete:
        Phi, Gamma = A, b
    else:
        M = np.zeros((n + 1, n + 1))
        M[:n, :n], M[:n, n:] = A * h, b * h
        E = expm(M)
        Phi, Gamma = E[:n, :n], E[:n, n:]
    V, P = Gamma, Phi
    while V.shape[1] < N:
        V = np.hstack([V, P @ V])
        P = P @ P
    x = np.hstack([np.zeros((n, 1)), np.cumsum(V[:, :N], axis=1)])
    return (c @ x)[0] + d, final


def _refined_max(values, lo, at=None):
    """(largest value of ``values[lo:]``, its index): every interior local maximum refined
    by the parabola through it and its two neighbours, the ends as sampled. ``at`` fixes
    the index: the value there, refined by its parabola whether or not it is still a local
    maximum (a smooth function of the samples, as its derivative needs)."""
    if at is not None:
        return _parabola_top(values, at, lo), at
    v = values
    inner = np.arange(max(lo, 1), v.size - 1)
    a, m, b = v[inner - 1], v[inner], v[inner + 1]
    curvature = 2.0 * m - a - b
    local = (m >= a) & (m >= b) & (curvature > 0) & (inner - 1 >= lo)
    refined = np.full(v.size, -np.inf)
    refined[lo:] = v[lo:]
    refined[inner[local]] = m[local] + (b[local] - a[local]) ** 2 / (8.0 * curvature[local])
    k = int(np.argmax(refined))
    return float(refined[k]), k


def _parabola_top(values, k, lo):
    """The top of the parabola through samples k - 1, k, k + 1 (the sample itself at an end
    of ``values[lo:]`` or where the three are not concave)."""
    if k - 1 < lo or k + 1 >= values.size:
        return float(values[k])
    a, m, b = values[k - 1], values[k], values[k + 1]
    curvature = 2.0 * m - a - b
    return float(m + (b - a) ** 2 / (8.0 * curvature)) if curvature > 0 else float(m)


def pieces(y, final, goal, k_settle, at=None):
    """((peak ratio, deviation), (k_peak, k_dev)) of a sampled response; ``at`` fixes the
    indices (for the derivative of the active piece). A piece without its target is 0."""
    if not np.isfinite(final) or abs(final) < 1e-12 * max(1.0, float(np.abs(y).max())):
        raise ValueError("the step response settles at 0: overshoot and settling are "
                         "relative to a nonzero final value")
    ratio = y / final
    peak, k_peak = 0.0, 0
    if goal.overshoot is not None:
        peak, k_peak = _refined_max(ratio, 0, None if at is None else at[0])
    deviation, k_dev = 0.0, k_settle
    if goal.settling_time:
        deviation, k_dev = _refined_max(np.abs(ratio - 1.0), k_settle,
                                        None if at is None else at[1])
    return (peak, deviation), (k_peak, k_dev)


def channel(A, B, C, D, goal):
    """(A, b, c, d) of the goal's SISO channel, from its w to its z, of a closed loop."""
    i, j = goal.inputs[0], goal.outputs[0]
    return A, B[:, i], C[j], D[j, i]


def channel_response(A, B, C, D, goal, dt):
    """(t, y, y_inf, k_settle) of the goal's channel on its grid (:func:`grid`)."""
    h, N, k = grid(goal, dt)
    y, final = response(*channel(A, B, C, D, goal), h, N, dt is not None)
    return np.arange(N + 1) * h, y, final, k


def measure(A, B, C, D, goal, dt, at=None):
    """(peak ratio, deviation) of the goal's channel of a closed loop (A, B, C, D), and the
    indices where they are taken."""
    _, y, final, k = channel_response(A, B, C, D, goal, dt)
    return pieces(y, final, goal, k, at)


def normalised(goal, m):
    """n of (peak ratio, deviation): the larger of the pieces whose target is given."""
    out = []
    if goal.overshoot is not None:
        out.append(m[0] / (1.0 + goal.overshoot / 100.0))
    if goal.settling_time:
        out.append(m[1] / goal.band)
    return max(out)
