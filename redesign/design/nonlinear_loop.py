"""A linear plant in feedback with one of the library's nonlinear elements.

The loop is ``u = -n(y)`` around ``x' = A x + B u``, ``y = C x`` (one input,
one output of a user's model): the nonlinearity ``n`` acts on the output and
its output drives the input. A limit cycle ``y ≈ a sin(omega t)`` satisfies the
harmonic balance ``1 + N(a) L(j omega) = 0`` with ``L(s) = C (sI - A)^-1 B + D``
and ``N`` the describing function (Gelb & Vander Velde 1968, app. B;
:mod:`redesign.analysis.describing`).

Three routes, for the kind to cross-check:

* :func:`balance` - the closed-form describing function and the stacked
  frequency response, for the scan and Newton of :mod:`redesign.analysis.harmonic`;
* :func:`sampled_describing_function` - the element itself driven by a sine
  (memory included: relay switching state, backlash play), its first
  harmonic by the discrete Fourier sum;
* :func:`simulate` - the nonlinear loop in time, exactly sampled (the
  element output held over steps of 1/400 of the predicted period).
"""

import numpy as np

from ..analysis import describing
from ..analysis.harmonic import Balance

#: Element -> (describing function, parameters with defaults, units of the parameters).
ELEMENTS = {
    "saturation": (describing.saturation, {"limit": 1.0, "slope": 1.0}),
    "dead-zone": (describing.dead_zone, {"width": 1.0, "slope": 1.0}),
    "relay": (describing.relay_hysteresis, {"level": 1.0, "hysteresis": 0.0}),
    "coulomb": (describing.coulomb, {"level": 1.0}),
    "backlash": (describing.backlash, {"width": 1.0}),
}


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
        half = 0.5 * p["width"]              # backlash: the play operator
        self.play = min(max(self.play, y - half), y + half)
        return self.play


def sampled_describing_function(element, amplitude, points=4096):
    """N(a) of the element driven by ``a sin(theta)``: its first harmonic over the
    second of two periods (the first settles the memory), divided by ``a``."""
    out = np.empty(len(np.atleast_1d(amplitude)), complex)
    theta = 2 * np.pi * np.arange(2 * points) / points
    for i, a in enumerate(np.atleast_1d(amplitude)):
        element.reset(0.0)
        y = np.array([element(v) for v in a * np.sin(theta)])[points:]
        t = theta[points:]
        b1 = 2.0 * np.mean(y * np.sin(t))
        a1 = 2.0 * np.mean(y * np.cos(t))
        out[i] = (b1 + 1j * a1) / a
    return out


def frequency_response(A, B, C, D):
    """omega (rad/s, array) -> L(j omega) = C (j omega I - A)^-1 B + D (SISO)."""
    A = np.asarray(A, float)
    b = np.asarray(B, float).ravel()
    c = np.asarray(C, float).ravel()
    d = float(np.asarray(D, float).ravel()[0]) if np.size(D) else 0.0
    n = A.shape[0]

    def response(omega):
        s = 1j * np.asarray(omega, float)
        M = s[..., None, None] * np.eye(n) - A
        rhs = np.broadcast_to(b, M.shape[:-1])[..., None]
        return np.linalg.solve(M, rhs)[..., 0] @ c + d
    return response


def balance(A, B, C, D, element):
    """The harmonic-balance equation 1 + N(a) L(j omega) = 0 of the loop."""
    return Balance(element.describing_function, frequency_response(A, B, C, D))


def simulate(A, B, C, element, x0, omega, periods=60, steps=400):
    """The loop ``u = -n(C x)`` from ``x0``, exactly sampled with the input held.

    Parameters
    ----------
    omega : float
        Frequency (rad/s) that sets the step: ``2 pi / (omega * steps)``.
    periods, steps : int
        Length of the run in periods of ``omega``, and steps per period.

    Returns
    -------
    t, y : ndarray
        Time (s) and output.

    Notes
    -----
    Holding ``u`` over a step delays the element by half a step, a phase lag
    of ``pi / steps`` rad (0.45 degrees): far below the describing function's
    own approximation.
    """
    from ..analysis.sampling import zoh

    A = np.asarray(A, float)
    B = np.asarray(B, float).reshape(A.shape[0], 1)
    c = np.asarray(C, float).ravel()
    h = 2 * np.pi / (omega * steps)
    phi, gamma = zoh(A, B, h)
    g = gamma[:, 0]
    count = periods * steps
    x = np.asarray(x0, float).copy()
    y = np.empty(count + 1)
    element.reset(float(c @ x))
    for k in range(count + 1):
        y[k] = c @ x
        x = phi @ x - g * element(y[k])
    return h * np.arange(count + 1), y
