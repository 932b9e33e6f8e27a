"""Search over the real poles of an output-feedback controller (kind ``output-feedback``).

The variables are the logarithms of the pole magnitudes, one per
denominator coefficient of every controller element, boxed to
``[log low, log high]``. The objective (a step-response mismatch) is smooth
where the closed loop is stable and undefined elsewhere, so the search is a
scrambled Sobol design followed by bounded Nelder-Mead from its best
points; unstable candidates count as worse than any stable one. The answer
is checked against a second, independent random design and against
coordinate perturbations around the optimum.
"""

from dataclasses import dataclass, field

import numpy as np

from .common import check
from ..design.dynamic import betas_from_poles
from ..problems.result import table

#: Value given to candidates whose closed loop is unstable (larger than any mismatch found).
UNSTABLE = 1e6
#: Local searches started from the best Sobol points.
STARTS = 3


@dataclass
class Search:
    """Outcome of :func:`optimise_poles`; ``betas`` is None when no stable design was found."""

    betas: list | None
    poles: list = field(default_factory=list)
    value: float | None = None
    active: list = field(default_factory=list)
    checks: list = field(default_factory=list)
    tables: dict = field(default_factory=dict)
    evaluations: int = 0


def _layout(series):
    """(i, j, q) of every element with q > 0 poles."""
    r, m, _ = series.coefficients.shape
    return [(i, j, series.order(i, j)) for i in range(r) for j in range(m)
            if series.order(i, j) > 0]


def _betas(series, layout, v):
    r, m, _ = series.coefficients.shape
    poles = [[[] for _ in range(m)] for _ in range(r)]
    k = 0
    for i, j, q in layout:
        poles[i][j] = list(-np.exp(np.sort(v[k:k + q])))
        k += q
    return betas_from_poles(series, poles), poles


def optimise_poles(series, low, high, samples, objective):
    """Real controller poles in [-high, -low] rad/s minimising ``objective(betas)``.

    Parameters
    ----------
    series : redesign.design.dynamic.Series
    low, high : float
        Pole magnitude band, rad/s (0 < low < high).
    samples : int
        Size of the Sobol design (and of the independent check design).
    objective : callable
        ``objective(betas) -> float`` or None for an unstable closed loop.
    """
    from scipy.optimize import minimize
    from scipy.stats import qmc

    layout = _layout(series)
    dim = sum(q for _, _, q in layout)
    count = [0]

    def f(v):
        count[0] += 1
        value = objective(_betas(series, layout, np.asarray(v))[0])
        return UNSTABLE if value is None else value

    if dim == 0:
        value = f(np.zeros(0))
        if value >= UNSTABLE:
            return Search(None, evaluations=count[0])
        # static output feedback: nothing to search, so nothing for the search to
        # check; the kind re-simulates the mismatch and checks the loop independently
        return Search(_betas(series, layout, np.zeros(0))[0], [], value, [], [], {}, count[0])
    lo, hi = np.log(low), np.log(high)
    design = qmc.scale(qmc.Sobol(dim, scramble=True, seed=0).random(samples), lo, hi)
    values = np.array([f(v) for v in design])
    feasible = values < UNSTABLE
    if not feasible.any():
        return Search(None, evaluations=count[0],
                      tables={"search": table(["stable_fraction"], [[0.0]])})
    bounds = [(lo, hi)] * dim
    runs = []

    def local(start, start_value):
        res = minimize(f, start, method="Nelder-Mead", bounds=bounds,
                       options={"xatol": 1e-4, "fatol": 1e-9 * start_value,
                                "maxiter": 200 * dim})
        runs.append((float(res.fun), np.clip(res.x, lo, hi), float(start_value)))

    for index in np.argsort(values)[:STARTS]:
        if values[index] < UNSTABLE:
            local(design[index], values[index])
    # The independent check design; a better point found there restarts the search once.
    rng = np.random.default_rng(1)
    for attempt in range(2):
        best_value, best_v, _ = min(runs, key=lambda run: run[0])
        check_design = rng.uniform(lo, hi, (samples, dim))
        checked = np.array([f(v) for v in check_design])
        sampled = float(checked.min())
        if sampled >= best_value - 1e-6 * max(best_value, 1e-12) or attempt == 1:
            break
        local(check_design[checked.argmin()], sampled)
    betas, poles = _betas(series, layout, best_v)
    nudged = []
    for k in range(dim):
        for step in (-1e-3, 1e-3):
            v = best_v.copy()
            v[k] = np.clip(v[k] + step, lo, hi)
            nudged.append(f(v))
    tol = 1e-6 * max(best_value, 1e-12)
    checks = [
        check(f"no better design among {samples} independent random ones",
              sampled >= best_value - tol, sampled, f"best sampled {sampled:.6g} vs {best_value:.6g}"),
        check("no better design at +/-0.1 % pole perturbations",
              min(nudged) >= best_value - tol, min(nudged),
              f"best perturbed {min(nudged):.6g} vs {best_value:.6g}"),
    ]
    active, rows = [], []
    k = 0
    for i, j, q in layout:
        for v in np.sort(best_v[k:k + q]):
            where = ("low" if v - lo <= 1e-6 else "high" if hi - v <= 1e-6 else "")
            rows.append([f"({i + 1},{j + 1})", float(-np.exp(v)), where or "-"])
            if where:
                active.append(f"element ({i + 1},{j + 1}) pole at the {where} end of the band")
        k += q
    tables = {"controller_poles": table(["element", "pole", "bound"], rows),
              "search": table(["start", "start_value", "local_value"],
                              [[n + 1, float(start), value]
                               for n, (value, _, start) in enumerate(runs)])}
    flat_poles = [p for row in poles for element in row for p in element]
    return Search(betas, flat_poles, best_value, active, checks, tables, count[0])
