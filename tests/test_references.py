"""Every [[reference]] of every problem file: adding a problem adds its tests."""

import pytest

from redesign.problems import load_problem, problem_names
from redesign.verify import check_references

from conftest import solved

CASES = [(name, i) for name in problem_names() for i in range(len(load_problem(name).references))]


@pytest.mark.parametrize("name, index", CASES, ids=[f"{n}[{i}]" for n, i in CASES])
def test_reference(name, index):
    problem, result = solved(name)
    ref = check_references(problem, result)[index]
    assert ref["passed"], (f"{ref['source']}: {ref['quantity']} expected {ref['expected']} "
                           f"+/- {ref['tol']}, got {ref['ours']}")


@pytest.mark.parametrize("name", problem_names())
def test_every_named_problem_solves_to_a_verified_optimum(name):
    _, result = solved(name)
    assert result.status == "optimal", result.message
    assert result.verification and all(c["passed"] for c in result.verification)
