"""Figures of the digital-redesign kinds: z-plane roots versus T, gain schedules, H regions."""

import numpy as np

from .common import axes_z, gain_unit, table_dicts


def plot_digital_redesign(problem, result, plt):
    """z-plane roots versus T for each case (Figs. 4-1 ... 4-6) and the first gain versus T.

    One colour scale (T, log) for every panel; the axes extend to the roots up
    to |z| = 3 (beyond, the count is in the title); the gain axis is symlog so
    that a gain passing through a singular H theta stays on the plot.
    """
    from matplotlib.colors import LogNorm

    from ..design.digital import digital_closed_loop, redesign_matrices, weighted_gains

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
        axes_z(ax)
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
    for row in table_dicts(result, "redesign"):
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
    unit = gain_unit(problem)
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


def plot_h_bounds(problem, result, plt):
    """Fig. 5-1 (stable region, weighting line, stable segment) and Fig. 5-2 (H directions)."""
    from ..design.digital import admissible_ratios, redesign_matrices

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


def plot_optimal_h(problem, result, plt):
    """Optimal spectral radius versus T against the seed's fixed H, the gain schedule,
    and one 2-D slice of the admissible weightings (phi - theta G_W(H) Schur stable)."""
    from ..design.digital import redesign_matrices
    from ..design.weighting import characteristic_map, radii_for_weightings

    A, B = problem.model.state_space(problem.model_params)
    if B.shape[1] > 1:
        return plot_optimal_h_inputs(problem, result, plt, A, B)
    rows = [r for r in table_dicts(result, "schedule") if r["status"] == "optimal"]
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


def plot_optimal_h_inputs(problem, result, plt, A, B):
    """Several inputs, first sampling period: the z-plane roots of the optimum, of
    H = [I 0] and of the continuous loop sampled; the response from the first
    state's unit initial condition against the continuous loop's at the samples;
    and the spectral radii of uniformly sampled admissible weightings."""
    from scipy.linalg import expm

    from ..design.weighting import inputs as wi
    from ..design.digital import redesign_matrices

    case = result.cases[0]
    T, G_W = case["T"], np.array(case["gains"]["G_W"])
    G0 = np.atleast_2d(problem.design["laws"][0][0])
    n, m = B.shape
    mats = redesign_matrices(A, B, G0, T)
    G_I = wi.gains(np.eye(m, n)[None], mats["theta"], mats["D"])[0]
    loops = {"optimised H": G_W, "H = [I 0]": G_I}
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.6))
    circle = np.exp(1j * np.linspace(0, 2 * np.pi, 400))
    axes[0].plot(circle.real, circle.imag, "k-", lw=0.6)
    for k, (label, G) in enumerate(loops.items()):
        z = np.linalg.eigvals(mats["phi"] - mats["theta"] @ G)
        axes[0].plot(z.real, z.imag, f"C{k}x" if k else "C0o", ms=7, label=label)
    zc = np.exp(np.linalg.eigvals(A - B @ G0) * T)
    axes[0].plot(zc.real, zc.imag, "C2+", ms=9, label="continuous loop, e^{sT}")
    axes[0].set_aspect("equal")
    axes[0].set_xlabel("Re z")
    axes[0].set_ylabel("Im z")
    axes[0].legend(fontsize=7, loc="lower left")
    axes[0].set_title(f"closed-loop roots, T = {T:g} s", fontsize=9)
    steps = int(min(200, max(10, np.ceil(5.0 / T))))
    x0 = np.eye(n)[0]
    t = np.arange(steps + 1) * T
    names = list(problem.model_params.get("states") or [f"x{j + 1}" for j in range(n)])
    fine = np.linspace(0, t[-1], 400)
    cont = np.array([expm((A - B @ G0) * tk) @ x0 for tk in fine])
    axes[1].plot(fine, cont[:, 0], "C2-", lw=1, label=f"continuous {names[0]}")
    for k, (label, G) in enumerate(loops.items()):
        M, x, xs = mats["phi"] - mats["theta"] @ G, x0, [x0]
        for _ in range(steps):
            x = M @ x
            xs.append(x)
        axes[1].plot(t, np.array(xs)[:, 0], f"C{k}.", ms=4, label=f"{label}: {names[0]}(kT)")
    axes[1].set_xlabel("t, s")
    axes[1].set_ylabel(names[0])
    axes[1].legend(fontsize=7)
    axes[1].set_title(f"response from {names[0]}(0) = 1", fontsize=9)
    limit = problem.design["gain_limit"] * float(np.abs(G0).max())
    frame = wi.WeightingFrame(mats["theta"], mats["D"])
    _, rho = wi.admissible_sample(frame, mats, limit, 5000, seed=2)
    axes[2].hist(np.minimum(rho, 1.5), bins=60, color="C7", alpha=0.7, log=True)
    for k, (label, G) in enumerate(loops.items()):
        r = float(np.abs(np.linalg.eigvals(mats["phi"] - mats["theta"] @ G)).max())
        axes[2].axvline(r, color=f"C{k}", label=f"{label}: {r:.4g}")
    axes[2].axvline(1.0, color="k", lw=0.8)
    axes[2].set_xlabel("spectral radius (clipped at 1.5)")
    axes[2].set_ylabel("admissible weightings (uniform sample)")
    axes[2].legend(fontsize=7)
    axes[2].set_title(f"every |G_W| <= {limit:.4g}", fontsize=9)
    fig.suptitle(problem.title, fontsize=10)
    fig.tight_layout()
    return fig


DIGITAL_KINDS = {"digital-redesign": plot_digital_redesign, "h-bounds": plot_h_bounds,
                 "optimal-h": plot_optimal_h}


def plot_robust_weighting(problem, result, plt):
    """Spectral radius versus T for each weighting: nominal plant and worst parameter corner."""
    import itertools

    from ..design.weighting import robust as rw

    d = problem.design
    G0 = np.atleast_2d(np.array(d["G0"], float))
    names = list(d["uncertainty"])
    cap = d["gain_limit"] * float(np.abs(G0).max())
    Ts = np.geomspace(*d["T_range"], 120)
    corners = list(itertools.product(*d["uncertainty"].values()))
    tab = result.tables["comparison"]
    n = G0.size  # entries of H: one row per input
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for row in tab["rows"]:
        H = np.array(row[1:1 + n], float).reshape(G0.shape if G0.shape[0] > 1 else (-1,))
        nominal = [problem.model_params[k] for k in names]
        rho_nom = rw.scenario_radius(problem.model, problem.model_params, G0, names, H, cap)(
            np.array([[T, *nominal] for T in Ts]))
        worst = np.max([rw.scenario_radius(problem.model, problem.model_params, G0, names, H,
                                           cap)(np.array([[T, *c] for T in Ts]))
                        for c in corners], axis=0)
        line, = axes[0].semilogx(Ts, rho_nom, label=row[0])
        axes[1].semilogx(Ts, worst, color=line.get_color(),
                         label=f"{row[0]}: {row[1 + n]:.5f}")
    nominal_title = "nominal " + ", ".join(names)
    for ax, title in zip(axes, (nominal_title, "worst parameter corner")):
        ax.set_xlabel("T (s)")
        ax.set_ylabel("spectral radius of phi - theta G_W")
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    fig.suptitle(problem.title, fontsize=9)
    fig.tight_layout()
    return fig
