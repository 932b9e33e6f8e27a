"""Figures of results, one module per family of kinds; :func:`plot_problem` picks the figure.

Modules: :mod:`.common` (the unit circle, loci, units, writing the file), :mod:`.p66`,
:mod:`.lst`, :mod:`.digital`, :mod:`.dynamic`, :mod:`.friction` (the CMG friction kinds),
:mod:`.tuning` (kind ``tune``)
and :mod:`.nonlinear` (a user's loop with a library element). PNG, SVG or PDF by the
file's suffix. matplotlib is imported only here, when a figure is drawn.
"""

from .common import FIGURE_FORMATS, figure_format, save_atomic
from .digital import DIGITAL_KINDS, plot_robust_weighting
from .dynamic import plot_dynamic
from .lst import plot_lst
from .p66 import plot_lag_sweep, plot_robust, plot_spectral

__all__ = ["FIGURE_FORMATS", "figure_format", "plot_problem"]


def plot_problem(problem, result, path):
    """Write the standard figure of ``result`` to ``path`` (PNG, SVG or PDF by its suffix)."""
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
        fig = plot_lst(problem, result, plt)
    elif problem.kind in DIGITAL_KINDS:
        fig = DIGITAL_KINDS[problem.kind](problem, result, plt)
    elif problem.kind == "robust-spectral-radius":
        fig = plot_robust(problem, result, plt)
    elif problem.kind == "robust-weighting":
        fig = plot_robust_weighting(problem, result, plt)
    elif problem.kind in ("dynamic-controller", "output-feedback"):
        fig = plot_dynamic(problem, result, plt)
    elif problem.kind == "limit-cycle" and "nonlinearity" in problem.design:
        from .nonlinear import plot_nonlinear_loop

        fig = plot_nonlinear_loop(problem, result, plt)
    elif problem.kind == "limit-cycle-discrete" and "nonlinearity" in problem.design:
        from .nonlinear import plot_sampled_loop

        fig = plot_sampled_loop(problem, result, plt)
    elif problem.kind == "tune":
        from .tuning import plot_tune

        fig = plot_tune(problem, result, plt)
    elif problem.kind in FRICTION_KINDS:
        from .friction import FRICTION_PLOTS

        fig = FRICTION_PLOTS[problem.kind](problem, result, plt)
    else:
        fig = plot_spectral(problem, result, plt)
    save_atomic(fig, path)
    plt.close(fig)


FRICTION_KINDS = ("limit-cycle", "limit-cycle-discrete", "sampling-period", "friction-simulation")


LST_KINDS = ("lqr", "lqr-sweep", "inverse-lqr", "pole-placement", "region-placement")
