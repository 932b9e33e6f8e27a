"""Plots of the friction-loop kinds: limit cycles, discrete solutions, sampling period, responses."""

import numpy as np

from .common import table_dicts


def plot_limit_cycle(problem, result, plt):
    """Fig. 7-3 (Newton's domains of attraction), G and -1/N, and the simulated theta_G."""
    from ..analysis import describing, harmonic
    from ..models.lst import limit_cycle as lc

    d, params = problem.design, problem.model_params
    balance = lc.continuous_balance(params, d["G"], d["gamma"])
    sols = table_dicts(result, "solutions")
    fig, axes = plt.subplots(1, 3, figsize=(16, 5))
    ax = axes[0]
    w = np.linspace(0.5, 10.0, 70)
    a = np.geomspace(1e-8, 1e-4, 70)
    W, A = np.meshgrid(w, a)
    roots = harmonic.newton(balance, np.stack([W.ravel(), A.ravel()], -1))
    label = np.full(len(roots), -1.0)
    for k, r in enumerate(roots):
        for i, s in enumerate(sols):
            if r.converged and abs(r.x / s["omega"] - 1) < 1e-6 and \
                    abs(r.amplitude / s["amplitude"] - 1) < 1e-6:
                label[k] = i
    from matplotlib.colors import ListedColormap

    cmap = ListedColormap(["0.85"] + [f"C{i}" for i in range(max(len(sols), 1))])
    ax.pcolormesh(W, A, label.reshape(W.shape), cmap=cmap, vmin=-1.5, vmax=len(sols) - 0.5,
                  shading="nearest")
    for i, s in enumerate(sols):
        ax.plot(s["omega"], s["amplitude"], "k*" if s["stable"] else "kx", ms=12,
                label=f"solution {i}: {'stable' if s['stable'] else 'unstable'}")
    for start in d["starts"]:
        ax.plot(*start, "wo", ms=4, mec="k")
    ax.set_yscale("log")
    ax.set_xlabel("start omega0, rad/s")
    ax.set_ylabel("start A0, rad")
    ax.set_title("Newton's domains of attraction (grey: no convergence)", fontsize=9)
    ax.legend(fontsize=7)

    ax = axes[1]
    ws = np.geomspace(0.3, 30.0, 800)
    g = balance.G(ws)
    amps = np.geomspace(1e-9, 1e-3, 800)
    inv = -1.0 / describing.dahl(amps, d["gamma"], params["t_gfo"])
    ax.plot(g.real, g.imag, label="G(j omega)")
    ax.plot(inv.real, inv.imag, label="-1/N(A)")
    for i, s in enumerate(sols):
        gs = balance.G(np.array([s["omega"]]))[0]
        ax.plot(gs.real, gs.imag, "k*" if s["stable"] else "kx", ms=10)
    ax.set_xscale("symlog", linthresh=1e-6)
    ax.set_yscale("symlog", linthresh=1e-6)
    ax.set_xlabel("Re, rad/(ft lb)")
    ax.set_ylabel("Im, rad/(ft lb)")
    ax.set_title("G and -1/N intersect at the solutions", fontsize=9)
    ax.legend(fontsize=7)

    ax = axes[2]
    if d["simulate"]:
        from ..models.lst import friction_sim

        from ..models.lst.limit_cycle import simulation_length

        t_end = simulation_length(params, d["G"], d["gamma"], d["simulate"]["t_end"])
        for theta_v0 in d["simulate"]["theta_v0"]:
            sim = friction_sim.simulate(params, d["G"], d["gamma"], t_end=t_end,
                                        theta_v0=theta_v0, points=max(4001, int(200 * t_end)))
            ax.plot(sim.t, sim.signals["theta_g"], lw=0.8, label=f"theta_V(0) = {theta_v0:g}")
        for s in sols:
            ax.axhline(s["amplitude"], color="k", ls="-" if s["stable"] else ":", lw=0.8)
            ax.axhline(-s["amplitude"], color="k", ls="-" if s["stable"] else ":", lw=0.8)
        # symlog: a run from 1e-10 rad stays visible next to a 1e-5 rad cycle
        ax.set_yscale("symlog", linthresh=1e-2 * min(d["simulate"]["theta_v0"]))
        ax.legend(fontsize=7)
    ax.set_xlabel("t, s")
    ax.set_ylabel("θ_G, rad (symlog)")
    ax.set_title("simulation; lines: DF amplitudes (solid stable, dotted unstable)", fontsize=9)
    fig.suptitle(f"{problem.title}, gamma = {d['gamma']:g}", fontsize=10)
    fig.tight_layout()
    return fig


def plot_limit_cycle_discrete(problem, result, plt):
    """Figs. 7-12 and 7-13: amplitude and frequency 2 pi/(nT) of the solutions versus T."""
    fig, axes = plt.subplots(2, 2, figsize=(13, 9))
    phi_rows, n_rows = table_dicts(result, "curve_phi"), table_dicts(result, "curve_n")
    for col, rows, title in ((0, phi_rows, "Fig. 7-12: n = 3 ... 10, phi over its range"),
                             (1, n_rows, "Fig. 7-13: n = 10 ... 100, phi = 0")):
        orders = sorted({r["n"] for r in rows})
        if col == 1 and rows:
            for ax, key in ((axes[0, 1], "amplitude"), (axes[1, 1], "frequency_rad_s")):
                sc = ax.scatter([r["T"] for r in rows], [r[key] for r in rows],
                                c=[r["n"] for r in rows], s=8, cmap="viridis")
            fig.colorbar(sc, ax=axes[:, 1].tolist(), label="n")
            orders = []
        for k, n in enumerate(orders):
            pts = sorted((r["T"], r["amplitude"], r["frequency_rad_s"]) for r in rows
                         if r["n"] == n)
            T, A, f = (np.array(v) for v in zip(*pts))
            style = dict(ms=4, color=f"C{k % 10}", label=f"n = {n}")
            axes[0, col].plot(T, A, "o", **style)
            axes[1, col].plot(T, f, "o", **style)
        for ax in axes[:, col]:
            ax.set_xscale("log")
            ax.set_xlabel("sampling period T, s")
        axes[0, col].set_yscale("log")
        axes[0, col].set_ylabel("amplitude A of theta_G, rad")
        axes[1, col].set_ylabel("frequency 2 pi/(nT), rad/s")
        axes[1, col].set_yscale("log")
        axes[0, col].set_title(title, fontsize=9)
        if rows and col == 0:
            axes[0, col].legend(fontsize=6, ncol=2)
    d = problem.design
    fig.suptitle(f"{problem.title}, gamma = {d['gamma']:g}", fontsize=10)
    return fig


def plot_sampling_period(problem, result, plt):
    """Small-amplitude radius versus T with T_max, and the simulations either side."""
    from ..models.lst import friction_sim

    d, params = problem.design, problem.model_params
    fig, axes = plt.subplots(1, 2, figsize=(14, 5))
    ax = axes[0]
    lin = table_dicts(result, "linearised")
    ax.plot([r["T"] for r in lin], [r["sector_radius"] for r in lin],
            label=f"worst spring k in [0, gamma T0^2], {d['samplers']} sampler(s)")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_yscale("log")
    t_max = result.gains.get("T_max")
    if t_max:
        ax.axvline(t_max, color="C3", ls="--", label=f"T_max = {t_max:.4g} s")
    for r in table_dicts(result, "df_solutions"):
        ax.axvline(r["T_min"], color="0.6", lw=0.5)
    ax.set_xscale("log")
    ax.set_xlabel("T, s")
    ax.set_ylabel("spectral radius (conserved momentum mode removed)")
    ax.set_title("grey: smallest T of DF solutions per n", fontsize=9)
    ax.legend(fontsize=8)
    ax = axes[1]
    for r in table_dicts(result, "simulation"):
        sim = friction_sim.simulate(params, d["G"], d["gamma"], samplers=r["samplers"],
                                    T=r["T"], t_end=d["simulate"]["t_end"],
                                    theta_v0=d["simulate"]["theta_v0"])
        ax.plot(sim.t, np.abs(sim.signals["theta_v"]) + 1e-30, lw=0.7,
                label=f"T = {r['T']:.4g} s, {r['samplers']} sampler(s)")
    ax.set_yscale("log")
    ax.set_ylim(1e-20, 1e-6)
    ax.set_xlabel("t, s")
    ax.set_ylabel("|theta_V|, rad")
    ax.set_title("nonlinear loop from theta_V(0) just below and above T_max", fontsize=9)
    ax.legend(fontsize=7)
    fig.suptitle(f"{problem.title}, gamma = {d['gamma']:g}", fontsize=10)
    fig.tight_layout()
    return fig


def plot_friction_simulation(problem, result, plt):
    """theta_V, omega_V, theta_G, omega_G, T_GF and the CMG error of the listed cases."""
    from ..models.lst.friction_sim import SIGNALS
    from ..problems.registry import figure_data

    units = {"theta_v": "rad", "omega_v": "rad/s", "theta_g": "rad", "omega_g": "rad/s",
             "t_gf": "ft lb", "error": "rad/s"}
    fig, axes = plt.subplots(3, 2, figsize=(14, 11), sharex=True)
    for label, sim in figure_data(problem, result):
        for ax, name in zip(axes.T.ravel(), SIGNALS):
            ax.plot(sim.t, sim.signals[name], lw=0.8, label=label)
    for ax, name in zip(axes.T.ravel(), SIGNALS):
        ax.set_ylabel(f"{name}, {units[name]}")
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t, s")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(f"{problem.title}", fontsize=10)
    fig.tight_layout()
    return fig


FRICTION_PLOTS = {"limit-cycle": plot_limit_cycle,
                  "limit-cycle-discrete": plot_limit_cycle_discrete,
                  "sampling-period": plot_sampling_period,
                  "friction-simulation": plot_friction_simulation}
