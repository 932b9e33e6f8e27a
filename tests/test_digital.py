"""Digital redesign (Kuo & Singh 1974, ch. 4-5) against independent routes."""

import numpy as np
import pytest
from hypothesis import assume, given, settings, strategies as st

from redesign.analysis.sampling import zoh
from redesign.design.digital import (admissible_ratios, digital_closed_loop,
                                     gains_for_weightings, redesign_matrices, spectral_radii,
                                     stability_limits, weighted_gains,
                                     weighting_line)
from redesign.design.weighting import (characteristic_map, exact_min_radius_weighting,
                                       radii_for_weightings, sample_weightings)
from redesign.errors import ParameterError
from redesign.models import lst

A, B = lst.state_space(lst.validate({}))
LAWS = {k: lst.control_law(k) for k in "ABC"}
#: weightings with at least one entry of size 0.1
weightings = st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(
    lambda h: np.abs(h).max() > 0.1)


def gains_or_none(law, T, H):
    """(mats, G_W, E_W) of a redesign, or None where H theta is singular."""
    G0, E0, _ = LAWS[law]
    mats = redesign_matrices(A, B, G0, T)
    try:
        G_W, E_W = weighted_gains(mats, np.array([H]), E0)
    except ParameterError:
        return None
    return mats, G_W, E_W


def test_zoh_against_quadrature():
    from scipy.integrate import quad_vec
    from scipy.linalg import expm

    T = 0.1
    phi, theta = zoh(A, B, T)
    np.testing.assert_allclose(phi, expm(A * T), rtol=1e-12, atol=1e-14)
    integral = quad_vec(lambda s: expm(A * s) @ B, 0.0, T, epsabs=1e-14, epsrel=1e-12)[0]
    np.testing.assert_allclose(theta, integral, rtol=1e-9, atol=1e-12)
    with pytest.raises(ParameterError, match="> 0"):
        zoh(A, B, 0.0)


@settings(max_examples=40, deadline=None)
@given(st.sampled_from("ABC"), st.floats(1e-3, 2.0))
def test_d_by_two_routes(law, T):
    # e^{AT} - e^{(A-BG0)T} against the cancellation-free Van Loan integral
    # (the subtraction loses ~eps ||phi|| / ||D|| to cancellation, far below 1e-9 here)
    G0 = LAWS[law][0]
    mats = redesign_matrices(A, B, G0, T)
    D_sub = mats["phi"] - mats["phi_c"]
    assert np.abs(D_sub - mats["D"]).max() <= 1e-9 * np.abs(mats["D"]).max()


@settings(max_examples=40, deadline=None)
@given(st.sampled_from("ABC"), st.floats(1e-3, 1.0), weightings)
def test_e_w_equals_g_w11(law, T, H):
    # derivation in redesign.design.digital: A e1 = 0 and E0 = K0 give E_W = G_W e1
    solved = gains_or_none(law, T, H)
    assume(solved is not None)
    _, G_W, E_W = solved
    assert E_W[0, 0] == pytest.approx(G_W[0, 0], rel=1e-9, abs=1e-9)


@settings(max_examples=40, deadline=None)
@given(st.sampled_from("ABC"), st.floats(1e-2, 1.0), weightings)
def test_matching_condition_holds(law, T, H):
    # H (phi - theta G_W) = H e^{(A - BG0)T}: the weighted states match at t = T
    solved = gains_or_none(law, T, H)
    assume(solved is not None)
    mats, G_W, _ = solved
    H = np.array([H])
    M, _ = digital_closed_loop(mats, G_W)
    lhs, rhs = H @ M, H @ mats["phi_c"]
    assert np.abs(lhs - rhs).max() <= 1e-8 * max(1.0, np.abs(rhs).max())


@settings(max_examples=30, deadline=None)
@given(st.sampled_from("ABC"), st.floats(1e-2, 2.0), weightings)
def test_characteristic_map_is_the_polynomial(law, T, H):
    # (H theta) |zI - M(H)| = L H, checked against numpy's poly of the matrix
    mats = redesign_matrices(A, B, LAWS[law][0], T)
    L = characteristic_map(mats)
    H = np.array(H)
    G = gains_for_weightings(mats, H[None, :])[0]
    assume(np.all(np.isfinite(G)) and abs(H @ mats["theta"][:, 0]) >= 1e-6)
    poly = np.real(np.poly(mats["phi"] - mats["theta"] @ G[None, :])) * (H @ mats["theta"][:, 0])
    np.testing.assert_allclose(L @ H, poly, atol=1e-9 * np.abs(poly).max())


def test_singular_weighting_is_refused():
    mats = redesign_matrices(A, B, LAWS["A"][0], 0.1)
    th = mats["theta"][:, 0]
    H = np.array([[th[1], -th[0], 0.0, 0.0]])  # H theta = 0
    with pytest.raises(ParameterError, match="singular"):
        weighted_gains(mats, H, 5758.0)


def test_stability_limits_bracket_the_change():
    G0 = LAWS["A"][0]
    H = np.array([[1.0, 0.0, 0.0, 0.0]])
    (lim,) = stability_limits(A, B, G0, H, (1e-3, 1.0))
    assert lim["direction"] == "loses stability"
    for T, stable in ((lim["T"] * (1 - 1e-6), True), (lim["T"] * (1 + 1e-6), False)):
        mats = redesign_matrices(A, B, G0, T)
        rho = spectral_radii(mats, gains_for_weightings(mats, H))[0]
        assert (rho < 1.0) == stable


def test_chapter_5_example_end_points_and_ratios():
    A2 = np.array([[0.0, 1.0], [0.0, 0.0]])
    B2 = np.array([[0.0], [1.0]])
    mats = redesign_matrices(A2, B2, np.array([[2.0, 3.0]]), 1.0)
    # D by hand: e^{(A-BG0)} for poles -1, -2
    e1, e2 = np.exp(-1.0), np.exp(-2.0)
    phi_c = np.array([[2 * e1 - e2, e1 - e2], [-2 * e1 + 2 * e2, -e1 + 2 * e2]])
    np.testing.assert_allclose(mats["D"], np.array([[1, 1], [0, 1]]) - phi_c, atol=1e-13)
    a, b, c = weighting_line(mats)
    res = admissible_ratios(mats)
    ends = sorted(res["boundaries"], key=lambda e: e["G"][0])
    # one end on F(1) = G1 = 0, the other on F(-1) = 4 - 2 G2 = 0 (eq. 5-21, 5-22)
    assert ends[0]["G"][0] == pytest.approx(0.0, abs=1e-9)
    assert ends[1]["G"][1] == pytest.approx(2.0, abs=1e-9)
    for e in ends:
        assert abs(a * e["G"][0] + b * e["G"][1] + c) < 1e-12
    # the singular ratio -2 (H theta = 0) lies in the excluded band
    lo, hi = sorted(e["h1_over_h2"] for e in ends)
    assert lo < -2.0 < hi


@pytest.mark.parametrize("law, T", [("A", 0.1), ("B", 0.25), ("C", 1.0)])
def test_closed_form_infimum_is_a_lower_bound_and_attained(law, T):
    mats = redesign_matrices(A, B, LAWS[law][0], T)
    L = characteristic_map(mats)
    ex = exact_min_radius_weighting(L)
    Hs, rho = sample_weightings(L, 5000)
    assert np.nanmin(rho) >= ex["radius"] - 1e-12
    # the returned H attains it: its polynomial is the multiple-root one
    achieved = radii_for_weightings(L, ex["H"])[0]
    # a quadruple root computed in double precision splits by about eps^(1/4) = 1.2e-4
    # (absolute, monic coefficients of order one) plus the conditioning of H: 5e-3 rel
    assert abs(achieved - ex["radius"]) <= 5e-3 * ex["radius"] + 2.2e-16 ** 0.25


def test_optimal_h_exported_gains_reproduce_the_objective_in_40_digits():
    """Law A, T = 0.1 s: rebuild phi - theta G_W from the TOML export alone in 40 digits.

    The ZOH by mpmath.expm and the radius by mpmath.eig (not the polynomial
    roots the kind uses) must give objective.value to 1e-6 relative. Every
    number is the float64 a program reads, T too: the decimal 0.1 differs from
    float 0.1 by 5.5e-18, enough to move this quadruple root by 2e-5. The
    exported radius lies above the exact coalescence limit by no more than the
    float64 resolution of a quadruple root (10 eps^(1/4) = 1.2e-3 relative).
    """
    import tomllib

    import mpmath

    import redesign

    result = redesign.solve("lst-optimal-h-weighting",
                            overrides={"design.law": "A", "design.T": 0.1})
    data = tomllib.loads(redesign.export_text(result, "toml"))
    G_W = data["gains"]["G_W"]
    with mpmath.workdps(40):
        M = mpmath.zeros(5, 5)
        for i in range(4):
            for j in range(4):
                M[i, j] = mpmath.mpf(A[i, j]) * mpmath.mpf(data["closed_loop"]["T"])
            M[i, 4] = mpmath.mpf(B[i, 0]) * mpmath.mpf(data["closed_loop"]["T"])
        E = mpmath.expm(M)
        F = mpmath.matrix(4, 4)
        for i in range(4):
            for j in range(4):
                F[i, j] = E[i, j] - E[i, 4] * mpmath.mpf(G_W[j])
        rho = float(max(abs(z) for z in mpmath.eig(F, left=False, right=False)))
    objective = data["objective"]
    assert rho == pytest.approx(objective["value"], rel=1e-6)
    assert data["closed_loop"]["spectral_radius"] == objective["value"]
    assert objective["structure"] == "real root at z = +r x4"
    assert objective["limit"] <= objective["value"] <= objective["limit"] * (1 + 1.2e-3)
    # without the gain limit the optimum is the closed-form infimum (Blondel et al. 2012)
    row = result.tables["schedule"]["rows"][0]
    infimum = row[result.tables["schedule"]["columns"].index("infimum_rho")]
    assert objective["limit"] == pytest.approx(infimum, rel=1e-9)


def test_optimal_h_row_status_follows_its_checks(monkeypatch):
    """A row whose check fails is not 'optimal', and neither is the result."""
    import redesign
    from redesign.kinds import optimal_h as digital_kinds

    real = digital_kinds.check

    def strict(name, passed, value=None, detail=""):
        return real(name, passed and "gain limit" not in name, value, detail)

    monkeypatch.setattr(digital_kinds, "check", strict)
    result = redesign.solve("lst-optimal-h-weighting",
                            overrides={"design.law": "A", "design.T": [0.1, 0.2]})
    statuses = [r[2] for r in result.tables["schedule"]["rows"]]
    assert all(s.startswith("failed: law A") and "gain limit" in s for s in statuses)
    assert result.status == "failed"


def test_optimal_h_schedule_rows_recommend_a_rounding():
    """Each schedule row's recommended rounding of G_W, recomputed here from phi, theta.

    The radius of the rounded G_W by numpy eigenvalues of phi - theta G (float64,
    as the sensitivity table uses: 1e-6 relative covers a quadruple root's
    eigenvalue error at these radii) is the row's rho_recommended, within 1 % of
    rho; one digit fewer is not. Law C, T = 0.1 and 0.25: simple leading roots.
    """
    import redesign
    from redesign.design.digital import redesign_matrices

    result = redesign.solve("lst-optimal-h-weighting",
                            overrides={"design.law": "C", "design.T": [0.1, 0.25]})
    tab = result.tables["schedule"]
    rows = [dict(zip(tab["columns"], r)) for r in tab["rows"]]
    G0 = lst.control_law("C")[0]
    for row in rows:
        digits = row["recommended_digits"]
        assert digits is not None and row["status"] == "optimal"
        mats = redesign_matrices(A, B, G0, row["T"])
        G = np.array([row[f"G_W{j}"] for j in range(1, 5)])

        def radius(d):
            rounded = np.array([float(f"{v:.{d}g}") for v in G])
            return max(abs(np.linalg.eigvals(mats["phi"] - mats["theta"] @ rounded[None, :])))

        assert radius(digits) == pytest.approx(row["rho_recommended"], rel=1e-6)
        assert row["rho_recommended"] <= 1.01 * row["rho"]
        if digits > 3:
            assert radius(digits - 1) > 1.01 * row["rho"]


def test_optimal_h_schedule_rows_in_parallel_are_the_serial_rows(monkeypatch):
    """The schedule's rows solved in two worker processes (``REDESIGN_JOBS=2``, the
    split threshold lowered to two rows) are the serial rows, bitwise and in order."""
    import redesign
    from redesign import parallel

    overrides = {"design.law": "C", "design.T": [0.25, 0.1], "design.samples": 500}
    monkeypatch.setenv(parallel.JOBS_ENV, "1")
    serial = redesign.solve("lst-optimal-h-weighting", overrides=overrides)
    monkeypatch.setenv(parallel.JOBS_ENV, "2")
    monkeypatch.setattr(parallel, "MIN_PARTS", 2)
    assert parallel.solve_jobs(2) == 2
    parallel_result = redesign.solve("lst-optimal-h-weighting", overrides=overrides)
    assert parallel_result.tables["schedule"] == serial.tables["schedule"]
    assert [r[1] for r in serial.tables["schedule"]["rows"]] == [0.25, 0.1]
    assert parallel_result.verification == serial.verification


def test_solve_jobs_stay_serial_where_a_pool_would_oversubscribe(monkeypatch):
    """One process outside the main thread (Dask tasks, sweep batches) and below the
    split threshold; $REDESIGN_JOBS caps it, and pool workers set it to 1."""
    import threading

    from redesign import parallel

    monkeypatch.setenv(parallel.JOBS_ENV, "3")
    assert parallel.solve_jobs(parallel.MIN_PARTS) == 3
    assert parallel.solve_jobs(parallel.MIN_PARTS - 1) == 1
    seen = []
    thread = threading.Thread(target=lambda: seen.append(parallel.solve_jobs(100)))
    thread.start()
    thread.join()
    assert seen == [1]
    workers = list(parallel.pool_map(_jobs_in_a_worker, [()], 1))
    assert workers == ["1"]


def _jobs_in_a_worker():
    import os

    from redesign import parallel

    return os.environ.get(parallel.JOBS_ENV)


def test_optimal_h_without_a_resolved_hyperplane_reports_no_infimum():
    """At T = 0.02 s the aircraft's aileron loop has a characteristic map whose
    smallest singular value (1.7e-16 of the largest, column-scaled) float64 cannot
    resolve: the closed-form infimum is skipped (None) instead of raising, the search
    scores its candidates by the loop's eigenvalues (radii from the map were 0.015
    too small where Nelder-Mead led, and the row failed at 0.9895 against a sampled
    0.9885), and the reported radius is the radius of the exported G_W by
    python-control's c2d, below the best sampled and the seed weightings' radii."""
    import control

    import redesign

    A = [[-0.254, 0, -1, 0.182], [-15.969, -8.395, 2.19, 0], [4.549, -0.349, -0.76, 0],
         [0, 1, 0, 0]]
    B = [[0], [23.09], [-0.05], [0]]
    plant = control.ss(A, B, np.eye(4), np.zeros((4, 1)))
    K = control.lqr(plant, np.diag([10, 1, 1, 10]), np.eye(1))[0]
    result = redesign.solve(redesign.Problem(kind="optimal-h", plant=plant, design={
        "G0": K.ravel().tolist(), "T": 0.02, "samples": 500}))
    row = dict(zip(result.tables["schedule"]["columns"], result.tables["schedule"]["rows"][0]))
    assert row["infimum_rho"] is None
    assert not any("closed-form infimum" in c["name"] for c in result.verification)
    sampled = control.c2d(control.ss(A, B, np.eye(4), 0), 0.02)
    G_W = np.atleast_2d(redesign.gain(result, "G_W"))
    rho = np.abs(np.linalg.eigvals(sampled.A - sampled.B @ G_W)).max()
    assert rho == pytest.approx(result.objective["value"], rel=1e-9)
    assert result.status == "optimal", result.message
    seeds = [row[k] for k in row if k.startswith("rho_H_")]
    assert rho < row["sample_best"] and rho < min(seeds)


@pytest.mark.parametrize("n", [2, 3, 4])
def test_closed_form_weighting_takes_every_root_at_minus_g(n):
    """The hyperplane c_1 = n of monic degree-n polynomials (the roots sum to -n): the
    least root radius is 1, attained only by (z + 1)^n, all n roots at -g (the k = n
    candidate of Blondel et al.). L spans that hyperplane's directions (its left null
    vector is w = [n, -1, 0, ...]); the closed form must return radius 1 with k = n."""
    from scipy.linalg import null_space

    w = np.zeros(n + 1)
    w[0], w[1] = n, -1.0  # w' c = 0 with c = [1, c_1, ...]: c_1 = n
    L = null_space(w[None, :])
    ex = exact_min_radius_weighting(L)
    assert ex["k"] == n
    assert ex["radius"] == pytest.approx(1.0, rel=1e-12)
    np.testing.assert_allclose(ex["polynomial"], np.poly(-np.ones(n)), atol=1e-12)
    # another route: random monic polynomials in the hyperplane never do better
    rng = np.random.default_rng(0)
    samples = np.column_stack([np.ones(2000), np.full(2000, float(n)),
                               rng.normal(size=(2000, n - 1)) * 2])
    radii = [np.abs(np.roots(c)).max() for c in samples]
    assert min(radii) >= 1.0 - 1e-12
