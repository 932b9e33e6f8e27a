"""Spectral-radius optima against independent routes."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.optimize import fsolve

from redesign.design import spectral
from redesign.models import p66

from conftest import p66_radius_40, solved


def test_two_gain_optimum_is_the_triple_root_point():
    # Independent route: the optimum of p66-min-spectral-radius has a triple real root,
    # p(z) = (z - r)^3 (z - s); solve that coefficient match by Newton.
    problem, result = solved("p66-min-spectral-radius")
    base = problem.model_params

    def residual(v):
        k, t, r, s = v
        c = p66.characteristic_polynomial({**base, "lag_over_taurod": k, "tau_th": t})
        return (c - np.poly([r, r, r, s]))[1:]

    k, t, r, s = fsolve(residual, [0.2, 0.07, 0.13, 0.0], xtol=1e-14)
    assert np.abs(residual([k, t, r, s])).max() < 1e-14
    assert result.status == "optimal"
    # the coalescence value: Newton in 50 digits vs fsolve in float64 -> 1e-12
    assert result.objective["limit"] == pytest.approx(r, abs=1e-12)
    # the radius of the exported float64 gains, from their 40-digit roots, lies within the
    # float64 resolution of a triple root above it (10 (2.2e-16)^(1/3) = 6e-5, times 3)
    assert r <= result.objective["value"] <= r * (1 + 1.8e-4)
    assert result.closed_loop["spectral_radius"] == result.objective["value"]
    # gains: cube-root sensitivity at a triple root -> 1e-6
    assert result.gains["lag_over_taurod"] == pytest.approx(k, abs=1e-6)
    assert result.gains["tau_th"] == pytest.approx(t, abs=1e-6)
    (group,) = result.closed_loop["active_roots"]
    assert group["multiplicity"] == 3 and group["kind"] == "real root at z = +r"


def test_one_gain_optimum_equalises_two_branches():
    problem, result = solved("p66-best-lag")
    assert result.status == "optimal"
    kinds = sorted(g["kind"] for g in result.closed_loop["active_roots"])
    assert kinds == ["complex pair on |z| = r", "real root at z = -r"]
    # the two branches have equal modulus at the optimum (Sorensen's 'equal damping')
    moduli = [g["modulus"] for g in result.closed_loop["active_roots"]]
    assert moduli[0] == pytest.approx(moduli[1], rel=1e-8)
    # and the optimum lies inside the exact stable interval
    lo, hi = result.tables["stable_interval"]["rows"][0][:2]
    assert lo < result.gains["lag_over_taurod"] < hi


def test_verification_rejects_a_wrong_optimum():
    params = p66.validate({"tau_e": 0.075, "delta_d": 0.3, "tau_th": 0.2})
    fixed = {k: v for k, v in params.items() if k != "lag_over_taurod"}
    # claim the Apollo gain is optimal with its true spectral radius: the grid refutes it
    x = np.array([0.4133])
    rho = float(spectral.spectral_radius_at(p66, fixed, ["lag_over_taurod"], x[None, :])[0])
    checks, better = spectral.verify_optimum(p66, fixed, ["lag_over_taurod"], [(-1.5, 1.5)],
                                             x, rho, [2001], random_starts=2)
    by_name = {c["name"].split(" (")[0]: c["passed"] for c in checks}
    assert by_name["dense grid"] is False
    assert abs(better[0] - 0.13) < 0.01
    # claim a radius the point does not have: the eigenvalue check refutes it
    checks, _ = spectral.verify_optimum(p66, fixed, ["lag_over_taurod"], [(-1.5, 1.5)],
                                        x, 0.5, [201], random_starts=0)
    assert checks[0]["passed"] is False


def test_root_groups_merge_a_perturbed_triple_root():
    roots = np.roots(np.poly([0.3, 0.3, 0.3, -0.01]) + [0, 0, 0, 0, 1e-10])
    (group,) = spectral.leading_root_groups(roots)
    assert group["multiplicity"] == 3
    # single roots moved by ~6e-4 (cube root of 1e-10); the cluster mean moves only to
    # first order in the perturbation, ~1e-9
    assert np.abs(roots - 0.3).max() > 1e-4
    assert group["modulus"] == pytest.approx(0.3, abs=1e-8)


@pytest.mark.parametrize("name", ["p66-min-spectral-radius", "p66-best-lag"])
def test_exported_gains_reproduce_the_objective_in_40_digits(name):
    """Rebuild F from the exported JSON alone, eigenvalues in 40-digit arithmetic.

    mpmath.eig of the 4 x 4 matrix (another algorithm than the polynomial
    roots the kind uses) must give objective.value to 1e-6 relative (the
    acceptance of the exported numbers), and closed_loop.spectral_radius must
    be the same number.
    """
    import json

    from redesign.export import render

    problem, result = solved(name)
    data = json.loads(render(result.to_dict(), "json"))
    params = {**data["model"]["parameters"], **data["gains"]}
    rho = p66_radius_40(params)
    assert float(rho) == pytest.approx(data["objective"]["value"], rel=1e-6)
    assert data["closed_loop"]["spectral_radius"] == data["objective"]["value"]


@settings(max_examples=6, deadline=None)
@given(st.floats(0.05, 0.3), st.floats(0.0, 0.3), st.sampled_from(["json", "toml", "csv"]))
def test_exported_then_reloaded_gains_reproduce_the_objective(tau_e, delta_d, fmt):
    """Any engine in the box: export, parse the file as a user would, rebuild in 40 digits.

    The gains come back from the text alone (JSON, TOML or the CSV's value
    column) and must give objective.value to 1e-6 relative.
    """
    import csv
    import io
    import json
    import tomllib

    from redesign.export import render
    from redesign.problems.loader import load_problem
    from redesign.problems.registry import solve_problem

    problem = load_problem("p66-best-lag", [f"model.tau_e={tau_e!r}",
                                            f"model.delta_d={delta_d!r}"])
    result = solve_problem(problem)
    assert result.status == "optimal", result.message
    text = render(result.to_dict(), fmt)
    if fmt == "json":
        gains = json.loads(text)["gains"]
    elif fmt == "toml":
        gains = tomllib.loads(text)["gains"]
    else:
        gains = {row["gain"]: float(row["value"]) for row in csv.DictReader(io.StringIO(text))}
    params = {**problem.model_params, **gains}
    assert p66_radius_40(params) == pytest.approx(result.objective["value"], rel=1e-6)


def test_sensitivity_table_and_recommended_rounding():
    """Rounded gains: radii recomputed here; the recommendation is the shortest within 1 %."""
    problem, result = solved("p66-min-spectral-radius")
    base = problem.model_params
    rows = result.tables["sensitivity"]["rows"]
    for change, gains, rho in rows:
        F, _ = p66.closed_loop_matrices({**base, "lag_over_taurod": gains[0], "tau_th": gains[1]})
        # float64 eigenvalues both ways: the same numbers to rounding
        assert max(abs(np.linalg.eigvals(F))) == pytest.approx(rho, rel=1e-9)
    rounded = [(int(c.split()[2]), r) for c, _, r in rows if c.startswith("rounded")]
    best = result.objective["value"]
    rec = result.objective["recommended"]
    assert rec["spectral_radius"] <= 1.01 * best
    assert all(r > 1.01 * best for d, r in rounded if d < rec["digits"])
    # knife-edge: three significant digits lose more than 10 % of the radius
    assert rounded[0][1] > 1.1 * best


def test_start_lattice_is_capped_by_a_halton_sample():
    """4 per axis: the 16 cell centres in 2-D; in 3-D (64 cells) 16 distinct Halton points
    strictly inside the unit cube, on both halves of every axis."""
    square = spectral.start_lattice(2, 4)
    assert square.shape == (16, 2) and set(np.unique(square)) == {0.125, 0.375, 0.625, 0.875}
    cube = spectral.start_lattice(3, 4)
    assert cube.shape == (spectral.MAX_LATTICE, 3)
    assert np.all((cube > 0) & (cube < 1)) and len(np.unique(cube, axis=0)) == len(cube)
    assert np.all((cube < 0.5).any(axis=0) & (cube > 0.5).any(axis=0))


@pytest.mark.parametrize("dimension", [1, 3, 6])
def test_halton_is_scipys_unscrambled_sequence_bit_for_bit(dimension):
    """spectral.halton against scipy.stats.qmc.Halton(scramble=False) over 4097 points
    (exact equality: the start points, and so the IPOPT runs, stay those of scipy's)."""
    from scipy.stats import qmc

    expected = qmc.Halton(dimension, scramble=False).random(4097)
    assert np.array_equal(spectral.halton(dimension, 4097), expected)


def test_three_variable_optimum_survives_the_verification():
    """Lag/TAUROD, tau_th and TAUROD together: verified optimal, and its radius no larger
    than the two-variable optimum at TAUROD = 1.5 s (a superset of the designs, 1e-9)."""
    import redesign

    three = redesign.solve("p66-min-spectral-radius", overrides={
        "design.variables": ["lag_over_taurod", "tau_th", "taurod"],
        "design.bounds": {"lag_over_taurod": [-1.5, 1.5], "tau_th": [0.0, 1.0],
                          "taurod": [0.5, 3.0]}})
    _, two = solved("p66-min-spectral-radius")
    assert three.status == "optimal", three.message
    assert three.objective["value"] <= two.objective["value"] * (1 + 1e-9)


def test_coalescence_jacobian_is_the_numerical_one():
    """The polish's Jacobian (exact in r and the angles, differences of the coefficients in
    x) equals mpmath's forward-difference Jacobian of the same conditions at an arbitrary
    point of the P66 loop: a double complex pair, a real root, an extra condition, two free
    variables. Tolerance 1e-20 relative: both carry the O(h) = 1e-25 error of the step."""
    import mpmath

    from redesign.design.polish import CoalescenceConditions
    from redesign.kinds.spectral import mp_coefficients
    from redesign.models import p66

    fixed = {k: v for k, v in p66.validate({}).items() if k not in ("lag_over_taurod", "tau_th")}
    variables = ["lag_over_taurod", "tau_th"]
    groups = [{"kind": "complex pair on |z| = r", "multiplicity": 2, "root": [0.3, 0.4]},
              {"kind": "real root at z = -r", "multiplicity": 1, "root": [-0.5, 0.0]}]
    with mpmath.workdps(50):
        system = CoalescenceConditions(
            lambda point: mp_coefficients(p66, fixed, variables, point), groups, [0, 1],
            [mpmath.mpf("0.2"), mpmath.mpf("0.1")], extra=[lambda point: point[0] ** 2 - 0.04])
        u = [mpmath.mpf("0.21"), mpmath.mpf("0.12"), mpmath.mpf("0.55"), mpmath.mpf("0.9")]
        ours = system.jacobian(*u)
        reference = mpmath.jacobian(lambda *v: system.equations(*v), u)
        assert (ours.rows, ours.cols) == (reference.rows, reference.cols) == (6, 4)
        scale = max(abs(reference[i, j]) for i in range(6) for j in range(4))
        error = max(abs(ours[i, j] - reference[i, j]) for i in range(6) for j in range(4))
        assert error <= mpmath.mpf("1e-20") * scale


def test_spectral_nlp_is_built_once_and_serves_other_parameter_values():
    """The epigraph NLP is cached per (thread, model, variables): a second P66 point with
    another tau_e reuses it (the fixed values are CasADi parameters) and gets bitwise the
    optimum of a freshly built NLP; another thread builds its own."""
    import threading

    from redesign.design import spectral
    from redesign.models import p66

    def point(tau_e):
        params = {k: v for k, v in p66.validate({"tau_e": tau_e}).items()
                  if k != "lag_over_taurod"}
        return spectral.minimise_spectral_radius(p66, params, ["lag_over_taurod"],
                                                 [(-1.5, 1.5)])

    spectral._NLP_CACHE.clear()
    point(0.1)
    reused = point(0.2)
    assert len(spectral._NLP_CACHE) == 1
    spectral._NLP_CACHE.clear()
    fresh = point(0.2)
    assert reused.radius == fresh.radius and reused.x == fresh.x
    params = {k: v for k, v in p66.validate({}).items() if k != "lag_over_taurod"}
    here = spectral._build_nlp(p66, params, ["lag_over_taurod"])[0]
    there = []
    thread = threading.Thread(target=lambda: there.append(
        spectral._build_nlp(p66, params, ["lag_over_taurod"])[0]))
    thread.start()
    thread.join()
    assert there[0] is not here and spectral._build_nlp(p66, params, ["lag_over_taurod"])[0] is here


@pytest.mark.parametrize("overrides", [[], ["model.tau_e=0.3", "model.delta_d=0.1",
                                            "model.tau_th=0.0"]])
def test_one_variable_starts_ipopt_at_the_dense_grids_minima(overrides):
    """With one variable IPOPT starts from the dense grid's best local minima (at most
    starts_per_axis of them): as many runs as the grid has minima (one for the seed's
    configuration, four bracket-level ones on the flat floor of tau_th = 0), and an
    optimum no worse than the best grid point (whose radius is a bisection bracket's
    midpoint, 1e-7 of Cauchy's bound from the truth)."""
    import redesign

    problem = redesign.load("p66-best-lag", overrides)
    fixed = {k: v for k, v in problem.model_params.items() if k != "lag_over_taurod"}
    points, rho, _ = spectral.grid_radii(p66, fixed, ["lag_over_taurod"], [(-1.5, 1.5)],
                                         problem.design["grid"])
    expected = len(spectral.grid_minima(rho, problem.design["starts_per_axis"]))
    result = redesign.solve(problem)
    assert result.status == "optimal"
    assert result.solver["starts"] == expected == (4 if overrides else 1)
    assert result.objective["value"] <= rho.min() + 1e-6
