"""Figures of the P66 kinds: root loci versus Lag/TAUROD, spectral-radius maps, robust maps."""

import numpy as np

from .common import SYMBOLS, axes_z, locus_roots, parameter_unit, symbol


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
        roots = locus_roots(problem.model, params, variable, values)
        axes_z(ax)
        sc = None
        for i in range(roots.shape[1]):
            sc = ax.scatter(roots[:, i].real, roots[:, i].imag, c=values, s=2, cmap="viridis",
                            vmin=problem.design["range"][0], vmax=problem.design["range"][1])
        marks = [(rec["best"], "*", "C3", "best (smallest radius)")] + [
            (p, m, "k", f"{variable} = {p:.4g}") for p, m in zip(problem.design["probes"],
                                                                  "xo+sd")]
        for probe, marker, colour, label in marks:
            z = locus_roots(problem.model, params, variable, np.array([probe]))[0]
            ax.plot(z.real, z.imag, marker, color=colour, ms=8, mfc="none", label=label)
        source = config.get("source", rec["label"]).split(":")[0]
        ax.set_title(f"{source}\n{_configuration_title(problem.model, config)}\n"
                     f"stable {lo:.3f} … {hi:.3f}, best {rec['best']:.4g}", fontsize=8)
        ax.set_xlim(-1.15, 1.15)
        ax.set_ylim(-1.15, 1.15)
        handles = ax.get_legend_handles_labels()
    return sc, handles


def plot_spectral(problem, result, plt):
    from ..design.spectral import spectral_radius_at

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
        ax_map.set_xlabel(f"{symbol(variables[0])}{parameter_unit(problem, variables[0], ',')}")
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
        ax_map.set_xlabel(f"{symbol(variables[0])}{parameter_unit(problem, variables[0], ',')}")
        ax_map.set_ylabel(f"{symbol(variables[1])}{parameter_unit(problem, variables[1], ',')}")
    ax_map.legend(fontsize=8)
    ax_map.set_title(problem.name, fontsize=10)
    poles = np.asarray(result.closed_loop["poles"], dtype=complex) if result.closed_loop else []
    axes_z(ax_z, r_opt)
    ax_z.plot(np.real(poles), np.imag(poles), "C3x", ms=8, label="closed-loop poles")
    ax_z.legend(fontsize=8)
    ax_z.set_title(f"status {result.status}", fontsize=10)
    fig.tight_layout()
    return fig


def plot_robust(problem, result, plt):
    """Heat maps of the spectral radius over the uncertainty box, one per compared design."""
    from ..design.robust import worst_case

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
        ax.set_title(f"{row[0]}\n" + ", ".join(f"{symbol(v)} = {x[v]:.4g}{parameter_unit(problem, v)}"
                                               for v in x)
                     + f"\nworst ρ = {row[col['rho_worst']]:.4f}", fontsize=8)
        ax.set_xlabel(f"{symbol(uncertain[0])}{parameter_unit(problem, uncertain[0], ',')}")
        ax.set_ylabel(f"{symbol(uncertain[1])}{parameter_unit(problem, uncertain[1], ',')}")
    fig.suptitle("P66 spectral radius over the uncertain engine and delay "
                 "(coloured: the uncertainty box; star: worst case; red: ρ = 1)", fontsize=10)
    fig.tight_layout(rect=(0, 0, 0.9, 0.96))
    fig.colorbar(im, ax=axes.ravel().tolist(), shrink=0.8, label="spectral radius")
    return fig
