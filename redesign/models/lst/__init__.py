"""Large Space Telescope, single axis, simplified 4th-order model (Kuo & Singh 1974).

State (eq. 2-1 ... 2-3, 4-1 ... 4-3)::

    x = [theta_V, omega_V, x3, x4]

with ``theta_V`` the vehicle attitude (rad), ``omega_V`` its rate (rad/s), and
x3, x4 the CMG gimbal states of the PI gimbal-rate loop (x3 the gimbal rate,
x4 = J_G times the gimbal acceleration; chapter 7 of the seed)::

        [0  1  0       0     ]       [ 0 ]
    A = [0  0  H/J_V   0     ]   B = [ 0 ]
        [0  0  0       1/J_G ]       [ 0 ]
        [0  0  -K_I   -K_p/J_G]      [K_I]

Control ``u = chi - G x`` (eq. 2-4) with ``G = [K0, K1, K2, K3]``; ``chi`` is
the command (``chi = 5e-8 K0`` gives theta_V -> 5e-8 rad, chapter 3).

The nonlinear loop with CMG gimbal friction T_GF (chapters 1, 7) uses the
5-state plant of :func:`friction_plant`; with T_GF = 0 it is the model above.

References
----------
B. C. Kuo and G. Singh, *Modern Sampled-Data Control Theory: Design of the
Large Space Telescope*, NASA CR-2457, 1974, chapters 2-4.
"""

import numpy as np

from ...limits import LIMITS
from ..parameters import Parameter, validate_parameters

PARAMETER = LIMITS["parameter"]

NAME = "lst"
TITLE = "Large Space Telescope, single axis, 4th-order linear model (Kuo & Singh 1974)"

PARAMETERS = {
    p.name: p
    for p in (
        Parameter("j_v", 1e5, "slug ft^2", "vehicle inertia J_V (chapter 3 data list)",
                  0.0, PARAMETER, True),
        Parameter("j_g", 2.1, "slug ft^2", "CMG gimbal inertia J_G", 0.0, PARAMETER, True),
        Parameter("k_p", 216.0, "ft lb s/rad", "gimbal-rate loop proportional gain K_p",
                  0.0, PARAMETER),
        Parameter("k_i", 9700.0, "ft lb/rad", "gimbal-rate loop integral gain K_I",
                  0.0, PARAMETER, True),
        Parameter("h", 600.0, "ft lb s", "CMG angular momentum H", 0.0, PARAMETER, True),
        Parameter("t_gfo", 0.1, "ft lb", "CMG gimbal Coulomb friction level T_GFO of the Dahl "
                  "law (chapter 7; used only by the friction loop)", 0.0, PARAMETER, True),
    )
}

ORDER = 4
STATE_NAMES = ("theta_v", "omega_v", "x3", "x4")
OUTPUTS = STATE_NAMES
STATES = STATE_NAMES
INPUTS = 1
INPUT_NAMES = ("u",)
#: Units of the states (x3 = omega_G, x4 = J_G omega_G', eq. 2-4).
UNITS = {"theta_v": "rad", "omega_v": "rad/s", "x3": "rad/s", "x4": "ft lb"}
#: Closed-loop poles of the chapter 2 placement design (Kuo & Singh 1974, Table 2-2).
DEFAULT_POLES = [[-500.0, 0.0], [-10.0, 0.0], [-4.0, 4.0], [-4.0, -4.0]]
#: States the seed's sampled-loop simulations feed back (theta_V, omega_V: ch. 4).
SIMULATED_FEEDBACK = 2
#: Step of theta_V in the chapter 3 responses, rad (Kuo & Singh 1974, ch. 3: 5e-8 rad).
STEP_OUTPUT = 5e-8

#: Continuous-data control laws of chapter 4: (G(0), E(0), source).
CONTROL_LAWS = {
    "A": ([5758.0, 1371.0, 0.0, 0.0], 5758.0,
          "Kuo & Singh 1974, ch. 4, control law A: classical design, damping 0.707 [1]"),
    "B": ([5773.0, 2032.0, 0.97, 0.04], 5773.0,
          "Kuo & Singh 1974, ch. 4, control law B: eigenvalue assignment "
          "(Table 2-2, poles -500, -10, -4 +/- j4)"),
    "C": ([7071.0, 5220.0, 10.6, 0.99], 7071.0,
          "Kuo & Singh 1974, ch. 4, control law C: linear regulator "
          "(Table 2-1, Q = diag(5e7, 5000, 1, 1))"),
}


def validate(values):
    """Complete and check an LST parameter set (see :data:`PARAMETERS`)."""
    return validate_parameters(PARAMETERS, values)


def state_space(params):
    """Matrices A (4x4) and B (4x1) of eq. 2-2, 2-3.

    Parameters
    ----------
    params : mapping
        ``j_v, j_g, k_p, k_i, h`` (floats).

    Returns
    -------
    A : ndarray, shape (4, 4)
    B : ndarray, shape (4, 1)
    """
    j_v, j_g, k_p, k_i, h = (float(params[k]) for k in ("j_v", "j_g", "k_p", "k_i", "h"))
    A = np.array([[0.0, 1.0, 0.0, 0.0],
                  [0.0, 0.0, h / j_v, 0.0],
                  [0.0, 0.0, 0.0, 1.0 / j_g],
                  [0.0, 0.0, -k_i, -k_p / j_g]])
    B = np.array([[0.0], [0.0], [0.0], [k_i]])
    return A, B


def output_matrix(params, names):
    """C and D measuring the states ``names`` (from :data:`STATE_NAMES`; D = 0)."""
    C = np.eye(ORDER)[[STATE_NAMES.index(name) for name in names]]
    return C, np.zeros((len(names), 1))


def sampling_period(params):
    """None: the LST model is continuous (sampled models come from :mod:`redesign.analysis.sampling`)."""
    return None


def control_law(name):
    """Gain row G (shape (1, 4)), feed-forward E and source of control law A, B or C."""
    G, E, source = CONTROL_LAWS[name]
    return np.array([G]), E, source


FRICTION_STATES = ("theta_v", "omega_v", "theta_g", "omega_g", "z")


def friction_plant(params):
    """The plant with the gimbal friction torque T_GF as a second input.

    State ``[theta_V, omega_V, theta_G, omega_G, z]`` with z = K_I int(u - omega_G) dt
    the integral part of the gimbal torque motor, T_M = z - K_p omega_G::

        theta_V' = omega_V,   omega_V' = (H/J_V) omega_G,   theta_G' = omega_G,
        J_G omega_G' = T_M - T_GF,   z' = K_I (u - omega_G).

    Parameters
    ----------
    params : mapping
        ``j_v, j_g, k_p, k_i, h`` of :data:`PARAMETERS`.

    Returns
    -------
    A : ndarray, shape (5, 5)
    B : ndarray, shape (5, 2)
        Columns: u (rad/s command) and T_GF (ft lb).

    Notes
    -----
    With T_GF = 0, (omega_G, J_G omega_G') is the state (x3, x4) of
    :func:`state_space`, so the two models have the same transfer u -> theta_V.
    """
    j_v, j_g, k_p, k_i, h = (float(params[k]) for k in ("j_v", "j_g", "k_p", "k_i", "h"))
    A = np.zeros((5, 5))
    A[0, 1] = 1.0
    A[1, 3] = h / j_v
    A[2, 3] = 1.0
    A[3, 3], A[3, 4] = -k_p / j_g, 1.0 / j_g
    A[4, 3] = -k_i
    B = np.zeros((5, 2))
    B[4, 0] = k_i
    B[3, 1] = -1.0 / j_g
    return A, B


def friction_momentum(params):
    """Row w with w s = omega_V - (H/J_V) theta_G, conserved by the friction loop (w A = 0, w B = 0).

    The total angular momentum J_V omega_V - H theta_G does not change under
    internal torques, so every loop built on :func:`friction_plant` has an
    eigenvalue 0 (1 when sampled) along it, whatever the gains. The Dahl
    element sees only increments of theta_G, so the level of this constant
    does not matter to the friction; stability is decided on w s = 0.
    """
    return np.array([0.0, 1.0, -float(params["h"]) / float(params["j_v"]), 0.0, 0.0])


def friction_feedback(params, G):
    """The law u = chi - G x of the 4-state model, written on the friction plant's state.

    x4 = J_G omega_G' = z - K_p omega_G - T_GF, so ``u = chi - L s + k_f T_GF``.

    Returns
    -------
    L : ndarray, shape (5,)
    k_f : float
        Gain on T_GF (= K3: the gimbal acceleration feeds the friction torque through).
    """
    K0, K1, K2, K3 = (float(g) for g in np.ravel(G))
    return np.array([K0, K1, 0.0, K2 - K3 * float(params["k_p"]), K3]), K3


def friction_loop(params, G):
    """The closed loop seen by the friction element: theta_G in response to -T_GF.

    Returns ``(A_cl, b, c)`` with  s' = A_cl s + b (-T_GF),  theta_G = c s.
    """
    A, B = friction_plant(params)
    L, k_f = friction_feedback(params, G)
    A_cl = A - np.outer(B[:, 0], L)
    b = -(B[:, 1] + B[:, 0] * k_f)
    return A_cl, b, np.eye(5)[2]


def sampled_friction_loop(params, G, periods):
    """The loop of :func:`friction_loop` with both samplers (controller and T_GF), ZOH.

    Parameters
    ----------
    periods : ndarray, shape (k,)
        Sampling periods T, s.

    Returns
    -------
    Phi_cl : ndarray, shape (k, 5, 5)
    gamma : ndarray, shape (k, 5)
        s(k+1) = Phi_cl s(k) + gamma (-T_GF(k)).
    c : ndarray, shape (5,)
        theta_G = c s.
    """
    from ...analysis.sampling import zoh_stack

    A, B = friction_plant(params)
    L, k_f = friction_feedback(params, G)
    phi, theta = zoh_stack(A, B, periods)
    Phi_cl = phi - theta[:, :, :1] * L[None, None, :]
    gamma = -(theta[:, :, 1] + theta[:, :, 0] * k_f)
    return Phi_cl, gamma, np.eye(5)[2]


def spring_loop(params, G, stiffness, samplers, periods=None):
    """The friction loop with T_GF replaced by the spring T_GF = k theta_G.

    Parameters
    ----------
    stiffness : float
        k, ft lb/rad (gamma T_GFO^2: the Dahl law's small-amplitude slope; 0: no friction).
    samplers : {0, 1, 2}
        0: continuous, s' = F s; 1: controller sampled (the spring acts inside the ZOH
        plant); 2: the spring torque is sampled and held too.
    periods : array_like, shape (k,)
        Sampling periods, s (samplers 1, 2).

    Returns
    -------
    ndarray, shape (5, 5) for samplers = 0, else (k, 5, 5) with s(k+1) = F s(k).
    """
    from ...analysis.sampling import zoh_stack

    k = float(stiffness)
    A, B = friction_plant(params)
    L, k_f = friction_feedback(params, G)
    c = np.eye(5)[2]
    if samplers == 0:
        return A - np.outer(B[:, 0], L) + np.outer(B[:, 0] * k_f + B[:, 1], k * c)
    periods = np.atleast_1d(np.asarray(periods, float))
    if samplers == 2:
        phi, theta = zoh_stack(A, B, periods)
        return (phi - theta[:, :, :1] * L[None, None, :]
                + (theta[:, :, 0] * k_f + theta[:, :, 1])[:, :, None] * (k * c)[None, None, :])
    phi, theta = zoh_stack(A + np.outer(B[:, 1], k * c), B[:, :1], periods)
    return phi - theta * (L + k_f * k * c)[None, None, :]
