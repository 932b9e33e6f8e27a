"""Tuning goals: their measures, normalised values and gradients.

Every goal has a measure m (its natural quantity and unit) and a normalised value n,
1 where the target is just met and smaller where it is bettered:

====================  ===================================  ===============================
goal                  measure m                            normalised n (target t)
====================  ===================================  ===============================
hinf                  ||T_zw||_inf from ``from`` to ``to``  m / t
h2                    ||T_zw||_2                           m / t
spectral-abscissa     max Re s of the closed loop, 1/s     1 + (m - t)/|t|  (t = 0: 1 + m)
spectral-radius       max |z| (discrete loops)             m / t
damping               min zeta of the closed-loop poles    1 + (t - m)/t
margins               gain margin (dB), phase margin (deg)  the larger of 1 + (t_g - g)/t_g
                      at the loop broken at input u_i      and 1 + (t_p - p)/t_p
step                  peak ratio p = max y/y_inf and       the larger of p/(1 + t_os/100)
                      deviation e = max_{t>=Ts}|y/y_inf-1|  and e/band (:mod:`.step`)
====================  ===================================  ===============================

A soft goal is minimised (the objective is the largest soft n over goals and models); a
hard goal is a constraint n <= 1. Every closed loop must also be stable: the norms and
margins of an unstable loop are infinite.

Gradients: the closed-loop matrices' derivatives in each tunable are taken by central
differences of their map (smooth: products and one inverse); from them, the derivative
of a simple eigenvalue is l^H dA r / (l^H r), of the H-infinity norm Re(u^H dG v) at the
peak frequency (u, v its singular vectors), of the H2 norm by the two Gramians; the
margins' by moving each crossing frequency with the tunables (:func:`.margins.crossing_gradient`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

GOAL_TYPES = ("hinf", "h2", "spectral-abscissa", "spectral-radius", "damping", "margins",
              "step")
#: The goals measured on the closed-loop poles.
SPECTRAL = ("spectral-abscissa", "spectral-radius", "damping")
#: Central-difference step of the closed-loop map, relative to max(1, |x_k|) (scaled).
MATRIX_STEP = 1e-6


@dataclass
class Goal:
    """One goal (see the module notes). ``inputs``/``outputs`` index w and z (hinf, h2);
    ``loop`` indexes u (margins); ``models`` the plants it applies to (None: all)."""

    type: str
    target: float
    hard: bool = False
    inputs: list = field(default_factory=list)
    outputs: list = field(default_factory=list)
    loop: int = 0
    gain_db: float = 6.0
    phase_deg: float = 45.0
    models: list | None = None
    label: str = ""
    #: The last peak frequency of an H-infinity goal on each model in a search, the next
    #: evaluation's first candidate there (``omega_hint`` of
    #: :func:`redesign.analysis.norms.hinf_norm`): it only speeds the iteration, whose
    #: result does not depend on it beyond its 1e-10.
    peaks: dict = field(default_factory=dict, compare=False, repr=False)
    #: True for the stability every loop must have, which the tuner adds itself.
    implicit: bool = False
    #: A step goal's targets: overshoot (%), settling time Ts (s) within ``band`` (a
    #: fraction of the final value), on the response over ``horizon`` (s).
    overshoot: float | None = None
    settling_time: float | None = None
    band: float = 0.02
    horizon: float = 0.0

    def normalised(self, m):
        """n of a measure m (for margins, m = (gain margin dB, phase margin deg))."""
        t = self.target
        if self.type in ("hinf", "h2", "spectral-radius"):
            return m / t
        if self.type == "spectral-abscissa":
            return 1.0 + (m - t) / abs(t) if t != 0 else 1.0 + m
        if self.type == "damping":
            return 1.0 + (t - m) / t
        if self.type == "step":
            from .step import normalised

            return normalised(self, m)
        return max(self.margin_pieces(*m))

    def margin_pieces(self, gm, pm):
        """(n of the gain margin, n of the phase margin) of a margins goal, gm in dB and pm
        in deg; beyond 1000 a margin counts as 1000 (no crossing: an infinite margin)."""
        return (1.0 + (self.gain_db - min(abs(gm), 1e3)) / self.gain_db,
                1.0 + (self.phase_deg - min(pm, 1e3)) / self.phase_deg)


#: A pole within this fraction of the largest |s| of the origin (s = 0, z = 1) counts as
#: at the origin, where its damping is taken as 1.
ORIGIN = 1e-12


def poles_damping(poles, dt):
    """Damping ratio of each pole (continuous s, or z mapped by s = ln z / dt).

    A real pole at the origin is not oscillatory, and its damping is taken as 1 (its
    stability is the implicit stability goal's): also a pole within :data:`ORIGIN` of it
    relative to the largest |s|. An integrator that a search left at gain ~0 (ki = 4e-15)
    puts a pole there that LAPACK and the 40-digit route place on either side by a
    rounding, ζ = +1 or -1; counted as it fell, a hard damping goal held on one route and
    failed on the other.
    """
    s = np.asarray(poles, complex)
    if dt is not None:
        s = np.log(np.where(s == 0, 1e-300, s)) / dt
    mod = np.abs(s)
    scale = float(mod[np.isfinite(mod)].max()) if np.isfinite(mod).any() else 1.0
    away = mod > ORIGIN * max(scale, 1e-300)
    return np.where(away, -s.real / np.where(away, mod, 1.0), 1.0)


def central_differences(matrices, x, scale):
    """[(dM1, dM2, ...) per tunable] of the map x -> (M1, M2, ...) by central differences
    of step :data:`MATRIX_STEP` relative to max(1, |x_k| / scale_k) * scale_k."""
    out = []
    for k in range(x.size):
        h = MATRIX_STEP * max(1.0, abs(x[k]) / scale[k]) * scale[k]
        up, down = x.copy(), x.copy()
        up[k] += h
        down[k] -= h
        out.append([(p - m) / (2 * h) for p, m in zip(matrices(up), matrices(down))])
    return out


def poles_stable(poles, dt):
    """True where every pole is strictly stable: Re s < 0, or |z| < 1 with a period dt."""
    poles = np.asarray(poles, complex)
    if not poles.size:
        return True
    return bool(np.abs(poles).max() < 1.0) if dt is not None else bool(poles.real.max() < 0.0)


def spectral_measure(kind, poles, dt):
    """The measure of a spectral goal from the poles: max Re s, max |z| or min damping."""
    poles = np.asarray(poles, complex)
    if kind == "spectral-abscissa":
        return float(poles.real.max())
    if kind == "spectral-radius":
        return float(np.abs(poles).max())
    return float(poles_damping(poles, dt).min())


class LoopPoint:
    """The closed loops of one plant at one point x, with derivatives on demand.

    ``closed(x) -> (A, B, C, D)`` is the closed-loop map; ``dt`` the loop's period;
    ``model`` the plant's index. ``memo`` keeps each goal's measure at this point (by the
    goal's id), so that a line search that first asks for the value and then, where the
    step is accepted, for the gradient measures each goal once. Where the loops of all
    plants are closed at once (:meth:`redesign.design.tuning.tuner.TuningProblem.points`)
    the point is given its ``matrices``, ``poles`` and a ``derivatives()`` of its slice.
    """

    def __init__(self, closed, x, dt, scale, model=0, matrices=None, poles=None,
                 derivatives=None):
        self.closed, self.x, self.dt, self.scale = closed, np.asarray(x, float), dt, scale
        self.model = model
        self.A, self.B, self.C, self.D = closed(self.x) if matrices is None else matrices
        self._derivatives = None
        self._derivatives_of = derivatives
        self._eig = None
        self._poles = poles
        self.memo = {}
        #: Every plant's point at this x where the plants' loops are closed at once (so
        #: that a goal may be measured for all of them together), else None.
        self.group = None

    def derivatives(self):
        """[(dA, dB, dC, dD) per tunable] by central differences."""
        if self._derivatives is None:
            self._derivatives = self._derivatives_of() if self._derivatives_of else \
                central_differences(self.closed, self.x, self.scale)
        return self._derivatives

    def eig(self):
        """(eigenvalues, left, right) of the closed-loop A."""
        if self._eig is None:
            from scipy.linalg import eig

            w, vl, vr = eig(self.A, left=True, right=True, check_finite=False)
            self._eig = (w, vl, vr)
        return self._eig

    def poles(self):
        """The closed-loop poles: :meth:`eig`'s where it has run, else the eigenvalues
        alone (no eigenvectors: the values suffice where no gradient is asked)."""
        if self._eig is not None:
            return self._eig[0]
        if self._poles is None:
            self._poles = np.linalg.eigvals(self.A)
        return self._poles

    def eigenvalue_gradient(self, i):
        """d lambda_i / dx (complex), for a simple eigenvalue."""
        w, vl, vr = self.eig()
        l, r = vl[:, i], vr[:, i]
        den = np.vdot(l, r)
        if abs(den) < 1e-300:
            den = 1e-300
        return np.array([np.vdot(l, dA @ r) / den for dA, _, _, _ in self.derivatives()])


def channel(A, B, C, D, goal):
    """(A, B, C, D) of the goal's channel from its w to its z, of a closed loop from all w
    to all z."""
    B_ = B[:, goal.inputs] if goal.inputs else B
    C_ = C[goal.outputs] if goal.outputs else C
    D_ = D[np.ix_(goal.outputs or range(D.shape[0]), goal.inputs or range(D.shape[1]))]
    return A, B_, C_, D_


def channels(point, goal):
    """(A, B, C, D) of the goal's channel at a :class:`LoopPoint`."""
    return channel(point.A, point.B, point.C, point.D, goal)


def measure(goal, point, margins_of=None):
    """The goal's measure at the point (inf where the loop is unstable, for norms and
    margins)."""
    if goal.type in SPECTRAL:
        return spectral_measure(goal.type, point.poles(), point.dt)
    if goal.type == "hinf":
        return _hinf(point, goal)[0]
    if goal.type == "h2":
        from ...analysis import norms

        return norms.h2_norm(*channels(point, goal), dt=point.dt)
    if goal.type == "step":
        return _step(point, goal)[0]
    return margins_of(point.x, goal, memo=point.memo, group=point.group)


def _hinf(point, goal):
    """(||T_zw||_inf, peak frequency) of the goal at the point, measured once per point;
    where the point has a group (every plant's point at the same x, their loops of one
    shape), for every point of the group at once (:func:`~redesign.analysis.norms.hinf_norms`)."""
    key = ("hinf", id(goal))
    if key not in point.memo:
        from ...analysis import norms

        group = [p for p in point.group if key not in p.memo and (
            goal.models is None or p.model in goal.models)] if point.group else [point]
        stack = [np.stack(M) for M in zip(*(channels(p, goal) for p in group))]
        values, omegas = norms.hinf_norms(*stack, dt=point.dt, omega_hints=[
            goal.peaks.get(p.model) for p in group])
        for p, value, omega in zip(group, values, omegas):
            p.memo[key] = float(value), float(omega)
    return point.memo[key]


def _step(point, goal):
    """(step measure, the samples where its pieces peak) at the point, measured once per
    point; ((inf, inf), None) where the loop is unstable."""
    key = ("step", id(goal))
    if key not in point.memo:
        if not poles_stable(point.poles(), point.dt):
            point.memo[key] = ((np.inf, np.inf), None)
        else:
            from .step import measure as step_measure

            point.memo[key] = step_measure(point.A, point.B, point.C, point.D, goal, point.dt)
    return point.memo[key]


def value(goal, point, margins_of=None):
    """n of the goal at the point (:func:`measure`, normalised)."""
    return goal.normalised(measure(goal, point, margins_of))


def value_and_gradient(goal, point, margins_of=None):
    """(n, dn/dx) of the goal at the point; n = inf (gradient None) where unstable."""
    x = point.x
    if goal.type in SPECTRAL:
        w = point.eig()[0]
        if goal.type == "spectral-abscissa":
            i = int(np.argmax(w.real))
            return goal.normalised(w[i].real), _chain(goal, point.eigenvalue_gradient(i).real)
        if goal.type == "spectral-radius":
            i = int(np.argmax(np.abs(w)))
            dl = point.eigenvalue_gradient(i)
            return goal.normalised(abs(w[i])), _chain(goal, (np.conj(w[i]) * dl).real
                                                      / max(abs(w[i]), 1e-300))
        zeta = poles_damping(w, point.dt)
        i = int(np.argmin(zeta))
        dl = point.eigenvalue_gradient(i)
        s = w[i]
        if point.dt is not None:
            dl = dl / (s * point.dt)
            s = np.log(s) / point.dt
        mod = max(abs(s), 1e-300)
        dmod = (np.conj(s) * dl).real / mod
        dzeta = -(dl.real * mod - s.real * dmod) / mod ** 2
        return goal.normalised(zeta[i]), _chain(goal, dzeta)
    if goal.type == "hinf":
        value, omega = _hinf(point, goal)
        if np.isfinite(omega):
            goal.peaks[point.model] = omega
        if not np.isfinite(value):
            return np.inf, None
        return goal.normalised(value), _chain(goal, _hinf_gradient(point, goal, omega))
    if goal.type == "h2":
        value, grad = _h2_and_gradient(point, goal)
        if not np.isfinite(value):
            return np.inf, None
        return goal.normalised(value), _chain(goal, grad)
    if goal.type == "step":
        return _step_and_gradient(point, goal)
    return margins_of(x, goal, gradient=True, memo=point.memo, group=point.group)


def _step_and_gradient(point, goal):
    """n of a step goal and its gradient: central differences of the closed loop's step
    pieces with the samples where they peak held fixed (the active smooth piece)."""
    from .step import measure as step_measure, normalised

    m, at = _step(point, goal)
    if at is None:
        return np.inf, None

    def active(v):
        return (np.array([normalised(goal, step_measure(*point.closed(v), goal, point.dt,
                                                        at)[0])]),)
    derivs = central_differences(active, point.x, point.scale)
    return normalised(goal, m), np.array([d[0][0] for d in derivs])


def _chain(goal, dm):
    """dn/dx from dm/dx (n is affine in m for every goal but margins)."""
    t = goal.target
    if goal.type in ("hinf", "h2", "spectral-radius"):
        return dm / t
    if goal.type == "spectral-abscissa":
        return dm / abs(t) if t != 0 else dm
    return -dm / t


def _hinf_gradient(point, goal, omega):
    """d||T||_inf / dx at the peak frequency omega (a simple largest singular value)."""
    A, B, C, D = channels(point, goal)
    if not np.isfinite(omega):  # the peak is D's (at infinite frequency)
        G, R = D.astype(complex), None
    else:
        p = np.exp(1j * omega * point.dt) if point.dt is not None else 1j * omega
        R = np.linalg.inv(p * np.eye(A.shape[0]) - A)
        G = C @ R @ B + D
    U, S, Vh = np.linalg.svd(G)
    u, v = U[:, 0], Vh[0].conj()
    grad = []
    for dA, dB, dC, dD in point.derivatives():
        dA, dB, dC, dD = channel(dA, dB, dC, dD, goal)
        dG = dD if R is None else dC @ R @ B + C @ R @ dA @ R @ B + C @ R @ dB + dD
        grad.append(float(np.real(np.vdot(u, dG @ v))))
    return np.array(grad)


def _h2_and_gradient(point, goal):
    """||T||_2 and its gradient by the controllability and observability Gramians."""
    from scipy.linalg import solve_continuous_lyapunov, solve_discrete_lyapunov

    A, B, C, D = channels(point, goal)
    discrete = point.dt is not None
    if not poles_stable(point.poles(), point.dt):
        return np.inf, None
    if not discrete and np.any(D != 0):
        return np.inf, None
    if discrete:
        P = solve_discrete_lyapunov(A, B @ B.T)
        Q = solve_discrete_lyapunov(A.T, C.T @ C)
        J2 = float(np.trace(C @ P @ C.T) + np.trace(D @ D.T))
    else:
        P = solve_continuous_lyapunov(A, -B @ B.T)
        Q = solve_continuous_lyapunov(A.T, -C.T @ C)
        J2 = float(np.trace(C @ P @ C.T))
    J = np.sqrt(max(J2, 0.0))
    grad = []
    for dA, dB, dC, dD in point.derivatives():
        dA, dB, dC, dD = channel(dA, dB, dC, dD, goal)
        if discrete:
            forcing = dA @ P @ A.T + A @ P @ dA.T + dB @ B.T + B @ dB.T
            dJ2 = 2 * np.trace(dC @ P @ C.T) + np.trace(Q @ forcing) + 2 * np.trace(dD @ D.T)
        else:
            forcing = dA @ P + P @ dA.T + dB @ B.T + B @ dB.T
            dJ2 = 2 * np.trace(dC @ P @ C.T) + np.trace(Q @ forcing)
        grad.append(float(dJ2) / (2 * J) if J > 0 else 0.0)
    return J, np.array(grad)
