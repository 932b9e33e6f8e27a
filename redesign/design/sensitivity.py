"""How an optimum degrades when an engineer rounds or perturbs its gains.

An optimum where several roots coalesce is knife-edge: near an m-fold root a
relative change e of the gains moves the roots by about e**(1/m). The table
built here says what the rounded numbers actually deliver, and which rounding
is safe to implement.
"""

import numpy as np

from ..tables import table

#: Significant digits of the rounded gains in the sensitivity table.
DIGITS = (3, 4, 5, 6, 7, 8)
#: Relative perturbations of the sensitivity table, and the size of each sample.
PERTURBATIONS, SAMPLE = (1e-6, 1e-4, 1e-2), 200


def sensitivity_table(radius_of, x, seed=0, refine=None):
    """The (worst-case) spectral radius of rounded and perturbed gains.

    Parameters
    ----------
    radius_of : callable
        ``radius_of(points)`` -> radii, for stacked gains ``points`` (N, k),
        each row's radius independent of the others (it is called once for the
        six roundings and once for all perturbations). Float64 eigenvalues are
        enough: at the 1 % level that matters here their rounding is irrelevant.
    x : array_like, shape (k,)
        The optimal gains (as exported).
    seed : int
        Seed of the random perturbations (fixed: the table is reproducible).
    refine : callable, optional
        ``refine(gains)`` -> the exact radius of one row's gains, where
        ``radius_of`` is only a screen (e.g. a worst case over a scenario
        subset, refined over the whole uncertainty box).

    Returns
    -------
    dict
        Table ``[change, gains, spectral_radius]``: the gains rounded to 3 ... 8
        significant digits, and the worst of a fixed-seed sample of random
        relative perturbations of 1e-6, 1e-4 and 1e-2 (each gain times
        1 + e u, u uniform in [-1, 1]).
    """
    x = np.asarray(x, float).ravel()
    rounded = np.array([[float(f"{v:.{digits}g}") for v in x] for digits in DIGITS])
    rho_rounded = [refine(g) for g in rounded] if refine else radius_of(rounded).tolist()
    rows = [[f"rounded to {digits} significant digits", g.tolist(), float(rho)]
            for digits, g, rho in zip(DIGITS, rounded, rho_rounded)]
    rng = np.random.default_rng(seed)
    samples = np.stack([x[None, :] * (1 + e * rng.uniform(-1, 1, size=(SAMPLE, x.size)))
                        for e in PERTURBATIONS])
    radii = np.asarray(radius_of(samples.reshape(-1, x.size))).reshape(len(PERTURBATIONS),
                                                                      SAMPLE)
    for e, points, rho in zip(PERTURBATIONS, samples, radii):
        i = int(np.nanargmax(rho))
        rows.append([f"worst of {SAMPLE} relative perturbations of {e:g}", points[i].tolist(),
                     refine(points[i]) if refine else float(rho[i])])
    return table(["change", "gains", "spectral_radius"], rows)


def recommended_rounding(sensitivity, radius, within=0.01):
    """The shortest rounding whose radius is within ``within`` (1 %) of ``radius``, or None."""
    for change, gains, rho in sensitivity["rows"]:
        if change.startswith("rounded") and rho <= radius * (1 + within):
            return {"digits": int(change.split()[2]), "gains": gains, "spectral_radius": rho}
    return None
