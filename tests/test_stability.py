"""Jury test, Lienard-Chipart conditions and companion eigenvalues agree."""

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings, strategies as st

from redesign.analysis.stability import (bilinear_matrix, is_schur_stable, jury_conditions,
                                         schur_margin_conditions, spectral_radius)

# Roots away from the circle by 1e-6 so that the verdict is numerically unambiguous.
modulus = st.floats(0.0, 1.6).filter(lambda m: abs(m - 1.0) > 1e-6)


@st.composite
def real_polynomials(draw):
    n_pairs = draw(st.integers(0, 3))
    n_real = draw(st.integers(0 if n_pairs else 1, 3))
    roots = [draw(modulus) * draw(st.sampled_from([-1.0, 1.0])) for _ in range(n_real)]
    for _ in range(n_pairs):
        z = draw(modulus) * np.exp(1j * draw(st.floats(0.01, np.pi - 0.01)))
        roots += [z, np.conj(z)]
    lead = draw(st.floats(0.1, 10.0)) * draw(st.sampled_from([-1.0, 1.0]))
    return lead * np.real(np.poly(roots)), np.array(roots)


@settings(max_examples=400, deadline=None)
@given(real_polynomials())
def test_jury_agrees_with_roots(case):
    coeffs, roots = case
    assert bool(is_schur_stable(coeffs)) == bool(np.abs(roots).max() < 1.0)


@settings(max_examples=400, deadline=None)
@given(real_polynomials())
def test_lienard_chipart_agrees_with_roots(case):
    coeffs, roots = case
    coeffs = coeffs * np.sign(coeffs[0])  # the conditions assume a positive leading coefficient
    values, names = schur_margin_conditions(list(coeffs))
    assert len(values) == len(names)
    assert all(v > 0 for v in values) == bool(np.abs(roots).max() < 1.0)


@settings(max_examples=200, deadline=None)
@given(real_polynomials(), st.floats(0.2, 3.0))
def test_radius_condition_is_roots_inside_r(case, r):
    coeffs, roots = case
    coeffs = coeffs * np.sign(coeffs[0])
    assume(np.min(np.abs(np.abs(roots) - r)) >= 1e-6)
    values, _ = schur_margin_conditions(list(coeffs), r)
    assert all(v > 0 for v in values) == bool(np.abs(roots).max() < r)


def test_stacked_evaluation_matches_single():
    rng = np.random.default_rng(1)
    coeffs = rng.normal(size=(500, 5))
    stacked = jury_conditions(coeffs)
    for i in range(0, 500, 37):
        np.testing.assert_array_equal(stacked[i], jury_conditions(coeffs[i]))
    np.testing.assert_allclose(spectral_radius(coeffs),
                               [np.abs(np.roots(c)).max() for c in coeffs], rtol=1e-9)


def test_bilinear_matrix_maps_polynomials():
    # q(w) = (1 - w)^n p((1 + w)/(1 - w)) evaluated directly at random w.
    rng = np.random.default_rng(2)
    for n in range(1, 7):
        p = rng.normal(size=n + 1)
        q = bilinear_matrix(n) @ p
        for w in rng.normal(size=5):
            direct = (1 - w) ** n * np.polyval(p, (1 + w) / (1 - w))
            assert np.polyval(q, w) == pytest.approx(direct, rel=1e-9, abs=1e-9)


def test_boundary_conditions_name_the_root():
    # A root exactly at z = -1, at z = +1, and a pair on the circle.
    cases = {"root at z = -r": [-1.0, 0.5, 0.2], "root at z = +r": [1.0, 0.5, -0.3],
             "complex pair on |z| = r": [np.exp(1j), np.exp(-1j), 0.3, -0.2]}
    for expected, roots in cases.items():
        values, names = schur_margin_conditions(list(np.real(np.poly(roots))))
        zero = [n for v, n in zip(values, names) if abs(v) < 1e-12]
        assert zero == [expected]


@pytest.fixture(params=["numpy", "compiled"])
def route(request, monkeypatch):
    """Every Schur test of the test through one route: the numpy blocks or the kernel."""
    from redesign.analysis import stability

    monkeypatch.setitem(stability._route, "compiled", request.param == "compiled")
    monkeypatch.setitem(stability._route, "numpy_work", -np.inf)  # never switches
    return request.param


@settings(max_examples=30, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])  # fixed for all examples
@given(degree=st.integers(1, 8), count=st.integers(1, 3 * 16384),
       seed=st.integers(0, 2 ** 31 - 1))
def test_classification_is_the_schur_cohn_verdict(route, degree, count, seed):
    """Both routes of is_schur_stable (numpy blocks of 16384, the compiled kernel's
    groups of 32) against the unblocked numpy values of jury_conditions: the same
    verdict for every polynomial, across block boundaries, with zero leading
    coefficients and NaNs (both unstable)."""
    rng = np.random.default_rng(seed)
    coeffs = rng.normal(size=(count, degree + 1)) * np.r_[1.0, np.full(degree, 0.6)]
    coeffs[::89, 0] = 0.0
    coeffs[::97, -1] = np.nan
    verdict = is_schur_stable(coeffs)
    assert verdict.shape == (count,)
    np.testing.assert_array_equal(verdict, np.all(jury_conditions(coeffs) > 0.0, axis=-1))
    assert not verdict[::89].any() and not verdict[::97].any()
    # any stacked shape comes back in that shape
    assert is_schur_stable(coeffs[: 2 * (count // 2)].reshape(2, -1, degree + 1)).shape == \
        (2, count // 2)


@settings(max_examples=100, deadline=None)
@given(real_polynomials())
def test_radius_brackets_contain_the_largest_root(case):
    """Bisection on Schur tests brackets max |root| (numpy roots, 1e-9 of slack for their
    own rounding) within Cauchy's bound times 2**-24. Leading roots 1e-3 apart: at an
    m-fold root the Schur test itself resolves only ~eps^(1/(m+1)) (see radius_brackets)."""
    from redesign.analysis.stability import radius_brackets

    coeffs, roots = case
    moduli = np.sort(np.abs(roots))[::-1]
    assume(len(moduli) < 2 or moduli[0] - moduli[1] > 1e-3 * moduli[0])
    lower, upper = radius_brackets(np.array([coeffs]))
    rho = np.abs(roots).max()
    bound = 1.0 + np.abs(np.asarray(coeffs[1:]) / coeffs[0]).max()
    assert lower[0] - 1e-9 * bound <= rho <= upper[0] + 1e-9 * bound
    # the width is halved exactly but for the rounding of each midpoint (1e-16 of r)
    assert upper[0] - lower[0] <= bound * 2.0 ** -24 + 1e-15 * bound



@settings(max_examples=40, deadline=None)
@given(st.integers(1, 9), st.integers(1, 300), st.integers(0, 30), st.integers(0, 2 ** 31 - 1))
def test_compiled_kernel_is_bitwise_the_numpy_recursion(degree, count, steps, seed):
    """The compiled kernel performs the numpy recursion's operations in its order: every
    verdict and every bracket bitwise equal, with NaN, infinite and zero-leading rows,
    and counts that leave the kernel's last group of 32 part-filled."""
    from redesign.analysis import stability

    rng = np.random.default_rng(seed)
    coeffs = rng.normal(size=(count, degree + 1))
    coeffs[::7, 0] = 0.0
    coeffs[::11, -1] = np.nan
    coeffs[::13, 0] = np.inf
    out, saved = {}, dict(stability._route)
    try:
        for compiled in (False, True):
            stability._route.update(compiled=compiled, numpy_work=-np.inf)
            out[compiled] = (is_schur_stable(coeffs), *stability.radius_brackets(coeffs, steps))
    finally:
        stability._route.update(saved)
    for numpy_part, compiled_part in zip(out[False], out[True]):
        np.testing.assert_array_equal(numpy_part, compiled_part)


def test_a_process_loads_the_kernel_only_after_enough_work(monkeypatch):
    """Small work stays in numpy (no 0.5 s numba import for a one-off solve); past
    KERNEL_AFTER polynomial-tests, and after use_compiled_kernel(), the kernel serves."""
    from redesign.analysis import stability

    monkeypatch.setattr(stability, "KERNEL_AFTER", 1000)
    monkeypatch.setitem(stability._route, "compiled", False)
    monkeypatch.setitem(stability._route, "numpy_work", 0.0)
    coeffs = np.random.default_rng(0).normal(size=(30, 5))
    stability.radius_brackets(coeffs, steps=20)  # 600 polynomial-tests
    is_schur_stable(coeffs)                      # 630
    assert not stability._route["compiled"]
    stability.radius_brackets(coeffs, steps=20)  # 1230: the kernel from now on
    assert stability._route["compiled"]
    monkeypatch.setitem(stability._route, "compiled", False)
    monkeypatch.setitem(stability._route, "numpy_work", 0.0)
    stability.use_compiled_kernel()
    assert stability._route["compiled"]


def _plain_laplace(rows):
    """The n! expansion along the first row, the reference for the memoised one."""
    if len(rows) == 1:
        return rows[0][0]
    if len(rows) == 2:
        return rows[0][0] * rows[1][1] - rows[0][1] * rows[1][0]
    total = 0.0
    for j in range(len(rows)):
        term = rows[0][j] * _plain_laplace([row[:j] + row[j + 1:] for row in rows[1:]])
        total = total + term if j % 2 == 0 else total - term
    return total


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 6), st.integers(0, 2 ** 31 - 1))
def test_memoised_laplace_is_the_plain_expansion_bit_for_bit(n, seed):
    from redesign.analysis.stability import _laplace

    rows = np.random.default_rng(seed).normal(size=(n, n)).tolist()
    assert _laplace(rows) == _plain_laplace(rows)
    assert _laplace(rows) == pytest.approx(np.linalg.det(rows), rel=1e-9, abs=1e-12)


def test_symbolic_hurwitz_minors_of_a_degree_10_polynomial():
    """The 9 x 9 Hurwitz minor of a symbolic degree-10 polynomial (the damping-cone
    polynomial of a 5-state plant): equal to numpy's determinant of the numeric
    Hurwitz matrix at random coefficients (1e-9), with a graph of shared minors."""
    import casadi

    from redesign.analysis.stability import hurwitz_determinant

    b = casadi.SX.sym("b", 11)
    f = casadi.Function("delta9", [b], [hurwitz_determinant([b[i] for i in range(11)], 9)])
    assert f.n_nodes() < 5000  # the n! expansion: 9! = 362 880 products
    for seed in range(5):
        c = np.random.default_rng(seed).uniform(0.5, 2.0, 11)
        H = np.array([[c[2 * (r + 1) - (k + 1)] if 0 <= 2 * (r + 1) - (k + 1) <= 10 else 0.0
                       for k in range(9)] for r in range(9)])
        assert float(f(c)) == pytest.approx(np.linalg.det(H), rel=1e-9)


@pytest.mark.parametrize("coeffs", [[1, -1], [1, 1], [1, 0, 1], [1, 0, -1], [2, -2],
                                    [1, -1, 0], [1, 0.5, -0.5], [1, 0, 0, 1]])
def test_a_root_on_the_unit_circle_is_not_stable(route, coeffs):
    """z = 1, z = -1, z = +-j, alone or with roots inside: the reduction reaches |k| = 1
    exactly (a zero Jury value), and |k| < 1 is strict, so both routes say unstable."""
    assert 0.0 in jury_conditions(coeffs).tolist()
    assert not bool(is_schur_stable(coeffs))


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.filter_too_much])
@given(inside=st.lists(st.sampled_from([0.0, 0.5, -0.5, 0.25, -0.25]), max_size=4),
       on=st.lists(st.sampled_from(["+1", "-1", "+-j"]), min_size=1, max_size=2))
def test_roots_on_the_circle_that_the_reduction_resolves_are_unstable(route, inside, on):
    """Dyadic roots inside times roots on |z| = 1: wherever float64's Schur-Cohn reduction
    reaches |k| = 1 exactly (a zero Jury value; elsewhere rounding may land either side,
    and nothing can decide a root on the circle), the verdict is unstable, and the same
    polynomial without the circle's roots is stable."""
    from numpy.polynomial import polynomial as P

    stable = np.array([1.0])
    for r in inside:
        stable = P.polymul(stable, [-r, 1.0])
    factors = {"+1": [-1.0, 1.0], "-1": [1.0, 1.0], "+-j": [1.0, 0.0, 1.0]}
    marginal = stable
    for name in on:
        marginal = P.polymul(marginal, factors[name])
    values = jury_conditions(marginal[::-1])
    assume(0.0 in values.tolist())
    assert not bool(is_schur_stable(marginal[::-1]))
    if stable.size > 1:
        assert bool(is_schur_stable(stable[::-1]))
