"""Problem kinds realising state feedback by output feedback (Kuo & Singh 1974, ch. 6).

``dynamic-controller``
    The seed's procedure with given controller denominators beta
    (Examples 6-1 and 6-2): F, K, d, alpha, H and the closed loop.
``output-feedback``
    The controller poles chosen by optimisation: real poles in a band
    ``pole_factor`` times the slowest state-feedback decay rate, minimising
    the relative L2 mismatch of the output step responses of the
    output-feedback and state-feedback loops.

The maths is in :mod:`redesign.design.dynamic`; both kinds share :func:`_plant_and_gain`,
:func:`_assemble` and the verification in :func:`_checks`.
"""

import dataclasses
import time

import numpy as np

from ..errors import DimensionError, ParameterError, ProblemFileError
from ..problems import fields
from ..problems.result import Result, table
from .common import (KindBase, check, gain_from_design, pole_text, poles_sorted, result_base,
                     verdict)
from ..design import dynamic

#: Response samples on the comparison horizon.
POINTS = 1000


def _validate_common(design, model, path, extra):
    """Gain source, outputs and p: the design keys both kinds share."""
    fields.no_unknown(design, {"poles", "G", "law", "outputs", "p", "horizon"} | extra,
                      "design", path)
    out = {}
    sources = [k for k in ("poles", "G", "law") if k in design]
    if len(sources) > 1:
        raise ProblemFileError(f"give one of design.poles, design.G, design.law; got "
                               f"{', '.join(sources)}", path, f"design.{sources[1]}")
    if "poles" in design:
        from ..design.placement import check_pole_set

        poles = fields.complex_list(design["poles"], "design.poles", path)
        try:
            out["poles"] = list(check_pole_set(poles, model.ORDER))
        except (ParameterError, DimensionError) as exc:
            raise ProblemFileError(str(exc), path, "design.poles") from None
        out["G"], out["law"] = None, None
    elif "G" in design and _inputs(model) > 1:  # m rows of n gains
        out["G"] = fields.matrix(design["G"], "design.G", path, (_inputs(model), model.ORDER),
                                 maximum=fields.LIMITS["gain"])
        out["law"], out["poles"] = None, None
    elif "G" in design or hasattr(model, "CONTROL_LAWS"):
        out["G"], out["law"] = gain_from_design(design, path, model=model)
        out["poles"] = None
    else:
        raise ProblemFileError("give the state feedback as design.poles or design.G", path,
                               "design")
    names = design.get("outputs", list(model.OUTPUTS[:1]))
    if not isinstance(names, list) or not names:
        raise ProblemFileError(f"must be a non-empty list of output names; got {names!r}",
                               path, "design.outputs")
    for i, name in enumerate(names):
        fields.string(name, f"design.outputs[{i}]", path, list(model.OUTPUTS))
    if len(set(names)) != len(names):
        raise ProblemFileError("lists an output twice", path, "design.outputs")
    out["outputs"] = names
    out["p"] = (fields.integer(design["p"], "design.p", path, 1, model.ORDER)
                if "p" in design else None)
    out["horizon"] = (fields.number(design["horizon"], "design.horizon", path, 0.0, True,
                                    fields.LIMITS["time"]) if "horizon" in design else None)
    return out


def _inputs(model):
    from .lqr import plant_shape

    return plant_shape(model)[1]


#: Name of the check that the realised loop is stable.
STABLE_CHECK = "closed loop with the realised controller is stable"


def _plant_and_gain(problem):
    """(A, B, C, D, dt, G) of the problem, G placed from the poles if given."""
    return _plant_and_gain_of(problem.model, problem.model_params, problem.design)


def _plant_and_gain_of(model, params, d):
    """:func:`_plant_and_gain` from the model, its parameters and the validated design."""
    A, B = model.state_space(params)
    C, D = model.output_matrix(params, d["outputs"])
    dt = model.sampling_period(params)
    if d["poles"] is not None:
        from ..design.placement import place_poles

        G = np.atleast_2d(place_poles(A, B, np.array(d["poles"]))[0])
    else:
        G = np.atleast_2d(np.asarray(d["G"], float))
    return A, B, C, D, dt, G


def _horizon(problem, sf_poles, dt):
    """Comparison horizon: design.horizon, else 10 slowest state-feedback time constants."""
    if problem.design["horizon"] is not None:
        return problem.design["horizon"]
    if dt is not None:
        slowest = np.abs(sf_poles).max()
        return dt * max(20, int(np.ceil(10 / max(-np.log(max(slowest, 1e-12)), 1e-3))))
    return 10.0 / np.abs(sf_poles.real).min()


def _times(horizon, dt):
    return np.arange(0.0, horizon + dt / 2, dt) if dt is not None else \
        np.linspace(0.0, horizon, POINTS)


def _responses(A, B, C, D, G, loop, times, dt):
    """First-output unit-step responses (input r at u) of state and output feedback."""
    from ..analysis.response import sampled_step

    discrete = dt is not None
    steps = times / dt if discrete else times
    y_sf = sampled_step(A - B @ G, B, (C - D @ G)[:1], steps, discrete)[:, 0]
    if loop is None:
        return y_sf, None
    y_of = sampled_step(np.asarray(loop.A), np.asarray(loop.B), np.asarray(loop.C)[:1],
                        steps, discrete)[:, 0]
    return y_sf, y_of


def mismatch(y_sf, y_of):
    """Relative L2 difference ||y_of - y_sf|| / ||y_sf|| on the sample grid."""
    return float(np.linalg.norm(y_of - y_sf) / max(np.linalg.norm(y_sf), 1e-300))


def _stable(poles, dt):
    poles = np.asarray(poles, complex)
    if not poles.size:
        return True, -np.inf
    margin = float(np.abs(poles).max() - 1.0) if dt is not None else float(poles.real.max())
    return margin < 0, margin


def _loop(A, B, C, D, series, betas, dt):
    elements = dynamic.controller_elements(series, betas)
    loop = dynamic.closed_loop(A, B, C, D, dynamic.controller_system(elements, dt), dt)
    return elements, loop


def _siso_polynomials(A, B, C, D, element, dt):
    """Plant G = nG/dG and closed loop Y/R = nG dH / (dG dH + nG nH), highest power first."""
    import control

    plant = control.ss2tf(control.ss(A, B, C[:1], D[:1], dt if dt is not None else 0))
    nG, dG = np.asarray(plant.num[0][0], float), np.asarray(plant.den[0][0], float)
    # ss2tf leaves rounding-level leading numerator terms (1e-16 s^2 for 1/s^3 plants).
    nG = dynamic.trim(np.where(np.abs(nG) <= 1e-12 * np.abs(nG).max(), 0.0, nG))
    nH, dH = element.transfer(dt is not None)
    num = np.polymul(nG, dH)
    den = np.polyadd(np.polymul(dG, dH), np.polymul(nG, nH))
    lead = den[np.flatnonzero(den)[0]]
    return (nG, dG), (dynamic.trim(num / lead), dynamic.trim(den / lead))


def _checks(A, B, C, D, G, series, elements, loop, dt):
    """Independent checks of one realisation, and the closed-loop pole sets."""
    O = dynamic.derivative_stack(A, B, C, D, G, series.p, series.discrete)
    residual = float(np.linalg.norm(series.F @ O - G) / np.linalg.norm(G))
    sf = np.linalg.eigvals(A - B @ G)
    truncated = dynamic.truncated_poles(A, B, C, D, series)
    keep = dynamic.contains_poles(truncated, sf)
    worst = 0.0
    for i, row in enumerate(elements):
        for j, el in enumerate(row):
            q = el.denominator.size - 1
            back = dynamic.series_of(el.numerator, el.denominator, q + 1)
            ref = series.coefficients[i, j, :q + 1]
            ref = np.pad(ref, (0, q + 1 - ref.size))
            worst = max(worst, float(np.abs(back - ref).max() / max(np.abs(ref).max(), 1e-300)))
    poles = np.linalg.eigvals(np.asarray(loop.A)) if np.size(loop.A) else np.array([])
    stable, margin = _stable(poles, dt)
    checks = [
        check("F O = G (eq. 6-18 / 6-58)", residual <= 1e-9, residual,
              f"relative residual {residual:.1e}"),
        check("truncated series keeps every state-feedback pole", keep <= 1e-7, keep,
              f"largest relative distance {keep:.1e} ({len(truncated)} closed-loop poles)"),
        check("series of the realised H repeats the truncated series", worst <= 1e-9, worst,
              f"largest relative difference {worst:.1e}"),
        check(STABLE_CHECK, stable, margin,
              ("max |z| - 1" if dt is not None else "max Re s") + f" = {margin:.4g}"),
    ]
    if len(elements) == 1 and len(elements[0]) == 1:
        _, (num, den) = _siso_polynomials(A, B, C, D, elements[0][0], dt)
        roots = np.roots(den)
        both = max(dynamic.contains_poles(roots, poles), dynamic.contains_poles(poles, roots))
        checks.append(check("closed-loop poles: state space vs. characteristic polynomial",
                            both <= 1e-6 and roots.size == poles.size, both,
                            f"largest relative distance {both:.1e}"))
    return checks, sf, truncated, poles


def _controller_key(elements, dt):
    """Result key ``controller`` = {num, den, dt}; nested r x m lists unless SISO."""
    discrete = dt is not None
    nums = [[el.transfer(discrete)[0].tolist() for el in row] for row in elements]
    dens = [[el.transfer(discrete)[1].tolist() for el in row] for row in elements]
    if len(elements) == 1 and len(elements[0]) == 1:
        num, den = np.array(nums[0][0]), np.array(dens[0][0])
        # The seed's way of printing H: gain times monic numerator over monic denominator.
        monic = {"gain": num[0] / den[0], "num": (num / num[0]).tolist(),
                 "den": (den / den[0]).tolist()}
        return {"num": nums[0][0], "den": dens[0][0], "dt": dt, "monic": monic}
    return {"num": nums, "den": dens, "dt": dt}


def _series_gains(series, elements, G):
    """gains: G, F, K, d, alpha, beta (flat for SISO, r x m nested otherwise)."""
    r, m, p = series.coefficients.shape
    K = series.coefficients[:, :, 0]
    d = np.divide(series.coefficients, K[:, :, None], out=np.full_like(series.coefficients,
                  np.nan), where=K[:, :, None] != 0)
    alpha = [[(el.numerator[1:] / K[i, j]).tolist() if K[i, j] != 0 else None
              for j, el in enumerate(row)] for i, row in enumerate(elements)]
    beta = [[el.denominator[1:].tolist() for el in row] for row in elements]
    siso = r == 1 and m == 1
    return {"G": G.ravel().tolist() if G.shape[0] == 1 else G.tolist(),
            "F": series.F.ravel().tolist() if r == 1 else series.F.tolist(),
            "K": float(K[0, 0]) if siso else K.tolist(),
            "d": d[0, 0].tolist() if siso else d.tolist(),
            "alpha": alpha[0][0] if siso else alpha,
            "beta": beta[0][0] if siso else beta}


def _realisation(problem, betas_for):
    """Series, controller and loop; ``betas_for(series)`` gives the denominators."""
    A, B, C, D, dt, G = _plant_and_gain(problem)
    series = dynamic.truncated_series(A, B, C, D, G, problem.design["p"], dt is not None)
    return (A, B, C, D, dt, G), series, betas_for(series)


def _assemble(problem, kind, parts, series, elements, loop, t0, extra_checks=(),
              objective=None, extra_tables=None, extra_gains=None):
    """The Result of a realisation (shared by both kinds)."""
    A, B, C, D, dt, G = parts
    base = result_base(problem, kind)
    checks, sf, truncated, poles = _checks(A, B, C, D, G, series, elements, loop, dt)
    checks += list(extra_checks)
    horizon = _horizon(problem, sf, dt)
    times = _times(horizon, dt)
    y_sf, y_of = _responses(A, B, C, D, G, loop, times, dt)
    closed = {"domain": "z" if dt is not None else "s", "T": dt,
              "poles": poles_sorted(poles).tolist(),
              "state_feedback_poles": poles_sorted(sf).tolist(),
              "truncated_series_poles": poles_sorted(truncated).tolist(),
              "distance_to_state_feedback": dynamic.contains_poles(poles, sf),
              "step_mismatch": mismatch(y_sf, y_of), "horizon_s": horizon,
              "free_elements": series.free, "series_terms": series.p}
    controller = _controller_key(elements, dt)
    if len(elements) == 1 and len(elements[0]) == 1:
        (nG, dG), (num, den) = _siso_polynomials(A, B, C, D, elements[0][0], dt)
        closed["transfer"] = {"num": num.tolist(), "den": den.tolist()}
        if dt is None:
            nH, dH = elements[0][0].transfer(False)
            cnum = np.polymul(dG, dH)
            cden = np.polyadd(np.polymul(dG, dH), np.polymul(nG, np.polysub(nH, dH)))
            lead = cden[np.flatnonzero(cden)[0]]
            controller["cascade"] = {"num": dynamic.trim(cnum / lead).tolist(),
                                     "den": dynamic.trim(cden / lead).tolist()}
            checks.append(_cascade_check(nG, dG, controller["cascade"], num, den))
    gains = _series_gains(series, elements, G)
    gains.update(extra_gains or {})
    step_rows = []
    for label, y in (("state feedback", y_sf), ("output feedback", y_of)):
        step_rows.append([label, float(y[-1]), float(y.max()), float(y.min())])
    tables = {"step": table(["loop", "final", "max", "min"], step_rows),
              "pole_comparison": pole_comparison(sf, poles)}
    tables.update(extra_tables or {})
    result = Result(**verdict(checks),
                    gains=gains, objective=objective, closed_loop=closed, tables=tables,
                    solver={"name": "redesign.design.dynamic", "time_s": time.perf_counter() - t0},
                    verification=checks, controller=controller, **base)
    return result


def pole_comparison(requested, achieved):
    """Table: each state-feedback (requested) pole, the nearest closed-loop pole of the
    realised loop, and their distance relative to ``max(|requested|, 1)``."""
    achieved = np.asarray(achieved, complex)
    rows = []
    for p in poles_sorted(requested):
        p = complex(p)
        nearest = complex(achieved[np.argmin(np.abs(achieved - p))]) if achieved.size else None
        rows.append([p, nearest, None if nearest is None else abs(nearest - p) / max(abs(p), 1.0)])
    return table(["state_feedback_pole", "nearest_closed_loop_pole", "relative_distance"],
                 rows)


def _cascade_check(nG, dG, cascade, num, den):
    """G_c G / (1 + G_c G) equals the feedback-controller Y/R on the imaginary axis (eq. 6-32)."""
    s = 1j * np.geomspace(1e-2, 1e3, 25)
    Gp = np.polyval(nG, s) / np.polyval(dG, s)
    Gc = np.polyval(cascade["num"], s) / np.polyval(cascade["den"], s)
    lhs = Gc * Gp / (1 + Gc * Gp)
    rhs = np.polyval(num, s) / np.polyval(den, s)
    err = float(np.max(np.abs(lhs - rhs) / np.maximum(np.abs(rhs), 1e-300)))
    return check("cascade G_c = 1/(1 + G(H - 1)) gives the same Y/R (eq. 6-32)", err <= 1e-8,
                 err, f"largest relative difference on s = j[0.01, 1000] rad/s: {err:.1e}")


def _betas_field(value, path, outputs, inputs=1):
    """design.beta as one list per controller element (inputs x outputs).

    Given as one list (every element), one list per output (each input's
    elements alike), or, with several inputs, a list per input of one list per
    output.
    """
    key = "design.beta"
    r = len(outputs)
    if not isinstance(value, list):
        raise ProblemFileError(f"must be a list of numbers or of lists; got {value!r}", path, key)

    def coefficients(v, where):
        return fields.number_list(v, where, path, maximum=fields.LIMITS["pole"])

    if all(not isinstance(v, list) for v in value):  # one list for every element
        beta = coefficients(value, key)
        return [[list(beta) for _ in range(r)] for _ in range(inputs)]
    if all(isinstance(v, list) and all(not isinstance(w, list) for w in v) for v in value):
        if len(value) != r:
            raise ProblemFileError(f"needs one coefficient list per output ({r}); got "
                                   f"{len(value)}", path, key)
        row = [coefficients(v, f"{key}[{j}]") for j, v in enumerate(value)]
        return [[list(b) for b in row] for _ in range(inputs)]
    if len(value) != inputs or any(not isinstance(v, list) or len(v) != r for v in value):
        raise ProblemFileError(f"as one list per element: {inputs} rows (inputs) of {r} lists "
                               "(outputs)", path, key)
    return [[coefficients(w, f"{key}[{i}][{j}]") for j, w in enumerate(v)]
            for i, v in enumerate(value)]


class DynamicControllerKind(KindBase):
    """``dynamic-controller``: realise u = -Gx with given controller denominators.

    ``[design]``: the state feedback as ``poles`` (placed exactly) or ``G``
    (or ``law`` for models with control laws); ``outputs`` (default: the
    model's first); ``beta`` = [beta_1, ...] (one list for every element,
    one list per output as in the seed's Examples 6-1 and 6-2, or with m
    inputs m rows of one list per output); optional ``p`` (series terms) and
    ``horizon`` (s, of the step comparison).
    """

    KIND = "dynamic-controller"

    @staticmethod
    def validate_design(design, model, params, path):
        out = _validate_common(design, model, path, {"beta"})
        if "beta" not in design:
            raise ProblemFileError("missing: the controller denominator coefficients", path,
                                   "design.beta")
        out["beta"] = _betas_field(design["beta"], path, out["outputs"], _inputs(model))
        try:
            A, B, C, D, dt, G = _plant_and_gain_of(model, params, out)
            series = dynamic.truncated_series(A, B, C, D, G, out["p"], dt is not None)
        except (ParameterError, DimensionError):
            return out  # not a fault of beta: the solve reports it
        try:  # too few coefficients for an element, or an improper element
            dynamic.controller_elements(series, out["beta"])
        except (ParameterError, DimensionError) as exc:
            raise ProblemFileError(str(exc), path, "design.beta") from None
        return out

    #: The figure's step responses (:func:`comparison`).
    figure_data = staticmethod(lambda problem, result: comparison(problem, result))

    @staticmethod
    def solve(problem):
        t0 = time.perf_counter()
        try:
            parts, series, betas = _realisation(problem, lambda s: problem.design["beta"])
            A, B, C, D, dt, G = parts
            elements, loop = _loop(A, B, C, D, series, betas, dt)
        except (ParameterError, DimensionError) as exc:
            return Result(status="failed", message=str(exc),
                          **result_base(problem, DynamicControllerKind.KIND))
        result = _assemble(problem, DynamicControllerKind.KIND, parts, series, elements, loop,
                           t0)
        stability = next(c for c in result.verification if c["name"] == STABLE_CHECK)
        if stability["passed"]:
            return result
        sf = np.asarray(result.closed_loop["state_feedback_poles"], complex)
        fastest = float(np.abs(np.log(np.abs(sf))).max() if dt is not None
                        else np.abs(sf.real).max())
        controller = np.concatenate([np.roots(el.transfer(dt is not None)[1])
                                     for row in elements for el in row] or [[]])
        where = ("max |z| - 1" if dt is not None else "max Re s") + \
            f" = {stability['value']:.4g}"
        poles = ", ".join(pole_text(p, ".4g") for p in poles_sorted(controller)) or "none"
        return dataclasses.replace(result, message=(
            f"the closed loop with the realised controller is unstable: {where}. The "
            f"controller poles (from design.beta: {poles}) should be several times "
            f"faster than the fastest state-feedback decay rate "
            f"({fastest:.4g} /s{' per sample' if dt is not None else ''}); choose design.beta "
            "so, or let kind output-feedback choose them"))


class OutputFeedbackKind(KindBase):
    """``output-feedback``: choose the controller poles to match the state-feedback response.

    ``[design]``: the gain as for ``dynamic-controller`` (``law`` = A, B, C
    for the LST), ``outputs``, ``pole_factor`` = [low, high] (default
    [2, 100]): every controller pole is real, at ``-w`` with ``w`` between
    low and high times the slowest state-feedback decay rate; ``samples``
    (default 128) points of the scrambled Sobol design that seeds the local
    searches. The objective is the relative L2 mismatch of the first
    output's unit-step responses (input at u) over ``horizon`` (default ten
    slowest time constants), with the closed loop required stable.
    """

    KIND = "output-feedback"

    @staticmethod
    def validate_design(design, model, params, path):
        out = _validate_common(design, model, path, {"pole_factor", "samples"})
        low, high = fields.interval(design.get("pole_factor", [2.0, 100.0]),
                                    "design.pole_factor", path)
        if low <= 0 or high > 1e6:
            raise ProblemFileError(f"must lie in (0, 1e6]; got [{low:g}, {high:g}]", path,
                                   "design.pole_factor")
        out["pole_factor"] = (low, high)
        out["samples"] = fields.integer(design.get("samples", 128), "design.samples", path,
                                        8, 1 << 14)
        if model.sampling_period(params) is not None:
            raise ProblemFileError("output-feedback optimises continuous-data controllers; use "
                                   "kind dynamic-controller for a sampled model", path,
                                   "model.name")
        return out

    #: The figure's step responses (:func:`comparison`).
    figure_data = staticmethod(lambda problem, result: comparison(problem, result))

    @staticmethod
    def solve(problem):
        from .dynamic_search import optimise_poles

        t0 = time.perf_counter()
        base = result_base(problem, OutputFeedbackKind.KIND)
        try:
            parts, series, _ = _realisation(problem, lambda s: None)
            A, B, C, D, dt, G = parts
            sf = np.linalg.eigvals(A - B @ G)
            rate = float(np.abs(sf.real).min())
            low, high = (f * rate for f in problem.design["pole_factor"])
            horizon = _horizon(problem, sf, None)
            times = _times(horizon, None)
            y_sf = _responses(A, B, C, D, G, None, times, None)[0]
            search = optimise_poles(
                series, low, high, problem.design["samples"],
                lambda betas: _objective(A, B, C, D, series, betas, times, y_sf))
        except (ParameterError, DimensionError) as exc:
            return Result(status="failed", message=str(exc), **base)
        if search.betas is None:
            return Result(status="failed",
                          message=f"no stable realisation found with real controller poles in "
                                  f"[{low:.4g}, {high:.4g}] rad/s ({search.evaluations} designs "
                                  "sampled; not a proof that none exists): widen "
                                  "design.pole_factor", tables=search.tables, **base)
        elements, loop = _loop(A, B, C, D, series, search.betas, dt)
        sim = _simulated_mismatch(A, B, C, D, G, loop, times)
        checks = list(search.checks) + [
            # Radau at rtol 1e-10 over ~1e3 steps: the responses agree to ~1e-8 of their size,
            # i.e. to 1e-3 of a mismatch as small as 1e-5.
            check("mismatch re-simulated by an implicit integrator (Radau)",
                  abs(sim - search.value) <= 1e-3 * search.value + 1e-8, sim,
                  f"{sim:.6g} vs {search.value:.6g}")]
        gains = {"controller_poles": search.poles,
                 "pole_band": [low, high]}
        result = _assemble(problem, OutputFeedbackKind.KIND, parts, series, elements, loop, t0,
                           checks, {"value": search.value, "sense": "min",
                                    "name": "relative L2 step-response mismatch",
                                    "active_bounds": search.active},
                           search.tables, gains)
        if result.status != "optimal":
            return result
        distance = max(row[2] for row in result.tables["pole_comparison"]["rows"])
        at_ends = f"; {len(search.active)} at an end of the band" if search.active else ""
        return dataclasses.replace(result, message=(
            f"optimal for the mismatch: the smallest relative L2 step-response mismatch "
            f"({100 * search.value:.3g} %) over real controller poles in [{low:.4g}, "
            f"{high:.4g}] rad/s{at_ends}. The realised loop does not keep the "
            f"state-feedback poles: its nearest poles are up to {100 * distance:.3g} % "
            f"from them (table pole_comparison)"))


def _objective(A, B, C, D, series, betas, times, y_sf):
    """Mismatch of one candidate against the state-feedback response ``y_sf``, or None if
    its closed loop is not stable."""
    from ..analysis.response import sampled_step

    # plain arrays: python-control's objects cost more than the rest of an evaluation
    controller = dynamic.controller_arrays(dynamic.controller_elements(series, betas))
    M, b, c, _ = dynamic.feedback_arrays((A, B, C, D), controller)
    if not _stable(np.linalg.eigvals(M), None)[0]:
        return None
    return mismatch(y_sf, sampled_step(M, b, c[:1], times)[:, 0])


def _simulated_mismatch(A, B, C, D, G, loop, times):
    """The mismatch again, both loops integrated by scipy's Radau (independent of expm)."""
    from scipy.integrate import solve_ivp

    from scipy.linalg import matrix_balance

    def response(M, b, c):
        # Integrate the balanced coordinates z = S^-1 x (same outputs, states of one size).
        M, scale = matrix_balance(np.asarray(M, float), permute=False, separate=True)
        scale = scale[0]
        b = np.asarray(b, float)[:, 0] / scale
        c = np.asarray(c, float)[:1] * scale
        # one absolute tolerance, 1e-12 of the largest steady state (the balanced states
        # are of one size): per-state tolerances from steady values near zero asked for
        # 1e-18 and took Radau 1e6 steps on a 3-state servo
        atol = 1e-12 * float(np.abs(np.linalg.solve(M, b)).max())
        sol = solve_ivp(lambda t, x: M @ x + b, (times[0], times[-1]), np.zeros(M.shape[0]),
                        method="Radau", t_eval=times, jac=M, rtol=1e-10, atol=atol)
        return (c @ sol.y)[0]

    y_sf = response(A - B @ G, B, C - D @ G)
    y_of = response(loop.A, loop.B, loop.C)
    return mismatch(y_sf, y_of)


def comparison(problem, result):
    """(times, y_state_feedback, y_output_feedback, dt) of a solved realisation (for plots)."""
    parts, series, _ = _realisation(problem, lambda s: None)
    A, B, C, D, dt, G = parts
    beta = result.gains["beta"]
    betas = [[beta]] if not beta or not isinstance(beta[0], list) else beta
    _, loop = _loop(A, B, C, D, series, betas, dt)
    times = _times(result.closed_loop["horizon_s"], dt)
    y_sf, y_of = _responses(A, B, C, D, G, loop, times, dt)
    return times, y_sf, y_of, dt
