"""The LST friction loop as harmonic-balance equations (Kuo & Singh 1974, chapter 7).

The Dahl element (:mod:`redesign.analysis.describing`) sees theta_G; the
linear part is G = theta_G/(-T_GF) of the LST loop under a control law
(:func:`redesign.models.lst.friction_loop`), continuous (eq. 7-1) or with
both samplers (eq. 7-15, z = e^{j 2 pi/n}).
"""

import math

import numpy as np

from ...analysis import describing
from ...analysis.harmonic import Balance
from ...analysis.sampling import SampledResponse, response_at
from .. import lst
from ...limits import LIMITS


def continuous_response(params, G):
    """omega (rad/s, array) -> G(j omega) = theta_G/(-T_GF) of the continuous loop, rad/(ft lb)."""
    A_cl, b, c = lst.friction_loop(params, G)
    return lambda w: response_at(A_cl, b, c, 1j * np.asarray(w, float))


def sampled_loop(params, G):
    """The two-sampler loop's response G(T, z = e^{j 2 pi/n}) = theta_G/(-T_GF) (rad/(ft lb))
    as a :class:`~redesign.analysis.sampling.SampledResponse`: the matrices Phi_cl(T),
    gamma(T) computed once per sampling period."""
    return SampledResponse(lambda T: lst.sampled_friction_loop(params, G, T)[:2], np.eye(5)[2])


def sampled_response(params, G, n):
    """T (s, array) -> G(T, z = e^{j 2 pi/n}) of the two-sampler loop, rad/(ft lb)."""
    return sampled_loop(params, G).response(n)


def continuous_balance(params, G, gamma):
    """1 + N(A) G(j omega) = 0 (eq. 7-1) for the LST loop under gains G."""
    t0 = float(params["t_gfo"])
    return Balance(lambda A: describing.dahl(A, gamma, t0), continuous_response(params, G))


def discrete_balance(params, G, gamma, n, phi, loop=None):
    """1 + N(A, phi, n) G(T, n) = 0 (eq. 7-15), two samplers, phi in rad.

    ``loop``: a :func:`sampled_loop` of the same params and G to share between calls.
    """
    t0 = float(params["t_gfo"])
    loop = loop or sampled_loop(params, G)
    return Balance(lambda A: describing.dahl_discrete(A, phi, n, gamma, t0), loop.response(n))


def small_amplitude_stiffness(params, gamma):
    """Slope of the Dahl law at T_GF = 0: gamma T_GFO^2 (ft lb/rad), the limit of N as A -> 0."""
    return float(gamma) * float(params["t_gfo"]) ** 2


def linearised_radius(params, G, stiffness, periods, samplers):
    """Largest closed-loop root modulus with the friction replaced by a spring T_GF = k theta_G.

    k = gamma T0^2 (:func:`small_amplitude_stiffness`) is the small-amplitude loop,
    k = 0 the loop whose friction has saturated (large amplitudes, N -> 0).

    Parameters
    ----------
    stiffness : float
        k, ft lb/rad.
    periods : array_like
        Sampling periods, s.
    samplers : {1, 2}
        2: the held friction torque, s(k+1) = (Phi_cl - k gamma c^T) s(k);
        1: the spring acts continuously inside the ZOH plant.

    Returns
    -------
    ndarray, shape (len(periods),)
        The conserved momentum mode (eigenvalue 1) is left out.
    """
    F = lst.spring_loop(params, G, stiffness, samplers, periods)
    Q = momentum_free_basis(params)
    return np.abs(np.linalg.eigvals(Q.T @ F @ Q)).max(axis=1)


def sector_radius(params, G, gamma, periods, samplers, points=21):
    """Largest radius over the springs k in [0, gamma T0^2] (the range of the real part of N).

    Returns
    -------
    radius : ndarray, shape (len(periods),)
    worst_k : ndarray
        The k (ft lb/rad) that attains it at each period.
    """
    ks = np.linspace(0.0, small_amplitude_stiffness(params, gamma), points)
    radii = np.stack([linearised_radius(params, G, k, periods, samplers) for k in ks])
    return radii.max(axis=0), ks[radii.argmax(axis=0)]


def momentum_free_basis(params):
    """Orthonormal basis of w s = 0 (:func:`redesign.models.lst.friction_momentum`), 5 x 4.

    The subspace is invariant under every friction-loop matrix, so Q^T F Q holds all
    eigenvalues but the conserved one.
    """
    from scipy.linalg import null_space

    return null_space(lst.friction_momentum(params)[None, :])


def linearised_poles(params, G, gamma):
    """Poles of the continuous small-amplitude loop without the conserved mode (1/s)."""
    F = lst.spring_loop(params, G, small_amplitude_stiffness(params, gamma), 0)
    Q = momentum_free_basis(params)
    return np.linalg.eigvals(Q.T @ F @ Q)


def simulation_length(params, G, gamma, t_end):
    """``t_end`` or longer: 5 time constants and 8 periods of the slowest small-amplitude mode
    (s), so that the last quarter of the run can tell decay from a sustained cycle."""
    poles = linearised_poles(params, G, gamma)
    slow = poles[np.argmin(-poles.real)]
    need = 5.0 / max(-slow.real, 1e-3)
    if abs(slow.imag) > 0:
        need = max(need, 8 * 2 * math.pi / abs(slow.imag))
    return float(min(max(t_end, need), LIMITS["time"]))
