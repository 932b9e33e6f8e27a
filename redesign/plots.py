"""PNG plots of results: z-plane loci with the unit circle, spectral-radius maps."""

import numpy as np


def _axes_z(ax, radius=None):
    t = np.linspace(0.0, 2.0 * np.pi, 400)
    ax.plot(np.cos(t), np.sin(t), "k-", lw=0.8, label="|z| = 1")
    if radius is not None:
        ax.plot(radius * np.cos(t), radius * np.sin(t), "k:", lw=0.8, label=f"|z| = {radius:.4g}")
    ax.axhline(0.0, color="0.8", lw=0.5)
    ax.axvline(0.0, color="0.8", lw=0.5)
    ax.set_aspect("equal")
    ax.set_xlabel("Re z")
    ax.set_ylabel("Im z")


def _locus_roots(model, params, variable, values):
    from .analysis.stability import polynomial_roots

    coeffs = model.characteristic_polynomial({**params, variable: values})
    return polynomial_roots(coeffs)


#: Symbols of the P66 parameters in figure titles.
SYMBOLS = {"tau_e": "τe", "delta_d": "Δd", "tau_th": "τth"}


def _configuration_title(model, config):
    """``τe = 0.075 s, Δd = 0.3 s, τth = 0.2 s``: the parameters that set a configuration."""
    spec = getattr(model, "PARAMETERS", {})
    parts = []
    for key, value in config["params"].items():
        if key in config.get("overrides", {}) or key in SYMBOLS:
            unit = getattr(spec.get(key), "unit", "")
            parts.append(f"{SYMBOLS.get(key, key)} = {value:g}"
                         + (f" {unit}" if unit and unit != "-" else ""))
    return ", ".join(parts)


def plot_lag_sweep(problem, result, ax_grid):
    """Root loci of each configuration over its exact stable interval (Figs. 1-3).

    Each panel is titled by its source and parameters; the markers (best value,
    probes) share one legend, placed by the caller, and the best value of each
    panel is in its title."""
    tab = result.tables["configurations"]
    cols = tab["columns"]
    variable = problem.design["variable"]
    configs = {c["label"]: c for c in problem.design["configurations"]}
    handles = None
    for ax, row in zip(ax_grid, tab["rows"]):
        rec = dict(zip(cols, row))
        config = configs[rec["label"]]
        params = config["params"]
        lo, hi = rec["stable_lower"], rec["stable_upper"]
        values = np.linspace(lo, hi, 600)
        roots = _locus_roots(problem.model, params, variable, values)
        _axes_z(ax)
        sc = None
        for i in range(roots.shape[1]):
            sc = ax.scatter(roots[:, i].real, roots[:, i].imag, c=values, s=2, cmap="viridis",
                            vmin=problem.design["range"][0], vmax=problem.design["range"][1])
        marks = [(rec["best"], "*", "C3", "best (smallest radius)")] + [
            (p, m, "k", f"{variable} = {p:.4g}") for p, m in zip(problem.design["probes"],
                                                                  "xo+sd")]
        for probe, marker, colour, label in marks:
            z = _locus_roots(problem.model, params, variable, np.array([probe]))[0]
            ax.plot(z.real, z.imag, marker, color=colour, ms=8, mfc="none", label=label)
        source = config.get("source", rec["label"]).split(":")[0]
        ax.set_title(f"{source}\n{_configuration_title(problem.model, config)}\n"
                     f"stable {lo:.3f} … {hi:.3f}, best {rec['best']:.4g}", fontsize=8)
        ax.set_xlim(-1.15, 1.15)
        ax.set_ylim(-1.15, 1.15)
        handles = ax.get_legend_handles_labels()
    return sc, handles


def plot_problem(problem, result, path):
    """Write the standard plot of ``result`` to ``path`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if problem.kind == "lag-sweep":
        n = len(result.tables["configurations"]["rows"])
        cols = min(n, 4)
        rows = -(-n // cols)
        fig, axes = plt.subplots(rows, cols, figsize=(3.9 * cols, 4.3 * rows), squeeze=False,
                                 sharex=True, sharey=True)
        sc, handles = plot_lag_sweep(problem, result, axes.ravel())
        for k, ax in enumerate(axes.ravel()):
            ax.tick_params(labelbottom=True)
            if k % cols:
                ax.set_ylabel("")
            if k + cols < n:  # a panel below carries the label
                ax.set_xlabel("")
        for ax in axes.ravel()[n:]:
            ax.axis("off")
        if handles:
            spare = axes.ravel()[n] if n < axes.size else None
            (spare or fig).legend(*handles, loc="center" if spare else "lower center",
                                  fontsize=8, frameon=False)
        if sc is not None:
            fig.colorbar(sc, ax=axes.ravel().tolist(), shrink=0.6,
                         label=f"{problem.design['variable']} (locus colour)")
        fig.suptitle(problem.title, fontsize=10)
    elif problem.kind in LST_KINDS:
        fig = _plot_lst(problem, result, plt)
    elif problem.kind in DIGITAL_KINDS:
        fig = DIGITAL_KINDS[problem.kind](problem, result, plt)
    elif problem.kind == "robust-spectral-radius":
        fig = _plot_robust(problem, result, plt)
    elif problem.kind == "robust-weighting":
        fig = _plot_robust_weighting(problem, result, plt)
    elif problem.kind in ("dynamic-controller", "output-feedback"):
        fig = _plot_dynamic(problem, result, plt)
    elif problem.kind == "limit-cycle" and "nonlinearity" in problem.design:
        from .plots_nonlinear import plot_nonlinear_loop

        fig = plot_nonlinear_loop(problem, result, plt)
    elif problem.kind in FRICTION_KINDS:
        from .plots_friction import FRICTION_PLOTS

        fig = FRICTION_PLOTS[problem.kind](problem, result, plt)
    else:
        fig = _plot_spectral(problem, result, plt)
    _save_atomic(fig, path)
    plt.close(fig)


FRICTION_KINDS = ("limit-cycle", "limit-cycle-discrete", "sampling-period", "friction-simulation")
LST_KINDS = ("lqr", "lqr-sweep", "inverse-lqr", "pole-placement", "region-placement")


def _gains_to_plot(problem, result):
    """(label, G) pairs shown in the step-response and pole panels."""
    laws = [(f"law {k}", np.array([v[0]])) for k, v in problem.model.CONTROL_LAWS.items()]
    if problem.kind == "lqr-sweep":
        return [(c["case"], np.atleast_2d(np.array(c["gains"]["G"], float)))
                for c in result.cases]
    if "G" in result.gains:
        G = np.atleast_2d(np.array(result.gains["G"], float))
        same = [name for name, L in laws if np.array_equal(L, G)]
        label = f"this design (= {same[0]})" if same else "this design"
        extra = []
        if problem.kind == "region-placement" and (result.certificate or {}).get("lmi_G"):
            label = "minimum-norm design"
            extra = [("LMI design (certificate)",
                      np.atleast_2d(np.array(result.certificate["lmi_G"], float)))]
        return [(label, G)] + extra + [(n, L) for n, L in laws if n not in same]
    return laws


def _plot_lst(problem, result, plt):
    from .analysis.response import step_response

    A, B = problem.model.state_space(problem.model_params)
    fig, (ax_s, ax_t) = plt.subplots(1, 2, figsize=(12, 4.8))
    pairs = _gains_to_plot(problem, result)
    if problem.kind == "inverse-lqr":
        w = np.logspace(-2, 6, 2000)
        for i, (label, G) in enumerate(pairs):
            L = np.array([(G @ np.linalg.solve(1j * x * np.eye(A.shape[0]) - A, B))[0, 0]
                          for x in w])
            ax_s.semilogx(w, np.abs(1 + L), f"C{i}-", label=label)
        ax_s.axhline(1.0, color="k", lw=0.8)
        ax_s.set_xlabel("omega, rad/s")
        ax_s.set_ylabel("|1 + G (jwI - A)^-1 B|")
        ax_s.set_title("Kalman's condition: optimal only if >= 1 everywhere", fontsize=9)
        ax_s.set_ylim(0, 3)
    else:
        for i, (label, G) in enumerate(pairs):
            p = np.linalg.eigvals(A - B @ G)
            p = p[np.abs(p) < 1e3]  # the -9700 gimbal pole of the LQR designs is off scale
            ax_s.plot(p.real, p.imag, "x", color=f"C{i % 10}", ms=8, label=label)
        if problem.kind == "region-placement":
            reg = problem.design["region"]
            t = np.linspace(-np.pi / 2, np.pi / 2, 200)
            ax_s.plot(-reg["radius"] * np.cos(t), reg["radius"] * np.sin(t), "k:", lw=0.8)
            ax_s.axvline(-reg["alpha"], color="k", lw=0.8, ls="--")
            th = np.arccos(reg["zeta"])
            r = np.array([0, reg["radius"]])
            ax_s.plot(-r * np.cos(th), r * np.sin(th), "k-.", lw=0.8)
            ax_s.plot(-r * np.cos(th), -r * np.sin(th), "k-.", lw=0.8)
            ax_s.set_xlim(-80, 2)
            ax_s.set_ylim(-60, 60)
        ax_s.axhline(0, color="0.8", lw=0.5)
        ax_s.axvline(0, color="0.8", lw=0.5)
        ax_s.set_xlabel("Re s")
        ax_s.set_ylabel("Im s")
        ax_s.set_title("closed-loop poles (|s| < 1000)", fontsize=9)
    ax_s.legend(fontsize=7)
    if result.closed_loop and result.closed_loop.get("domain") == "z":
        ax_t.text(0.5, 0.5, "discrete design: see the JSON result", ha="center")
    else:
        from .design.lqr_kind import first_output

        row, output = first_output(problem.model, problem.model_params, A.shape[0])
        for i, (label, G) in enumerate(pairs):
            Acl = A - B @ G
            if np.linalg.eigvals(Acl).real.max() >= 0:
                continue  # an unstable loop has no final value to scale by
            dc = float(row @ -np.linalg.solve(Acl, B[:, 0]))
            if not dc:
                continue
            t, y = step_response(A, B, G, 1.0 / dc, row, t_final=12.0)
            ax_t.plot(t, y, f"C{i % 10}-", label=label)
        ax_t.set_xlabel("time, s")
        ax_t.set_ylabel(f"{output} / its final value (step on the first input)")
        ax_t.set_title("linear closed-loop step response", fontsize=9)
        ax_t.legend(fontsize=7)
    fig.suptitle(f"{problem.name}: {result.status}", fontsize=10)
    fig.tight_layout()
    return fig


def _plot_spectral(problem, result, plt):
    from .design.spectral import spectral_radius_at

    variables, bounds = problem.design["variables"], problem.design["bounds"]
    params = {k: v for k, v in problem.model_params.items() if k not in variables}
    fig, (ax_map, ax_z) = plt.subplots(1, 2, figsize=(11, 4.8))
    x_opt = [result.gains[v] for v in variables]
    r_opt = result.objective["value"] if result.objective else None
    if len(variables) == 1:
        values = np.linspace(*bounds[0], 3001)
        rho = spectral_radius_at(problem.model, params, variables, values[:, None])
        ax_map.plot(values, rho, "C0-")
        ax_map.axhline(1.0, color="k", lw=0.8)
        ax_map.plot(x_opt[0], r_opt, "C3*", ms=10, label=f"optimum rho = {r_opt:.4f}")
        for lo, hi, *_ in result.tables.get("stable_interval", {}).get("rows", []):
            ax_map.axvspan(lo, hi, color="C2", alpha=0.1)
        ax_map.set_xlabel(f"{_symbol(variables[0])}{_unit(problem, variables[0], ',')}")
        ax_map.set_ylabel("spectral radius")
        ax_map.set_ylim(0, min(2.0, rho.max() * 1.05))
    else:
        a = np.linspace(*bounds[0], 301)
        b = np.linspace(*bounds[1], 201)
        A, B = np.meshgrid(a, b, indexing="ij")
        pts = np.stack([A.ravel(), B.ravel()] + [np.full(A.size, x) for x in x_opt[2:]], -1)
        rho = spectral_radius_at(problem.model, params, variables, pts).reshape(A.shape)
        mesh = ax_map.pcolormesh(A, B, np.minimum(rho, 1.5), shading="auto", cmap="viridis")
        ax_map.contour(A, B, rho, levels=[1.0], colors="w", linewidths=1.2)
        fig.colorbar(mesh, ax=ax_map, label="spectral radius (clipped at 1.5; white: 1)")
        ax_map.plot(x_opt[0], x_opt[1], "r*", ms=12, label=f"optimum rho = {r_opt:.4f}")
        ax_map.set_xlabel(f"{_symbol(variables[0])}{_unit(problem, variables[0], ',')}")
        ax_map.set_ylabel(f"{_symbol(variables[1])}{_unit(problem, variables[1], ',')}")
    ax_map.legend(fontsize=8)
    ax_map.set_title(problem.name, fontsize=10)
    poles = np.asarray(result.closed_loop["poles"], dtype=complex) if result.closed_loop else []
    _axes_z(ax_z, r_opt)
    ax_z.plot(np.real(poles), np.imag(poles), "C3x", ms=8, label="closed-loop poles")
    ax_z.legend(fontsize=8)
    ax_z.set_title(f"status {result.status}", fontsize=10)
    fig.tight_layout()
    return fig


#: Figure formats by file suffix.
FIGURE_FORMATS = ("png", "svg", "pdf")


def _save_atomic(fig, path):
    from .outputs import open_output

    fmt = figure_format(path)
    with open_output(path, binary=True) as handle:
        fig.savefig(handle, dpi=110, format=fmt)


def figure_format(path):
    """The figure format of ``path`` from its suffix (``.png``, ``.svg`` or ``.pdf``)."""
    from .errors import OutputPathError

    suffix = str(path).rsplit(".", 1)[-1].lower() if "." in str(path) else ""
    if suffix not in FIGURE_FORMATS:
        raise OutputPathError(f"-o {path}: the figure file must end in "
                              + ", ".join(f".{f}" for f in FIGURE_FORMATS))
    return suffix


def _table_dicts(result, name):
    """Rows of a result table as dicts (none if the table is absent)."""
    tab = result.tables.get(name, {"columns": [], "rows": []})
    return [dict(zip(tab["columns"], row)) for row in tab["rows"]]


def _gain_unit(problem, state_index=0):
    """``"V/rad"`` for a gain from a state to the first input, from the model's units."""
    model, params = problem.model, problem.model_params
    units = getattr(model, "UNITS", None) or {}
    states = list(getattr(model, "STATES", None) or getattr(model, "STATE_NAMES", ()) or ())
    inputs = list(getattr(model, "INPUT_NAMES", ()) or ())
    x_unit = units.get(states[state_index], "") if len(states) > state_index else ""
    u_unit = units.get(inputs[0], "") if inputs else ""
    if x_unit and u_unit:
        return f"{u_unit}/{x_unit}"
    return f"input per {x_unit}" if x_unit else ""


def _plot_digital_redesign(problem, result, plt):
    """z-plane roots versus T for each case (Figs. 4-1 ... 4-6) and the first gain versus T.

    One colour scale (T, log) for every panel; the axes extend to the roots up
    to |z| = 3 (beyond, the count is in the title); the gain axis is symlog so
    that a gain passing through a singular H theta stays on the plot.
    """
    from matplotlib.colors import LogNorm

    from .design.digital import digital_closed_loop, redesign_matrices, weighted_gains

    A, B = problem.model.state_space(problem.model_params)
    cases = [problem.design["main"]] + problem.design["cases"]
    cols = min(len(cases), 3)
    rows = -(-len(cases) // cols)
    fig, axes = plt.subplots(rows, cols + 1, figsize=(4.2 * (cols + 1), 4 * rows), squeeze=False)
    T_all = [T for case in cases for T in case["T"]]
    norm = LogNorm(vmin=min(T_all), vmax=max(T_all) if max(T_all) > min(T_all)
                   else min(T_all) * 10)
    loci = []
    for case in cases:
        pts = []
        for T in np.geomspace(min(case["T"]), max(case["T"]), 120):
            try:
                mats = redesign_matrices(A, B, np.atleast_2d(np.array(case["G0"], float)), T)
                G, _ = weighted_gains(mats, np.atleast_2d(np.array(case["H"], float)),
                                      case["E0"])
            except Exception:  # singular H theta at this T: no point
                continue
            pts += [(z, T) for z in digital_closed_loop(mats, G)[1]]
        loci.append((np.array([p[0] for p in pts]), np.array([p[1] for p in pts])))
    # one scale for every panel: the unit circle and every root up to |z| = 3
    inside = [np.abs(z[np.abs(z) <= 3.0]) for z, _ in loci if len(z)]
    reach = max([1.2] + [1.05 * float(r.max()) for r in inside if r.size])
    sc = None
    for k, (ax, case, (z, T)) in enumerate(zip(axes[:, :cols].ravel(), cases, loci)):
        _axes_z(ax)
        if k % cols:
            ax.set_ylabel("")
        off = 0
        if len(z):
            shown = np.abs(z) <= 3.0
            off = int((~shown).sum())
            sc = ax.scatter(z[shown].real, z[shown].imag, c=T[shown], s=4, cmap="viridis",
                            norm=norm)
        ax.set_xlim(-reach, reach)
        ax.set_ylim(-reach, reach)
        H = np.round(np.array(case["H"], float), 4).tolist()
        ax.set_title(f"{case['label']}: law {case['law']}, H = {H}"
                     + (f"\n({off} roots beyond |z| = 3 not shown)" if off else ""), fontsize=8)
    if sc is not None:
        fig.colorbar(sc, ax=axes[:, :cols].ravel().tolist(), shrink=0.6,
                     label="sampling period T, s")
    ax = axes[0, cols]
    first = next((c for c in result.tables["redesign"]["columns"] if c.startswith("G_W")), None)
    by_case = {}
    for row in _table_dicts(result, "redesign"):
        if row["status"] == "ok" and first:
            by_case.setdefault(row["case"], []).append((row["T"], row[first]))
    values = []
    for name, data in by_case.items():
        data.sort()
        ax.plot([d[0] for d in data], [d[1] for d in data], "o-", ms=3, label=name)
        values += [abs(d[1]) for d in data if d[1]]
    ax.set_xscale("log")
    if values:
        ax.set_yscale("symlog", linthresh=max(float(np.median(values)) * 0.1, 1e-12))
    unit = _gain_unit(problem)
    ax.set_xlabel("T, s")
    ax.set_ylabel(f"{first}" + (f", {unit}" if unit else ""))
    ax.legend(fontsize=7)
    ax.set_title("redesigned gain on the first state (symlog)", fontsize=9)
    for extra in axes[1:, cols]:
        extra.axis("off")
    for extra in axes[:, :cols].ravel()[len(cases):]:
        extra.axis("off")
    fig.suptitle(problem.title, fontsize=10)
    return fig


def _plot_h_bounds(problem, result, plt):
    """Fig. 5-1 (stable region, weighting line, stable segment) and Fig. 5-2 (H directions)."""
    from .design.digital import admissible_ratios, redesign_matrices

    A, B = problem.model.state_space(problem.model_params)
    d = problem.design
    mats = redesign_matrices(A, B, np.array([d["G0"]]), d["T"])
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.8))
    g1 = np.linspace(-0.5, 3.0, 400)
    g2 = np.linspace(-0.5, 3.0, 400)
    G1, G2 = np.meshgrid(g1, g2)
    M = mats["phi"][None, None] - mats["theta"][None, None] * np.stack([G1, G2], -1)[..., None, :]
    rho = np.abs(np.linalg.eigvals(M)).max(-1)
    ax1.contourf(G1, G2, rho < 1, levels=[0.5, 1.5], colors=["C2"], alpha=0.25)
    line = result.certificate["line"]
    ax1.plot(g1, line["slope"] * g1 + line["intercept"], "k-", lw=0.8, label="|theta G - D| = 0")
    seg = np.array(result.gains["segment"])
    ax1.plot(seg[:, 0], seg[:, 1], "C3-", lw=3, label="stable segment")
    ax1.plot(seg[:, 0], seg[:, 1], "C3o")
    ax1.set_xlim(-0.5, 3)
    ax1.set_ylim(-0.5, 3)
    ax1.set_xlabel("G1(T)")
    ax1.set_ylabel("G2(T)")
    ax1.set_title("Fig. 5-1: stable region (green) and the weighting line", fontsize=9)
    ax1.legend(fontsize=8)
    res = admissible_ratios(mats)
    p, r = res["samples"]
    ax2.plot(np.degrees(p), np.minimum(r, 3), "C0-")
    ax2.axhline(1.0, color="k", lw=0.8)
    for b in res["boundaries"]:
        ax2.axvline(np.degrees(b["angle"]), color="C3", ls="--",
                    label=f"h1/h2 = {b['h1_over_h2']:.4f}")
    ax2.set_xlabel("direction of H = [cos p, sin p], degrees")
    ax2.set_ylabel("spectral radius (clipped at 3)")
    ax2.set_title("Fig. 5-2: which weightings H stabilise", fontsize=9)
    ax2.legend(fontsize=8)
    fig.tight_layout()
    return fig


def _plot_optimal_h(problem, result, plt):
    """Optimal spectral radius versus T against the seed's fixed H, the gain schedule,
    and one 2-D slice of the admissible weightings (phi - theta G_W(H) Schur stable)."""
    from .design.digital import redesign_matrices
    from .design.weighting import characteristic_map, radii_for_weightings

    rows = [r for r in _table_dicts(result, "schedule") if r["status"] == "optimal"]
    seed = next(c for c in result.tables["schedule"]["columns"] if c.startswith("rho_H_"))
    seed_label = "[" + " ".join(seed[len("rho_H_"):]) + "]"
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.6))
    laws = sorted({r["law"] for r in rows})
    for k, law in enumerate(laws):
        rl = [r for r in rows if r["law"] == law]
        T = [r["T"] for r in rl]
        axes[0].loglog(T, [max(r["rho"], 1e-6) for r in rl], f"C{k}o-", ms=4,
                       label=f"law {law}: optimised H")
        axes[0].loglog(T, [max(r[seed], 1e-6) for r in rl], f"C{k}s:", ms=3,
                       label=f"law {law}: H = {seed_label}")
        axes[1].semilogx(T, [r["G_W1"] for r in rl], f"C{k}o-", ms=4, label=f"law {law}: G_W1")
    axes[0].axhline(1.0, color="k", lw=0.8)
    axes[0].set_xlabel("T, s")
    axes[0].set_ylabel("spectral radius of phi - theta G_W")
    axes[0].legend(fontsize=7)
    axes[0].set_title(f"optimised weighting vs the fixed H = {seed_label}", fontsize=9)
    names = list(getattr(problem.model, "STATE_NAMES", None) or
                 problem.model_params.get("states", []) or [])
    units = getattr(problem.model, "UNITS", None) or problem.model_params.get("units", {}) or {}
    first = names[0] if names else "x1"
    inputs = problem.model_params.get("inputs") or ["u"]
    u_unit, x_unit = units.get(inputs[0], ""), units.get(first, "")
    axes[1].set_xlabel("T, s")
    axes[1].set_ylabel(f"G_W1, {u_unit}/{x_unit}" if u_unit and x_unit else "G_W1")
    axes[1].legend(fontsize=7)
    axes[1].set_title("recommended gain schedules (first state's gain)", fontsize=9)
    A, B = problem.model.state_space(problem.model_params)
    n = A.shape[0]
    G0, _, law = problem.design["laws"][0]
    T = 0.1 if 0.1 in problem.design["T"] else problem.design["T"][0]
    L = characteristic_map(redesign_matrices(A, B, np.array([G0]), T))
    h = np.linspace(-1, 1, 301)
    H1, H2 = np.meshgrid(h, h)
    Hs = np.zeros((H1.size, n))
    Hs[:, 0] = 1.0
    Hs[:, 1], Hs[:, 2 % n] = H1.ravel(), H2.ravel()
    stable = (radii_for_weightings(L, Hs) < 1.0).reshape(H1.shape)
    axes[2].contourf(H1, H2, stable, levels=[0.5, 1.5], cmap="Greens", alpha=0.45)
    axes[2].set_xlabel("h2 (h1 = 1)")
    axes[2].set_ylabel("h3" if n >= 3 else "h2")
    rest = ", ".join(f"h{j} = 0" for j in range(4, n + 1))
    axes[2].set_title(f"stable weightings (green), law {law}, T = {T:g} s"
                      + (f"; {rest}" if rest else ""), fontsize=8)
    fig.suptitle(problem.title, fontsize=10)
    fig.tight_layout()
    return fig


DIGITAL_KINDS = {"digital-redesign": _plot_digital_redesign, "h-bounds": _plot_h_bounds,
                 "optimal-h": _plot_optimal_h}


def _plot_dynamic(problem, result, plt):
    """Step responses of state and output feedback (Fig. 6-3) and the three pole sets."""
    import numpy as np

    from .design.dynamic_kinds import comparison

    times, y_sf, y_of, dt = comparison(problem, result)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    draw = axes[0].step if dt is not None else axes[0].plot
    kwargs = {"where": "post"} if dt is not None else {}
    draw(times, y_sf, label="state feedback u = r - Gx", lw=2, **kwargs)
    draw(times, y_of, "--", label="output feedback u = r - H y", lw=1.5, **kwargs)
    axes[0].set_xlabel("t (s)")
    axes[0].set_ylabel(f"{problem.design['outputs'][0]} (unit step in r)")
    mismatch = result.closed_loop["step_mismatch"]
    axes[0].set_title(f"step responses (relative L2 mismatch {mismatch:.3g})", fontsize=9)
    axes[0].legend(fontsize=8)
    axes[0].grid(alpha=0.3)
    ax = axes[1]
    for key, marker, label in (("state_feedback_poles", "o", "state feedback"),
                               ("truncated_series_poles", "+", "truncated series"),
                               ("poles", "x", "with realised H")):
        p = np.asarray(result.closed_loop[key], complex)
        ax.plot(p.real, p.imag, marker, ms=9 if marker != "o" else 10,
                mfc="none", label=label)
    if dt is not None:
        _axes_z(ax)
    else:
        ax.axvline(0, color="k", lw=0.5)
        ax.set_xscale("symlog", linthresh=10)
    ax.set_xlabel("Re")
    ax.set_ylabel("Im")
    ax.set_title("closed-loop poles", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.suptitle(problem.title, fontsize=10)
    fig.tight_layout()
    return fig


def _symbol(name):
    """The symbol of a P66 parameter in figures (τe, Δd, τth), else the name."""
    return SYMBOLS.get(name, name)


def _unit(problem, name, sep=""):
    """`` s`` (or ``, s`` with ``sep=","``) for a model parameter with a unit."""
    spec = getattr(problem.model, "PARAMETERS", {}).get(name)
    unit = getattr(spec, "unit", "") if spec is not None else ""
    return f"{sep} {unit}" if unit and unit != "-" else ""


def _plot_robust(problem, result, plt):
    """Heat maps of the spectral radius over the uncertainty box, one per compared design."""
    import numpy as np

    from .design.robust import worst_case

    d = problem.design
    uncertain, box = list(d["uncertainty"]), list(d["uncertainty"].values())
    if len(box) != 2:
        raise ValueError("the heat map needs exactly two uncertain parameters")
    tab = result.tables["comparison"]
    col = {c: i for i, c in enumerate(tab["columns"])}
    rows = tab["rows"]
    cols = 2
    nrows = -(-len(rows) // cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(10, 4.3 * nrows), squeeze=False)
    levels = np.linspace(0.0, 1.4, 15)
    for ax in axes.ravel()[len(rows):]:
        ax.axis("off")
    for ax, row in zip(axes.ravel(), rows):
        x = {v: row[col[v]] for v in d["variables"]}
        _, _, radii = worst_case(problem.model, problem.model_params, x, uncertain, box, 61)
        extent = [box[0][0], box[0][1], box[1][0], box[1][1]]
        im = ax.imshow(radii.T, origin="lower", extent=extent, aspect="auto",
                       vmin=levels[0], vmax=levels[-1], cmap="viridis")
        cs = ax.contour(np.linspace(*box[0], 61), np.linspace(*box[1], 61), radii.T,
                        levels=[1.0], colors="red", linewidths=1.5)
        ax.clabel(cs, fmt="rho = 1", fontsize=7)
        ax.plot(row[col[f"worst_{uncertain[0]}"]], row[col[f"worst_{uncertain[1]}"]], "w*",
                ms=14, mec="k", clip_on=False, zorder=5)
        # a margin around the box so that a worst case on its corner is seen whole
        for setter, (lo, hi) in ((ax.set_xlim, box[0]), (ax.set_ylim, box[1])):
            pad = 0.04 * (hi - lo)
            setter(lo - pad, hi + pad)
        ax.set_title(f"{row[0]}\n" + ", ".join(f"{_symbol(v)} = {x[v]:.4g}{_unit(problem, v)}"
                                               for v in x)
                     + f"\nworst ρ = {row[col['rho_worst']]:.4f}", fontsize=8)
        ax.set_xlabel(f"{_symbol(uncertain[0])}{_unit(problem, uncertain[0], ',')}")
        ax.set_ylabel(f"{_symbol(uncertain[1])}{_unit(problem, uncertain[1], ',')}")
    fig.suptitle("P66 spectral radius over the uncertain engine and delay "
                 "(coloured: the uncertainty box; star: worst case; red: ρ = 1)", fontsize=10)
    fig.tight_layout(rect=(0, 0, 0.9, 0.96))
    fig.colorbar(im, ax=axes.ravel().tolist(), shrink=0.8, label="spectral radius")
    return fig


def _plot_robust_weighting(problem, result, plt):
    """Spectral radius versus T for each weighting: nominal plant and worst parameter corner."""
    import itertools

    import numpy as np

    from .design import robust_weighting as rw

    d = problem.design
    G0 = np.array([d["G0"]], float)
    names = list(d["uncertainty"])
    cap = d["gain_limit"] * float(np.abs(G0).max())
    Ts = np.geomspace(*d["T_range"], 120)
    corners = list(itertools.product(*d["uncertainty"].values()))
    tab = result.tables["comparison"]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for row in tab["rows"]:
        H = np.array(row[1:5], float)
        nominal = [problem.model_params[k] for k in names]
        rho_nom = rw.scenario_radius(problem.model, problem.model_params, G0, names, H, cap)(
            np.array([[T, *nominal] for T in Ts]))
        worst = np.max([rw.scenario_radius(problem.model, problem.model_params, G0, names, H,
                                           cap)(np.array([[T, *c] for T in Ts]))
                        for c in corners], axis=0)
        line, = axes[0].semilogx(Ts, rho_nom, label=row[0])
        axes[1].semilogx(Ts, worst, color=line.get_color(), label=f"{row[0]}: {row[5]:.5f}")
    for ax, title in zip(axes, ("nominal J_V, K_I", "worst parameter corner")):
        ax.set_xlabel("T (s)")
        ax.set_ylabel("spectral radius of phi - theta G_W")
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    fig.suptitle(problem.title, fontsize=9)
    fig.tight_layout()
    return fig

