"""Shared fixtures: solved named problems (solved once per session) and a CLI runner."""

import os

import pytest

from redesign.cli import main
from redesign.problems import load_problem, problem_names
from redesign.problems.registry import solve_problem

from redesign.parallel import prepare_process

prepare_process()  # as the CLI does: one BLAS thread for small matrices, a calm allocator
_SOLVED = {}

#: Set in the workers of pytest-xdist: there the cores are the workers'.
XDIST = bool(os.environ.get("PYTEST_XDIST_WORKER"))


def pytest_configure(config):
    """Before the workers start (in the controlling process): every compiled kernel
    compiled into numba's disk cache once, in two processes (about 14 s on an empty
    cache, 2 s to load a warm one), so that the workers and the command-line processes
    the tests start load the kernels instead of each compiling them at once (which cost
    a fresh clone about 29 s; redesign.models.kernels)."""
    if not XDIST:
        from redesign.models.kernels import compile_all

        compile_all()
if XDIST:
    # a solve in a test worker does not start a pool of its own (the tests that test
    # the pool set $REDESIGN_JOBS themselves)
    os.environ.setdefault("REDESIGN_JOBS", "1")

#: Named problems on users' plants whose solve takes 3 s or more on the reference machine
#: (docs/performance.md, "The test suite"): their whole-problem checks (references, figure,
#: exports) are marked slow and run in the slow stage, ``pytest -m slow``, which .ci/run
#: runs after the suite. Every seed problem and every other named problem is solved and
#: checked by the suite itself (tests/test_references.py keeps it so).
LONG_PROBLEMS = frozenset({"dc-motor-multi-model-tune", "he1-order1-hinf-tune",
                           "aircraft-lateral-region", "pid-four-lags-tune",
                           "dc-motor-optimal-h", "aircraft-lateral-optimal-h",
                           "he1-static-hinf-tune"})


def named_problem_group(name):
    """The named problems solved together with ``name``: :data:`LONG_PROBLEMS` if it is
    one of them, else all the others (a run of the suite never solves the long ones)."""
    names = set(problem_names())
    return sorted(LONG_PROBLEMS & names if name in LONG_PROBLEMS else names - LONG_PROBLEMS)


def named_param(name, *values, id=None):
    """A pytest parameter of a named problem: marked slow if it is a long one."""
    marks = [pytest.mark.slow] if name in LONG_PROBLEMS else []
    return pytest.param(name, *values, marks=marks, id=id or name)


#: Directory in which the xdist workers of one run share their solved problems.
_SHARED = []
#: Longest wait for a problem another worker is solving (s); the longest takes ~15 s.
SHARED_WAIT_S = 900.0


def _solve_named(name):
    problem = load_problem(name)
    return name, (problem, solve_problem(problem))


@pytest.fixture(scope="session", autouse=True)
def _shared_solutions(tmp_path_factory):
    """Under pytest-xdist: the run's shared directory (the parent of every worker's
    temporary directory, as pytest-xdist documents for fixtures run once)."""
    if XDIST:
        folder = tmp_path_factory.getbasetemp().parent / "solved-named-problems"
        folder.mkdir(exist_ok=True)
        _SHARED[:] = [folder]


def _claim(name):
    """True for the one worker that creates ``name``'s claim file (an atomic create)."""
    try:
        os.close(os.open(_SHARED[0] / f"{name}.claim", os.O_CREAT | os.O_EXCL | os.O_WRONLY))
    except FileExistsError:
        return False
    return True


def _publish(name, value):
    import pickle

    partial = _SHARED[0] / f"{name}.{os.getpid()}.partial"
    partial.write_bytes(pickle.dumps(value))
    os.replace(partial, _SHARED[0] / f"{name}.pickle")  # readers never see half a file


def _fetch(name):
    import pickle
    import time

    path = _SHARED[0] / f"{name}.pickle"
    deadline = time.monotonic() + SHARED_WAIT_S
    while not path.exists():
        if time.monotonic() > deadline:
            raise RuntimeError(f"{name}: no solved result from the worker that claimed it "
                               f"within {SHARED_WAIT_S:g} s")
        time.sleep(0.02)
    value = pickle.loads(path.read_bytes())
    if isinstance(value, BaseException):
        raise RuntimeError(f"{name}: solving it failed in another worker: {value!r}")
    return value


def _solve_shared(group):
    """The named problems of ``group`` solved once among the xdist workers: each worker
    claims the next unclaimed problem (longest first), solves and publishes it, until
    none is left."""
    from redesign.problems.registry import longest_first

    for name in longest_first(group):
        if name in _SOLVED or not _claim(name):
            continue
        try:
            _SOLVED[name] = _solve_named(name)[1]
        except Exception as exc:  # the waiting worker reports it too
            _publish(name, exc)
            raise
        _publish(name, _SOLVED[name])


def solved(name):
    """(problem, result) of a named problem, solved once per test session.

    Alone, the first call solves every named problem of its group
    (:func:`named_problem_group`) at once on all cores (the same ``solve_problem``
    the CLI calls). Under pytest-xdist the workers share the solving: the first
    call in each worker takes unclaimed problems of the group one by one until all
    are claimed, and a problem another worker solved is read from the file it
    published.
    """
    if name in _SOLVED:
        return _SOLVED[name]
    if XDIST:
        _solve_shared(named_problem_group(name))
        if name not in _SOLVED:
            _SOLVED[name] = _fetch(name)
        return _SOLVED[name]
    group = named_problem_group(name)
    if not _SOLVED.keys() & set(group):
        from redesign.parallel import pool_map

        from redesign.problems.registry import longest_first

        names = longest_first(group)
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


#: A plant not from the seeds: a lateral axis with actuator lag, states (position,
#: velocity, angle, rate, motor), inputs (motor command, vane). Clarabel stalls
#: minimising the region LMIs' gain bound on it (Re s <= -0.5, damping >= 0.6, |s| <= 40).
LATERAL_A = [[0, 1, 0, 0, 0], [0, -0.1, 9.81, 0, 0], [0, 0, 0, 1, 0],
             [0, 0, -0.5, -0.8, 12.0], [0, 0, 0, 0, -25.0]]
LATERAL_B = [[0, 0], [0, 0.3], [0, 0], [0, 0.5], [25.0, 0]]


def feedback_poles_40(A, B, G):
    """Eigenvalues of ``A - B G`` by mpmath.eig in 40 digits (mpmath numbers): another
    route than the toolkit's polynomial roots."""
    import mpmath
    import numpy as np

    with mpmath.workdps(40):
        M = mpmath.matrix(np.asarray(A, float).tolist()) - mpmath.matrix(
            np.asarray(B, float).tolist()) * mpmath.matrix(np.atleast_2d(G).tolist())
        return mpmath.eig(M, left=False, right=False)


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
