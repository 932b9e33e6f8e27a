"""Second routes to every goal's measure, for the verification of a tuned controller.

Each is independent of the one the search uses: the H-infinity norm by a dense
frequency grid polished by a bounded scalar search (the search uses the Hamiltonian
iteration), the H2 norm by the impulse response's energy (the search: Gramians), the
poles in 40 digits (mpmath's QR iteration on the closed-loop matrix taken exactly from
its float64 entries; the search: LAPACK), the margins by python-control's
``stability_margins`` (the search: :mod:`.margins`).
"""

from __future__ import annotations

import numpy as np

from .goals import poles_stable

#: Frequencies of the H-infinity grid before its polish.
GRID_POINTS = 20000


def hinf_by_grid(A, B, C, D, dt=None):
    """(peak gain, frequency): the largest singular value over a dense log grid, then a
    bounded search for the maximum between the best point's neighbours (inf where A is
    not stable)."""
    from scipy.optimize import minimize_scalar

    from ...analysis.norms import frequency_peak, frequency_response

    if not poles_stable(np.linalg.eigvals(A) if A.size else [], dt):
        return np.inf, float("nan")
    value, omega = frequency_peak(A, B, C, D, dt=dt, points=GRID_POINTS)
    if not np.isfinite(omega) or omega <= 0:
        return float(value), float(omega)

    def negative_gain(log_w):
        G = frequency_response(A, B, C, D, [np.exp(log_w)], dt)[0]
        return -float(np.linalg.svd(G, compute_uv=False)[0])

    step = np.log(10.0) * 10.0 / GRID_POINTS  # a few grid spacings
    hi = np.log(np.pi / dt) if dt is not None else np.inf
    bounds = (np.log(omega) - step, min(np.log(omega) + step, hi))
    res = minimize_scalar(negative_gain, bounds=bounds, method="bounded",
                          options={"xatol": 1e-12})
    if -res.fun > value:
        return float(-res.fun), float(np.exp(res.x))
    return float(value), float(omega)


def h2_routes(A, B, C, D, dt=None):
    """(Gramian H2 norm, impulse-response H2 norm)."""
    from ...analysis.norms import h2_norm, h2_norm_by_impulse

    return h2_norm(A, B, C, D, dt), h2_norm_by_impulse(A, B, C, D, dt)


def poles_extended(A, digits=40):
    """Eigenvalues of A (float64 entries taken exactly) in ``digits`` digits, as complex."""
    import mpmath

    with mpmath.workdps(digits):
        M = mpmath.matrix([[mpmath.mpf(float(v)) for v in row] for row in np.atleast_2d(A)])
        values = mpmath.eig(M, left=False, right=False)
        return [complex(v) for v in values]


def margins_by_control(A, B, C, D, dt=None):
    """(gain margin dB, phase margin deg) of the SISO loop by ``control.stability_margins``
    (inf where it reports none)."""
    import warnings

    import control

    sys = control.ss(A, B, C, D, dt if dt is not None else 0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm, _, _, _, _ = control.stability_margins(sys)
    gm_db = 20.0 * np.log10(gm) if np.isfinite(gm) and gm > 0 else np.inf
    return float(gm_db), float(pm) if np.isfinite(pm) else np.inf


#: Samples of python-control's step response per sample of the search's grid.
STEP_REFINEMENT = 5


def step_by_control(A, B, C, D, goal, dt=None):
    """(peak ratio, deviation) of a step goal's channel by ``control.step_response`` on a
    grid :data:`STEP_REFINEMENT` times finer than the search's (a discrete loop: its
    samples), the final value by ``dcgain``; and ``control.step_info``'s overshoot (%) and
    settling time (s) for the report ((inf, inf) and None where A is not stable)."""
    import warnings

    import control

    from .step import channel, grid

    if not poles_stable(np.linalg.eigvals(A), dt):
        return (np.inf, np.inf), None
    _, b, c, d = channel(A, B, C, D, goal)
    sys = control.ss(A, b.reshape(-1, 1), c.reshape(1, -1), [[d]], dt if dt is not None else 0)
    h, N, k = grid(goal, dt)
    if dt is None:
        h, N, k = h / STEP_REFINEMENT, N * STEP_REFINEMENT, k * STEP_REFINEMENT
    T = np.arange(N + 1) * h
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        y = np.asarray(control.step_response(sys, T).outputs, float).reshape(-1)
        final = float(np.real(sys.dcgain()))
        info = control.step_info(sys, T, SettlingTimeThreshold=goal.band)
    ratio = y / final
    peak = float(ratio.max()) if goal.overshoot is not None else 0.0
    deviation = float(np.abs(ratio[k:] - 1.0).max()) if goal.settling_time else 0.0
    return (peak, deviation), {"overshoot": float(info["Overshoot"]),
                               "settling_time": float(info["SettlingTime"])}
