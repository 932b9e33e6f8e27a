"""Time response of the LST loop with Dahl friction on the CMG gimbal (Kuo & Singh 1974, ch. 1, 3, 4).

The plant is :func:`redesign.models.lst.friction_plant` plus the friction torque
T_GF, integrated as a hybrid system. Between reversals of the gimbal rate the
direction d = sgn(omega_G) is frozen, so the right-hand side is smooth::

    T_GF' = gamma (T0 - d T_GF)^2 omega_G;

a terminal event at omega_G = 0 (crossing against d) ends the segment, and the
new direction is the sign of the first non-zero derivative of omega_G there. The
solver never steps across the kink of the Dahl law. Each segment is integrated by
the compiled :func:`redesign.analysis.friction_kernel.segment` (Dormand-Prince 5(4),
the output grid and the events read from a quintic Hermite interpolant).

Sampler configurations (``samplers``):

* 0 - continuous control, u = chi - L s + k_f T_GF at every instant;
* 1 - the controller samples at t = kT and holds u (zero-order hold);
* 2 - as 1, and a second synchronous sampler holds the T_GF the plant sees
  (the model of the discrete describing function, chapter 7.4).
"""

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from ...errors import ParameterError
from ...analysis.response import oscillation
from ...limits import BUDGETS
from .. import lst

SIGNALS = ("theta_v", "omega_v", "theta_g", "omega_g", "t_gf", "error")


@dataclass
class Simulation:
    """Uniformly sampled response: ``t`` (s) and ``signals[name]`` for :data:`SIGNALS`.

    ``error`` is chi - K0 theta_V - K1 omega_V, the input of the CMG loop (ch. 3).
    ``reversals`` counts the gimbal-rate reversals handled as events. ``stopped``
    says why a run ended before ``t_end`` (``t`` then ends there): ``"diverged"``
    (theta_V beyond 1e6 times its initial or commanded size), ``"decayed"``
    (with no command, the motion below 1e-6 of its start at a rate reversal: what is
    left is rounding, whose reversals would go on until the budget is spent) or
    ``"budget"`` (the work budget ``BUDGETS["simulation_evaluations"]`` or
    ``BUDGETS["simulation_segments"]`` was used up, e.g. by chattering).
    """

    t: np.ndarray
    signals: dict
    reversals: int
    samplers: int
    T: float | None
    stopped: str | None = None

    @property
    def diverged(self):
        """True when the run was stopped because theta_V grew without bound."""
        return self.stopped == "diverged"


class _BudgetExhausted(Exception):
    """Raised inside the right-hand side when the evaluation budget is used up."""


#: The most recent simulations by their arguments: a figure drawn after a solve in the
#: same process (``redesign plot``, which solves first) reuses the solve's runs.
_RECENT = OrderedDict()
#: How many are kept (about 0.2 MB each).
RECENT_RUNS = 64


def simulate(params, G, gamma, *, samplers=0, T=None, t_end=20.0, theta_v0=0.0,
             chi=0.0, points=4001, rtol=1e-9, budget=None):
    """:func:`run`, remembered: the same arguments (the budget and point count as
    resolved) give the same :class:`Simulation` object, which callers only read."""
    budget = BUDGETS["simulation_evaluations"] if budget is None else int(budget)
    points = min(int(points), BUDGETS["simulation_points"])
    key = (tuple(sorted((k, repr(v)) for k, v in params.items())),
           tuple(np.ravel(G).astype(float).tolist()), repr(gamma), samplers, repr(T),
           repr(t_end), repr(theta_v0), repr(chi), points, repr(rtol), budget)
    if key in _RECENT:
        _RECENT.move_to_end(key)
        return _RECENT[key]
    sim = run(params, G, gamma, samplers=samplers, T=T, t_end=t_end,
              theta_v0=theta_v0, chi=chi, points=points, rtol=rtol, budget=budget)
    _RECENT[key] = sim
    while len(_RECENT) > RECENT_RUNS:
        _RECENT.popitem(last=False)
    return sim


def run(params, G, gamma, *, samplers=0, T=None, t_end=20.0, theta_v0=0.0,
        chi=0.0, points=4001, rtol=1e-9, budget=None):
    """Simulate the nonlinear loop from rest (except theta_V(0)) under u = chi - G x.

    Parameters
    ----------
    params : mapping
        LST parameters including ``t_gfo`` (ft lb).
    G : sequence of 4 floats
        Gains on (theta_V, omega_V, x3 = omega_G, x4 = J_G omega_G'), as in eq. 2-4.
    gamma : float
        Dahl coefficient, 1/(ft lb rad) (> 0).
    samplers : {0, 1, 2}
    T : float
        Sampling period T, s (samplers 1, 2).
    t_end : float
        Duration, s.
    theta_v0 : float
        Initial vehicle attitude, rad (chapters 1, 4: 5e-8, 1e-8).
    chi : float
        Constant command (chapter 1 step: chi = 5e-8 K0).
    points : int
        Samples of the returned uniform grid (at most ``BUDGETS["simulation_points"]``).
    rtol : float
        Relative tolerance of the integrator (absolute ones follow from the signal scales).
    budget : int, optional
        Right-hand-side evaluations allowed (default ``BUDGETS["simulation_evaluations"]``);
        a run that needs more, or more than ``BUDGETS["simulation_segments"]``
        integrator restarts, ends early with ``stopped = "budget"``.

    Returns
    -------
    Simulation
    """
    from ...analysis import friction_kernel as kernel

    if not (np.isfinite(gamma) and gamma > 0):
        raise ParameterError(f"gamma must be > 0; got {gamma}")
    if samplers not in (0, 1, 2):
        raise ParameterError(f"samplers must be 0, 1 or 2; got {samplers}")
    if samplers and not (T and np.isfinite(T) and T > 0):
        raise ParameterError(f"a sampled loop needs a sampling period > 0 s; got {T}")
    if not (np.isfinite(t_end) and t_end > 0):
        raise ParameterError(f"duration must be > 0 s; got {t_end}")
    A, B = lst.friction_plant(params)
    b_u, b_f = B[:, 0].copy(), B[:, 1].copy()
    L, k_f = lst.friction_feedback(params, G)
    t0, gamma = float(params["t_gfo"]), float(gamma)
    G = np.ravel(G).astype(float)
    scale, atol = _tolerances(theta_v0, chi, G, rtol)
    budget = BUDGETS["simulation_evaluations"] if budget is None else int(budget)
    points = min(int(points), BUDGETS["simulation_points"])
    evaluations = 0

    def control(y):
        return chi - L @ y[:5] + k_f * y[5]

    def affine(u, f):
        """(P, q) of y[:5]' = P y + q with the input u and the torque f the plant sees
        (None: the continuous feedback, the state's own T_GF)."""
        P = np.zeros((5, 6))
        P[:, :5] = A
        if u is None:
            P[:, :5] -= np.outer(b_u, L)
            P[:, 5] = b_u * k_f
            q = b_u * chi
        else:
            q = b_u * u
        if f is None:
            P[:, 5] += b_f
        else:
            q = q + b_f * f
        return P, q

    def at_rest(y):
        # The motion is 1e-6 of its start and the event function rounding noise;
        # the friction torque may stay, held by the stuck gimbal.
        return not chi and bool(np.all(np.abs(y[:4]) <= 1e3 * atol[:4]))

    def direction(y, P, q, previous):
        ydot = np.empty(6)
        kernel.derivative(y, P, q, gamma, t0, 0.0, ydot)
        a = ydot[3]
        if abs(a) > 1e-14 * (abs(y[3]) + scale):
            return float(np.sign(a))
        # omega_G' = 0 as well: the sign of omega_G'' decides.
        h, moved = 1e-6, np.empty(6)
        kernel.derivative(y + h * ydot, P, q, gamma, t0, 0.0, moved)
        b = moved[3]
        return float(np.sign(b)) if b != 0 else -previous

    grid = np.linspace(0.0, t_end, points)
    y = np.zeros(6)
    y[0] = theta_v0
    times, states = [], []
    reversals, t, stopped = 0, 0.0, None
    next_sample = 0.0 if samplers else np.inf
    P, q = affine(None if not samplers else control(y), None if samplers < 2 else 0.0)
    d = direction(y, P, q, -1.0)
    segments = 0
    while t < t_end - 1e-12 * t_end:
        segments += 1
        if segments > BUDGETS["simulation_segments"]:
            stopped = "budget"
            break
        if samplers and t >= next_sample - 1e-12 * T:
            P, q = affine(control(y), y[5] if samplers == 2 else None)
            next_sample += T
        t1 = min(next_sample, t_end)
        if t1 - t <= 1e-12 * max(t1, 1.0):
            # A reversal within rounding of a sampling instant: nothing left to integrate.
            t = t1
            continue
        inside = grid[(grid > t) & (grid <= t1)]
        out = np.empty((len(inside), 6))
        status, t, filled, used = kernel.segment(y, t, t1, d, P, q, gamma, t0, rtol, atol,
                                                 1e6 * scale, inside, out,
                                                 budget - evaluations)
        evaluations += used
        if filled:
            times.append(inside[:filled])
            states.append(out[:filled])
        if status == kernel.BUDGET:
            stopped = "budget"
            break
        if status == kernel.DIVERGED:
            stopped = "diverged"
            break
        if status == kernel.STEP_TOO_SMALL:
            raise ParameterError(f"integration failed at t = {t:.6g} s: the step size "
                                 "fell below the rounding of t")
        if status == kernel.EVENT:
            reversals += 1
            y[3] = 0.0
            if at_rest(y):
                # reversals of rounding noise, one per step until the budget is spent
                stopped = "decayed"
                break
            evaluations += 2
            d = direction(y, P, q, d)
    if stopped is None:
        times.append([t_end])
        states.append(y[None, :])
    tt = np.concatenate([[0.0], *times])
    yy = np.vstack([np.r_[theta_v0, np.zeros(5)][None, :], *states])
    tt, idx = np.unique(tt, return_index=True)
    yy = yy[idx]
    signals = {"theta_v": yy[:, 0], "omega_v": yy[:, 1], "theta_g": yy[:, 2],
               "omega_g": yy[:, 3], "t_gf": yy[:, 5],
               "error": chi - G[0] * yy[:, 0] - G[1] * yy[:, 1]}
    return Simulation(tt, signals, reversals, samplers, T, stopped)


def _tolerances(theta_v0, chi, G, rtol):
    """The attitude scale (rad) of a run and absolute tolerances of its six states.

    Typical sizes of (theta_V, omega_V, theta_G, omega_G, z, T_GF) per rad of theta_V.
    """
    scale = max(abs(theta_v0), abs(chi) / max(abs(float(np.ravel(G)[0])), 1e-300)) or 1e-12
    return scale, rtol * scale * np.array([1.0, 10.0, 1e3, 1e4, 1e5, 1e5])


def linear_response(params, G, gamma, samplers, T, t_end, theta_v0):
    """theta_V of the loop with the friction replaced by the spring T_GF = gamma T0^2 theta_G.

    Computed with matrix exponentials only (no ODE solver): the small-amplitude
    limit against which :func:`simulate` is checked. Continuous loops are
    returned on 401 points, sampled loops at the sampling instants.

    Returns
    -------
    t, theta_v : ndarray
    """
    from scipy.linalg import expm

    k = float(gamma) * float(params["t_gfo"]) ** 2
    s0 = np.zeros(5)
    s0[0] = theta_v0
    if samplers == 0:
        t = np.linspace(0.0, t_end, 401)
        step = expm(lst.spring_loop(params, G, k, 0) * (t[1] - t[0]))
    else:
        t = T * np.arange(int(round(t_end / T)) + 1)
        step = lst.spring_loop(params, G, k, samplers, [T])[0]
    out = [s0]
    for _ in range(len(t) - 1):
        out.append(step @ out[-1])
    return t, np.array(out)[:, 0]


def reference_response(params, G, gamma, t_end, theta_v0, chi, t_eval, rtol=1e-10,
                       budget=None):
    """theta_G of the continuous loop by Radau on the plain equations (sgn inside, no events).

    An independent integration of :func:`simulate`'s continuous case, slower and only
    for checking it. Returns ``None`` when it needs more than ``budget``
    right-hand-side evaluations (default ``BUDGETS["reference_evaluations"]``).
    """
    from scipy.integrate import solve_ivp

    A, B = lst.friction_plant(params)
    L, k_f = lst.friction_feedback(params, G)
    t0 = float(params["t_gfo"])

    budget = BUDGETS["reference_evaluations"] if budget is None else int(budget)
    evaluations = 0

    def rhs(_, y):
        nonlocal evaluations
        evaluations += 1
        if evaluations > budget:
            raise _BudgetExhausted
        s, torque = y[:5], y[5]
        u = chi - L @ s + k_f * torque
        ds = A @ s + B[:, 0] * u + B[:, 1] * torque
        return np.append(ds, gamma * (t0 - torque * np.sign(s[3])) ** 2 * s[3])

    y0 = np.zeros(6)
    y0[0] = theta_v0
    atol = 1e-3 * _tolerances(theta_v0, chi, G, rtol)[1]
    try:
        sol = solve_ivp(rhs, (0.0, t_end), y0, method="Radau", rtol=rtol, atol=atol,
                        t_eval=t_eval)
    except _BudgetExhausted:
        return None
    return sol.t, sol.y[2]


def outcome(sim, scale):
    """How a run ends: ``"diverges"``, ``"sustained"``, ``"decays"`` or ``"undetermined"``.

    Sustained: the theta_G oscillation of the last quarter is at least 0.9 of the
    quarter before, and theta_V still moves by more than 1e-6 ``scale`` (rad; the
    initial or commanded attitude), which keeps rounding-level noise out;
    undetermined if the last quarter holds fewer than two periods (run too short)
    or the run used up its work budget.
    """
    if sim.stopped == "diverged":
        return "diverges"
    if sim.stopped == "decayed":
        return "decays"
    if sim.stopped == "budget":
        return "undetermined"
    osc_g = oscillation(sim.t, sim.signals["theta_g"])
    osc_v = oscillation(sim.t, sim.signals["theta_v"])
    if osc_g["ratio"] > 0.9 and osc_v["amplitude"] > 1e-6 * abs(scale):
        # Without two periods in the window a slow transient looks the same.
        return "sustained" if np.isfinite(osc_g["omega"]) else "undetermined"
    return "decays"
