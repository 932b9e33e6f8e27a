"""The compiled segment integrator of the friction simulation (redesign.analysis.friction_kernel)."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from redesign.analysis import friction_kernel as kernel
from redesign.models.lst import friction_sim
from redesign.models import lst


def _kepler(y):
    """The circular Kepler orbit's equations: x'' = -x / |x|^3 (exact: cos t, sin t)."""
    r3 = (y[0] ** 2 + y[1] ** 2) ** 1.5
    return np.array([y[2], y[3], -y[0] / r3, -y[1] / r3])


def _one_step(h):
    """One step of the tableau from (1, 0, 0, 1): the fifth- and fourth-order errors."""
    y0 = np.array([1.0, 0.0, 0.0, 1.0])
    k = np.zeros((7, 4))
    k[0] = _kepler(y0)
    for s in range(1, 7):
        k[s] = _kepler(y0 + h * kernel.TABLEAU[s, :s] @ k[:s])
    fifth = y0 + h * kernel.TABLEAU[6] @ k[:6]
    fourth = fifth - h * kernel.ERROR @ k
    exact = np.array([np.cos(h), np.sin(h), -np.sin(h), np.cos(h)])
    return np.abs(fifth - exact).max(), np.abs(fourth - exact).max()


def test_tableau_has_orders_five_and_four():
    """On a nonlinear system the local errors fall as h^6 and h^5: halving h divides them
    by 64 and 32 (within 15 %, the next terms of the series at h = 0.1 ... 0.025). A
    wrong digit in any coefficient drops an order."""
    (e5a, e4a), (e5b, e4b), (e5c, e4c) = _one_step(0.1), _one_step(0.05), _one_step(0.025)
    for big, small, ratio in ((e5a, e5b, 64), (e5b, e5c, 64), (e4a, e4b, 32), (e4b, e4c, 32)):
        assert big / small == pytest.approx(ratio, rel=0.15)
    # the stage rows are consistent: node c_s = sum_j a_sj
    np.testing.assert_allclose(kernel.TABLEAU.sum(axis=1), [0, 0.2, 0.3, 0.8, 8 / 9, 1, 1],
                               rtol=1e-15)


def _oscillator(w):
    """(P, q) of theta_G'' = -w^2 theta_G in the kernel's state, with no friction (gamma = 0)."""
    P = np.zeros((5, 6))
    P[2, 3] = 1.0
    P[3, 2] = -w * w
    return P, np.zeros(5)


def test_segment_follows_an_oscillator_to_its_rate_reversal():
    """omega_G = cos(w t) from theta_G = 0: the grid values are the exact sin and cos to
    1e-9 (rtol 1e-11 over a quarter period), the segment ends where the interpolated
    omega_G is zero (1e-12), so at t = pi / (2 w) within that error over w (1e-10 s)."""
    w = 3.0
    P, q = _oscillator(w)
    y = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])
    grid = np.linspace(0.01, 1.0, 100)
    out = np.full((100, 6), np.nan)
    status, t, filled, used = kernel.segment(y, 0.0, 1.0, 1.0, P, q, 0.0, 0.1, 1e-11,
                                             np.full(6, 1e-14), 1e6, grid, out, 10 ** 6)
    assert status == kernel.EVENT
    assert abs(t - np.pi / (2 * w)) <= 1e-10
    assert filled == np.count_nonzero(grid <= t) and np.isnan(out[filled:]).all()
    reached = grid[:filled]
    np.testing.assert_allclose(out[:filled, 2], np.sin(w * reached) / w, rtol=0, atol=1e-9)
    np.testing.assert_allclose(out[:filled, 3], np.cos(w * reached), rtol=0, atol=1e-9)
    assert abs(y[3]) <= 1e-12 and y[2] == pytest.approx(1 / w, rel=1e-10)
    assert 0 < used < 10 ** 4


def test_segment_without_a_reversal_reaches_its_end_and_keeps_the_budget():
    """Moving with d all the way: status END at t_end, every grid point written. With
    too small a budget the same segment stops at BUDGET, with the points it reached."""
    P, q = _oscillator(1.0)
    grid = np.linspace(0.1, 1.0, 10)
    y, out = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0]), np.empty((10, 6))
    status, t, filled, used = kernel.segment(y, 0.0, 1.0, 1.0, P, q, 0.0, 0.1, 1e-10,
                                             np.full(6, 1e-14), 1e6, grid, out, 10 ** 6)
    assert (status, t, filled) == (kernel.END, 1.0, 10)
    np.testing.assert_allclose(out[:, 3], np.cos(grid), atol=1e-8)
    y, out = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0]), np.empty((10, 6))
    status, t, filled, cut = kernel.segment(y, 0.0, 1.0, 1.0, P, q, 0.0, 0.1, 1e-10,
                                            np.full(6, 1e-14), 1e6, grid, out, used // 2)
    assert status == kernel.BUDGET and cut <= used // 2 and 0 < t < 1.0
    assert filled == np.count_nonzero(grid <= t)


def _hermite_data(g, dg, ddg, h):
    """Interpolation data whose omega_G row is g on [0, h] (other rows zero)."""
    rows = []
    for tt in (0.0, h):
        y, f, a = np.zeros(6), np.zeros(6), np.zeros(6)
        y[3], f[3], a[3] = g(tt), dg(tt), ddg(tt)
        rows.append((y, f, a))
    return rows


@pytest.mark.parametrize("span", [1.2, 1.6, 1.9])
def test_crossing_finds_the_return_of_an_excursion(span):
    """A step from a reversal (omega_G = 0) that goes with d and comes back, omega_G =
    sin(pi span t / h) over the step: the crossing is its return, where the interpolant
    is zero, not the start (theta = 1 / span within the quintic's error over such a
    wide step: 0.03 at span 1.6)."""
    h = 0.01
    w = np.pi * span / h
    (y0, f0, a0), (y1, f1, a1) = _hermite_data(lambda t: np.sin(w * t),
                                               lambda t: w * np.cos(w * t),
                                               lambda t: -w * w * np.sin(w * t), h)
    y0[3] = 0.0
    work = np.empty(6)
    theta = kernel._crossing(0.0, h, 0.0, y1[3], 1.0, y0, f0, a0, y1, f1, a1, work)
    assert 0.5 < theta < 1 and theta == pytest.approx(1 / span, abs=0.05)
    kernel._hermite(theta, h, y0, f0, a0, y1, f1, a1, work)
    assert abs(work[3]) <= 1e-12


def test_crossing_against_the_direction_from_the_start_is_at_the_start():
    h = 0.01
    (y0, f0, a0), (y1, f1, a1) = _hermite_data(lambda t: -t, lambda t: -1.0, lambda t: 0.0, h)
    theta = kernel._crossing(0.0, h, 0.0, y1[3], 1.0, y0, f0, a0, y1, f1, a1, np.empty(6))
    assert theta == 0.0


@pytest.mark.slow  # two Radau integrations at rtol 1e-10 of a second each
@settings(max_examples=2, deadline=None)
@given(log_gamma=st.floats(5.0, 7.0), k0=st.floats(2000.0, 8000.0), k1=st.floats(800.0, 3000.0),
       theta_v0=st.sampled_from([1e-8, 5e-8, 2e-7]))
def test_continuous_runs_agree_with_radau_without_events(log_gamma, k0, k1, theta_v0):
    """Continuous loops of random gains and Dahl coefficients against Radau on the plain
    equations (sgn inside, no events, rtol 1e-10): theta_G agrees to 1e-6 of its largest
    value over 0.5 s, the criterion of the friction-simulation kind's own check."""
    params = lst.validate({})
    G, gamma = [k0, k1, 0.0, 0.0], 10.0 ** log_gamma
    sim = friction_sim.run(params, G, gamma, t_end=0.5, theta_v0=theta_v0, points=101)
    reference = friction_sim.reference_response(params, G, gamma, 0.5, theta_v0, 0.0, sim.t)
    assert reference is not None
    _, theta_g = reference
    err = np.abs(sim.signals["theta_g"] - theta_g).max() / np.abs(theta_g).max()
    assert err <= 1e-6


def test_a_run_converges_as_its_tolerance_tightens():
    """The sustained cycle of lst-limit-cycle's design (gamma = 1.38e7, theta_V(0) =
    5e-8 rad) over 10 s: rtol 1e-9 and 1e-11 are within 1e-6 and 1e-8 of rtol 1e-12
    (relative to the largest |theta_G|), and the reversals are the same."""
    from redesign.problems import load_problem

    problem = load_problem("lst-limit-cycle")
    d, params = problem.design, problem.model_params
    runs = {rtol: friction_sim.run(params, d["G"], d["gamma"], t_end=10.0, theta_v0=5e-8,
                                   rtol=rtol) for rtol in (1e-9, 1e-11, 1e-12)}
    best = runs[1e-12].signals["theta_g"]
    for rtol, bound in ((1e-9, 1e-6), (1e-11, 1e-8)):
        err = np.abs(runs[rtol].signals["theta_g"] - best).max() / np.abs(best).max()
        assert err <= bound
        assert runs[rtol].reversals == runs[1e-12].reversals
