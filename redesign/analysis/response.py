"""Closed-loop step responses and their metrics (via python-control)."""

import numpy as np


def output_row(output, n):
    """``C`` (1 x n) of an output: a state index, or a row of coefficients."""
    if np.ndim(output) == 0:
        C = np.zeros((1, n))
        C[0, int(output)] = 1.0
        return C
    return np.asarray(output, float).reshape(1, n)


def closed_loop_system(A, B, G, amplitude, output=0):
    """``control.StateSpace`` of ``x' = (A - BG) x + B[:, 0] amplitude chi``, ``y = C x``.

    ``output`` is a state index or a row C (see :func:`output_row`).
    """
    import control

    A = np.asarray(A, float)
    B = np.asarray(B, float)
    G = np.atleast_2d(np.asarray(G, float))
    C = output_row(output, A.shape[0])
    return control.ss(A - B @ G, B[:, :1] * amplitude, C, 0.0)


def step_metrics(A, B, G, amplitude, output=0, settling=0.02):
    """Step-response metrics of ``x' = (A - BG) x + B chi``, ``y = x[output]``.

    Parameters
    ----------
    A, B, G : array_like
        Plant and state-feedback gain (``u = chi - G x``).
    amplitude : float
        Step height of the command ``chi`` (e.g. ``5e-8 K0`` for the LST,
        Kuo & Singh 1974 ch. 3, so that theta_V -> 5e-8 rad).
    output : int
        Index of the state observed.
    settling : float
        Settling band as a fraction of the final value (2 %).

    The command enters the first input; ``output`` is a state index or a
    row C (:func:`output_row`).

    Returns
    -------
    dict
        ``final`` (steady value), ``peak``, ``overshoot_pct``, ``rise_time_s``
        (10-90 %), ``settling_time_s``. The response comes from
        :func:`control.step_response` on its default horizon; the metrics
        are computed here, and are ``nan`` where they do not exist (a loop
        that is not asymptotically stable has no final value, a response
        that never reaches 90 % no rise time) rather than an error.
    """
    A = np.asarray(A, float)
    Acl = A - np.asarray(B, float) @ np.atleast_2d(np.asarray(G, float))
    nan = float("nan")
    if not np.all(np.isfinite(Acl)) or np.max(np.linalg.eigvals(Acl).real) >= 0:
        return {"final": nan, "peak": nan, "overshoot_pct": nan, "rise_time_s": nan,
                "settling_time_s": nan}
    t, y = step_response(A, B, G, amplitude, output)
    command = np.asarray(B, float)[:, 0] * amplitude
    final = float((output_row(output, A.shape[0]) @ -np.linalg.solve(Acl, command))[0])
    return {"final": final, **response_metrics(t, y, final, settling)}


def settling_time(t, y, final, band):
    """First time after which ``|y - final|`` stays within ``band`` (nan if it never does)."""
    outside = np.flatnonzero(np.abs(np.asarray(y) - final) > band)
    if not len(outside):
        return float(t[0])
    return float(t[outside[-1] + 1]) if outside[-1] + 1 < len(t) else float("nan")


def response_metrics(t, y, final, settling=0.02):
    """Peak, overshoot (% of ``final``), 10-90 % rise and settling time of a sampled y(t).

    Parameters
    ----------
    t, y : array_like
        Time (s) and response.
    final : float
        Steady value (0 for a zero-input response: overshoot and rise time are nan,
        the settling band is ``settling`` times the largest ``|y|``).
    settling : float
        Settling band as a fraction of ``|final|``.
    """
    t, y = np.asarray(t, float), np.asarray(y, float)
    peak_index = int(np.argmax(np.abs(y)))
    nan = float("nan")
    if final:
        sign = np.sign(final)
        overshoot = max(0.0, (np.max(y * sign) - abs(final)) / abs(final) * 100.0)
        low = np.flatnonzero(y * sign >= 0.1 * abs(final))
        high = np.flatnonzero(y * sign >= 0.9 * abs(final))
        rise = float(t[high[0]] - t[low[0]]) if len(low) and len(high) else nan
    else:
        overshoot = rise = nan
    band = settling * abs(final if final else np.max(np.abs(y)))
    return {"peak": float(y[peak_index]), "t_peak": float(t[peak_index]),
            "overshoot_pct": float(overshoot), "rise_time_s": rise,
            "settling_time_s": settling_time(t, y, final, band)}


def step_response(A, B, G, amplitude, output=0, t_final=None, points=2000):
    """Time and output arrays of the same step response (for plots)."""
    import control

    sys = closed_loop_system(A, B, G, amplitude, output)
    T = None if t_final is None else np.linspace(0.0, t_final, points)
    resp = control.step_response(sys, T=T)
    return np.asarray(resp.time), np.asarray(resp.outputs).ravel()


def sampled_step(A, B, C, times, discrete=False):
    """Unit-step response of ``x' = Ax + Bu``, ``y = Cx`` at uniformly spaced ``times``.

    Exact at the sample instants: the input is constant, so one step of the
    grid is ``x <- Phi x + Gamma`` with ``[Phi, Gamma]`` from one augmented
    matrix exponential of the balanced system (no integration error, stiff poles
    are harmless). For
    ``discrete=True`` the system is already ``x(k+1) = Ax(k) + Bu(k)`` and
    ``times`` are the sample indices 0, 1, 2, ...

    From x(0) = 0, ``y(k) = sum_{j<k} C Phi^j Gamma``: the rows ``C Phi^j`` are
    formed by doubling (``C Phi^(j + 2^i) = (C Phi^j) Phi^(2^i)``, about log2 N
    stacked products instead of N steps of a Python loop) and the Markov
    parameters summed.

    Returns
    -------
    ndarray, shape (len(times), outputs)
    """
    from .sampling import zoh

    A, B, C = (np.atleast_2d(np.asarray(M, float)) for M in (A, B, C))
    if discrete:
        phi, gamma = A, B[:, 0]
    else:
        from scipy.linalg import matrix_balance

        # Balanced coordinates z = S^-1 x: expm is accurate relative to the largest entry,
        # and controller realisations mix entries from 1e-3 to 1e18.
        A, (scale, _) = matrix_balance(A, permute=False, separate=True)
        B, C = B / scale[:, None], C * scale[None, :]
        phi, gamma = zoh(A, B, float(times[1] - times[0]))
        gamma = gamma[:, 0]
    count = len(times)
    rows = np.empty((count, *C.shape))  # C Phi^j, j = 0 .. count - 1
    rows[0] = C
    power, filled = phi, 1
    while filled < count:
        take = min(filled, count - filled)
        rows[filled:filled + take] = rows[:take] @ power
        filled += take
        power = power @ power
    markov = rows @ gamma  # C Phi^j Gamma, shape (count, outputs)
    out = np.zeros((count, C.shape[0]))
    np.cumsum(markov[:-1], axis=0, out=out[1:])
    return out


def oscillation(t, y, window=0.25):
    """Amplitude and frequency of what remains of y over the last ``window`` of the run.

    Returns
    -------
    dict
        ``amplitude`` (half the peak-to-peak of y minus its mean over the window),
        ``omega`` (rad/s, from the mean spacing of upward mean crossings; nan if fewer
        than two), ``ratio`` (amplitude over the previous window of equal length:
        about 1 for a self-sustained oscillation, < 1 while it decays),
        ``fundamental`` (amplitude of the first harmonic at omega, least squares: what a
        describing function predicts) and ``third_harmonic`` (its ratio to the first).
    """
    t, y = np.asarray(t), np.asarray(y)
    span = t[-1] - t[0]
    last = t >= t[-1] - window * span
    before = (t >= t[-1] - 2 * window * span) & ~last
    seg = y[last] - y[last].mean()
    amplitude = float((seg.max() - seg.min()) / 2)
    prev = y[before] - y[before].mean()
    previous = float((prev.max() - prev.min()) / 2) if before.any() else float("nan")
    up = np.flatnonzero((seg[:-1] < 0) & (seg[1:] >= 0))
    tl = t[last]
    if len(up) >= 2:
        # Linear interpolation of the crossing instants.
        tc = tl[up] - seg[up] * (tl[up + 1] - tl[up]) / (seg[up + 1] - seg[up])
        omega = float(2 * np.pi / np.mean(np.diff(tc)))
    else:
        omega = float("nan")
    fundamental = third = float("nan")
    if np.isfinite(omega):
        # Least-squares fit of a mean and harmonics 1 ... 3 at omega over the window.
        cols = [np.ones_like(tl)] + [f(k * omega * tl) for k in (1, 2, 3) for f in (np.cos, np.sin)]
        coef = np.linalg.lstsq(np.stack(cols, -1), y[last], rcond=None)[0]
        fundamental = float(np.hypot(coef[1], coef[2]))
        third = float(np.hypot(coef[5], coef[6]) / fundamental) if fundamental else float("nan")
    return {"amplitude": amplitude, "omega": omega,
            "ratio": amplitude / previous if previous else float("nan"),
            "fundamental": fundamental, "third_harmonic": third}
