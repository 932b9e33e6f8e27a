"""Jury test, Lienard-Chipart conditions and companion eigenvalues agree."""

import numpy as np
import pytest
from hypothesis import assume, given, settings, strategies as st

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


@settings(max_examples=30, deadline=None)
@given(st.integers(1, 8), st.integers(1, 3000), st.integers(0, 2 ** 31 - 1))
def test_compiled_classification_is_the_schur_cohn_verdict(degree, count, seed):
    """The compiled kernel of is_schur_stable (32 polynomials side by side) against the
    numpy values of jury_conditions: the same verdict for every polynomial, whatever
    the count (a last, partly filled group of 32), with zero leading coefficients and
    NaNs (both unstable)."""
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


def _reference_brackets(coeffs, steps):
    """radius_brackets written plainly in numpy: each step's verdicts from jury_conditions."""
    upper = 1.0 + np.max(np.abs(coeffs[:, 1:] / coeffs[:, :1]), axis=-1)
    lower = np.zeros_like(upper)
    for _ in range(steps):
        mid = 0.5 * (lower + upper)
        inv = 1.0 / np.maximum(mid, 1e-300)
        scaled, factor = coeffs.copy(), inv.copy()
        for i in range(1, coeffs.shape[1]):
            scaled[:, i] = coeffs[:, i] * factor
            factor = factor * inv
        inside = np.all(jury_conditions(scaled) > 0.0, axis=-1)
        upper = np.where(inside, mid, upper)
        lower = np.where(inside, lower, mid)
    return lower, upper


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 7), st.integers(1, 200), st.integers(1, 30), st.integers(0, 2 ** 31 - 1))
def test_compiled_bisection_is_the_numpy_bisection(degree, count, steps, seed):
    """The compiled radius bisection against the same bisection in numpy with the
    verdicts of jury_conditions: every bracket bitwise equal. The two reductions
    round differently (jury_conditions divides by the leading coefficient first), so
    a verdict could differ only where a midpoint lies within ~1e-15 of a root modulus;
    random coefficients put none there."""
    from redesign.analysis.stability import radius_brackets

    rng = np.random.default_rng(seed)
    coeffs = rng.normal(size=(count, degree + 1))
    lower, upper = radius_brackets(coeffs, steps=steps)
    ref_lower, ref_upper = _reference_brackets(coeffs, steps)
    np.testing.assert_array_equal(lower, ref_lower)
    np.testing.assert_array_equal(upper, ref_upper)
