"""Worst-case spectral radius over a box of uncertain parameters, by scenario exchange.

The robust problem ``min_x max_theta rho(x, theta)`` is solved as a sequence of
finite epigraph problems::

    minimise  t   subject to  every root of p(z; x, theta_s) inside |z| <= t,  s in S

with the Lienard-Chipart conditions of :func:`~redesign.analysis.stability.schur_margin_conditions`
at every scenario theta_s (CasADi/IPOPT, smooth). After each solve the
candidate x is verified over the *whole* box: a dense vectorised grid of
theta, then bounded local maximisation (Nelder-Mead on rho) from the worst
grid points. A scenario whose radius exceeds t is added to S and the
problem is solved again, until the verified worst case equals t within
:data:`EXCHANGE_TOL` (Hettich & Kortanek 1993, semi-infinite programming by
exchange).
"""

from dataclasses import dataclass, field
import time

import numpy as np

from ..analysis.stability import schur_margin_conditions
from ..errors import SolverError
from .nlp import ipopt_solver
from .spectral import spectral_radius_at

#: Relative gap between the verified worst case and t at which the exchange stops.
EXCHANGE_TOL = 1e-6
#: Scenario-exchange rounds before giving up.
MAX_ROUNDS = 20


def worst_case_over(radius_of, box, grid=41, polish=4, spacing=None):
    """Largest value of ``radius_of`` over a box: a dense grid, then local maximisation.

    Parameters
    ----------
    radius_of : callable
        ``radius_of(points) -> radii`` for points of shape (N, len(box)).
    box : list of (low, high)
    grid : int or list of int
        Grid points per axis.
    polish : int
        Bounded Nelder-Mead maximisations, started from the grid's local maxima,
        largest first (then from the largest other points).
    spacing : list of {"linear", "log"}, optional
        Grid spacing per axis (default linear).

    Returns
    -------
    (float, ndarray, ndarray)
        Worst value, the worst point, and the grid of values (one axis per box side).
    """
    from scipy.optimize import minimize

    spacing = spacing or ["linear"] * len(box)
    counts = [grid] * len(box) if np.ndim(grid) == 0 else list(grid)
    axes = [np.geomspace(lo, hi, n) if kind == "log" else np.linspace(lo, hi, n)
            for (lo, hi), kind, n in zip(box, spacing, counts)]
    mesh = np.stack([m.ravel() for m in np.meshgrid(*axes, indexing="ij")], -1)
    radii = np.asarray(radius_of(mesh), float)
    lo = np.array([b[0] for b in box])
    hi = np.array([b[1] for b in box])
    safe = np.where(np.isfinite(radii), radii, np.inf)
    best_value, best_point = float(safe.max()), mesh[int(safe.argmax())]

    def negative(theta):
        value = float(radius_of(np.clip(theta, lo, hi)[None, :])[0])
        return -value if np.isfinite(value) else -np.inf

    if np.isfinite(best_value):
        for index in _polish_starts(safe.reshape(counts), polish):
            res = minimize(negative, mesh[index], method="Nelder-Mead",
                           bounds=list(zip(lo, hi)), options={"xatol": 1e-9, "fatol": 1e-13})
            if -res.fun > best_value:
                best_value, best_point = float(-res.fun), np.clip(res.x, lo, hi)
    return best_value, best_point, radii.reshape(counts)


def _polish_starts(values, count):
    """Flat indices of at most ``count`` grid points to maximise from: the grid's local
    maxima (no larger value among the 3^d - 1 neighbours), largest first, then the
    largest other points. The largest values alone cluster round one peak, and a
    minimax optimum leaves several peaks of nearly the same height."""
    from scipy.ndimage import maximum_filter

    order = np.argsort(-values, axis=None, kind="stable")
    peak = (values == maximum_filter(values, size=3, mode="nearest")).ravel()
    return np.concatenate([order[peak[order]], order[~peak[order]]])[:count]


def worst_case(model, params, x, uncertain, box, grid=41, polish=4):
    """Largest eigenvalue spectral radius over the uncertainty box, at fixed design x.

    Parameters
    ----------
    model : module
        Provides ``closed_loop_matrices``.
    params : dict
        Every model parameter (design values included, overridden by ``x``).
    x : dict
        Design values.
    uncertain : list of str
        Uncertain parameter names; ``box`` gives their (low, high).
    grid : int
        Grid points per uncertain axis (vectorised eigenvalues).
    polish : int
        Local maximisations started from the worst grid points.

    Returns
    -------
    (float, dict, ndarray)
        Worst radius, the worst scenario, and the grid of radii (for plots).
    """
    fixed = {**params, **x}
    value, point, radii = worst_case_over(
        lambda points: spectral_radius_at(model, fixed, uncertain, points), box, grid, polish)
    return value, dict(zip(uncertain, point.tolist())), radii


def _solver(model, params, variables, scenarios):
    import casadi

    x = casadi.SX.sym("x", len(variables))
    t = casadi.SX.sym("t")
    g, names = [], []
    for s, scenario in enumerate(scenarios):
        p = {**params, **scenario}
        for j, name in enumerate(variables):
            p[name] = x[j]
        values, labels = schur_margin_conditions(model.characteristic_coefficients(
            p, exp=casadi.exp), t)
        g += list(values)
        names += [(s, label) for label in labels]
    nlp = {"x": casadi.vertcat(x, t), "f": t, "g": casadi.vertcat(*g)}
    return ipopt_solver("robust", nlp, max_iter=1000, constr_viol_tol=1e-11), names


def _scenario_radius(model, params, variables, x, scenarios):
    values = []
    for scenario in scenarios:
        names = list(scenario)
        point = np.array([[scenario[k] for k in names]])
        values.append(float(spectral_radius_at(model, {**params, **dict(zip(variables, x))},
                                               names, point)[0]))
    return max(values)


@dataclass
class RobustOptimum:
    """Outcome of :func:`minimise_worst_case`."""

    x: dict
    t: float
    worst: float
    worst_case: dict
    scenarios: list
    rounds: list = field(default_factory=list)
    active: list = field(default_factory=list)
    radii: np.ndarray | None = None
    time_s: float = 0.0


def minimise_worst_case(model, params, variables, bounds, uncertain, box, starts_per_axis=3,
                        grid=41, progress=None):
    """Scenario exchange for ``min_x max_theta rho`` (see the module notes).

    Raises
    ------
    SolverError
        If no IPOPT run succeeds in a round, or the exchange does not close
        the gap within :data:`MAX_ROUNDS` rounds.
    """
    t0 = time.perf_counter()
    corners = np.stack([m.ravel() for m in np.meshgrid(*box, indexing="ij")], -1)
    centre = np.array([(lo + hi) / 2 for lo, hi in box])
    scenarios = [dict(zip(uncertain, c.tolist())) for c in corners]
    scenarios.append(dict(zip(uncertain, centre.tolist())))
    lo = np.array([b[0] for b in bounds])
    hi = np.array([b[1] for b in bounds])
    frac = (np.arange(starts_per_axis) + 0.5) / starts_per_axis
    lattice = np.stack([m.ravel() for m in np.meshgrid(*([frac] * len(variables)),
                                                      indexing="ij")], -1)
    starts = list(lo + lattice * (hi - lo))
    rounds, previous = [], None
    for round_ in range(MAX_ROUNDS):
        solver, names = _solver(model, params, variables, scenarios)
        best = None
        for x0 in starts + ([previous] if previous is not None else []):
            r0 = 1.02 * _scenario_radius(model, params, variables, x0, scenarios) + 1e-3
            sol = solver(x0=np.append(x0, r0), lbx=np.append(lo, 1e-3), ubx=np.append(hi, 10.0),
                         lbg=0.0, ubg=np.inf)
            if not solver.stats()["success"]:
                continue
            z = np.asarray(sol["x"]).ravel()
            if best is None or z[-1] < best[0][-1]:
                best = (z, np.asarray(sol["lam_g"]).ravel())
        if best is None:
            raise SolverError(f"IPOPT failed from every start in exchange round {round_ + 1}")
        z, lam = best
        x = dict(zip(variables, z[:-1].tolist()))
        t = float(z[-1])
        worst, scenario, radii = worst_case(model, params, x, uncertain, box, grid)
        rounds.append({"round": round_ + 1, "scenarios": len(scenarios), "t": t,
                       "verified_worst": worst, **{f"worst_{k}": v for k, v in scenario.items()}})
        if progress is not None:
            progress(rounds[-1])
        if worst <= t * (1 + EXCHANGE_TOL):
            active = []
            for (s, label), value in zip(names, np.abs(lam)):
                if lam.size and value > 1e-6 * np.abs(lam).max():
                    active.append({"scenario": scenarios[s], "condition": label})
            return RobustOptimum(x, t, worst, scenario, scenarios, rounds, active, radii,
                                 time.perf_counter() - t0)
        scenarios.append(scenario)
        previous = z[:-1]
    raise SolverError(f"scenario exchange did not close the gap in {MAX_ROUNDS} rounds "
                      f"(t = {t:.6g}, verified worst case {worst:.6g})")
