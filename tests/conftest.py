"""Shared fixtures: solved named problems (solved once per session) and a CLI runner."""

import os

import pytest

from redesign.cli import main
from redesign.problems import load_problem, problem_names
from redesign.problems.registry import solve_problem

from redesign.parallel import prepare_process

prepare_process()  # as the CLI does: one BLAS thread for small matrices, a calm allocator
_SOLVED = {}



def _solve_named(name):
    problem = load_problem(name)
    return name, (problem, solve_problem(problem))


#: Set in the workers of pytest-xdist: there the cores are the workers'.
XDIST = bool(os.environ.get("PYTEST_XDIST_WORKER"))


def solved(name):
    """(problem, result) of a named problem, solved once per test session.

    Alone, the first call solves every named problem at once on all cores
    (the same ``solve_problem`` the CLI calls). Under pytest-xdist the tests
    that read solved problems share one worker (group ``solved``, see below)
    and solve there on demand, while the other worker runs the rest.
    """
    if not _SOLVED and not XDIST:
        from redesign.parallel import pool_map

        from redesign.problems.registry import longest_first

        names = longest_first(sorted(problem_names()))
        _SOLVED.update(pool_map(_solve_named, [(n,) for n in names], os.cpu_count() or 1,
                                ordered=False))
    if name not in _SOLVED:
        _SOLVED[name] = _solve_named(name)[1]
    return _SOLVED[name]


def assert_same_roots(ours, theirs, rtol, atol=0.0):
    """Two root sets equal as multisets, each root of ``ours`` paired with its nearest.

    Sorting is not a pairing: ``np.sort_complex`` orders a conjugate pair by its
    real parts, which differ in the last bit from one BLAS to another.
    """
    import numpy as np
    from scipy.optimize import linear_sum_assignment

    ours, theirs = np.asarray(ours, complex), np.asarray(theirs, complex)
    assert ours.shape == theirs.shape
    rows, cols = linear_sum_assignment(np.abs(ours[:, None] - theirs[None, :]))
    np.testing.assert_allclose(ours[rows], theirs[cols], rtol=rtol, atol=atol)


def p66_radius_40(params):
    """Spectral radius of the P66 loop (Appendix B) at float64 ``params``, in 40 digits.

    F is written out here from the seed's equations and its eigenvalues found
    by mpmath.eig: another route than the model's polynomial roots.
    """
    import mpmath

    from redesign.models import p66

    with mpmath.workdps(40):
        mp_params = {k: mpmath.mpf(v) for k, v in params.items()}
        t = p66.loop_terms(mp_params, exp=mpmath.exp)
        h = mp_params["dt"]
        F = mpmath.matrix([[1, 0, 1, 0],
                           [-h, 1, -h * t["C1"], -h * t["C2"]],
                           [0, 0, 0, 1],
                           [-t["d"], t["K3"], -t["C1"] * t["d"], -t["e"]]])
        return float(max(abs(z) for z in mpmath.eig(F, left=False, right=False)))


def _reads_solved(item):
    import inspect

    if "cached_cli" in getattr(item, "fixturenames", ()):
        return True
    try:
        return "solved(" in inspect.getsource(item.function)
    except (OSError, TypeError, AttributeError):
        return False


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(session, config, items):
    """Under pytest-xdist (``--dist loadgroup``): the tests that read solved named
    problems share one worker, so that each problem is solved once."""
    for item in items:
        if _reads_solved(item):
            item.add_marker(pytest.mark.xdist_group(name="solved"))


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
