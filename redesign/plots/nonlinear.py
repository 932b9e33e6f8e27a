"""Figure of a user's loop with a library element (``limit-cycle`` with ``nonlinearity``)."""

import numpy as np


def plot_nonlinear_loop(problem, result, plt):
    """L(j omega) against -1/N(a) with the solutions, and the simulated output."""
    from ..design.nonlinear_loop import frequency_response, simulate
    from ..design.nonlinear_loop import cycle_state, loop_matrices, make_element

    d = problem.design
    A, b, c, dd = loop_matrices(problem.model, problem.model_params, d["input"], d["output"])
    element = make_element(d["nonlinearity"])
    tab = result.tables.get("solutions", {"columns": [], "rows": []})
    sols = [dict(zip(tab["columns"], r)) for r in tab["rows"]]
    units = getattr(problem.model, "UNITS", None) or problem.model_params.get("units", {}) or {}
    y_unit = units.get(d["output"], "")
    u_unit = units.get(d["input"], "")
    fig, (ax, ax_t) = plt.subplots(1, 2, figsize=(11, 4.5))

    lo, hi = d["box"]["omega"]
    w = np.geomspace(lo, hi, 2000)
    L = frequency_response(A, b, c, dd)(w)
    amps = np.geomspace(*d["box"]["amplitude"], 600)
    N = element.describing_function(amps)
    ok = np.abs(N) > 0
    inv = -1.0 / N[ok]
    ax.plot(L.real, L.imag, "C0-", label="L(jω)")
    ax.plot(inv.real, inv.imag, "C1-", label="−1/N(a)")
    for s in sols:
        z = frequency_response(A, b, c, dd)(np.array([s["omega"]]))[0]
        ax.plot(z.real, z.imag, "k*" if s["stable"] else "kx", ms=11,
                label=f"ω = {s['omega']:.4g} rad/s, a = {s['amplitude']:.4g} "
                      f"({'stable' if s['stable'] else 'unstable'})")
    scale = max([abs(complex(v)) for v in inv[:1]] + [abs(L[len(L) // 2]), 1.0]) * 3
    if sols:
        z0 = frequency_response(A, b, c, dd)(np.array([sols[0]["omega"]]))[0]
        scale = 3 * max(abs(z0), 1e-12)
    ax.set_xlim(-scale, scale / 2)
    ax.set_ylim(-scale, scale / 2)
    ax.axhline(0, color="0.8", lw=0.5)
    ax.axvline(0, color="0.8", lw=0.5)
    ratio = f"{y_unit}/{u_unit}" if y_unit and u_unit else "-"
    ax.set_xlabel(f"Re, {ratio}")
    ax.set_ylabel(f"Im, {ratio}")
    ax.set_title(f"harmonic balance, {element.kind}: the loci cross at the cycles", fontsize=9)
    ax.legend(fontsize=7, loc="lower left")

    sim = result.tables.get("simulation")
    if sim and sim["rows"] and sols:
        row = dict(zip(sim["columns"], sim["rows"][0]))
        y0 = row["y0"]
        omega = row["omega_df"]
        t, y = simulate(A, b, c, element, cycle_state(A, b, element, omega,
                                                      row["amplitude_df"], y0), omega,
                        periods=d["simulate"]["periods"])
        ax_t.plot(t, y, "C0-", lw=0.8, label="simulated output")
        a = row["amplitude_df"]
        ax_t.axhline(a, color="C1", ls="--", lw=0.8, label=f"predicted amplitude ±{a:.4g}")
        ax_t.axhline(-a, color="C1", ls="--", lw=0.8)
        ax_t.set_xlabel("time, s")
        ax_t.set_ylabel(f"{d['output']}, {y_unit or '-'}")
        ax_t.set_title(f"nonlinear loop from y(0) = {y0:.4g}: {row['ending']}", fontsize=9)
        ax_t.legend(fontsize=7, loc="upper right")
    else:
        ax_t.axis("off")
        ax_t.text(0.5, 0.5, "not simulated", ha="center")
    fig.suptitle(f"{problem.name}: {result.status}", fontsize=10)
    fig.tight_layout()
    return fig


def plot_sampled_loop(problem, result, plt):
    """The sampled loop's period-nT solutions: amplitude and frequency against T."""
    d = problem.design
    tab = result.tables.get("solutions", {"columns": [], "rows": []})
    sols = [dict(zip(tab["columns"], r)) for r in tab["rows"]]
    units = getattr(problem.model, "UNITS", None) or {}
    y_unit = units.get(d["output"], "-")
    fig, (ax_a, ax_f) = plt.subplots(1, 2, figsize=(11, 4.5), sharex=True)
    for k, n in enumerate(d["n"]):
        for phi in d["phi_deg"]:
            pts = sorted((s["T"], s["amplitude"], s["frequency_rad_s"]) for s in sols
                         if s["n"] == n and s["phi_deg"] == phi)
            if not pts:
                continue
            T, a, f = (np.array(v) for v in zip(*pts))
            label = f"n = {n}" + (f", φ = {phi:g}°" if len(d["phi_deg"]) > 1 else "")
            ax_a.plot(T, a, "o", color=f"C{k % 10}", label=label)
            ax_f.plot(T, f, "o", color=f"C{k % 10}", label=label)
    if result.gains:
        for ax, key in ((ax_a, "amplitude"), (ax_f, "frequency")):
            ax.plot(result.gains["T"], result.gains[key], "k*", ms=13, mfc="none",
                    label="reported (smallest T)")
    for ax in (ax_a, ax_f):
        ax.set_xscale("log")
        ax.set_xlabel("sampling period T, s")
        ax.grid(True, which="both", lw=0.3, alpha=0.5)
    ax_a.set_ylabel(f"amplitude a of {d['output']} samples, {y_unit}")
    ax_f.set_ylabel("oscillation frequency 2π/(nT), rad/s")
    ax_a.set_title(f"{d['nonlinearity']['type']} on the samples, output held: "
                   "1 + N(a, φ, n) L(T, e^{j2π/n}) = 0", fontsize=9)
    ax_f.set_title("one point per order n (samples per period)", fontsize=9)
    if sols:
        ax_a.legend(fontsize=7)
    else:
        ax_a.text(0.5, 0.5, "no solution in the box", ha="center", transform=ax_a.transAxes)
    fig.suptitle(f"{problem.name}: {result.status}", fontsize=10)
    fig.tight_layout()
    return fig
