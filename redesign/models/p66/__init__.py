"""Apollo LM P66 rate-of-descent guidance loop (Sorensen 1970, Appendix B).

State (eq. 1 / B.19), one sample per guidance cycle of ``dt`` seconds::

    x_n = [a_c(n-2), dH(n), da(n-1), da(n)]

with ``a_c`` the commanded acceleration, ``dH`` the desired minus the actual
vertical rate and ``da`` the throttle-command acceleration increment.

Derivation (re-done here because the OCR of the seed is damaged):

* The engine responds to a step ``da`` as ``da (1 - exp(-t/tau_e))`` (B.13).
  The average acceleration over one cycle adds the fully developed
  ``a_c(n-2)`` and the partial responses to ``da(n-1)`` (issued ``1 - delta_d``
  cycles before the cycle starts) and ``da(n)`` (issued ``delta_d`` into it)::

      C1 = (1/dt) * integral_{dt-dd}^{2dt-dd} (1 - exp(-t/tau_e)) dt
         = 1 + (tau_e/dt) (exp(-(2dt-dd)/tau_e) - exp(-(dt-dd)/tau_e))
      C2 = (1/dt) * integral_0^{dt-dd} (1 - exp(-t/tau_e)) dt
         = 1 - dd/dt + (tau_e/dt) (exp(-(dt-dd)/tau_e) - 1)

  (B.14). The seed fixes ``dt = 1 s``; these are its integrals written for any
  cycle time, and reduce to them at ``dt = 1``.
* ``dH(n+1) = dH(n) - dt a(n+1) + u - w`` (B.17) and, from B.3-B.11,
  ``da(n+1) = K3 dH(n+1) - (1 + K2)(a(n+1) + K1 da(n))`` (B.18) with
  ``K1 = (delta_d + tau_th)/dt``, ``K2 = Lag/TAUROD``, ``K3 = 1/TAUROD``.
* Substituting gives B.19 with ``d = 1 + K2 + K3 dt`` and
  ``e = C2 d + K1 (1 + K2)``.

The characteristic polynomial ``|zI - F|`` (eq. 3; eq. 4 for ``dt = 1``) is::

    z^4 + (e - 2) z^3 + (1 - 2e + C1 d + C2 K3 dt) z^2
        + (e + d - 2 C1 d + (C1 - C2) K3 dt) z + (C1 d - d + (1 - C1) K3 dt)

Its value at ``z = 1`` is ``K3 dt > 0``: no root ever crosses the unit circle
at ``z = +1``. Every coefficient is affine in ``K2`` and in ``tau_th``.

References
----------
J. A. Sorensen, "Linear Stability Analysis of LM Rate-of-Descent Guidance
Equations", Bellcomm memorandum B70 06074, 1970 (NASA-CR-113075).
"""

import sys

import numpy as np

from ...errors import ParameterError
from ...limits import LIMITS
from ..parameters import Parameter, validate_parameters

TIME, GAIN = LIMITS["time"], LIMITS["gain"]

NAME = "p66"
TITLE = "Apollo LM P66 rate-of-descent guidance loop (Sorensen 1970)"

PARAMETERS = {
    p.name: p
    for p in (
        Parameter("tau_e", 0.3, "s", "descent engine time constant (design value 0.3 s; "
                  "in flight about 0.075 s, Sorensen 1970 p. 3)", 0.0, TIME, True),
        Parameter("delta_d", 0.3, "s", "delay from PIPA read to throttle command "
                  "(nominal 0.3 s)", 0.0, TIME),
        Parameter("tau_th", 0.2, "s", "fixed-memory constant of the thrust "
                  "measurement correction (B.11; nominal 0.2 s)", 0.0, TIME),
        Parameter("taurod", 1.5, "s", "rate-of-descent time constant TAUROD "
                  "(nominal 1.5 s)", 0.0, TIME, True),
        Parameter("lag_over_taurod", 0.4133, "-", "erasable guidance gain "
                  "K2 = Lag/TAUROD (Apollo 11/12 value 0.4133)", -GAIN, GAIN),
        Parameter("dt", 1.0, "s", "guidance cycle (computational period; 1 s)",
                  0.0, TIME, True),
    )
}

#: Order of the closed loop (number of states of B.19).
ORDER = 4


def validate(values):
    """Complete and check a P66 parameter set.

    Parameters
    ----------
    values : dict
        Any subset of :data:`PARAMETERS`.

    Returns
    -------
    dict of str to float

    Raises
    ------
    ParameterError
        Unknown name, invalid value, or ``delta_d > dt`` (the throttle command
        must be issued before the next PIPA read, time line of Appendix B).
    """
    params = validate_parameters(PARAMETERS, values)
    if params["delta_d"] > params["dt"]:
        raise ParameterError(
            f"must be <= dt = {params['dt']:g} s (command issued before the next "
            f"PIPA read); got {params['delta_d']:g}", "delta_d")
    return params


def loop_terms(params, exp=np.exp):
    """The scalar terms K1, K2, K3, C1, C2, d, e of Appendix B.

    Parameters
    ----------
    params : mapping
        ``tau_e, delta_d, tau_th, taurod, lag_over_taurod, dt``; values may be
        floats, numpy arrays (broadcast together), mpmath numbers or CasADi symbols.
    exp : callable
        Exponential matching the value type (``numpy.exp``, ``mpmath.exp`` or
        ``casadi.exp``); its ``expm1`` is taken from the same library.

    Returns
    -------
    dict
        ``K1, K2, K3, C1, C2, d, e`` (eq. B.14, B.18, B.19).
    """
    tau_e, dd, dt = params["tau_e"], params["delta_d"], params["dt"]
    late, lead, gap = exponentials(tau_e, dd, dt, exp, expm1_of(exp))
    K1, K2, K3, C1, C2, d, e = terms(tau_e, dd, dt, params["tau_th"], params["taurod"],
                                     params["lag_over_taurod"], late, lead, gap)
    return {"K1": K1, "K2": K2, "K3": K3, "C1": C1, "C2": C2, "d": d, "e": e}


def expm1_of(exp):
    """``expm1`` of the library whose ``exp`` is given (numpy, mpmath or CasADi)."""
    if exp is np.exp:
        return np.expm1
    for library in ("mpmath", "casadi", "math"):
        module = sys.modules.get(library)
        if module is not None and exp is module.exp:
            return module.expm1
    raise TypeError(f"no expm1 known for {exp!r}")


# The arithmetic of the loop terms and the coefficients, for any value type (floats,
# numpy arrays, CasADi symbols) and compiled as it is by numba for the P66
# verification's Nelder-Mead (:mod:`redesign.analysis.search_kernel`), so both routes
# do the same operations in the same order.

def exponents(tau_e, dd, dt):
    """The arguments of the exponentials of C1 and C2 (B.14): -(dt - dd)/tau_e, the
    decay of the engine response from the command ``da(n-1)`` to the cycle's start,
    then -dt/tau_e, its decay over one cycle."""
    return -(dt - dd) / tau_e, -dt / tau_e


def exponentials(tau_e, dd, dt, exp, expm1):
    """``late = exp(-(dt - dd)/tau_e)``, ``lead = late - 1`` and
    ``gap = exp(-dt/tau_e) - 1``, the last two by ``expm1``: the forms of
    :func:`terms` that do not cancel for a slow engine (``tau_e >> dt``)."""
    a_late, a_gap = exponents(tau_e, dd, dt)
    return exp(a_late), expm1(a_late), expm1(a_gap)


def terms(tau_e, dd, dt, tau_th, taurod, lag_over_taurod, late, lead, gap):
    """(K1, K2, K3, C1, C2, d, e) of :func:`loop_terms`, given the exponentials of
    :func:`exponentials`.

    B.14 written without cancellation: ``C1 = 1 + (tau_e/dt) late gap`` and
    ``C2 = 1 - dd/dt + (tau_e/dt) lead``. The printed differences
    ``exp(-(2dt-dd)/tau_e) - exp(-(dt-dd)/tau_e)`` and ``exp(-(dt-dd)/tau_e) - 1``
    lose every digit in float64 once ``tau_e/dt`` passes about 1e16, where C1 and C2
    tend to 0 (an engine too slow to respond within the cycle).
    """
    K1 = (dd + tau_th) / dt
    K2 = lag_over_taurod
    K3 = 1.0 / taurod
    C1 = 1.0 + tau_e / dt * late * gap
    C2 = 1.0 - dd / dt + tau_e / dt * lead
    d = 1.0 + K2 + K3 * dt
    e = C2 * d + K1 * (1.0 + K2)
    return K1, K2, K3, C1, C2, d, e


def coefficients(C1, C2, K3, d, e, dt):
    """``[1, c1, c2, c3, c4]`` of :func:`characteristic_coefficients` from the terms."""
    k3h = K3 * dt
    return (1.0 + 0.0 * e,
            e - 2.0,
            1.0 - 2.0 * e + C1 * d + C2 * k3h,
            e + d - 2.0 * C1 * d + (C1 - C2) * k3h,
            C1 * d - d + (1.0 - C1) * k3h)


def closed_loop_matrices(params):
    """State-transition and input matrices F, G of eq. (1) / (B.19).

    Parameters
    ----------
    params : mapping
        P66 parameters; array values broadcast, giving stacked matrices.

    Returns
    -------
    F : ndarray, shape (..., 4, 4)
    G : ndarray, shape (..., 4, 2)
        Inputs ``[u, w]``: astronaut rate command and driving disturbance
        (velocity increments per cycle).
    """
    t = {k: np.asarray(v, dtype=float) for k, v in loop_terms(params).items()}
    h = np.asarray(params["dt"], dtype=float)
    shape = np.broadcast_shapes(*(v.shape for v in t.values()), h.shape)
    one = np.ones(shape)
    zero = np.zeros(shape)
    K3 = t["K3"] * one
    F = np.stack([
        np.stack([one, zero, one, zero], -1),
        np.stack([-h * one, one, -h * t["C1"] * one, -h * t["C2"] * one], -1),
        np.stack([zero, zero, zero, one], -1),
        np.stack([-t["d"] * one, K3, -t["C1"] * t["d"] * one, -t["e"] * one], -1),
    ], -2)
    G = np.stack([
        np.stack([zero, zero], -1),
        np.stack([one, -one], -1),
        np.stack([zero, zero], -1),
        np.stack([K3, -K3], -1),
    ], -2)
    return F, G


def characteristic_coefficients(params, exp=np.exp):
    """Coefficients of ``|zI - F|``, highest power first (eq. 3, 4).

    Parameters
    ----------
    params : mapping
        P66 parameters (floats, broadcastable arrays or CasADi symbols).
    exp : callable
        ``numpy.exp`` or ``casadi.exp``.

    Returns
    -------
    list of 5 terms
        ``[1, c1, c2, c3, c4]``; for numpy inputs use :func:`numpy.stack` on
        the last axis, as :func:`characteristic_polynomial` does.
    """
    t = loop_terms(params, exp)
    return list(coefficients(t["C1"], t["C2"], t["K3"], t["d"], t["e"], params["dt"]))


def characteristic_polynomial(params):
    """Stacked numpy coefficients of ``|zI - F|``, shape ``(..., 5)``."""
    coeffs = characteristic_coefficients(
        {k: np.asarray(v, dtype=float) for k, v in params.items()})
    return np.stack(np.broadcast_arrays(*coeffs), axis=-1)


def compiled_radius_search(params, variables, lo, hi, xatol, fatol, maxiter):
    """``x0 -> (x, value)``: Nelder-Mead on the loop's penalised spectral radius over the
    box [lo, hi] in ``variables``, compiled (:func:`redesign.models.p66.kernel.radius_search`;
    the operations of :func:`redesign.design.spectral.penalised_radius`, about 20 times
    cheaper), or None where the variables are not loop inputs. Importing numba and
    compiling cost about 0.7 s on first use."""
    from . import kernel

    return kernel.radius_search(params, variables, lo, hi, xatol, fatol, maxiter)

