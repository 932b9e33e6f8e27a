"""Plants given as data (state-space, transfer-function) and the LQR kind on any plant."""

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from redesign.problems import load_problem
from redesign.problems.registry import solve_problem

SERVO = """
name = "servo"
title = "DC-motor position servo"
kind = "lqr"
[model]
name = "state-space"
A = [[0, 1, 0], [0, -0.5, 2.0], [0, -4.0, -20.0]]
B = [[0], [0], [10.0]]
states = ["position", "speed", "current"]
inputs = ["voltage"]
[design]
q = [100, 1, 1]
"""


#: The servo of SERVO with a second input (torque on the speed), as text and arrays.
SERVO_A = np.array([[0, 1, 0], [0, -0.5, 2.0], [0, -4.0, -20.0]])
SERVO_B2 = np.array([[0, 0], [0, 1], [10.0, 0]])


def two_input_servo(kind, design):
    """SERVO with B = SERVO_B2, the given kind and [design] lines."""
    return SERVO.replace('kind = "lqr"', f'kind = "{kind}"').replace(
        "B = [[0], [0], [10.0]]", "B = [[0, 0], [0, 1], [10.0, 0]]").replace(
        'inputs = ["voltage"]', 'inputs = ["voltage", "torque"]').replace(
        "q = [100, 1, 1]", design)


def problem_file(tmp_path, text, name="servo"):
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return str(path)


def solve_text(tmp_path, text, overrides=(), name="servo"):
    return solve_problem(load_problem(problem_file(tmp_path, text, name), list(overrides)))


BAD_MODELS = [
    ("model.A=[[0, 1], [0, 0], [1, 1]]", "model.A: must be square"),
    ("model.A=[[0, 1], [0]]", "model.A: rows must be non-empty and of equal length"),
    ("model.A=[[0, 1, 0], [0, 'x', 2], [0, 0, 1]]", "model.A: entry [1][1] is an expression, but"),
    ("model.A=[[0, 1, 0], [0, true, 2], [0, 0, 1]]", "model.A: entry [1][1] must be a finite"),
    ("model.B=[[0], [1]]", "model.B: must have 3 rows; got 2"),
    ("model.C=[[1, 0]]", "model.C: must have 3 columns; got 2"),
    ("model.D=[[0], [0]]", "model.D: must have 3 rows; got 2"),  # C = I: three outputs
    ("model.states=['a', 'a', 'b']", "model.states: names must be unique"),
    ("model.inputs=['u', 'v']", "model.inputs: must be a list of 1 non-empty names"),
    ("model.units={torque = 'N m'}", "model.units.torque: names no state"),
    ("model.dt=0", "model.dt: must be a sampling period in (0, 10000] s"),
    ("model.E=[[1]]", "model.E: unknown key"),
    ("design.q=[1, 1]", "design.q: must be a list of 3 numbers"),
    ("design.r=[1, 1]", "design.r: must be a list of 1 numbers"),
    ("design.R=[[-1]]", "design.R: must be symmetric positive definite"),
    ("design.N=[[0], [0], [100]]", "design.N: makes the cost indefinite"),
]


@pytest.mark.parametrize("override, message", BAD_MODELS, ids=[m for _, m in BAD_MODELS])
def test_bad_state_space_is_one_line_naming_the_field(run_cli, tmp_path, override, message):
    code, _, err = run_cli("solve", problem_file(tmp_path, SERVO), "--set", override)
    assert code == 2 and message in err and len(err.splitlines()) == 1


def test_full_q_must_be_symmetric(run_cli, tmp_path):
    text = SERVO.replace("q = [100, 1, 1]", "Q = [[1, 2, 0], [0, 1, 0], [0, 0, 1]]")
    code, _, err = run_cli("solve", problem_file(tmp_path, text))
    assert code == 2 and "design.Q: must be symmetric positive semidefinite" in err


def test_servo_lqr_matches_python_control_with_names(tmp_path):
    import control

    result = solve_text(tmp_path, SERVO)
    assert result.status == "optimal"
    A = np.array([[0, 1, 0], [0, -0.5, 2.0], [0, -4.0, -20.0]])
    B = np.array([[0], [0], [10.0]])
    G = control.lqr(A, B, np.diag([100, 1, 1]), 1)[0]
    # 1e-10 relative: both solve the same Riccati equation to rounding
    np.testing.assert_allclose(result.gains["G"], np.ravel(G), rtol=1e-10)
    assert result.closed_loop["gain_columns"] == ["position", "speed", "current"]
    assert result.closed_loop["gain_rows"] == ["voltage"]
    step = dict(zip(result.tables["step"]["columns"], result.tables["step"]["rows"][0]))
    assert step["output"] == "y1" and step["final"] == pytest.approx(1.0, rel=1e-9)


@settings(max_examples=25, deadline=None)
@given(st.floats(0.01, 1e4), st.floats(0.0, 1e3), st.floats(0.1, 10.0))
def test_double_integrator_lqr_in_closed_form(q1, q2, r):
    """x'' = u with Q = diag(q1, q2), R = r: G = [sqrt(q1/r), sqrt((q2 + 2 sqrt(q1 r))/r)].

    Hand derivation from the three scalar Riccati equations; tolerance 1e-8
    relative (the Riccati solver's rounding on weights spanning 1e-2 ... 1e4).
    """
    from redesign.problems import loader

    data = {"name": "di", "title": "t", "kind": "lqr",
            "model": {"name": "state-space", "A": [[0, 1], [0, 0]], "B": [[0], [1]]},
            "design": {"q": [q1, q2], "r": r}}
    result = solve_problem(loader.problem_from_dict(data))
    expected = [np.sqrt(q1 / r), np.sqrt((q2 + 2 * np.sqrt(q1 * r)) / r)]
    np.testing.assert_allclose(result.gains["G"], expected, rtol=1e-8)


def test_two_input_lqr_with_cross_term(tmp_path):
    import control

    text = SERVO.replace("B = [[0], [0], [10.0]]", "B = [[0, 0], [0, 1], [10.0, 0]]").replace(
        'inputs = ["voltage"]', 'inputs = ["voltage", "torque"]') + \
        "R = [[1, 0.1], [0.1, 2]]\nN = [[0.5, 0], [0, 0.2], [0, 0]]\n"
    result = solve_text(tmp_path, text)
    A = np.array([[0, 1, 0], [0, -0.5, 2.0], [0, -4.0, -20.0]])
    B = np.array([[0, 0], [0, 1], [10.0, 0]])
    N = np.array([[0.5, 0], [0, 0.2], [0, 0]])
    G = control.lqr(A, B, np.diag([100, 1, 1]), [[1, 0.1], [0.1, 2]], N)[0]
    assert result.status == "optimal"
    assert np.shape(result.gains["G"]) == (2, 3)
    np.testing.assert_allclose(result.gains["G"], G, rtol=1e-10)


def lst_as_data(kind, design):
    """A problem file with the built-in LST's matrices written out as state-space data."""
    from redesign.models import get_model

    lst = get_model("lst")
    A, B = lst.state_space(lst.validate({}))
    return f"""
name = "lst-data"
title = "the LST as data"
kind = "{kind}"
[model]
name = "state-space"
A = {A.tolist()}
B = {B.tolist()}
[design]
{design}
"""


def test_lst_as_state_space_gives_the_builtin_lqr(tmp_path):
    ours = solve_text(tmp_path, lst_as_data("lqr", "q = [1e8, 1e4, 1, 1]"), name="lst-data")
    builtin = solve_problem(load_problem("lst-lqr"))
    # 1e-12 relative: the same matrices through the same solver
    np.testing.assert_allclose(ours.gains["G"], builtin.gains["G"], rtol=1e-12)


def test_lst_as_state_space_gives_the_builtin_optimal_h(tmp_path):
    """Law A, T = 0.1 s and 0.2 s on the LST as data: the same weighting optimum.

    The schedule's 40-digit radius to 1e-6 relative: the same matrices, the same
    search, and a 50-digit polish; what may differ is the float64 rounding of
    A's entries (written out by repr, so none).
    """
    from redesign.models import lst

    G0 = list(lst.CONTROL_LAWS["A"][0])
    text = lst_as_data("optimal-h", f"G0 = {G0}\nE0 = {G0[0]}\nT = [0.1, 0.2]")
    ours = solve_text(tmp_path, text, name="lst-data")
    builtin = solve_problem(load_problem("lst-optimal-h-weighting",
                                         ['design.law="A"', "design.T=[0.1, 0.2]"]))
    assert ours.status == builtin.status == "optimal"
    col = ours.tables["schedule"]["columns"].index("rho")
    assert ours.tables["schedule"]["columns"] == builtin.tables["schedule"]["columns"]
    for a, b in zip(ours.tables["schedule"]["rows"], builtin.tables["schedule"]["rows"]):
        assert a[col] == pytest.approx(b[col], rel=1e-6)


def test_transfer_function_is_realised_with_its_poles_and_gain(tmp_path):
    text = """
name = "tf"
title = "10 / (s (s + 1) (s + 2))"
kind = "lqr"
[model]
name = "transfer-function"
num = [10.0]
den = [1.0, 3.0, 2.0, 0.0]
[design]
q = [1, 1, 1]
"""
    problem = load_problem(problem_file(tmp_path, text, "tf"))
    A, B = problem.model.state_space()
    C, D = problem.model.output_matrix()
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(A).real), [-2, -1, 0], atol=1e-12)
    s = 0.7j
    value = (C @ np.linalg.solve(s * np.eye(3) - A, B) + D).item()
    assert value == pytest.approx(10 / (s * (s + 1) * (s + 2)), rel=1e-12)
    assert solve_problem(problem).status == "optimal"


@pytest.mark.parametrize("text, message", [
    ('num = [1, 2, 3]\nden = [1, 1]', "model.num: [0][0] is improper"),
    ('num = [1]\nden = [0, 0]', "model.den: denominator [0][0] is zero"),
    ('num = [[[1]], [[1]]]\nden = [[[1, 1]]]', "model.den: must have the shape of num"),
    ('num = [1]\nden = [2]', "model.den: is a static gain"),
])
def test_bad_transfer_function(run_cli, tmp_path, text, message):
    body = f'name = "tf"\ntitle = "t"\nkind = "lqr"\n[model]\nname = "transfer-function"\n{text}\n'
    code, _, err = run_cli("solve", problem_file(tmp_path, body, "tf"))
    assert code == 2 and message in err


@pytest.mark.parametrize("kind, message", [
    ("min-spectral-radius", "needs a model with characteristic_coefficients"),
    ("optimal-h", "design.G0: missing: the continuous law G0"),
    ("limit-cycle", "design.nonlinearity: missing: the element in the loop"),
    ("limit-cycle-discrete", "design.nonlinearity: missing: the element in the loop"),
    ("sampling-period", "works on the model(s) lst, not state-space"),
    ("friction-simulation", "works on the model(s) lst, not state-space"),
])
def test_kinds_that_do_not_apply_say_so(run_cli, tmp_path, kind, message):
    text = SERVO.replace('kind = "lqr"', f'kind = "{kind}"').replace("q = [100, 1, 1]", "")
    code, _, err = run_cli("solve", problem_file(tmp_path, text))
    assert code == 2 and message in err and "internal error" not in err


def test_output_feedback_on_a_state_space_plant(tmp_path):
    text = SERVO.replace('kind = "lqr"', 'kind = "dynamic-controller"').replace(
        'inputs = ["voltage"]', 'inputs = ["voltage"]\nC = [[1, 0, 0]]\noutputs = ["position"]'
    ).replace("q = [100, 1, 1]", 'poles = [[-4, 0], [-3, 2], [-3, -2]]\noutputs = ["position"]\n'
              "beta = [0.15, 0.005]")
    result = solve_text(tmp_path, text)
    assert result.status == "optimal", result.message
    assert all(c["passed"] for c in result.verification)


def test_discrete_plant_takes_no_T(run_cli, tmp_path):
    text = SERVO.replace('inputs = ["voltage"]', 'inputs = ["voltage"]\ndt = 0.1')
    code, _, err = run_cli("solve", problem_file(tmp_path, text), "--set", "design.T=0.1")
    assert code == 2 and "design.T: the plant is already discrete" in err


PLACE = SERVO.replace('kind = "lqr"', 'kind = "pole-placement"').replace(
    "q = [100, 1, 1]", "poles = [[-4, 0], [-3, 2], [-3, -2]]")


def test_pole_placement_on_a_state_space_plant(tmp_path):
    import control

    result = solve_text(tmp_path, PLACE)
    assert result.status == "optimal"
    A = np.array([[0, 1, 0], [0, -0.5, 2.0], [0, -4.0, -20.0]])
    B = np.array([[0], [0], [10.0]])
    G = np.atleast_2d(result.gains["G"])
    # (s + 4)((s + 3)^2 + 4) = s^3 + 10 s^2 + 37 s + 52, to rounding
    np.testing.assert_allclose(np.poly(A - B @ G), [1, 10, 37, 52], rtol=1e-12)
    np.testing.assert_allclose(G, np.atleast_2d(control.acker(A, B, [-4, -3 + 2j, -3 - 2j])),
                               rtol=1e-10)


def test_pole_placement_with_two_inputs(tmp_path):
    text = PLACE.replace("B = [[0], [0], [10.0]]", "B = [[0, 1], [0, 0], [10.0, 0]]").replace(
        'inputs = ["voltage"]', 'inputs = ["voltage", "torque"]')
    result = solve_text(tmp_path, text)
    G = np.array(result.gains["G"])
    A = np.array([[0, 1, 0], [0, -0.5, 2.0], [0, -4.0, -20.0]])
    B = np.array([[0, 1], [0, 0], [10.0, 0]])
    assert result.status == "optimal" and G.shape == (2, 3) and "H" not in result.gains
    np.testing.assert_allclose(np.poly(A - B @ G), [1, 10, 37, 52], rtol=1e-10)


def test_uncontrollable_plant_cannot_be_placed(run_cli, tmp_path):
    code, _, err = run_cli("solve", problem_file(tmp_path, PLACE), "--set", "model.B=[[1],[0],[0]]")
    assert code == 2 and "(A, B) is not controllable" in err


def test_digital_redesign_tables_are_sized_by_the_plant(tmp_path):
    """Triple lag (3 states): G_W1..G_W3 then E_W, and the matching condition holds."""
    from redesign.design.digital import digital_closed_loop, redesign_matrices
    from redesign.models import get_model

    text = """
name = "tl"
title = "triple lag"
kind = "digital-redesign"
[model]
name = "triple-lag"
[design]
G0 = [20, 22, 11]
H = [1, 0, 0]
T = [0.05, 0.1]
"""
    result = solve_text(tmp_path, text, name="tl")
    assert result.status == "optimal"
    tab = result.tables["redesign"]
    assert tab["columns"][5:9] == ["G_W1", "G_W2", "G_W3", "E_W"]
    model = get_model("triple-lag")
    A, B = model.state_space(model.validate({}))
    for row in tab["rows"]:
        rec = dict(zip(tab["columns"], row))
        mats = redesign_matrices(A, B, np.array([[20.0, 22.0, 11.0]]), rec["T"])
        G_W = np.array([[rec["G_W1"], rec["G_W2"], rec["G_W3"]]])
        M, _ = digital_closed_loop(mats, G_W)
        # H (phi - theta G_W) = H e^{(A - B G0) T}: the first state matches at t = T
        np.testing.assert_allclose(M[0], mats["phi_c"][0], rtol=1e-9, atol=1e-12)


def test_digital_redesign_of_a_state_space_plant(tmp_path):
    text = SERVO.replace('kind = "lqr"', 'kind = "digital-redesign"').replace(
        "q = [100, 1, 1]", "G0 = [10, 4.27, 0.59]\nH = [1, 0, 0]\nT = 0.05")
    result = solve_text(tmp_path, text)
    assert result.status == "optimal" and len(result.gains["G_W"]) == 3


@pytest.mark.parametrize("override, message", [
    # two inputs need G0 as two rows
    ("model.B=[[0, 1], [0, 0], [10, 0]]", "design.G0: must be a 2 x 3 matrix"),
    ("model.dt=0.1", "model.dt: digital-redesign starts from a continuous plant"),
])
def test_digital_redesign_limits_are_stated(run_cli, tmp_path, override, message):
    text = SERVO.replace('kind = "lqr"', 'kind = "digital-redesign"').replace(
        "q = [100, 1, 1]", "G0 = [10, 4.27, 0.59]")
    argv = ["solve", problem_file(tmp_path, text), "--set", override]
    if "B=" in override:
        argv += ["--set", "model.inputs=['a', 'b']"]
    code, _, err = run_cli(*argv)
    assert code == 2 and message in err


P66_PARAM = Path(__file__).resolve().parent / "data" / "p66-param.toml"


@settings(max_examples=40, deadline=None)
@given(st.floats(-1.5, 1.5), st.floats(0.0, 1.0), st.floats(0.02, 0.5), st.floats(0.0, 0.9))
def test_parametric_p66_is_the_builtin_loop(k2, tau_th, tau_e, delta_d):
    """Appendix B written as expressions equals the built-in model: F and |zI - F|.

    Tolerances: 1e-12 on F (the same arithmetic in another order); 1e-11 on the
    coefficients (Faddeev-LeVerrier sums products of entries of order 1).
    """
    from redesign.models import get_model

    data = load_problem(str(P66_PARAM)).model
    p66 = get_model("p66")
    builtin = p66.validate({"tau_e": tau_e, "delta_d": delta_d, "tau_th": tau_th,
                            "lag_over_taurod": k2})
    ours = {**load_problem(str(P66_PARAM)).model_params, "k2": k2, "tau_th": tau_th,
            "tau_e": tau_e, "delta_d": delta_d}
    np.testing.assert_allclose(data.closed_loop_matrices(ours)[0],
                               p66.closed_loop_matrices(builtin)[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(data.characteristic_polynomial(ours),
                               p66.characteristic_polynomial(builtin), rtol=0, atol=1e-11)


def test_one_plant_of_a_parametric_model_is_its_stacked_evaluation():
    """state_space at scalar parameters (one plant: the matrices built directly, without
    broadcasting) equals the stacked evaluation at arrays of the same values, bit for
    bit, on the expressions of Appendix B (exponentials included)."""
    problem = load_problem(str(P66_PARAM))
    model, params = problem.model, problem.model_params
    rng = np.random.default_rng(4)
    values = {"k2": rng.uniform(-1.5, 1.5, 9), "tau_e": rng.uniform(0.02, 0.5, 9),
              "delta_d": rng.uniform(0.0, 0.9, 9)}
    A_all, B_all = model.state_space({**params, **values})
    assert A_all.shape == (9, 4, 4)
    for i in range(9):
        A, B = model.state_space({**params, **{k: float(v[i]) for k, v in values.items()}})
        assert A.shape == (4, 4) and np.array_equal(A, A_all[i])
        assert np.array_equal(B, np.broadcast_to(B_all, (9, *B.shape))[i])


def test_parametric_p66_reaches_the_builtin_optimum():
    """min-spectral-radius on the parametric file: the optimum of p66-min-spectral-radius.

    The coalescence value to 1e-12; the gains to 1e-4 (both routes polish onto
    the same triple root, but its float64 neighbourhood is wide).
    """
    from conftest import solved

    # a coarser verification grid than the named problem's (speed); IPOPT is the same
    ours = solve_problem(load_problem(str(P66_PARAM), ["design.grid=[101, 101]",
                                                      "design.random_starts=2"]))
    _, builtin = solved("p66-min-spectral-radius")
    # the coalescence values (Newton in 50 digits on two routes to the same polynomial)
    assert ours.objective["limit"] == pytest.approx(builtin.objective["limit"], abs=1e-12)
    assert ours.gains["k2"] == pytest.approx(builtin.gains["lag_over_taurod"], abs=1e-4)
    assert ours.gains["tau_th"] == pytest.approx(builtin.gains["tau_th"], abs=1e-4)
    # the dense grid and the multistart find nothing better on either route
    grid = {c["name"]: c["passed"] for c in ours.verification}
    assert grid["dense grid (101x101 points) finds nothing better"]


@pytest.mark.parametrize("override, message", [
    ("model.A=[[1, 0, 1, 0], [-1, 1, 'c1 +', 0], [0, 0, 0, 1], [0, 0, 0, 0]]",
     "model.A[1][2]: not an expression"),
    ("model.A=[[1, 0, 1, 0], [-1, 1, 'zz', 0], [0, 0, 0, 1], [0, 0, 0, 0]]",
     "model.A[1][2]: unknown name 'zz'"),
    ("model.A=[[1, 0, 1, 0], [-1, 1, '__import__(\"os\")', 0], [0, 0, 0, 1], [0, 0, 0, 0]]",
     "model.A[1][2]: not allowed in an expression"),
    ("model.k2=5", "model.k2: must be <= 2"),
    ("model.parameters.k2={default = 0.1, range = [1, 0]}",
     "model.parameters.k2.range: must be [low, high]"),
    ("model.expressions.c1='c1 + 1'", "model.expressions.c1: unknown name 'c1'"),
])
def test_bad_parametric_model(run_cli, override, message):
    code, _, err = run_cli("show", str(P66_PARAM), "--set", override)
    assert code == 2 and message in err and len(err.splitlines()) == 1


def test_parameter_override_and_bound_checks(run_cli):
    code, out, _ = run_cli("show", str(P66_PARAM), "--set", "model.tau_e=0.3")
    assert code == 0 and "tau_e = 0.3" in out
    code, _, err = run_cli("show", str(P66_PARAM), "--set", "design.bounds.k2=[-3, 1]")
    assert code == 2 and "design.bounds.k2: bound -3 is invalid: must be >= -2" in err


@pytest.mark.slow  # a user-plant solve of several seconds
def test_region_placement_on_a_two_input_plant(tmp_path):
    """Every pole of A - BG in the region, checked by eigenvalues here (not by the kind)."""
    from redesign.design.region import in_region

    text = SERVO.replace('kind = "lqr"', 'kind = "region-placement"').replace(
        "B = [[0], [0], [10.0]]", "B = [[0, 1], [0, 0], [10.0, 0]]").replace(
        'inputs = ["voltage"]', 'inputs = ["voltage", "torque"]').replace(
        "q = [100, 1, 1]", "region = {alpha = 1.0, zeta = 0.7, radius = 50.0}")
    result = solve_text(tmp_path, text)
    assert result.status == "optimal", result.message
    assert result.objective["value"] < result.objective["lmi_value"]
    A = np.array([[0, 1, 0], [0, -0.5, 2.0], [0, -4.0, -20.0]])
    B = np.array([[0, 1], [0, 0], [10.0, 0]])
    G = np.array(result.gains["G"])
    assert G.shape == (2, 3)
    assert in_region(np.linalg.eigvals(A - B @ G), 1.0, 0.7, 50.0).all()
    assert result.tables["comparison"]["columns"][1:7] == ["G00", "G01", "G02", "G10", "G11",
                                                          "G12"]


@pytest.mark.slow  # about 20 s: the multi-input search and its verification on 5 states
def test_region_placement_of_a_python_control_plant_rebuilt_from_its_export():
    """A 5-state, 2-input plant (a python-control object) where Clarabel stalls on the LMI
    gain bound and the minimum-norm search finds nothing: whatever the status, the gain
    read back from the exported TOML has every 40-digit pole of A - BG strictly inside
    the region (mpmath.eig), and its norm is the reported objective."""
    import tomllib

    import control
    import mpmath

    import redesign
    from conftest import LATERAL_A, LATERAL_B, feedback_poles_40

    A, B = np.array(LATERAL_A), np.array(LATERAL_B)
    plant = control.ss(A, B, np.eye(5)[:1], 0, inputs=["cmd", "vane"])
    region = {"alpha": 0.5, "zeta": 0.6, "radius": 40.0}
    result = redesign.solve(redesign.problem("region-placement", plant, {"region": region}))
    assert result.status in ("optimal", "feasible"), result.message
    if result.status == "feasible":  # and says why it is not called a minimum
        assert any(why in result.message for why in (
            "search failed", "inconclusive", "stationary point", "smaller than"))
    assert result.objective["value"] < result.certificate["lmi_norm"]  # the search helped
    exported = tomllib.loads(redesign.export_text(result, "toml"))
    G = np.array(exported["gains"]["G"], float)
    poles = feedback_poles_40(A, B, G)
    with mpmath.workdps(40):
        assert all(mpmath.re(z) < -region["alpha"] and abs(z) < region["radius"]
                   and -mpmath.re(z) > region["zeta"] * abs(z) for z in poles)
    assert exported["objective"]["value"] == pytest.approx(np.linalg.norm(G), rel=1e-15)


@pytest.mark.slow  # a user-plant solve of several seconds
def test_parametric_p66_robust_design_is_the_builtin_one():
    """robust-spectral-radius over (tau_e, delta_d) on the parametric file: p66-robust-redesign.

    Worst-case radius to 1e-7 and gains to 1e-5 (the robust optimum is a
    simple crossing of two scenarios' roots, not a multiple root).
    """
    import tomllib

    from conftest import solved
    from redesign.problems.loader import problem_from_dict

    data = tomllib.loads(P66_PARAM.read_text())
    data.update(name="p66-param-robust", kind="robust-spectral-radius")
    data["design"]["uncertainty"] = {"tau_e": [0.05, 0.3], "delta_d": [0.0, 0.3]}
    ours = solve_problem(problem_from_dict(data))
    _, builtin = solved("p66-robust-redesign")
    assert ours.status == "optimal"
    assert ours.objective["value"] == pytest.approx(builtin.objective["value"], abs=1e-7)
    assert ours.gains["k2"] == pytest.approx(builtin.gains["lag_over_taurod"], abs=1e-5)
    assert ours.gains["tau_th"] == pytest.approx(builtin.gains["tau_th"], abs=1e-5)


def test_lqr_sweep_on_a_two_input_plant(tmp_path):
    """Each row's gain is python-control's (1e-10 relative), shaped (inputs x states)."""
    import control

    text = two_input_servo("lqr-sweep", "rows = [[100, 1, 1], [1, 1, 1]]\nr = [1, 4]")
    result = solve_text(tmp_path, text)
    assert result.status == "optimal", result.message
    for case, q in zip(result.cases, ([100, 1, 1], [1, 1, 1])):
        G = control.lqr(SERVO_A, SERVO_B2, np.diag(q), np.diag([1.0, 4.0]))[0]
        np.testing.assert_allclose(case["gains"]["G"], G, rtol=1e-10)
    assert result.tables["sweep"]["columns"][3:9] == ["G00", "G01", "G02", "G10", "G11", "G12"]


TWO_INPUT_REDESIGN = """
name = "servo2"
title = "two-input servo, digital redesign"
kind = "digital-redesign"
[model]
name = "state-space"
A = [[0, 1, 0], [0, -0.5, 2.0], [0, -4.0, -20.0]]
B = [[0, 0], [0, 1], [10.0, 0]]
states = ["position", "speed", "current"]
inputs = ["voltage", "torque"]
[design]
G0 = [[8.357861361676969, 3.39893532433724, 0.5160866889650928],
      [2.745275644584134, 1.0564619781876912, 0.084973383108431]]
H = [[1, 0, 0], [0, 1, 0]]
T = [0.05, 0.1]
"""


def test_two_input_digital_redesign_matches_the_states_it_weights(tmp_path):
    """python-control's c2d and scipy's expm, not the kind's Van Loan blocks: the exported
    G_W (2 x 3) and E_W (2 x 2) satisfy H (phi - theta G_W) = H phi_c and
    H theta E_W = H theta_c E0 (E0 = I) to 1e-12 relative."""
    import tomllib

    import control
    from scipy.linalg import expm

    import redesign

    result = solve_text(tmp_path, TWO_INPUT_REDESIGN, name="servo2")
    assert result.status == "optimal", result.message
    A = np.array([[0, 1, 0], [0, -0.5, 2.0], [0, -4.0, -20.0]])
    B = np.array([[0, 0], [0, 1], [10.0, 0]])
    H = np.array([[1.0, 0, 0], [0, 1.0, 0]])
    data = tomllib.loads(redesign.export_text(result, "toml"))
    G0 = np.array([[8.357861361676969, 3.39893532433724, 0.5160866889650928],
                   [2.745275644584134, 1.0564619781876912, 0.084973383108431]])
    assert len(data["cases"]) == 2
    for case in data["cases"]:  # the numbers as a user reads them from the TOML export
        T = case["T"]
        G_W, E_W = np.array(case["gains"]["G_W"]), np.array(case["gains"]["E_W"])
        assert G_W.shape == (2, 3) and E_W.shape == (2, 2)
        d = control.c2d(control.ss(A, B, np.eye(3), 0), T, "zoh")
        phi, theta = np.asarray(d.A), np.asarray(d.B)
        dc = control.c2d(control.ss(A - B @ G0, B, np.eye(3), 0), T, "zoh")
        lhs = H @ (phi - theta @ G_W)
        assert np.abs(lhs - H @ expm((A - B @ G0) * T)).max() <= 1e-12 * np.abs(lhs).max()
        rhs = H @ np.asarray(dc.B)
        assert np.abs(H @ theta @ E_W - rhs).max() <= 1e-12 * np.abs(rhs).max()


@pytest.mark.parametrize("G, verdict", [
    # control.lqr(A, B, diag(100, 1, 1), diag(1, 4)): optimal by construction
    ([[8.357861361676969, 3.39893532433724, 0.5160866889650928],
      [2.745275644584134, 1.0564619781876912, 0.084973383108431]], "feasible"),
    ([[8.36, 3.4, 0.52], [6.0, 1.06, 0.085]], "infeasible"),
])
def test_two_input_inverse_lqr(tmp_path, G, verdict):
    """The SDP verdict, and the MIMO return-difference test computed here by brute force:
    sigma_min(R^1/2 (I + L(jw)) R^-1/2) >= 1 on 20000 frequencies iff optimal (KYP)."""
    text = TWO_INPUT_REDESIGN.replace('kind = "digital-redesign"', 'kind = "inverse-lqr"')
    text = text[:text.index("[design]")] + f"[design]\nG = {G}\nR = [[1, 0], [0, 4]]\n"
    result = solve_text(tmp_path, text, name="servo2")
    assert result.status == verdict, result.message
    A = np.array([[0, 1, 0], [0, -0.5, 2.0], [0, -4.0, -20.0]])
    B = np.array([[0, 0], [0, 1], [10.0, 0]])
    G = np.array(G)
    Rh = np.diag([1.0, 2.0])
    w = np.geomspace(1e-3, 1e5, 20000)[:, None, None]
    L = G @ np.linalg.solve(1j * w * np.eye(3) - A, B)  # every frequency at once
    low = np.linalg.svd(Rh @ (np.eye(2) + L) @ np.linalg.inv(Rh), compute_uv=False).min()
    # 1e-6: the grid's resolution where the minimum is approached at high frequency
    assert (low >= 1 - 1e-6) == (verdict == "feasible")
    if verdict == "feasible":
        Q = np.array(result.certificate["Q"])
        assert np.linalg.eigvalsh((Q + Q.T) / 2).min() >= -1e-9 * np.abs(Q).max()


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2 ** 31 - 1), st.floats(0.0, 3.0))
def test_zoh_with_an_input_delay_is_the_sampled_continuous_plant(seed, periods_late):
    """The augmented recursion against scipy's solve_ivp of x' = A x + B u(t - tau) with
    the input held between samples, at every sampling instant (1e-8 of the state's scale:
    the integrator's rtol 1e-11 over six periods)."""
    from scipy.integrate import solve_ivp

    from redesign.analysis.delay import delay_registers, zoh_delayed

    rng = np.random.default_rng(seed)
    n, m, T = 3, 2, 0.1
    A = rng.normal(size=(n, n))
    B = rng.normal(size=(n, m))
    tau = periods_late * T
    F, G = zoh_delayed(A, B, T, tau)
    q = delay_registers(T, tau)[2]
    assert F.shape == (n + q * m, n + q * m) and G.shape == (n + q * m, m)
    u = rng.normal(size=(6, m))
    x0 = rng.normal(size=n)

    def held(t):  # the input that reaches the plant at time t (zero before the first)
        k = int(np.floor((t - tau) / T + 1e-12))
        return u[k] if 0 <= k < len(u) else np.zeros(m)

    z = np.concatenate([x0, np.zeros(q * m)])
    x = x0.copy()
    for k in range(len(u)):
        # integrate piecewise between the instants where the delayed input switches
        t0, t1 = k * T, (k + 1) * T
        cuts = sorted({t0, t1, *[j * T + tau for j in range(len(u) + 1)
                                  if t0 < j * T + tau < t1]})
        for a, b in zip(cuts[:-1], cuts[1:]):
            v = held(0.5 * (a + b))
            x = solve_ivp(lambda t, y: A @ y + B @ v, (a, b), x, rtol=1e-11,
                          atol=1e-13).y[:, -1]
        z = F @ z + G @ u[k]
        assert np.abs(z[:n] - x).max() <= 1e-8 * max(1.0, np.abs(x).max())


def test_zoh_without_delay_is_python_controls_c2d():
    import control

    from redesign.analysis.delay import zoh_delayed

    F, G = zoh_delayed(SERVO_A, SERVO_B2, 0.05)
    d = control.c2d(control.ss(SERVO_A, SERVO_B2, np.eye(3), 0), 0.05, "zoh")
    np.testing.assert_allclose(F, d.A, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(G, d.B, rtol=1e-12, atol=1e-14)


def test_a_sampled_plant_with_delay_in_a_problem_file(tmp_path):
    """zoh = {T, delay}: the plant becomes discrete with the delay's input registers as
    states (named, with the input's unit), and LQR designs on it with dlqr."""
    import control

    from redesign.analysis.delay import zoh_delayed

    text = SERVO.replace("[design]", "zoh = {T = 0.05, delay = 0.12}\n[design]").replace(
        "q = [100, 1, 1]", "q = [100, 1, 1, 0, 0, 0]")
    problem = load_problem(problem_file(tmp_path, text))
    assert problem.model.STATES[3:] == ("voltage_delayed_1", "voltage_delayed_2",
                                        "voltage_delayed_3")
    assert problem.model.sampling_period() == 0.05
    result = solve_problem(problem)
    assert result.status == "optimal" and result.closed_loop["domain"] == "z"
    F, G = zoh_delayed(SERVO_A, np.array([[0], [0], [10.0]]), 0.05, 0.12)
    K = control.dlqr(F, G, np.diag([100, 1, 1, 0, 0, 0]), 1)[0]
    np.testing.assert_allclose(result.gains["G"], K.ravel(), rtol=1e-9)


@pytest.mark.parametrize("zoh, message", [
    ("{T = 0}", "model.zoh.T: must be a number > 0 s"),
    ("{T = 0.1, delay = -1}", "model.zoh.delay: must be a number >= 0 s"),
    ("{delay = 0.1}", "model.zoh.T: missing"),
    ("{T = 0.1, lag = 1}", "model.zoh.lag: unknown key"),
    ("0.1", "model.zoh: must be a table"),
])
def test_bad_zoh_tables(run_cli, tmp_path, zoh, message):
    text = SERVO.replace("[design]", f"zoh = {zoh}\n[design]")
    code, _, err = run_cli("solve", problem_file(tmp_path, text))
    assert code == 2 and message in err, err


#: The servo with a +-20 % motor constant: one weighting H for T in [0.05, 0.1] s.
ROBUST_SERVO = SERVO.replace('kind = "lqr"', 'kind = "robust-weighting"').replace(
    "A = [[0, 1, 0], [0, -0.5, 2.0], [0, -4.0, -20.0]]",
    'A = [[0, 1, 0], [0, -0.5, "kt"], [0, -4.0, -20.0]]').replace(
    "[design]", '[model.parameters]\nkt = {default = 2.0, range = [0.5, 5.0], '
                'unit = "N m/A"}\n[design]').replace(
    "q = [100, 1, 1]", "G0 = [10.0, 4.269657522430364, 0.5899542484322242]\n"
                       "T_range = [0.05, 0.1]\nuncertainty = {kt = [1.6, 2.4]}\n"
                       "samples = 1000")


@pytest.mark.slow  # a user-plant solve of several seconds
def test_robust_weighting_on_a_users_parametric_plant(tmp_path):
    """One H for T in [0.05, 0.1] s and a +-20 % motor constant on the servo: verified, and
    an 81 x 161 grid of the box evaluated here by numpy eigenvalues of phi - theta G_W (not
    the kind's routes) finds nothing above the reported worst case beyond the exchange's
    tolerance (1e-6) and no gain above the limit 2 max |G0| = 20.

    The worst case runs along a ridge at the short end of T near k_t = 1.6 to 1.63, which
    the exchange's own check (13 x 5 points) missed by 1.4e-5 (so did a 41 x 61 grid
    here): the kind's denser final check (41 x 21) finds it, and the exchange goes on
    with that point and that grid. The limit is active along a curve of the box too, so
    the exchange holds the scenario set's gains inside it by a margin. Its minimax is
    local: 1000 random weightings hold one better over the box, and the exchange
    continued from it (rows with no IPOPT bound) ends lower than the IPOPT rounds."""
    from scipy.linalg import expm

    result = solve_text(tmp_path, ROBUST_SERVO)
    assert result.status == "optimal", result.message
    assert result.tables["comparison"]["columns"][1:4] == ["h1", "h2", "h3"]
    checks = {c["name"].split(" (")[0]: c for c in result.verification}
    assert checks["worst case over a denser grid"]["passed"]
    H = np.array(result.gains["H"])
    G0 = np.array([[10.0, 4.269657522430364, 0.5899542484322242]])
    B = np.array([[0], [0], [10.0]])
    exchange = result.tables["exchange"]
    column = {name: i for i, name in enumerate(exchange["columns"])}
    bounds = [row[column["ipopt_t"]] for row in exchange["rows"]]
    first = [i for i, b in enumerate(bounds) if np.isnan(b)][0]  # the continuations' rows
    assert exchange["rows"][first - 1][column["gain_margin"]] > 0
    assert (result.objective["value"]
            < exchange["rows"][first - 1][column["verified_worst"]] * (1 - 1e-5))
    periods = np.geomspace(0.05, 0.1, 81)
    worst, largest = 0.0, 0.0
    for kt in np.linspace(1.6, 2.4, 161):
        A = np.array([[0, 1, 0], [0, -0.5, kt], [0, -4.0, -20.0]])
        M = np.zeros((4, 4))
        M[:3, :3], M[:3, 3:] = A, B
        E = expm(M[None] * periods[:, None, None])
        phi, theta = E[:, :3, :3], E[:, :3, 3]
        D = phi - expm((A - B @ G0)[None] * periods[:, None, None])
        G_W = (H @ D) / (theta @ H)[:, None]
        loops = phi - theta[:, :, None] * G_W[:, None, :]
        worst = max(worst, np.abs(np.linalg.eigvals(loops)).max())
        largest = max(largest, np.abs(G_W).max())
    assert worst <= result.objective["value"] * (1 + 1e-6)
    assert largest <= 20.0 * (1 + 1e-6)


def test_robust_weighting_goes_on_when_ipopt_fails_in_a_round(tmp_path, monkeypatch):
    """A round in which IPOPT fails from every start (as the LST's second round does with
    some BLAS kernels) polishes from the last converged IPOPT point instead of failing,
    and reports its bound as NaN; with no converged point yet it fails. IPOPT is
    replaced here by its outcomes (a point, then none) on the servo's scenarios."""
    from redesign.design.weighting import robust as rw
    from redesign.errors import SolverError

    problem = load_problem(problem_file(tmp_path, ROBUST_SERVO))
    G0 = np.array([problem.design["G0"]], float)
    datas = [rw.scenario_data(problem.model, problem.model_params, G0, ["kt"],
                              np.array([T, kt])) for T in (0.05, 0.1) for kt in (1.6, 2.4)]
    S = 1.0 / np.linalg.norm(datas[0][0], axis=0)
    H0 = np.array([1.0, 1.0, 0.0])
    outcomes = [np.append(H0 / S, 0.9), None, None]
    monkeypatch.setattr(rw, "_solve_round", lambda *args: outcomes.pop(0))
    solve_round = rw._round_solver(datas[0], 20.0, [H0])
    H1, bound1 = solve_round(datas, None, 20.0)
    H2, bound2 = solve_round(datas, H1, 20.0)
    assert bound1 == 0.9 and np.isnan(bound2)
    # the failed round polished from the same IPOPT point, on the same set: the same H
    np.testing.assert_array_equal(H1, H2)
    first_round = rw._round_solver(datas[0], 20.0, [H0])
    with pytest.raises(SolverError, match="IPOPT failed from every start"):
        first_round(datas, None, 20.0)


def test_sampled_plant_cache_serves_only_the_same_a_and_b(tmp_path):
    """The delayed ZOH of a data model is kept by the values of A and B: alternating
    parameter values give each its own sampled loop (equal to a fresh model's, bitwise),
    and a caller editing the returned rows does not change the next answer."""
    text = SERVO.replace(
        "A = [[0, 1, 0], [0, -0.5, 2.0], [0, -4.0, -20.0]]",
        'A = [[0, 1, 0], [0, -0.5, "kt"], [0, -4.0, -20.0]]').replace(
        "[design]", 'zoh = {T = 0.05, delay = 0.02}\nfeedback = [["k1", 1.0, 0]]\n'
                    '[model.parameters]\nk1 = {default = 5.0, range = [0, 50]}\n'
                    'kt = {default = 2.0, range = [0.5, 5.0], unit = "N m/A"}\n[design]').replace(
        "q = [100, 1, 1]", "q = [100, 1, 1, 0]")
    path = problem_file(tmp_path, text)
    model = load_problem(path).model
    first = {kt: model.closed_loop_matrices({**model.params, "kt": kt})[0] for kt in (1.5, 3.0)}
    for kt in (1.5, 3.0, 1.5):
        again = model.closed_loop_matrices({**model.params, "kt": kt})[0]
        fresh = load_problem(path).model.closed_loop_matrices({**model.params, "kt": kt})[0]
        np.testing.assert_array_equal(again, first[kt])
        np.testing.assert_array_equal(again, fresh)
    assert not np.array_equal(first[1.5], first[3.0])
    rows, _ = model._sampled([[1.0]], [[1.0]], "numpy")
    rows[0][0] = -99.0
    assert model._sampled([[1.0]], [[1.0]], "numpy")[0][0][0] != -99.0


def test_extended_precision_loop_rounds_nothing_to_float64():
    """The 40-digit radius of a sampled data model is the radius of its float64 numbers
    under exact arithmetic: here dc-motor-delay-radius at its exported optimum (a
    triple root, where a 1e-18 rounding of one product A_ij T moves the radius by
    ~1e-6), against the loop rebuilt independently with mpmath's own expm and
    eigenvalues from the same float64 data (1e-12 relative; the two agreed only to
    8.5e-7 while the products were formed in float64). Constants of an expression are
    mpmath numbers too: "0.1*3" is not float64's 0.30000000000000004."""
    import mpmath

    import redesign
    from conftest import solved
    from redesign.models.expressions import mpmath_functions as mp_functions
    from redesign.kinds.spectral import extended_radius_at
    from redesign.models import expressions as ex

    _, result = solved("dc-motor-delay-radius")
    k1, k2 = result.gains["k1"], result.gains["k2"]
    problem = redesign.load("dc-motor-delay-radius")
    params = {**problem.model_params, "k1": k1, "k2": k2}
    ours = extended_radius_at(problem.model, params, ["k1", "k2"], [k1, k2])
    with mpmath.workdps(40):
        A = mpmath.matrix([[0, 1, 0], [0, -0.5, 2.0], [0, -4.0, -20.0]])
        B = mpmath.matrix([[0], [0], [10.0]])

        def blocks(t):  # e^{[[A, B], [0, 0]] t} = [[phi, gamma], [0, 1]]
            M = mpmath.zeros(4, 4)
            for i in range(3):
                for j in range(3):
                    M[i, j] = A[i, j] * t
                M[i, 3] = B[i, 0] * t
            E = mpmath.expm(M)
            return E[0:3, 0:3], E[0:3, 3]

        late, early = mpmath.mpf(0.05) - mpmath.mpf(0.02), mpmath.mpf(0.02)
        phi_a, gamma_a = blocks(late)
        phi_b, gamma_b = blocks(early)
        K = mpmath.matrix([[k1, k2, 0]])
        top, held = phi_a * phi_b - gamma_a * K, phi_a * gamma_b
        F = mpmath.zeros(4, 4)
        for i in range(3):
            for j in range(3):
                F[i, j] = top[i, j]
            F[i, 3] = held[i]
        for j in range(3):
            F[3, j] = -K[0, j]
        reference = max(abs(v) for v in mpmath.eig(F)[0])
        assert abs(ours - reference) <= 1e-12 * reference
        three_tenths = ex.parse("0.1*3", [], "A[0][0]")({}, mp_functions())
        assert three_tenths == mpmath.mpf(0.1) * 3 != mpmath.mpf(0.1 * 3)
