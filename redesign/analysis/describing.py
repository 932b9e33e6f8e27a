"""Describing functions: the Dahl friction law, its sampled (discrete) form, standard elements.

Conventions: the element is driven by ``x = A cos(psi)`` (continuous) or by
the samples ``x_k = A cos(2 pi k / n + phi)`` (discrete); its describing
function is the complex ratio of the fundamental of the steady output to that
of the input, so a phase lead has a positive imaginary part.

The Dahl law (Dahl 1968; Kuo & Singh 1974, chapter 7) relates the friction
torque T to the angle theta driving it::

    dT/dtheta = gamma (T0 - T sgn(theta'))^2

without normalisation: the initial stiffness is gamma T0^2 (ft lb/rad) and T
tends to T0 (ft lb) for large displacements. It is rate independent, so N
depends on the amplitude only, and every branch has a closed form (see
:func:`dahl_branch`).

References
----------
P. R. Dahl, "A solid friction model", Aerospace Corp. TOR-0158(3107-18)-1, 1968.
B. C. Kuo and G. Singh, NASA CR-2457, 1974, chapter 7 (eq. 7-1, 7-2, 7-14, 7-15).
A. Gelb and W. E. Vander Velde, *Multiple-Input Describing Functions and
Nonlinear System Design*, McGraw-Hill, 1968, appendix B (standard elements).
"""

import numpy as np

from ..errors import ParameterError


def _positive(name, value):
    value = np.asarray(value, float)
    if not np.all(np.isfinite(value)) or np.any(value <= 0):
        raise ParameterError(f"{name} must be finite and > 0; got {value}")
    return value


def dahl_peak(A, gamma, t0):
    """Peak torque T_m of the steady Dahl loop at input amplitude A.

    The rising branch from (-A, -T_m) must reach (A, T_m):
    1/(T0 - T_m) = 2 gamma A + 1/(T0 + T_m), i.e. gamma A T_m^2 + T_m - gamma A T0^2 = 0.

    Parameters
    ----------
    A : float or ndarray
        Input amplitude, rad (> 0).
    gamma : float
        Dahl coefficient, 1/(ft lb rad) (> 0).
    t0 : float
        Coulomb level T_GFO, ft lb (> 0).

    Returns
    -------
    ndarray
        T_m in ft lb, 0 < T_m < t0.
    """
    A = _positive("amplitude A", A)
    gamma, t0 = float(_positive("gamma", gamma)), float(_positive("T_GFO", t0))
    g = gamma * A
    # The root written without cancellation: 2 g t0^2 / (1 + sqrt(1 + 4 g^2 t0^2)).
    return 2.0 * g * t0 ** 2 / (1.0 + np.sqrt(1.0 + 4.0 * g * g * t0 * t0))


def dahl_branch(theta, A, gamma, t0, rising):
    """Friction torque on the steady loop of amplitude A at angle theta (ft lb).

    Rising branch (theta' > 0), from (-A, -T_m): T = T0 - 1/(gamma (theta + A) + 1/(T0 + T_m));
    the falling branch is its point reflection T(theta) = -T_rising(-theta).
    """
    A = np.asarray(A, float)
    c = 1.0 / (t0 + dahl_peak(A, gamma, t0))
    up = t0 - 1.0 / (gamma * (theta + A) + c)
    down = -(t0 - 1.0 / (gamma * (A - theta) + c))
    return np.where(rising, up, down)


def dahl(A, gamma, t0):
    """Continuous describing function N(A) of the Dahl law, closed form.

    With tau = T_m/T0 and r = sqrt(T0^2 - T_m^2) (:func:`dahl_peak`), integrating the
    branches of :func:`dahl_branch` against e^{-j psi} gives::

        Re N = 2 T_m^2 / (gamma A^2 r (T0 + r)),
        Im N = (4 T0/(pi A)) (1 - (1 - tau^2) atanh(tau)/tau)
             = (4 T0/(pi A)) sum_{k>=1} 2 tau^{2k}/(4k^2 - 1).

    Re N is the mean stiffness (-> gamma T0^2 as A -> 0); Im N > 0 is the loop
    area, a lead (for large A the torque follows the rate: N -> 4 j T0/(pi A)).
    Both forms avoid the cancellation of the textbook expression at small
    gamma A T0; the series is used for tau < 0.3 (its 12 terms then reach 1e-17).

    Parameters
    ----------
    A : float or ndarray
        Amplitude of theta, rad.
    gamma, t0 : float
        As in :func:`dahl_peak`.

    Returns
    -------
    complex ndarray, ft lb/rad
    """
    A = _positive("amplitude A", A)
    tm = dahl_peak(A, gamma, t0)
    tau = tm / t0
    r = np.sqrt((t0 - tm) * (t0 + tm))
    real = 2.0 * tm ** 2 / (gamma * A ** 2 * r * (t0 + r))
    k = np.arange(1, 13)
    small = tau < 0.3
    t = np.where(small, tau, 0.0)[..., None]
    series = (2.0 * t ** (2 * k) / (4.0 * k * k - 1.0)).sum(axis=-1)
    big = np.where(small, 0.5, tau)
    direct = 1.0 - (1.0 - big ** 2) * np.arctanh(big) / big
    imag = 4.0 * t0 / (np.pi * A) * np.where(small, series, direct)
    return real + 1j * imag


def dahl_quadrature(A, gamma, t0, nodes=64):
    """N(A) of the Dahl law by Gauss-Legendre quadrature of the rising branch (cross-check).

    N = -(2/(pi A)) int_0^pi T_rising(-A cos s) e^{-js} ds (half-wave symmetry). The
    integrand is analytic on [0, pi], so the rule converges geometrically.
    """
    A = np.atleast_1d(_positive("amplitude A", A))
    x, w = np.polynomial.legendre.leggauss(nodes)
    s = (x + 1.0) * np.pi / 2.0
    w = w * np.pi / 2.0
    theta = -A[:, None] * np.cos(s)
    y = dahl_branch(theta, A[:, None], gamma, t0, True)
    return -(2.0 / (np.pi * A)) * (y * np.exp(-1j * s) * w).sum(axis=1)


def sampled_ratio(y, x):
    """Ratio of the fundamentals (DFT bin 1) of one period of output and input samples.

    Parameters
    ----------
    y, x : ndarray, shape (..., n)
        Steady output and input at t = kT, k = 0..n-1.
    """
    n = x.shape[-1]
    e = np.exp(-2j * np.pi * np.arange(n) / n)
    return (y * e).sum(axis=-1) / (x * e).sum(axis=-1)


def dahl_discrete(A, phi, n, gamma, t0):
    """Discrete describing function N(A, phi, n) of the Dahl law (eq. 7-15).

    The element is driven by the continuous sinusoid A cos(omega t + phi) with
    omega T = 2 pi / n; its steady output is sampled at t = kT. N is the ratio of
    the fundamentals of the output and input sample sequences
    (:func:`sampled_ratio`; for n >= 3 the input's is n A e^{j phi}/2).

    Parameters
    ----------
    A : float or ndarray
        Amplitude, rad (> 0).
    phi : float
        Phase of the input relative to the sampling instants, rad.
    n : int
        Order of the oscillation (period nT), >= 2. For n = 2, phi must not be an odd
        multiple of pi/2 (the input samples would vanish).
    gamma, t0 : float
        As in :func:`dahl_peak`.

    Returns
    -------
    complex ndarray
    """
    n = check_order(n)
    A = np.asarray(_positive("amplitude A", A))
    psi = 2.0 * np.pi * np.arange(n) / n + float(phi)
    x = np.cos(psi)
    if n == 2 and abs(x[0]) < 1e-12:
        raise ParameterError("n = 2 with phi = +/-90 deg: the input samples are all zero")
    theta = A[..., None] * x
    rising = np.sin(psi) < 0.0
    y = dahl_branch(theta, A[..., None], gamma, t0, rising)
    return sampled_ratio(y, theta)


def check_order(n):
    """The order of a discrete oscillation as an int >= 2, or ParameterError."""
    if isinstance(n, bool) or int(n) != n or n < 2:
        raise ParameterError(f"order n must be an integer >= 2; got {n}")
    return int(n)


def phi_range(n):
    """Range of phi (rad) that gives distinct N(A, phi, n): 2 pi/n for even n, pi/n for odd n.

    (Chapter 7.4: shifting phi by 2 pi/n relabels the samples; for odd n the
    half-wave symmetry of the element maps phi + pi/n onto phi.)
    """
    n = check_order(n)
    return 2.0 * np.pi / n if n % 2 == 0 else np.pi / n


class DahlElement:
    """The Dahl law as a stateful element of exact steps, for time-domain use.

    ``step(theta)`` moves the angle to ``theta`` along the branch of the direction of
    motion (the closed form of :func:`dahl_branch` in increments) and returns the
    torque. Calling the instance does the same, so it serves as a
    ``control.describing_function`` nonlinearity.
    """

    def __init__(self, gamma, t0, theta=0.0, torque=0.0):
        self.gamma, self.t0 = float(gamma), float(t0)
        self.theta, self.torque = float(theta), float(torque)

    def step(self, theta):
        d = float(theta) - self.theta
        if d > 0:
            self.torque = self.t0 - 1.0 / (self.gamma * d + 1.0 / (self.t0 - self.torque))
        elif d < 0:
            self.torque = -self.t0 + 1.0 / (-self.gamma * d + 1.0 / (self.t0 + self.torque))
        self.theta = float(theta)
        return self.torque

    __call__ = step

    def _isstatic(self):
        return False


# Standard elements (Gelb & Vander Velde 1968, app. B); amplitude A > 0.

def saturation(A, limit=1.0, slope=1.0):
    """Saturation y = slope * clip(x, -limit, limit); real N."""
    A = _positive("amplitude A", A)
    r = np.minimum(limit / A, 1.0)
    return slope * (2.0 / np.pi) * (np.arcsin(r) + r * np.sqrt(1.0 - r * r))


def dead_zone(A, width=1.0, slope=1.0):
    """Dead zone of half-width ``width``: y = slope (x - width sgn x) outside it; real N."""
    return slope - saturation(A, width, slope)


def relay_hysteresis(A, level=1.0, hysteresis=0.0):
    """Relay of output +/-``level`` switching at x = +/-``hysteresis``; N = 0 for A <= hysteresis.

    N = 4 level/(pi A) (sqrt(1 - (h/A)^2) - j h/A): a lag.
    """
    A = _positive("amplitude A", A)
    r = np.minimum(hysteresis / A, 1.0)
    n = 4.0 * level / (np.pi * A) * (np.sqrt(1.0 - r * r) - 1j * r)
    return np.where(A > hysteresis, n, 0.0 + 0.0j)


def coulomb(A, level=1.0):
    """Coulomb friction y = level sgn(x) of its input x (a velocity): N = 4 level/(pi A)."""
    return relay_hysteresis(A, level, 0.0)


def backlash(A, width=1.0):
    """Backlash (play) of total width ``width``, unit slope; N = 0 for A <= width/2.

    With r = 1 - width/A:  Re N = (1/2 + (asin r + r sqrt(1 - r^2))/pi),
    Im N = -(2 width/A - (width/A)^2)/pi.
    """
    A = _positive("amplitude A", A)
    b = np.minimum(width / A, 2.0)
    r = 1.0 - b
    re = 0.5 + (np.arcsin(r) + r * np.sqrt(1.0 - r * r)) / np.pi
    n = re - 1j * (2.0 * b - b * b) / np.pi
    return np.where(A > width / 2.0, n, 0.0 + 0.0j)
