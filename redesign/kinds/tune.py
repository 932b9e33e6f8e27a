"""Kind ``tune``: the tunables of a fixed controller structure against several goals over
several plants, with the optimum verified independently (docs/tuning.md).

``[model]`` is the plant with ``[model.signals]`` = {w, u, z, y} naming its inputs and
outputs; ``[[models]]`` adds operating points with the same signals. ``[design]``:

``controller``
    ``structure`` (``static``, ``pid``, ``lead-lag``, ``state-space``, ``expressions``,
    or ``parameters`` for a parametric model whose own closed loop holds the gains, as
    the P66 loop), ``tunables`` = {name = {start, range = [low, high]}} (a number: fixed
    at it), ``T`` (s, a discrete controller on the ZOH-sampled plant), ``K`` and
    ``mask`` (static), ``order`` (state-space), ``K`` or ``A``, ``B``, ``C``, ``D``
    (expressions).
``goals``
    [[design.goals]] of :data:`~redesign.design.tuning.goals.GOAL_TYPES`: ``hard``
    (default false), ``hinf``/``h2`` with ``from``, ``to`` and ``target`` (default 1),
    ``spectral-abscissa``/``spectral-radius`` with ``max`` (default 0 and 1),
    ``damping`` with ``min``, ``margins`` with ``input``, ``gain_margin`` (dB, default
    6) and ``phase_margin`` (deg, default 45), ``step`` with one ``from`` and one ``to``,
    ``overshoot`` (%) and/or ``settling_time`` (s) within ``band`` (default 0.02) over
    ``horizon`` (s, default 4 settling_time); ``models`` (indices from 0, [model]
    first) to restrict a goal.
``uncertain``
    {parameter = [low, high]} of a parametric plant: every goal holds over the box
    (scenario exchange, then a dense grid of ``grid`` points per axis, default 21).
``starts`` (random starts besides the user's, default 3), ``seed`` (default 0),
``max_iterations`` (of BFGS and of its constrained polish, per start, default 100).
"""

from __future__ import annotations

import time

import numpy as np

from ..errors import ParameterError, ProblemFileError
from ..problems import fields
from ..problems.result import Result, table
from .common import KindBase, check, pole_text, result_base

KIND = "tune"
KEYS = {"controller", "goals", "uncertain", "grid", "starts", "seed", "max_iterations"}
CONTROLLER_KEYS = {"structure", "tunables", "T", "K", "mask", "order", "A", "B", "C", "D"}
GOAL_KEYS = {"type", "hard", "from", "to", "target", "max", "min", "input", "gain_margin",
             "phase_margin", "models", "label", "overshoot", "settling_time", "band", "horizon"}
#: Default range of a static or state-space entry not listed among the tunables.
ENTRY_RANGE = (-1e3, 1e3)
#: A better point found by the verification must beat the optimum by more than this,
#: relative to |F|: BFGS and gradient sampling end within about 1e-7 of a nonsmooth
#: local minimum on these problems; the margin keeps rounding out.
BETTER_TOL = 1e-5
#: Agreement of two routes to one goal value, relative to max(1e-12, value).
ROUTE_TOL = 1e-6
#: A hard goal holds where its normalised value is at most 1 + this.
HARD_TOL = 1e-6
#: Searches started again from a better point that the checks of an answer found (its
#: sampled neighbourhood or Nelder-Mead), each followed by the checks again: a search can
#: stall at a kink of the exact penalty beside an active hard goal (a PID held to its
#: margins on three plants ended 4e-6 outside the phase margin while a point sampled
#: 1e-4 away met every goal).
RESTARTS = 2
#: Points sampled for the certificate's stationarity (at least 2 n): where three smooth
#: pieces meet at a two-tunable optimum, one of them may occupy a thin cone that the
#: iterations' 2 n samples miss, and the measure then reads as large as a gradient
#: (15.9 instead of 3e-14 at the optimum of a PI step-goal tuning: docs/tuning.md).
CERTIFICATE_SAMPLES = 20


# ---- validation ------------------------------------------------------------------------

def _names(model, key, path):
    names = list(getattr(model, key, ()) or ())
    if not names:
        raise ProblemFileError("kind tune needs named inputs and outputs", path, "model")
    return names


def _signals(value, model, path):
    table_ = fields.table(value, "model.signals", path)
    fields.no_unknown(table_, {"w", "u", "z", "y"}, "model.signals", path)
    inputs, outputs = _names(model, "INPUT_NAMES", path), _names(model, "OUTPUTS", path)
    out = {}
    for key, known in (("w", inputs), ("u", inputs), ("z", outputs), ("y", outputs)):
        items = table_.get(key, [])
        if not isinstance(items, list) or (key in "uy" and not items):
            raise ProblemFileError(f"must list {'inputs' if key in 'wu' else 'outputs'} of "
                                   "the model", path, f"model.signals.{key}")
        out[key] = [fields.string(s, f"model.signals.{key}[{i}]", path, known)
                    for i, s in enumerate(items)]
    for a, b, names, what in (("w", "u", inputs, "input"), ("z", "y", outputs, "output")):
        given = out[a] + out[b]
        twice = sorted({s for s in given if given.count(s) > 1})
        if twice:
            raise ProblemFileError(f"{', '.join(twice)} listed twice: w and u (z and y) "
                                   f"partition the model's {what}s", path, "model.signals")
        missing = [s for s in names if s not in given]
        if missing:
            raise ProblemFileError(f"the {what}s {', '.join(missing)} are in neither {a} nor "
                                   f"{b}: the signals must partition the model's {what}s",
                                   path, f"model.signals.{a}")
    return out


def _tunables(value, key, path, defaults=None):
    """{name: (start, low, high)} of the free ones and {name: value} of the fixed ones."""
    table_ = fields.table(value if value is not None else {}, key, path)
    free, fixed = {}, {}
    for name, spec in table_.items():
        k = f"{key}.{name}"
        if isinstance(spec, (int, float)) and not isinstance(spec, bool):
            fixed[name] = fields.number(spec, k, path)
            continue
        spec = fields.table(spec, k, path)
        fields.no_unknown(spec, {"start", "range"}, k, path)
        if "range" not in spec:
            raise ProblemFileError("missing: range = [low, high]", path, f"{k}.range")
        low, high = fields.interval(spec["range"], f"{k}.range", path)
        start = spec.get("start", (defaults or {}).get(name, 0.5 * (low + high)))
        start = fields.number(start, f"{k}.start", path)
        if not low <= start <= high:
            raise ProblemFileError(f"start {start:g} is outside the range [{low:g}, {high:g}]",
                                   path, f"{k}.start")
        free[name] = (start, low, high)
    return free, fixed


def _matrix(value, rows, cols, key, path, entries=False, names=()):
    from ..models import expressions as ex

    if not isinstance(value, list) or len(value) != rows or \
            any(not isinstance(r, list) or len(r) != cols for r in value):
        raise ProblemFileError(f"must be a {rows} x {cols} matrix (a list of rows)", path, key)
    out = []
    for i, row in enumerate(value):
        cells = []
        for j, x in enumerate(row):
            if entries and isinstance(x, str):
                try:
                    cells.append(ex.parse(x, names, f"{key}[{i}][{j}]"))
                except ParameterError as exc:
                    raise ProblemFileError(exc.args[0], path, f"{key}[{i}][{j}]") from None
            else:
                cells.append(fields.number(x, f"{key}[{i}][{j}]", path))
        out.append(cells)
    return out


def _controller(value, model, params, signals, path):
    from ..design.tuning.structures import STRUCTURES, structure_names

    c = fields.table(value, "design.controller", path)
    fields.no_unknown(c, CONTROLLER_KEYS, "design.controller", path)
    structure = fields.string(c.get("structure"), "design.controller.structure", path,
                              [*STRUCTURES, "parameters"])
    T = None
    if "T" in c:
        T = fields.number(c["T"], "design.controller.T", path, 0.0, True, fields.LIMITS["time"])
    key = "design.controller.tunables"
    if structure == "parameters":
        if not hasattr(model, "closed_loop_matrices"):
            raise ProblemFileError("structure parameters tunes a parametric model whose closed "
                                   "loop holds the gains (closed_loop_matrices)", path,
                                   "design.controller.structure")
        free, fixed = _tunables(c.get("tunables"), key, path, params)
        for name in [*free, *fixed]:
            fields.string(name, f"{key}.{name}", path, list(model.PARAMETERS))
        for name, (start, lo, hi) in free.items():
            for end in (lo, hi):
                try:
                    model.validate({**params, name: end})
                except ParameterError as exc:
                    raise ProblemFileError(f"range end {end:g} is invalid: {exc.args[0]}", path,
                                           f"{key}.{name}.range") from None
        if not free:
            raise ProblemFileError("needs at least one tunable", path, key)
        return {"structure": structure, "free": free, "fixed": fixed, "T": None, "order": 0,
                "entries": None, "nu": 0, "ny": 0}
    if signals is None:
        raise ProblemFileError("kind tune needs [model.signals] (w, u, z, y) naming the "
                               "model's inputs and outputs", path, "model.signals")
    nu, ny = len(signals["u"]), len(signals["y"])
    order = 1
    entries = None
    defaults = {}
    if structure == "static":
        K = _matrix(c.get("K", [[0.0] * ny for _ in range(nu)]), nu, ny, "design.controller.K",
                    path)
        defaults = {structure_names("static", nu, ny)[i * ny + j]: K[i][j]
                    for i in range(nu) for j in range(ny)}
    if structure == "state-space":
        order = fields.integer(c.get("order", 1), "design.controller.order", path, 1, 20)
    if structure in ("pid", "lead-lag") and nu != ny:
        raise ProblemFileError(f"a {structure} controller has one loop per input: u and y "
                               f"need as many signals (got {nu} and {ny})", path, "model.signals")
    free, fixed = _tunables(c.get("tunables"), key, path, defaults)
    known = structure_names(structure, nu, ny, order)
    if structure == "expressions":
        names = [*free, *fixed]
        if "K" in c:
            entries = {"K": _matrix(c["K"], nu, ny, "design.controller.K", path, True, names)}
        else:
            if "A" not in c:
                raise ProblemFileError("give K (static) or A, B, C, D (dynamic)", path,
                                       "design.controller")
            k = len(c["A"]) if isinstance(c["A"], list) else 0
            entries = {"A": _matrix(c["A"], k, k, "design.controller.A", path, True, names),
                       "B": _matrix(c.get("B"), k, ny, "design.controller.B", path, True, names),
                       "C": _matrix(c.get("C"), nu, k, "design.controller.C", path, True, names),
                       "D": _matrix(c.get("D", [[0.0] * ny for _ in range(nu)]), nu, ny,
                                    "design.controller.D", path, True, names)}
    else:
        for name in [*free, *fixed]:
            fields.string(name, f"{key}.{name}", path, known)
    if structure in ("static", "state-space"):
        mask = c.get("mask")
        listed = set(free) | set(fixed)
        for name in known:
            if name in listed:
                continue
            if structure == "static" and mask is not None:
                continue
            free[name] = (defaults.get(name, 0.0), *ENTRY_RANGE)
        if mask is not None:
            if structure != "static":
                raise ProblemFileError("mask is for a static K", path, "design.controller.mask")
            m = _matrix(mask, nu, ny, "design.controller.mask", path)
            for i in range(nu):
                for j in range(ny):
                    name = known[i * ny + j]
                    if m[i][j] == 0:
                        free.pop(name, None)
                        fixed[name] = defaults.get(name, 0.0)
                    elif name not in free and name not in fixed:
                        free[name] = (defaults.get(name, 0.0), *ENTRY_RANGE)
    if not free:
        raise ProblemFileError("needs at least one tunable", path, key)
    if structure == "lead-lag":
        missing = [n for n in known if n not in free and n not in fixed]
        if missing:
            raise ProblemFileError(f"missing: {', '.join(missing)} (tunable or fixed)", path, key)
    out = {"structure": structure, "free": free, "fixed": fixed, "T": T, "order": order,
           "entries": None if entries is None else
           {k: c[k] if k in c else [[0.0] * ny for _ in range(nu)] for k in entries},
           "nu": nu, "ny": ny}
    try:
        build_structure(out).matrices(build_structure(out).start)
    except (ParameterError, ZeroDivisionError, OverflowError) as exc:
        raise ProblemFileError(exc.args[0], path, key) from None
    return out


def build_structure(controller):
    """The :class:`~redesign.design.tuning.structures.Structure` of a validated controller
    (expressions parsed again: parsed entries are functions, kept out of the problem)."""
    from ..design.tuning.structures import Tunable, make_structure
    from ..models import expressions as ex

    c = controller
    entries = None
    if c["entries"] is not None:
        names = [*c["free"], *c["fixed"]]
        entries = {k: [[ex.parse(x, names, f"{k}[{i}][{j}]") if isinstance(x, str) else float(x)
                        for j, x in enumerate(row)] for i, row in enumerate(rows)]
                   for k, rows in c["entries"].items()}
    return make_structure(c["structure"], [Tunable(n, *v) for n, v in c["free"].items()],
                          c["fixed"], c["nu"], c["ny"], c["T"], c["order"], entries)


def _goal(item, i, signals, parametric, dt, models, path):
    from ..design.tuning.goals import GOAL_TYPES

    key = f"design.goals[{i}]"
    g = fields.table(item, key, path)
    fields.no_unknown(g, GOAL_KEYS, key, path)
    kind = fields.string(g.get("type"), f"{key}.type", path, GOAL_TYPES)
    hard = g.get("hard", False)
    if not isinstance(hard, bool):
        raise ProblemFileError("must be true or false", path, f"{key}.hard")
    allowed = {"type", "hard", "models", "label"} | {
        "hinf": {"from", "to", "target"}, "h2": {"from", "to", "target"},
        "spectral-abscissa": {"max"}, "spectral-radius": {"max"}, "damping": {"min"},
        "margins": {"input", "gain_margin", "phase_margin"},
        "step": {"from", "to", "overshoot", "settling_time", "band", "horizon"}}[kind]
    extra = set(g) - allowed
    if extra:
        raise ProblemFileError(f"{', '.join(sorted(extra))} is not a key of a {kind} goal "
                               f"(keys: {', '.join(sorted(allowed))})", path, f"{key}.{min(extra)}")
    out = {"type": kind, "hard": hard, "label": fields.string(g.get("label", kind),
                                                              f"{key}.label", path)}
    if parametric and kind in ("hinf", "h2", "margins", "step"):
        raise ProblemFileError(f"a {kind} goal needs a plant with signals (w, u, z, y); "
                               "structure parameters has the closed loop only", path,
                               f"{key}.type")
    if kind == "spectral-radius" and dt is None:
        raise ProblemFileError("spectral-radius is for discrete loops (a plant with dt, or a "
                               "controller period T); use spectral-abscissa", path, f"{key}.type")
    if kind == "spectral-abscissa" and dt is not None:
        raise ProblemFileError("spectral-abscissa is for continuous loops; use spectral-radius",
                               path, f"{key}.type")
    if kind in ("hinf", "h2"):
        for side, names in (("from", "w"), ("to", "z")):
            items = g.get(side, signals[names])
            if not isinstance(items, list) or not items:
                raise ProblemFileError(f"must list signals of {names}", path, f"{key}.{side}")
            out[side] = [signals[names].index(fields.string(s, f"{key}.{side}[{j}]", path,
                                                            signals[names]))
                         for j, s in enumerate(items)]
        out["target"] = fields.number(g.get("target", 1.0), f"{key}.target", path, 0.0, True)
    elif kind == "step":
        out.update(_step_goal(g, key, signals, path))
    elif kind == "spectral-abscissa":
        out["target"] = fields.number(g.get("max", 0.0), f"{key}.max", path)
    elif kind == "spectral-radius":
        out["target"] = fields.number(g.get("max", 1.0), f"{key}.max", path, 0.0, True)
    elif kind == "damping":
        if "min" not in g:
            raise ProblemFileError("missing: min (the smallest damping ratio)", path, f"{key}.min")
        out["target"] = fields.number(g["min"], f"{key}.min", path, 0.0, True, 1.0)
    else:
        out["target"] = 1.0
        out["input"] = signals["u"].index(fields.string(g.get("input", signals["u"][0]),
                                                        f"{key}.input", path, signals["u"]))
        out["gain_margin"] = fields.number(g.get("gain_margin", 6.0), f"{key}.gain_margin",
                                           path, 0.0, True, 100.0)
        out["phase_margin"] = fields.number(g.get("phase_margin", 45.0), f"{key}.phase_margin",
                                            path, 0.0, True, 180.0)
    if "models" in g:
        items = g["models"]
        if not isinstance(items, list) or not items:
            raise ProblemFileError("must list model indices", path, f"{key}.models")
        out["models"] = [fields.integer(m, f"{key}.models[{j}]", path, 0, models - 1)
                         for j, m in enumerate(items)]
    return out


def _step_goal(g, key, signals, path):
    """The fields of a step goal: one w (from) and one z (to), overshoot (%) and/or
    settling_time (s) within band (default 0.02), horizon (s, default 4 settling_time)."""
    out = {"target": 1.0}
    for side, names in (("from", "w"), ("to", "z")):
        items = g.get(side)
        if not isinstance(items, list) or len(items) != 1:
            raise ProblemFileError(f"must list one signal of {names} (a step goal is one "
                                   "channel)", path, f"{key}.{side}")
        out[side] = [signals[names].index(fields.string(items[0], f"{key}.{side}[0]", path,
                                                        signals[names]))]
    if "overshoot" not in g and "settling_time" not in g:
        raise ProblemFileError("missing: overshoot (%) or settling_time (s)", path,
                               f"{key}.overshoot")
    out["overshoot"] = None if "overshoot" not in g else \
        fields.number(g["overshoot"], f"{key}.overshoot", path, 0.0, False, 1000.0)
    out["settling_time"] = None if "settling_time" not in g else \
        fields.number(g["settling_time"], f"{key}.settling_time", path, 0.0, True)
    out["band"] = fields.number(g.get("band", 0.02), f"{key}.band", path, 0.0, True, 1.0)
    if "horizon" not in g and out["settling_time"] is None:
        raise ProblemFileError("missing: horizon (s), the length of the step response "
                               "(without settling_time it has no default)", path,
                               f"{key}.horizon")
    out["horizon"] = fields.number(g.get("horizon", 4.0 * (out["settling_time"] or 0.0)),
                                   f"{key}.horizon", path, 0.0, True)
    if out["settling_time"] is not None and out["horizon"] < out["settling_time"]:
        raise ProblemFileError(f"must be at least settling_time ({out['settling_time']:g} s)",
                               path, f"{key}.horizon")
    return out


def validate_design(design, model, params, path, extras=None):
    """Check the ``[design]`` table (and [model.signals], [[models]]); return it
    validated (:func:`build_structure` makes the controller of its ``controller``)."""
    from ..models import get_model

    extras = extras or {}
    fields.no_unknown(design, KEYS, "design", path)
    parametric = fields.table(design.get("controller"), "design.controller",
                              path).get("structure") == "parameters"
    signals = None if extras.get("signals") is None else \
        _signals(extras["signals"], model, path)
    controller = _controller(design.get("controller"), model, params, signals, path)
    points = [params]
    for i, item in enumerate(extras.get("models") or []):
        key = f"models[{i}]"
        t = fields.table(item, key, path)
        name = t.get("name", getattr(model, "NAME", None))
        other = get_model(name) if name else model
        try:
            p = other.validate({k: v for k, v in t.items() if k not in ("name", "signals")})
        except ParameterError as exc:
            sub = f".{exc.args[1]}" if len(exc.args) > 1 else ""
            raise ProblemFileError(exc.args[0], path, f"{key}{sub}") from None
        if parametric:
            raise ProblemFileError("[[models]] needs plants with signals, not structure "
                                   "parameters", path, key)
        candidate = get_model(name, p)
        for attr in ("INPUT_NAMES", "OUTPUTS"):
            if tuple(getattr(candidate, attr, ())) != tuple(getattr(model, attr, ())):
                raise ProblemFileError(f"must name the inputs and outputs of [model] "
                                       f"({attr.lower()} differ)", path, key)
        points.append(p)
    dt = model.sampling_period(params) if hasattr(model, "sampling_period") else \
        params.get("dt")
    T = controller.get("T")
    if T is not None and dt is not None and abs(T - dt) > 1e-12 * dt:
        raise ProblemFileError(f"the plant is discrete with dt = {dt:g} s; T must equal it or "
                               "be left out", path, "design.controller.T")
    loop_dt = T if T is not None else dt
    if parametric and loop_dt is None:
        loop_dt = params.get("dt")  # the P66 loop's period
    items = fields.table_list(design.get("goals", []), "design.goals", path)
    if not items:
        raise ProblemFileError("needs at least one goal", path, "design.goals")
    goals = [_goal(item, i, signals or {}, parametric, loop_dt, len(points), path)
             for i, item in enumerate(items)]
    uncertain = {}
    if "uncertain" in design:
        from .robust import uncertainty_box

        uncertain = uncertainty_box(fields.table(design["uncertain"], "design.uncertain", path),
                                    model, params, path, list(controller["free"]))
        if not uncertain:
            raise ProblemFileError("lists no parameter", path, "design.uncertain")
        if len(points) > 1:
            raise ProblemFileError("give [[models]] or uncertain, not both", path,
                                   "design.uncertain")
    return {"controller": controller, "goals": goals, "signals": signals, "points": points,
            "uncertain": uncertain, "dt": loop_dt,
            "grid": fields.integer(design.get("grid", 21), "design.grid", path, 3, 201),
            "starts": fields.integer(design.get("starts", 3), "design.starts", path, 1, 50),
            "seed": fields.integer(design.get("seed", 0), "design.seed", path, 0, 2 ** 31),
            "max_iterations": fields.integer(design.get("max_iterations", 100),
                                             "design.max_iterations", path, 1, 10000)}


# ---- solving ---------------------------------------------------------------------------

def goal_objects(design):
    """The :class:`~redesign.design.tuning.goals.Goal` of each validated goal."""
    from ..design.tuning.goals import Goal

    out = []
    for g in design["goals"]:
        out.append(Goal(g["type"], g["target"], g["hard"], g.get("from", []), g.get("to", []),
                        g.get("input", 0), g.get("gain_margin", 6.0), g.get("phase_margin", 45.0),
                        g.get("models"), g["label"], overshoot=g.get("overshoot"),
                        settling_time=g.get("settling_time"), band=g.get("band", 0.02),
                        horizon=g.get("horizon", 0.0)))
    return out


def plant_at(problem, params):
    """The generalised plant of the problem's model at ``params`` (ZOH-sampled with T)."""
    from ..design.tuning.loop import GeneralisedPlant
    from ..models import get_model

    d = problem.design
    model = get_model(problem.model_name, params)
    A, B = model.state_space(params)
    C, D = model.output_matrix(params)
    dt = model.sampling_period(params) if hasattr(model, "sampling_period") else None
    plant = GeneralisedPlant.from_matrices(A, B, C, D, model.INPUT_NAMES, model.OUTPUTS,
                                           d["signals"], dt)
    T = d["controller"]["T"]
    return plant.sampled(T) if T is not None and dt is None else plant


def tuning_problem(problem, scenarios=None):
    """The :class:`~redesign.design.tuning.tuner.TuningProblem` of a validated problem, over
    its models (or over ``scenarios``: parameter dicts of the uncertain box)."""
    from ..design.tuning.tuner import TuningProblem

    d = problem.design
    structure = build_structure(d["controller"])
    goals = goal_objects(d)
    points = scenarios if scenarios is not None else d["points"]
    if d["controller"]["structure"] == "parameters":
        model = problem.model

        def closed(p):
            def f(values):
                F, _ = model.closed_loop_matrices(model.validate({**p, **values}))
                n = F.shape[0]
                return np.asarray(F, float), np.zeros((n, 0)), np.zeros((0, n)), np.zeros((0, 0))
            return f
        return TuningProblem(structure, goals, closed_maps=[closed(p) for p in points],
                             periods=[d["dt"]] * len(points))
    return TuningProblem(structure, goals, [plant_at(problem, p) for p in points])


def solve(problem):
    """Tune, verify and report (status ``optimal`` only with every check passed)."""
    d = problem.design
    goals = d["goals"]
    if d["controller"]["structure"] == "parameters" and len(goals) == 1 and \
            goals[0]["type"] == "spectral-radius" and not goals[0]["hard"] and \
            goals[0]["target"] == 1.0:
        return _solve_by_schur_cohn(problem)
    return _solve_nonsmooth(problem)


def _solve_by_schur_cohn(problem):
    """The spectral radius alone over model parameters: its exact smooth form (Schur-Cohn
    conditions on p(r z), IPOPT), nominal or over the uncertain box by scenario exchange,
    as ``min-spectral-radius`` and ``robust-spectral-radius`` solve it."""
    import dataclasses

    from . import robust, spectral

    d, model, params = problem.design, problem.model, problem.model_params
    c = d["controller"]
    variables = list(c["free"])
    bounds = {v: [c["free"][v][1], c["free"][v][2]] for v in variables}
    fixed = {**params, **c["fixed"]}
    path = str(problem.path)
    if d["uncertain"]:
        design = robust.RobustSpectralKind.validate_design(
            {"variables": variables, "bounds": bounds,
             "uncertainty": {k: list(v) for k, v in d["uncertain"].items()},
             "grid": d["grid"]}, model, fixed, path)
        inner = dataclasses.replace(problem, kind=robust.KIND, design=design,
                                    model_params=fixed)
        result = robust.RobustSpectralKind.solve(inner)
        route = "Schur-Cohn conditions at scenarios, exchanged over the box (IPOPT)"
    else:
        design = spectral.validate_design({"variables": variables, "bounds": bounds}, model,
                                          fixed, path)
        inner = dataclasses.replace(problem, kind=spectral.KIND, design=design,
                                    model_params=fixed)
        result = spectral.solve(inner)
        route = "Schur-Cohn conditions on p(r z) (IPOPT), polished at the coalescence"
    tp = tuning_problem(problem, _scenarios(problem, 11) if d["uncertain"] else None)
    x = np.array([result.gains[v] for v in variables], float)
    tables = {**result.tables, "goals": _goal_table(tp, tp.structure.start, x,
                                                    result.objective["value"],
                                                    bool(d["uncertain"]))}
    return dataclasses.replace(result, kind=KIND, tables=tables,
                               solver={**(result.solver or {}), "route": route})


def _scenarios(problem, per_axis):
    """Parameter dicts of a grid over the uncertain box (``per_axis`` points per axis)."""
    d, params = problem.design, problem.model_params
    names = list(d["uncertain"])
    axes = [np.linspace(lo, hi, per_axis) for lo, hi in d["uncertain"].values()]
    mesh = np.meshgrid(*axes, indexing="ij")
    points = np.stack([m.ravel() for m in mesh], -1)
    return [{**params, **dict(zip(names, map(float, row)))} for row in points]


def _corners(problem):
    d, params = problem.design, problem.model_params
    names = list(d["uncertain"])
    out = [dict(params)]
    for bits in range(2 ** len(names)):
        out.append({**params, **{n: d["uncertain"][n][(bits >> i) & 1]
                                 for i, n in enumerate(names)}})
    return out


def _worst_scenario(problem, x, per_axis):
    """(F, scenario) of the worst plant over a grid of the uncertain box at x."""
    worst, where = -np.inf, None
    for scenario in _scenarios(problem, per_axis):
        f = tuning_problem(problem, [scenario]).score(x)
        if f > worst:
            worst, where = f, scenario
    return worst, where


def _solve_nonsmooth(problem):
    from ..design.tuning.nonsmooth import stationarity as measured_stationarity

    d = problem.design
    base = result_base(problem, KIND)
    t0 = time.perf_counter()
    scenarios = _corners(problem) if d["uncertain"] else None
    tp = tuning_problem(problem, scenarios)
    _check_step_final_values(problem, tp)
    try:
        candidates = tp.search(d["starts"], d["seed"], max_iter=d["max_iterations"])
    except (ParameterError, np.linalg.LinAlgError) as exc:
        return Result(status="failed", message=f"the search stopped: {exc}", **base)
    if not candidates:
        return Result(status="infeasible", message="no stabilising point found: from every "
                      "start the search for a stable loop in the tunables' box failed (the "
                      "search is local: this is not a proof)",
                      verification=[check("a stabilising point was found", False, None,
                                          "none from any start")], **base)
    best = candidates[0]
    rounds = []
    if d["uncertain"]:  # exchange: add the worst plant of the box until none is worse
        for _ in range(8):
            worst, where = _worst_scenario(problem, best.x, max(5, d["grid"] // 2))
            rounds.append([len(scenarios), best.f, worst])
            if worst <= best.f * (1 + 1e-6) + 1e-9:
                break
            scenarios.append(where)
            tp = tuning_problem(problem, scenarios)
            found = tp.run(best.x, "exchange", d["seed"], d["max_iterations"])
            if found is not None:
                best = found
    x = best.x
    checks, values, better = _verify(problem, tp, x, candidates, scenarios)
    for _ in range(RESTARTS):  # the search again from a better point the checks found
        found = None if better is None else tp.run(np.array(better), "better point of the "
                                                   "checks", d["seed"], d["max_iterations"])
        if found is None or not found.f < best.f:
            break
        candidates = sorted([*candidates, found], key=lambda c: c.f)
        best, x = found, found.x
        checks, values, better = _verify(problem, tp, x, candidates, scenarios)
    rng = np.random.default_rng(d["seed"] + 1)
    stationarity, _, count = measured_stationarity(tp.scaled(x), np.zeros(x.size), 1e-6, rng,
                                                   max(2 * x.size, CERTIFICATE_SAMPLES))
    stationarity = stationarity if count else float("nan")
    hard_ok = all(c["passed"] for c in checks if c["name"].startswith("hard goal"))
    if hard_ok and all(c["passed"] for c in checks):
        status, message = "optimal", ""
    elif hard_ok:
        failed = [c["name"] + (f" ({c['detail']})" if c["detail"] else "")
                  for c in checks if not c["passed"]]
        status = "feasible"
        message = "every hard goal holds, but optimality is not shown: " + "; ".join(failed)
    else:
        failed = [c["detail"] for c in checks if c["name"].startswith("hard goal")
                  and not c["passed"]]
        status = "infeasible"
        message = ("no point found meets every hard goal (the search is local: this is not a "
                   "proof): " + "; ".join(failed))
    structure = tp.structure
    bounds = tunables_at_bounds(structure, x)
    if bounds:
        note = "; ".join(bounds)
        message = f"{message}; {note}" if message else note
    gains = structure.values(x)
    Ak, Bk, Ck, Dk = structure.matrices(x)
    if Ak.shape[0] == 0:
        gains["K"] = Dk.tolist()
    else:
        gains.update({"Ak": Ak.tolist(), "Bk": Bk.tolist(), "Ck": Ck.tolist(),
                      "Dk": Dk.tolist()})
    if d["signals"] is not None:
        base["model"]["axes"] = _gain_axes(d["signals"], Ak.shape[0])
    objective_value = _objective_of(values)
    tables = {"goals": _goal_table(tp, structure.start, x, objective_value,
                                   bool(d["uncertain"])),
              "starts": table(["start", "objective", "iterations", "evaluations",
                               "stationarity", "stop"],
                              [[c.start, c.f, c.iterations, c.evaluations, c.stationarity,
                                c.reason] for c in candidates])}
    if rounds:
        tables["exchange"] = table(["scenarios", "objective", "worst_on_grid"], rounds)
    loops = []
    for m in range(tp.models):
        A = tp.closed(m)(x)[0]
        loops.append(sorted((complex(p) for p in np.linalg.eigvals(A)),
                            key=lambda p: (p.real, p.imag)))
    controller = _controller_tf(Ak, Bk, Ck, Dk, d["dt"] if d["controller"]["T"] else None)
    return Result(
        status=status, message=message, gains=gains,
        objective={"name": "largest soft goal (normalised)" if any(not g["hard"] for g in
                   d["goals"]) else "largest hard goal (normalised)",
                   "value": objective_value, "search_value": best.f},
        closed_loop={"domain": "z" if d["dt"] is not None else "s",
                     "poles": [[pole_text(p, ".10g") for p in ps] for ps in loops]},
        certificate={"stationarity": stationarity, "sampling_radius": 1e-6,
                     "better_point": better, "active_goals": [r[0] for r in
                                                              tables["goals"]["rows"] if r[-1]]},
        tables=tables, controller=controller,
        solver={"name": "BFGS (weak Wolfe) + gradient sampling", "time_s":
                time.perf_counter() - t0, "starts": len(candidates),
                "iterations": best.iterations, "evaluations": best.evaluations},
        verification=checks, **base)


#: A tunable within this fraction of max(1, |bound|) of a finite bound is at it.
AT_BOUND = 1e-9


def tunables_at_bounds(structure, x):
    """Notes on the tunables at a bound of their range at x: the range, not the goals,
    limits the answer there (widen it where the plant allows); a PID's ki at 0 leaves
    its integrator with gain 0, a pole at the origin that the loop does not use."""
    notes = []
    for name, v, lo, hi in zip(structure.names, np.ravel(x), structure.lower,
                               structure.upper):
        for side, bound in (("lower", lo), ("upper", hi)):
            if np.isfinite(bound) and abs(v - bound) <= AT_BOUND * max(1.0, abs(bound)):
                note = f"{name} at its {side} bound {bound:g}"
                if structure.kind == "pid" and name == "ki" and bound == 0:
                    note += (": the integral action is off, its integrator a closed-loop "
                             "pole at the origin that the loop does not use (a PD does the "
                             "same)")
                notes.append(note)
    return notes


def _check_step_final_values(problem, tp):
    """A step goal whose channel settles at 0 at the start (on any plant) has no overshoot
    or settling time: bad input, named by its goal."""
    from ..design.tuning import step

    for m in range(tp.models):
        A, B, C, D = tp.closed(m)(tp.structure.start)
        for i, goal in enumerate(tp.goals):
            if goal.type != "step" or (goal.models is not None and m not in goal.models):
                continue
            _, b, c, d = step.channel(A, B, C, D, goal)
            try:
                final = step.final_value(A, b, c, d, tp.dt(m) is not None)
            except np.linalg.LinAlgError:
                continue  # a pole at s = 0 (z = 1) at the start: the search moves it
            scale = np.abs(c).sum() * np.abs(b).sum() + abs(d)
            if abs(final) <= 1e-9 * max(scale, 1e-300):
                raise ProblemFileError(
                    f"the step response from {problem.design['signals']['w'][goal.inputs[0]]}"
                    f" to {problem.design['signals']['z'][goal.outputs[0]]} settles at 0 (on "
                    f"model {m}, at the start): overshoot and settling are relative to a "
                    "nonzero final value; use an hinf or h2 goal for this channel",
                    problem.path, f"design.goals[{i}]")


def _gain_axes(signals, order):
    """Row and column names of the controller's matrices, by which exports label their
    entries: K (u x y) of a static law, else Ak, Bk, Ck, Dk with the controller's states
    xk1, xk2, ..."""
    u, y = list(signals["u"]), list(signals["y"])
    if order == 0:
        return {"K": [u, y]}
    xk = [f"xk{i + 1}" for i in range(order)]
    return {"Ak": [xk, xk], "Bk": [xk, y], "Ck": [u, xk], "Dk": [u, y]}


def _objective_of(values):
    """The largest soft goal (else hard goal) of [(goal, model, n)], the implicit
    stability aside."""
    soft = [v for (g, _, v) in values if not g.hard and not g.implicit]
    hard = [v for (g, _, v) in values if g.hard and not g.implicit]
    return float(max(soft)) if soft else float(max(hard)) if hard else float("nan")


def _goal_table(tp, start, x, objective, worst_of=False):
    """Every goal on every model: its normalised value at the start and at x, and whether
    it is active (within 1e-4 of the objective, soft; of 1, hard). With ``worst_of`` (a
    grid of an uncertain box) one row per goal, its worst over the plants."""
    pairs = list(zip(tp.table(start), tp.table(x)))
    if worst_of:
        grouped = {}
        for (_, _, n0), (g, m, n) in pairs:
            key = (g.label, g.type, g.hard)
            w0, w = grouped.get(key, ((None, -np.inf), -np.inf))
            grouped[key] = ((g, max(w0[1], n0)), max(w, n))
        pairs = [((None, None, w0), (g, f"worst of {tp.models}", w))
                 for (g, w0), w in ((v[0], v[1]) for v in grouped.values())]
    rows = []
    for (_, _, n0), (g, m, n) in pairs:
        level = 1.0 if g.hard else objective
        active = bool(np.isfinite(n) and abs(n - level) <= 1e-4 * max(1.0, abs(level)))
        rows.append([g.label or g.type, m, g.type, g.hard, g.target, _finite(n0), _finite(n),
                     active])
    return table(["goal", "model", "type", "hard", "target", "normalised_start",
                  "normalised_optimum", "active"], rows)


def _finite(v):
    return float(v) if np.isfinite(v) else None


def _controller_tf(Ak, Bk, Ck, Dk, dt):
    """``{"num", "den", "dt"}`` of a SISO dynamic controller (None otherwise)."""
    if Ak.shape[0] == 0 or Dk.shape != (1, 1):
        return None
    from scipy.signal import ss2tf

    num, den = ss2tf(Ak, Bk, Ck, Dk)
    return {"num": [float(v) for v in np.ravel(num)], "den": [float(v) for v in den],
            "dt": dt}


def _verify(problem, tp, x, candidates, scenarios):
    """The checks of the tuned x: every goal by a second route, every hard goal, the
    search's starts agreeing, a sampled neighbourhood and Nelder-Mead; returns (checks,
    [(goal, model, n)] by the second routes, a better point or None)."""
    from scipy.optimize import minimize

    from ..design.tuning import verify as second
    from ..design.tuning.goals import SPECTRAL, channel, spectral_measure
    from ..design.tuning.loop import loop_at_input
    from ..design.tuning.nonsmooth import ball_points

    d = problem.design
    checks, values = [], []
    worst_route = 0.0
    detail_route = ""
    for m in range(tp.models):
        A, B, C, D = tp.closed(m)(x)
        dt = tp.dt(m)
        poles = np.array(second.poles_extended(A))
        lapack = np.linalg.eigvals(A)
        for goal in tp.goals_of(m):
            if goal.type in SPECTRAL:
                ours = spectral_measure(goal.type, lapack, dt)
                theirs = spectral_measure(goal.type, poles, dt)
            elif goal.type in ("hinf", "h2"):
                from ..analysis.norms import hinf_norm

                matrices = channel(A, B, C, D, goal)
                if goal.type == "hinf":
                    ours = hinf_norm(*matrices, dt=dt)[0]
                    theirs = second.hinf_by_grid(*matrices, dt)[0]
                else:
                    ours, theirs = second.h2_routes(*matrices, dt)
            elif goal.type == "step":
                from ..design.tuning.step import measure as step_measure

                ours = step_measure(A, B, C, D, goal, dt)[0]
                theirs, info = second.step_by_control(A, B, C, D, goal, dt)
                gap = max(abs(a - b) / max(1.0, abs(b)) for a, b in zip(ours, theirs))
                if gap > worst_route:
                    worst_route, detail_route = gap, f"{goal.label} on model {m}: peak " \
                        f"ratio {ours[0]:.10g}, deviation {ours[1]:.6g} vs control " \
                        f"{theirs[0]:.10g}, {theirs[1]:.6g} (step_info: overshoot " \
                        f"{info['overshoot']:.4g} %, settling {info['settling_time']:.4g} s)"
                values.append((goal, m, goal.normalised(theirs)))
                continue
            else:
                L = loop_at_input(tp.plants[m], *tp.structure.matrices(x), goal.loop)
                ours = tp.margins_of(m)(x, goal)
                theirs = second.margins_by_control(*L, dt)
                gap = max(abs(_capped(a) - _capped(b)) / max(1.0, abs(_capped(b)))
                          for a, b in zip(ours, theirs))
                if gap > worst_route:
                    worst_route, detail_route = gap, f"{goal.label} on model {m}: margins " \
                        f"{ours[0]:.6g} dB, {ours[1]:.6g} deg vs control {theirs[0]:.6g} dB, " \
                        f"{theirs[1]:.6g} deg"
                values.append((goal, m, goal.normalised(theirs)))
                continue
            gap = abs(ours - theirs) / max(1e-12, abs(theirs)) if np.isfinite(theirs) else \
                (0.0 if ours == theirs else np.inf)
            if goal.type in ("spectral-abscissa", "damping"):
                gap = abs(ours - theirs) / max(1.0, abs(theirs))
            if gap > worst_route:
                worst_route, detail_route = gap, f"{goal.label} on model {m}: {ours:.10g} vs " \
                    f"{theirs:.10g}"
            values.append((goal, m, goal.normalised(theirs)))
    checks.append(check("every goal by a second route agrees (H-infinity: Hamiltonian vs a "
                        "20000-point grid polished; H2: Gramian vs impulse response; poles: "
                        "LAPACK vs 40-digit mpmath; margins: ours vs control.stability_margins; "
                        "step: ours vs control.step_response on a 5x finer grid)",
                        worst_route <= ROUTE_TOL, worst_route,
                        detail_route or f"largest relative gap {worst_route:.1e}"))
    for goal in {(g.label, g.type): g for g, _, _ in values if g.hard}.values():
        worst = max(v for g, _, v in values if (g.label, g.type) == (goal.label, goal.type))
        checks.append(check(f"hard goal {goal.label or goal.type} holds on every model",
                            worst <= 1.0 + HARD_TOL, worst,
                            f"{goal.label or goal.type}: normalised {worst:.8g} (<= 1)"))
    f_star = tp.score(x)
    tol = BETTER_TOL * abs(f_star) + 1e-12
    better = None
    rng = np.random.default_rng(d["seed"] + 7)
    agree = [c for c in candidates if c.f <= f_star + tol]
    lower = [c for c in candidates if c.f < f_star - tol]
    checks.append(check(f"of the {len(candidates)} starts of the search at least two reach the "
                        f"optimum (within {BETTER_TOL:g} relative) and none ends lower",
                        len(agree) >= 2 and not lower, len(agree),
                        f"{len(agree)} reach {f_star:.8g}: " +
                        ", ".join(c.start for c in agree)))
    samples = [p for radius in (1e-4, 1e-3, 1e-2)
               for p in ball_points(x, radius, 30, rng, tp.scale)]
    sampled = np.array([tp.score(p) for p in samples])
    k = int(np.argmin(sampled))
    checks.append(check("90 points sampled around the optimum (radii 1e-4, 1e-3, 1e-2 of "
                        "each tunable's scale) are none better", sampled[k] >= f_star - tol,
                        float(sampled[k]), f"best sampled {sampled[k]:.8g} vs {f_star:.8g}"))
    if sampled[k] < f_star - tol:
        better = samples[k].tolist()
    res = minimize(tp.score, x, method="Nelder-Mead",
                   options={"xatol": 1e-10, "fatol": 1e-14, "maxiter": 100 * x.size})
    checks.append(check("Nelder-Mead from the optimum (derivative-free) finds nothing better",
                        res.fun >= f_star - tol, float(res.fun),
                        f"Nelder-Mead {res.fun:.8g} vs {f_star:.8g}"))
    if res.fun < f_star - tol and better is None:
        better = res.x.tolist()
    if scenarios is not None and d["uncertain"]:
        worst, where = _worst_scenario(problem, x, d["grid"])
        checks.append(check(f"the worst plant on a {d['grid']}-point-per-axis grid of the "
                            "uncertain box is no worse than the scenarios", worst <= f_star *
                            (1 + 1e-6) + 1e-9, worst, f"worst on the grid {worst:.8g} at "
                            + ", ".join(f"{k} = {where[k]:g}" for k in d["uncertain"])))
    return checks, values, better


def _capped(v):
    """A margin as a finite number: beyond 200 (dB or deg) it is effectively infinite."""
    return min(abs(v), 200.0) if np.isfinite(v) else 200.0


def figure_data(problem, result):
    """What the figure draws: the goal table as dicts, per H-infinity goal the largest
    singular value over frequency at the start and at the optimum, per step goal the two
    step responses (each over its own final value), the poles, and the loop of a margins
    goal."""
    from ..analysis.norms import frequency_response
    from ..design.tuning.goals import channel
    from ..design.tuning.margins import grid

    d = problem.design
    rows = [dict(zip(result.tables["goals"]["columns"], r))
            for r in result.tables["goals"]["rows"]]
    goals = [{"label": r["goal"], "model": r["model"], "hard": r["hard"],
              "start": r["normalised_start"], "optimum": r["normalised_optimum"]}
             for r in rows if r["goal"] != "stable"]
    uncertain = bool(d["uncertain"])
    tp = tuning_problem(problem, [problem.model_params] if uncertain else None)
    x = np.array([result.gains[n] for n in tp.structure.names], float)
    x0 = tp.structure.start
    out = {"goals": goals, "models": tp.models, "sigma": [], "domain":
           "z" if d["dt"] is not None else "s", "poles_start": [], "poles_optimum": []}
    for m in range(tp.models):
        closed = tp.closed(m)
        at_start, at_best = closed(x0), closed(x)
        out["poles_start"].append(np.linalg.eigvals(at_start[0]))
        out["poles_optimum"].append(np.linalg.eigvals(at_best[0]))
        for goal in tp.goals_of(m):
            if goal.type != "hinf":
                continue
            omega = grid(at_best[0], d["dt"])
            curves = []
            for matrices in (at_start, at_best):
                G = frequency_response(*channel(*matrices, goal), omega, d["dt"])
                curves.append(np.linalg.svd(G, compute_uv=False)[:, 0])
            out["sigma"].append({"label": goal.label, "model": m, "omega": omega,
                                 "start": curves[0], "optimum": curves[1],
                                 "target": goal.target})
    from ..design.tuning.step import channel_response

    out["steps"] = []
    for m in range(tp.models):
        for goal in tp.goals_of(m):
            if goal.type != "step":
                continue
            curves = [channel_response(*tp.closed(m)(point), goal, d["dt"])
                      for point in (x0, x)]
            out["steps"].append({"label": goal.label, "model": m, "t": curves[1][0],
                                 "start": curves[0][1] / curves[0][2],
                                 "optimum": curves[1][1] / curves[1][2],
                                 "overshoot": goal.overshoot,
                                 "settling_time": goal.settling_time, "band": goal.band})
    out["loops"] = []
    for m in range(tp.models):
        for goal in tp.goals_of(m):
            if goal.type != "margins" or m:
                continue
            from ..design.tuning.loop import loop_at_input

            omega = None
            for label, point in (("start", x0), ("optimum", x)):
                L = loop_at_input(tp.plants[m], *tp.structure.matrices(point), goal.loop)
                omega = grid(L[0], d["dt"]) if omega is None else omega
                response = frequency_response(*L, omega, d["dt"])[:, 0, 0]
                out["loops"].append({"label": f"{goal.label}: {label}", "omega": omega,
                                     "L": response, "optimum": label == "optimum",
                                     "margins": tp.margins_of(m)(point, goal)})
    radius = [g["target"] for g in d["goals"] if g["type"] == "spectral-radius"]
    out["radius"] = result.objective["value"] if radius else None
    return out


class TuneKind(KindBase):
    """``tune``: structured tuning (see the module notes)."""

    KIND = KIND
    #: [model.signals] and [[models]] are given to :func:`validate_design`.
    EXTRA_INPUTS = ("signals", "models")
    VERIFIED_STATUSES = ("optimal",)
    validate_design = staticmethod(validate_design)
    solve = staticmethod(solve)
    figure_data = staticmethod(figure_data)
