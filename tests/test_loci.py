"""Exact unit-circle crossings and stable intervals of affine families."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from redesign.analysis.loci import affine_family, stable_intervals, unit_circle_crossings
from redesign.errors import ParameterError
from redesign.models import p66


def family(**values):
    base = p66.validate(values)
    return affine_family(lambda k: p66.characteristic_polynomial({**base, "lag_over_taurod": k}))


def radii_on_grid(a, b, grid):
    """Spectral radius of a + k b at every k of ``grid``: numpy's eigenvalues of the stacked
    companion matrices (what ``np.roots`` does one polynomial at a time)."""
    family = a[None, :] + grid[:, None] * b[None, :]
    n = family.shape[1] - 1
    companion = np.zeros((len(grid), n, n))
    companion[:, 0, :] = -family[:, 1:] / family[:, :1]
    companion[:, np.arange(1, n), np.arange(n - 1)] = 1.0
    return np.abs(np.linalg.eigvals(companion)).max(axis=1)


@pytest.mark.parametrize("values", [
    {"tau_e": 0.075, "delta_d": 0.3}, {"tau_e": 0.3}, {"tau_e": 0.075, "tau_th": 0.0},
    {"tau_e": 0.075, "delta_d": 0.0},
])
def test_crossings_put_a_root_on_the_circle(values):
    a, b = family(**values)
    crossings = [c for c in unit_circle_crossings(a, b) if np.isfinite(c["z"].real)]
    assert crossings
    for c in crossings:
        roots = np.roots(a + c["k"] * b)
        # a root on |z| = 1 to root-finding accuracy (simple roots: ~1e-12)
        assert np.min(np.abs(np.abs(roots) - 1.0)) < 1e-9


@pytest.mark.parametrize("values", [
    {"tau_e": 0.075, "delta_d": 0.3}, {"tau_e": 0.3}, {"tau_e": 0.075, "tau_th": 0.0},
])
def test_interval_ends_are_the_stability_boundary(values):
    a, b = family(**values)
    (lo, hi), = stable_intervals(a, b, -1.5, 1.5)
    rho = lambda k: np.abs(np.roots(a + k * b)).max()
    for end, inward in ((lo, +1), (hi, -1)):
        assert rho(end + inward * 1e-7) < 1.0 < rho(end - inward * 1e-7)
    # and a dense grid agrees to its step
    grid = np.linspace(-1.5, 1.5, 30001)
    stable = grid[radii_on_grid(a, b, grid) < 1]
    assert stable.min() == pytest.approx(lo, abs=1e-4)
    assert stable.max() == pytest.approx(hi, abs=1e-4)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(-2, 2), min_size=3, max_size=6),
       st.lists(st.floats(-2, 2), min_size=3, max_size=6))
def test_random_families_against_a_grid(a, b):
    n = min(len(a), len(b))
    a = np.array([1.0] + a[:n - 1])
    b = np.array([0.0] + b[:n - 1])
    intervals = stable_intervals(a, b, -3.0, 3.0)
    grid = np.linspace(-3, 3, 1201)
    radii = radii_on_grid(a, b, grid)
    for k, rho in zip(grid, radii):
        inside = any(lo < k < hi for lo, hi in intervals)
        if abs(rho - 1.0) > 1e-6:  # skip points on the boundary itself
            near_end = any(min(abs(k - lo), abs(k - hi)) < 1e-9 for lo, hi in intervals)
            assert inside == (rho < 1.0) or near_end


def test_non_affine_parameter_is_refused():
    base = p66.validate({})
    with pytest.raises(ParameterError, match="not affine"):
        affine_family(lambda t: p66.characteristic_polynomial({**base, "tau_e": t}), 0.1, 0.2)
