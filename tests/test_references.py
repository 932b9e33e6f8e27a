"""Every [[reference]] of every problem file: adding a problem adds its tests."""

import pytest

from redesign.problems import load_problem, problem_names
from redesign.verify import check_references

from conftest import LONG_PROBLEMS, named_param, solved

CASES = [named_param(name, i, id=f"{name}[{i}]") for name in problem_names()
         for i in range(len(load_problem(name).references))]


@pytest.mark.parametrize("name, index", CASES)
def test_reference(name, index):
    problem, result = solved(name)
    ref = check_references(problem, result)[index]
    assert ref["passed"], (f"{ref['source']}: {ref['quantity']} expected {ref['expected']} "
                           f"+/- {ref['tol']}, got {ref['ours']}")


def test_every_seed_problem_is_checked_by_the_suite_itself():
    """Only named problems on users' plants may be left to the slow stage: the seeds'
    (P66 and LST) stay the suite's regression, and every long one is still a problem."""
    seeds = [n for n in problem_names() if n.startswith(("p66-", "lst-"))]
    assert {"p66-min-spectral-radius", "p66-robust-redesign", "lst-robust-h-weighting",
            "lst-digital-redesign"} <= set(seeds)
    assert not LONG_PROBLEMS & set(seeds)
    assert LONG_PROBLEMS <= set(problem_names())


@pytest.mark.parametrize("name", [named_param(n) for n in problem_names()])
def test_every_named_problem_solves_to_a_verified_answer(name):
    from redesign.problems.registry import verified_statuses

    _, result = solved(name)
    assert result.status in verified_statuses(result.kind), result.message
    assert result.verification and all(c["passed"] for c in result.verification)


def test_lag_sweep_loci_data_are_the_model_roots():
    # the exported locus rows are eigenvalues of F on the 0.05 grid: spot-check one
    import numpy as np

    from redesign.models import p66

    problem, result = solved("p66-lag-sweep")
    tab = result.tables["loci"]
    rows = [r for r in tab["rows"] if r[0] == "table1-dd0.3" and abs(r[1] - 0.4) < 1e-9]
    assert len(rows) == 4
    F, _ = p66.closed_loop_matrices(problem.design["configurations"][1]["params"]
                                    | {"lag_over_taurod": 0.4})
    # the grid value is 0.4 to the last bit or two: eigenvalues agree to rounding
    assert max(r[5] for r in rows) == pytest.approx(np.abs(np.linalg.eigvals(F)).max(), rel=1e-12)
