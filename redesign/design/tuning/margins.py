"""Gain and phase margins of a SISO loop transfer L (negative feedback), on a dense
frequency grid with every crossing refined at once by safeguarded Newton steps.

The definitions are ``control.stability_margins``'s (which the verification calls as
the second route): at every phase crossover (L real and negative) the gain margin
1/|L|, at every gain crossover (|L| = 1) the phase margin angle(L) + 180 deg in
[-180, 180); of each, the one closest to its critical value (the smallest |dB|, the
smallest |deg|). No crossover: an infinite margin. The ends of the frequency axis are
phase crossovers too where L is finite and negative there: w = 0 (a loop without an
integrator around an unstable plant, L(0) < 0, loses stability when its gain is
lowered by |L(0)|: a negative margin in dB) and, for a sampled loop, the Nyquist
frequency pi/dt (z = -1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Grid points of the crossing search (log-spaced); each crossing is then refined.
POINTS = 400


def grid(A, dt):
    """The search frequencies (rad/s): three decades beyond the loop's poles, or up to
    the Nyquist frequency pi/dt; for loops stacked along a leading axis, one row each."""
    A = np.asarray(A, float)
    if dt is not None:
        w = np.pi / dt * np.logspace(-5, 0, POINTS)[:-1]
        return np.broadcast_to(w, A.shape[:-2] + w.shape)
    if not A.shape[-1]:
        return np.broadcast_to(np.logspace(-3, 3, POINTS), A.shape[:-2] + (POINTS,))
    w = np.abs(np.linalg.eigvals(A))
    big = w > 1e-12
    lo = np.minimum(np.where(big, w, np.inf).min(axis=-1), 1.0) * 1e-3
    hi = np.maximum(np.where(big, w, -np.inf).max(axis=-1), 1.0) * 1e3
    return np.logspace(np.log10(lo), np.log10(hi), POINTS, axis=-1)


def _point(w, dt):
    return np.exp(1j * w * dt) if dt is not None else 1j * w


def _modes(A, B, C):
    """(poles, modal, weights) of each loop of a stack: L = sum_i weights_i / (p - poles_i)
    + D where ``modal`` (the eigenvectors well conditioned), weights 0 elsewhere."""
    A = np.asarray(A, float)
    b, c = B[..., :, 0], C[..., 0, :]
    lam, V = np.linalg.eig(A)
    modal = np.linalg.cond(V) < 1e8
    weights = np.where(modal[:, None], (c[:, None, :] @ V)[:, 0] *
                       np.linalg.solve(np.where(modal[:, None, None], V, np.eye(A.shape[-1])),
                                       b[..., None])[..., 0], 0)
    return lam, modal, weights


def _response(A, B, C, D, dt, modes=None):
    """``(w, m) -> (L, dL/dw)`` of loop m of a stack (A of shape (M, n, n), ...) at the
    frequencies w (arrays alike): modal form (``modes``, :func:`_modes`) where a loop's
    eigenvectors are well conditioned, else solves stacked over the frequencies."""
    A = np.asarray(A, float)
    b, c, d = B[..., :, 0], C[..., 0, :], D[..., 0, 0].astype(complex)
    n = A.shape[-1]
    if n == 0:
        return lambda w, m: (d[m] + 0 * np.asarray(w), np.zeros(np.shape(w), complex))

    def slope(p):  # dp/dw
        return 1j * dt * p if dt is not None else np.full(np.shape(p), 1j)
    lam, modal, weights = _modes(A, B, C) if modes is None else modes

    def L(w, m):
        w, m = np.asarray(w, float), np.asarray(m)
        p = _point(w, dt)
        value, dvalue = np.empty(w.shape, complex), np.empty(w.shape, complex)
        good = modal[m]
        if good.any():
            r = 1.0 / (p[good][..., None] - lam[m[good]])
            wt = weights[m[good]]
            value[good] = (wt * r).sum(-1) + d[m[good]]
            dvalue[good] = -(wt * r * r).sum(-1) * slope(p[good])
        if not good.all():
            bad, mb = ~good, m[~good]
            M = p[bad][:, None, None] * np.eye(n)[None] - A[mb]
            Rb = np.linalg.solve(M, b[mb][..., None])
            RRb = np.linalg.solve(M, Rb)
            value[bad] = (c[mb][:, None, :] @ Rb)[:, 0, 0] + d[mb]
            dvalue[bad] = -(c[mb][:, None, :] @ RRb)[:, 0, 0] * slope(p[bad])
        return value, dvalue
    return L


#: Bracket width (rad/s) at which a crossing is refined: XTOL + RTOL |w|, as
#: ``scipy.optimize.brentq(xtol=1e-14, rtol=1e-13)`` would stop.
XTOL, RTOL = 1e-14, 1e-13


def refine_roots(f, lo, hi, max_iter=100):
    """Roots of ``f`` in each bracket [lo_i, hi_i] (f changes sign across each), all at
    once: ``f(w, i) -> (values, slopes)`` takes the current points of the brackets ``i``
    (index arrays) still moving. A Newton step where it stays strictly inside the
    bracket, else bisection, the bracket kept by the sign of f; a bracket stops where
    its step or its width is below XTOL + RTOL |w|, and each root is the one it would
    have alone. (Quadratic near a simple root; never slower than bisection.)"""
    lo, hi = np.array(lo, float), np.array(hi, float)
    if lo.size == 0:
        return lo
    every = np.arange(lo.size)
    f_lo = f(lo, every)[0]
    x = 0.5 * (lo + hi)
    live = every
    for _ in range(max_iter):
        xl, l_, h_ = x[live], lo[live], hi[live]
        fx, dfx = f(xl, live)
        at_root = fx == 0
        left = np.sign(fx) == np.sign(f_lo[live])  # the root is to the right of x
        l_, h_ = np.where(left & ~at_root, xl, l_), np.where(~left & ~at_root, xl, h_)
        with np.errstate(divide="ignore", invalid="ignore"):
            newton = xl - fx / dfx
        inside = np.isfinite(newton) & (newton > l_) & (newton < h_)
        step = np.where(inside, newton, 0.5 * (l_ + h_))
        tol = XTOL + RTOL * np.abs(step)
        done = at_root | (np.abs(step - xl) <= tol) | (h_ - l_ <= tol)
        x[live], lo[live], hi[live] = np.where(at_root, xl, step), l_, h_
        live = live[~done]
        if not live.size:
            break
    return x


@dataclass
class Crossing:
    """A margin at one crossing: its value (dB or deg), frequency (rad/s), type."""

    value: float
    omega: float
    type: str  # "gain" (a gain margin, at a phase crossover) or "phase"
    #: At an end of the frequency axis (w = 0, or pi/dt for a sampled loop), where L is
    #: real for every x: the crossover does not move with x.
    pinned: bool = False


def crossings(A, B, C, D, dt=None):
    """Every gain margin (dB, at L real negative) and phase margin (deg, at |L| = 1) of the
    SISO loop L (:func:`stacked_crossings` of a stack of one)."""
    return stacked_crossings(*(np.asarray(M, float)[None] for M in (A, B, C, D)), dt)[0]


def stacked_crossings(A, B, C, D, dt=None):
    """:func:`crossings` of every loop of a stack (matrices with a leading axis of loops),
    all at once: one grid response, and every crossing of every loop refined together
    (:func:`refine_roots`) to XTOL + RTOL |w|. A list of crossing lists, one per loop."""
    modes = _modes(A, B, C) if np.shape(A)[-1] else None
    L = _response(A, B, C, D, dt, modes)
    w = np.array(grid(A, dt))
    loops = np.broadcast_to(np.arange(len(w))[:, None], w.shape)
    values = L(w, loops)[0]

    def refined(f, m, k):
        return refine_roots(lambda v, i: f(v, m[i]), w[m, k], w[m, k + 1])

    def log_gain(v, m):  # log |L| and its slope Re(L'/L)
        Lv, dLv = L(v, m)
        return np.log(np.maximum(np.abs(Lv), 1e-300)), (dLv / Lv).real

    def imaginary(v, m):
        Lv, dLv = L(v, m)
        return Lv.imag, dLv.imag
    out = [[] for _ in range(len(w))]
    logmag = np.log(np.maximum(np.abs(values), 1e-300))
    m, k = np.nonzero(np.sign(logmag[:, :-1]) != np.sign(logmag[:, 1:]))
    wc = refined(log_gain, m, k)
    phases = np.remainder(np.angle(L(wc, m)[0], deg=True), 360.0) - 180.0
    for j, ph, v in zip(m, phases, wc):
        out[j].append(Crossing(float(ph), float(v), "phase"))
    imag = values.imag
    m, k = np.nonzero(np.sign(imag[:, :-1]) != np.sign(imag[:, 1:]))
    keep = (values[m, k].real < 0) | (values[m, k + 1].real < 0)
    m, k = m[keep], k[keep]
    wp = refined(imaginary, m, k)
    for j, lp, v in zip(m, L(wp, m)[0], wp):
        if lp.real < 0:
            out[j].append(Crossing(float(-20.0 * np.log10(abs(lp))), float(v), "gain"))
    for end in [0.0] + ([np.pi / dt] if dt is not None else []):
        for j in range(len(w)):
            at_end = _end_value(modes, j, A[j], B[j], C[j], D[j], _point(end, dt), w[j, 0],
                                dt)
            if at_end < 0:
                out[j].append(Crossing(float(-20.0 * np.log10(-at_end)), end, "gain", True))
    return out


#: A pole at an end of the frequency axis is left out of L there where its term is below
#: this fraction of the rest of L at the lowest grid frequency: an integrator whose gain
#: the search drove to its bound 0 (ki = 4e-14 beside kp = 40: 1e-12 of L at 1e-3 rad/s)
#: makes a phase crossover far below the grid, which python-control finds, with L equal
#: to the rest to about that fraction (the verification's routes agree to 1e-6).
NEGLIGIBLE = 1e-9


def _end_value(modes, j, A, B, C, D, p, w_low, dt=None):
    """L of loop j (its ``modes``, :func:`_modes`; None without states) at p = 0 (s) or
    +-1 (z), an end of the frequency axis, where it is real: the modal sum of its poles'
    terms, a pole at p itself left out where its term at the lowest grid frequency
    ``w_low`` is negligible (:data:`NEGLIGIBLE`); NaN where L is infinite there, or the
    modes are ill conditioned and p - A singular."""
    d = float(np.asarray(D, float)[0, 0])
    if modes is None:
        return d
    lam, modal, weights = (part[j] for part in modes)
    if not modal:
        try:
            return float((C[0] @ np.linalg.solve(p * np.eye(A.shape[0]) - A, B[:, 0])).real) + d
        except np.linalg.LinAlgError:
            return float("nan")
    gap = p - lam
    at_pole = np.abs(gap) <= 1e-12 * max(1.0, float(np.abs(lam).max()))
    rest = complex(np.sum(weights[~at_pole] / gap[~at_pole])) + d
    if at_pole.any():
        distance = abs(_point(w_low, dt) - p)  # the grid's closest approach to the pole
        if np.abs(weights[at_pole]).sum() / distance > NEGLIGIBLE * abs(rest):
            return float("nan")  # an integrator that matters: L is infinite there
    return rest.real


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
            dw = 0.0 if crossing.pinned else -g_x.imag / g_w.imag
            grad.append(-20.0 / np.log(10.0) * (g_x.real + g_w.real * dw))
    return np.array(grad)
