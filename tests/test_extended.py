"""Roots in extended precision and the single-matrix eigenvalue path agree with references."""

import mpmath
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from redesign.analysis import extended
from redesign.analysis.stability import eigenvalues, polynomial_roots


def _distance(roots, reference):
    """Largest distance from a root to the nearest reference root, relative to the largest."""
    scale = max(abs(z) for z in reference)
    return max(min(abs(a - b) for b in reference) for a in roots) / scale


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-1e3, 1e3).filter(lambda v: abs(v) > 1e-3), min_size=2, max_size=7))
def test_isolated_roots_are_mpmath_roots(values):
    # random real coefficients: Arb's isolated roots and mpmath's Durand-Kerner roots
    # agree to the 40 digits both work in (1e-35 leaves room for conditioning)
    with mpmath.workdps(40):
        reference = mpmath.polyroots(values[::-1], maxsteps=400, extraprec=160, asc=True)
        roots = extended.polynomial_roots(values)
        assert len(roots) == len(values) - 1
        assert _distance(roots, reference) < 1e-35


def test_cluster_split_by_rounding_is_resolved():
    # a quadruple root at r split by 1e-30 in the constant term: the four roots lie
    # (1e-30)^(1/4) = 1e-7.5 from r, which 40 digits resolve; the largest modulus is
    # r + 10^-7.5 / sqrt(2) ... r + 10^-7.5, and the two routes agree to 1e-30
    with mpmath.workdps(40):
        r = mpmath.mpf("0.1145815155")
        coeffs = [1, -4 * r, 6 * r ** 2, -4 * r ** 3, r ** 4 + mpmath.mpf("1e-30")]
        reference = max(abs(z) for z in mpmath.polyroots(coeffs[::-1], maxsteps=400, extraprec=160,
                                                         asc=True))
        radius = extended.polynomial_radius(coeffs)
        assert abs(radius - reference) < 1e-30
        assert 0 < radius - r < mpmath.mpf(10) ** -7.5


def test_zero_roots_are_taken_out_exactly():
    roots = extended.polynomial_roots([1.0, -0.5, 0.0, 0.0])
    assert sorted(abs(complex(z)) for z in roots) == [0.0, 0.0, 0.5]


def test_exact_multiple_root_falls_back_to_mpmath():
    # (z - 0.5)^2 (z + 0.25): Arb cannot isolate the double root; Durand-Kerner finds it
    roots = extended.polynomial_roots(np.real(np.poly([0.5, 0.5, -0.25])))
    assert _distance([complex(z) for z in roots], [0.5, 0.5, -0.25]) < 1e-12
    assert len(roots) == 3


def test_complex_coefficients():
    with mpmath.workdps(40):
        coeffs = [1, mpmath.mpc(1, -2), 3]
        reference = mpmath.polyroots(coeffs[::-1], maxsteps=400, extraprec=160, asc=True)
        assert _distance(extended.polynomial_roots(coeffs), reference) < 1e-35


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 6), st.integers(0, 2 ** 32 - 1))
def test_single_matrix_eigenvalues_are_numpys(n, seed):
    # the direct LAPACK call is numpy's own routine: the same numbers, bitwise
    M = np.random.default_rng(seed).normal(size=(n, n))
    ours = np.sort_complex(eigenvalues(M))
    assert np.array_equal(ours, np.sort_complex(np.linalg.eigvals(M).astype(complex)))


def test_single_polynomial_roots_take_the_same_route_as_stacked():
    c = np.array([2.0, -0.3, 0.7, 0.1, -0.05])
    one = np.sort_complex(polynomial_roots(c))
    stacked = np.sort_complex(polynomial_roots(np.stack([c, c]))[0])
    assert one.shape == (4,) and np.array_equal(one, stacked)


def test_eigenvalues_reject_non_finite_entries():
    with pytest.raises(np.linalg.LinAlgError):
        eigenvalues(np.array([[1.0, np.nan], [0.0, 1.0]]))


def test_real_roots_of_a_real_polynomial_are_real():
    # three close real roots (1e-7 apart) and a pair: the real ones exactly real, as exported
    coeffs = np.real(np.poly([-1.0000001, -1.0000002, -3.0, -0.5 + 0.25j, -0.5 - 0.25j]))
    roots = [complex(z) for z in extended.polynomial_roots(coeffs)]
    assert sorted(z.imag for z in roots if z.imag != 0) == pytest.approx([-0.25, 0.25], abs=1e-12)
    assert sum(z.imag == 0 for z in roots) == 3


@settings(max_examples=30, deadline=None)
@given(st.integers(1, 6), st.integers(0, 2 ** 32 - 1), st.floats(0.01, 8.0))
def test_arb_matrix_exponential_is_mpmaths(n, seed, scale):
    # random n x n matrices of norm up to ~8 at 50 digits: Arb's e^M and mpmath's agree
    # to 1e-45 relative to the largest entry (both carry ~50 digits; 1e-45 leaves room
    # for the growth of e^M's entries)
    M = np.random.default_rng(seed).normal(size=(n, n)) * scale / np.sqrt(n)
    with mpmath.workdps(50):
        ours = extended.expm([[mpmath.mpf(v) for v in row] for row in M])
        reference = mpmath.expm(mpmath.matrix(M.tolist()))
        size = max(abs(reference[i, j]) for i in range(n) for j in range(n))
        error = max(abs(ours[i][j] - reference[i, j]) for i in range(n) for j in range(n))
        assert error <= mpmath.mpf("1e-45") * size


def test_zoh_in_extended_precision_matches_float64_zoh():
    # the 50-digit ZOH of a lightly damped oscillator and its float64 counterpart
    # (scipy's expm on the same Van Loan block) agree to float64 rounding (1e-14)
    from redesign.analysis.sampling import zoh

    A = np.array([[0.0, 1.0], [-4.0, -0.1]])
    B = np.array([[0.0], [1.0]])
    phi, theta = extended.zoh(A, B, 0.3, 50)
    phi_f, theta_f = zoh(A, B, 0.3)
    assert np.allclose(np.array(phi, float), phi_f, rtol=0, atol=1e-14)
    assert np.allclose(np.array(theta, float), theta_f, rtol=0, atol=1e-14)
