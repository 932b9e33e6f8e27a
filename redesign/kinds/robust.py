"""Kind ``robust-spectral-radius``: the smallest worst-case spectral radius over a box.

``[design]``: ``variables`` and ``bounds`` (as ``min-spectral-radius``),
``uncertainty`` = {name = [low, high], ...} of model parameters, ``grid``
(points per uncertain axis of the verification grid, default 41),
``starts_per_axis`` (IPOPT lattice, default 3), ``design_grid`` (points per
design axis of the independent check, default 41) and ``compare`` =
[{label, values = {variable = value}}, ...] designs tabulated next to the
robust optimum. The model's own values are the nominal plant. The method is
in :mod:`redesign.design.robust`.
"""

import time

import numpy as np

from ..errors import ParameterError, ProblemFileError, SolverError
from ..problems import fields
from ..problems.result import Result, table
from ..design import robust, spectral
from .common import KindBase, check, matrix_columns, result_base, verdict
from .spectral import polished_optimum, validate_design as _validate_spectral

KIND = "robust-spectral-radius"


def uncertainty_box(table_, model, params, path, design_variables=()):
    """``design.uncertainty`` as {name: (low, high)}: known, non-design parameters whose
    interval ends the model itself accepts (e.g. P66's delta_d <= dt)."""
    box = {}
    for name, value in table_.items():
        key = f"design.uncertainty.{name}"
        if name not in model.PARAMETERS:
            raise ProblemFileError(f"unknown model parameter (known: "
                                   f"{', '.join(sorted(model.PARAMETERS))})", path, key)
        if name in design_variables:
            raise ProblemFileError("a design variable cannot also be uncertain", path, key)
        low, high = fields.interval(value, key, path)
        for end in (low, high):
            try:
                model.validate({**params, name: end})
            except ParameterError as exc:
                raise ProblemFileError(f"end {end:g} is invalid: {exc.args[0]}", path,
                                       key) from None
        box[name] = (low, high)
    return box


class RobustSpectralKind(KindBase):
    """The kind's registry entry (see the module notes)."""

    KIND = KIND
    MODEL_NEEDS = ("characteristic_coefficients", "closed_loop_matrices")

    @staticmethod
    def validate_design(design, model, params, path):
        own = {"uncertainty", "grid", "design_grid", "compare"}
        base = _validate_spectral({k: v for k, v in design.items() if k not in own},
                                  model, params, path)
        table_ = fields.table(design.get("uncertainty"), "design.uncertainty", path)
        if not table_:
            raise ProblemFileError("needs at least one uncertain parameter", path,
                                   "design.uncertainty")
        box = uncertainty_box(table_, model, params, path, base["variables"])
        compare = []
        for i, item in enumerate(fields.table_list(design.get("compare", []), "design.compare",
                                                   path)):
            key = f"design.compare[{i}]"
            fields.no_unknown(item, {"label", "values"}, key, path)
            values = fields.table(item.get("values", {}), f"{key}.values", path)
            for name in values:
                if name not in base["variables"]:
                    raise ProblemFileError(f"not a design variable ({', '.join(base['variables'])})",
                                           path, f"{key}.values.{name}")
                fields.number(values[name], f"{key}.values.{name}", path)
            compare.append({"label": fields.string(item.get("label"), f"{key}.label", path),
                            "values": {k: float(v) for k, v in values.items()}})
        return {**base, "uncertainty": box, "compare": compare,
                "grid": fields.integer(design.get("grid", 41), "design.grid", path, 3, 401),
                "design_grid": fields.integer(design.get("design_grid", 41), "design.design_grid",
                                              path, 3, 201)}

    @staticmethod
    def solve(problem):
        model, params, d = problem.model, problem.model_params, problem.design
        variables, bounds = d["variables"], d["bounds"]
        uncertain, box = list(d["uncertainty"]), list(d["uncertainty"].values())
        base = result_base(problem, KIND)
        t0 = time.perf_counter()
        try:
            from ..progress import stage

            opt = robust.minimise_worst_case(
                model, params, variables, bounds, uncertain, box, d["starts_per_axis"],
                d["grid"], progress=lambda r: stage(
                    "scenario exchange (rounds, at most)",
                    f"round {r['round']}: t = {r['t']:.6g}", robust.MAX_ROUNDS))
        except SolverError as exc:
            return Result(status="failed", message=str(exc), **base)
        checks = _checks(model, params, variables, bounds, uncertain, box, opt, d)
        rows = [_compare_row("robust optimum", opt.x, model, params, variables, uncertain, box,
                             d["grid"])]
        for item in d["compare"]:
            x = {v: item["values"].get(v, params[v]) for v in variables}
            rows.append(_compare_row(item["label"], x, model, params, variables, uncertain,
                                     box, d["grid"]))
        fixed = {k: v for k, v in params.items() if k not in variables}
        nominal = spectral.minimise_spectral_radius(model, fixed, variables, bounds,
                                                    d["starts_per_axis"])
        # polished onto its coalescence, as min-spectral-radius exports it
        x_nominal = polished_optimum(model, fixed, variables, bounds,
                                     np.array([nominal.x[v] for v in variables]),
                                     nominal.radius)["x"]
        rows.append(_compare_row("nominal optimum", dict(zip(variables, x_nominal.tolist())),
                                 model, params, variables, uncertain, box, d["grid"]))
        columns = ["design", *variables, "rho_nominal", "rho_worst",
                   *[f"worst_{k}" for k in uncertain]]
        exported = _exported_worst(model, params, variables, uncertain, box, opt, d)
        checks.append(exported["check"])
        return Result(
            **verdict(checks),
            gains=opt.x,
            objective={"name": "worst-case spectral radius", "value": exported["value"],
                       "epigraph_t": opt.t, "structure": exported["structure"],
                       "recommended": exported["recommended"]},
            closed_loop={"domain": "z", "spectral_radius_nominal": rows[0][len(variables) + 1],
                         "spectral_radius_worst": exported["value"]},
            certificate={"worst_case": opt.worst_case, "scenarios": opt.scenarios,
                         "active_constraints": opt.active, "polish": exported["note"],
                         "uncertainty": {k: list(v) for k, v in d["uncertainty"].items()}},
            tables={"comparison": table(columns, rows),
                    "sensitivity": exported["sensitivity"],
                    "exchange": table(list(opt.rounds[0]), [list(r.values()) for r in opt.rounds])},
            solver={"name": "ipopt (CasADi), scenario exchange", "time_s": time.perf_counter() - t0,
                    "rounds": len(opt.rounds)},
            verification=checks, **base)


def _exported_worst(model, params, variables, uncertain, box, opt, d):
    """The worst case of the exported gains in 40 digits, its structure and sensitivity.

    The radius is evaluated at the worst scenario and at every active one from
    the float64 gains; the active roots there are simple in the seed problems
    (a minimax of several scenarios, each a smooth branch), so float64 resolves
    them to ~1e-15 and no coalescence polish is needed: where a scenario has a
    multiple leading root, the structure says so.
    """
    from ..design.sensitivity import recommended_rounding, sensitivity_table
    from .spectral import extended_radius_at

    x = np.array([opt.x[v] for v in variables])
    scenarios = [opt.worst_case] + [a["scenario"] for a in opt.active]
    values = [extended_radius_at(model, {**params, **s}, variables, x) for s in scenarios]
    value = max(values)
    parts, multiple = [], False
    for item in opt.active:
        F, _ = model.closed_loop_matrices({**params, **item["scenario"], **opt.x})
        groups = spectral.leading_root_groups(np.linalg.eigvals(F))
        multiple |= any(g["multiplicity"] > 1 for g in groups)
        where = ", ".join(f"{k} = {v:g}" for k, v in item["scenario"].items())
        parts.append(f"{where}: " + "; ".join(f"{g['kind']} x{g['multiplicity']}"
                                              for g in groups))
    note = ("not polished: a multiple leading root at an active scenario (see structure)"
            if multiple else f"simple leading roots at {len(opt.active)} active scenarios: "
                             "float64 gains resolve them, no polish needed")
    screen = [{**params, **s} for s in opt.scenarios + scenarios]

    def radius_of(points):
        return np.max([spectral.spectral_radius_at(model, p, variables, points)
                       for p in screen], axis=0)

    def refine(g):
        return robust.worst_case(model, params, dict(zip(variables, g)), uncertain, box,
                                 d["grid"])[0]

    sens = sensitivity_table(radius_of, x, refine=refine)
    gap = abs(value - opt.worst) / value
    return {"value": value, "structure": " | ".join(parts), "note": note,
            "sensitivity": sens, "recommended": recommended_rounding(sens, value),
            "check": check("40-digit worst case of the exported gains agrees with the float64 "
                           "worst case over the box", gap <= 1e-9, gap,
                           f"{value:.12g} vs {opt.worst:.12g}")}


def _compare_row(label, x, model, params, variables, uncertain, box, grid):
    # Mean modulus of the leading cluster: optima have coalesced roots (module spectral).
    nominal = float(spectral.leading_radius(model, params, variables,
                                            [x[v] for v in variables])[0])
    worst, scenario, _ = robust.worst_case(model, params, x, uncertain, box, grid)
    return [label, *[float(x[v]) for v in variables], nominal, worst,
            *[scenario[k] for k in uncertain]]


def _checks(model, params, variables, bounds, uncertain, box, opt, d):
    """Independent checks of a robust optimum."""
    gap = abs(opt.worst - opt.t) / opt.t
    checks = [check(f"worst case over the box ({d['grid']}^{len(box)} grid + local "
                    "maximisation) equals the optimised t", gap <= robust.EXCHANGE_TOL, gap,
                    f"t = {opt.t:.8g}, verified {opt.worst:.8g}")]
    # Every design of a dense grid, screened by a coarse uncertainty grid that holds the
    # box corners (a lower bound of its worst case); candidates below t are re-checked exactly.
    axes = [np.linspace(lo, hi, d["design_grid"]) for lo, hi in bounds]
    designs = np.stack([m.ravel() for m in np.meshgrid(*axes, indexing="ij")], -1)
    coarse = [np.linspace(lo, hi, 9) for lo, hi in box]
    thetas = np.stack([m.ravel() for m in np.meshgrid(*coarse, indexing="ij")], -1)
    lower = np.zeros(len(designs))
    for theta in thetas:
        p = {**params, **dict(zip(uncertain, theta))}
        lower = np.maximum(lower, spectral.spectral_radius_at(model, p, variables, designs))
    suspects = designs[lower < opt.t * (1 - 1e-9)]
    better = []
    for x in suspects[np.argsort(lower[lower < opt.t * (1 - 1e-9)])][:20]:
        worst, _, _ = robust.worst_case(model, params, dict(zip(variables, x)), uncertain, box,
                                        d["grid"])
        if worst < opt.t * (1 - 1e-6):
            better.append((worst, x))
    checks.append(check(f"no design of a {d['design_grid']}^{len(bounds)} grid has a smaller "
                        "worst case", not better, float(lower.min()),
                        f"{len(suspects)} grid designs below t on a 9^{len(box)} screen, "
                        f"{len(better)} confirmed better"))
    for item in opt.active:
        scenario = item["scenario"]
        rho = float(spectral.spectral_radius_at(
            model, {**params, **scenario}, variables,
            np.array([[opt.x[v] for v in variables]]))[0])
        item["radius"] = rho
    on = [abs(item["radius"] - opt.t) <= 1e-6 * opt.t for item in opt.active]
    checks.append(check("every active scenario has radius t (eigenvalues)", bool(on) and all(on),
                        len(on), f"{sum(on)} of {len(on)} active conditions on |z| = t"))
    return checks


def _list_of(value, key, path):
    """``value`` if it is a non-empty list (of rows), else a one-line error naming ``key``."""
    if not isinstance(value, list) or not value:
        raise ProblemFileError(f"must be a non-empty list of rows; got {fields.short(value)}",
                               path, key)
    return value


class RobustWeightingKind(KindBase):
    """``robust-weighting``: one H for a range of sampling periods and plant parameters.

    ``[design]``: ``law`` or ``G0`` (the continuous law, default A on the
    LST), ``T_range`` = [low, high] s, ``uncertainty`` = {parameter = [low,
    high]} of the model (a built-in one's, or those a state-space plant
    declares under ``[model.parameters]``), ``gain_limit`` (every |G_W,j| <=
    gain_limit max|G0|, default 2), ``compare`` = [[h1, ..., hn], ...] fixed
    weightings (default the first state's and the first two states', the
    seed's [1, 0, 0, 0] and [1, 1, 0, 0] on the LST), ``samples`` (random
    weightings of the independent check, default 4000). Any continuous plant;
    with m > 1 inputs G0 and each ``compare`` entry are m rows (default
    H = [I 0]). Method: :mod:`redesign.design.weighting.robust`.
    """

    KIND = "robust-weighting"

    @staticmethod
    def validate_design(design, model, params, path):
        from .common import gain_from_design
        from .digital import _multi_input_law, continuous_plant_shape
        from .optimal_h import OptimalHKind

        n, m = continuous_plant_shape(model, params, path, RobustWeightingKind.KIND)
        fields.no_unknown(design, {"law", "G0", "T_range", "uncertainty", "gain_limit",
                                   "compare", "samples"}, "design", path)
        if m == 1:
            first_two, first, _ = OptimalHKind.seed_choices(n)
            G0, law = gain_from_design(design, path, key="G0", model=model)
            default_compare = [first, first_two]
        else:
            G0, _, law = _multi_input_law(design, "design.", path, n, m)
            G0, law = np.asarray(G0).tolist(), None
            default_compare = list(OptimalHKind.seed_choices(n, m))
        T_lo, T_hi = fields.interval(design.get("T_range", [0.01, 0.2]), "design.T_range", path)
        if T_lo <= 0 or T_hi > fields.LIMITS["time"]:
            raise ProblemFileError(f"must lie in (0, {fields.LIMITS['time']:g}] s", path,
                                   "design.T_range")
        box = uncertainty_box(fields.table(design.get("uncertainty", {}),
                                           "design.uncertainty", path), model, params, path)
        compare = []
        for i, h in enumerate(_list_of(design.get("compare", default_compare), "design.compare",
                                       path)):
            key = f"design.compare[{i}]"
            if m == 1:
                compare.append(fields.number_list(h, key, path, n,
                                                  maximum=fields.LIMITS["weight"]))
            else:
                compare.append(fields.matrix(h, key, path, (m, n),
                                             maximum=fields.LIMITS["weight"]))
                if np.linalg.matrix_rank(np.array(compare[-1])) < m:
                    raise ProblemFileError(f"must have rank {m} (one independent row per "
                                           "input)", path, key)
        if any(not np.any(h) for h in compare):
            raise ProblemFileError("a weighting cannot be all zero", path, "design.compare")
        return {"G0": G0, "law": law, "T_range": (T_lo, T_hi), "uncertainty": box,
                "gain_limit": fields.number(design.get("gain_limit", 2.0), "design.gain_limit",
                                            path, 0.0, True, 1e6),
                "compare": compare,
                "samples": fields.integer(design.get("samples", 4000), "design.samples", path,
                                          10, 10**6)}

    @staticmethod
    def solve(problem):
        from ..design.weighting import robust as rw

        model, params, d = problem.model, problem.model_params, problem.design
        G0 = np.atleast_2d(np.array(d["G0"], float))
        names = list(d["uncertainty"])
        box = [d["T_range"], *d["uncertainty"].values()]
        cap = d["gain_limit"] * float(np.abs(G0).max())
        base = result_base(problem, RobustWeightingKind.KIND)
        t0 = time.perf_counter()
        starts = [np.asarray(h, float) for h in d["compare"]]
        try:
            opt = rw.minimise_worst_weighting(model, params, G0, names, box, cap, starts)
        except SolverError as exc:
            return Result(status="failed", message=str(exc), **base)
        sampled, better = _sampled_weightings_check(rw, model, params, G0, names, box, cap, opt,
                                                    d["samples"])
        for _ in range(CONTINUATIONS):
            # a sampled weighting beat the exchange's local minimax: continue from it
            if better is None or opt.H.ndim > 1:
                break
            try:
                again = rw.continue_from(model, params, G0, names, box, cap, opt, better)
            except SolverError:
                break
            if not again.worst < opt.worst:
                break
            again.rounds = opt.rounds + again.rounds
            opt = again
            sampled, better = _sampled_weightings_check(rw, model, params, G0, names, box, cap,
                                                        opt, d["samples"])
        dense = _box_worst(rw, model, params, G0, names, box, cap, opt.H, dense=True)
        for _ in range(DENSE_ROUNDS):
            # the denser check found a worse point: the exchange goes on with it in the set
            # and with the denser grid as its own check (one input; with several the check
            # below fails instead)
            if dense[0] <= opt.worst * (1 + robust.EXCHANGE_TOL) or opt.H.ndim > 1:
                break
            try:
                again = rw.continue_from(model, params, G0, names, box, cap, opt, opt.H,
                                         grid=_dense_grid(names), extra=[dense[1]])
            except SolverError:
                break
            again.rounds = opt.rounds + again.rounds
            opt = again
            dense = _box_worst(rw, model, params, G0, names, box, cap, opt.H, dense=True)
            sampled, _ = _sampled_weightings_check(rw, model, params, G0, names, box, cap,
                                                   opt, d["samples"])
        rows = [["robust optimum", *opt.H.ravel().tolist(), opt.worst,
                 *[opt.worst_case[k] for k in ["T", *names]]]]
        for h in starts:
            H = h / np.linalg.norm(h) if h.ndim == 1 else rw.wi.orthonormal_rows(h)
            value, point, _ = _box_worst(rw, model, params, G0, names, box, cap, H)
            label = "H = " + _bracketed(h)
            rows.append([label, *H.ravel().tolist(), value, *point.tolist()])
        checks = [check("worst case over the box (the exchange's last check: 13 log-spaced T "
                        "x 5 per parameter, or the denser grid after a continuation from it, "
                        "+ local maximisation) equals the scenario-set radius",
                        abs(opt.worst - opt.t) <= robust.EXCHANGE_TOL * opt.t,
                        abs(opt.worst - opt.t) / opt.t, f"{opt.worst:.8g} vs {opt.t:.8g}"),
                  check(f"worst case over a denser grid ({_dense_grid(names)[0]} log-spaced T x "
                        f"{_dense_grid(names)[1]} per parameter, + local maximisation from "
                        f"{DENSE_POLISH} maxima) is no larger",
                        dense[0] <= opt.worst * (1 + robust.EXCHANGE_TOL),
                        (dense[0] - opt.worst) / opt.worst,
                        f"{dense[0]:.10g} vs {opt.worst:.10g} at "
                        + ", ".join(f"{k} = {v:.6g}" for k, v in zip(["T", *names],
                                                                   dense[1].tolist()))),
                  sampled]
        m, n = G0.shape
        entries = (matrix_columns("h", m, n) if m > 1 else [f"h{j}" for j in range(1, n + 1)])
        columns = ["design", *entries, "rho_worst",
                   "worst_T",
                   *[f"worst_{k}" for k in names]]
        value, structure, value_check = _exported_weighting_worst(model, params, G0, names,
                                                                  opt)
        checks.append(value_check)
        sensitivity, recommended = _weighting_sensitivity(rw, model, params, G0, names, box,
                                                          cap, opt, value)
        return Result(
            **verdict(checks),
            gains={"H": opt.H.tolist()},
            objective={"name": "worst-case spectral radius", "value": value,
                       "structure": structure, "recommended": recommended},
            certificate={"worst_case": opt.worst_case, "scenarios": opt.scenarios,
                         "gain_cap": cap},
            tables={"comparison": table(columns, rows),
                    "exchange": table(list(opt.rounds[0]), [list(r.values())
                                                            for r in opt.rounds]),
                    "sensitivity": sensitivity},
            solver={"name": "ipopt (CasADi) + Nelder-Mead polish, scenario exchange",
                    "time_s": time.perf_counter() - t0, "rounds": len(opt.rounds)},
            verification=checks, **base)


def _bracketed(h):
    """``[1, 0, 0, 0]`` or ``[[1, 0, 0, 0], [0, 1, 0, 0]]`` (numbers as %g)."""
    h = np.asarray(h, float)
    if h.ndim > 1:
        return "[" + ", ".join(_bracketed(row) for row in h) + "]"
    return "[" + ", ".join(f"{v:g}" for v in h) + "]"


def _exported_weighting_worst(model, params, G0, names, opt):
    """40-digit radius of the exported H at the worst scenario and every active one.

    G_W(T) is formed from the float64 H in 50 digits at each scenario
    (:func:`redesign.design.weighting.polish.weighting_radius`). Returns (value, structure, check).
    """
    from ..design.weighting import robust as rw
    from ..design.digital import redesign_matrices
    from ..design.weighting.polish import weighting_radius

    keys = ["T", *names]
    points = []
    for s in [opt.worst_case, *opt.scenarios]:  # the worst case is one of the scenarios
        if not any(all(abs(s[k] - q[k]) <= 1e-6 * max(1.0, abs(q[k])) for k in keys)
                   for q in points):
            points.append(s)
    float_radius = [rw.radius_and_gain(rw.scenario_data(model, params, G0, names,
                                                        np.array([s[k] for k in keys])),
                                       opt.H)[0] for s in points]
    active = [s for s, r in zip(points, float_radius) if r >= opt.t * (1 - 1e-6)]
    values, parts = [], []
    for s in active:
        A, B = model.state_space({**params, **{k: s[k] for k in names}})
        values.append(weighting_radius(A, B, G0, float(s["T"]), opt.H))
        mats = redesign_matrices(A, B, G0, float(s["T"]))
        G_W = rw.wi.gains(np.reshape(opt.H, (B.shape[1], -1))[None], mats["theta"], mats["D"])[0]
        groups = spectral.leading_root_groups(np.linalg.eigvals(
            mats["phi"] - mats["theta"] @ G_W))
        parts.append(", ".join(f"{k} = {s[k]:g}" for k in keys) + ": " + "; ".join(
            f"{g['kind']} x{g['multiplicity']}" for g in groups))
    value = max(values)
    gap = abs(value - opt.worst) / value
    return value, " | ".join(parts), check(
        "40-digit worst case of the exported H agrees with the float64 worst case",
        gap <= 1e-6, gap, f"{value:.12g} vs {opt.worst:.12g} at {len(active)} active scenarios")


def _scenario_set_worst(datas, Hs, cap):
    """Worst radius of stacked weightings ``Hs`` (N, n m: rows of H one after the
    other) over a scenario set; inf where a redesigned gain exceeds ``cap``. A
    lower bound of the worst case over the box."""
    from ..design.weighting import inputs as wi
    from ..design.weighting import radii_for_weightings

    Hs = np.atleast_2d(np.asarray(Hs, float))
    lower = np.zeros(len(Hs))
    if isinstance(datas[0], dict):  # several inputs
        n, m = datas[0]["theta"].shape
        stacked = Hs.reshape(len(Hs), m, n)
        for mats in datas:
            G = wi.gains(stacked, mats["theta"], mats["D"])
            rho = wi.radii(G, mats["phi"], mats["theta"])
            big = ~(np.abs(np.nan_to_num(G, nan=np.inf)).max(axis=(1, 2)) <= cap * (1 + 1e-6))
            lower = np.maximum(lower, np.where(big | ~np.isfinite(rho), np.inf, rho))
        return lower
    for L, theta, D in datas:
        lead = Hs @ theta
        Hs = np.where(lead[:, None] < 0, -Hs, Hs)
        lead = np.abs(lead)
        gains = np.abs(Hs @ D) / np.maximum(lead, 1e-300)[:, None]
        rho = radii_for_weightings(L, Hs)
        rho = np.where((gains.max(axis=1) <= cap * (1 + 1e-6)) & np.isfinite(rho), rho,
                       np.inf)
        lower = np.maximum(lower, rho)
    return lower


def _weighting_sensitivity(rw, model, params, G0, names, box, cap, opt, value):
    """Sensitivity table of the exported H: screened on the scenario set, each row's
    worst case then taken over the whole box (as the optimum's)."""
    from ..design.sensitivity import recommended_rounding, sensitivity_table

    datas = [rw.scenario_data(model, params, G0, names,
                              np.array([s[k] for k in ["T", *names]])) for s in opt.scenarios]

    def refine(H):
        return _box_worst(rw, model, params, G0, names, box, cap,
                          np.reshape(np.asarray(H, float), opt.H.shape))[0]

    sens = sensitivity_table(lambda Hs: _scenario_set_worst(datas, Hs, cap), opt.H,
                             refine=refine)
    return sens, recommended_rounding(sens, value)


def _box_worst(rw, model, params, G0, names, box, cap, H, dense=False):
    """Worst case of weighting H over the box as the exchange verifies it
    (:func:`redesign.design.robust.worst_case_over`: 13 log-spaced T x 5 per parameter,
    3 local maximisations), or with ``dense`` as the final check does
    (:func:`_dense_grid`, :data:`DENSE_POLISH`): (value, point, grid values)."""
    T_points, per_parameter = _dense_grid(names) if dense else (13, 5)
    counts, polish = [T_points] + [per_parameter] * len(names), DENSE_POLISH if dense else 3
    return robust.worst_case_over(
        rw.scenario_radius(model, params, G0, names, H, cap), box, counts, polish,
        ["log"] + ["linear"] * len(names))


def _dense_grid(names):
    """(T points, points per parameter) of the final check of the exported weighting over
    the box: 41 log-spaced T, 21 points for one parameter, 11 each for several. The
    exchange's own 13 x 5 missed a ridge along T = 0.05 s of the servo of the tests by
    1.2e-5; 25 x 9 missed it too, 41 x 21 finds it."""
    return 41, 21 if len(names) <= 1 else 11


#: Local maximisations of the final check, from the grid's largest local maxima.
DENSE_POLISH = 8
#: Exchange continuations from a point the final check finds above the reported worst case.
DENSE_ROUNDS = 3


#: Continuations of the exchange from a sampled weighting better than its result (one
#: input): on the servo of the tests with 1000 samples, one continuation lowers the worst
#: case by 8e-5 and the next check finds nothing better.
CONTINUATIONS = 2


def _sampled_weightings_check(rw, model, params, G0, names, box, cap, opt, samples):
    """Random unit weightings around and far from the optimum, screened on the final
    scenario set (a lower bound of their worst case); any below t is re-checked on the box.
    Returns the check and the best weighting confirmed better on the box (or None)."""
    datas = [rw.scenario_data(model, params, G0, names,
                              np.array([s[k] for k in ["T", *names]])) for s in opt.scenarios]
    rng = np.random.default_rng(3)
    if isinstance(datas[0], dict):
        # several inputs: the frame's coordinates at the reference scenario (the first);
        # far points are uniform over the weightings admissible there
        frame = rw.wi.WeightingFrame(datas[0]["theta"], datas[0]["D"])
        z0 = frame.coordinates(opt.H, datas[0]["theta"])
        near = z0 + rng.normal(scale=1e-2, size=(samples // 2, z0.size))
        far, _ = rw.wi.admissible_sample(frame, datas[0], cap, samples - samples // 2, seed=3)
        Hs = frame.weighting(np.vstack([near, far])).reshape(-1, opt.H.size)
    else:
        S = rw.column_scaling(datas[0][0])
        v0 = opt.H / S
        v0 /= np.linalg.norm(v0)
        near = v0 + rng.normal(scale=1e-2, size=(samples // 2, v0.size))
        far = rng.normal(size=(samples - samples // 2, v0.size))
        Hs = np.vstack([near, far]) * S
        Hs /= np.linalg.norm(Hs, axis=1, keepdims=True)
    lower = _scenario_set_worst(datas, Hs, cap)
    suspects = np.flatnonzero(lower < opt.t * (1 - 1e-9))
    better, best = 0, None
    for i in suspects[np.argsort(lower[suspects])][:5]:
        H = Hs[i].reshape(opt.H.shape)
        value, _, _ = _box_worst(rw, model, params, G0, names, box, cap, H)
        if value < opt.worst * (1 - 1e-6):
            better += 1
            if best is None or value < best[0]:
                best = (value, H)
    return (check(f"no better weighting among {len(Hs)} random ones", better == 0,
                  float(lower.min()), f"{len(suspects)} below t on the scenario set, "
                  f"{better} confirmed better on the box"),
            None if best is None else best[1])
