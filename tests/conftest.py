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


# Every run uses the same examples (reproducible verdicts, here and in CI);
# HYPOTHESIS_PROFILE=explore draws new ones, and prints how to reproduce a failure.
import os  # noqa: E402

from hypothesis import settings  # noqa: E402

settings.register_profile("fixed", derandomize=True, print_blob=True)
settings.register_profile("explore", derandomize=False, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "fixed"))
