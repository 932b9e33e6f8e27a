"""Structured tuning: the parameters of a fixed controller structure that minimise the
largest soft goal subject to the hard goals, over one or several plants.

The objective in the scaled tunables xi = (x - x0) / scale is

    F(x) = max_soft n_i(x) + mu * max(0, max_hard n_j(x) - 1)

(without soft goals: max_hard n_j, which is <= 1 exactly where every hard goal holds),
each n over every plant it applies to, with x clipped to the tunables' box and
PENALTY times the distance outside it added. The exact penalty mu starts at
10 max(|soft at the start|, 1e-3) (a penalty far above the hard goals' multipliers
makes the function needlessly ill-conditioned) and is multiplied by 10 while a run
ends with a hard goal violated. Every plant's closed loop must be stable
(an implicit hard goal, spectral abscissa <= 0 or radius <= 1). F is nonsmooth; it is
minimised by :func:`redesign.design.tuning.nonsmooth.minimise` from the user's start
and from random points of the box (each first made stable where it is not), and each
run's end is polished by SLSQP on the epigraph form of the goals
(:meth:`TuningProblem.polish`). Points are compared by :meth:`TuningProblem.score`, which
does not depend on mu.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .goals import Goal, LoopPoint, central_differences, value, value_and_gradient
from .loop import closed_loop, loop_at_input, stack_plants
from .margins import closest, crossing_gradient, crossings, stacked_crossings
from .nonsmooth import bfgs, minimise, stationarity as measured_stationarity

#: Weight of the distance outside the box.
PENALTY = 100.0
#: A run ends feasible where every hard goal's normalised value is at most 1 + this.
FEASIBLE = 1e-7
#: Smallest relative gain in the score for which a run takes the constrained polish's
#: point (:meth:`TuningProblem.polish`): the optimality checks' tolerance
#: (``redesign.kinds.tune.BETTER_TOL``), so that an end the checks would accept stays as
#: the search left it.
POLISH_GAIN = 1e-5
#: SLSQP iterations of the constrained polish (at most; no more than a run's BFGS).
POLISH_ITERATIONS = 100
#: Weight of a hard goal's excess beyond 1 + FEASIBLE in :meth:`TuningProblem.score`: far
#: above any soft goal's normalised value, so that a point meeting every hard goal ranks
#: before every point that does not.
VIOLATION_WEIGHT = 1e9


@dataclass
class Candidate:
    """A run's end: x, F, the start it came from, iterations, evaluations, stationarity."""

    x: np.ndarray
    f: float
    start: str
    iterations: int
    evaluations: int
    stationarity: float
    reason: str


@dataclass
class TuningProblem:
    """Plants (a list of :class:`~.loop.GeneralisedPlant`, or of closed-loop maps for a
    parametric model), a structure, goals.

    ``closed_maps``, where given, replaces the plants: a list of functions
    ``values -> (A, B, C, D)`` of the tunables' values (a parametric closed loop), with
    ``periods`` their dt.
    """

    structure: object
    goals: list
    plants: list = field(default_factory=list)
    closed_maps: list | None = None
    periods: list | None = None
    #: The exact penalty mu of the hard goals (set by :meth:`run`).
    mu: float = 1.0

    def __post_init__(self):
        s = self.structure
        lo, hi = s.lower, s.upper
        width = np.where(np.isfinite(hi - lo), (hi - lo) / 2.0, np.maximum(1.0, np.abs(s.start)))
        self.scale = np.where(width > 0, width, 1.0)
        self.models = len(self.closed_maps) if self.closed_maps is not None else len(self.plants)
        self._last = None
        self._stability = {}
        #: The plants stacked along a leading axis (one shape, one period), else None.
        self.stacked = stack_plants(self.plants) if self.closed_maps is None and \
            self.plants else None

    # ---- the closed loops -----------------------------------------------------------

    def dt(self, m):
        return self.periods[m] if self.closed_maps is not None else self.plants[m].dt

    def closed(self, m):
        """x -> (A, B, C, D) of plant m's closed loop."""
        if self.closed_maps is not None:
            return lambda x: self.closed_maps[m](self.structure.values(x))
        plant = self.plants[m]
        return lambda x: closed_loop(plant, *self.structure.matrices(x))

    def margins_of(self, m):
        """``(x, goal) -> (gain margin dB, phase margin deg)`` of plant m's loop broken at
        the goal's input; with ``gradient=True`` ``(n, dn/dx)`` instead (None without a
        plant: a parametric closed loop has no loop to break).

        ``memo`` (a point's) keeps the loop, its crossings and its derivatives, found once
        per point; ``group``, every plant's point at the same x where the plants are
        stacked, has them found for all plants at once
        (:func:`~.margins.stacked_crossings`, one central difference of the stacked loop).
        """
        if self.closed_maps is not None:
            return None
        plant = self.plants[m]

        def loops(x, goal, stacked):
            return loop_at_input(self.stacked if stacked else plant,
                                 *self.structure.matrices(x), goal.loop)

        def margins(x, goal, gradient=False, memo=None, group=None):
            memo = {} if memo is None else memo
            key = ("margins", id(goal))
            # a goal on some plants only is measured on its own (the stack holds all)
            stacked = group is not None and self.stacked is not None and goal.models is None
            if key not in memo:
                L = loops(x, goal, stacked)
                if stacked:
                    for j, (one, found) in enumerate(zip(zip(*L), stacked_crossings(
                            *L, plant.dt))):
                        group[j].memo[key] = one, closest(found)
                else:
                    memo[key] = L, closest(crossings(*L, plant.dt))
            L, (g, p) = memo[key]
            gm = g.value if g else np.inf
            pm = p.value if p else np.inf
            if not gradient:
                return gm, pm
            n_gain, n_phase = goal.margin_pieces(gm, pm)
            active, n = (g, n_gain) if n_gain >= n_phase else (p, n_phase)
            if active is None or abs(active.value) >= 1e3:  # no crossing: flat
                return n, np.zeros(np.size(x))
            dkey = ("margins-derivatives", id(goal))
            if dkey not in memo:
                derivs = central_differences(lambda v: loops(v, goal, stacked),
                                             np.asarray(x, float), self.scale)
                if stacked:
                    for j, one in enumerate(group):
                        one.memo[dkey] = [tuple(d[j] for d in per) for per in derivs]
                else:
                    memo[dkey] = derivs
            d = crossing_gradient(active, L, memo[dkey], plant.dt)
            if active.type == "gain":
                return n, -np.sign(active.value) * d / goal.gain_db
            return n, -d / goal.phase_deg
        return margins

    def stability_goal(self, m):
        """The implicit hard goal that plant m's loop be stable (one object per plant for
        the problem's life: a point's measures are kept by their goal's identity)."""
        if m not in self._stability:
            self._stability[m] = Goal("spectral-radius", 1.0, hard=True, label="stable",
                                      implicit=True) if self.dt(m) is not None else \
                Goal("spectral-abscissa", 0.0, hard=True, label="stable", implicit=True)
        return self._stability[m]

    def goals_of(self, m):
        own = [g for g in self.goals if g.models is None or m in g.models]
        return [self.stability_goal(m), *own]

    # ---- values -----------------------------------------------------------------------

    def clip(self, x):
        return np.clip(x, self.structure.lower, self.structure.upper)

    def points(self, x):
        """The :class:`LoopPoint` of every plant at x (inside the box). The last point's
        are kept: a line search asks for F at a trial step and then, where it accepts the
        step, for F and its gradient there, and the goals are measured once."""
        key = np.asarray(x, float).tobytes()
        if self._last is None or self._last[0] != key:
            self._last = (key, self._stacked_points(x) if self.stacked is not None else
                          [LoopPoint(self.closed(m), x, self.dt(m), self.scale, m)
                           for m in range(self.models)])
        return self._last[1]

    def _stacked_points(self, x):
        """:meth:`points` with every plant's loop closed at once: one closed-loop map of
        the stacked plants, one stacked eigenvalue problem for the poles, and one central
        difference of the stacked map for all models' derivatives."""
        x = np.asarray(x, float)

        def closed(v):
            return closed_loop(self.stacked, *self.structure.matrices(v))
        matrices = closed(x)
        poles = np.linalg.eigvals(matrices[0])
        shared = []

        def derivatives_of(m):
            def derivatives():
                if not shared:
                    shared.append(central_differences(closed, x, self.scale))
                return [tuple(d[m] for d in per) for per in shared[0]]
            return derivatives
        points = [LoopPoint(self.closed(m), x, self.dt(m), self.scale, m,
                            tuple(M[m] for M in matrices), poles[m], derivatives_of(m))
                  for m in range(self.models)]
        for point in points:
            point.group = points
        return points

    def table(self, x):
        """[(goal, model, n)] at x (clipped to the box), the implicit stability first."""
        out = []
        for m, point in enumerate(self.points(self.clip(np.asarray(x, float)))):
            for goal in self.goals_of(m):
                try:
                    n = value(goal, point, self.margins_of(m))
                except (np.linalg.LinAlgError, ValueError, FloatingPointError):
                    n = np.inf
                out.append((goal, m, float(n)))
        return out

    def objective(self, x, with_gradient=True):
        """(F, dF/dx) at x (gradient None where F is not finite)."""
        x = np.asarray(x, float)
        inside = self.clip(x)
        outside = x - inside
        found = self.measures(inside, with_gradient)
        if found is None:
            return np.inf, None
        soft = [(n, g) for goal, n, g in found if not goal.hard]
        hard = [(n, g) for goal, n, g in found if goal.hard]
        if soft:
            n, g = max(soft, key=lambda p: p[0])
            worst_hard, gh = max(hard, key=lambda p: p[0])
            f = n + self.mu * max(0.0, worst_hard - 1.0)
            grad = None if not with_gradient else \
                (g + (self.mu * gh if worst_hard > 1.0 else 0.0))
        else:
            f, grad = max(hard, key=lambda p: p[0])
        box = np.abs(outside) / self.scale
        f = f + PENALTY * float(box.sum())
        if with_gradient:
            grad = np.where(outside != 0, PENALTY * np.sign(outside) / self.scale, grad)
        return f, grad

    def score(self, x):
        """The value by which points are compared (the runs' ends, the checks' samples and
        their Nelder-Mead, the restarts): the largest soft goal (without soft goals the
        largest hard one) where every hard goal holds to :data:`FEASIBLE`, plus
        :data:`VIOLATION_WEIGHT` times the excess beyond it elsewhere; inf outside the box.

        Unlike :meth:`objective` it does not depend on the penalty mu a run has reached: a
        run that raised mu to 2e5 to end 3e-7 outside a phase margin had F = soft + 0.06
        there, and feasible neighbours with a lower soft goal were compared with that.
        """
        x = np.asarray(x, float)
        if np.any(x != self.clip(x)):
            return np.inf
        rows = self.table(x)
        soft = [n for g, _, n in rows if not g.hard]
        hard = [n for g, _, n in rows if g.hard]
        f = max(soft) if soft else max(hard)
        excess = max(0.0, max(hard) - 1.0 - FEASIBLE)
        return float(f + VIOLATION_WEIGHT * excess) if np.isfinite(f + excess) else np.inf

    def measures(self, x, gradient=True):
        """[(goal, n, dn/dx)] of every goal on every plant at x in the box (the implicit
        stability among them), each gradient that of its active piece (None without
        ``gradient``); None where a loop is unstable or a measure fails: what
        :meth:`objective` and :meth:`polish` are made of."""
        out = []
        try:
            for m, point in enumerate(self.points(x)):
                for goal in self.goals_of(m):
                    if gradient:
                        n, g = value_and_gradient(goal, point, self.margins_of(m))
                    else:
                        n, g = value(goal, point, self.margins_of(m)), None
                    if not np.isfinite(n):
                        return None
                    out.append((goal, n, g))
        except (np.linalg.LinAlgError, ValueError, ArithmeticError):
            return None
        return out

    def polish(self, x0, max_iter=POLISH_ITERATIONS):
        """The point SLSQP reaches from x0 on the epigraph form of the problem (at most
        ``max_iter`` iterations), or None.

        Minimise t over (x, t) subject to n_i(x) <= t for every soft goal on every plant
        and n_j(x) <= 1 for every hard one, x in the box, each n and its gradient those of
        its active piece (the search's routes). The maximum over goals and plants, where
        the exact penalty's kink stalls a line search beside an active hard goal, is then
        a set of smooth constraints; what is left nonsmooth (a peak frequency or a
        crossing that switches) is rare at an optimum, and the caller keeps the point only
        where its :meth:`score` is lower. Without a soft goal there is nothing to polish.
        """
        from scipy.optimize import minimize

        x0 = np.asarray(x0, float)
        base = self.measures(self.clip(x0))
        if base is None or all(goal.hard for goal, _, _ in base):
            return None
        kept = {}

        def at(z):
            key = z[:-1].tobytes()
            if key not in kept:
                kept.clear()
                kept[key] = self.measures(self.clip(x0 + z[:-1] * self.scale))
            return kept[key]

        def margins(z):
            found = at(z)
            if found is None:  # an unstable loop: every constraint violated
                return np.full(len(base), -1.0)
            return np.array([1.0 - n if goal.hard else z[-1] - n for goal, n, _ in found])

        def slopes(z):
            found = at(z)
            if found is None:
                return np.zeros((len(base), z.size))
            return np.array([np.append(-g * self.scale, 0.0 if goal.hard else 1.0)
                             for goal, _, g in found])

        s = self.structure
        lower = [(lo - x) / w if np.isfinite(lo) else None
                 for lo, x, w in zip(s.lower, x0, self.scale)]
        upper = [(hi - x) / w if np.isfinite(hi) else None
                 for hi, x, w in zip(s.upper, x0, self.scale)]
        t0 = max(n for goal, n, _ in base if not goal.hard)
        unit = np.append(np.zeros(x0.size), 1.0)
        try:
            res = minimize(lambda z: z[-1], np.append(np.zeros(x0.size), t0),
                           jac=lambda z: unit, method="SLSQP",
                           bounds=list(zip(lower, upper)) + [(None, None)],
                           constraints=[{"type": "ineq", "fun": margins, "jac": slopes}],
                           options={"maxiter": max_iter, "ftol": 1e-12})
        except (ValueError, np.linalg.LinAlgError, ArithmeticError):
            return None
        x = self.clip(x0 + res.x[:-1] * self.scale)
        return x if np.all(np.isfinite(x)) else None

    # ---- the search ---------------------------------------------------------------------

    def scaled(self, x0):
        """fg(xi, gradient=True) of the objective in the scaled variables around x0: (F,
        dF/dxi), the gradient None without ``gradient``."""
        def fg(xi, gradient=True):
            f, g = self.objective(x0 + xi * self.scale, gradient)
            return f, (None if g is None else g * self.scale)
        return fg

    def stability(self, x):
        """The largest stability measure over the plants (< 1 where all are stable)."""
        return max(value(self.stability_goal(m), point)
                   for m, point in enumerate(self.points(self.clip(np.asarray(x, float)))))

    def stabilise(self, x0):
        """A point near x0 where every loop is stable (x0 itself if it is), or None."""
        if self.stability(x0) < 1.0 - 1e-9:
            return np.asarray(x0, float)
        # without goals of its own the objective is the worst loop's stability measure
        stab = TuningProblem(self.structure, [], self.plants, self.closed_maps, self.periods)
        xi, f, _, _, _ = bfgs(stab.scaled(x0), np.zeros(x0.size), max_iter=200)
        x = self.clip(x0 + xi * self.scale)
        return x if self.stability(x) < 1.0 - 1e-9 else None

    def run(self, x0, label, seed=0, max_iter=100):
        """One search from x0 (made stable first): a :class:`Candidate` or None.

        The penalty search (mu raised tenfold while it ends with a hard goal violated),
        then the constrained polish (:meth:`polish`), kept where it lowers the score by
        more than :data:`POLISH_GAIN`. Its F is the :meth:`score`; a run never ends worse
        than the point it started from (where it would, as beside an active hard goal, the
        start is kept and ``reason`` says so)."""
        first = start = self.stabilise(np.asarray(x0, float))
        if start is None:
            return None
        soft = [n for g, _, n in self.table(start) if not g.hard]
        self.mu = 10.0 * max(max((abs(n) for n in soft if np.isfinite(n)), default=1.0), 1e-3)
        iterations = evaluations = 0
        for _ in range(6):
            found = minimise(self.scaled(start), np.zeros(start.size), max_iter, seed)
            iterations += found.iterations
            evaluations += found.evaluations
            x = self.clip(start + found.x * self.scale)
            hard = [n for g, _, n in self.table(x) if g.hard]
            if not soft or max(hard, default=0.0) <= 1.0 + FEASIBLE:
                break
            self.mu *= 10.0
            start = x
        f, f_first = self.score(x), self.score(first)
        reason, stationarity = found.reason, found.stationarity
        hints = [dict(goal.peaks) for goal in self.goals]
        polished = self.polish(x, min(max_iter, POLISH_ITERATIONS)) if soft else None
        f_polished = self.score(polished) if polished is not None else np.inf
        if f_polished < f - POLISH_GAIN * abs(f):
            reason = f"{reason}; then the constrained polish (SLSQP) from {f:.8g}"
            x, f = polished, f_polished
            stationarity = measured_stationarity(self.scaled(x), np.zeros(x.size), 1e-6,
                                                 np.random.default_rng(seed), 2 * x.size)[0]
        else:  # the H-infinity iterations' starting frequencies as the search left them
            for goal, kept in zip(self.goals, hints):
                goal.peaks.clear()
                goal.peaks.update(kept)
        if f_first < f:
            return Candidate(first, f_first, label, iterations, evaluations,
                             stationarity, f"its start kept: the search ended worse "
                             f"({f:.8g}; {reason})")
        return Candidate(x, f, label, iterations, evaluations, stationarity, reason)

    def random_starts(self, count, rng):
        """``count`` points uniform in the box (where a range is infinite: start +- scale)."""
        s = self.structure
        lo = np.where(np.isfinite(s.lower), s.lower, s.start - self.scale)
        hi = np.where(np.isfinite(s.upper), s.upper, s.start + self.scale)
        return [lo + rng.random(lo.size) * (hi - lo) for _ in range(count)]

    def search(self, starts=4, seed=0, max_iter=100):
        """From the user's start and ``starts`` random ones; the candidates, best first."""
        rng = np.random.default_rng(seed)
        points = [(self.structure.start, "start")] + \
            [(p, f"random {i + 1}") for i, p in enumerate(self.random_starts(starts, rng))]
        found = []
        for k, (x0, label) in enumerate(points):
            c = self.run(x0, label, seed + k, max_iter)
            if c is not None and np.isfinite(c.f):
                found.append(c)
        return sorted(found, key=lambda c: c.f)

