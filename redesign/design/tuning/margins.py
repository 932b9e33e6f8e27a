"""Gain and phase margins of a SISO loop transfer L (negative feedback), on a dense
frequency grid with every crossing refined by Brent's method.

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
    """w -> L at the frequencies w (modal form where the eigenvectors are well
    conditioned, else one solve per frequency)."""
    b, c, d = B[:, 0], C[0], complex(D[0, 0])
    if A.shape[0] == 0:
        return lambda w: np.full(np.shape(w), d)
    lam, V = np.linalg.eig(A)
    if np.linalg.cond(V) < 1e8:
        left = c @ V
        right = np.linalg.solve(V, b)
        weights = left * right

        def L(w):
            p = _point(np.asarray(w, float), dt)
            return (weights[None, :] / (p[..., None] - lam[None, :])).sum(-1) + d
        return L
    from ...analysis.norms import frequency_response

    return lambda w: frequency_response(A, B, C, D, np.atleast_1d(w), dt)[:, 0, 0]


@dataclass
class Crossing:
    """A margin at one crossing: its value (dB or deg), frequency (rad/s), type."""

    value: float
    omega: float
    type: str  # "gain" (a gain margin, at a phase crossover) or "phase"


def crossings(A, B, C, D, dt=None):
    """Every gain margin (dB, at L real negative) and phase margin (deg, at |L| = 1) of the
    SISO loop L, each crossing refined by Brent's method to 1e-13 relative."""
    from scipy.optimize import brentq

    L = _response(A, B, C, D, dt)
    w = grid(np.atleast_2d(A), dt)
    values = L(w)
    out = []
    logmag = np.log(np.maximum(np.abs(values), 1e-300))
    for k in np.flatnonzero(np.sign(logmag[:-1]) != np.sign(logmag[1:])):
        wc = brentq(lambda v: np.log(max(abs(L(np.array([v]))[0]), 1e-300)), w[k], w[k + 1],
                    xtol=1e-14, rtol=1e-13)
        phase = float(np.remainder(np.angle(L(np.array([wc]))[0], deg=True), 360.0) - 180.0)
        out.append(Crossing(phase, wc, "phase"))
    imag = values.imag
    for k in np.flatnonzero(np.sign(imag[:-1]) != np.sign(imag[1:])):
        if values[k].real >= 0 and values[k + 1].real >= 0:
            continue
        wp = brentq(lambda v: L(np.array([v]))[0].imag, w[k], w[k + 1], xtol=1e-14, rtol=1e-13)
        Lp = L(np.array([wp]))[0]
        if Lp.real < 0:
            out.append(Crossing(float(-20.0 * np.log10(abs(Lp))), wp, "gain"))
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
