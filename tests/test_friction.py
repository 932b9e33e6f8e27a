"""CMG Dahl friction: describing functions, harmonic balance, the friction loop and its simulation.

The chapter 7 numbers themselves are the [[reference]] entries of the problem
files (tests/test_references.py); here are the independent routes and invariants.
"""

import math

import control
import numpy as np
import pytest
from hypothesis import assume, given, settings, strategies as st

from redesign.analysis import describing, harmonic
from redesign.analysis.response import oscillation
from redesign.models.lst import friction_sim
from redesign.models.lst import limit_cycle as lc
from redesign.errors import ParameterError
from redesign.models import lst

from conftest import assert_same_roots, solved

PARAMS = lst.validate({})
LAW_A = [5758.35, 1371.02, 0.0, 0.0]
GAMMA = 1.38e7
T0 = 0.1


# --- the Dahl describing functions -------------------------------------------------------

@settings(max_examples=60)
@given(st.floats(-8.0, 3.0), st.floats(4.0, 9.0), st.floats(-2.0, 0.0))
def test_dahl_closed_form_equals_quadrature(log_u, log_gamma, log_t0):
    # u = gamma A T0 sets the shape (the chapter 7 solutions have u = 0.6 ... 130). The
    # quadrature loses digits for u << 1e-3 (its integrand T0 - 1/(...) cancels) and for
    # u >> 1e3 (the branch turns within a width ~ 1/u of the reversal), not the closed form.
    gamma, t0 = 10.0 ** log_gamma, 10.0 ** log_t0
    A = 10.0 ** log_u / (gamma * t0)
    closed = describing.dahl(A, gamma, t0)
    quad = describing.dahl_quadrature(A, gamma, t0, nodes=200)[0]
    tol = 1e-9 if log_u > -3 else 1e-6
    assert abs(closed / quad - 1) < tol


def test_dahl_limits():
    # Small amplitude: the initial stiffness gamma T0^2 and no loop area (Im ~ u^2).
    n = describing.dahl(1e-12, GAMMA, T0)
    assert abs(n.real / (GAMMA * T0 ** 2) - 1) < 1e-5
    assert 0 < n.imag < 1e-4 * n.real
    # Large amplitude: Coulomb friction against the rate, 4 T0/(pi A) leading by 90 deg;
    # the stiffness fades as Re/Im -> (pi/2)/sqrt(u), u = gamma A T0 (r ~ T0/sqrt(u)).
    A = 1.0
    u = GAMMA * A * T0
    n = describing.dahl(A, GAMMA, T0)
    assert abs(n.imag / (4 * T0 / (math.pi * A)) - 1) < 1e-5
    assert abs(n.real / n.imag / (math.pi / 2 / math.sqrt(u)) - 1) < 1e-2


def test_dahl_peak_closes_the_loop():
    A = np.geomspace(1e-9, 1e-3, 13)
    tm = describing.dahl_peak(A, GAMMA, T0)
    assert np.all((0 < tm) & (tm < T0))
    np.testing.assert_allclose(describing.dahl_branch(A, A, GAMMA, T0, True), tm, rtol=1e-12)
    np.testing.assert_allclose(describing.dahl_branch(-A, A, GAMMA, T0, False), -tm, rtol=1e-12)


def test_dahl_element_follows_the_branches():
    A = 3e-6
    element = describing.DahlElement(GAMMA, T0)
    psi = np.linspace(0.0, 2 * np.pi * 40, 40 * 64 + 1)
    for p in psi[:-64]:
        element(A * math.cos(p))  # 39 periods from rest: the steady loop
    last = psi[-65:]
    out = np.array([element(A * math.cos(p)) for p in last])
    rising = np.sin(last) < 0
    np.testing.assert_allclose(out, describing.dahl_branch(A * np.cos(last), A, GAMMA, T0,
                                                           rising), atol=1e-14)


def test_dahl_against_python_control_numerical_route():
    # control.describing_function samples the element along A sin(theta); the warm-up cycles
    # bring the stateful element to its steady loop. Error ~ (2 pi/num_points)^2.
    for A in (2e-7, 5e-6, 1e-4):
        element = describing.DahlElement(GAMMA, T0)
        for theta in np.linspace(0, 2 * np.pi * 30, 3001):
            element(A * math.sin(theta))
        numeric = control.describing_function(element, A, num_points=20000, try_method=False)
        assert abs(numeric / describing.dahl(A, GAMMA, T0) - 1) < 1e-5


def test_discrete_tends_to_continuous_as_n_grows():
    A = 5e-6
    n = describing.dahl_discrete(A, 0.3, 4000, GAMMA, T0)
    assert abs(n / describing.dahl(A, GAMMA, T0) - 1) < 1e-5


@settings(max_examples=40)
@given(st.integers(2, 25), st.floats(0.0, 2 * math.pi), st.floats(-8.0, -4.0))
def test_discrete_phase_periods(n, phi, log_a):
    A = 10.0 ** log_a
    assume(n != 2 or abs(math.cos(phi)) >= 1e-3)  # cos(phi + pi) = -cos(phi)
    base = describing.dahl_discrete(A, phi, n, GAMMA, T0)
    # Relabelling the samples: period 2 pi/n for every n ...
    shifted = describing.dahl_discrete(A, phi + 2 * math.pi / n, n, GAMMA, T0)
    assert abs(shifted / base - 1) < 1e-9
    # ... and pi/n for odd n (half-wave symmetry), so phi_range is pi/n there.
    if n % 2:
        half = describing.dahl_discrete(A, phi + math.pi / n, n, GAMMA, T0)
        assert abs(half / base - 1) < 1e-9
    assert describing.phi_range(n) == pytest.approx(2 * math.pi / n if n % 2 == 0 else
                                                     math.pi / n)


def test_discrete_bad_input():
    for n in (1, 0, 2.5):
        with pytest.raises(ParameterError):
            describing.dahl_discrete(1e-6, 0.0, n, GAMMA, T0)
    with pytest.raises(ParameterError):
        describing.dahl_discrete(1e-6, math.pi / 2, 2, GAMMA, T0)
    for A in (0.0, -1e-6, float("nan")):
        with pytest.raises(ParameterError):
            describing.dahl(A, GAMMA, T0)


# --- standard elements against python-control ----------------------------------------

AMPLITUDES = [0.3, 0.9, 1.2, 2.0, 5.0, 40.0]


def _numeric(element, A, points=40000):
    return control.describing_function(element, A, num_points=points, try_method=False)


class _Memoryless(control.DescribingFunctionNonlinearity):
    """A static element ``f`` for python-control (which evaluates one point at a time):
    marked static, it is not first run through a warm-up cycle of every point."""

    def __init__(self, f):
        super().__init__()
        self.f = f

    def _isstatic(self):
        return True

    def __call__(self, x):
        return self.f(x)


def test_saturation_and_dead_zone_match_python_control():
    # Continuous elements: the sampled integral converges fast; at 10000 points it is
    # within 2e-8 of the closed forms over AMPLITUDES (5e-10 at 40000): tolerance 1e-6.
    for A in AMPLITUDES:
        sat = _numeric(control.saturation_nonlinearity(1.0), A, 10000)
        assert abs(describing.saturation(A, 1.0) - sat) < 1e-6
        dz = _numeric(_Memoryless(lambda x: np.sign(x) * max(abs(x) - 0.5, 0.0)), A, 10000)
        assert abs(describing.dead_zone(A, 0.5) - dz) < 1e-6


def test_relay_backlash_coulomb_match_python_control():
    # Discontinuous or hysteretic elements: the sampled integral has O(1/points) error,
    # 2.5e-5 at 40000 points; tolerance 1e-4 of |N|.
    for A in AMPLITUDES:
        relay = _numeric(control.relay_hysteresis_nonlinearity(1.0, 0.25), A)
        ours = describing.relay_hysteresis(A, 1.0, 0.25)
        assert abs(ours - relay) <= 1e-4 * max(abs(ours), 1e-3)
        element = control.friction_backlash_nonlinearity(0.5)
        back = _numeric(element, A)
        ours = describing.backlash(A, 0.5)
        assert abs(ours - back) <= 1e-4 * max(abs(ours), 1e-3)
        coul = _numeric(_Memoryless(lambda x: 0.7 * np.sign(x)), A)
        assert abs(describing.coulomb(A, 0.7) - coul) <= 1e-4 * abs(coul)


# --- harmonic balance ----------------------------------------------------------------

@settings(max_examples=25, deadline=None)
@given(st.floats(0.5, 20.0), st.floats(-8.0, -4.0))
def test_scan_finds_a_planted_solution(omega_star, log_a):
    # G = -(1/N(A*)) (omega*/omega)^2: arg N is monotone in A, so (omega*, A*) is the only root.
    a_star = 10.0 ** log_a
    n_star = describing.dahl(a_star, GAMMA, T0)
    balance = harmonic.Balance(lambda A: describing.dahl(A, GAMMA, T0),
                               lambda w: -(omega_star / np.asarray(w)) ** 2 / n_star)
    sc = harmonic.scan(balance, (0.1, 100.0), (1e-10, 1e-3), 80)
    assert len(sc.roots) == 1 and sc.complete and abs(sc.winding) == 1
    r = sc.roots[0]
    assert abs(r.x / omega_star - 1) < 1e-9 and abs(r.amplitude / a_star - 1) < 1e-9
    q = harmonic.quasi_newton(balance, [omega_star * 1.3, a_star * 0.6])
    assert q.converged and abs(q.x / omega_star - 1) < 1e-9
    # Outside the box: nothing, and the winding number says so.
    out = harmonic.scan(balance, (0.1, omega_star * 0.5), (1e-10, 1e-3), 40)
    assert out.roots == [] and out.winding == 0


def test_relay_limit_cycle_and_loeb():
    # Textbook case: ideal relay (level 1) around K/(s(s+1)(s+2)): omega = sqrt(2),
    # A = 4 K |G(j sqrt 2)|/pi = 2K/(3 pi), a stable limit cycle.
    K = 3.0
    balance = harmonic.Balance(lambda A: describing.coulomb(A, 1.0).astype(complex),
                               lambda w: K / ((1j * np.asarray(w)) * (1j * np.asarray(w) + 1)
                                              * (1j * np.asarray(w) + 2)))
    sc = harmonic.scan(balance, (0.1, 10.0), (1e-3, 10.0), 80)
    assert len(sc.roots) == 1 and sc.complete
    r = sc.roots[0]
    assert abs(r.x - math.sqrt(2)) < 1e-9
    assert abs(r.amplitude - 2 * K / (3 * math.pi)) < 1e-9
    stable, dsigma = harmonic.loeb(balance, r)
    assert stable and dsigma < 0
    # By value: 1 + N(A) G(s) = 0 is p(s) = s^3 + 3 s^2 + 2 s + kappa = 0 with
    # kappa = K N(A) = 4 K / (pi A); at s = j sqrt 2, ds/dkappa = -1 / p'(s) =
    # (4 + 6 sqrt(2) j) / 88, so d sigma / dA = (1/22) dkappa/dA = -(1/22) 4 K / (pi A^2)
    # = -3 pi / 22 at A = 2 K / (3 pi). Central differences of step 1e-6 in ln x, ln A:
    # error ~1e-10 relative.
    assert dsigma == pytest.approx(-3 * math.pi / 22, rel=1e-7)


def test_lst_solutions_and_loeb_classes():
    _, result = solved("lst-limit-cycle")
    rows = [dict(zip(result.tables["solutions"]["columns"], r))
            for r in result.tables["solutions"]["rows"]]
    assert [r["stable"] for r in rows] == [False, True]  # 1.748 rad/s unstable, 4.27 stable
    assert result.certificate["winding_number"] == 0 == result.certificate["signed_count"]


def test_continuous_gamma_138e5_has_no_limit_cycle(run_cli):
    # Chapter 1: "with gamma = 1.38e5 the continuous-data system is always stable".
    code, out, _ = run_cli("solve", "lst-limit-cycle", "--set", "design.gamma=1.38e5",
                           "--set", "design.starts=[]", "--set", "design.simulate=false")
    assert code == 0 and "infeasible" in out


# --- the friction loop model ----------------------------------------------------------

def test_friction_plant_without_friction_is_the_4th_order_model():
    A, B = lst.friction_plant(PARAMS)
    A4, B4 = lst.state_space(PARAMS)
    five = control.ss(A, B[:, :1], np.eye(5)[:1], 0.0)
    four = control.ss(A4, B4, np.eye(4)[:1], 0.0)
    for s in (0.3j, 2.0 + 1j, 40j, -5.0 + 300j):
        assert abs(complex(five(s)) / complex(four(s)) - 1) < 1e-12


def test_momentum_is_conserved_and_left_out():
    A, B = lst.friction_plant(PARAMS)
    w = lst.friction_momentum(PARAMS)
    assert np.abs(w @ A).max() < 1e-15 and np.abs(w @ B).max() < 1e-15
    A_cl, b, c = lst.friction_loop(PARAMS, LAW_A)
    full = np.linalg.eigvals(A_cl - 1.38e3 * np.outer(b, c))
    reduced = lc.linearised_poles(PARAMS, LAW_A, 1.38e5)
    assert np.min(np.abs(full)) < 1e-9  # the conserved mode
    kept = sorted(full, key=abs)[1:]
    assert_same_roots(kept, reduced, rtol=1e-9)


def test_sampled_loop_tends_to_the_continuous_one():
    # Two samplers at T -> 0: G(T, e^{j omega T}) -> G(j omega) (error O(omega T)).
    omega, n = 4.0, 20000
    T = 2 * math.pi / (n * omega)
    g_d = lc.sampled_response(PARAMS, LAW_A, n)([T])[0]
    g_c = lc.continuous_response(PARAMS, LAW_A)([omega])[0]
    assert abs(g_d / g_c - 1) < 5 * omega * T


def test_equivalent_spring_limits_agree_for_both_sampler_models():
    # With k = 0 the held friction torque is zero either way: the two models coincide.
    T = np.array([0.05, 0.2, 0.3])
    np.testing.assert_allclose(lc.linearised_radius(PARAMS, LAW_A, 0.0, T, 1),
                               lc.linearised_radius(PARAMS, LAW_A, 0.0, T, 2), rtol=1e-12)


# --- simulation ------------------------------------------------------------------------

@pytest.mark.parametrize("samplers, T", [(0, None), (1, 0.1), (2, 0.25)])
def test_simulation_at_tiny_amplitude_is_the_spring_loop(samplers, T):
    # At 1e-14 rad the Dahl element is the spring gamma T0^2 to ~1e-8 (gamma A T0 ~ 1e-7).
    t_end = 40 * T if T else 10.0
    sim = friction_sim.simulate(PARAMS, LAW_A, 1.38e5, samplers=samplers, T=T,
                                t_end=t_end, theta_v0=1e-14)
    t, y = friction_sim.linear_response(PARAMS, LAW_A, 1.38e5, samplers, T, t_end, 1e-14)
    err = np.abs(np.interp(t, sim.t, sim.signals["theta_v"]) - y).max() / np.abs(y).max()
    assert err < 1e-6


def test_friction_torque_stays_below_its_coulomb_level():
    sim = friction_sim.simulate(PARAMS, LAW_A, GAMMA, t_end=10.0, theta_v0=5e-8)
    assert np.abs(sim.signals["t_gf"]).max() < T0
    assert sim.reversals > 10


def test_oscillation_measure():
    t = np.linspace(0, 20, 20001)
    m = oscillation(t, 3e-6 * np.sin(2.5 * t) + 1e-7)
    assert abs(m["amplitude"] / 3e-6 - 1) < 1e-4 and abs(m["omega"] / 2.5 - 1) < 1e-4
    assert abs(m["ratio"] - 1) < 1e-3
    decaying = oscillation(t, np.exp(-0.2 * t) * np.sin(2.5 * t))
    assert decaying["ratio"] < 0.5
    harmonics = oscillation(t, 3e-6 * np.cos(2.5 * t) + 5e-7 * np.sin(7.5 * t))
    assert abs(harmonics["fundamental"] / 3e-6 - 1) < 1e-6
    assert abs(harmonics["third_harmonic"] - 1 / 6) < 1e-6


def test_simulation_bad_input():
    for kwargs in ({"samplers": 3}, {"samplers": 1, "T": 0.0}, {"t_end": -1.0}):
        with pytest.raises(ParameterError):
            friction_sim.simulate(PARAMS, LAW_A, GAMMA, **kwargs)
    with pytest.raises(ParameterError):
        friction_sim.simulate(PARAMS, LAW_A, 0.0)


def test_divergent_run_is_reported_not_raised():
    # Above ~0.304 s the loop without friction is unstable: a large run diverges.
    sim = friction_sim.simulate(PARAMS, LAW_A, 1.38e5, samplers=1, T=0.4, t_end=60.0,
                                theta_v0=5e-8)
    assert sim.diverged and friction_sim.outcome(sim, 5e-8) == "diverges"


# --- the named problems -------------------------------------------------------------

def test_sampling_period_chapter_1_bound():
    _, result = solved("lst-sampling-period")
    # Chapter 1: the two-sampler loop oscillates above "about 0.25 s"; ours is the exact
    # stability limit of the small-amplitude loop, 0.2581 s, confirmed by simulation.
    assert 0.25 <= result.gains["T_max"] <= 0.27
    rows = [dict(zip(result.tables["simulation"]["columns"], r))
            for r in result.tables["simulation"]["rows"]]
    two = {r["T"] < result.gains["T_max"]: r["ending"] for r in rows if r["samplers"] == 2}
    assert two == {True: "decays", False: "sustained"}


def test_one_sampler_bound_is_the_saturated_friction_loop(run_cli):
    code, out, _ = run_cli("solve", "lst-sampling-period", "--set", "design.samplers=1",
                           "--set", "design.n_max=4", "--json")
    import json

    result = json.loads(out)
    assert code == 0 and result["status"] == "optimal"
    assert abs(result["gains"]["T_max"] - 0.303995) < 1e-5


def test_discrete_order_two_is_the_real_axis_crossing(run_cli):
    import json

    code, out, _ = run_cli("solve", "lst-limit-cycle-discrete", "--set", "design.n=2",
                           "--set", "design.gamma=1.38e5", "--set", "design.continuation=[]",
                           "--set", "design.curves={n_phi=[3, 3], phi_points=2, n_zero=[3, 4]}",
                           "--json")
    result = json.loads(out)
    assert code == 0
    # The onset equals the small-amplitude two-sampler limit of lst-sampling-period.
    assert abs(result["gains"]["T"] - 0.258138) < 1e-5


def test_discrete_no_solution_in_box_is_a_verified_answer(run_cli):
    code, out, _ = run_cli("solve", "lst-limit-cycle-discrete", "--set",
                           "design.box={T=[1.5, 3.0], amplitude=[1e-10, 1e-8]}", "--set",
                           "design.continuation=[]", "--set", "design.initial=[2.0, 1e-9]",
                           "--set", "design.curves={n_phi=[3, 3], phi_points=2, n_zero=[3, 4]}")
    assert code == 0 and "infeasible" in out


@pytest.mark.parametrize("override", ["design.n=1", "design.gamma=0", "design.gamma=-1",
                                      "design.box={T=[-1, 2]}", "design.initial=[0.1, -1]",
                                      "design.n=2.5", "design.phi_deg=nan"])
def test_discrete_bad_design_is_a_clear_error(run_cli, override):
    code, _, err = run_cli("solve", "lst-limit-cycle-discrete", "--set", override)
    assert code == 2 and "design." in err and "Traceback" not in err


def test_simulate_problem_rows():
    _, result = solved("lst-simulate")
    rows = {r[0]: dict(zip(result.tables["responses"]["columns"], r))
            for r in result.tables["responses"]["rows"]}
    # The seed's chapter 3 claim: the two-gain regulator designs have no overshoot.
    for label in ("fig3-3 regulator K0=10000 K1=6570", "fig3-5 regulator K0=7071 K1=5220"):
        assert rows[label]["overshoot_pct"] < 0.01
    # Chapter 1: sampling at 0.25 s raises the overshoot far above the continuous loop's.
    assert rows["fig1-11 T=0.25 one sampler step"]["overshoot_pct"] > \
        5 * rows["fig1-5 continuous step"]["overshoot_pct"]


@pytest.mark.parametrize("gamma, omega_stable", [(6.9e7, 5.22178), (1.38e8, 5.41950)])
def test_larger_gamma_scan_is_complete(gamma, omega_stable):
    # The unstable cycle shrinks (A ~ 1e-8 rad at 1.38e8, where the residual's rounding
    # floor is 3e-12); the degree check proves the scan still holds both solutions.
    balance = lc.continuous_balance(PARAMS, LAW_A, gamma)
    sc = harmonic.scan(balance, (0.01, 100.0), (1e-12, 1e-3), 160)
    assert sc.complete and len(sc.roots) == 2
    classes = [harmonic.loeb(balance, r)[0] for r in sc.roots]
    assert classes == [False, True]
    assert abs(sc.roots[1].x / omega_stable - 1) < 1e-4


@pytest.mark.parametrize("name, override, field", [
    ("lst-sampling-period", "design.T_range=[-1, 1]", "design.T_range"),
    ("lst-sampling-period", "design.samplers=3", "design.samplers"),
    ("lst-sampling-period", "design.amplitude=[1e-3, 1e-4]", "design.amplitude"),
    ("lst-limit-cycle", "design.gamma=0", "design.gamma"),
    ("lst-limit-cycle", "design.box={omega=[0, 1]}", "design.box.omega"),
    ("lst-limit-cycle", "design.starts=[[1, 0]]", "design.starts[0]"),
    ("lst-simulate", "design.cases=[]", "design.cases"),
    ("lst-simulate", "design.plot=['nope']", "design.plot"),
    ("lst-simulate", "design.cases=[{label = 'a', law = 'A', samplers = 1}]", "design.cases[0].T"),
    ("lst-simulate", "model.t_gfo=0", "model.t_gfo"),
])
def test_friction_kinds_bad_input(run_cli, name, override, field):
    code, _, err = run_cli("show", name, "--set", override)
    assert code == 2 and field in err and "Traceback" not in err


def test_a_repeated_simulation_is_the_remembered_one(monkeypatch):
    """The same arguments give the same Simulation without integrating again (a figure
    after its solve), and a different budget is a different run (a budget test's)."""
    from redesign.models.lst import friction_sim
    from redesign.models import lst

    params = lst.validate({})
    G, calls = lst.control_law("A")[0], []
    real = friction_sim.run
    monkeypatch.setattr(friction_sim, "run", lambda *a, **k: calls.append(k) or real(*a, **k))
    first = friction_sim.simulate(params, G, 1.38e7, t_end=0.2, theta_v0=5e-8)
    again = friction_sim.simulate(dict(params), list(G), 1.38e7, t_end=0.2, theta_v0=5e-8)
    assert again is first and len(calls) == 1
    cut = friction_sim.simulate(params, G, 1.38e7, t_end=0.2, theta_v0=5e-8, budget=50)
    assert cut is not first and len(calls) == 2 and cut.stopped == "budget"
