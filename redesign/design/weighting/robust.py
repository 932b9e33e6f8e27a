"""One weighting H for a range of sampling periods and plant parameters (LST, ch. 4-5).

For a scenario s = (T, plant parameters) the redesigned loop's characteristic
polynomial times ``H theta`` is linear in H, ``q_s = L_s h``
(:func:`~redesign.design.weighting.characteristic_map`). The robust problem::

    minimise t  over unit h and t
    subject to  Schur-Cohn conditions of q_s(t z) >= 0,  h theta_s >= margin,
                |h D_s,j| <= gain_limit |h theta_s|      for every scenario s

is solved by IPOPT on a finite scenario set and verified over the whole box
(:func:`redesign.design.robust.worst_case_over`: a grid with log-spaced T,
then local maximisation); violators join the set until the verified worst
case equals t. H is searched in coordinates scaled by one reference
scenario's column norms of L (they differ by orders of magnitude). Where the
verification finds a gain above the limit between the scenarios (the limit
is then active along a curve of the box, and violators would be added one by
one without end), later rounds hold the set's gains inside the limit by a
relative margin, 1e-5 and tenfold after each such round, at most
:data:`MAX_GAIN_MARGIN`; the table of rounds shows it (``gain_margin``).

With m > 1 inputs H has m rows and ``G_s = (H theta_s)^-1 H D_s``; each round
is then :func:`redesign.design.weighting_inputs.minimise_weighting` over the
scenario set, in the coordinates of the weightings with ``H theta = I`` at
the reference scenario. A scenario's data is ``(L, theta, D)`` for one input
and the redesign matrices (a dict) for several.

The exchange's answer is a local minimax. Where a weighting found otherwise
is better over the box (the kind's sampled check), :func:`continue_from` runs
the exchange again from it on the same scenario set.
"""

from dataclasses import dataclass, field

import numpy as np

from ...analysis.stability import schur_margin_conditions
from ...errors import SolverError
from ..nlp import ipopt_solver
from ..digital import redesign_matrices_stack
from ..robust import EXCHANGE_TOL, MAX_ROUNDS, worst_case_over
from . import inputs as wi
from . import LEAD_FRACTION, characteristic_map, column_scaling, radii_of_coefficients


def scenario_data(model, params, G0, names, point):
    """Data of one scenario ``point`` = [T, values of ``names``...]: ``(L, theta, D)``
    for one input, the redesign matrices (dict) for several."""
    return scenario_datas(model, params, G0, names, point[1:], [point[0]])[0]


def scenario_datas(model, params, G0, names, values, periods):
    """:func:`scenario_data` at several periods of one plant (``values`` of ``names``):
    one stacked ZOH (:func:`redesign.design.digital.redesign_matrices_stack`) for all;
    one input needs no closed-loop matrices (phi_c, theta_c)."""
    A, B = model.state_space({**params, **dict(zip(names, values))})
    stack = redesign_matrices_stack(A, B, G0, np.asarray(periods, float),
                                    closed_loop=np.shape(B)[-1] > 1)
    out = []
    for k in range(len(stack["phi"])):
        mats = {key: v[k] for key, v in stack.items()}
        out.append(mats if mats["theta"].shape[1] > 1 else
                   (characteristic_map(mats), mats["theta"][:, 0], mats["D"]))
    return out


def radius_and_gain(data, H):
    """Spectral radius of the redesigned loop and max |G_W| for weighting H (a row, or
    with several inputs m rows or their n m entries)."""
    rho, gain = radii_and_gains(stack_scenarios([data]), H)
    return float(rho[0]), float(gain[0])


def stack_scenarios(datas):
    """Scenario data for :func:`radii_and_gains`: one input's ``(L, theta, D)`` stacked
    into ``(L', theta, D)`` arrays over the scenarios; several inputs' dicts as a list."""
    if isinstance(datas[0], dict):
        return list(datas)
    L = np.stack([data[0] for data in datas])
    return (L.transpose(0, 2, 1), np.stack([data[1] for data in datas])[:, :, None],
            np.stack([data[2] for data in datas]))


def radii_and_gains(stacked, H):
    """Spectral radius and max |G_W| at each scenario of ``stacked``
    (:func:`stack_scenarios`) for one weighting H; inf for both where H theta = 0.

    One input: the products and the companion matrices' eigenvalues for all
    scenarios at once, bitwise the values of one scenario at a time (checked on
    the LST's scenario sets); a local search scoring a scenario set runs several
    times faster this way.
    """
    if isinstance(stacked, list):
        pairs = [_radius_and_gain_inputs(mats, H) for mats in stacked]
        return np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])
    LT, theta, D = stacked
    row = np.asarray(H, float)[None, None, :]
    lead = np.matmul(row, theta)[:, 0, 0]
    coeffs = np.matmul(row, LT)[:, 0]
    gain = np.full(len(lead), np.inf)
    live = lead != 0
    gain[live] = np.abs(np.matmul(row, D[live])[:, 0] / lead[live, None]).max(axis=1)
    rho = np.full(len(lead), np.inf)
    rho[live] = radii_of_coefficients(coeffs[live])
    return rho, gain


def _radius_and_gain_inputs(mats, H):
    """:func:`radius_and_gain` with several inputs (``mats`` the redesign matrices)."""
    theta = mats["theta"]
    G = wi.gains(np.reshape(H, (theta.shape[1], theta.shape[0]))[None], theta, mats["D"])[0]
    if not np.all(np.isfinite(G)):
        return np.inf, np.inf
    return float(wi.radii(G[None], mats["phi"], mats["theta"])[0]), float(np.abs(G).max())


def scenario_radius(model, params, G0, names, H, gain_cap):
    """``radius_of(points)`` for :func:`worst_case_over`; inf where |G_W| exceeds the cap."""

    def radius_of(points):
        points = np.atleast_2d(np.asarray(points, float))
        out = np.empty(len(points))
        # the points of one plant (same parameter values) share a stacked ZOH over T
        plants = [tuple(p[1:]) for p in points]
        for values in dict.fromkeys(plants):
            rows = [i for i, v in enumerate(plants) if v == values]
            datas = scenario_datas(model, params, G0, names, values, points[rows, 0])
            rho, gain = radii_and_gains(stack_scenarios(datas), H)
            out[rows] = np.where(gain <= gain_cap * (1 + 1e-6), rho, np.inf)
        return out

    return radius_of


@dataclass
class RobustWeighting:
    H: np.ndarray
    t: float
    worst: float
    worst_case: dict
    scenarios: list
    rounds: list = field(default_factory=list)


#: IPOPT iterations per start of a round. The starts that converge take at most 716
#: on the LST box and 454 on the servo of the tests; the others, given 1500, still failed (they
#: end at coalesced points where the Schur-Cohn conditions degenerate) and are
#: dropped like any failed start, so more iterations only cost time.
ROUND_MAX_ITER = 800


def _solve_round(datas, S, gain_cap, starts):
    import casadi

    n = S.size
    h = casadi.SX.sym("h", n)
    t = casadi.SX.sym("t")
    g, lbg = [casadi.dot(h, h) - 1.0], [0.0]
    ubg = [0.0]
    for L, theta, D in datas:
        Ls = L * S[None, :]
        Ls = Ls / np.linalg.norm(Ls[0])  # scaling a polynomial keeps its roots
        q = casadi.mtimes(Ls, h)
        values, _ = schur_margin_conditions([q[i] for i in range(n + 1)], t,
                                            scale_by_radius=True)
        g += [q[0], *values]
        lbg += [LEAD_FRACTION, *[0.0] * len(values)]
        ubg += [np.inf] * (1 + len(values))
        Sth = theta * S
        SD = D * S[:, None]
        scale = max(np.linalg.norm(Sth), 1e-300)
        for j in range(n):
            g.append(((gain_cap * casadi.dot(h, Sth)) ** 2 - casadi.dot(h, SD[:, j]) ** 2)
                     / scale ** 2)
            lbg.append(0.0)
            ubg.append(np.inf)
    solver = ipopt_solver("robust_h", {"x": casadi.vertcat(h, t), "f": t,
                                       "g": casadi.vertcat(*g)}, max_iter=ROUND_MAX_ITER)
    best = None
    for H0 in starts:
        h0 = H0 / S
        h0 = h0 / np.linalg.norm(h0)
        t0 = max(radius_and_gain(d, (h0 * S) / np.linalg.norm(h0 * S))[0] for d in datas)
        t0 = min(1.05 * t0 + 1e-3, 5.0) if np.isfinite(t0) else 2.0
        sol = solver(x0=np.append(h0, t0), lbx=[-1.0] * n + [1e-6], ubx=[1.0] * n + [10.0],
                     lbg=lbg, ubg=ubg)
        if not solver.stats()["success"]:
            continue
        z = np.asarray(sol["x"]).ravel()
        if best is None or z[-1] < best[-1]:
            best = z
    return best


#: Largest relative margin by which the scenario set's gains are held inside the limit.
MAX_GAIN_MARGIN = 1e-2
#: Starts from the best points of the reference scenario's admissible sample (m > 1).
SAMPLED_STARTS = 3


def minimise_worst_weighting(model, params, G0, names, box, gain_cap, starts, grid=(13, 5)):
    """Scenario exchange for the robust weighting (see the module notes).

    Parameters
    ----------
    box : list of (low, high)
        T first (s), then the ranges of the model parameters ``names``.
    gain_cap : float
        Largest admissible |G_W,j| (absolute).
    starts : list of array_like
        Starting weightings (e.g. the seed's fixed choices).
    grid : (int, int)
        Verification grid points: for T (log-spaced) and per parameter axis.
    """
    corners = np.stack([m.ravel() for m in np.meshgrid(*box, indexing="ij")], -1)
    mid_T = float(np.sqrt(box[0][0] * box[0][1]))
    reference = [mid_T] + [(lo + hi) / 2 for lo, hi in box[1:]]
    points = [np.array(reference)] + list(corners)
    solve_round = _round_solver(scenario_data(model, params, G0, names, np.array(reference)),
                                gain_cap, starts)
    return _exchange(model, params, G0, names, box, gain_cap, points, solve_round, grid)


def continue_from(model, params, G0, names, box, gain_cap, opt, H, grid=(13, 5), extra=()):
    """The exchange again, one input, from weighting ``H`` on the scenario set of ``opt``
    (a :class:`RobustWeighting`) and the ``extra`` points ([T, values...]): each round
    polishes from ``H``, then from the previous round's weighting, without IPOPT
    (``ipopt_t`` NaN); rounds are numbered on from ``opt``'s. For a weighting that a
    check found better over the box than ``opt`` (the polish from IPOPT's point ends in
    a local minimax, and another start can reach a lower one), and for a worse scenario
    that a denser check found."""
    points = [np.array([s[k] for k in ["T", *names]]) for s in opt.scenarios]
    points += [np.asarray(p, float) for p in extra]
    S = column_scaling(scenario_data(model, params, G0, names, points[0])[0])

    def solve_round(datas, previous, cap):
        return _polish(datas, H if previous is None else previous, S, cap), float("nan")

    return _exchange(model, params, G0, names, box, gain_cap, points, solve_round, grid,
                     first_round=len(opt.rounds) + 1)


def _exchange(model, params, G0, names, box, gain_cap, points, solve_round, grid,
              first_round=1):
    """Rounds of ``solve_round(datas, previous, cap) -> (H, bound)`` on the scenario set
    ``points``, each verified over the box, until its worst case is the set's."""
    rounds, previous, margin = [], None, 0.0
    counts = [grid[0]] + [grid[1]] * (len(box) - 1)
    for round_ in range(MAX_ROUNDS):
        datas = [scenario_data(model, params, G0, names, p) for p in points]
        try:
            H, bound = solve_round(datas, previous, gain_cap * (1.0 - margin))
        except SolverError as exc:
            raise SolverError(f"exchange round {first_round + round_}: {exc}") from None
        t = max(radius_and_gain(d, H)[0] for d in datas)
        radius_of = scenario_radius(model, params, G0, names, H, gain_cap)
        worst, point, _ = worst_case_over(radius_of, box, counts, polish=3,
                                          spacing=["log"] + ["linear"] * (len(box) - 1))
        rounds.append({"round": first_round + round_, "scenarios": len(points),
                       "ipopt_t": bound, "t": t, "gain_margin": margin, "verified_worst": worst,
                       **{f"worst_{k}": v for k, v in zip(["T", *names], point.tolist())}})
        from ...progress import stage

        stage("scenario exchange (rounds, at most)", f"round {first_round + round_}: t = {t:.6g}",
              first_round - 1 + MAX_ROUNDS)
        if worst <= t * (1 + EXCHANGE_TOL):
            return RobustWeighting(H, t, worst, dict(zip(["T", *names], point.tolist())),
                                   [dict(zip(["T", *names], p.tolist())) for p in points],
                                   rounds)
        previous = H  # the next round also starts from this round's weighting
        points.append(point)
        if not np.isfinite(worst):
            # a gain above the limit between scenarios: with the limit active along a
            # curve of the box, adding violators one by one does not end, so the set's
            # gains are held a little inside the limit (escalated while violations remain)
            margin = min(MAX_GAIN_MARGIN, max(10.0 * margin, 1e-5))
    raise SolverError(f"scenario exchange did not close the gap in {MAX_ROUNDS} rounds "
                      f"(t = {t:.6g}, verified worst case {worst:.6g})")


def _round_solver(reference, gain_cap, starts):
    """``solve_round(datas, previous, cap) -> (H, ipopt_t)`` for the inputs of ``reference``.

    One input: IPOPT on the unit sphere of scaled H (:func:`_solve_round`), then
    Nelder-Mead on the set's eigenvalue radii (:func:`_polish`): IPOPT meets the
    Schur-Cohn conditions to its tolerance, which coalesced roots magnify (a
    root of multiplicity m moves by tol^(1/m)), and the polish gives the value
    the set really attains. A round in which IPOPT fails from every start (its
    800 iterations can end far from feasible when a short-T scenario joins the
    set; where that happens depends on the last bits of the BLAS in use) polishes
    from IPOPT's point of the latest round that converged, and reports its bound
    as NaN; the verification over the box judges the result as in any round.
    Several inputs: :func:`redesign.design.weighting_inputs.minimise_weighting`
    (which polishes alike), H returned with orthonormal rows.
    """
    if isinstance(reference, dict):
        frame = wi.WeightingFrame(reference["theta"], reference["D"])
        # also from the best of a uniform sample of the weightings admissible at the
        # reference (the fixed weightings alone are often far from the optimum)
        Z, rho = wi.admissible_sample(frame, reference, gain_cap, 2000, seed=1)
        sampled = [Z[i] for i in np.argsort(rho)[:SAMPLED_STARTS]]

        def solve_round(datas, previous, cap):
            tried = list(starts) + ([previous] if previous is not None else [])
            zs = [frame.coordinates(h, reference["theta"]) for h in tried] + sampled
            res = wi.minimise_weighting(frame, datas, cap, zs)
            return wi.orthonormal_rows(res["H"]), res["bound"]

        return solve_round
    S = column_scaling(reference[0])
    converged = []  # IPOPT's point of the latest round in which a start converged

    def solve_round(datas, previous, cap):
        extra = [previous] if previous is not None else []
        z = _solve_round(datas, S, cap, list(starts) + extra)
        if z is not None:
            converged[:] = [z]
        elif not converged:
            raise SolverError("IPOPT failed from every start")
        H = converged[0][:-1] * S
        bound = float(z[-1]) if z is not None else float("nan")
        return _polish(datas, H / np.linalg.norm(H), S, cap), bound

    return solve_round


def _polish(datas, H, S, gain_cap):
    """Nelder-Mead on the unit sphere (scaled coordinates): max eigenvalue radius of the set."""
    from scipy.optimize import minimize

    stacked = stack_scenarios(datas)

    def f(v):
        Hv = v * S
        norm = np.linalg.norm(Hv)
        if norm == 0:
            return np.inf
        Hv = Hv / norm
        if Hv @ datas[0][1] < 0:
            Hv = -Hv
        rho, gain = radii_and_gains(stacked, Hv)
        if np.any(gain > gain_cap) or not np.all(np.isfinite(rho)):
            return 1e3
        return float(rho.max())

    v0 = H / S
    res = minimize(f, v0 / np.linalg.norm(v0), method="Nelder-Mead",
                   options={"xatol": 1e-10, "fatol": 1e-12, "maxiter": 4000})
    best = res.x if res.fun < f(v0 / np.linalg.norm(v0)) else v0
    Hb = best * S
    Hb = Hb / np.linalg.norm(Hb)
    return Hb if Hb @ datas[0][1] >= 0 else -Hb

