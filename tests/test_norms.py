"""H-infinity and H2 norms (redesign.analysis.norms), each against another route."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from redesign.analysis.norms import (frequency_peak, frequency_response, h2_norm,
                                     h2_norm_by_impulse, hinf_norm)


@pytest.mark.parametrize("zeta", [0.05, 0.2, 0.5])
def test_resonance_peak_in_closed_form(zeta):
    """1/(s^2 + 2 zeta w s + w^2) peaks at 1/(2 zeta sqrt(1 - zeta^2) w^2), at
    w sqrt(1 - 2 zeta^2)."""
    w = 3.0
    A = np.array([[0.0, 1.0], [-w ** 2, -2 * zeta * w]])
    B, C = np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]])
    value, omega = hinf_norm(A, B, C)
    assert value == pytest.approx(1 / (2 * zeta * np.sqrt(1 - zeta ** 2) * w ** 2), rel=1e-9)
    assert omega == pytest.approx(w * np.sqrt(1 - 2 * zeta ** 2), rel=1e-4)


def _random_stable(seed, n, m, p, discrete):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    if discrete:
        A *= 0.9 / max(np.abs(np.linalg.eigvals(A)).max(), 1e-9)
    else:
        A -= (np.linalg.eigvals(A).real.max() + rng.uniform(0.05, 1.0)) * np.eye(n)
    return A, rng.normal(size=(n, m)), rng.normal(size=(p, n)), rng.normal(size=(p, m)) * 0.3


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 6), m=st.integers(1, 3),
       p=st.integers(1, 3), discrete=st.booleans())
def test_hinf_norm_is_the_peak_of_the_singular_values(seed, n, m, p, discrete):
    """Random stable systems, square or not: the largest singular value at the reported
    frequency is the norm (1e-9), and no point of a dense grid (4000 frequencies) lies
    above it (grid values are a lower bound; 1e-9 for rounding)."""
    dt = 0.1 if discrete else None
    A, B, C, D = _random_stable(seed, n, m, p, discrete)
    value, omega = hinf_norm(A, B, C, D, dt)
    if np.isfinite(omega):
        at = np.linalg.svd(frequency_response(A, B, C, D, [omega], dt), compute_uv=False)
        assert at[0, 0] == pytest.approx(value, rel=1e-9)
    grid, _ = frequency_peak(A, B, C, D, dt, points=4000)
    assert grid <= value * (1 + 1e-9)
    assert grid >= value * (1 - 1e-2)  # the grid comes close (a sharp peak may sit between)


def test_unstable_systems_have_no_finite_norm():
    A = np.array([[0.1]])
    assert hinf_norm(A, [[1.0]], [[1.0]])[0] == np.inf
    assert h2_norm(A, [[1.0]], [[1.0]]) == np.inf
    assert hinf_norm([[1.0]], [[1.0]], [[1.0]], dt=0.1)[0] == np.inf


def test_h2_of_a_first_order_lag():
    """1/(s + a): H2^2 = 1/(2a); its discrete counterpart b/(z - a): b^2/(1 - a^2)."""
    assert h2_norm([[-2.0]], [[1.0]], [[1.0]]) == pytest.approx(0.5, rel=1e-12)
    assert h2_norm([[0.5]], [[2.0]], [[1.0]], dt=1.0) == pytest.approx(np.sqrt(4 / 0.75),
                                                                        rel=1e-12)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 5), m=st.integers(1, 2),
       p=st.integers(1, 3), discrete=st.booleans())
def test_h2_norm_is_the_impulse_response_energy(seed, n, m, p, discrete):
    """The Gramian route against the impulse response summed step by step (no Lyapunov
    solver): 1e-8 relative (the sum is exact per step; the tail beyond 40 time constants
    is below e^-80)."""
    dt = 0.1 if discrete else None
    A, B, C, D = _random_stable(seed, n, m, p, discrete)
    if not discrete:
        D = np.zeros_like(D)
    assert h2_norm_by_impulse(A, B, C, D, dt) == pytest.approx(h2_norm(A, B, C, D, dt),
                                                               rel=1e-8)


def test_square_systems_agree_with_python_control():
    """python-control's norm (its own Hamiltonian bisection, square systems only without
    slycot): the same H-infinity norm to its bisection tolerance (1e-5 relative) and the
    same H2 norm to 1e-10."""
    import warnings

    import control

    A, B, C, D = _random_stable(1, 4, 2, 2, False)
    D = np.zeros_like(D)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        theirs_inf = control.norm(control.ss(A, B, C, D), "inf")
        theirs_2 = control.norm(control.ss(A, B, C, D), 2)
    assert hinf_norm(A, B, C, D)[0] == pytest.approx(theirs_inf, rel=1e-5)
    assert h2_norm(A, B, C, D) == pytest.approx(theirs_2, rel=1e-10)


def test_a_peak_just_above_the_feedthrough_is_found():
    """A closed loop whose gain at infinity (||D|| = 7.039) is 0.15 % below its peak at
    1.287 rad/s (the HE1 loop of he1-static-hinf-tune at K = [-3.459, 6.130]): the level
    iteration starts next to ||D||, where gamma^2 I - D'D is nearly singular; built from
    its inverse the Hamiltonian lost the crossings and returned ||D||. The pencil finds
    the peak, as a 40000-point grid refined on 4001 points around its largest sample does
    (spacing 1.2e-7 of the frequency: the sampled peak is within 1e-12 of the true one)."""
    from redesign.analysis import norms
    from redesign.api import load
    from redesign.kinds.tune import tuning_problem

    tp = tuning_problem(load("he1-static-hinf-tune"))
    A, B, C, D = tp.closed(0)(np.array([-3.45904, 6.13043]))
    value, omega = norms.hinf_norm(A, B, C, D)
    def sigma(w):
        return np.linalg.svd(norms.frequency_response(A, B, C, D, w), compute_uv=False)[:, 0]

    w = np.logspace(-2, 2, 40000)
    step = np.log10(w[1] / w[0])
    w = w[np.argmax(sigma(w))] * np.logspace(-step, step, 4001)
    grid = sigma(w)
    assert np.linalg.norm(D, 2) < 0.999 * value
    assert value == pytest.approx(grid.max(), rel=1e-9)
    assert omega == pytest.approx(w[np.argmax(grid)], rel=1e-4)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 5), m=st.integers(1, 3),
       p=st.integers(1, 3), discrete=st.booleans(), hinted=st.booleans())
def test_stacked_norms_are_each_systems_own(seed, n, m, p, discrete, hinted):
    """hinf_norms of a stack of four systems (one of them unstable, one with a feedthrough
    above its dynamic peak, one strictly proper) is hinf_norm of each alone, norm and
    frequency bit for bit, with and without starting frequencies."""
    from redesign.analysis.norms import hinf_norm, hinf_norms

    rng = np.random.default_rng(seed)
    dt = 0.1 if discrete else None
    systems = []
    for k in range(4):
        A = 0.3 * rng.standard_normal((n, n)) - (2.5 if k != 1 else -2.0) * np.eye(n)
        if discrete:
            A = np.eye(n) + dt * A
        B, C = rng.standard_normal((n, m)), rng.standard_normal((p, n))
        D = np.zeros((p, m)) if k == 3 else rng.standard_normal((p, m)) * (5.0 if k == 2 else 0.3)
        systems.append((A, B, C, D))
    hints = [float(rng.uniform(0.1, 10.0)) if hinted else None for _ in systems]
    norms, omegas = hinf_norms(*(np.stack(M) for M in zip(*systems)), dt=dt, omega_hints=hints)
    alone = [hinf_norm(*s, dt=dt, omega_hint=h) for s, h in zip(systems, hints)]
    assert np.array_equal(norms, [a[0] for a in alone])
    assert np.array_equal(omegas, [a[1] for a in alone], equal_nan=True)
    assert np.isinf(norms[1]) and np.all(np.isfinite(np.delete(norms, 1)))
