"""Problem kind ``lag-sweep``: root loci of a one-gain family for several
plant configurations (Sorensen 1970, Figs. 1-3 and Table 1).

For each configuration: the root locus on the seed's grid (table ``loci``),
the exact stable interval of the gain (unit-circle
crossings, :mod:`redesign.analysis.loci`), the seed's grid reading of it, the
"best" gain (smallest spectral radius, solved, polished onto its root
coalescence and verified as for ``min-spectral-radius``; ``best_rho`` is the
40-digit radius of the exported gain), and the largest root modulus at probe gains.

``[design]`` keys
-----------------
variable : str, default "lag_over_taurod"
range : [low, high], default [-1.5, 1.5]
step : float, default 0.05
    The seed's grid step (Sorensen 1970, p. 3).
probes : list of float, default [0.4, 0.4133]
configurations : array of tables
    Each ``{label = "...", source = "...", <model parameter> = value, ...}``.
"""

import numpy as np

from ..errors import ParameterError, ProblemFileError, SolverError
from ..problems import fields
from ..problems.result import Result, table
from .common import result_base
from ..design import spectral

KIND = "lag-sweep"
MODEL_NEEDS = ("characteristic_coefficients", "closed_loop_matrices")
#: IPOPT starts per configuration: the dense grid's best local minima (at most this many).
IPOPT_STARTS = 6
#: Points of each configuration's dense grid (IPOPT's starts and the verification).
GRID = 20001
KEYS = {"variable", "range", "step", "probes", "configurations"}


def probe_column(value):
    """Column name of the spectral radius at a probe gain, e.g. ``rho_at_0_4133``."""
    return "rho_at_" + f"{value:g}".replace("-", "m").replace(".", "_")


def validate_design(design, model, params, path):
    """Check the ``[design]`` table; return it with defaults filled in."""
    fields.no_unknown(design, KEYS, "design", path)
    variable = fields.string(design.get("variable", "lag_over_taurod"), "design.variable",
                             path, list(model.PARAMETERS))
    low, high = fields.interval(design.get("range", [-1.5, 1.5]), "design.range", path)
    step = fields.number(design.get("step", 0.05), "design.step", path, 0.0, exclusive=True)
    if (high - low) / step + 1 > fields.BUDGETS["locus_points"]:
        raise ProblemFileError(f"gives more than {fields.BUDGETS['locus_points']} grid points "
                               "(limits in docs/problem-files.md)", path, "design.step")
    probes = design.get("probes", [0.4, 0.4133])
    if not isinstance(probes, list):
        raise ProblemFileError("must be a list of numbers", path, "design.probes")
    probes = [fields.number(p, f"design.probes[{i}]", path) for i, p in enumerate(probes)]
    configs = design.get("configurations")
    if not isinstance(configs, list) or not configs:
        raise ProblemFileError("must be a non-empty array of tables", path,
                               "design.configurations")
    out = []
    for i, config in enumerate(configs):
        prefix = f"design.configurations[{i}]"
        fields.table(config, prefix, path)
        fields.no_unknown(config, {"label", "source"} | set(model.PARAMETERS) - {variable},
                          prefix, path)
        label = fields.string(config.get("label"), f"{prefix}.label", path)
        overrides = {k: v for k, v in config.items() if k not in ("label", "source")}
        try:
            merged = model.validate({**params, **overrides})
            for end in (low, high):
                model.validate({**merged, variable: end})
        except ParameterError as exc:
            key = exc.args[1] if len(exc.args) > 1 else ""
            raise ProblemFileError(exc.args[0], path, f"{prefix}.{key}") from None
        out.append({"label": label, "source": config.get("source", ""),
                    "overrides": overrides, "params": merged})
    if len({c["label"] for c in out}) != len(out):
        raise ProblemFileError("labels must be unique", path, "design.configurations")
    return {"variable": variable, "range": (low, high), "step": step, "probes": probes,
            "configurations": out}


def grid_reading(values, stable, rho):
    """What a reader of the seed's grid sees: stable run and the grid best.

    Parameters
    ----------
    values : ndarray
        The grid of gains.
    stable : ndarray of bool
        Stability at each grid value.
    rho : ndarray
        Spectral radius at each grid value.

    Returns
    -------
    (float or None, float or None, float)
        First and last stable grid value, and the grid value of least ``rho``.
    """
    idx = np.flatnonzero(stable)
    first = float(values[idx[0]]) if idx.size else None
    last = float(values[idx[-1]]) if idx.size else None
    return first, last, float(values[int(np.argmin(rho))])


def analyse_configuration(model, params, variable, bounds, step, probes):
    """One row of the sweep table (see module docstring) and its checks."""
    from ..analysis.loci import affine_family, stable_intervals
    from ..analysis.stability import is_schur_stable
    from .spectral import polished_optimum

    fixed = {k: v for k, v in params.items() if k != variable}
    a, b = affine_family(lambda k: model.characteristic_polynomial({**fixed, variable: k}))
    intervals = stable_intervals(a, b, *bounds)
    widest = max(intervals, key=lambda iv: iv[1] - iv[0]) if intervals else (None, None)
    count = int(round((bounds[1] - bounds[0]) / step))
    grid = np.round(bounds[0] + step * np.arange(count + 1), 10)
    coeffs = a[None, :] + grid[:, None] * b[None, :]
    roots = np.sort_complex(np.linalg.eigvals(
        model.closed_loop_matrices({**fixed, variable: grid})[0]))
    rho_grid = np.abs(roots).max(axis=-1)
    first, last, grid_best = grid_reading(grid, is_schur_stable(coeffs), rho_grid)
    # IPOPT from the dense verification grid's best minima, as min-spectral-radius does
    dense, starts = spectral.grid_starts(model, fixed, variable, bounds, IPOPT_STARTS, GRID)
    opt = spectral.minimise_spectral_radius(model, fixed, [variable], [bounds],
                                            0 if starts else IPOPT_STARTS, extra_starts=starts)
    # as min-spectral-radius: polished onto its root coalescence (a double root's
    # float64 neighbours split by 1e-8, beyond the Jury check's margin without it),
    # the competitors judged against the exact limit within float64 resolution
    polished = polished_optimum(model, fixed, [variable], [bounds],
                                np.array([opt.x[variable]]), opt.radius)
    x = polished["x"]
    checks, _ = spectral.verify_optimum(model, fixed, [variable], [bounds], x,
                                        polished["limit"] or polished["radius"], [GRID],
                                        resolution=polished["resolution"], grid=dense)
    checks.append(polished["check"])
    _, groups = spectral.leading_radius(model, fixed, [variable], x)
    rho_probes = spectral.spectral_radius_at(model, fixed, [variable],
                                             np.array(probes)[:, None])
    row = {"stable_lower": widest[0], "stable_upper": widest[1],
           "stable_intervals": len(intervals),
           "grid_stable_lower": first, "grid_stable_upper": last,
           "best": float(x[0]), "best_rho": polished["radius"], "grid_best": grid_best,
           "best_active_roots": "; ".join(f"{g['kind']} x{g['multiplicity']}" for g in groups)}
    row.update({probe_column(p): float(r) for p, r in zip(probes, rho_probes)})
    locus = [[float(k), i, float(z.real), float(z.imag), float(abs(z))]
             for k, zs in zip(grid, roots) for i, z in enumerate(zs)]
    return row, checks, locus


def solve(problem):
    """Analyse every configuration; ``optimal`` when every best gain verified."""
    design = problem.design
    variable = design["variable"]
    # the parameters the configurations set, in order of first appearance
    varied = list(dict.fromkeys(k for c in design["configurations"] for k in c["overrides"]))
    columns = (["label", *varied, "stable_lower", "stable_upper",
                "stable_intervals", "grid_stable_lower", "grid_stable_upper", "best",
                "best_rho", "grid_best", "best_active_roots"]
               + [probe_column(p) for p in design["probes"]])
    rows, checks, cases, loci = [], [], [], []
    for config in design["configurations"]:
        params = config["params"]
        try:
            row, config_checks, locus = analyse_configuration(
                problem.model, params, variable, design["range"], design["step"],
                design["probes"])
        except SolverError as exc:
            checks.append({"name": f"{config['label']}: best gain", "passed": False,
                           "value": None, "detail": str(exc)})
            continue
        row.update(label=config["label"], **{k: params[k] for k in varied})
        rows.append([row[c] for c in columns])
        loci += [[config["label"], *point] for point in locus]
        cases.append({"case": config["label"], "T": None, "gains": {variable: row["best"]}})
        checks += [{**c, "name": f"{config['label']}: {c['name']}"} for c in config_checks]
    ok = bool(rows) and all(c["passed"] for c in checks)
    return Result(
        status="optimal" if ok else "failed",
        message="" if ok else "verification failed: " + "; ".join(
            c["name"] for c in checks if not c["passed"]),
        gains={}, cases=cases,
        tables={"configurations": table(columns, rows),
                "loci": table(["label", variable, "root", "re", "im", "modulus"], loci)},
        solver={"name": "ipopt", "configurations": len(rows)},
        verification=checks, **result_base(problem, KIND))


def evaluate(problem, at):
    """Not used: lag-sweep references address table rows, not fixed points."""
    raise ProblemFileError("lag-sweep references use `row`, not `at`", str(problem.path),
                           "reference.at")


class LagSweepKind:
    """``lag-sweep``: root loci and stable intervals of one parameter over a list of
    configurations (module functions :func:`validate_design`, :func:`solve`,
    :func:`evaluate`)."""

    KIND = KIND
    MODEL_NEEDS = MODEL_NEEDS
    validate_design = staticmethod(validate_design)
    solve = staticmethod(solve)
    evaluate = staticmethod(evaluate)
