"""Exact pole placement judged in 40 digits: scale-free errors, stability kept, the gain
limit, and ill-conditioned loops whose gain is exact (new-user cases of issue 30)."""

import numpy as np
import pytest

import redesign
from redesign.design.placement import placement_errors, pole_set_distance

from conftest import feedback_poles_40

SERVO = (np.array([[0, 1, 0], [0, -0.5, 2.0], [0, -4.0, -20.0]]), np.array([[0], [0], [10.0]]))


def _solve(A, B, poles):
    import control

    problem = redesign.problem("pole-placement", control.ss(A, B, np.eye(len(A)), 0),
                               {"poles": [[p, 0.0] for p in poles]})
    return redesign.solve(problem)


def test_poles_near_the_origin_are_not_verified_by_an_absolute_error():
    """Targets -1e-300 .. -3e-300 cannot be resolved by a float64 gain (its rounding moves
    the triple cluster near 0 by ~(1e-16)^(1/3)): the exported gain has a right-half-plane
    pole, and the result says so instead of 'optimal'."""
    result = _solve(*SERVO, [-1e-300, -2e-300, -3e-300])
    assert result.status == "failed"
    assert "the closed loop is stable, as the target poles are" in result.message
    poles = feedback_poles_40(*SERVO, redesign.gain(result))
    assert max(float(z.real) for z in poles) > 0  # the reason, by another route


def test_gains_beyond_the_limit_are_not_optimal():
    result = _solve(*SERVO, [-1e9, -5e8, -2e8])
    assert result.status == "failed"
    assert "gain within the 1e+12 limit" in result.message


def test_an_exact_gain_of_an_ill_conditioned_loop_is_verified():
    """Twelve integrators with poles -1 .. -12: the gain is the integer coefficients of
    prod (s + k), exact in float64; float64 eigenvalues of the companion closed loop are
    off by ~1e-3, but its 40-digit poles (mpmath.eig here) are the targets to 1e-30."""
    n = 12
    A, B = np.diag(np.ones(n - 1), 1), np.eye(n)[:, -1:]
    result = _solve(A, B, -np.arange(1.0, n + 1))
    assert result.status == "optimal", result.message
    G = redesign.gain(result)
    np.testing.assert_array_equal(G.ravel()[::-1], np.poly(-np.arange(1.0, n + 1))[1:])
    poles = sorted(float(z.real) for z in feedback_poles_40(A, B, G))
    np.testing.assert_allclose(poles, -np.arange(n, 0.0, -1), rtol=0, atol=1e-30)


def test_placement_errors_do_not_depend_on_the_time_unit():
    """The same loop in seconds and in microseconds (A, G scaled by 1e6, poles too): the
    same scaled coefficient error and relative pole error, to rounding."""
    A, B = SERVO
    poles = np.array([-1.0, -2.0, -3.0])
    G = redesign.gain(_solve(A, B, poles))
    base = placement_errors(A, B, G, poles)
    fast = placement_errors(A * 1e6, B, G * 1e6, poles * 1e6)
    assert fast[1] == pytest.approx(base[1], rel=1e-3, abs=1e-15)
    assert fast[2] == pytest.approx(base[2], rel=1e-3, abs=1e-15)
    np.testing.assert_allclose(fast[0], base[0] * 1e6, rtol=1e-12)


def test_pole_distance_near_the_origin_is_relative_to_the_set():
    # a pole at 1e-5 for a target at 0, in a set of modulus 1e-3: 1% of the floor 1e-6
    assert pole_set_distance([1e-5, -1e-3], [0.0, -1e-3]) == pytest.approx(10.0)
    assert pole_set_distance([1e-5, -1.0], [0.0, -1.0]) == pytest.approx(1e-2)


# --- minimum-norm region placement with several inputs (issue 30) --------------------------

PVTOL_A = [[0, 0, 0, 1, 0, 0], [0, 0, 0, 0, 1, 0], [0, 0, 0, 0, 0, 1],
           [0, 0, -9.8, -0.0125, 0, 0], [0, 0, 0, 0, -0.0125, 0], [0, 0, 0, 0, 0, 0]]
#: python-control's pvtol linearisation at hover: m = 4, J = 0.0475, r = 0.25, c = 0.05
PVTOL_B = [[0, 0], [0, 0], [0, 0], [0.25, 0], [0, 0.25], [0.25 / 0.0475, 0]]


def _region_from_export(run_cli, tmp_path, argv):
    """Solve, export TOML, and return (result, G read back, 40-digit poles by mpmath.eig)."""
    import tomllib

    target = tmp_path / "gains.toml"
    code, _, err = run_cli("export", *argv, "--format", "toml", "-o", str(target))
    assert code in (0, 1), err
    result = tomllib.loads(target.read_text())
    return result, np.array(result["gains"]["G"])


@pytest.mark.slow  # about 30 s: a 6-state, 2-input search with its full verification
def test_several_inputs_find_a_small_gain_on_the_pvtol(run_cli, tmp_path):
    """Re s <= -0.3 on the PVTOL: control.place reaches ||G|| = 2.68, a penalty
    Nelder-Mead over G 2.40; the multi-input route must beat both by half, with every
    40-digit pole of the gain read back from the TOML in the region."""
    import control

    path = tmp_path / "pvtol.toml"
    path.write_text(f'name = "pvtol"\ntitle = "t"\nkind = "region-placement"\n[model]\n'
                    f'name = "state-space"\nA = {PVTOL_A}\nB = {PVTOL_B}\n[design]\n'
                    'region = {alpha = 0.3, zeta = 0.0, radius = 1e4}\n')
    result, G = _region_from_export(run_cli, tmp_path, [str(path)])
    assert result["status"] in ("optimal", "feasible")
    A, B = np.array(PVTOL_A, float), np.array(PVTOL_B, float)
    poles = feedback_poles_40(A, B, G)
    assert max(float(z.real) for z in poles) < -0.3
    norm = float(np.linalg.norm(G))
    assert norm == pytest.approx(result["objective"]["value"], rel=1e-15)
    placed = np.linalg.norm(control.place(A, B, [-0.4, -0.5, -0.6, -0.7, -0.8, -0.9]))
    assert norm < 0.5 * min(placed, 2.40)


@pytest.mark.slow  # a long named problem (conftest.LONG_PROBLEMS)
def test_aircraft_region_gain_beats_the_former_optimum(run_cli, tmp_path):
    """aircraft-lateral-region once reported 'optimal' at ||G|| = 0.455636; the gain it
    exports now is smaller, and every 40-digit pole of it (read back from the TOML) is in
    Re s < -1, damping > 0.6, |s| < 30."""
    import mpmath

    result, G = _region_from_export(run_cli, tmp_path, ["aircraft-lateral-region"])
    A = np.array([[-0.254, 0, -1, 0.182], [-15.969, -8.395, 2.19, 0], [4.549, -0.349, -0.76, 0],
                  [0, 1, 0, 0]])
    B = np.array([[0, 0.0246], [23.09, 5.47], [-0.05, -3.91], [0, 0]])
    with mpmath.workdps(40):
        for z in feedback_poles_40(A, B, G):
            assert mpmath.re(z) < -1 and -mpmath.re(z) > 0.6 * abs(z) and abs(z) < 30
    assert float(np.linalg.norm(G)) < 0.455636 * 0.9
    assert result["status"] == "feasible"
