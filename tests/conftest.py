"""Shared fixtures: solved named problems (solved once per session) and a CLI runner."""

import functools

import pytest

from redesign.cli import main
from redesign.problems import load_problem
from redesign.problems.registry import solve_problem


@functools.lru_cache(maxsize=None)
def solved(name):
    """(problem, result) of a named problem, solved once per test session."""
    problem = load_problem(name)
    return problem, solve_problem(problem)


@pytest.fixture
def run_cli(capsys):
    """Run the CLI in-process; returns (exit code, stdout, stderr)."""

    def run(*argv):
        code = main(list(argv))
        out, err = capsys.readouterr()
        return code, out, err

    return run


# CI runs a fixed set of examples (reproducible verdicts); local runs keep exploring.
import os  # noqa: E402

from hypothesis import settings  # noqa: E402

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")
