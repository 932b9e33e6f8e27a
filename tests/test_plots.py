"""Every named problem's figure renders (PNG, and SVG for one), from its solved result."""

import pytest

from redesign.problems import problem_names

from conftest import solved


@pytest.mark.parametrize("name", problem_names())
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
