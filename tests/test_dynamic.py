"""Realisation of state feedback by output-feedback controllers (Kuo & Singh 1974, ch. 6)."""

import numpy as np
import pytest
from hypothesis import assume, given, settings, strategies as st

from redesign.design import dynamic as dy
from redesign.errors import DimensionError, ParameterError
from redesign.models import examples, lst

from conftest import assert_same_roots, solved

EX61 = examples.TripleLag.state_space({"a": 1.0})
C61, D61 = np.array([[1.0, 0.0, 0.0]]), np.zeros((1, 1))
LST = lst.state_space(lst.validate({}))
LAW_B = np.array([lst.CONTROL_LAWS["B"][0]])

coefficient = st.floats(-5, 5, allow_nan=False).filter(lambda v: abs(v) > 1e-3)


# --- series algebra (eq. 6-9, 6-31, 6-48) ---------------------------------------------------

@given(st.lists(coefficient, min_size=1, max_size=5), st.lists(coefficient, max_size=4))
def test_numerator_keeps_the_series(c, beta):
    """series_of(a, b) inverts numerator(c, beta) on the first q + 1 terms (tolerance: rounding)."""
    q = len(beta)
    a = dy.numerator(c, beta)
    back = dy.series_of(a, np.r_[1.0, beta], q + 1)
    expected = np.pad(np.asarray(c[:q + 1]), (0, max(0, q + 1 - len(c))))
    assert np.allclose(back, expected, rtol=1e-9, atol=1e-9 * max(1, np.abs(a).max()) ** 2)


@given(st.lists(st.floats(0.5, 50), min_size=3, max_size=3),
       st.lists(st.floats(0.0, 1.0), min_size=2, max_size=2))
def test_alpha_of_eq_6_31_corrected(g, beta):
    """alpha_k = g_(k+1)/g1 + beta_k + sum beta_(k-v) g_(v+1)/g1 (eq. 6-31 with the /g1 of E20)."""
    g1, g2, g3 = g
    a = dy.numerator([g1, g2, g3], beta) / g1
    assert a[1] == pytest.approx(g2 / g1 + beta[0], rel=1e-12)
    assert a[2] == pytest.approx(g3 / g1 + beta[1] + beta[0] * g2 / g1, rel=1e-12)


def test_phase_variable_form_gives_F_equal_G():
    """Eq. 6-29, 6-30: with C = [1 0 0], D = 0 in phase-variable form, O = I and F = G."""
    G = np.array([[20.0, 22.0, 11.0]])
    series = dy.truncated_series(*EX61, C61, D61, G)
    O = dy.derivative_stack(*EX61, C61, D61, G, 3)
    assert np.array_equal(O, np.eye(3))
    assert np.allclose(series.F, G, rtol=1e-14)


# --- closed loops -------------------------------------------------------------------------

@st.composite
def plants(draw):
    n = draw(st.integers(2, 4))
    # Entries on a 1/4 grid: exact zeros (structure) and no denormal-sized inputs.
    entry = st.integers(-12, 12).map(lambda k: k / 4)
    A = np.array(draw(st.lists(entry, min_size=n * n, max_size=n * n))).reshape(n, n)
    B = np.array(draw(st.lists(entry, min_size=n, max_size=n))).reshape(n, 1)
    C = np.array(draw(st.lists(entry, min_size=n, max_size=n))).reshape(1, n)
    poles = -np.array(draw(st.lists(st.floats(0.5, 5), min_size=n, max_size=n, unique=True)))
    return A, B, C, poles


def _controllable(A, B):
    from redesign.analysis.canonical import controllability_matrix

    return np.linalg.cond(controllability_matrix(A, B)) < 1e6


def _observable_closed_loop(A, B, C, G):
    O = dy.derivative_stack(A, B, C, np.zeros((1, 1)), G, A.shape[0])
    return np.linalg.cond(O) < 1e6


@settings(max_examples=60, deadline=None)
@given(plants())
def test_truncated_series_keeps_state_feedback_poles(plant):
    """Eq. 6-18: the series controller's closed loop contains every pole of A - BG.

    Poles from the polynomial-matrix pencil; tolerance 1e-6 relative for
    stacks with condition number < 1e6.
    """
    from redesign.design.placement import place_poles

    A, B, C, poles = plant
    assume(_controllable(A, B))
    G = place_poles(A, B, poles)[0]  # exact single-input placement (near-equal poles too)
    assume(_observable_closed_loop(A, B, C, G))
    series = dy.truncated_series(A, B, C, np.zeros((1, 1)), G)
    assert np.linalg.norm(series.F @ dy.derivative_stack(A, B, C, np.zeros((1, 1)), G, series.p)
                          - G) <= 1e-8 * np.linalg.norm(G)
    try:
        found = dy.truncated_poles(A, B, C, np.zeros((1, 1)), series)
    except ParameterError:
        # Only possible when a fed-back derivative sees u directly (C A^k B != 0, k < p - 1).
        markov = [abs((C @ np.linalg.matrix_power(A, k) @ B).item()) for k in range(series.p - 1)]
        assert max(markov) > 1e-9
        return
    assert dy.contains_poles(found, poles) <= 1e-6


def test_pencil_matches_the_characteristic_polynomial():
    """Continuous truncated poles: pencil route vs. roots of den_G + num_G c(s) (SISO, LST law B)."""
    import control

    A, B = LST
    C = np.eye(4)[:1]
    series = dy.truncated_series(A, B, C, np.zeros((1, 1)), LAW_B)
    tf = control.ss2tf(control.ss(A, B, C, 0))
    num, den = np.asarray(tf.num[0][0]), np.asarray(tf.den[0][0])
    num = np.trim_zeros(np.where(np.abs(num) <= 1e-12 * np.abs(num).max(), 0.0, num), "f")
    char = np.polyadd(den, np.polymul(num, series.coefficients[0, 0][::-1]))
    roots = np.roots(char)
    found = dy.truncated_poles(A, B, C, np.zeros((1, 1)), series)
    assert len(found) == 4
    assert max(dy.contains_poles(found, roots), dy.contains_poles(roots, found)) <= 1e-8


def test_realised_controller_tends_to_the_series_as_its_poles_move_out():
    """With beta scaled by eps -> 0 the slow closed-loop poles approach A - BG (Example 6-1)."""
    G = np.array([[20.0, 22.0, 11.0]])
    series = dy.truncated_series(*EX61, C61, D61, G)
    distances = []
    for eps in (1e-1, 1e-2, 1e-3):
        elements = dy.controller_elements(series, [[[0.15 * eps, 0.005 * eps ** 2]]])
        loop = dy.closed_loop(*EX61, C61, D61, dy.controller_system(elements))
        slow = [p for p in np.linalg.eigvals(loop.A) if abs(p) < 100]
        distances.append(dy.contains_poles(slow, [-10, -1 + 1j, -1 - 1j]))
    assert distances[0] > distances[1] > distances[2]
    assert distances[2] < 1e-2


def test_discrete_stack_needs_A_minus_BG():
    """E18: eq. 6-60's A^-1 (seed) misses the eigenvalues 0.5 +/- j0.5; (A - BG)^-1 keeps them."""
    params = {"a": 1.0, "T": 1.0}
    A, B = examples.SampledMotor.state_space(params)
    C, D = examples.SampledMotor.output_matrix(params, ["y"])
    e = np.exp(-1.0)
    G = np.array([[0.5 - e, e]])
    ours = dy.truncated_series(A, B, C, D, G, discrete=True)
    target = [0.5 + 0.5j, 0.5 - 0.5j]
    assert dy.contains_poles(dy.truncated_poles(A, B, C, D, ours), target) <= 1e-12
    seed_stack = np.vstack([C, C @ np.linalg.inv(A)])
    seed_F = G @ np.linalg.inv(seed_stack)
    seed = dy.Series(seed_F, seed_F.reshape(1, 2, 1).transpose(0, 2, 1).reshape(1, 1, 2), 2,
                     [0, 1], 0, True)
    assert dy.contains_poles(dy.truncated_poles(A, B, C, D, seed), target) > 0.02


@given(st.floats(0.1, 5.0), st.floats(0.05, 3.0))
def test_sampled_motor_is_the_zoh_of_the_motor(a, T):
    """SampledMotor's G(z) equals python-control's ZOH of 1/(s (s + a)) (tolerance 1e-9)."""
    import control

    params = {"a": a, "T": T}
    A, B = examples.SampledMotor.state_space(params)
    C, _ = examples.SampledMotor.output_matrix(params, ["y"])
    ours = control.ss2tf(control.ss(A, B, C, 0, T))
    ref = control.sample_system(control.tf([1.0], [1.0, a, 0.0]), T, "zoh")
    w = np.exp(1j * np.linspace(0.1, 3.0, 7))
    assert np.allclose(ours(w), ref(w), rtol=1e-9)


# --- bad input ------------------------------------------------------------------------------

def test_too_few_series_terms():
    with pytest.raises(DimensionError, match="eq. 6-20"):
        dy.truncated_series(*LST, np.eye(4)[:1], np.zeros((1, 1)), LAW_B, p=3)


def test_outputs_that_do_not_determine_the_state():
    """The gimbal rate x3 alone does not see theta_V: no realisation for any p."""
    with pytest.raises(ParameterError, match="do not determine the state"):
        dy.truncated_series(*LST, np.eye(4)[2:3], np.zeros((1, 1)), LAW_B)


def test_given_p_with_a_singular_stack():
    """theta_V and omega_V with p = 2: theta_V' = omega_V makes the 4 x 4 stack singular."""
    with pytest.raises(ParameterError, match="rank 3"):
        dy.truncated_series(*LST, np.eye(4)[:2], np.zeros((2, 1)), LAW_B, p=2)


def test_improper_controller_is_refused():
    series = dy.truncated_series(*EX61, C61, D61, np.array([[20.0, 22.0, 11.0]]))
    with pytest.raises(ParameterError, match="improper"):
        dy.controller_elements(series, [[[0.15, 0.0]]])
    with pytest.raises(DimensionError, match="needs 2"):
        dy.controller_elements(series, [[[0.15]]])


def test_cli_reports_bad_output_names(run_cli):
    code, _, err = run_cli("solve", "lst-output-feedback", "--set", "design.outputs=['x9']")
    assert code == 2 and "design.outputs[0]" in err and "Traceback" not in err


def test_unobservable_outputs_fail_cleanly(run_cli):
    code, out, err = run_cli("solve", "lst-output-feedback", "--set", "design.outputs=['x3']")
    assert code == 1 and "do not determine the state" in out + err


# --- the named problems ---------------------------------------------------------------------

def test_example_6_1_closed_loop_and_cascade():
    """Eq. 6-40 denominator; numerator s^2 + 30 s + 200 (E17): DC gain 1/g1 as with state feedback."""
    _, result = solved("ex6-1-dynamic-controller")
    num = np.array(result.closed_loop["transfer"]["num"])
    den = np.array(result.closed_loop["transfer"]["den"])
    assert np.allclose(num, [1.0, 30.0, 200.0], rtol=1e-12)
    assert num[-1] / den[-1] == pytest.approx(1 / 20, rel=1e-12)
    assert result.status == "optimal"
    assert {c["name"] for c in result.verification} >= {
        "cascade G_c = 1/(1 + G(H - 1)) gives the same Y/R (eq. 6-32)"}


def test_lst_static_output_feedback_is_exact(run_cli):
    """Law A uses theta_V and omega_V only: measured directly, the controller is two gains."""
    from redesign.problems import load_problem
    from redesign.problems.registry import solve_problem

    problem = load_problem("lst-output-feedback",
                           overrides=["design.law='A'", "design.outputs=['theta_v', 'omega_v']"])
    result = solve_problem(problem)
    assert result.status == "optimal"
    assert result.controller["num"] == [[[5758.0], [1371.0]]]
    assert result.objective["value"] <= 1e-12


def test_lst_optimum_beats_a_dense_line_of_equal_poles():
    """Independent route: all three poles equal, 200 magnitudes across the band; none is better."""
    from redesign.kinds import dynamic as dk

    problem, result = solved("lst-output-feedback")
    A, B, C, D, dt, G = dk._plant_and_gain(problem)
    series = dy.truncated_series(A, B, C, D, G)
    low, high = result.gains["pole_band"]
    times = dk._times(result.closed_loop["horizon_s"], None)
    y_sf = dk._responses(A, B, C, D, G, None, times, None)[0]
    values = []
    for w in np.geomspace(low, high, 200):
        betas = dy.betas_from_poles(series, [[[-w] * 3]])
        value = dk._objective(A, B, C, D, series, betas, times, y_sf)
        values.append(np.inf if value is None else value)
    assert min(values) >= result.objective["value"] * (1 - 1e-9)
    assert not np.all(np.isfinite(values)), "the band has unstable stretches (law B)"


def test_two_input_plant_realised_from_its_exported_controller():
    """The two-input aircraft (aircraft-lateral-optimal-h), outputs yaw rate and bank
    angle, its LQR law realised with first-order elements (beta = 0.01 s for all four):
    the 2 x 2 controller exported as JSON (num, den per element), closed around the
    plant by python-control (each element tf -> ss, feedback), has the closed-loop
    poles the result reports (1e-6 relative: tf2ss and feedback add rounding); its
    truncated series keeps the state-feedback poles; and output-feedback finds a
    verified stable realisation from three outputs."""
    import json

    import control

    import redesign

    problem = redesign.load("aircraft-lateral-optimal-h")
    A, B = problem.model.state_space(problem.model_params)
    C = np.array([[0, 0, 1.0, 0], [0, 0, 0, 1.0]])
    G = np.array(problem.design["laws"][0][0])
    plant = control.ss(A, B, C, np.zeros((2, 2)))
    design = {"G": G.tolist(), "outputs": ["y[0]", "y[1]"]}
    result = redesign.solve(redesign.Problem(kind="dynamic-controller", plant=plant,
                                             design={**design, "beta": [0.01]}))
    assert result.status == "optimal", result.message
    ctl = json.loads(redesign.export_text(result, "json"))["controller"]
    assert np.shape(ctl["num"])[:2] == (2, 2)  # inputs x outputs
    # H (2 x 2) assembled from its four SISO elements, u_i = sum_j H_ij y_j
    # (python-control converts SISO transfer functions only)
    blocks = [(i, j, control.ss(control.tf(ctl["num"][i][j], ctl["den"][i][j])))
              for i in range(2) for j in range(2)]
    k = sum(b.nstates for _, _, b in blocks)
    Ac, Bc, Cc, Dc, at = np.zeros((k, k)), np.zeros((k, 2)), np.zeros((2, k)), np.zeros((2, 2)), 0
    for i, j, b in blocks:
        sl = slice(at, at + b.nstates)
        Ac[sl, sl], Bc[sl, j], Cc[i, sl] = b.A, np.ravel(b.B), np.ravel(b.C)
        Dc[i, j] += float(np.ravel(b.D)[0])
        at += b.nstates
    loop = control.feedback(plant, control.ss(Ac, Bc, Cc, Dc), sign=-1)
    poles = np.linalg.eigvals(np.asarray(loop.A))
    assert_same_roots(poles, result.closed_loop["poles"], rtol=1e-6, atol=1e-9)
    # the truncated series (derivative feedback) keeps the state-feedback poles exactly;
    # the realised elements' poles at -100 move them, and the loop stays stable
    assert_same_roots(result.closed_loop["truncated_series_poles"],
                      np.linalg.eigvals(A - B @ G), rtol=1e-9)
    assert poles.real.max() < 0
    # output-feedback on two inputs, measuring roll rate, bank angle and yaw rate: a
    # verified search (its own multistart and re-simulation checks), a stable loop
    C3 = np.array([[0, 1.0, 0, 0], [0, 0, 0, 1.0], [0, 0, 1.0, 0]])
    searched = redesign.solve(redesign.Problem(
        kind="output-feedback", plant=control.ss(A, B, C3, np.zeros((3, 2))),
        design={"G": G.tolist(), "outputs": ["y[0]", "y[1]", "y[2]"], "samples": 32}))
    assert searched.status == "optimal", searched.message
    assert np.array(searched.closed_loop["poles"], complex).real.max() < 0


# --- new-user cases (issue 30): honest output-feedback results, fast search, clear errors ---

def _two_mass(damping):
    """Two unit masses joined by a unit spring and a damper, force on mass 1, y = x2."""
    c = damping
    A = np.array([[0, 1, 0, 0], [-1, -c, 1, c], [0, 0, 0, 1], [1, c, -1, -c]], float)
    return A, np.array([[0.0], [1.0], [0.0], [0.0]]), np.array([[0.0, 0.0, 1.0, 0.0]])


def test_output_feedback_says_what_is_optimal_and_compares_the_poles():
    """The realised loop of the damped two-mass spring keeps none of the requested poles
    -1 .. -4 exactly: the message says the optimum is the mismatch's, and the
    pole_comparison table pairs every requested pole with the nearest closed-loop pole.
    The closed loop rebuilt from the exported controller num/den by python-control has
    the reported poles (relative 1e-8: a polynomial realisation of poles up to ~235 rad/s)."""
    import control

    import redesign

    A, B, C = _two_mass(0.1)
    result = redesign.solve(redesign.problem(
        "output-feedback", control.ss(A, B, C, 0), {"poles": [[-k, 0.0] for k in range(1, 5)]}))
    assert result.status == "optimal", result.message
    assert result.message.startswith("optimal for the mismatch")
    assert f"{100 * result.objective['value']:.3g} %" in result.message
    rows = result.tables["pole_comparison"]["rows"]
    assert sorted(r[0].real for r in rows) == pytest.approx([-4, -3, -2, -1])
    achieved = np.asarray(result.closed_loop["poles"], complex)
    for p, q, distance in rows:
        assert np.min(np.abs(achieved - q)) == 0.0
        assert distance == pytest.approx(abs(p - q) / max(abs(p), 1.0))
        assert np.min(np.abs(achieved - p)) == pytest.approx(abs(p - q))
    assert max(r[2] for r in rows) > 1e-2  # the realised loop does move the poles
    controller = control.tf(result.controller["num"], result.controller["den"])
    loop = control.feedback(control.ss(A, B, C, 0), controller)
    assert_same_roots(np.linalg.eigvals(control.ss(loop).A), achieved, rtol=1e-8)


def test_feedback_arrays_are_python_controls_feedback():
    """Bit for bit the matrices of control.feedback (sign -1), with a direct term."""
    import control

    rng = np.random.default_rng(4)
    plant = (rng.normal(size=(3, 3)), rng.normal(size=(3, 2)), rng.normal(size=(2, 3)),
             rng.normal(size=(2, 2)))
    controller = (rng.normal(size=(2, 2)), rng.normal(size=(2, 2)), rng.normal(size=(2, 2)),
                  rng.normal(size=(2, 2)))
    expected = control.feedback(control.ss(*plant), control.ss(*controller), sign=-1)
    for got, want in zip(dy.feedback_arrays(plant, controller),
                         (expected.A, expected.B, expected.C, expected.D)):
        np.testing.assert_array_equal(got, want)
    with pytest.raises(ParameterError, match="not well posed"):
        dy.feedback_arrays((np.zeros((1, 1)), np.ones((1, 1)), np.ones((1, 1)), np.ones((1, 1))),
                           (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), -np.ones((1, 1))))


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 6), count=st.integers(2, 700))
def test_sampled_step_is_the_closed_form(seed, n, count):
    """y(t) = C A^-1 (e^{At} - I) B at every sample (scipy expm per instant), for random
    stable systems: 1e-12 of the response's size (one expm against doubled products)."""
    from scipy.linalg import expm

    from redesign.analysis.response import sampled_step

    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n)) - (np.abs(rng.normal(size=(n, n))).sum() + 0.5) * np.eye(n)
    B, C = rng.normal(size=(n, 1)), rng.normal(size=(2, n))
    times = np.linspace(0.0, 5.0, count)
    got = sampled_step(A, B, C, times)
    exact = np.array([C @ np.linalg.solve(A, (expm(A * t) - np.eye(n)) @ B) for t in times])
    assert np.abs(got - exact[:, :, 0]).max() <= 1e-12 * max(np.abs(exact).max(), 1e-300)


def test_unstable_realisation_says_why_and_how_to_choose_beta():
    from redesign.problems import load_problem
    from redesign.problems.registry import solve_problem

    result = solve_problem(load_problem("ex6-1-dynamic-controller", ["design.beta=[1.0, 0.1]"]))
    assert result.status == "failed"
    assert result.message.startswith("the closed loop with the realised controller is "
                                     "unstable: max Re s = 0.9395")
    assert "-8.873, -1.127" in result.message and "design.beta" in result.message


@pytest.mark.parametrize("beta", ["[]", "[0.15]"])
def test_too_few_beta_coefficients_are_bad_input(run_cli, beta):
    code, _, err = run_cli("solve", "ex6-1-dynamic-controller", "--set", f"design.beta={beta}")
    assert code == 2
    assert "design.beta: element (1, 1) keeps 3 series terms and needs 2" in err
    assert err.count("\n") == 1
