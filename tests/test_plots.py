"""Every named problem's figure renders (PNG, and SVG for one), from its solved result."""

import pytest

from redesign.problems import problem_names

from conftest import named_param, solved


def _figure_params():
    """Every named problem; the first of each kind (alphabetically) in the suite, the others
    and the long ones (conftest.LONG_PROBLEMS) in the slow stage."""
    from redesign.problems import load_problem

    seen, params = set(), []
    for name in problem_names():
        kind = load_problem(name).kind
        first = kind not in seen and not named_param(name).marks
        seen |= {kind} if first else set()
        params.append(named_param(name) if first else
                      pytest.param(name, marks=pytest.mark.slow, id=name))
    return params


@pytest.mark.parametrize("name", _figure_params())
def test_figure_renders(name, tmp_path):
    from redesign.plots import plot_problem

    problem, result = solved(name)
    target = tmp_path / f"{name}.png"
    plot_problem(problem, result, target)
    assert target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert target.stat().st_size > 10_000  # a figure with content, not an empty canvas


def test_vector_output(tmp_path):
    from redesign.plots import plot_problem

    problem, result = solved("dc-motor-lqr")
    target = tmp_path / "servo.svg"
    plot_problem(problem, result, target)
    assert target.read_text().lstrip().startswith(("<?xml", "<svg"))
