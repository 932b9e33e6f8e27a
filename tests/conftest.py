"""Shared fixtures: solved named problems (solved once per session) and a CLI runner."""

import os

import pytest

from redesign.cli import main
from redesign.problems import load_problem, problem_names
from redesign.problems.registry import solve_problem

from redesign.parallel import limit_blas_threads

limit_blas_threads()  # as the CLI does: one BLAS thread for small matrices
_SOLVED = {}

#: Named problems that take longest, submitted first so that the cores finish together.
SLOW_FIRST = ("lst-optimal-h-weighting", "lst-sampling-period", "lst-robust-h-weighting",
              "lst-simulate", "lst-limit-cycle-discrete", "lst-inverse-lqr")


def _solve_named(name):
    problem = load_problem(name)
    return name, (problem, solve_problem(problem))


def solved(name):
    """(problem, result) of a named problem, solved once per test session.

    The first call solves every named problem at once on all cores (the same
    ``solve_problem`` the CLI calls), so that the suite pays for each solve once.
    """
    if not _SOLVED:
        from redesign.parallel import pool_map

        names = sorted(problem_names(), key=lambda n: (n not in SLOW_FIRST,
                                                       SLOW_FIRST.index(n) if n in SLOW_FIRST
                                                       else 0, n))
        _SOLVED.update(pool_map(_solve_named, [(n,) for n in names], os.cpu_count() or 1,
                                ordered=False))
    if name not in _SOLVED:
        _SOLVED[name] = _solve_named(name)[1]
    return _SOLVED[name]


@pytest.fixture
def cached_cli(monkeypatch):
    """The CLI with named problems (no overrides) taken from :func:`solved`."""
    import redesign.cli

    real = redesign.cli._solve

    def solve(name, overrides=()):
        return solved(name) if not overrides and name in problem_names() else real(name, overrides)

    monkeypatch.setattr(redesign.cli, "_solve", solve)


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
