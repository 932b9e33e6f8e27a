"""Gain and phase margins of a SISO loop transfer L (negative feedback), on a dense
frequency grid with every crossing refined at once by safeguarded Newton steps.

The definitions are ``control.stability_margins``'s (which the verification calls as
the second route): at every phase crossover (L real and negative) the gain margin
1/|L|, at every gain crossover (|L| = 1) the phase margin angle(L) + 180 deg in
[-180, 180); of each, the one closest to its critical value (the smallest |dB|, the
smallest |deg|). No crossover: an infinite margin.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Grid points of the crossing search (log-spaced); each crossing is then refined.
POINTS = 400


def grid(A, dt):
    """The search frequencies (rad/s): three decades beyond the loop's poles, or up to
    the Nyquist frequency pi/dt."""
    if dt is not None:
        return np.pi / dt * np.logspace(-5, 0, POINTS)[:-1]
    w = np.abs(np.linalg.eigvals(A)) if A.size else np.array([1.0])
    w = w[w > 1e-12]
    lo = min(w.min(initial=1.0), 1.0) * 1e-3
    hi = max(w.max(initial=1.0), 1.0) * 1e3
    return np.logspace(np.log10(lo), np.log10(hi), POINTS)


def _point(w, dt):
    return np.exp(1j * w * dt) if dt is not None else 1j * w


def _response(A, B, C, D, dt):
    """w -> (L, dL/dw) at the frequencies w, an array (modal form where the eigenvectors
    are well conditioned, else stacked solves over the frequencies)."""
    b, c, d = B[:, 0], C[0], complex(D[0, 0])
    if A.shape[0] == 0:
        return lambda w: (np.full(np.shape(w), d), np.zeros(np.shape(w), complex))

    def slope(p):  # dp/dw
        return 1j * dt * p if dt is not None else np.full(np.shape(p), 1j)
    lam, V = np.linalg.eig(A)
    if np.linalg.cond(V) < 1e8:
        left = c @ V
        right = np.linalg.solve(V, b)
        weights = left * right

        def L(w):
            p = _point(np.asarray(w, float), dt)
            r = 1.0 / (p[..., None] - lam[None, :])
            return (weights * r).sum(-1) + d, -(weights * r * r).sum(-1) * slope(p)
        return L
    n = A.shape[0]

    def L(w):
        p = _point(np.asarray(w, float), dt)
        M = p[:, None, None] * np.eye(n)[None] - A[None]
        Rb = np.linalg.solve(M, np.broadcast_to(b[:, None], (len(p), n, 1)))
        RRb = np.linalg.solve(M, Rb)
        return (c @ Rb)[:, 0] + d, -(c @ RRb)[:, 0] * slope(p)
    return L


#: Bracket width (rad/s) at which a crossing is refined: XTOL + RTOL |w|, as
#: ``scipy.optimize.brentq(xtol=1e-14, rtol=1e-13)`` would stop.
XTOL, RTOL = 1e-14, 1e-13


def refine_roots(f, lo, hi, max_iter=100):
    """Roots of ``f`` in each bracket [lo_i, hi_i] (f changes sign across each), all at
    once: ``f(w) -> (values, slopes)`` takes the array of current points. A Newton step
    where it stays strictly inside the bracket, else bisection, the bracket kept by the
    sign of f; it stops where the step or the bracket is below XTOL + RTOL |w|.
    (Quadratic near a simple root; never slower than bisection.)"""
    lo, hi = np.array(lo, float), np.array(hi, float)
    if lo.size == 0:
        return lo
    f_lo = f(lo)[0]
    x = 0.5 * (lo + hi)
    for _ in range(max_iter):
        fx, dfx = f(x)
        at_root = fx == 0
        left = np.sign(fx) == np.sign(f_lo)  # the root is to the right of x
        lo, hi = np.where(left & ~at_root, x, lo), np.where(~left & ~at_root, x, hi)
        with np.errstate(divide="ignore", invalid="ignore"):
            newton = x - fx / dfx
        inside = np.isfinite(newton) & (newton > lo) & (newton < hi)
        step = np.where(inside, newton, 0.5 * (lo + hi))
        tol = XTOL + RTOL * np.abs(step)
        done = at_root | (np.abs(step - x) <= tol) | (hi - lo <= tol)
        x = np.where(at_root, x, step)
        if done.all():
            break
    return x


@dataclass
class Crossing:
    """A margin at one crossing: its value (dB or deg), frequency (rad/s), type."""

    value: float
    omega: float
    type: str  # "gain" (a gain margin, at a phase crossover) or "phase"


def crossings(A, B, C, D, dt=None):
    """Every gain margin (dB, at L real negative) and phase margin (deg, at |L| = 1) of the
    SISO loop L, every crossing of the grid refined at once (:func:`refine_roots`) to
    XTOL + RTOL |w|."""
    L = _response(A, B, C, D, dt)
    w = grid(np.atleast_2d(A), dt)
    values = L(w)[0]

    def log_gain(v):  # log |L| and its slope Re(L'/L)
        Lv, dLv = L(v)
        return np.log(np.maximum(np.abs(Lv), 1e-300)), (dLv / Lv).real

    def imaginary(v):
        Lv, dLv = L(v)
        return Lv.imag, dLv.imag
    logmag = np.log(np.maximum(np.abs(values), 1e-300))
    k = np.flatnonzero(np.sign(logmag[:-1]) != np.sign(logmag[1:]))
    wc = refine_roots(log_gain, w[k], w[k + 1])
    phases = np.remainder(np.angle(L(wc)[0], deg=True), 360.0) - 180.0
    out = [Crossing(float(ph), float(v), "phase") for ph, v in zip(phases, wc)]
    imag = values.imag
    k = np.flatnonzero(np.sign(imag[:-1]) != np.sign(imag[1:]))
    k = k[(values[k].real < 0) | (values[k + 1].real < 0)]
    wp = refine_roots(imaginary, w[k], w[k + 1])
    Lp = L(wp)[0]
    out += [Crossing(float(-20.0 * np.log10(abs(lp))), float(v), "gain")
            for lp, v in zip(Lp, wp) if lp.real < 0]
    return out


def closest(found):
    """(gain crossing, phase crossing) of ``found`` closest to critical (smallest |value|),
    each None where there is none: the margins ``control.stability_margins`` reports."""
    def pick(kind):
        of_kind = [c for c in found if c.type == kind]
        return min(of_kind, key=lambda c: abs(c.value)) if of_kind else None
    return pick("gain"), pick("phase")


def loop_margins(A, B, C, D, dt=None):
    """``(gain margin dB, phase margin deg, omega of the phase margin, omega of the gain
    margin)`` of L (:func:`closest`), inf where there is none."""
    g, p = closest(crossings(A, B, C, D, dt))
    g = g or Crossing(np.inf, np.nan, "gain")
    p = p or Crossing(np.inf, np.nan, "phase")
    return g.value, p.value, p.omega, g.omega


def crossing_gradient(crossing, loop, derivatives, dt):
    """d(margin)/dx of one crossing, the crossing frequency moving with x.

    ``loop = (A, B, C, D)`` of L, ``derivatives`` [(dA, dB, dC, dD)] per tunable. With
    g = d log L: at |L| = 1 the frequency moves by -Re g_x / Re g_w and the phase margin
    by Im g_x + Im g_w dw; at L < 0 by -Im g_x / Im g_w, and the gain margin (dB) by
    -(20 / ln 10)(Re g_x + Re g_w dw).
    """
    A, B, C, D = loop
    p = _point(crossing.omega, dt)
    dp = 1j * dt * p if dt is not None else 1j
    R = np.linalg.inv(p * np.eye(A.shape[0]) - A)
    RB = R @ B
    L = complex((C @ RB + D)[0, 0])
    g_w = complex(-(C @ R @ RB)[0, 0] * dp) / L
    grad = []
    for dA, dB, dC, dD in derivatives:
        g_x = complex((dC @ RB + C @ R @ dA @ RB + C @ R @ dB + dD)[0, 0]) / L
        if crossing.type == "phase":
            dw = -g_x.real / g_w.real
            grad.append(np.degrees(g_x.imag + g_w.imag * dw))
        else:
            dw = -g_x.imag / g_w.imag
            grad.append(-20.0 / np.log(10.0) * (g_x.real + g_w.real * dw))
    return np.array(grad)
