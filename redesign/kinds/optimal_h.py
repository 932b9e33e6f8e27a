"""Problem kind ``optimal-h``: the weighting H of the state-matching redesign chosen by
optimisation (Kuo & Singh 1974, ch. 5, posed as an NLP).

One input: :mod:`redesign.design.weighting` (the hyperplane of L H, its closed-form
infimum, a gain-limited search); several: :mod:`redesign.design.weighting.inputs`.
Both end in the 50-digit polish of :mod:`redesign.design.weighting.polish`.
"""

import numpy as np

from ..errors import ProblemFileError, RedesignError
from ..problems import fields
from ..problems.result import Result, table
from .common import KindBase, check, matrix_columns, plant, result_base
from .digital import _law, _multi_input_law, _times, continuous_plant_shape


class OptimalHKind(KindBase):
    """``optimal-h``: the weighting H chosen by optimisation (ch. 5 posed as an NLP).

    ``[design]``: ``law`` (or ``G0``/``E0``; for m inputs G0 is m rows and E0
    m x m), ``T`` (number or list), ``objective`` = "spectral_radius" |
    "matching", ``r_max`` (0.99), ``gain_limit`` (multiple of max |G0|,
    default 2), ``horizon_s`` (5 s, for matching), ``random_starts`` (8),
    ``samples`` (10000 verification points). One input:
    :mod:`redesign.design.weighting`; several: :mod:`redesign.design.weighting.inputs`.
    """

    KIND = "optimal-h"

    @staticmethod
    def seed_choices(n, m=1):
        """The fixed weightings compared with. One input (the seed's for n = 4): the
        first two states, the first state, every state, columns ``rho_H_1100`` ... by
        their digits; m inputs: the first m states (H = [I 0]), column ``rho_H_I``."""
        if m > 1:
            return (np.eye(m, n).tolist(),)
        first_two = [1.0, 1.0] + [0.0] * (n - 2) if n >= 2 else [1.0]
        return (first_two, [1.0] + [0.0] * (n - 1), [1.0] * n)

    @staticmethod
    def columns(n, m=1):
        """Schedule columns of an n-state, m-input plant (H and G_W entries, then the checks'
        quantities); for m > 1 the entries are named row_column, ``H1_1`` ... ``G_W2_4``."""
        if m == 1:
            seeds = ["rho_H_" + "".join(str(int(v)) for v in h)
                     for h in OptimalHKind.seed_choices(n)]
            entries = [*(f"H{j}" for j in range(1, n + 1)), *(f"G_W{j}" for j in range(1, n + 1))]
        else:
            seeds = ["rho_H_I"]
            entries = [*matrix_columns("H", m, n), *matrix_columns("G_W", m, n)]
        return ["law", "T", "status", *entries, "objective", "rho", "rho_limit",
                "structure", "infimum_rho", "sample_best", *dict.fromkeys(seeds),
                "stable_fraction", "recommended_digits", "rho_recommended"]

    @staticmethod
    def validate_design(design, model, params, path):
        n, m = continuous_plant_shape(model, params, path, OptimalHKind.KIND)
        fields.no_unknown(design, {"law", "G0", "E0", "T", "objective", "r_max", "gain_limit",
                                   "horizon_s", "random_starts", "samples"}, "design", path)
        if m > 1:
            laws = [_multi_input_law(design, "design.", path, n, m)]
        elif isinstance(design.get("law"), list):
            if not design["law"] or "G0" in design:
                raise ProblemFileError("a non-empty list of laws, without G0", path, "design.law")
            laws = [_law({"law": name}, path, model, n) for name in design["law"]]
        else:
            laws = [_law(design, path, model, n)]
        r_max = fields.number(design.get("r_max", 0.99), "design.r_max", path, 0.0,
                              exclusive=True)
        if r_max >= 1.0:
            raise ProblemFileError(f"must be < 1; got {r_max:g}", path, "design.r_max")
        return {"laws": laws, "T": _times(design.get("T", 0.1), "design.T", path),
                "objective": fields.string(design.get("objective", "spectral_radius"),
                                           "design.objective", path,
                                           ["spectral_radius", "matching"]),
                "r_max": r_max,
                "gain_limit": fields.number(design.get("gain_limit", 2.0), "design.gain_limit",
                                            path, 0.0, exclusive=True),
                "horizon_s": fields.number(design.get("horizon_s", 5.0), "design.horizon_s", path,
                                           0.0, exclusive=True),
                "random_starts": fields.integer(design.get("random_starts", 8),
                                                "design.random_starts", path, 0, 100),
                "samples": fields.integer(design.get("samples", 10000), "design.samples", path,
                                          100, 10 ** 6)}

    @staticmethod
    def solve(problem):
        A, B = plant(problem)
        d = problem.design
        base = result_base(problem, OptimalHKind.KIND)
        rows, checks, solved = [], [], []
        from ..parallel import pool_map, solve_jobs
        from ..progress import stage

        # the rows are independent: with several cores they are solved in parallel
        tasks = [(A, B, np.atleast_2d(G0), law, T, d) for G0, _, law in d["laws"]
                 for T in d["T"]]
        jobs = solve_jobs(len(tasks))
        if jobs > 1:  # forked workers share what is imported here instead of each importing it
            import casadi, flint, mpmath, scipy.optimize  # noqa: F401, E401

            from ..analysis import search_kernel  # noqa: F401
            from ..design.weighting import polish, search  # noqa: F401
        stream = (pool_map(_schedule_row, tasks, jobs) if jobs > 1
                  else (_schedule_row(*task) for task in tasks))
        for (*_, law, T, _), (row, row_checks, info) in zip(tasks, stream):
            stage("schedule", f"law {law}, T = {T:g}", len(tasks))
            if info is not None:
                solved.append(info)
            rows.append(row)
            checks += row_checks
        ok = all(c["passed"] for c in checks) and bool(solved)
        single = len(d["T"]) == 1 and len(d["laws"]) == 1 and bool(solved)
        n, m = B.shape
        columns = OptimalHKind.columns(n, m)
        col = {name: i for i, name in enumerate(columns)}
        ok_rows = [r for r in rows if r[2] == "optimal"]
        certificate = {"stabilising_H_exists": {
            f"{r[0]} T={r[1]:g}": bool(min(v for v in (r[col["rho"]], r[col["infimum_rho"]])
                                           if v is not None) < 1.0) for r in ok_rows}}
        tables = {"schedule": table(columns, rows)}
        objective = closed_loop = None
        if single:
            info = solved[0]
            objective = {"name": d["objective"], "value": info["value"]}
            if d["objective"] == "spectral_radius":
                from ..design.sensitivity import recommended_rounding

                tables["sensitivity"] = info["sensitivity"]
                objective.update(limit=info["limit"], structure=info["structure"],
                                 recommended=recommended_rounding(tables["sensitivity"],
                                                                  info["rho"]))
                certificate["polish"] = info["note"]
            closed_loop = {"domain": "z", "T": d["T"][0], "spectral_radius": info["rho"]}
        k = n * m
        return Result(
            status="optimal" if ok else "failed",
            message="" if ok else "verification failed: " + "; ".join(
                c["name"] for c in checks if not c["passed"]),
            gains={"H": solved[0]["H"], "G_W": solved[0]["G_W"]} if single else {},
            cases=[{"case": f"law {r[0]}", "T": r[1],
                    "gains": {"H": _shaped(r[3:3 + k], m, n),
                              "G_W": _shaped(r[3 + k:3 + 2 * k], m, n)}} for r in ok_rows],
            objective=objective, closed_loop=closed_loop, certificate=certificate,
            tables=tables,
            solver={"name": "ipopt (casadi) + closed-form infimum + 50-digit polish" if m == 1
                    else "ipopt (casadi) + Nelder-Mead + 50-digit polish"},
            verification=checks, **base)

    @staticmethod
    def _rounding(info, d):
        """``recommended_digits`` and ``rho_recommended`` of one schedule row: the
        shortest rounding of G_W within 1 % of its radius (:mod:`redesign.design.sensitivity`)."""
        if info is None or d["objective"] != "spectral_radius":
            return [None, None]
        from ..design.sensitivity import recommended_rounding, sensitivity_table
        from ..design.weighting.inputs import radii

        mats = info["mats"]
        shape = mats["theta"].shape[::-1]
        info["sensitivity"] = sensitivity_table(
            lambda points: radii(np.reshape(points, (-1, *shape)), mats["phi"], mats["theta"]),
            info["G_W"])
        rec = recommended_rounding(info["sensitivity"], info["rho"])
        return [None, None] if rec is None else [rec["digits"], rec["spectral_radius"]]

    @staticmethod
    def _one(A, B, G0, law, T, d):
        """One (law, T): optimised H, its checks, and the table row."""
        from ..analysis.extended import sampled_loop_radius
        from ..design.digital import redesign_matrices

        tag = f"law {law}, T = {T:g}"
        mats = redesign_matrices(A, B, G0, T)
        limit = d["gain_limit"] * float(np.abs(G0).max())
        horizon = int(min(200, max(5, np.ceil(d["horizon_s"] / T))))
        search = _search_one_input if B.shape[1] == 1 else _search_inputs
        found = search(mats, limit, horizon, d)
        res = found["result"]
        if res is None:
            n, m = A.shape[0], B.shape[1]
            row = ([law, T, f"failed: {found['failure']}"] + [None] * (2 * n * m + 6)
                   + found["seed_rho"] + [found["fraction"]])
            return row, [check(f"{tag}: optimisation", False, None, found["failure"])], None
        if d["objective"] == "spectral_radius":
            from ..design.weighting.polish import polished_weighting

            pol = polished_weighting(A, B, G0, T, res["H"] if B.shape[1] > 1 else res["H"][0],
                                     limit)
            H, G_W = np.atleast_2d(pol["H"]), pol["G_W"]
            rho, value = pol["radius"], pol["radius"]
            if H.shape[0] > 1:
                from ..design.weighting.inputs import orthonormal_rows

                H = orthonormal_rows(H)
        else:
            H, G_W = res["H"], res["G_W"]
            pol = {"limit": None, "structure": "", "note": "", "resolution": 0.0}
            rho, value = sampled_loop_radius(A, B, T, np.atleast_2d(G_W)), res["value"]
        best_sample, infimum = found["verify"](), found["infimum"]
        checks = []
        if d["objective"] == "spectral_radius":
            # the sample's radii are float64 roots: below the optimum only beyond resolution
            checks.append(check(f"{tag}: no sampled admissible H has a smaller spectral radius",
                                 not best_sample < (pol["limit"] or rho) - 1e-7,
                                 best_sample))
            if infimum is not None:
                checks.append(check(f"{tag}: radius not below the closed-form infimum",
                                     rho >= infimum - 1e-9, infimum))
            if pol["limit"] is not None:
                checks.append(check(
                    f"{tag}: 40-digit radius of the exported G_W is the coalescence limit to "
                    "float64 resolution",
                    pol["limit"] <= rho <= pol["limit"] * (1 + max(1e-9, 3 * pol["resolution"])),
                    rho, f"{rho:.10g} vs limit {pol['limit']:.10g} ({pol['structure']}); "
                         f"float64 neighbours of G_W reach {pol['resolution']:.1e} above"))
        else:
            checks.append(check(f"{tag}: every root inside r_max (40 digits)",
                                 rho <= d["r_max"] * (1 + 1e-6), rho))
        M = mats["phi"] - mats["theta"] @ np.atleast_2d(G_W)
        rho_eig = float(np.abs(np.linalg.eigvals(M)).max())
        # An n-fold root of M is resolved by eigenvalues only to c (eps ||M||)^(1/n), c of
        # order one (up to about 4 seen on the LST): 6e-4 ... 8e-3 for its quadruple roots.
        resolution = 4.0 * (1e-15 * np.linalg.norm(M, 2)) ** (1.0 / M.shape[0])
        checks.append(check(f"{tag}: eigenvalues of phi - theta G_W agree with the 40-digit "
                             "radius", abs(rho_eig - rho) <= 1e-6 * max(1.0, rho) + resolution,
                             rho_eig, f"eig {rho_eig:.6g}, 40 digits {rho:.6g}, eigenvalue "
                                      f"resolution {resolution:.1e}"))
        checks.append(check(f"{tag}: every |G_W| within the gain limit",
                             float(np.abs(G_W).max()) <= limit * (1 + 1e-6),
                             float(np.abs(G_W).max())))
        row = [law, T, "ok", *H.ravel().tolist(), *np.ravel(G_W).tolist(), value, rho,
               pol["limit"], pol["structure"], infimum, best_sample, *found["seed_rho"],
               found["fraction"]]
        return row, checks, {"H": H.ravel().tolist() if H.shape[0] == 1 else H.tolist(),
                             "G_W": np.asarray(G_W).tolist(), "value": value, "rho": rho,
                             "limit": pol["limit"], "structure": pol["structure"],
                             "note": pol["note"], "mats": mats}


def _schedule_row(A, B, G0, law, T, d):
    """One (law, T) of the schedule: (table row, checks, info or None); picklable.

    The row's status comes from its own checks; the rounding columns close it.
    """
    row, row_checks, info = OptimalHKind._one(A, B, G0, law, T, d)
    if info is not None:
        failed = [c["name"] for c in row_checks if not c["passed"]]
        row[2] = "optimal" if not failed else "failed: " + "; ".join(failed)
    return row + OptimalHKind._rounding(info, d), row_checks, info


def _shaped(entries, m, n):
    """Table entries of a gain back as the Result's gains: a row (one input) or m rows."""
    return list(entries) if m == 1 else [list(entries[i * n:(i + 1) * n]) for i in range(m)]


def _search_one_input(mats, limit, horizon, d):
    """The single-input search: IPOPT on the hyperplane of L H, the closed-form infimum,
    a sample, walks and Nelder-Mead (:func:`_polish_radius`); verification sample seed 2.

    Where float64 cannot resolve the characteristic map L (its closed form is then
    unavailable, :func:`redesign.design.weighting.closed_form_infimum`), radii from
    ``L H`` can be wrong by far more than their differences (0.975 against 0.989 on
    the aileron loop of a lateral aircraft at T = 0.02 s, found by Nelder-Mead
    exploiting the error): there every radius the search and its verification rank
    comes from the eigenvalues of phi - theta G_W instead (:func:`_radii_function`).
    """
    from ..design.digital import gains_for_weightings
    from ..design.weighting import (closed_form_infimum, optimise_weighting,
                                    sample_weightings, stable_weighting_fraction)

    L = _map(mats)
    n = L.shape[1]
    exact = closed_form_infimum(L)
    radii_of = _radii_function(mats, L, exact is not None)
    seeds = list({tuple(h): h for h in OptimalHKind.seed_choices(n)}.values())
    seed_rho = [float(radii_of(np.array([h]))[0]) for h in seeds]
    fraction = stable_weighting_fraction(L, d["samples"])
    res, failure = None, ""
    try:
        res = optimise_weighting(mats, d["objective"], d["r_max"], horizon, seeds,
                                 d["random_starts"], gain_limit=limit)
    except RedesignError as exc:
        failure = str(exc)
    if d["objective"] == "spectral_radius":
        res = _polish_radius(mats, L, res, limit, d["samples"], exact, radii_of)
    elif res is not None:
        res["G_W"] = gains_for_weightings(mats, res["H"])[0]

    def verify():
        # verification sample: a different seed from the search's
        Hs, rho_s = sample_weightings(L, d["samples"], seed=2, radii=radii_of)
        admissible = (np.all(np.abs(gains_for_weightings(mats, Hs)) <= limit, axis=1)
                      & np.isfinite(rho_s))
        return (float(np.nanmin(np.where(admissible, rho_s, np.nan)))
                if admissible.any() else float("nan"))

    infimum = None if exact is None else exact["radius"]
    return {"result": res, "failure": failure, "seed_rho": seed_rho, "fraction": fraction,
            "verify": verify, "infimum": infimum if res is not None else None}


def _radii_function(mats, L, resolved):
    """Radii of stacked unit weightings (N, n): from the map L (one matrix product and
    companion eigenvalues) where float64 resolves it, else from the eigenvalues of
    phi - theta G_W (:func:`redesign.design.weighting.inputs.radii`)."""
    from ..design.digital import gains_for_weightings
    from ..design.weighting import radii_for_weightings
    from ..design.weighting.inputs import radii

    if resolved:
        return lambda Hs: radii_for_weightings(L, Hs)
    return lambda Hs: radii(gains_for_weightings(mats, Hs)[:, None, :], mats["phi"],
                            mats["theta"])


def _search_inputs(mats, limit, horizon, d):
    """The search for m inputs (:mod:`redesign.design.weighting.inputs`): IPOPT from
    H = [I 0], the best and random points of an admissible sample (seed 1); the
    verification sample is another (seed 2). ``stable_fraction`` is over admissible H."""
    from ..design.weighting import inputs as wi

    theta = mats["theta"]
    m, n = theta.shape[1], theta.shape[0]
    frame = wi.WeightingFrame(theta, mats["D"])
    H_I = np.array(OptimalHKind.seed_choices(n, m)[0])
    seed_rho = [float(wi.radii(wi.gains(H_I[None], theta, mats["D"]), mats["phi"], theta)[0])]
    Z, rho = wi.admissible_sample(frame, mats, limit, d["samples"], seed=1)
    fraction = float(np.mean(rho < 1.0)) if len(Z) else 0.0
    starts = []
    if np.linalg.cond(H_I @ theta) < wi.COND_MAX:
        starts.append(frame.coordinates(H_I, theta))
    if len(Z):
        rng = np.random.default_rng(0)
        order = np.argsort(rho)
        starts += [Z[i] for i in order[:3]]
        starts += [Z[i] for i in rng.choice(len(Z), min(d["random_starts"], len(Z)),
                                            replace=False)]
    res, failure = None, ""
    if not starts:
        failure = "no admissible weighting: every |G_W| within the gain limit is impossible"
    else:
        try:
            res = wi.minimise_weighting(frame, [mats], limit, starts, d["objective"],
                                        d["r_max"], horizon)
            res["G_W"] = wi.gains(res["H"][None], theta, mats["D"])[0]
        except RedesignError as exc:
            failure = str(exc)

    def verify():
        _, rho_v = wi.admissible_sample(frame, mats, limit, d["samples"], seed=2)
        return float(np.nanmin(rho_v)) if len(rho_v) else float("nan")

    return {"result": res, "failure": failure, "seed_rho": seed_rho, "fraction": fraction,
            "verify": verify, "infimum": None}


def _within(mats, h, limit):
    """G_W(h) is finite and within the gain limit (to the 1e-9 of float64 gains that a
    50-digit polish places exactly on it)."""
    from ..design.digital import gains_for_weightings

    G = gains_for_weightings(mats, (np.asarray(h) / np.linalg.norm(h))[None, :])[0]
    return bool(np.all(np.isfinite(G)) and np.abs(G).max() <= limit * (1 + 1e-9))


def _polish_radius(mats, L, res, limit, samples, exact, radii_of):
    """Best achieved spectral radius among IPOPT's answer, a sample, and a direct search.

    The epigraph optimum is a coalesced root that floating point splits, so the H
    IPOPT returns can achieve less than its bound promises; the smallest radius a
    weighting *achieves* is what is delivered: from the roots of L H, or where
    ``exact`` (the closed form, :func:`redesign.design.weighting.closed_form_infimum`)
    is None because float64 cannot resolve L, from the eigenvalues of phi - theta G_W
    (as ``radii_of``). Search sample: seed 1 (the verification uses seed 2). Where
    the gain limit excludes the closed-form optimum, a grid over the whole admissible
    set adds its best points (:mod:`redesign.design.weighting.search`). Nelder-Mead on
    the sphere polishes the best.
    """
    from ..analysis import search_kernel
    from ..design.digital import gains_for_weightings
    from ..design.weighting import sample_weightings

    theta = np.ascontiguousarray(mats["theta"][:, 0], float)
    n = L.shape[1]
    companion = search_kernel.companion_workspace(n)
    by_map = exact is not None
    mode = search_kernel.BY_MAP if by_map else search_kernel.PHI
    vectors = (theta, theta, theta)
    matrices = tuple(np.ascontiguousarray(a, float) for a in (mats["D"], mats["phi"], L))
    matrices += (companion,)

    def achieved(h):
        # the radius of radii_for_weightings (by_map) or weighting.inputs.radii of one h
        # plus the gain-excess penalty, compiled with the Nelder-Mead that calls it ~1e5
        # times per schedule (search_kernel.weighting_radius)
        return search_kernel.objective(mode, np.array(h, float).ravel(), vectors, matrices,
                                       float(limit))

    Hs, rho_s = sample_weightings(L, samples, seed=1, radii=radii_of)
    G_s = gains_for_weightings(mats, Hs)
    ok = np.all(np.abs(G_s) <= limit, axis=1) & np.isfinite(rho_s)
    groups = [[] if res is None else [res["H"][0]], []]
    if ok.any():
        order = np.argsort(np.where(ok, rho_s, np.inf))
        groups[1] = [Hs[i] for i in order[:4] if ok[i]]
    if not any(groups):
        return res
    # the closed-form (unlimited-gain) optimum is usually just outside the gain limit:
    # walk from each candidate towards it as far as the limit allows
    H_exact = None if exact is None else exact["H"][0]
    walks = []
    for start in (groups[0] + groups[1]) if H_exact is not None else []:
        lo, hi = 0.0, 1.0
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            trial = (1 - mid) * start + mid * H_exact
            if np.isfinite(achieved(trial)) and _within(mats, trial, limit):
                lo = mid
            else:
                hi = mid
        walks.append((1 - lo) * start + lo * H_exact)
    groups.append(walks)
    search = None
    if H_exact is None or not _within(mats, H_exact, limit):
        # the limit binds (or the closed form is unknown): search the whole admissible set
        from ..design.weighting.search import limited_weighting_candidates

        search = limited_weighting_candidates(
            mats, limit, None if H_exact is None else gains_for_weightings(mats, H_exact[None, :])[0])
        groups.append(list(search["H"][:3]))
    # narrow valleys: polish the best candidate of each kind (IPOPT, sample, walk)
    groups = [[c for c in g if _within(mats, c, limit)] for g in groups]
    if not any(groups):
        return res
    best = min((c for g in groups for c in g), key=achieved)
    # the two best kinds of start: polishing the others has never won (30 rows of the
    # LST schedule, 3 of the DC motor's), and each polish is ~1000 radius evaluations
    starts = sorted((min(g, key=achieved) for g in groups if g), key=achieved)[:2]
    for start in starts:
        x, fun, _, _ = search_kernel.nelder_mead(mode, vectors, matrices, float(limit),
                                                 np.array(start, float).ravel(), 1e-10, 1e-12,
                                                 500)
        if fun < achieved(best) and _within(mats, x, limit):
            best = x
    best = best / np.linalg.norm(best)
    value = float(radii_of(best[None, :])[0])
    if not np.isfinite(value) or not _within(mats, best, limit):
        return res  # the polish left the admissible set: keep IPOPT's answer
    infimum = None if exact is None else exact["radius"]
    return {"H": best[None, :], "value": value, "radius": value, "infimum": infimum,
            "bound": None if res is None else res["bound"],
            "grid_best": None if search is None else search["grid_best"],
            "solver_status": "ipopt + sample + Nelder-Mead" if res else "sample + Nelder-Mead"}


def _map(mats):
    from ..design.weighting import characteristic_map

    return characteristic_map(mats)
