"""Kind ``friction-simulation``: time responses of the LST loop with CMG Dahl friction.

``[design]``: ``gamma`` (default 1.38e5), and ``cases`` = [{label, G or law or
redesign = {law, H}, samplers (0, 1, 2), T (s, sampled cases), theta_v0 (rad),
step (true: chi = 5e-8 E, the command that settles theta_V at 5e-8 rad),
t_end (s), gamma, full_state}, ...]. ``redesign`` uses the digital-redesign
gains G_W(T), E_W(T) of the law for the weighting H (eq. 5-3). Unless
``full_state`` is true only K0 and K1 are fed back, as in every simulation of
the seed (chapters 3 and 4: "the gains K2, K3 are ignored"). ``plot`` lists the
labels drawn by ``redesign plot`` (default: the first five cases).

The integration is :func:`redesign.models.lst.friction_sim.simulate`; two
checks verify it independently: the nonlinear loop at a tiny amplitude equals
the linear loop with the friction replaced by its initial stiffness (matrix
exponentials), and the first continuous case agrees with Radau run without
any event handling.
"""

import time

import numpy as np

from ..errors import ProblemFileError
from ..problems import fields
from ..problems.result import Result, table
from ..analysis.response import oscillation, response_metrics
from .common import KindBase, check, result_base, verdict

KIND = "friction-simulation"
STEP = 5e-8  # rad: the final theta_V of the seed's step responses (chapters 1, 3)
COLUMNS = ["case", "samplers", "T", "gamma", "K0", "K1", "K2", "K3", "peak_theta_v",
           "overshoot_pct", "settling_time_s", "ending", "amplitude_theta_v",
           "amplitude_theta_g", "omega_osc", "reversals"]


def _case(item, i, model, path, gamma):
    key = f"design.cases[{i}]"
    fields.no_unknown(item, {"label", "G", "law", "redesign", "samplers", "T", "theta_v0", "step",
                             "t_end", "gamma", "full_state"}, key, path)
    sources = [k for k in ("G", "law", "redesign") if k in item]
    if len(sources) != 1:
        raise ProblemFileError("give exactly one of G, law, redesign", path, key)
    samplers = item.get("samplers", 0)
    if samplers not in (0, 1, 2) or isinstance(samplers, bool):
        raise ProblemFileError(f"must be 0, 1 or 2; got {samplers!r}", path, f"{key}.samplers")
    T = None
    if samplers or "redesign" in item:
        T = fields.number(item.get("T"), f"{key}.T", path, 0.0, True, fields.LIMITS["time"])
    if "G" in item:
        G = fields.number_list(item["G"], f"{key}.G", path, 4, maximum=fields.LIMITS["gain"])
        E = G[0]
    elif "law" in item:
        law = fields.string(item["law"], f"{key}.law", path, sorted(model.CONTROL_LAWS))
        G, E = list(model.CONTROL_LAWS[law][0]), model.CONTROL_LAWS[law][1]
    else:
        r = fields.table(item["redesign"], f"{key}.redesign", path)
        fields.no_unknown(r, {"law", "H"}, f"{key}.redesign", path)
        law = fields.string(r.get("law", "A"), f"{key}.redesign.law", path,
                            sorted(model.CONTROL_LAWS))
        H = fields.number_list(r.get("H"), f"{key}.redesign.H", path, 4)
        G0, E0, _ = model.CONTROL_LAWS[law]
        return {"pending": (law, H, G0, E0), "T": T, "samplers": samplers,
                **_common(item, key, path, gamma)}
    return {"G": [float(g) for g in G], "E": float(E), "T": T, "samplers": samplers,
            **_common(item, key, path, gamma)}


def _common(item, key, path, gamma):
    label = fields.string(item.get("label"), f"{key}.label", path)
    return {"label": label,
            "theta_v0": fields.number(item.get("theta_v0", 0.0), f"{key}.theta_v0", path,
                                      maximum=1.0),
            "step": _bool(item.get("step", False), f"{key}.step", path),
            "full_state": _bool(item.get("full_state", False), f"{key}.full_state", path),
            "t_end": fields.number(item.get("t_end", 20.0), f"{key}.t_end", path, 0.0, True,
                                   fields.LIMITS["time"]),
            "gamma": fields.number(item.get("gamma", gamma), f"{key}.gamma", path, 0.0, True,
                                   1e15)}


def _bool(value, key, path):
    if not isinstance(value, bool):
        raise ProblemFileError(f"must be true or false; got {value!r}", path, key)
    return value


def case_gains(case, params):
    """(G, E) of a case: the digital-redesign gains are computed here, at the model's values."""
    from ..models import lst
    from ..design.digital import redesign_matrices, weighted_gains

    if "pending" in case:
        law, H, G0, E0 = case["pending"]
        A, B = lst.state_space(params)
        mats = redesign_matrices(A, B, np.array([G0]), case["T"])
        G_W, E_W = weighted_gains(mats, np.array([H], float), np.array([[E0]]))
        G, E = np.ravel(G_W).tolist(), float(np.ravel(E_W)[0])
    else:
        G, E = list(case["G"]), case["E"]
    if not case["full_state"]:
        G = [G[0], G[1], 0.0, 0.0]
    return G, E


def run_case(case, params, points=4001):
    """Simulate one validated case; returns (Simulation, G, chi)."""
    from ..models.lst import friction_sim

    G, E = case_gains(case, params)
    chi = STEP * E if case["step"] else 0.0
    sim = friction_sim.simulate(params, G, case["gamma"], samplers=case["samplers"],
                                T=case["T"], t_end=case["t_end"],
                                theta_v0=case["theta_v0"], chi=chi, points=points)
    return sim, G, chi


class FrictionSimulationKind(KindBase):
    """The kind's registry entry (see the module notes)."""

    KIND = KIND
    #: The CMG friction loop exists in the LST model only.
    MODELS = ("lst",)

    @staticmethod
    def validate_design(design, model, params, path):
        fields.no_unknown(design, {"gamma", "cases", "plot"}, "design", path)
        gamma = fields.number(design.get("gamma", 1.38e5), "design.gamma", path, 0.0, True, 1e15)
        items = fields.table_list(design.get("cases", []), "design.cases", path)
        if not items:
            raise ProblemFileError("needs at least one case", path, "design.cases")
        cases = [_case(item, i, model, path, gamma) for i, item in enumerate(items)]
        labels = [c["label"] for c in cases]
        if len(set(labels)) != len(labels):
            raise ProblemFileError("case labels must be unique", path, "design.cases")
        plot = design.get("plot", labels[:5])
        if not isinstance(plot, list) or not plot or any(p not in labels for p in plot):
            raise ProblemFileError(f"must list case labels ({', '.join(labels)})", path,
                                   "design.plot")
        return {"gamma": gamma, "cases": cases, "plot": plot}

    @staticmethod
    def figure_data(problem, result):
        """``[(label, Simulation)]`` of the cases the figure draws (``design.plot``), on
        2001 points."""
        d = problem.design
        return [(case["label"], run_case(case, problem.model_params, points=2001)[0])
                for case in d["cases"] if case["label"] in d["plot"]]

    @staticmethod
    def solve(problem):
        from ..models.lst import friction_sim

        params, d = problem.model_params, problem.design
        base = result_base(problem, KIND)
        t0 = time.perf_counter()
        rows, cases, cut = [], [], []
        from ..progress import stage

        for case in d["cases"]:
            sim, G, chi = run_case(case, params)
            stage("simulations", case["label"], len(d["cases"]))
            if sim.stopped == "budget":
                cut.append(f"{case['label']} at t = {sim.t[-1]:.4g} s")
            theta_v = sim.signals["theta_v"]
            final = STEP if case["step"] else 0.0
            reference = final if final else case["theta_v0"]
            m = (response_metrics(sim.t, theta_v, final) if final else
                 _zero_input_metrics(sim.t, theta_v, reference))
            osc_v = oscillation(sim.t, theta_v)
            osc_g = oscillation(sim.t, sim.signals["theta_g"])
            scale = max(abs(reference), 1e-300)
            ending = friction_sim.outcome(sim, scale)
            rows.append([case["label"], case["samplers"], case["T"], case["gamma"], *G,
                         m["peak"], m["overshoot_pct"], m["settling_time_s"], ending,
                         osc_v["amplitude"], osc_g["amplitude"],
                         osc_g["omega"] if ending == "sustained" else None, sim.reversals])
            cases.append({"case": case["label"], "T": case["T"], "gains": {"G": list(G)}})
        checks = [check("every simulation ran to its end within the work budget "
                        "(limits in docs/problem-files.md)", not cut, len(cut),
                        "; ".join(cut) or "all ran to t_end")] + _checks(d["cases"], params)
        return Result(**verdict(checks), gains={}, cases=cases,
                      tables={"responses": table(COLUMNS, rows)},
                      solver={"name": "Dormand-Prince 5(4), compiled, with gimbal-rate "
                                      "reversal events", "time_s": time.perf_counter() - t0},
                      verification=checks, **base)


def _zero_input_metrics(t, y, y0):
    """Peak, undershoot below zero (% of y0) and 2 % settling time of a zero-input response."""
    from ..analysis.response import settling_time

    settle = settling_time(t, y, 0.0, 0.02 * abs(y0))
    under = float(max(0.0, -np.min(y * np.sign(y0))) / abs(y0) * 100.0) if y0 else float("nan")
    peak = int(np.argmax(np.abs(y)))
    return {"peak": float(y[peak]), "overshoot_pct": under, "settling_time_s": settle}


def _checks(cases, params):
    return [_linear_limit_check(cases, params), _radau_check(cases, params)]


def _linear_limit_check(cases, params):
    """Every sampler model at a tiny amplitude against the linear loop with a friction spring."""
    from ..models.lst import friction_sim

    worst, detail = 0.0, []
    for samplers in (0, 1, 2):
        case = next((c for c in cases if c["samplers"] == samplers), None)
        if case is None:
            continue
        G, _ = case_gains(case, params)
        T = case["T"]
        t_end = 40 * T if T else 10.0
        tiny = 1e-14
        sim = friction_sim.simulate(params, G, case["gamma"], samplers=samplers, T=T,
                                    t_end=t_end, theta_v0=tiny, points=4001)
        t_lin, y_lin = friction_sim.linear_response(params, G, case["gamma"], samplers, T, t_end,
                                                    tiny)
        y = np.interp(t_lin, sim.t, sim.signals["theta_v"])
        err = float(np.abs(y - y_lin).max() / np.abs(y_lin).max())
        worst = max(worst, err)
        detail.append(f"{samplers} sampler(s): {err:.1e}")
    return check("at 1e-14 rad the nonlinear loop equals the linear loop with the friction "
                 "spring gamma T_GFO^2 (relative 1e-6)", worst <= 1e-6, worst, "; ".join(detail))


def _radau_check(cases, params):
    """The first continuous case over 5 s, Radau without events (rtol 1e-10)."""
    from ..models.lst import friction_sim

    case = next((c for c in cases if c["samplers"] == 0), None)
    if case is None:
        return check("Radau without events agrees (no continuous case)", True, 0.0)
    G, E = case_gains(case, params)
    chi = STEP * E if case["step"] else 0.0
    t_end = min(5.0, case["t_end"])
    sim = friction_sim.simulate(params, G, case["gamma"], t_end=t_end, theta_v0=case["theta_v0"],
                                chi=chi, points=501)
    name = (f"case {case['label']!r} over {t_end:g} s: theta_G agrees with Radau run without "
            "events (relative 1e-6)")
    reference = friction_sim.reference_response(params, G, case["gamma"], t_end,
                                                case["theta_v0"], chi, sim.t)
    if reference is None or sim.stopped == "budget":
        return check(name, False, None, "a run used up its work budget (limits in "
                                        "docs/problem-files.md): no comparison")
    t_ref, y_ref = reference
    err = float(np.abs(sim.signals["theta_g"] - y_ref).max() / np.abs(y_ref).max())
    return check(name, err <= 1e-6, err, f"{err:.1e}")
