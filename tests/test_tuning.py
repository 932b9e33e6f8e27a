"""Structured tuning (kind ``tune``): structures, loops, goals and their gradients, the
nonsmooth method, the named tuning problems rebuilt from their exports, bad input."""

import json
import tomllib
import warnings

import control
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from redesign.design.tuning import goals as gl
from redesign.design.tuning.loop import GeneralisedPlant, closed_loop, loop_at_input
from redesign.design.tuning.margins import loop_margins
from redesign.design.tuning.nonsmooth import min_norm_in_hull, minimise
from redesign.design.tuning.structures import Tunable, make_structure, tustin

from conftest import solved


def _tf_at(Ak, Bk, Ck, Dk, s):
    k = Ak.shape[0]
    return Ck @ np.linalg.solve(s * np.eye(k) - Ak, Bk) + Dk if k else Dk


@settings(max_examples=25, deadline=None)
@given(kp=st.floats(-10, 10), ki=st.floats(-10, 10), kd=st.floats(-10, 10),
       tf=st.floats(0.01, 2), w=st.floats(0.01, 100))
def test_pid_realisation_is_its_transfer_function(kp, ki, kd, tf, w):
    """kp + ki/s + kd s/(tf s + 1) at s = j w, from the realisation (1e-9 relative: one
    2 x 2 solve)."""
    s = make_structure("pid", [Tunable("kp", kp, -10, 10), Tunable("ki", ki, -10, 10),
                               Tunable("kd", kd, -10, 10)], {"tf": tf}, 1, 1)
    got = _tf_at(*s.matrices(s.start), 1j * w)[0, 0]
    want = kp + ki / (1j * w) + kd * 1j * w / (tf * 1j * w + 1)
    assert got == pytest.approx(want, rel=1e-9, abs=1e-9)


def test_lead_lag_and_tustin():
    """k (s + z)/(s + p), and its Tustin image at z = e^{j w T} equals C at s = (2/T)(z-1)/(z+1)."""
    s = make_structure("lead-lag", [Tunable("k", 2.0, 0, 5), Tunable("z", 1.0, 0, 5),
                                    Tunable("p", 10.0, 0, 50)], {}, 1, 1)
    M = s.matrices(s.start)
    for w in (0.1, 1.0, 30.0):
        assert _tf_at(*M, 1j * w)[0, 0] == pytest.approx(2 * (1j * w + 1) / (1j * w + 10),
                                                         rel=1e-12)
    T = 0.05
    D = tustin(*M, T)
    for w in (0.1, 3.0, 40.0):
        z = np.exp(1j * w * T)
        s_ = 2 / T * (z - 1) / (z + 1)
        assert _tf_at(*D, z)[0, 0] == pytest.approx(_tf_at(*M, s_)[0, 0], rel=1e-10)


def _random_plant(rng, n=3, nw=2, nu=2, nz=2, ny=2, dyu=False):
    A = rng.standard_normal((n, n)) - 3 * np.eye(n)
    B = rng.standard_normal((n, nw + nu))
    C = rng.standard_normal((nz + ny, n))
    D = rng.standard_normal((nz + ny, nw + nu)) * 0.3
    if not dyu:
        D[nz:, nw:] = 0.0
    names_in = [f"w{i}" for i in range(nw)] + [f"u{i}" for i in range(nu)]
    names_out = [f"z{i}" for i in range(nz)] + [f"y{i}" for i in range(ny)]
    signals = {"w": names_in[:nw], "u": names_in[nw:], "z": names_out[:nz], "y": names_out[nz:]}
    return (A, B, C, D), GeneralisedPlant.from_matrices(A, B, C, D, names_in, names_out, signals)


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 10_000), dyu=st.booleans())
def test_closed_loop_is_python_controls_lft(seed, dyu):
    """The closed loop from w to z equals control.StateSpace.lft of the plant and the controller at
    three frequencies (1e-8 relative), with and without a feedthrough Dyu."""
    rng = np.random.default_rng(seed)
    (A, B, C, D), plant = _random_plant(rng, dyu=dyu)
    Ak, Bk = -2 * np.eye(1) + 0.1 * rng.standard_normal((1, 1)), rng.standard_normal((1, 2))
    Ck, Dk = rng.standard_normal((2, 1)), 0.2 * rng.standard_normal((2, 2))
    ours = closed_loop(plant, Ak, Bk, Ck, Dk)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        theirs = control.ss(A, B, C, D).lft(control.ss(Ak, Bk, Ck, Dk), nu=2, ny=2)
    for w in (0.1, 1.0, 10.0):
        G = ours[2] @ np.linalg.solve(1j * w * np.eye(ours[0].shape[0]) - ours[0], ours[1]) + \
            ours[3]
        np.testing.assert_allclose(G, theirs(1j * w), rtol=1e-8, atol=1e-10)


def test_loop_margins_are_python_controls():
    """Margins of L = P C for three loops, ours against control.stability_margins (1e-7)."""
    s = control.tf("s")
    for P, C in ((1 / (s + 1) ** 3, 2.0 + 0.5 / s), (1 / (s * (s + 2)), 3.0 * (s + 1) / (s + 5)),
                 (4 / ((s + 1) * (s ** 2 + 0.4 * s + 4)), 0.8 + 0.3 / s)):
        L = control.ss(P * C)
        gm, pm, _, _ = loop_margins(L.A, L.B, L.C, L.D)
        cgm, cpm = control.stability_margins(P * C)[:2]
        assert pm == pytest.approx(cpm, rel=1e-7)
        if np.isfinite(cgm):
            assert gm == pytest.approx(20 * np.log10(cgm), rel=1e-7)


def test_tunables_at_a_bound_of_their_range_are_named():
    """The message names a tunable at a bound (the range, not the goals, limits the
    answer); a PID's ki at 0 says that its integral action is off."""
    from redesign.kinds.tune import tunables_at_bounds

    structure = make_structure("pid", [Tunable("kp", 3.0, 0.0, 40.0),
                                       Tunable("ki", 0.5, 0.0, 40.0),
                                       Tunable("kd", 1.0, 0.0, 20.0)], {"tf": 0.02}, 1, 1)
    assert tunables_at_bounds(structure, np.array([12.0, 0.5, 3.0])) == []
    notes = tunables_at_bounds(structure, np.array([40.0, 4e-14, 3.0]))
    assert notes[0] == "kp at its upper bound 40"
    assert notes[1].startswith("ki at its lower bound 0: the integral action is off")
    assert len(notes) == 2
    assert tunables_at_bounds(structure, np.array([40.0 - 1e-6, 1e-6, 3.0])) == []


def test_a_pole_at_the_origin_has_damping_one_on_either_side_of_it():
    """An integrator left at gain ~0 puts a pole at s = 0 (z = 1) that a rounding places
    on either side: its damping is 1 there, as at 0 exactly, in s and in z; a pole away
    from the origin keeps its own (-1 for s = +0.1, 1/sqrt 2 for -1 +- 1j)."""
    from redesign.design.tuning.goals import poles_damping

    s = np.array([0.0, 1e-15, -1e-15, 0.1, -1 + 1j, -1 - 1j])
    expected = [1.0, 1.0, 1.0, -1.0, 2 ** -0.5, 2 ** -0.5]
    np.testing.assert_allclose(poles_damping(s, None), expected, rtol=1e-12)
    z = np.exp(s * 0.05)
    z[1], z[2] = 1 + 4e-16, 1 - 2e-16  # the roundings of an integrator's pole at z = 1
    np.testing.assert_allclose(poles_damping(z, 0.05), expected, rtol=1e-9)


@pytest.mark.parametrize("dt", [None, 0.05])
def test_margins_at_the_ends_of_the_frequency_axis_are_python_controls(dt):
    """Loops around unstable plants without an integrator have L(0) < 0: a phase crossover
    at w = 0 (the loop is lost when its gain is lowered by |L(0)|, a negative margin in
    dB), and a sampled loop may cross at the Nyquist frequency; missed, the gain margin
    read infinite. Ours against control.stability_margins (1e-7), continuous and
    sampled by zero-order hold; the second loop's integrator has the gain 4e-14 a search
    left at its bound 0 (python-control finds its crossover far below our grid)."""
    s = control.tf("s")
    for P, C in ((1 / (s ** 2 - 1), 40 + 9.7 * s / (0.02 * s + 1)),
                 (1 / (s ** 2 - 1), 40 + 4e-14 / s + 9.7 * s / (0.02 * s + 1)),
                 (2 / (s - 1), 1.5 + 0 * s),
                 (1 / (s ** 2 - 1), 3 * (s + 1) / (0.1 * s + 1)), (1 / (s + 1) ** 3, 2.0 + 0.5 / s)):
        L = control.ss(P * C)
        if dt is not None:
            L = control.c2d(L, dt)
        gm, pm, _, _ = loop_margins(L.A, L.B, L.C, L.D, dt)
        with warnings.catch_warnings():  # python-control's note on its method for sampled loops
            warnings.simplefilter("ignore")
            cgm, cpm = control.stability_margins(L)[:2]
        assert pm == pytest.approx(cpm, rel=1e-7)
        assert gm == pytest.approx(20 * np.log10(cgm), rel=1e-7)


def test_a_gain_margin_at_zero_frequency_has_the_gradient_of_its_value():
    """P control u = -k x of x' = x + 2 u: L(0) = -2k, a gain margin of -20 log10(2k) dB at
    w = 0 (the crossover stays there as k moves); the margins goal's gradient is the
    difference quotient of its value (relative 1e-6 at step 1e-6)."""
    from redesign.design.tuning import tuner

    plant = GeneralisedPlant.from_matrices([[1.0]], [[1.0, 2.0]], [[1.0], [-1.0]],
                                           np.zeros((2, 2)), ["d", "u"], ["z", "y"],
                                           {"w": ["d"], "u": ["u"], "z": ["z"], "y": ["y"]})
    structure = make_structure("pid", [Tunable("kp", 1.3, 0.0, 10.0)], {}, 1, 1)
    goal = gl.Goal("margins", 1.0, hard=True, loop=0, gain_db=6.0, phase_deg=10.0)
    margins = tuner.TuningProblem(structure, [goal], [plant]).margins_of(0)
    k = np.array([1.3])
    gm, pm = margins(k, goal)
    assert gm == pytest.approx(-20 * np.log10(2 * 1.3), rel=1e-12)
    n, g = margins(k, goal, gradient=True)
    assert n == goal.normalised((gm, pm)) and n > goal.margin_pieces(gm, pm)[1]
    h = 1e-6
    difference = (goal.normalised(margins(k + h, goal)) -
                  goal.normalised(margins(k - h, goal))) / (2 * h)
    assert g[0] == pytest.approx(difference, rel=1e-6)


@settings(max_examples=40, deadline=None)
@given(a=st.floats(0.3, 30.0), b=st.floats(-0.95, 0.95), lo=st.floats(0.0, 5.0))
def test_refined_roots_are_brents(a, b, lo):
    """Every root of sin(a w) - b bracketed on a grid, refined at once by safeguarded
    Newton, is scipy's brentq root to within both tolerances, XTOL + RTOL |w| (each of
    the two methods stops within it of the root)."""
    from scipy.optimize import brentq

    from redesign.design.tuning.margins import RTOL, XTOL, refine_roots

    w = np.linspace(lo, lo + 20.0, 400)
    f = np.sin(a * w) - b
    k = np.flatnonzero(np.sign(f[:-1]) != np.sign(f[1:]))
    got = refine_roots(lambda v, i: (np.sin(a * v) - b, a * np.cos(a * v)), w[k], w[k + 1])
    expected = [brentq(lambda v: np.sin(a * v) - b, w[i], w[i + 1], xtol=XTOL, rtol=RTOL)
                for i in k]
    assert len(got) == len(k) and np.all((got >= w[k]) & (got <= w[k + 1]))
    np.testing.assert_allclose(got, expected, rtol=0, atol=2 * (XTOL + RTOL * (lo + 20.0)))


@pytest.mark.parametrize("modal", [True, False])
@pytest.mark.parametrize("dt", [None, 0.1])
def test_loop_response_slope_is_its_difference_quotient(modal, dt):
    """dL/dw of the margins' response (modal form, and the stacked solves used where the
    eigenvectors are ill conditioned: a Jordan block) against central differences
    (relative 1e-7 at step 1e-6 rad/s)."""
    from redesign.design.tuning.margins import _response

    A = np.array([[-1.0, 2.0, 0.0], [0.0, -3.0, 1.0], [0.5, 0.0, -2.0]]) if modal else \
        np.array([[-2.0, 1.0, 0.0], [0.0, -2.0, 1.0], [0.0, 0.0, -2.0]])
    if dt is not None:
        A = np.eye(3) + dt * A
    B, C, D = np.array([[1.0], [0.5], [2.0]]), np.array([[1.0, -1.0, 0.5]]), np.array([[0.1]])
    L = _response(A[None], B[None], C[None], D[None], dt)
    w, m = np.array([0.3, 1.7, 9.0]), np.zeros(3, int)
    h = 1e-6
    np.testing.assert_allclose(L(w, m)[1], (L(w + h, m)[0] - L(w - h, m)[0]) / (2 * h),
                               rtol=1e-7)


def test_loop_at_input_is_the_loop_transfer():
    """Broken at u, the loop of u = K y on y = -P u is L = K P (negative feedback)."""
    P = control.ss(control.tf([1.0], [1.0, 3.0, 2.0]))
    A, B, C = P.A, P.B, P.C
    plant = GeneralisedPlant.from_matrices(A, B, np.vstack([C, -C]), np.zeros((2, 1)), ["u"],
                                           ["z", "y"], {"w": [], "u": ["u"], "z": ["z"],
                                                        "y": ["y"]})
    L = loop_at_input(plant, np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)),
                      np.array([[5.0]]), 0)
    for w in (0.3, 2.0):
        got = (L[2] @ np.linalg.solve(1j * w * np.eye(2) - L[0], L[1]) + L[3])[0, 0]
        assert got == pytest.approx(5.0 / ((1j * w) ** 2 + 3j * w + 2), rel=1e-12)


def _point(seed, dt=None):
    rng = np.random.default_rng(seed)
    (A, B, C, D), plant = _random_plant(rng)
    D[:2, :2] = 0.0  # strictly proper w -> z, for H2
    plant.Dzw[:] = 0.0
    plant.Dzu[:] = 0.0
    s = make_structure("static", [Tunable(n, 0.1 * rng.standard_normal(), -5, 5)
                                  for n in ("K11", "K12", "K21", "K22")], {}, 2, 2)
    return gl.LoopPoint(lambda x: closed_loop(plant, *s.matrices(x)), s.start, dt,
                        np.ones(4)), s


@pytest.mark.parametrize("kind,target", [("hinf", 2.0), ("h2", 1.5),
                                         ("spectral-abscissa", -0.5), ("damping", 0.4)])
def test_goal_gradients_are_their_difference_quotients(kind, target):
    """Each goal's gradient (eigenvalue, singular-vector, Gramian formulas) against central
    differences of its value, at random stable points where the goal is smooth
    (relative 1e-5: differences of step 1e-6)."""
    checked = 0
    for seed in range(40):
        point, s = _point(seed)
        if np.linalg.eigvals(point.A).real.max() >= 0:
            continue
        goal = gl.Goal(kind, target)
        n, g = gl.value_and_gradient(goal, point)
        h = 1e-6
        fd = []
        for k in range(4):
            up, down = point.x.copy(), point.x.copy()
            up[k] += h
            down[k] -= h
            fd.append((gl.value_and_gradient(goal, gl.LoopPoint(point.closed, up, None,
                                                                np.ones(4)))[0] -
                       gl.value_and_gradient(goal, gl.LoopPoint(point.closed, down, None,
                                                                np.ones(4)))[0]) / (2 * h))
        np.testing.assert_allclose(g, fd, rtol=1e-5, atol=1e-7 * max(1.0, abs(n)))
        checked += 1
        if checked == 3:
            break
    assert checked == 3


def test_min_norm_point_of_a_hull():
    """The smallest element of conv{(1, 0), (0, 1)} is (1/2, 1/2); of {(1, 0), (-1, 0), (0, 1)}
    the origin lies on the edge: norm 0."""
    d, lam = min_norm_in_hull(np.array([[1.0, 0.0], [0.0, 1.0]]))
    np.testing.assert_allclose(d, [0.5, 0.5], atol=1e-9)
    np.testing.assert_allclose(lam, [0.5, 0.5], atol=1e-9)
    d, _ = min_norm_in_hull(np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0]]))
    assert np.linalg.norm(d) <= 1e-9


def test_bfgs_with_gradient_sampling_on_a_nonsmooth_rosenbrock():
    """f = 8 |x1^2 - x2| + (1 - x1)^2 (nonsmooth along the parabola; Lewis & Overton's
    example): the minimum is (1, 1), f = 0. f is reached to 1e-8; along the valley f grows
    as (1 - x1)^2, so x only to its square root, 1e-4; the stationarity is small."""
    def fg(x, gradient=True):
        r = x[0] ** 2 - x[1]
        sign = np.sign(r) if r != 0 else 1.0
        return (8 * abs(r) + (1 - x[0]) ** 2,
                np.array([16 * x[0] * sign - 2 * (1 - x[0]), -8 * sign]))
    found = minimise(fg, np.array([-1.2, 1.0]), max_iter=400)
    assert found.f <= 1e-8
    np.testing.assert_allclose(found.x, [1.0, 1.0], atol=1e-4)
    assert found.stationarity <= 1e-3


# ---- the named tuning problems, rebuilt as a user would from their exports ---------------

def test_p66_as_a_tuning_problem_is_the_min_spectral_radius_answer():
    """p66-tune reaches the triple-root limit of p66-min-spectral-radius (the same Schur-Cohn
    route), and says how far it improved on the start (Table 1's 0.838 at 0.4, 0.2)."""
    _, tuned = solved("p66-tune")
    _, seed = solved("p66-min-spectral-radius")
    assert tuned.status == "optimal" and tuned.kind == "tune"
    assert tuned.objective["limit"] == pytest.approx(seed.objective["limit"], rel=1e-12)
    assert tuned.gains["lag_over_taurod"] == pytest.approx(seed.gains["lag_over_taurod"],
                                                           rel=1e-12)
    row = tuned.tables["goals"]["rows"][1]
    assert row[-1] is True and row[5] > 0.8 > 0.2 > row[6]


def test_p66_robust_tuning_is_the_robust_redesign():
    _, tuned = solved("p66-robust-tune")
    _, seed = solved("p66-robust-redesign")
    assert tuned.status == "optimal"
    assert tuned.objective["value"] == pytest.approx(seed.objective["value"], rel=1e-12)


@pytest.mark.slow  # a long named problem (conftest.LONG_PROBLEMS)
def test_pid_export_rebuilt_with_python_control_gives_the_reported_goals():
    """From pid-four-lags-tune's JSON export alone: C(s) from kp, ki, kd, tf, closed with
    python-control around 1/(s+1)^4; the H2 norm of the filtered load response
    (control.norm) is the reported objective and Ms (a 200000-point grid) <= 1.4 (both to
    1e-6: the grid's resolution of a smooth peak)."""
    from redesign.export import render

    _, result = solved("pid-four-lags-tune")
    assert result.status == "optimal"
    g = json.loads(render(result.to_dict(), "json"))["gains"]
    s = control.tf("s")
    P = 1 / (s + 1) ** 4
    C = g["kp"] + g["ki"] / s + g["kd"] * s / (g["tf"] * s + 1)
    S = control.feedback(1, P * C)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        h2 = control.norm(control.minreal(P * S * 0.01 / (s + 0.01), verbose=False), p=2)
    w = np.logspace(-3, 2, 200000)
    ms = np.abs(S(1j * w)).max()
    assert h2 == pytest.approx(result.objective["value"], rel=1e-6)
    assert ms <= 1.4 * (1 + 1e-6)
    assert ms == pytest.approx(1.4, rel=1e-5)  # active


@pytest.mark.slow  # a long named problem (conftest.LONG_PROBLEMS)
def test_multi_model_pi_is_the_closed_form_vertex():
    """dc-motor-multi-model-tune: on the J = 0.5 plant a real pole at -1 and a pair of
    damping 0.5 fix kp = 9.6, ki = 10 (the characteristic polynomial (s + 1)(s^2 + 20 s +
    400), solved by hand); the optimum is that vertex, every hard goal holding on all
    three plants (poles by numpy from the exported gains)."""
    _, result = solved("dc-motor-multi-model-tune")
    assert result.status == "optimal"
    assert result.gains["kp"] == pytest.approx(9.6, rel=1e-7)
    assert result.gains["ki"] == pytest.approx(10.0, rel=1e-7)
    for J in (1.0, 0.5, 2.0):
        A = np.array([[-0.5 / J, 2 / J, 0], [-4 - 10 * result.gains["kp"], -20,
                                             10 * result.gains["ki"]], [-1, 0, 0]])
        poles = np.linalg.eigvals(A)
        assert poles.real.max() <= -1 + 1e-7
        assert (-poles.real / np.abs(poles)).min() >= 0.5 - 1e-7


@pytest.mark.slow  # a long named problem (conftest.LONG_PROBLEMS)
def test_helicopter_static_feedback_export_gives_the_norm():
    """he1-static-hinf-tune: K from the export, closed with StateSpace.lft on the HE1 model;
    the H-infinity norm on a 20000-point grid, refined on 2001 points around its largest
    sample, is the reported objective (1e-7: the refined grid's spacing, 6.9e-7 of the
    frequency, puts the sampled peak within about 1e-11 of the true one; the rest is
    the search's)."""
    problem, result = solved("he1-static-hinf-tune")
    assert result.status == "optimal"
    K = np.array(result.gains["K"])
    m = problem.model_params
    P = control.ss(m["A"], m["B"], m["C"], m["D"])
    # the tuned channels: w = (d1, d2, n), u = (u1, u2); z = (x2, x3, x4, u1, u2), y
    order_in = [0, 1, 4, 2, 3]
    P = control.ss(P.A, P.B[:, order_in], P.C, P.D[:, order_in])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        T = P.lft(control.ss([], [], [], K), nu=2, ny=1)
    def sigma(w):
        return np.linalg.svd(np.moveaxis(T(1j * w), -1, 0), compute_uv=False)[:, 0]

    w = np.logspace(-3, 3, 20000)
    top = w[np.argmax(sigma(w))]
    fine = top * np.logspace(-np.log10(w[1] / w[0]), np.log10(w[1] / w[0]), 2001)
    peak = sigma(fine).max()
    assert peak == pytest.approx(result.objective["value"], rel=1e-7)


def test_a_search_cut_short_is_not_called_optimal():
    """With one BFGS iteration per start the search stops short: the starts disagree, or the
    verification's neighbourhood or Nelder-Mead finds better, and the status is feasible."""
    from redesign.api import load, solve

    result = solve(load("he1-static-hinf-tune", {"design.max_iterations": 1,
                                                 "design.starts": 1}))
    assert result.status == "feasible"
    failed = [c["name"] for c in result.verification if not c["passed"]]
    assert failed and all("hard goal" not in name for name in failed)


BAD = [
    ({"design.goals": [{"type": "spectral-radius"}]}, "design.goals[0].type",
     "spectral-radius is for discrete loops"),
    ({"design.controller.tunables.kp": {"start": 99.0, "range": [0, 10]}},
     "design.controller.tunables.kp.start", "outside the range"),
    ({"design.controller.tunables.kx": 1.0}, "design.controller.tunables.kx", "must be one of"),
    ({"design.goals": [{"type": "hinf", "from": ["yp"]}]}, "design.goals[0].from[0]",
     "must be one of"),
    ({"design.goals": [{"type": "damping"}]}, "design.goals[0].min", "missing"),
    ({"design.goals": [{"type": "hinf", "max": 1.0}]}, "design.goals[0].max",
     "not a key of a hinf goal"),
    ({"design.controller.structure": "pdi"}, "design.controller.structure", "must be one of"),
    ({"design.goals": [{"type": "step", "from": ["d"], "to": ["yp"]}]},
     "design.goals[0].overshoot", "missing"),
    ({"design.goals": [{"type": "step", "from": ["d", "do"], "to": ["yp"], "overshoot": 5,
                        "horizon": 10}]}, "design.goals[0].from", "one signal"),
    ({"design.goals": [{"type": "step", "from": ["d"], "to": ["yp"], "settling_time": 5,
                        "horizon": 2}]}, "design.goals[0].horizon", "at least settling_time"),
    ({"design.goals": [{"type": "step", "from": ["d"], "to": ["yp"], "overshoot": 5}]},
     "design.goals[0].horizon", "missing"),
]


def test_a_step_goal_on_a_channel_that_settles_at_zero_is_refused():
    """The load d to the output yp of pid-four-lags-tune settles at 0 (integral action): a
    step goal there is bad input naming the goal, before any search."""
    from redesign.api import load, solve
    from redesign.errors import ProblemFileError

    problem = load("pid-four-lags-tune", {"design.goals": [
        {"type": "step", "from": ["d"], "to": ["yp"], "overshoot": 5, "horizon": 10}]})
    with pytest.raises(ProblemFileError) as info:
        solve(problem)
    assert "design.goals[0]" in str(info.value) and "settles at 0" in str(info.value)


@pytest.mark.parametrize("overrides,key,cause", BAD)
def test_bad_tuning_input_names_the_field(overrides, key, cause):
    from redesign.api import load
    from redesign.errors import ProblemFileError

    with pytest.raises(ProblemFileError) as info:
        load("pid-four-lags-tune", overrides)
    assert key in str(info.value) and cause in str(info.value)


def test_tune_without_signals_is_refused(tmp_path):
    from redesign.api import load
    from redesign.errors import ProblemFileError

    text = (tmp_path / "x.toml")
    from redesign.problems import problems_dir

    source = (problems_dir() / "pid-four-lags-tune.toml").read_text()
    start = source.index("[model.signals]")
    end = source.index("[design.controller]")
    text = tmp_path / "pid-four-lags-tune.toml"
    text.write_text(source[:start] + source[end:])
    with pytest.raises(ProblemFileError, match="model.signals"):
        load(str(text))


def test_signals_must_partition_the_plant():
    from redesign.api import load
    from redesign.errors import ProblemFileError

    with pytest.raises(ProblemFileError, match="in neither w nor u"):
        load("pid-four-lags-tune", {"model.signals.w": ["d"]})
    with pytest.raises(ProblemFileError, match="listed twice"):
        load("pid-four-lags-tune", {"model.signals.z": ["yp", "ym", "y"]})


def test_no_stabilising_point_is_infeasible_not_a_crash():
    """An unstable plant whose only tunable (a gain of the wrong sign range) cannot
    stabilise it: status infeasible, with the reason."""
    from redesign.api import load, solve

    problem = load({"name": "x", "title": "x", "kind": "tune",
                    "model": {"name": "state-space", "A": [[1.0]], "B": [[1.0]],
                              "C": [[-1.0]], "D": [[0.0]], "inputs": ["u"], "outputs": ["y"],
                              "signals": {"u": ["u"], "y": ["y"]}},
                    "design": {"controller": {"structure": "static", "tunables": {
                        "K11": {"start": -1.0, "range": [-5.0, 0.0]}}},
                        "goals": [{"type": "spectral-abscissa", "max": -1.0}]}})
    result = solve(problem)
    assert result.status == "infeasible"
    assert "no stabilising point" in result.message


@pytest.mark.slow  # a user-plant solve of several seconds
def test_uncertain_parameter_box_by_scenario_exchange():
    """The inertia of dc-motor-multi-model-tune as an uncertain parameter J in [0.5, 2]
    of one parametric plant: the exchange ends at the same vertex (kp 9.6, ki 10, the
    J = 0.5 corner the worst), confirmed on the grid of the box."""
    from redesign.api import load, solve

    problem = load({"name": "x", "title": "x", "kind": "tune", "model": {
        "name": "state-space", "A": [["-0.5/J", "2/J"], [-4.0, -20.0]],
        "B": [["-1/J", 0.0], [0.0, 10.0]], "C": [[1.0, 0.0], [-1.0, 0.0]],
        "D": [[0.0, 0.0], [0.0, 0.0]], "inputs": ["TL", "V"], "outputs": ["speed", "e"],
        "parameters": {"J": {"default": 1.0, "range": [0.1, 10]}},
        "signals": {"w": ["TL"], "u": ["V"], "z": ["speed"], "y": ["e"]}},
        "design": {"controller": {"structure": "pid", "tunables": {
            "kp": {"start": 1.0, "range": [0, 50]}, "ki": {"start": 1.0, "range": [0, 200]}}},
            "goals": [{"type": "hinf", "from": ["TL"], "to": ["speed"]},
                      {"type": "spectral-abscissa", "max": -1.0, "hard": True},
                      {"type": "damping", "min": 0.5, "hard": True}],
            "uncertain": {"J": [0.5, 2.0]}, "starts": 1, "grid": 5}})
    result = solve(problem)
    assert result.status == "optimal"
    assert result.gains["kp"] == pytest.approx(9.6, rel=1e-7)
    assert result.gains["ki"] == pytest.approx(10.0, rel=1e-7)
    assert any("uncertain box" in c["name"] and c["passed"] for c in result.verification)


@pytest.mark.slow  # a user-plant solve of several seconds
def test_a_discrete_pi_on_the_sampled_plant_is_python_controls_loop():
    """With T = 0.02 s the PI of dc-motor-multi-model-tune is discretised by Tustin and the
    plants sampled by a ZOH; the tuned loop's spectral radius on the J = 0.5 plant equals
    that of python-control's c2d (zoh) plant closed by c2d (tustin) of the exported PI
    (1e-9), and the hard radius goal 0.98 holds."""
    from redesign.api import load, solve, tuned_controller

    problem = load("dc-motor-multi-model-tune", {
        "design.controller.T": 0.02, "design.starts": 1, "design.goals": [
            {"type": "hinf", "from": ["TL"], "to": ["speed"]},
            {"type": "spectral-radius", "max": 0.98, "hard": True}]})
    result = solve(problem)
    assert result.status == "optimal"
    assert tuned_controller(result).dt == 0.02
    A, B, C = np.array([[-1.0, 4], [-4, -20]]), np.array([[-2.0, 0], [0, 10]]), \
        np.array([[1.0, 0], [-1, 0]])
    plant = control.c2d(control.ss(A, B, C, np.zeros((2, 2))), 0.02, "zoh")
    pi = control.c2d(control.tf([result.gains["kp"], result.gains["ki"]], [1, 0]), 0.02,
                     "tustin")
    loop = plant.lft(control.ss(pi), nu=1, ny=1)
    rho = np.abs(loop.poles()).max()
    rows = {(r[0], r[1]): r for r in result.tables["goals"]["rows"]}
    assert rho == pytest.approx(rows[("spectral-radius", 1)][6] * 0.98, rel=1e-9)
    assert rho <= 0.98 * (1 + 1e-6)


@pytest.mark.slow  # a user-plant solve of several seconds
def test_a_plant_built_by_control_interconnect():
    """A generalised plant assembled from blocks by control.interconnect (a servo, a
    summing junction adding the load d to the command u, a sign block for y = -position),
    its external signals named: redesign.tune reads the names and tunes a PI; the tuned
    loop's peak from d to position (python-control on a grid) is the objective (1e-6)."""
    import redesign

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        P = control.ss([[0, 1], [-4, -4]], [[0], [4]], [[1, 0]], [[0]], inputs=["v"],
                       outputs=["position"], name="P")
        junction = control.summing_junction(inputs=["u", "d"], output="v", name="junction")
        sign = control.ss([], [], [], [[-1.0]], inputs=["position"], outputs=["y"],
                          name="sign")
        plant = control.interconnect([P, junction, sign], inplist=["d", "u"],
                                     outlist=["position", "y"], inputs=["d", "u"],
                                     outputs=["position", "y"])
    problem, result = redesign.tune(
        plant, {"w": ["d"], "u": ["u"], "z": ["position"], "y": ["y"]},
        {"structure": "pid", "tunables": {"kp": {"start": 0.5, "range": [0, 20]},
                                          "ki": {"start": 0.5, "range": [0, 20]}}},
        [{"type": "hinf", "from": ["d"], "to": ["position"]},
         {"type": "spectral-abscissa", "max": -0.5, "hard": True}], starts=1)
    assert result.status == "optimal"
    loop = redesign.tuned_loop(problem, result)
    peak = np.abs(loop(1j * np.logspace(-2, 2, 40000))).max()
    assert peak == pytest.approx(result.objective["value"], rel=1e-6)


@pytest.mark.slow  # a long named problem (conftest.LONG_PROBLEMS)
def test_csv_export_labels_the_tuned_gain_by_its_signals():
    """he1-static-hinf-tune's K (u x y) in the CSV: one row per entry, labelled by its control
    and its measurement; the matrix rebuilt from those rows alone is the exported K, and a
    first-order controller's Bk is labelled (xk1, y)."""
    import csv

    from redesign.export import render

    _, result = solved("he1-static-hinf-tune")
    data = result.to_dict()
    rows = [r for r in csv.DictReader(render(data, "csv").splitlines()) if r["gain"] == "K"]
    assert [(r["row"], r["column"]) for r in rows] == [("u1", "y"), ("u2", "y")]
    rebuilt = [[float(r["value"])] for r in rows]
    assert rebuilt == data["gains"]["K"]
    doc = tomllib.loads(render(data, "toml"))
    assert doc["names"]["axes"]["K"] == [["u1", "u2"], ["y"]]
    from redesign.kinds.tune import _gain_axes

    axes = _gain_axes({"u": ["u1", "u2"], "y": ["y"]}, 1)
    assert axes["Bk"] == [["xk1"], ["y"]] and axes["Ck"] == [["u1", "u2"], ["xk1"]]


# ---- the step goal -------------------------------------------------------------------------

@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**31 - 1), st.booleans())
def test_step_response_by_doubling_is_python_controls(seed, discrete):
    """Random stable SISO systems of order 1 to 5: the sampled step response and its final
    value are python-control's step_response and dcgain on the same grid (1e-10 of the
    response's size: both are exact samplings, they differ in rounding only)."""
    from redesign.design.tuning import step

    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 6))
    A = rng.standard_normal((n, n))
    if discrete:
        A *= 0.9 / max(np.abs(np.linalg.eigvals(A)).max(), 1e-9)
    else:
        A -= (np.linalg.eigvals(A).real.max() + 0.2 + rng.random()) * np.eye(n)
    b, c, d = rng.standard_normal(n), rng.standard_normal(n), float(rng.standard_normal())
    h, N = (1.0, 60) if discrete else (0.01, 500)
    y, final = step.response(A, b, c, d, h, N, discrete)
    sys = control.ss(A, b.reshape(n, 1), c.reshape(1, n), [[d]], 1.0 if discrete else 0)
    theirs = np.asarray(control.step_response(sys, np.arange(N + 1) * h).outputs).reshape(-1)
    size = max(1.0, np.abs(theirs).max())
    np.testing.assert_allclose(y, theirs, rtol=0, atol=1e-10 * size)
    assert final == pytest.approx(float(np.real(sys.dcgain())), rel=1e-10, abs=1e-12)


def test_step_overshoot_of_a_second_order_loop_is_the_closed_form():
    """zeta = 0.3, omega_n = 2: the peak ratio is 1 + exp(-zeta pi / sqrt(1 - zeta^2)). On
    the 4000-sample grid of a 10 s horizon the sampled peak is 5.5e-7 low; refined by the
    parabola through its neighbours it is within 1e-8."""
    from redesign.design.tuning import step
    from redesign.design.tuning.goals import Goal

    z, wn = 0.3, 2.0
    A = np.array([[0.0, 1.0], [-wn ** 2, -2 * z * wn]])
    goal = Goal("step", 1.0, inputs=[0], outputs=[0], overshoot=10.0, horizon=10.0)
    h, N, k = step.grid(goal, None)
    y, final = step.response(A, [0.0, wn ** 2], [1.0, 0.0], 0.0, h, N, False)
    (peak, _), _ = step.pieces(y, final, goal, k)
    exact = 1.0 + np.exp(-z * np.pi / np.sqrt(1.0 - z * z))
    assert abs(y.max() / final - exact) > 1e-7  # the refinement has work to do
    assert peak == pytest.approx(exact, abs=1e-8)
    assert goal.normalised((peak, 0.0)) == pytest.approx(exact / 1.1)


@pytest.mark.slow  # a user-plant solve of several seconds
def test_a_step_goal_tuned_pi_is_python_controls_step_info():
    """A PI on 1/(s + 1)^3, e = r - y: the deviation from the final value after Ts = 8 s
    (band 2 %) minimised with the overshoot held at most 5 %. From the exported gains alone,
    the loop closed by control.feedback: step_info's overshoot is within the limit, its
    settling time (2 %) within Ts, the step response on a 30001-point grid gives the
    reported objective (1e-6), and on an 11 x 11 grid of (kp, ki) within 20 % of the optimum
    no point that keeps the overshoot beats it (by 1e-5: on the grid the responses are
    sampled at 6001 points, 5 ms apart, about 1e-6 coarser)."""
    import redesign

    G = control.tf([1], [1, 3, 3, 1])
    Gs = control.ss(G)
    n = Gs.A.shape[0]
    plant = control.ss(Gs.A, np.hstack([np.zeros((n, 1)), Gs.B]), np.vstack([Gs.C, -Gs.C]),
                       [[0, 0], [1, 0]], inputs=["r", "u"], outputs=["y", "e"])
    channel = {"from": ["r"], "to": ["y"], "horizon": 30.0}
    problem, result = redesign.tune(
        plant, {"w": ["r"], "u": ["u"], "z": ["y"], "y": ["e"]},
        {"structure": "pid", "tunables": {"kp": {"start": 0.5, "range": [0, 10]},
                                          "ki": {"start": 0.2, "range": [0, 5]}}},
        [{"type": "step", **channel, "settling_time": 8.0, "label": "settling"},
         {"type": "step", **channel, "overshoot": 5.0, "hard": True, "label": "overshoot"}],
        starts=1)
    assert result.status == "optimal", result.message
    # three smooth pieces meet at the optimum (the deviation at Ts = 8 s, at the peak after
    # it and at the next trough): the certificate's 20 samples find all three, 2 n = 4 did not
    assert result.certificate["stationarity"] <= 1e-6
    T = np.linspace(0.0, 30.0, 30001)

    def measured(kp, ki, T=T):
        loop = control.feedback(control.tf([kp, ki], [1, 0]) * G, 1)
        y = np.asarray(control.step_response(loop, T).outputs).reshape(-1)
        ratio = y / float(np.real(loop.dcgain()))
        return ratio.max() - 1.0, np.abs(ratio[T >= 8.0] - 1.0).max() / 0.02, loop

    overshoot, objective, loop = measured(result.gains["kp"], result.gains["ki"])
    assert objective == pytest.approx(result.objective["value"], rel=1e-6)
    info = control.step_info(loop, T)
    assert info["Overshoot"] <= 5.0 + 1e-6 and info["SettlingTime"] <= 8.0
    coarse = np.linspace(0.0, 30.0, 6001)
    for kp in result.gains["kp"] * np.linspace(0.8, 1.2, 11):
        for ki in result.gains["ki"] * np.linspace(0.8, 1.2, 11):
            over, value, _ = measured(kp, ki, coarse)
            assert over > 0.05 or value >= result.objective["value"] * (1 - 1e-5)


def test_a_line_search_measures_each_goal_once_per_point(monkeypatch):
    """F at a trial step and then F with its gradient there (the weak Wolfe search's two
    calls where it accepts a step) measure each model's H-infinity norm and margins once
    (the two plants' in one stack each); a new point measures them again, each model's
    H-infinity norm from its own last peak frequency."""
    from redesign.analysis import norms
    from redesign.design.tuning import tuner

    calls = {"hinf": [], "crossings": 0, "stacks": 0}
    hinf, stacked = norms.hinf_norms, tuner.stacked_crossings

    def counted_hinf(*args, **kw):  # the starting frequency of each system
        calls["hinf"] += kw.get("omega_hints")
        return hinf(*args, **kw)

    def counted_crossings(A, *args, **kw):  # the loops measured, and the stacks
        calls["crossings"] += len(A)
        calls["stacks"] += 1
        return stacked(A, *args, **kw)

    monkeypatch.setattr(norms, "hinf_norms", counted_hinf)
    monkeypatch.setattr(tuner, "stacked_crossings", counted_crossings)
    rng = np.random.default_rng(3)
    plants = [GeneralisedPlant.from_matrices(
        [[-1.0 - a, 1.0], [0.0, -2.0]], [[1.0, 0.0], [0.0, 1.0]], [[1.0, 0.0], [-1.0, 0.0]],
        np.zeros((2, 2)), ["d", "u"], ["z", "y"], {"w": ["d"], "u": ["u"], "z": ["z"],
                                                   "y": ["y"]}) for a in (0.0, 0.5)]
    structure = make_structure("pid", [Tunable("kp", 1.0, 0.0, 10.0),
                                       Tunable("ki", 0.5, 0.0, 10.0)], {}, 1, 1)
    goals = [gl.Goal("hinf", 1.0, inputs=[0], outputs=[0]),
             gl.Goal("margins", 1.0, hard=True, loop=0)]
    tp = tuner.TuningProblem(structure, goals, plants)
    x = structure.start + 0.1 * rng.standard_normal(2)
    f0, _ = tp.objective(x, False)
    f1, g1 = tp.objective(x, True)
    assert len(calls["hinf"]) == 2 and calls["crossings"] == 2 and calls["stacks"] == 1
    assert f1 == f0 and g1 is not None and np.all(np.isfinite(g1))
    assert calls["hinf"] == [None, None]
    peaks = dict(goals[0].peaks)
    assert sorted(peaks) == [0, 1] and peaks[0] != peaks[1]
    tp.objective(x + 0.01, False)
    assert len(calls["hinf"]) == 4 and calls["crossings"] == 4 and calls["stacks"] == 2
    assert calls["hinf"][2:] == [peaks[0], peaks[1]]


def _lag_plants(lags, dyu=0.0):
    """Plants d, u -> z, y of k / (s + a)^3 (y = -output plus dyu u), one per lag a."""
    plants = []
    for a in lags:
        P = control.ss(control.tf([1.0], [1.0, a]) ** 3)
        B = np.hstack([P.B, P.B])
        C = np.vstack([P.C, -P.C])
        D = np.array([[0.0, 0.0], [0.0, dyu]])
        plants.append(GeneralisedPlant.from_matrices(
            P.A, B, C, D, ["d", "u"], ["z", "y"],
            {"w": ["d"], "u": ["u"], "z": ["z"], "y": ["y"]}))
    return plants


@settings(max_examples=15, deadline=None)
@given(lags=st.lists(st.floats(0.3, 3.0), min_size=2, max_size=4),
       kp=st.floats(0.5, 20.0), ki=st.floats(0.0, 5.0), dyu=st.sampled_from([0.0, -0.002]),
       discrete=st.booleans())
def test_stacked_loops_and_crossings_are_each_loops_own(lags, kp, ki, dyu, discrete):
    """Closing the loops of stacked plants, breaking them at the input, and finding every
    crossing of the stack together give each plant's own loop and crossings bit for bit
    (every root refined as it would be alone); the loops of PI control of lags cross
    (a feedthrough dyu < 0 keeps 1 - kp dyu away from 0: the loop stays well posed)."""
    from redesign.design.tuning.loop import stack_plants
    from redesign.design.tuning.margins import crossings, stacked_crossings

    plants = _lag_plants(lags, dyu)
    if discrete:
        plants = [p.sampled(0.2) for p in plants]
    s = make_structure("pid", [Tunable("kp", kp, 0, 100), Tunable("ki", ki, 0, 100)], {}, 1, 1)
    matrices = s.matrices(s.start)
    stack = stack_plants(plants)
    for own, each in zip(zip(*closed_loop(stack, *matrices)),
                         (closed_loop(p, *matrices) for p in plants)):
        assert all(np.array_equal(a, b) for a, b in zip(own, each))
    L = loop_at_input(stack, *matrices, 0)
    alone = [loop_at_input(p, *matrices, 0) for p in plants]
    for own, each in zip(zip(*L), alone):
        assert all(np.array_equal(a, b) for a, b in zip(own, each))
    found = stacked_crossings(*L, plants[0].dt)
    assert found == [crossings(*one, plants[0].dt) for one in alone]
    assert any(found)


def test_goals_on_some_plants_of_a_stack_are_their_own():
    """With the plants stacked, goals restricted to some plants (``models``) give the
    objective, its gradient and the goal table of the same problem evaluated plant by
    plant, bit for bit."""
    from redesign.design.tuning import tuner

    plants = _lag_plants([0.5, 1.0, 2.0])
    structure = make_structure("pid", [Tunable("kp", 2.0, 0.0, 10.0),
                                       Tunable("ki", 0.5, 0.0, 10.0)], {}, 1, 1)

    def problem(stacked):
        goals = [gl.Goal("hinf", 1.0, inputs=[0], outputs=[0], models=[1, 2]),
                 gl.Goal("margins", 1.0, hard=True, loop=0, models=[0]),
                 gl.Goal("hinf", 2.0, inputs=[0], outputs=[0])]
        tp = tuner.TuningProblem(structure, goals, plants)
        if not stacked:
            tp.stacked = None
        return tp
    together, alone = problem(True), problem(False)
    assert together.stacked is not None
    for x in (np.array([2.0, 0.5]), np.array([1.2, 0.3])):
        f1, g1 = together.objective(x, True)
        f2, g2 = alone.objective(x, True)
        assert f1 == f2 and np.array_equal(g1, g2)
        assert [n for _, _, n in together.table(x)] == [n for _, _, n in alone.table(x)]


def test_plants_of_different_orders_are_evaluated_one_by_one():
    """Plants of different orders are not stacked; the objective over them is the largest
    of each plant's own (one soft H-infinity goal, hard margins that hold)."""
    from redesign.design.tuning import tuner

    plants = []
    for order in (1, 2, 3):
        P = control.ss(control.tf([1.0], [1.0, 1.0]) ** order)
        plants.append(GeneralisedPlant.from_matrices(
            P.A, np.hstack([P.B, P.B]), np.vstack([P.C, -P.C]), np.zeros((2, 2)),
            ["d", "u"], ["z", "y"], {"w": ["d"], "u": ["u"], "z": ["z"], "y": ["y"]}))
    structure = make_structure("pid", [Tunable("kp", 0.8, 0.0, 10.0),
                                       Tunable("ki", 0.3, 0.0, 10.0)], {}, 1, 1)

    def goals():
        return [gl.Goal("hinf", 1.0, inputs=[0], outputs=[0]),
                gl.Goal("margins", 1.0, hard=True, loop=0)]
    together = tuner.TuningProblem(structure, goals(), plants)
    assert together.stacked is None
    x = structure.start
    alone = [tuner.TuningProblem(structure, goals(), [p]).objective(x, False)[0]
             for p in plants]
    assert together.objective(x, False)[0] == max(alone)
    assert max(n for g, _, n in together.table(x) if g.hard and not g.implicit) <= 1.0


def _pi_on_lags(kp=2.0, ki=0.5):
    """PI on two lags 1/(s + a)^3, H-infinity d -> z soft, margins hard."""
    from redesign.design.tuning import tuner

    structure = make_structure("pid", [Tunable("kp", kp, 0.0, 10.0),
                                       Tunable("ki", ki, 0.0, 10.0)], {}, 1, 1)
    goals = [gl.Goal("hinf", 1.0, inputs=[0], outputs=[0]),
             gl.Goal("margins", 1.0, hard=True, loop=0, gain_db=6.0, phase_deg=45.0)]
    return tuner.TuningProblem(structure, goals, _lag_plants([0.8, 1.2]))


def test_points_are_compared_without_the_penalty_a_run_reached():
    """The score by which the runs' ends and the checks' points are compared is the
    largest soft goal where every hard goal holds (to FEASIBLE), that plus
    VIOLATION_WEIGHT times the excess elsewhere, inf outside the box; the search's own
    objective moves with the penalty mu, the score does not."""
    from redesign.design.tuning import tuner

    tp = _pi_on_lags()
    seen = set()
    for x in (np.array([0.3, 0.05]), np.array([1.0, 0.2]), np.array([2.0, 0.5])):
        rows = tp.table(x)
        soft = max(n for g, _, n in rows if not g.hard)
        excess = max(0.0, max(n for g, _, n in rows if g.hard) - 1.0 - tuner.FEASIBLE)
        seen.add(excess > 0)
        scores, objectives = [], []
        for mu in (1.0, 1e6):
            tp.mu = mu
            scores.append(tp.score(x))
            objectives.append(tp.objective(x, False)[0])
        assert scores[0] == scores[1] == soft + tuner.VIOLATION_WEIGHT * excess
        assert (objectives[0] != objectives[1]) == (excess > 0)
    assert seen == {True, False}  # points meeting the hard goal and points that do not
    assert tp.score(np.array([11.0, 0.5])) == np.inf  # kp outside its box [0, 10]


def test_the_constrained_polish_reaches_the_closed_form_optimum():
    """P control u = -k x of x' = -x + d + u: |T_dx| = 1/(1 + k) soft, |T_du| = k/(1 + k)
    <= 0.8 hard, so the optimum is k = 4 (closed form) with the hard goal active. SLSQP on
    the epigraph form reaches it from k = 1 (1e-9), the soft goal there 1/5; without a soft
    goal there is nothing to polish."""
    from redesign.design.tuning import tuner

    plant = GeneralisedPlant.from_matrices(
        [[-1.0]], [[1.0, 1.0]], [[1.0], [0.0], [-1.0]], [[0.0, 0.0], [0.0, 1.0], [0.0, 0.0]],
        ["d", "u"], ["x", "u_out", "y"], {"w": ["d"], "u": ["u"], "z": ["x", "u_out"],
                                          "y": ["y"]})
    structure = make_structure("pid", [Tunable("kp", 1.0, 0.0, 10.0)], {}, 1, 1)
    effort = gl.Goal("hinf", 0.8, hard=True, inputs=[0], outputs=[1])
    tp = tuner.TuningProblem(structure, [gl.Goal("hinf", 1.0, inputs=[0], outputs=[0]),
                                         effort], [plant])
    x = tp.polish(np.array([1.0]))
    assert x[0] == pytest.approx(4.0, abs=1e-9)
    assert tp.score(x) == pytest.approx(0.2, rel=1e-9)
    assert max(n for g, _, n in tp.table(x) if g is effort) == pytest.approx(1.0, abs=1e-9)
    assert tuner.TuningProblem(structure, [effort], [plant]).polish(np.array([1.0])) is None


def test_a_run_never_ends_worse_than_its_start(monkeypatch):
    """Where the search ends worse than the point it started from (as it can beside an
    active hard goal), the run keeps its start and says so; from the same start the real
    search ends no worse."""
    from redesign.design.tuning import nonsmooth, tuner

    tp = _pi_on_lags()
    x0 = np.array([0.3, 0.05])
    assert tp.stability(x0) < 1.0
    real = tuner.minimise

    def worse(fg, xi0, max_iter, seed):
        found = real(fg, xi0, max_iter, seed)
        return nonsmooth.Minimum(np.array([9.5, 9.5]) / tp.scale - x0 / tp.scale, found.f,
                                 found.iterations, found.evaluations, found.stationarity,
                                 found.radius, found.reason)

    honest = tp.run(x0, "start", max_iter=10)
    assert honest.f <= tp.score(x0)
    monkeypatch.setattr(tuner, "minimise", worse)
    kept = tp.run(x0, "start", max_iter=10)
    assert tp.score(np.array([9.5, 9.5])) > tp.score(x0)
    assert np.array_equal(kept.x, x0) and kept.f == tp.score(x0)
    assert kept.reason.startswith("its start kept: the search ended worse")


@pytest.mark.slow  # a three-plant PID tuning, solved twice, about 30 s
def test_a_search_stalled_beside_a_hard_goal_is_polished_or_started_again(monkeypatch):
    """One PID for a mass-spring-damper at three stiffnesses, H-infinity from the force
    disturbance to the position, margins and damping hard: every start of the penalty
    search stalls at the exact penalty's kink beside the phase margin.

    Without the constrained polish (its gain threshold made infinite), the checks sample
    a better point that meets every goal, and the search starts again from it (the start
    ``better point of the checks``; before the restarts the answer was called
    infeasible). With it, every start reaches the same point, which the checks accept:
    ``optimal``, within 1 % of what Nelder-Mead finds from it (before the score and the
    polish, 0.02103 against Nelder-Mead's 0.02063). Both answers meet every hard goal,
    which python-control confirms on the exported gains of each plant (margins to 1e-6
    relative, the closed loop stable)."""
    from pathlib import Path

    from redesign.api import load, solve
    from redesign.design.tuning import tuner

    path = str(Path(__file__).resolve().parent / "data" / "msd-three-stiffness.toml")
    with monkeypatch.context() as m:
        m.setattr(tuner, "POLISH_GAIN", np.inf)
        restarted = solve(load(path))
    assert restarted.status in ("feasible", "optimal")
    assert "better point of the checks" in [r[0] for r in restarted.tables["starts"]["rows"]]
    polished = solve(load(path))
    assert polished.status == "optimal", polished.message
    assert all("then the constrained polish" in r[-1] for r in polished.tables["starts"]["rows"])
    nelder_mead = [c for c in polished.verification if c["name"].startswith("Nelder-Mead")][0]
    assert nelder_mead["value"] >= polished.objective["value"] * (1 - 1e-2)
    assert polished.objective["value"] < restarted.objective["value"]
    s = control.tf("s")
    for result in (restarted, polished):
        g = result.gains
        C = g["kp"] + g["ki"] / s + g["kd"] * s / (g["tf"] * s + 1)
        for k in (1.0, 2.0, 4.0):
            L = C / (s ** 2 + 0.4 * s + k)
            gm, pm, _, _ = control.stability_margins(L)[:4]
            assert pm >= 45.0 * (1 - 1e-6)
            assert not np.isfinite(gm) or 20 * np.log10(gm) >= 6.0 * (1 - 1e-6)
            closed = control.feedback(control.ss(L), 1)
            assert np.linalg.eigvals(closed.A).real.max() <= 1e-9


@pytest.mark.slow  # a two-plant PID tuning, about 20 s
def test_a_pid_around_an_unstable_plant_has_its_downward_gain_margin():
    """One PID for x'' = x + b (u + d), b = 1 and 1.5, H-infinity d -> x soft, margins
    (6 dB, 40 deg) and damping 0.4 hard. The optimum is kp at its bound 40 with ki at 0,
    |T_dx| peaking at w = 0 at b/(b kp - 1) = 1/39 (closed form); the loop is lost when
    its gain is lowered 32 dB (L(0) = -40), a crossover at w = 0 that had been missed,
    the routes then disagreeing. Rebuilt from the exported gains by python-control: the
    peak on a dense grid, the margins, damping and stability."""
    from pathlib import Path

    from redesign.api import load, solve

    result = solve(load(str(Path(__file__).resolve().parent / "data" /
                            "unstable-two-gains-pid.toml")))
    assert result.status == "optimal", result.message
    assert result.objective["value"] == pytest.approx(1 / 39, rel=1e-8)
    assert result.message.startswith("kp at its upper bound 40; ki at its lower bound 0")
    g = result.gains
    s = control.tf("s")
    C = g["kp"] + g["ki"] / s + g["kd"] * s / (g["tf"] * s + 1)
    w = np.geomspace(1e-4, 1e4, 100001)
    for b in (1.0, 1.5):
        P = b / (s ** 2 - 1)
        T = control.feedback(control.ss(P), control.ss(C))
        peak = np.abs(T(1j * w)).max()
        assert peak <= result.objective["value"] * (1 + 1e-9)
        assert peak == pytest.approx(b / (b * g["kp"] - 1), rel=1e-6)
        gm, pm = control.stability_margins(C * P)[:2]
        assert abs(20 * np.log10(gm)) >= 6.0 and pm >= 40.0 * (1 - 1e-6)
        poles = np.linalg.eigvals(control.ss(T).A)
        assert poles.real.max() <= 1e-9
        big = np.abs(poles) > 1e-9  # the integrator of gain ~0 sits at the origin
        assert (-poles[big].real / np.abs(poles[big])).min() >= 0.4 * (1 - 1e-6)

