"""Spectral-radius tuning of a continuous plant sampled with a delay (``zoh`` + ``feedback``)."""

import json

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.integrate import solve_ivp

import redesign
from redesign.analysis import delay
from conftest import solved

SERVO_A = np.array([[0, 1, 0], [0, -0.5, 2.0], [0, -4.0, -20.0]])
SERVO_B = np.array([0, 0, 10.0])


def integrated_loop(k1, k2, T=0.05, late=0.02, km=1.0):
    """The servo's sampled loop column by column from solve_ivp: the register's input
    u(k-1) for ``late`` s, then u(k) = -(k1 x1 + k2 x2): no matrix exponential.
    ``km`` scales the input matrix (the motor constant's uncertainty)."""
    K = np.array([k1, k2, 0.0])
    b = SERVO_B * km
    F = np.zeros((4, 4))
    for col in range(4):
        x0, w = np.eye(4)[col][:3], np.eye(4)[col][3]
        u = -K @ x0
        opts = dict(rtol=1e-13, atol=1e-15, method="DOP853")
        a = solve_ivp(lambda t, x: SERVO_A @ x + b * w, (0, late), x0, **opts).y[:, -1]
        F[:3, col] = solve_ivp(lambda t, x: SERVO_A @ x + b * u, (0, T - late), a,
                               **opts).y[:, -1]
        F[3, col] = u
    return F


@settings(max_examples=25, deadline=None)
@given(st.integers(1, 6), st.floats(0.01, 40.0), st.integers(0, 2**31))
def test_taylor_matrix_exponential_is_scipys(n, scale, seed):
    """The CasADi expm (Taylor degree 18, scaled and squared) against scipy on random
    matrices up to norm 40·n: 1e-12 relative to the exponential's norm (the squarings
    amplify rounding by the condition of the exponential, ~e^{2||M||} at most here)."""
    import casadi
    from scipy.linalg import expm

    M = np.random.default_rng(seed).normal(size=(n, n))
    M *= scale / np.abs(M).sum(axis=0).max()
    X = casadi.SX.sym("x", n, n)
    E = delay.casadi_expm(scale)([[X[i, j] for j in range(n)] for i in range(n)])
    f = casadi.Function("f", [X], [casadi.blockcat(E)])
    ours, ref = np.array(f(M)), expm(M)
    assert np.abs(ours - ref).max() <= 1e-12 * np.abs(ref).max() * max(1.0, scale)


@settings(max_examples=10, deadline=None)
@given(st.floats(0.0, 50.0), st.floats(0.0, 10.0))
def test_three_backends_give_one_characteristic_polynomial(k1, k2):
    """numpy (stacked scipy expm), CasADi (Taylor) and mpmath (30 digits) coefficients of
    the sampled loop agree to 1e-12 of the largest, and with the integrated loop to 1e-10."""
    import casadi
    import mpmath

    problem, _ = solved("dc-motor-delay-radius")
    model, params = problem.model, {**problem.model_params, "k1": k1, "k2": k2}
    numeric = model.characteristic_polynomial(params)
    sym = {"k1": casadi.SX.sym("k1"), "k2": casadi.SX.sym("k2")}
    coeffs = model.characteristic_coefficients({**problem.model_params, **sym}, exp=casadi.exp)
    f = casadi.Function("f", [sym["k1"], sym["k2"]], [casadi.vertcat(*coeffs)])
    symbolic = np.array(f(k1, k2)).ravel()
    with mpmath.workdps(30):
        mp = [float(c) for c in model.characteristic_coefficients(
            {**problem.model_params, "k1": mpmath.mpf(k1), "k2": mpmath.mpf(k2)}, exp=mpmath.exp)]
    scale = np.abs(numeric).max()
    assert np.abs(symbolic - numeric).max() <= 1e-12 * scale
    assert np.abs(np.array(mp) - numeric).max() <= 1e-12 * scale
    assert np.abs(np.poly(integrated_loop(k1, k2)) - numeric).max() <= 1e-10 * scale


def test_exported_gains_rebuilt_by_integration_give_the_reported_radius(cached_cli, run_cli):
    """The JSON export's gains, the loop rebuilt by solve_ivp, its roots in 40 digits: the
    largest modulus is the reported radius within 2e-4. The optimum is a triple root,
    where coefficient errors of 1e-12 (the integration) move roots by their cube root."""
    import mpmath

    code, out, _ = run_cli("export", "dc-motor-delay-radius", "--format", "json")
    result = json.loads(out)
    assert code == 0 and result["status"] == "optimal"
    coeffs = np.poly(integrated_loop(result["gains"]["k1"], result["gains"]["k2"]))
    with mpmath.workdps(40):
        roots = mpmath.polyroots([mpmath.mpf(c) for c in coeffs[::-1]], maxsteps=200,
                                 extraprec=200, asc=True)
        radius = float(max(abs(r) for r in roots))
    assert radius == pytest.approx(result["objective"]["value"], abs=2e-4)
    active = result["closed_loop"]["active_roots"]
    assert [a["multiplicity"] for a in active] == [3]


@pytest.mark.parametrize("change, message", [
    ({"model.zoh": None}, "feedback: a digital law needs a discrete plant"),
    ({"model.feedback": [["k1", "k2"]]}, r"feedback: must have 3 columns \(the states\) or 4"),
    ({"model.feedback": None}, "needs a model with"),
])
def test_bad_digital_laws_are_input_errors(change, message):
    problem, _ = solved("dc-motor-delay-radius")
    data = json.loads(json.dumps(problem.source))
    for key, value in change.items():
        section, field = key.split(".")
        if value is None:
            data[section].pop(field)
        else:
            data[section][field] = value
    with pytest.raises(ValueError, match=message):
        redesign.load(data)


def test_robust_gains_of_the_sampled_servo_hold_over_the_motor_constant():
    """robust-spectral-radius on the sampled loop, uncertain over a plant parameter (the
    motor constant km in B, +-20 %): the worst case over km of the loop rebuilt by
    solve_ivp at the exported gains is the reported t (1e-7; simple roots at the
    active scenarios), and the nominal optimum is worse over the box."""
    problem, _ = solved("dc-motor-delay-radius")
    data = json.loads(json.dumps(problem.source))
    data["name"], data["kind"] = "servo-robust", "robust-spectral-radius"
    data["model"]["B"] = [[0], [0], ["10*km"]]
    data["model"]["parameters"]["km"] = {"default": 1.0, "range": [0.5, 1.5]}
    data["design"]["uncertainty"] = {"km": [0.8, 1.2]}
    data.pop("reference", None)
    result = redesign.solve(redesign.load(data))
    assert result.status == "optimal", result.message
    k1, k2, t = result.gains["k1"], result.gains["k2"], result.objective["value"]
    worst = max(np.abs(np.linalg.eigvals(integrated_loop(k1, k2, km=km))).max()
                for km in np.linspace(0.8, 1.2, 5))
    assert worst == pytest.approx(t, abs=1e-7)
    nominal = dict(zip(result.tables["comparison"]["columns"],
                       result.tables["comparison"]["rows"][1]))
    assert nominal["design"] == "nominal optimum" and nominal["rho_worst"] > t + 0.01


def test_lag_sweep_tables_the_parameters_its_configurations_set():
    """lag-sweep on a user's loop: the table's columns are the parameters the
    configurations set (on P66: tau_e, delta_d, tau_th), one row per configuration,
    and each row's best gain is verified."""
    problem, _ = solved("dc-motor-delay-radius")
    data = json.loads(json.dumps(problem.source))
    data["name"], data["kind"] = "servo-sweep", "lag-sweep"
    data.pop("reference", None)
    data["design"] = {"variable": "k1", "range": [0.0, 30.0], "step": 0.5, "probes": [5.0],
                      "configurations": [{"label": "k2 = 2", "k2": 2.0},
                                         {"label": "k2 = 3.9", "k2": 3.9}]}
    result = redesign.solve(redesign.load(data))
    tab = result.tables["configurations"]
    assert tab["columns"][:2] == ["label", "k2"]
    assert [row[:2] for row in tab["rows"]] == [["k2 = 2", 2.0], ["k2 = 3.9", 3.9]]
    # each best k1 is a double real root, polished and verified (the Jury check's
    # margin at a double root is 1e-4: at 1e-6, and at 1e-5 with some BLAS kernels, its
    # float64 recursion misjudged it)
    assert result.status == "optimal", result.message
    rows = [dict(zip(tab["columns"], row)) for row in tab["rows"]]
    assert all(r["best_active_roots"] == "real root at z = +r x2" for r in rows)
    # k2 = 3.9 is near the two-gain optimum (k2 = 3.918): its best radius is close above
    # dc-motor-delay-radius's 0.77169 and below the k2 = 2 row's
    assert 0.77169 < rows[1]["best_rho"] < rows[0]["best_rho"]
    _, p66 = solved("p66-lag-sweep")
    assert p66.tables["configurations"]["columns"][:4] == ["label", "tau_e", "delta_d", "tau_th"]
