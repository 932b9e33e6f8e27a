"""Helpers every figure uses: the unit circle, loci, units and symbols, writing the file."""

import numpy as np


def axes_z(ax, radius=None):
    t = np.linspace(0.0, 2.0 * np.pi, 400)
    ax.plot(np.cos(t), np.sin(t), "k-", lw=0.8, label="|z| = 1")
    if radius is not None:
        ax.plot(radius * np.cos(t), radius * np.sin(t), "k:", lw=0.8, label=f"|z| = {radius:.4g}")
    ax.axhline(0.0, color="0.8", lw=0.5)
    ax.axvline(0.0, color="0.8", lw=0.5)
    ax.set_aspect("equal")
    ax.set_xlabel("Re z")
    ax.set_ylabel("Im z")


def pole_axes(ax, discrete, radius=None, legend_size=8):
    """Finish a pole plot: the unit circle (and |z| = radius) of the z-plane, or the
    imaginary axis of the s-plane; title, legend and grid."""
    if discrete:
        axes_z(ax, radius)
    else:
        ax.axvline(0.0, color="k", lw=0.5)
        ax.set_xlabel("Re s")
        ax.set_ylabel("Im s")
    ax.set_title("closed-loop poles", fontsize=9)
    ax.legend(fontsize=legend_size)
    ax.grid(alpha=0.3)


def locus_roots(model, params, variable, values):
    from ..analysis.stability import polynomial_roots

    coeffs = model.characteristic_polynomial({**params, variable: values})
    return polynomial_roots(coeffs)


#: Symbols of the P66 parameters in figure titles.
SYMBOLS = {"tau_e": "τe", "delta_d": "Δd", "tau_th": "τth"}


def symbol(name):
    """The symbol of a P66 parameter in figures (τe, Δd, τth), else the name."""
    return SYMBOLS.get(name, name)


def parameter_unit(problem, name, sep=""):
    """`` s`` (or ``, s`` with ``sep=","``) for a model parameter with a unit."""
    spec = getattr(problem.model, "PARAMETERS", {}).get(name)
    unit = getattr(spec, "unit", "") if spec is not None else ""
    return f"{sep} {unit}" if unit and unit != "-" else ""


def gain_unit(problem, state_index=0):
    """``"V/rad"`` for a gain from a state to the first input, from the model's units."""
    model = problem.model
    units = getattr(model, "UNITS", None) or {}
    states = list(getattr(model, "STATES", None) or getattr(model, "STATE_NAMES", ()) or ())
    inputs = list(getattr(model, "INPUT_NAMES", ()) or ())
    x_unit = units.get(states[state_index], "") if len(states) > state_index else ""
    u_unit = units.get(inputs[0], "") if inputs else ""
    if x_unit and u_unit:
        return f"{u_unit}/{x_unit}"
    return f"input per {x_unit}" if x_unit else ""


def table_dicts(result, name):
    """Rows of a result table as dicts (none if the table is absent)."""
    tab = result.tables.get(name, {"columns": [], "rows": []})
    return [dict(zip(tab["columns"], row)) for row in tab["rows"]]


#: Figure formats by file suffix.
FIGURE_FORMATS = ("png", "svg", "pdf")


def save_atomic(fig, path):
    from ..outputs import open_output

    fmt = figure_format(path)
    with open_output(path, binary=True) as handle:
        fig.savefig(handle, dpi=110, format=fmt)


def figure_format(path):
    """The figure format of ``path`` from its suffix (``.png``, ``.svg`` or ``.pdf``)."""
    from ..errors import OutputPathError

    suffix = str(path).rsplit(".", 1)[-1].lower() if "." in str(path) else ""
    if suffix not in FIGURE_FORMATS:
        raise OutputPathError(f"-o {path}: the figure file must end in "
                              + ", ".join(f".{f}" for f in FIGURE_FORMATS))
    return suffix
