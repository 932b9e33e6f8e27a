"""Figure of a tuning result: every goal before and after, and the loops they judge.

Left: each goal's normalised value (1 = its target just met) at the start and at the
optimum, on every model. Middle: the largest singular value over frequency of each
H-infinity goal's channel (start dashed, optimum solid), the step responses of the step
goals (a panel of their own beside an H-infinity one), or, without either, the
closed-loop poles in the s- or z-plane. Right, with a margins goal: the loop broken at its input on
the first plant, |L| and its phase, with the margins of start and optimum.
"""

import numpy as np

from .common import pole_axes


def plot_tune(problem, result, plt):
    from ..problems.registry import figure_data

    data = figure_data(problem, result)
    count = 2 + bool(data["loops"]) + bool(data["sigma"] and data["steps"])
    fig, axes = plt.subplots(1, count, figsize=(5.6 * count + 0.8, 4.8))
    ax, right = axes[0], axes[1]
    if data["loops"]:
        _margins_panel(axes[-1], data["loops"])
    if data["steps"]:
        _steps_panel(axes[2] if data["sigma"] else right, data["steps"])
    rows = data["goals"]
    labels = [f"{r['label']} (model {r['model']})" if data["models"] > 1 else r["label"]
              for r in rows]
    y = np.arange(len(rows))
    start = [r["start"] if r["start"] is not None else np.nan for r in rows]
    best = [r["optimum"] if r["optimum"] is not None else np.nan for r in rows]
    ax.barh(y + 0.2, start, height=0.4, color="0.7", label="start")
    ax.barh(y - 0.2, best, height=0.4, color="C0", label="optimum")
    ax.axvline(1.0, color="k", lw=0.8, ls="--", label="target met (1)")
    ax.set_yticks(y, [f"{t}{' (hard)' if r['hard'] else ''}" for t, r in zip(labels, rows)],
                  fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel("normalised goal value (smaller is better)")
    ax.set_title(f"goals; objective {result.objective['value']:.6g}", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3, axis="x")
    if data["sigma"]:
        for k, curve in enumerate(data["sigma"]):
            colour = f"C{k % 10}"
            right.loglog(curve["omega"], curve["start"], "--", color=colour, lw=0.8)
            right.loglog(curve["omega"], curve["optimum"], "-", color=colour, lw=1.4,
                         label=f"{curve['label']} (model {curve['model']})")
            if curve["target"] is not None:
                right.axhline(curve["target"], color=colour, lw=0.6, ls=":")
        right.set_xlabel("ω, rad/s")
        right.set_ylabel("largest singular value")
        right.set_title("H∞ channels: start dashed, optimum solid, target dotted",
                        fontsize=9)
        right.legend(fontsize=7)
        right.grid(alpha=0.3, which="both")
    elif not data["steps"]:
        for m, (p0, p1) in enumerate(zip(data["poles_start"], data["poles_optimum"])):
            right.plot(np.real(p0), np.imag(p0), "o", mfc="none", color="0.6",
                       label="start" if m == 0 else None)
            right.plot(np.real(p1), np.imag(p1), "x", color=f"C{m % 10}",
                       label=f"optimum (model {m})")
        pole_axes(right, data["domain"] == "z", data.get("radius"), legend_size=7)
    fig.suptitle(problem.title, fontsize=10)
    fig.tight_layout()
    return fig


def _steps_panel(ax, steps):
    """Step responses of the step goals' channels over their final values (start dashed,
    optimum solid), with the overshoot limit and the settling band from Ts on."""
    for k, curve in enumerate(steps):
        colour = f"C{k % 10}"
        ax.plot(curve["t"], curve["start"], "--", color=colour, lw=0.8)
        ax.plot(curve["t"], curve["optimum"], "-", color=colour, lw=1.4,
                label=f"{curve['label']} (model {curve['model']})")
        if curve["overshoot"] is not None:
            ax.axhline(1.0 + curve["overshoot"] / 100.0, color=colour, lw=0.6, ls=":")
        if curve["settling_time"]:
            t_end = curve["t"][-1]
            for level in (1.0 - curve["band"], 1.0 + curve["band"]):
                ax.plot([curve["settling_time"], t_end], [level, level], color=colour,
                        lw=0.6, ls="-.")
    ax.set_xlabel("t, s")
    ax.set_ylabel("y / y(∞)")
    ax.set_title("step goals: start dashed, optimum solid; overshoot limit dotted, "
                 "settling band dash-dot", fontsize=8)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)


def _margins_panel(ax, loops):
    """|L(j w)| (solid) and its phase (dotted, right axis) at the start and the optimum."""
    phase_ax = ax.twinx()
    for k, loop in enumerate(loops):
        colour = "C0" if loop["optimum"] else "0.6"
        gm, pm = loop["margins"]
        text = f"{loop['label']} (GM {gm:.3g} dB, PM {pm:.3g} deg)"
        ax.loglog(loop["omega"], np.abs(loop["L"]), color=colour, lw=1.4, label=text)
        phase_ax.semilogx(loop["omega"], np.degrees(np.unwrap(np.angle(loop["L"]))),
                          ":", color=colour, lw=1.0)
    ax.axhline(1.0, color="k", lw=0.6)
    phase_ax.axhline(-180.0, color="k", lw=0.6, ls="--")
    ax.set_xlabel("ω, rad/s")
    ax.set_ylabel("|L| (solid)")
    phase_ax.set_ylabel("phase of L, deg (dotted)")
    ax.set_title("loop broken at the margins goal's input", fontsize=9)
    ax.legend(fontsize=7, loc="lower left")
    ax.grid(alpha=0.3, which="both")

