"""LST continuous-data design (Kuo & Singh 1974, ch. 2-3) against independent routes."""

import numpy as np
import pytest
from hypothesis import assume, given, settings, strategies as st

from redesign.analysis.canonical import phase_variable_form
from redesign.analysis.stability import region_conditions
from redesign.design.lqr import (inverse_lqr_certificate, lqr_gain, recover_gain,
                                 return_difference_minimum)
from redesign.design.placement import check_pole_set, place_phase_variable, pole_set_distance
from redesign.design.region import in_region
from redesign.errors import DimensionError, ParameterError
from redesign.models import lst

from conftest import LATERAL_A, LATERAL_B, feedback_poles_40, solved

A, B = lst.state_space(lst.validate({}))


def _eig40(A, B, G):
    """40-digit poles of A - BG (mpmath.eig), as complex."""
    return [complex(z) for z in feedback_poles_40(A, B, G)]


def test_model_is_eq_2_9_and_2_10():
    # printed to the digits of eq. 2-9 / 2-10
    assert A[1, 2] == pytest.approx(6e-3)
    assert A[2, 3] == pytest.approx(0.4762, abs=5e-5)
    assert A[3, 2] == -9700.0
    assert A[3, 3] == pytest.approx(-102.86, abs=5e-3)
    assert B.ravel().tolist() == [0.0, 0.0, 0.0, 9700.0]


def test_phase_variable_transformation_is_eq_2_18():
    T, A1, B1, coeffs = phase_variable_form(A, B)
    # T is diagonal for this model; eq. 2-18 prints it to 2-3 significant digits
    np.testing.assert_allclose(np.diag(T), [0.036, 0.036, 0.000216, 0.000103], rtol=3e-3)
    assert np.abs(T - np.diag(np.diag(T))).max() < 1e-10 * np.abs(T).max()
    # A1's last row: the exact -K_I/J_G = -4619.05, not the printed -4623.7 (erratum E3)
    assert A1[3, 2] == pytest.approx(-9700 / 2.1, rel=1e-12)
    assert A1[3, 3] == pytest.approx(-216 / 2.1, rel=1e-12)


@st.composite
def controllable_pairs(draw):
    n = draw(st.integers(2, 5))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    return rng.normal(size=(n, n)), rng.normal(size=(n, 1))


@settings(max_examples=60, deadline=None)
@given(controllable_pairs())
def test_phase_variable_form_properties(pair):
    A_, B_ = pair
    T, A1, B1, coeffs = phase_variable_form(A_, B_)
    n = A_.shape[0]
    np.testing.assert_allclose(T @ A_ @ np.linalg.inv(T), A1, atol=1e-7 * max(1, np.abs(A1).max()))
    np.testing.assert_allclose(T @ B_, B1, atol=1e-9 * np.abs(T).max())
    np.testing.assert_allclose(coeffs, np.poly(A_), atol=1e-9 * max(1, np.abs(coeffs).max()))
    assert A1[:-1, 1:].tolist() == np.eye(n - 1).tolist()


def test_uncontrollable_pair_is_refused():
    with pytest.raises(ParameterError, match="not controllable"):
        phase_variable_form(np.diag([1.0, 2.0]), np.array([[1.0], [0.0]]))
    with pytest.raises(DimensionError):
        phase_variable_form(np.eye(2), np.ones((2, 2)))


@settings(max_examples=40, deadline=None)
@given(st.floats(1e-2, 1e9), st.floats(1e-2, 1e6))
def test_lqr_k0_is_sqrt_q1(q1, q2):
    # Kalman's identity at w -> 0, where the double integrator dominates:
    # K0^2 |x1(jw)|^2 = q1 |x1(jw)|^2 (R = 1), so K0 = sqrt(q1) for every q2.
    G, _ = lqr_gain(A, B, np.diag([q1, q2, 1, 1]), 1.0)
    assert G[0, 0] == pytest.approx(np.sqrt(q1), rel=1e-7)


@pytest.mark.parametrize("Q, R, message", [
    (np.diag([1, 1, 1, -1.0]), 1.0, "positive semidefinite"),
    (np.eye(4), 0.0, "positive definite"),
    (np.eye(3), 1.0, "need A 4x4"),
])
def test_lqr_weights_are_checked(Q, R, message):
    with pytest.raises((ParameterError, DimensionError), match=message):
        lqr_gain(A, B, Q, R)


@settings(max_examples=12, deadline=None)
@given(st.lists(st.floats(-2, 8), min_size=2, max_size=2),
       st.lists(st.floats(-2, 6), min_size=2, max_size=2))
def test_inverse_lqr_certifies_every_lqr_design(log_q12, log_q34):
    # Every LQR gain with Q > 0 must be certified; the certificate must solve the Riccati
    # equation with a stabilising P, and a fresh LQR solve with it must give G back to
    # RECOVERY_TOL (that solve is ill-conditioned for nearly singular Q: see redesign.kinds.inverse_lqr).
    from redesign.design.lqr import riccati_certificate_check
    from redesign.kinds.inverse_lqr import RECOVERY_TOL, RESIDUAL_TOL

    Q = np.diag(10.0 ** np.array(log_q12 + log_q34))
    G, _ = lqr_gain(A, B, Q, 1.0)
    cert = inverse_lqr_certificate(A, B, G)
    assert cert["feasible"] and cert["margin"] > 0
    assert np.linalg.eigvalsh(cert["Q_normalised"]).min() > -1e-9
    residual, max_re = riccati_certificate_check(cert)
    assert residual <= RESIDUAL_TOL and max_re < 0
    Gr = recover_gain(cert)
    assert np.linalg.norm(Gr - G) / np.linalg.norm(G) < RECOVERY_TOL


@settings(max_examples=10, deadline=None)
@given(st.floats(-2, 8), st.floats(-2, 6))
def test_table_2_1_family_recovers_to_1e6(log_q1, log_q2):
    # the Table 2-1 family (q3 = q4 = 1): margins >= 3e-6, errors <= 1e-7 observed
    G, _ = lqr_gain(A, B, np.diag([10 ** log_q1, 10 ** log_q2, 1.0, 1.0]), 1.0)
    Gr = recover_gain(inverse_lqr_certificate(A, B, G))
    assert np.linalg.norm(Gr - G) / np.linalg.norm(G) < 1e-6


@settings(max_examples=12, deadline=None)
@given(st.floats(1.0, 5.0), st.floats(1.0, 4.5))
def test_no_stabilising_k0_k1_law_is_optimal(log_k0, log_k1):
    # With K2 = K3 = 0 every stabilising law violates K0 >= 102.86 K1 (Routh), and
    # the SDP and Kalman's test must both say "not optimal".
    G = np.array([[10 ** log_k0, 10 ** log_k1, 0.0, 0.0]])
    assume(np.linalg.eigvals(A - B @ G).real.max() < 0)
    assert G[0, 0] < 102.86 * G[0, 1]
    assert not inverse_lqr_certificate(A, B, G)["feasible"]
    assert return_difference_minimum(A, B, G)[0] < 1.0


def test_unstable_gain_has_a_structural_reason():
    with pytest.raises(ParameterError, match="not asymptotically stable"):
        inverse_lqr_certificate(A, B, np.array([[1e5, 10.0, 0.0, 0.0]]))


def test_return_difference_witness_is_a_true_point():
    G = lst.control_law("A")[0]
    value, omega = return_difference_minimum(A, B, G)
    direct = abs(1 + (G @ np.linalg.solve(1j * omega * np.eye(4) - A, B))[0, 0])
    assert direct == pytest.approx(value, rel=1e-10)
    assert value < 1.0


@st.composite
def lhp_pole_sets(draw):
    pairs = draw(st.integers(0, 2))
    poles = []
    for _ in range(pairs):
        re, im = -draw(st.floats(0.5, 300)), draw(st.floats(0.1, 100))
        poles += [complex(re, im), complex(re, -im)]
    poles += [-draw(st.floats(0.5, 800)) for _ in range(4 - 2 * pairs)]
    return poles


@settings(max_examples=60, deadline=None)
@given(lhp_pole_sets())
def test_placement_puts_the_poles_there(poles):
    import control

    G, H, T = place_phase_variable(A, B, poles)
    np.testing.assert_allclose(H @ T, G)
    achieved = np.linalg.eigvals(A - B @ G)
    target = np.array(poles, complex)
    # separated roots (gaps > 1 % of the largest pole): relative accuracy far below 1e-6;
    # near-coincident draws are ill-conditioned by nature and only checked by control.place
    scale = max(1.0, np.abs(target).max())
    gaps = np.abs(target[:, None] - target[None, :]) + np.eye(4) * 1e9
    if gaps.min() > 1e-2 * scale:
        assert pole_set_distance(achieved, target) < 1e-6
        # control.place (scipy's YT algorithm) loses digits as poles approach each other;
        # at >= 1 % separation the two routes agree to 1e-4 (seen: 1e-6 at the worst draw)
        Gp = np.atleast_2d(control.place(A, B, poles))
        assert np.linalg.norm(Gp - G) / np.linalg.norm(G) < 1e-4


@pytest.mark.parametrize("poles, message", [
    ([-1, -2, -3 + 1j, -3 + 2j], "no conjugate"),
    ([-1, -2, -3], "need 4 poles"),
])
def test_bad_pole_sets(poles, message):
    with pytest.raises((ParameterError, DimensionError), match=message):
        check_pole_set(poles, 4)


@settings(max_examples=200, deadline=None)
@given(lhp_pole_sets(), st.floats(0.0, 5.0), st.floats(0.0, 0.95), st.floats(10.0, 900.0))
def test_region_conditions_agree_with_eigenvalues(poles, alpha, zeta, radius):
    poles = np.array(poles, complex)
    margin = min(np.abs(poles.real + alpha).min(), np.abs(np.abs(poles) - radius).min(),
                 np.abs(-poles.real - zeta * np.abs(poles)).min())
    assume(margin >= 1e-3 and alpha < radius)  # else too close to the boundary to decide
    values, names = region_conditions(list(np.real(np.poly(poles))), alpha, zeta, radius)
    assert len(values) == len(names)
    assert all(v > 0 for v in values) == bool(in_region(poles, alpha, zeta, radius).all())


def test_h_and_g_maps_are_inverse():
    from redesign.analysis.canonical import phase_variable_gain, physical_gain

    T, *_ = phase_variable_form(A, B)
    G = lst.control_law("B")[0]
    H = phase_variable_gain(G, T)
    np.testing.assert_allclose(physical_gain(H, T), G, rtol=1e-12)
    # eq. 2-19: K0 = 0.036 H0 with the printed (rounded) factor
    assert G[0, 0] / H[0, 0] == pytest.approx(0.036, rel=3e-3)


def test_multi_input_placement_goes_through_control_place():
    from redesign.design.placement import place_poles

    rng = np.random.default_rng(3)
    A2, B2 = rng.normal(size=(4, 4)), rng.normal(size=(4, 2))
    target = [-1.0, -2.0, -3.0 + 1.0j, -3.0 - 1.0j]
    G, H = place_poles(A2, B2, target)
    assert H is None and G.shape == (2, 4)
    assert pole_set_distance(np.linalg.eigvals(A2 - B2 @ G), target) < 1e-8
    G1, H1 = place_poles(A, B, target)
    assert H1 is not None and pole_set_distance(np.linalg.eigvals(A - B @ G1), target) < 1e-8


# ---- minimum-norm region placement ----------------------------------------------------------

LST_REGION = (1.0, 0.7, 600.0)


@pytest.fixture(scope="module")
def lst_min_norm():
    """The LMI gain and the minimum-norm search's answer of the named problem
    lst-region-placement (this plant in LST_REGION), from its solve in this session."""
    from redesign.kinds.common import plant

    problem, result = solved("lst-region-placement")
    Ap, Bp = plant(problem)
    assert np.array_equal(Ap, A) and np.array_equal(Bp, B)
    assert problem.design["region"] == dict(zip(("alpha", "zeta", "radius"), LST_REGION))
    objective = result.objective
    best = {"G": np.atleast_2d(result.gains["G"]), "norm": objective["value"],
            "infimum": objective["limit"], "margin": objective["margin"],
            "structure": objective["structure"]}
    return np.atleast_2d(result.certificate["lmi_G"]), best


def test_lst_lmi_gain_has_its_40_digit_poles_inside_the_region():
    """Clarabel ends the LMIs inaccurate, with poles about 2e-4 from Re s = -1: the
    gain is accepted only strictly inside (mpmath.eig, 40 digits, not the module's
    polyroots route), whichever side of the boundary this CPU's rounding puts them."""
    from redesign.design.placement import LMI_MARGINS, region_placement

    sol = region_placement(A, B, *LST_REGION)
    assert in_region(_eig40(A, B, sol["G"]), *LST_REGION, tol=0.0).all()
    assert sol["margin"] in LMI_MARGINS


def _lmi_ladder(monkeypatch, outside_up_to, infeasible_from=None):
    """region_placement with its LMI solve replaced: below ``outside_up_to`` (a
    contracted alpha) it returns a gain with poles at -0.5 (outside Re s <= -1),
    from ``infeasible_from`` on it reports the LMIs infeasible. Returns the alphas
    the ladder asked for."""
    import control

    from redesign.design import placement
    from redesign.design.lqr import gramian_coordinates
    from redesign.errors import InfeasibleDesignError

    real, asked = placement._region_lmi, []
    outside = np.atleast_2d(control.acker(A, B, [-0.5] * 4))

    def fake(As, Bs, alpha, zeta, radius):
        asked.append(alpha)
        if infeasible_from is not None and alpha >= infeasible_from:
            raise InfeasibleDesignError("no gain")
        Gs, status = real(As, Bs, alpha, zeta, radius)
        if alpha < outside_up_to:
            L, sigma = gramian_coordinates(
                A, B, placement.reference_gain(A, B, *LST_REGION))
            Gs = outside @ L / sigma   # so that sigma Gs L^-1 is the outside gain
        return Gs, status

    monkeypatch.setattr(placement, "_region_lmi", fake)
    return asked


def test_lmi_ladder_contracts_the_region_until_the_poles_are_inside(monkeypatch):
    from redesign.design.placement import region_placement

    asked = _lmi_ladder(monkeypatch, outside_up_to=1.005)   # margins 0 and 1e-3 fail
    sol = region_placement(A, B, *LST_REGION)
    assert asked == [1.0, 1.001, 1.01]
    assert sol["margin"] == 1e-2
    assert -np.linalg.eigvals(A - B @ sol["G"]).real.max() > 1.0


def test_lmi_ladder_says_infeasible_only_for_the_region_itself(monkeypatch):
    from redesign.design.placement import region_placement
    from redesign.errors import InfeasibleDesignError, SolverError

    asked = _lmi_ladder(monkeypatch, outside_up_to=0.0, infeasible_from=1.0)
    with pytest.raises(InfeasibleDesignError):
        region_placement(A, B, *LST_REGION)
    assert asked == [1.0]
    # feasible at margin 0 with a gain outside, infeasible once contracted: no
    # gain is trustworthy, and that is a solver failure, not a proof
    monkeypatch.undo()
    asked = _lmi_ladder(monkeypatch, outside_up_to=2.0, infeasible_from=1.0005)
    with pytest.raises(SolverError, match="strictly inside"):
        region_placement(A, B, *LST_REGION)
    assert asked == [1.0, 1.001]


def test_lmi_gain_of_a_plant_where_the_bound_stalls_is_inside_the_region():
    """Whichever LMI problem this CPU's Clarabel finishes, the gain is inside (mpmath.eig)."""
    from redesign.design.placement import region_placement

    region = (0.5, 0.6, 40.0)
    sol = region_placement(LATERAL_A, LATERAL_B, *region)
    assert sol["problem"] in ("smallest gain bound", "feasibility")
    assert in_region(_eig40(LATERAL_A, LATERAL_B, sol["G"]), *region, tol=0.0).all()


def test_lmi_falls_back_to_feasibility_when_the_gain_bound_stalls(monkeypatch):
    from redesign.design import placement
    from redesign.errors import InfeasibleDesignError, SolverError

    real = placement._region_lmi

    def stalls(As, Bs, alpha, zeta, radius, bound_gain=True):
        if bound_gain:
            raise SolverError("Clarabel: InsufficientProgress")
        return real(As, Bs, alpha, zeta, radius, bound_gain=False)

    monkeypatch.setattr(placement, "_region_lmi", stalls)
    sol = placement.region_placement(A, B, *LST_REGION)
    assert sol["problem"] == "feasibility" and sol["margin"] == 0.0
    # a central point of the LMI set: inside with room, not on the boundary
    poles = _eig40(A, B, sol["G"])
    assert in_region(poles, *LST_REGION, tol=0.0).all()
    assert max(z.real for z in poles) < -1.5

    def stalls_then_capped(As, Bs, alpha, zeta, radius, bound_gain=True):
        if bound_gain:
            raise SolverError("Clarabel: InsufficientProgress")
        raise InfeasibleDesignError("no gain")

    monkeypatch.setattr(placement, "_region_lmi", stalls_then_capped)
    # infeasible with X capped is no proof that the region is unreachable
    with pytest.raises(SolverError, match="no feasible point with X <="):
        placement.region_placement(A, B, *LST_REGION)


def test_lst_minimum_norm_is_the_fourfold_corner(lst_min_norm):
    """The infimum puts all four poles at s = -alpha: control.acker there gives it (1e-9)."""
    import control

    G_lmi, best = lst_min_norm
    corner = np.atleast_2d(control.acker(A, B, [-1.0] * 4))
    assert best["infimum"] == pytest.approx(np.linalg.norm(corner), rel=1e-9)
    # a hundred times below the LMI surrogate's gain
    assert best["norm"] < np.linalg.norm(G_lmi) / 100
    # the margin costs what moving the corner to -alpha' costs, nothing more (1e-9)
    alpha = 1.0 + best["margin"]
    shifted = np.atleast_2d(control.acker(A, B, [-alpha] * 4))
    assert best["norm"] == pytest.approx(np.linalg.norm(shifted), rel=1e-9)
    assert best["structure"] == f"4 poles at {-alpha:.6g} on Re s = -alpha"


def test_lst_minimum_norm_gain_keeps_its_poles_in_the_region(lst_min_norm):
    """mpmath.eig of A - BG (not the kind's polyroots route), 40 digits: strictly inside."""
    import control

    _, best = lst_min_norm
    assert in_region(_eig40(A, B, best["G"]), *LST_REGION, tol=0.0).all()
    # ... while the infimum's gain, rounded to float64, does not: the margin is needed
    corner = np.atleast_2d(control.acker(A, B, [-1.0] * 4))
    assert not in_region(_eig40(A, B, corner), *LST_REGION, tol=0.0).all()


@settings(max_examples=8, deadline=None)
@given(controllable_pairs(), st.integers(0, 2 ** 31 - 1))
def test_no_pole_set_in_the_region_beats_the_minimum_norm(pair, seed):
    """Ackermann's gain at 100 random pole sets in the region is never smaller.

    The sets come from their own generator (not the module's sampler); the
    margin's contraction makes the design up to ``margin`` relative dearer
    than the region's infimum, hence the comparison with ``infimum``.
    """
    import control

    from redesign.design.min_norm_placement import min_norm_region_gain
    from redesign.design.placement import region_placement
    from redesign.errors import SolverError

    Ap, Bp = pair
    n = Ap.shape[0]
    region = (0.5, 0.5, 20.0)
    try:
        G_lmi = region_placement(Ap, Bp, *region)["G"]
    except SolverError:
        assume(False)
    best = min_norm_region_gain(Ap, Bp, *region, G_lmi, random_starts=2, samples=200)
    assert not best["verification"]["refuted"]
    rng = np.random.default_rng(seed)
    for _ in range(100):
        k = int(rng.integers(0, n // 2 + 1))
        r = rng.uniform(0.5, 20.0, n)
        phase = rng.uniform(0, np.arccos(0.5), n)
        z = -r * np.exp(1j * phase)
        z = np.minimum(z.real, -0.5) + 1j * z.imag
        poles = [*z[:k], *np.conj(z[:k]), *z.real[2 * k:]]
        assume(in_region(poles, *region).all())
        G = np.atleast_2d(control.acker(Ap, Bp, poles))
        assert np.linalg.norm(G) >= best["infimum"] * (1 - 1e-6)


def test_minimum_norm_pole_on_the_boundary_is_moved_strictly_inside():
    """10/(s(s+1)(s+5)) as a transfer function, region Re s <= -0.5, damping >= 0.5,
    |s| <= 20: the minimum-norm gain puts a double pole exactly on Re s = -0.5. The
    margin ladder must judge "inside" strictly (the region conditions on the 40-digit
    coefficients, > 0): judged by float64 poles with tol 0, a pole on the boundary
    passed, and the kind's own Lienard-Chipart check then failed the result. Now the
    exported gain's poles are inside by the first margin (1e-6) and its norm is within
    1e-5 of the infimum."""
    import control

    import redesign

    result = redesign.solve(redesign.Problem(
        kind="region-placement", plant=control.tf([10.0], [1, 6, 5, 0]),
        design={"region": {"alpha": 0.5, "zeta": 0.5, "radius": 20.0}}))
    assert result.status == "optimal", result.message
    assert result.objective["margin"] == 1e-6
    poles = np.array(result.closed_loop["poles"], complex)
    assert poles.real.max() < -0.5
    assert result.objective["value"] == pytest.approx(result.objective["limit"], rel=1e-5)


@settings(max_examples=100, deadline=None)
@given(st.floats(0.0, 5.0), st.floats(0.0, 0.95), st.floats(10.0, 900.0),
       st.floats(1e-6, 0.1), lhp_pole_sets())
def test_contracted_region_lies_inside_the_region(alpha, zeta, radius, margin, poles):
    """The design region of a margin is a subset of the region: every bound moves
    inwards (alpha up, zeta up, radius down), and poles in the contracted region are in
    the original one."""
    from redesign.design.region import contracted_region

    a, z, r = contracted_region(alpha, zeta, radius, margin)
    assert a > alpha and z > zeta and r < radius
    poles = np.array(poles, complex)
    inside = in_region(poles, a, z, r, tol=0.0)
    assert in_region(poles[inside], alpha, zeta, radius, tol=0.0).all()
