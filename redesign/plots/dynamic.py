"""Figure of the output-feedback kinds: state and output feedback, their poles."""

import numpy as np

from .common import pole_axes


def plot_dynamic(problem, result, plt):
    """Step responses of state and output feedback (Fig. 6-3) and the three pole sets."""
    from ..problems.registry import figure_data

    times, y_sf, y_of, dt = figure_data(problem, result)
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
    if dt is None:
        ax.set_xscale("symlog", linthresh=10)
    pole_axes(ax, dt is not None)
    fig.suptitle(problem.title, fontsize=10)
    fig.tight_layout()
    return fig
