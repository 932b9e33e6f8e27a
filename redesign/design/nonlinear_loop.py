"""A linear plant in feedback with one of the library's nonlinear elements.

The loop is ``u = -n(y)`` around ``x' = A x + B u``, ``y = C x`` (one input,
one output of a user's model): the nonlinearity ``n`` acts on the output and
its output drives the input. A limit cycle ``y ≈ a sin(omega t)`` satisfies the
harmonic balance ``1 + N(a) L(j omega) = 0`` with ``L(s) = C (sI - A)^-1 B + D``
and ``N`` the describing function (Gelb & Vander Velde 1968, app. B;
:mod:`redesign.analysis.describing`).

Sampled loop: ``y`` is sampled every T, the element acts on the samples and
its output is held (ZOH) into the plant. A period-nT oscillation with samples
``y_k = a cos(2 pi k/n + phi)`` satisfies ``1 + N(a, phi, n) L(T, z) = 0`` at
``z = e^{j 2 pi/n}``, with ``L(T, z) = C (zI - Phi(T))^-1 Gamma(T)`` and
``N(a, phi, n)`` the ratio of the fundamentals of the element's steady output
samples and its input samples (Kuo & Singh 1974, ch. 7.4, eq. 7-15, there for
the Dahl law; :func:`sequence_describing_function`).

Three routes, for the kinds to cross-check:

* :func:`balance` / :func:`sampled_balance` - the closed-form (or exact
  steady-sequence) describing function and the stacked frequency response,
  for the scan and Newton of :mod:`redesign.analysis.harmonic`;
* :func:`sampled_describing_function` / :func:`stepped_sequence_describing_function`
  - the element itself, scalar and with its memory, driven by a sine or by
  the sample sequence until its output repeats;
* :func:`simulate` - the nonlinear loop in time, exactly sampled (the
  element output held over steps of 1/400 of the predicted period).
"""

import numpy as np

from ..analysis import describing
from ..analysis.harmonic import Balance
from ..analysis.sampling import SampledResponse, response_at, sampled_plant


def dahl(A, gamma=1.0, level=1.0):
    """The Dahl law of stiffness ``gamma level^2`` at rest and Coulomb level ``level``
    (:func:`redesign.analysis.describing.dahl`)."""
    return describing.dahl(A, gamma, level)


#: Element -> (describing function, parameters with defaults).
ELEMENTS = {
    "saturation": (describing.saturation, {"limit": 1.0, "slope": 1.0}),
    "dead-zone": (describing.dead_zone, {"width": 1.0, "slope": 1.0}),
    "relay": (describing.relay_hysteresis, {"level": 1.0, "hysteresis": 0.0}),
    "coulomb": (describing.coulomb, {"level": 1.0}),
    "backlash": (describing.backlash, {"width": 1.0}),
    "dahl": (dahl, {"gamma": 1.0, "level": 1.0}),
}


def element_size(kind, params):
    """The input amplitude at which the element's nonlinearity shows (its units):
    the limit, width or level; for the Dahl law 1/(gamma level), the angle over
    which the friction approaches its Coulomb level."""
    if kind == "dahl":
        return 1.0 / (params["gamma"] * params["level"])
    return next((params[k] for k in ("limit", "width", "level") if k in params), 1.0)


class Element:
    """One nonlinear element with its state (relay switch position, backlash output).

    Parameters
    ----------
    kind : str
        A key of :data:`ELEMENTS`.
    params : dict
        Its parameters (missing ones take the defaults of :data:`ELEMENTS`).
    """

    def __init__(self, kind, params):
        self.kind = kind
        self.params = {**ELEMENTS[kind][1], **params}
        self.reset()

    #: Elements whose output depends on the input alone (no memory, no jump).
    STATIC = ("saturation", "dead-zone")

    def reset(self, y0=0.0):
        """Memory for a start at input ``y0``: the relay on the side of y0, the
        backlash output centred (0)."""
        self.switch = 1.0 if y0 >= 0 else -1.0
        self.play = 0.0
        if self.kind == "dahl":
            self.dahl = describing.DahlElement(self.params["gamma"], self.params["level"], y0)

    @property
    def max_slope(self):
        """The element's largest incremental gain (0 for the relays, whose output jumps)."""
        p = self.params
        if self.kind in self.STATIC:
            return p["slope"]
        if self.kind == "dahl":
            return p["gamma"] * p["level"] ** 2
        return 1.0 if self.kind == "backlash" else 0.0

    def describing_function(self, amplitude):
        """Closed-form N(a) (complex, same shape as ``amplitude``)."""
        return np.asarray(ELEMENTS[self.kind][0](amplitude, **self.params), complex)

    def __call__(self, y):
        """Output for input ``y`` (float), updating the element's memory."""
        p = self.params
        if self.kind == "saturation":
            return p["slope"] * min(max(y, -p["limit"]), p["limit"])
        if self.kind == "dead-zone":
            w = p["width"]
            return p["slope"] * (y - w if y > w else y + w if y < -w else 0.0)
        if self.kind in ("relay", "coulomb"):
            h = p.get("hysteresis", 0.0)
            if y > h:
                self.switch = 1.0
            elif y < -h:
                self.switch = -1.0
            elif h == 0.0:
                self.switch = 0.0
            return p["level"] * self.switch
        if self.kind == "dahl":
            return self.dahl(y)
        half = 0.5 * p["width"]              # backlash: the play operator
        self.play = min(max(self.play, y - half), y + half)
        return self.play

    def steady(self, samples):
        """The element's periodic steady output for input samples repeated forever.

        Parameters
        ----------
        samples : ndarray, shape (k, n)
            One period of k input sequences (rows).

        Returns
        -------
        ndarray, shape (k, n)

        Notes
        -----
        Exact, vectorised over rows. Static elements act sample by sample. The
        relay and the backlash have settled after one period (the relay holds
        the side of the last sample beyond its hysteresis, the play has been
        pushed by both extremes), so the second of two periods is returned. The
        Dahl law contracts towards its loop only geometrically, so it starts at
        its steady point instead: at the smallest sample the torque is -T_m
        with T_m of half the samples' range (:func:`describing.dahl_peak`), and
        the samples of a sinusoid rise monotonically from there to the largest
        and fall back, the branches of the closed form.
        """
        y = np.atleast_2d(np.asarray(samples, float))
        p = self.params
        if self.kind == "saturation":
            return p["slope"] * np.clip(y, -p["limit"], p["limit"])
        if self.kind == "dead-zone":
            return p["slope"] * (y - np.clip(y, -p["width"], p["width"]))
        if self.kind == "dahl":
            return _dahl_steady(y, p["gamma"], p["level"])
        state = np.zeros(len(y))
        out = np.empty_like(y)
        for sweep in range(2):
            for j in range(y.shape[1]):
                state = self._step_rows(state, y[:, j])
                if sweep:
                    out[:, j] = state
        return out * (p["level"] if self.kind in ("relay", "coulomb") else 1.0)

    def _step_rows(self, state, y):
        """One sample of the relay (state: switch side) or backlash (state: output), rows."""
        p = self.params
        if self.kind in ("relay", "coulomb"):
            h = p.get("hysteresis", 0.0)
            held = np.zeros_like(state) if h == 0.0 else state
            return np.where(y > h, 1.0, np.where(y < -h, -1.0, held))
        half = 0.5 * p["width"]
        return np.clip(state, y - half, y + half)


def sampled_describing_function(element, amplitude, points=4096):
    """N(a) of the element driven by ``a cos(theta)`` at ``points`` phases per period,
    memory included: :func:`stepped_sequence_describing_function` with a fine sequence
    (its first harmonic is the continuous one to ~(2 pi/points)^2 for a continuous
    output, ~2 pi/points where the output jumps)."""
    return np.array([stepped_sequence_describing_function(element, a, 0.0, points)
                     for a in np.atleast_1d(amplitude)])


def _dahl_steady(y, gamma, t0):
    """Steady Dahl torque at each sample of the rows ``y`` (see :meth:`Element.steady`)."""
    k, n = y.shape
    start = y.argmin(axis=1)
    order = (start[:, None] + np.arange(n)) % n
    rolled = np.take_along_axis(y, order, axis=1)
    low, high = rolled[:, 0], rolled.max(axis=1)
    torque = -describing.dahl_peak(np.maximum(0.5 * (high - low), 1e-300), gamma, t0)
    theta = low
    out = np.empty_like(y)
    for j in range(n):
        d = rolled[:, j] - theta
        with np.errstate(divide="ignore"):
            up = t0 - 1.0 / (gamma * d + 1.0 / (t0 - torque))
            down = -t0 + 1.0 / (-gamma * d + 1.0 / (t0 + torque))
        torque = np.where(d > 0, up, np.where(d < 0, down, torque))
        theta = rolled[:, j]
        out[np.arange(k), order[:, j]] = torque
    return out


def sample_phases(n, phi):
    """cos(2 pi k/n + phi), k = 0 .. n-1: one period of a unit sampled sinusoid."""
    return np.cos(2.0 * np.pi * np.arange(describing.check_order(n)) / n + float(phi))


def sequence_describing_function(element, amplitude, phi, n):
    """N(a, phi, n): the element driven by the samples a cos(2 pi k/n + phi), exact.

    The ratio of the fundamentals (DFT bin 1) of its steady output samples
    (:meth:`Element.steady`) and of the input samples (:func:`describing.sampled_ratio`).

    Parameters
    ----------
    amplitude : array_like
        a > 0, in the element's input units.
    phi : float or array_like
        Phase of the samples, rad (an array: one per amplitude, broadcast with it).
    n : int
        Samples per period (>= 3).

    Returns
    -------
    complex ndarray, the shape of ``amplitude`` (broadcast with ``phi``)
    """
    a, phase = np.broadcast_arrays(np.asarray(amplitude, float), np.asarray(phi, float))
    k = np.arange(describing.check_order(n))
    x = a.reshape(-1, 1) * np.cos(2.0 * np.pi * k / n + phase.reshape(-1, 1))
    return describing.sampled_ratio(element.steady(x), x).reshape(a.shape)


def stepped_sequence_describing_function(element, amplitude, phi, n, max_periods=None,
                                         tol=1e-14):
    """N(a, phi, n) from the scalar element stepped through the samples from rest (cross-check).

    Periods are repeated until the output samples of two successive periods agree
    to ``tol`` relative (the Dahl law contracts to its loop geometrically; the
    other elements repeat after the first period), at most ``max_periods``
    (default: 4e6 samples in all).
    """
    max_periods = max_periods or max(2, 4_000_000 // n)
    x = float(amplitude) * sample_phases(n, phi)
    element.reset(0.0)
    last = None
    for _ in range(max_periods):
        y = np.array([element(v) for v in x])
        if last is not None and np.max(np.abs(y - last)) <= tol * max(np.max(np.abs(y)), 1e-300):
            break
        last = y
    return complex(describing.sampled_ratio(y, x))


def frequency_response(A, B, C, D):
    """omega (rad/s, array) -> L(j omega) = C (j omega I - A)^-1 B + D (SISO)."""
    A = np.asarray(A, float)
    b = np.asarray(B, float).ravel()
    c = np.asarray(C, float).ravel()
    d = float(np.asarray(D, float).ravel()[0]) if np.size(D) else 0.0
    return lambda omega: response_at(A, b, c, 1j * np.asarray(omega, float)) + d


def sampled_response(A, B, C):
    """The plant sampled with the element's output held: T -> L(T, e^{j 2 pi/n}) for each n
    (:class:`~redesign.analysis.sampling.SampledResponse`)."""
    return SampledResponse(sampled_plant(np.asarray(A, float), B), np.asarray(C, float).ravel())


def sampled_balance(response, element, n, phi):
    """1 + N(a, phi, n) L(T, e^{j 2 pi/n}) = 0 in the unknowns (T, a).

    ``response`` is a :func:`sampled_response`, shared between the (n, phi) scanned.
    """
    return Balance(lambda a: sequence_describing_function(element, a, phi, n),
                   response.response(n))


#: Start of the window of sample phases scanned, as a fraction of N's period 2 pi/n:
#: an irrational offset keeps the symmetric phases (0, pi/n), where solutions often
#: lie, off the window's edges.
PHASE_OFFSET = -0.3819660112501051


class PhaseBalance:
    """1 + N(a, phi, n) L_n = 0 in the unknowns (phi, a), the period fixed.

    For a plant already sampled (period T fixed), L_n = L(e^{j 2 pi/n}) is one
    number and the unknowns of a period-nT oscillation are the amplitude a and
    the phase phi of its samples. N repeats when phi grows by 2 pi/n (the
    samples shift by one), so one window of that width holds every solution;
    it is scanned as x = 1 + (phi - phi_0) n/(2 pi) in [1, 2], phi_0 =
    :data:`PHASE_OFFSET` 2 pi/n, so the machinery of
    :func:`redesign.analysis.harmonic.scan` (log coordinates) applies.
    """

    def __init__(self, element, n, L_n):
        self.element, self.n, self.L_n = element, int(n), complex(L_n)
        self.phi_0 = PHASE_OFFSET * 2.0 * np.pi / self.n

    def phase(self, x):
        """phi (rad) of the scan coordinate x."""
        return self.phi_0 + 2.0 * np.pi * (np.asarray(x, float) - 1.0) / self.n

    def grid(self, x, a):
        rows = [sequence_describing_function(self.element, a, phi, self.n)
                for phi in self.phase(x)]
        return 1.0 + self.L_n * np.array(rows)

    def residual_log(self, Y):
        Y = np.atleast_2d(np.asarray(Y, float))
        out = np.full(len(Y), np.nan + 0j)
        ok = np.all(np.isfinite(Y) & (np.abs(Y) < 700.0), axis=1)
        if ok.any():
            X = np.exp(Y[ok])
            out[ok] = 1.0 + self.L_n * sequence_describing_function(
                self.element, X[:, 1], self.phase(X[:, 0]), self.n)
        return out

    jacobian_log = Balance.jacobian_log


def balance(A, B, C, D, element):
    """The harmonic-balance equation 1 + N(a) L(j omega) = 0 of the loop."""
    return Balance(element.describing_function, frequency_response(A, B, C, D))


def simulate(A, B, C, element, x0, omega, periods=60, steps=400):
    """The loop ``u = -n(C x)`` from ``x0``, exactly sampled with the input held.

    Parameters
    ----------
    omega : float
        Frequency (rad/s) that sets the step: ``2 pi / (omega * steps)`` or
        shorter (see Notes).
    periods, steps : int
        Length of the run in periods of ``omega``, and the fewest steps per period.

    Returns
    -------
    t, y : ndarray
        Time (s) and output.

    Notes
    -----
    Holding ``u`` over a step h delays the element by h/2. Against the
    predicted period that is a phase lag of ``pi / steps`` rad (0.45 degrees
    at 400); against the loop closed through the element's steepest slope k
    (``A - k B C``, fastest mode rho) it is ``rho h / 2``, so h is also kept
    below 0.1/rho. A stiff element (the Dahl law at rest) needs that: at
    400 steps per period the LST friction loop's simulated cycle is 16 %
    fast.
    """
    from ..analysis.sampling import zoh

    A = np.asarray(A, float)
    B = np.asarray(B, float).reshape(A.shape[0], 1)
    c = np.asarray(C, float).ravel()
    h = 2 * np.pi / (omega * steps)
    if element.max_slope > 0:
        rho = np.abs(np.linalg.eigvals(A - element.max_slope * B @ c[None, :])).max()
        if rho > 0:
            h = min(h, 0.1 / rho)
    phi, gamma = zoh(A, B, h)
    g = gamma[:, 0]
    count = int(np.ceil(periods * 2 * np.pi / (omega * h)))
    x = np.asarray(x0, float).copy()
    y = np.empty(count + 1)
    element.reset(float(c @ x))
    for k in range(count + 1):
        y[k] = c @ x
        x = phi @ x - g * element(y[k])
    return h * np.arange(count + 1), y


def loop_matrices(model, params, input_name, output_name):
    """(A, b, c, d) of the model's linear part from the input ``input_name`` to the output
    ``output_name``: the loop the element closes."""
    A, B = model.state_space(params)
    C, D = model.output_matrix(params, [output_name])
    j = list(getattr(model, "INPUT_NAMES", ("u",))).index(input_name)
    return (np.asarray(A, float), np.asarray(B, float)[:, j], np.asarray(C, float)[0],
            float(np.asarray(D, float)[0, j]))


def make_element(spec):
    """The :class:`Element` of a ``design.nonlinearity`` table ({type, its parameters})."""
    spec = dict(spec)
    return Element(spec.pop("type"), spec)


def cycle_state(A, b, element, omega, amplitude, y0):
    """The state at the crest of the predicted cycle, scaled to output ``y0``.

    The linear part driven by the element's first harmonic, u = -N(a) a e^{j omega t}:
    x = Re[(j omega I - A)^-1 b (-N(a) a)], whose output is a at the balance
    (-N L = 1). Starting on the cycle's shape, not on the output alone, keeps the
    start off any equilibrium the output direction may hold (an integrator state).
    """
    N = complex(element.describing_function(np.array([amplitude]))[0])
    M = 1j * omega * np.eye(len(b)) - A
    x = np.linalg.solve(M, b.astype(complex) * (-N * amplitude)).real
    return x * (y0 / amplitude)
