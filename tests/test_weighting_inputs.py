"""The weighting of the state-matching redesign for several inputs, against other routes."""

import json

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from redesign.design.weighting import inputs as wi
from redesign.design.digital import redesign_matrices
from redesign.design.weighting.polish import polished_weighting

from conftest import solved

#: The DC-motor servo of dc-motor-optimal-h (one input) and its LQR law.
MOTOR_A = np.array([[0, 1, 0], [0, -0.5, 2.0], [0, -4.0, -20.0]])
MOTOR_B = np.array([[0], [0], [10.0]])
MOTOR_G0 = np.array([[9.99999999999999, 4.269657522430364, 0.5899542484322242]])


def _plant():
    """A, B, G0 of aircraft-lateral-optimal-h, loaded (not solved)."""
    import redesign

    problem = redesign.load("aircraft-lateral-optimal-h")
    A, B = problem.model.state_space(problem.model_params)
    return A, B, np.array(problem.design["laws"][0][0])


def _aircraft(solved_problem):
    """(problem, result, A, B, G0) of aircraft-lateral-optimal-h (the tests pass
    ``solved(...)`` themselves: the fixture groups tests by that call)."""
    problem, result = solved_problem
    A, B = problem.model.state_space(problem.model_params)
    return problem, result, A, B, np.array(problem.design["laws"][0][0])


def test_one_input_through_the_general_route_reaches_the_hyperplane_optimum():
    """dc-motor-optimal-h at T = 0.2 s: the frame of P theta = I, IPOPT on the rational
    conditions and the 50-digit polish give the triple root that the single-input
    route and an independent 4 x 4 determinant give, r = 0.13916843015 (its
    reference, 1e-9: the bisection's and the polish's resolution).

    The determinant, here: (z - r)^3 is reachable iff its coefficients lie in the range
    of the single-input characteristic map L (4 x 3), i.e. det [L, coeffs((z - r)^3)] = 0,
    a cubic in r interpolated from four values; its least positive root is r."""
    from redesign.design.weighting import characteristic_map

    T, cap = 0.2, 20.0
    mats = redesign_matrices(MOTOR_A, MOTOR_B, MOTOR_G0, T)
    L = characteristic_map(mats)
    nodes = np.array([0.0, 0.1, 0.2, 0.3])
    cubic = np.polyfit(nodes, [np.linalg.det(np.column_stack([L, np.poly([r] * 3)]))
                               for r in nodes], 3)
    roots = np.roots(cubic)
    r_det = min(z.real for z in roots if abs(z.imag) < 1e-12 and z.real > 0)
    assert r_det == pytest.approx(0.13916843015, abs=1e-9)
    frame = wi.WeightingFrame(mats["theta"], mats["D"])
    Z, rho = wi.admissible_sample(frame, mats, cap, 4000, seed=1)
    starts = [Z[i] for i in np.argsort(rho)[:4]]
    res = wi.minimise_weighting(frame, [mats], cap, starts)
    pol = polished_weighting(MOTOR_A, MOTOR_B, MOTOR_G0, T, res["H"], cap)
    assert pol["structure"] == "real root at z = +r x3"
    assert pol["limit"] == pytest.approx(0.13916843015, abs=1e-9)
    assert pol["G_W"][0, 0] == pytest.approx(17.439853, abs=1e-5)


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(-3, 3), min_size=4, max_size=4),
       st.lists(st.floats(-2, 2), min_size=8, max_size=8))
def test_gains_depend_on_the_row_space_of_h_only(factor, z):
    """G_W = (H theta)^-1 H D is unchanged by a left factor of H, and the frame's
    coordinates of a weighting give it back (aircraft model, T = 0.1 s)."""
    A, B, G0 = _plant()
    mats = redesign_matrices(A, B, G0, 0.1)
    frame = wi.WeightingFrame(mats["theta"], mats["D"])
    H = frame.weighting(np.asarray(z[:frame.size]))
    F = np.array(factor).reshape(2, 2)
    if abs(np.linalg.det(F)) < 1e-2:
        F = F + 2 * np.eye(2)
    G = wi.gains(H[None], mats["theta"], mats["D"])[0]
    G_left = wi.gains((F @ H)[None], mats["theta"], mats["D"])[0]
    G_orth = wi.gains(wi.orthonormal_rows(H)[None], mats["theta"], mats["D"])[0]
    scale = np.abs(G).max()
    assert np.abs(G_left - G).max() <= 1e-9 * scale  # cond(F) up to ~1e3 times eps
    assert np.abs(G_orth - G).max() <= 1e-9 * scale
    assert np.allclose(frame.coordinates(F @ H, mats["theta"]), z[:frame.size], atol=1e-8)


def test_hit_and_run_samples_stay_inside_and_spread_over_a_triangle():
    """The triangle y1, y2 >= 0, y1 + y2 <= 1: every sample inside, the sample mean
    at the centroid (1/3, 1/3) within 0.02 (4000 correlated samples; a point
    stuck at the Chebyshev centre, (0.29, 0.29), would fail)."""
    A_ub = np.array([[-1.0, 0.0], [0.0, -1.0], [1.0, 1.0]])
    b_ub = np.array([0.0, 0.0, 1.0])
    Y = wi.polytope_samples(A_ub, b_ub, 4000, seed=0)
    assert Y.shape == (4000, 2)
    assert np.all(Y @ A_ub.T <= b_ub + 1e-12)
    assert np.allclose(Y.mean(axis=0), [1 / 3, 1 / 3], atol=0.02)
    assert wi.polytope_samples(A_ub, np.array([0.0, 0.0, -1.0]), 10).shape == (0, 2)


@pytest.mark.slow  # a long named problem (conftest.LONG_PROBLEMS)
def test_two_input_export_rebuilt_from_json_with_python_control():
    """aircraft-lateral-optimal-h: from the JSON export alone, with phi and theta from
    control.c2d and D from scipy's expm, the exported H and G_W satisfy the
    weighted matching condition H theta G_W = H D (eq. 5-3, to 1e-9), every
    |G_W| is within the limit, and the eigenvalues of phi - theta G_W give the
    reported radius within the float64 resolution of its quadruple root."""
    import control
    from scipy.linalg import expm

    import redesign

    problem, result, A, B, G0 = _aircraft(solved("aircraft-lateral-optimal-h"))
    data = json.loads(redesign.export_text(result, "json"))
    H, G_W = np.array(data["gains"]["H"]), np.array(data["gains"]["G_W"])
    T = data["closed_loop"]["T"]
    assert H.shape == G_W.shape == (2, 4)
    sysd = control.c2d(control.ss(A, B, np.eye(4), 0), T, "zoh")
    phi, theta = np.asarray(sysd.A), np.asarray(sysd.B)
    D = expm(A * T) - expm((A - B @ G0) * T)
    residual = np.abs(H @ theta @ G_W - H @ D).max() / np.abs(H @ D).max()
    assert residual <= 1e-9
    cap = 2 * np.abs(G0).max()
    assert np.abs(G_W).max() <= cap * (1 + 1e-9)
    rho = np.abs(np.linalg.eigvals(phi - theta @ G_W)).max()
    # a quadruple root from float64 gains: resolved to about (eps ||M||)^(1/4) ~ 1e-4
    assert rho == pytest.approx(data["objective"]["value"], abs=2e-3)
    assert data["objective"]["structure"] == "real root at z = +r x4"
    # better than matching the first two states (H = [I 0]), which the table also gives
    schedule = result.tables["schedule"]
    row = dict(zip(schedule["columns"], schedule["rows"][0]))
    assert data["objective"]["value"] < row["rho_H_I"]


def test_optimal_h_refuses_a_named_law_for_two_inputs(tmp_path):
    """Named laws are single-input: a two-input plant with ``law`` is an exit-2 error."""
    import redesign
    from redesign.errors import ProblemFileError

    A, B, _ = _plant()
    raw = {"name": "x", "title": "two inputs, a named law", "kind": "optimal-h",
           "model": {"name": "state-space", "A": A.tolist(), "B": B.tolist()},
           "design": {"law": "A", "T": 0.1}}
    with pytest.raises(ProblemFileError, match="design.law"):
        redesign.load(raw)


@pytest.mark.slow  # a user-plant solve of several seconds
def test_robust_two_input_weighting_holds_over_a_dense_grid_of_periods():
    """robust-weighting on the aircraft over T in [0.1, 0.15] s: the exported 2 x 4 H,
    rebuilt at 801 periods with python-control's c2d and scipy's expm, has the
    reported worst-case radius (the grid's maximum within 1e-6 relative, from below:
    the exchange's local maximisation finds the peak between grid points), beats
    H = [I 0] over the range, and keeps every |G_W| within the limit."""
    import control
    from scipy.linalg import expm

    import redesign

    A, B, G0 = _plant()
    raw = {"name": "aircraft-robust", "title": "robust two-input weighting",
           "kind": "robust-weighting",
           "model": {"name": "state-space", "A": A.tolist(), "B": B.tolist()},
           "design": {"G0": G0.tolist(), "T_range": [0.1, 0.15], "samples": 200}}
    result = redesign.solve(raw)
    assert result.status == "optimal", result.message
    H = np.array(json.loads(redesign.export_text(result, "json"))["gains"]["H"])
    cap = 2 * np.abs(G0).max()
    worst, worst_I, largest = 0.0, 0.0, 0.0
    for T in np.linspace(0.1, 0.15, 801):
        sysd = control.c2d(control.ss(A, B, np.eye(4), 0), T, "zoh")
        phi, theta = np.asarray(sysd.A), np.asarray(sysd.B)
        D = expm(A * T) - expm((A - B @ G0) * T)
        for W, name in ((H, "opt"), (np.eye(2, 4), "I")):
            G = np.linalg.solve(W @ theta, W @ D)
            rho = np.abs(np.linalg.eigvals(phi - theta @ G)).max()
            if name == "opt":
                worst, largest = max(worst, rho), max(largest, np.abs(G).max())
            else:
                worst_I = max(worst_I, rho)
    value = result.objective["value"]
    assert value * (1 - 1e-6) <= worst <= value * (1 + 1e-9)
    assert value < worst_I
    assert largest <= cap * (1 + 1e-6)
