"""Robust P66 redesign: worst-case spectral radius over the uncertain engine and delay."""

import numpy as np
import pytest
from hypothesis import assume, given, settings, strategies as st

from redesign.design import robust
from redesign.design.spectral import spectral_radius_at
from redesign.models import p66

from conftest import p66_radius_40, solved

BOX = [(0.05, 0.3), (0.0, 0.3)]
UNCERTAIN = ["tau_e", "delta_d"]


def _dense_worst(x, n=151):
    """Brute force: eigenvalue radius on an n x n grid of the box (independent of the polish)."""
    params = {**p66.validate({}), **x}
    axes = [np.linspace(lo, hi, n) for lo, hi in BOX]
    mesh = np.stack([m.ravel() for m in np.meshgrid(*axes, indexing="ij")], -1)
    return spectral_radius_at(p66, params, UNCERTAIN, mesh).max()


def test_robust_optimum_reverified_on_a_dense_grid():
    """151 x 151 grid: nothing above t (1e-9 relative), and t is attained (corner scenarios)."""
    _, result = solved("p66-robust-redesign")
    t = result.objective["value"]
    worst = _dense_worst(result.gains)
    assert worst <= t * (1 + 1e-9)
    assert worst >= t * (1 - 1e-9)


def test_robust_optimum_beats_every_compared_design():
    _, result = solved("p66-robust-redesign")
    tab = result.tables["comparison"]
    col = tab["columns"].index("rho_worst")
    robust_row, *others = tab["rows"]
    assert all(robust_row[col] < row[col] for row in others)
    apollo = next(row for row in others if row[0] == "Apollo 11/12")
    assert apollo[col] > 1.0  # the flown constants are unstable somewhere in the box


def test_nominal_row_is_the_exported_nominal_optimum():
    """The comparison's nominal optimum is what p66-min-spectral-radius (the same nominal
    plant and box) exports: polished onto its coalescence, the same float64 numbers."""
    problem, result = solved("p66-robust-redesign")
    _, nominal = solved("p66-min-spectral-radius")
    assert problem.model_params["tau_e"] == 0.075 and problem.model_params["delta_d"] == 0.3
    tab = result.tables["comparison"]
    row = next(r for r in tab["rows"] if r[0] == "nominal optimum")
    for name, value in nominal.gains.items():
        assert row[tab["columns"].index(name)] == value


def test_robust_optimum_is_locally_optimal():
    """Moving the design 1e-3 in any of eight directions raises the worst case (dense grid)."""
    _, result = solved("p66-robust-redesign")
    t = result.objective["value"]
    x0 = np.array([result.gains["lag_over_taurod"], result.gains["tau_th"]])
    for angle in np.linspace(0, 2 * np.pi, 8, endpoint=False):
        x = x0 + 1e-3 * np.array([np.cos(angle), np.sin(angle)])
        assert _dense_worst({"lag_over_taurod": x[0], "tau_th": x[1]}, 61) > t


@settings(max_examples=8, deadline=None)
@given(st.floats(-0.5, 0.8), st.floats(0.0, 0.6))
def test_worst_case_search_is_at_least_the_grid(lag, tau_th):
    """worst_case (41 x 41 grid + local maximisation) >= a 101 x 101 brute-force grid
    minus the grid's resolution effect (relative 1e-3: the radius is Lipschitz on the box)."""
    x = {"lag_over_taurod": lag, "tau_th": tau_th}
    value, scenario, _ = robust.worst_case(p66, p66.validate({}), x, UNCERTAIN, BOX)
    assert value >= _dense_worst(x, 101) * (1 - 1e-3)
    assert BOX[0][0] <= scenario["tau_e"] <= BOX[0][1]


@pytest.mark.parametrize("override, field", [
    ("design.uncertainty={tau_th = [0.0, 0.2]}", "design.uncertainty.tau_th"),
    ("design.uncertainty={bogus = [0.0, 0.2]}", "design.uncertainty.bogus"),
    ("design.uncertainty={delta_d = [0.0, 2.0]}", "design.uncertainty.delta_d"),
    ("design.uncertainty={}", "design.uncertainty"),
    ("design.uncertainty={tau_e = [0.3, 0.05]}", "design.uncertainty.tau_e"),
])
def test_bad_uncertainty_is_an_input_error(run_cli, override, field):
    code, _, err = run_cli("solve", "p66-robust-redesign", "--set", override)
    assert code == 2 and field in err and "Traceback" not in err


def test_robust_weighting_reverified_on_a_denser_box():
    """25 log-spaced T x 9 x 9 parameter grid: nothing above the verified worst case (1e-9)."""
    from redesign.design.weighting import robust as rw
    from redesign.models import lst

    problem, result = solved("lst-robust-h-weighting")
    d = problem.design
    G0 = np.array([d["G0"]], float)
    names = list(d["uncertainty"])
    box = [d["T_range"], *d["uncertainty"].values()]
    radius_of = rw.scenario_radius(lst, problem.model_params, G0, names,
                                   np.array(result.gains["H"]),
                                   d["gain_limit"] * np.abs(G0).max())
    axes = [np.geomspace(*box[0], 25)] + [np.linspace(lo, hi, 9) for lo, hi in box[1:]]
    mesh = np.stack([m.ravel() for m in np.meshgrid(*axes, indexing="ij")], -1)
    dense = radius_of(mesh)
    assert np.all(np.isfinite(dense))  # the gain cap holds everywhere
    assert dense.max() <= result.objective["value"] * (1 + 1e-9)
    col = result.tables["comparison"]["columns"].index("rho_worst")
    robust_row, *seed_rows = result.tables["comparison"]["rows"]
    assert all(robust_row[col] < row[col] for row in seed_rows)


def test_worst_case_search_climbs_every_peak_of_the_grid():
    """Two peaks, the lower one narrow and off the grid: the three largest grid values all
    sit round the broad peak, so the local maximisation starts from the grid's local
    maxima first and finds the true maximum on the narrow one."""
    def bumps(points):
        p = np.atleast_2d(points)
        broad = 1.0 * np.exp(-np.sum((p - [0.23, 0.18]) ** 2, axis=1) / 0.3)
        narrow = 1.01 * np.exp(-np.sum((p - [0.83, 0.77]) ** 2, axis=1) / 0.005)
        return np.maximum(broad, narrow)

    box = [(0.0, 1.0), (0.0, 1.0)]
    grid_values = bumps(np.stack([m.ravel() for m in np.meshgrid(
        np.linspace(0, 1, 6), np.linspace(0, 1, 6), indexing="ij")], -1))
    assert grid_values.max() < 1.0  # the grid alone misses both tops
    value, point, _ = robust.worst_case_over(bumps, box, grid=6, polish=3)
    assert value == pytest.approx(1.01, rel=1e-8)
    np.testing.assert_allclose(point, [0.83, 0.77], atol=1e-4)


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4),
       st.floats(0.01, 0.2), st.floats(80000.0, 120000.0))
def test_stacked_scenarios_score_as_one_at_a_time(h, T, j_v):
    """radii_and_gains over a stacked scenario set gives, bitwise, each scenario's
    radius_and_gain, and the radius is that of numpy's eigenvalues of phi - theta G_W
    formed from the redesign matrices (1e-9: another rounding of the same loop)."""
    from redesign.design.weighting import robust as rw
    from redesign.design.digital import redesign_matrices_stack
    from redesign.models import lst
    from redesign.problems import load_problem

    H = np.array(h) * [1.0, 1e-2, 1e-4, 1e-6]  # the LST's useful scales
    assume(np.linalg.norm(H) > 1e-3)
    H = H / np.linalg.norm(H)
    problem = load_problem("lst-robust-h-weighting")
    G0 = np.array([problem.design["G0"]], float)
    periods = [T, 0.01, 0.05, 0.2]
    datas = rw.scenario_datas(lst, problem.model_params, G0, ["j_v"], [j_v], periods)
    rho, gain = rw.radii_and_gains(rw.stack_scenarios(datas), H)
    one = [rw.radius_and_gain(data, H) for data in datas]
    assert rho.tolist() == [r for r, _ in one] and gain.tolist() == [g for _, g in one]
    A, B = lst.state_space({**problem.model_params, "j_v": j_v})
    stack = redesign_matrices_stack(A, B, G0, np.array(periods))
    # the scenario data leave out the closed loop (one exponential fewer), nothing else
    plant = redesign_matrices_stack(A, B, G0, np.array(periods), closed_loop=False)
    assert sorted(plant) == ["D", "phi", "theta"]
    assert all(np.array_equal(plant[key], stack[key]) for key in plant)
    for k in range(len(periods)):
        theta = stack["theta"][k]
        lead = H @ theta[:, 0]
        G_W = (H @ stack["D"][k]) / lead
        M = stack["phi"][k] - theta @ G_W[None, :]
        assert gain[k] == pytest.approx(np.abs(G_W).max(), rel=1e-9)
        assert rho[k] == pytest.approx(np.abs(np.linalg.eigvals(M)).max(), rel=1e-9)


def test_robust_weighting_sensitivity_rows_hold_at_the_worst_scenario():
    """Each row's worst case over the box is at least its 40-digit radius at the worst
    scenario of the optimum (1e-9), and the recommended rounding is within 1 %."""
    from redesign.design.weighting.polish import weighting_radius
    from redesign.models import lst

    problem, result = solved("lst-robust-h-weighting")
    d = problem.design
    G0 = np.array([d["G0"]], float)
    worst = result.certificate["worst_case"]
    A, B = lst.state_space({**problem.model_params,
                            **{k: worst[k] for k in d["uncertainty"]}})
    value = result.objective["value"]
    rows = result.tables["sensitivity"]["rows"]
    assert len(rows) == 9
    for change, H, rho in rows:
        at_worst = float(weighting_radius(A, B, G0, float(worst["T"]), np.array(H)))
        assert rho >= at_worst * (1 - 1e-9), change
    eight = next(r for r in rows if r[0] == "rounded to 8 significant digits")
    assert eight[2] == pytest.approx(value, rel=1e-6)
    rec = result.objective["recommended"]
    assert rec["spectral_radius"] <= value * 1.01
    shorter = [r for r in rows if r[0].startswith("rounded") and
               int(r[0].split()[2]) < rec["digits"]]
    assert all(r[2] > value * 1.01 for r in shorter)


def test_robust_objective_is_the_40_digit_worst_case_of_the_exported_gains():
    """Rebuild F at the worst scenario from the exported JSON in 40 digits (mpmath.eig).

    The leading roots at the active scenarios are simple, so the float64
    worst case over the box and the 40-digit one agree to 1e-9 relative.
    """
    import json

    from redesign.export import render

    problem, result = solved("p66-robust-redesign")
    data = json.loads(render(result.to_dict(), "json"))
    params = {**data["model"]["parameters"], **data["gains"],
              **data["certificate"]["worst_case"]}
    rho = p66_radius_40(params)
    assert rho == pytest.approx(data["objective"]["value"], rel=1e-9)
    assert data["closed_loop"]["spectral_radius_worst"] == data["objective"]["value"]
    assert "x1" in data["objective"]["structure"] and "x2" not in data["objective"]["structure"]
    # not knife-edge: three significant digits stay within 1 % (recommended = 3 digits)
    assert data["objective"]["recommended"]["digits"] == 3
