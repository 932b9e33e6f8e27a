"""Every status is earned by checks that can fail: break the check, and the status and exit code change."""

import numpy as np
import pytest

from conftest import solved

N2 = ["lst-limit-cycle-discrete", "--set", "design.n=2", "--set", "design.continuation=[]",
      "--set", "design.curves={n_phi=[3, 4], phi_points=2, n_zero=[10, 11]}"]


def test_limit_cycle_n2_onset_is_checked_by_eigenvalues(run_cli, monkeypatch):
    code, out, _ = run_cli("solve", *N2)
    assert code == 0 and out.startswith("lst-limit-cycle-discrete: optimal")
    from redesign.models import lst

    real = lst.spring_loop
    # a loop matrix without the root at z = -1: the onset check must fail
    monkeypatch.setattr(lst, "spring_loop", lambda *a, **k: 0.5 * np.asarray(real(*a, **k)))
    code, out, _ = run_cli("solve", *N2)
    assert code == 1 and out.startswith("lst-limit-cycle-discrete: failed")


def test_limit_cycle_n2_no_solution_is_checked_on_a_denser_grid(run_cli, monkeypatch):
    argv = [*N2, "--set", "design.box={T=[0.005, 0.01], amplitude=[1e-10, 1e-3]}"]
    code, out, _ = run_cli("solve", *argv)
    assert code == 0 and out.startswith("lst-limit-cycle-discrete: infeasible")
    from redesign.analysis.sampling import SampledResponse

    real = SampledResponse.response

    def response(self, n):
        f = real(self, n)

        def g(T):  # the scan's grid (640 points) as it is; the denser check's, far off
            value = f(T)
            return value if np.size(T) <= 640 else value * 0 - 1e12  # margin k 1e12 - 1 > 0
        return g

    monkeypatch.setattr(SampledResponse, "response", response)
    code, out, _ = run_cli("solve", *argv)
    assert code == 1 and "failed" in out.splitlines()[0]


def test_sampling_period_no_safe_T_is_checked_by_jury(run_cli, monkeypatch):
    argv = ["lst-sampling-period", "--set", "design.T_range=[0.5, 1.0]",
            "--set", "design.simulate=false"]
    code, out, _ = run_cli("solve", *argv)
    assert code == 0 and "infeasible (no safe T" in out
    import redesign.analysis.stability as stability

    monkeypatch.setattr(stability, "is_schur_stable", lambda c: np.array(True))
    code, out, _ = run_cli("solve", *argv)
    assert code == 1 and "failed" in out.splitlines()[0]


def test_earned_needs_a_check():
    from redesign.kinds.common import check, earned

    assert earned("infeasible", [])["status"] == "failed"
    assert earned("infeasible", [check("c", True)])["status"] == "infeasible"
    assert earned("feasible", [check("c", False)])["status"] == "failed"


def test_every_digital_redesign_row_is_verified(run_cli, monkeypatch):
    argv = ["lst-digital-redesign", "--set", "design.cases=[]", "--set", "design.T=[0.05, 0.1, 0.5]"]
    code, out, _ = run_cli("solve", *argv, "--json")
    import json

    tab = json.loads(out)["tables"]["redesign"]
    verified = [dict(zip(tab["columns"], row))["verified"] for row in tab["rows"]]
    assert code == 0 and verified == [True, True, True]
    import redesign.analysis.stability as stability

    # a Jury test that disagrees with the eigenvalues on stable rows: those rows fail
    monkeypatch.setattr(stability, "is_schur_stable", lambda c: np.array(False))
    code, out, _ = run_cli("solve", *argv)
    assert code == 1 and "every table row verified" in out and "[FAIL] every table row" in out


@pytest.mark.slow  # two solves of several seconds
def test_robust_spectral_radius_objective_is_checked_in_40_digits(run_cli, monkeypatch):
    """A 40-digit worst case that disagrees with the float64 one fails the result (exit 1)."""
    argv = ["p66-robust-redesign", "--set", "design.design_grid=9", "--set", "design.grid=21"]
    code, out, _ = run_cli("solve", *argv)
    assert code == 0 and out.startswith("p66-robust-redesign: optimal")
    from redesign.kinds import spectral as spectral_problem

    real = spectral_problem.extended_radius_at
    monkeypatch.setattr(spectral_problem, "extended_radius_at",
                        lambda *a, **k: real(*a, **k) * (1 + 1e-6))
    code, out, _ = run_cli("solve", *argv)
    assert code == 1 and out.startswith("p66-robust-redesign: failed")


REGION = ["lst-region-placement"]


def test_region_placement_is_optimal_only_if_the_multistart_finds_nothing_better(
        run_cli, monkeypatch):
    problem, result = solved(*REGION)  # as solved, unmodified
    assert result.status == "optimal"
    from redesign.design import min_norm_placement as mnp

    # a verification that counts points up to 1 % worse as better must refute it
    monkeypatch.setattr(mnp, "BETTER", -0.01)
    code, out, _ = run_cli("solve", *REGION)
    assert code == 0 and out.startswith("lst-region-placement: feasible (the verification "
                                        "found a gain")


def test_region_placement_fails_when_an_exported_pole_leaves_the_region(run_cli, monkeypatch):
    from redesign.analysis import extended
    from redesign.kinds.placement import RegionPlacementKind

    real, real_checks = extended.polynomial_roots, RegionPlacementKind._region_checks

    def shifted_checks(*args):
        # every 40-digit root of the kind's checks moved right by 1 (the design's own
        # acceptance left alone): the minimum-norm gain's poles (at -1.01) leave
        # Re s <= -1, and the kind must say so
        with monkeypatch.context() as m:
            m.setattr(extended, "polynomial_roots",
                      lambda *a, **k: [z + 1 for z in real(*a, **k)])
            return real_checks(*args)

    monkeypatch.setattr(RegionPlacementKind, "_region_checks", staticmethod(shifted_checks))
    code, out, _ = run_cli("solve", *REGION)
    assert code == 1 and out.startswith("lst-region-placement: failed")
    assert "[FAIL] minimum-norm gain: 40-digit poles" in out


# One problem per kind: every check its kind module (redesign.kinds) makes is turned into a failure, and the
# status must fall to "failed" with exit 1 (before: a verified status, exit 0).
FAILING_CHECKS = [
    ("dc-motor-lqr", ["lqr"], []),
    ("lst-lqr-sweep", ["lqr_sweep", "lqr"], ["--set", "design.rows=[[1e4, 1]]"]),
    ("cart-pole-lqr-sweep", ["lqr_sweep", "lqr"], []),
    ("lst-inverse-lqr", ["inverse_lqr"], ["--set", "design.scan=[0, 0]",
                                          "--set", "design.table_rows=[]"]),
    ("lst-pole-placement", ["placement"], ["--set", "design.cases=[]"]),
    ("dc-motor-digital-redesign", ["digital"], []),
    ("ch5-double-integrator-h-bounds", ["digital"], []),
    ("ex6-1-dynamic-controller", ["dynamic"], []),
    ("lst-output-feedback", ["dynamic", "dynamic_search"], []),
    ("lst-limit-cycle", ["limit_cycle"], []),
    ("mass-spring-saturation", ["nonlinear_loop", "limit_cycle"], []),
    pytest.param("lst-robust-h-weighting", ["robust"],
                 ["--set", "design.T_range=[0.05, 0.06]", "--set", "design.samples=200",
                  "--set", "design.uncertainty={j_v=[95000.0, 105000.0]}"],
                 marks=pytest.mark.slow),  # two solves of more than a second each
    ("lst-simulate", ["friction_simulation"],
     ["--set", 'design.cases=[{label = "c", law = "A", samplers = 1, T = 0.25, '
      'theta_v0 = 5e-8, t_end = 10.0}]', "--set", 'design.plot=["c"]']),
]


@pytest.mark.parametrize("name, modules, overrides", FAILING_CHECKS,
                         ids=[(case.values if hasattr(case, "values") else case)[0]
                              for case in FAILING_CHECKS])
def test_a_failing_check_fails_the_result(run_cli, monkeypatch, name, modules, overrides):
    import importlib

    from redesign.kinds import common

    if overrides:  # unmodified named problems are verified by test_solve_all_* already
        code, out, _ = run_cli("solve", name, *overrides)
        assert code == 0 and ": failed" not in out.splitlines()[0]

    def failing(name, passed, value=None, detail=""):
        return {**common.check(name, passed, value, detail), "passed": False}

    for module in modules:
        monkeypatch.setattr(importlib.import_module(f"redesign.kinds.{module}"), "check",
                            failing)
    code, out, _ = run_cli("solve", name, *overrides)
    assert code == 1 and out.startswith(f"{name}: failed"), out[:300]


def test_a_verified_status_without_checks_is_withdrawn():
    """The rule enforced for every kind: a verified status needs checks, all passed."""
    from redesign.problems.registry import earned_status
    from redesign.problems.result import Result

    def result(status, checks):
        return Result(problem="x", title="x", kind="region-placement", status=status,
                      model={}, verification=checks)

    assert earned_status(result("optimal", [])).status == "failed"
    assert earned_status(result("feasible", [{"name": "c", "passed": False}])).status == "failed"
    assert earned_status(result("infeasible", [{"name": "c", "passed": True}])).status == \
        "infeasible"


def test_a_refuted_lag_sweep_row_fails_the_sweep(run_cli, monkeypatch):
    """lag-sweep: each row's optimum is verified; one refuted row fails the result."""
    from redesign.design import spectral

    argv = ["p66-lag-sweep"]
    code, out, _ = run_cli("solve", *argv)
    assert code == 0 and out.startswith("p66-lag-sweep: optimal")
    real = spectral.verify_optimum
    calls = []

    def refuting_second(*args, **kwargs):
        checks, best = real(*args, **kwargs)
        calls.append(1)
        if len(calls) == 2:
            checks = checks + [{"name": "injected refutation", "passed": False,
                                "value": None, "detail": "test"}]
        return checks, best

    monkeypatch.setattr(spectral, "verify_optimum", refuting_second)
    code, out, _ = run_cli("solve", *argv)
    assert code == 1 and out.startswith("p66-lag-sweep: failed") and "injected" in out
