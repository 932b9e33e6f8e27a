"""Bad or awkward input from new users (issue 30): one line and exit 2, or an honest solve."""

import numpy as np
import pytest

from conftest import feedback_poles_40

SERVO = """
name = "{name}"
title = "servo, {kind}"
kind = "{kind}"
[model]
name = "state-space"
A = [[0, 1, 0], [0, -0.5, 2.0], [0, -4.0, -20.0]]
B = {B}
[design]
{design}
"""


def write(tmp_path, name, **fields):
    path = tmp_path / f"{name}.toml"
    path.write_text(SERVO.format(name=name, **fields))
    return str(path)


@pytest.mark.parametrize("expression, cause", [
    ("1/(k1-5)", "division by zero"), ("1/0", "division by zero"), ("0/0", "division by zero"),
    ("2**1024", "overflows"), ("9**9**9**9", "overflows"), ("10**10**10", "overflows"),
])
def test_expressions_that_divide_by_zero_or_overflow_are_bad_input(run_cli, expression, cause):
    code, _, err = run_cli("solve", "dc-motor-delay-radius", "--set",
                           f'model.feedback=[["{expression}", "k2", 0]]')
    assert code == 2
    assert f"model.feedback[0][0]: {cause}" in err or \
        (f"model.feedback[0][0]: '{expression}' {cause}" in err)
    assert err.count("\n") == 1


@pytest.mark.parametrize("text", [
    "x = " + "[" * 1000 + "]" * 1000,
    "x = " + "{a = " * 2000 + "1" + "}" * 2000,
    "[" + ".".join(["a"] * 3000) + "]",
    "x = " + "[" * 40 + "]" * 40,
])
def test_deeply_nested_toml_is_bad_input(run_cli, tmp_path, text):
    path = tmp_path / "deep.toml"
    path.write_text('name = "deep"\ntitle = "t"\nkind = "lqr"\n' + text + "\n")
    code, _, err = run_cli("show", str(path))
    assert code == 2
    assert "not valid TOML (nested deeper than 32 levels)" in err
    assert err.count("\n") == 1


def test_deeply_nested_override_is_bad_input(run_cli):
    code, _, err = run_cli("solve", "lst-lqr", "--set", "design.q=" + "[" * 1000 + "]" * 1000)
    assert code == 2 and "nested deeper than 32 levels" in err and err.count("\n") == 1


B_ZERO_COLUMN = "[[0, 0, 0, 0], [0, 1, 0, 0], [10, 0, 0, 1]]"  # column 3 zero, 1 and 4 parallel


def test_pole_placement_with_a_zero_input_column(run_cli, tmp_path):
    """B of rank 2 with four columns: placed through its independent input directions; the
    exported gain gives the poles (40 digits, mpmath.eig) and nothing to the dead input."""
    import json

    path = write(tmp_path, "servo-zero", kind="pole-placement", B=B_ZERO_COLUMN,
                 design="poles = [[-1, 0], [-2, 0], [-3, 0]]")
    code, out, err = run_cli("solve", path, "--json")
    assert code == 0, err
    G = np.array(json.loads(out)["gains"]["G"])
    np.testing.assert_array_equal(G[2], 0.0)
    A = np.array([[0, 1, 0], [0, -0.5, 2.0], [0, -4.0, -20.0]])
    poles = sorted(float(z.real) for z in feedback_poles_40(A, np.array(json.loads(B_ZERO_COLUMN)), G))
    np.testing.assert_allclose(poles, [-3, -2, -1], rtol=1e-12)


@pytest.mark.slow  # a user-plant solve of several seconds
def test_region_placement_with_a_zero_input_column(run_cli, tmp_path):
    import json

    path = write(tmp_path, "servo-zero-region", kind="region-placement", B=B_ZERO_COLUMN,
                 design="region = {alpha = 0.5, zeta = 0.5, radius = 100}")
    code, out, err = run_cli("solve", path, "--json")
    assert code == 0, err
    result = json.loads(out)
    assert result["status"] in ("optimal", "feasible")
    poles = [complex(*p) for p in result["closed_loop"]["poles"]]
    assert max(p.real for p in poles) < -0.5


def test_debug_keeps_the_exit_codes(run_cli, monkeypatch):
    """--debug adds the traceback and keeps the code: 3 for an internal error (a bug), 1
    for a numerical failure (SolverError)."""
    from redesign.errors import SolverError
    from redesign.problems import registry

    def broken(problem):
        raise KeyError("a bug")

    monkeypatch.setattr(registry, "solve_problem", broken)
    for argv in (["solve", "p66-best-lag"], ["--debug", "solve", "p66-best-lag"]):
        code, _, err = run_cli(*argv)
        assert code == 3 and "internal error: KeyError" in err
        assert ("Traceback" in err) == ("--debug" in argv)

    def numerical(problem):
        raise SolverError("p66-best-lag: numerical failure (LinAlgError: SVD did not converge)")

    monkeypatch.setattr(registry, "solve_problem", numerical)
    code, _, err = run_cli("--debug", "solve", "p66-best-lag")
    assert code == 1 and "Traceback" in err


def test_library_warnings_only_with_verbose(run_cli, monkeypatch):
    """A UserWarning raised inside a solve (python-control's 'Convergence was not reached'
    from control.place, say) is shown with --verbose only."""
    import warnings

    from redesign.problems.registry import kind_module

    module = kind_module("min-spectral-radius")
    original = module.solve

    def noisy(problem):
        warnings.warn("Convergence was not reached after maxiter iterations", UserWarning)
        return original(problem)

    monkeypatch.setattr(module, "solve", noisy)
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        code, _, err = run_cli("solve", "p66-best-lag")
    assert code == 0 and not [w for w in seen if "Convergence" in str(w.message)]
    with pytest.warns(UserWarning, match="Convergence was not reached"):
        assert run_cli("--verbose", "solve", "p66-best-lag")[0] == 0


def test_a_named_pipe_with_no_reader_is_refused(run_cli, tmp_path, monkeypatch):
    import os

    from redesign import outputs

    monkeypatch.setattr(outputs, "PIPE_READER_WAIT", 0.2)  # the wait, shortened: no reader comes
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    code, _, err = run_cli("export", "p66-best-lag", "-o", str(fifo))
    assert code == 2 and "a named pipe with no reader" in err


def test_a_pipe_with_a_reader_gets_the_export(run_cli, tmp_path):
    """A reader that opens the pipe while the export starts (within the 2 s wait) gets it."""
    import os
    import threading

    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(open(fifo, "rb").read()))
    reader.start()
    code, _, err = run_cli("export", "p66-best-lag", "-o", str(fifo), "--format", "csv")
    reader.join(10)
    assert code == 0, err
    assert got and b"p66-best-lag" in got[0]


@pytest.mark.parametrize("existing", ["my notes, do not lose\n", "a,b\n1,2\n"])
def test_sweep_refuses_a_file_that_is_not_a_sweep(run_cli, tmp_path, existing):
    notes = tmp_path / "notes.csv"
    notes.write_text(existing)
    link = tmp_path / "link.csv"
    link.symlink_to(notes)
    for target in (notes, link):
        code, _, err = run_cli("sweep", "p66-best-lag", "--grid", "model.tau_e=0.05:0.3:2",
                               "-o", str(target))
        assert code == 2 and "not a sweep output" in err
    assert notes.read_text() == existing


def test_sweep_refuses_a_sweep_of_another_grid(run_cli, tmp_path):
    out = tmp_path / "sweep.csv"
    assert run_cli("sweep", "p66-best-lag", "--grid", "model.tau_e=0.05:0.3:2", "-o",
                   str(out))[0] == 0
    before = out.read_text()
    code, _, err = run_cli("sweep", "p66-best-lag", "--grid", "model.delta_d=0:0.3:2", "-o",
                           str(out))
    assert code == 2 and "holds a sweep over model.tau_e, not model.delta_d" in err
    assert out.read_text() == before


@pytest.mark.parametrize("argv, message", [
    (["export", "p66-best-lag", "-o", ""], "empty output path"),
    (["solve", "p66-best-lag", "--jobs", "0"], "--jobs: must be an integer >= 1"),
    (["verify", "p66-best-lag", "--jobs", "-1"], "--jobs: must be an integer >= 1"),
])
def test_empty_paths_and_job_counts_are_bad_input(run_cli, argv, message):
    code, out, err = run_cli(*argv)
    assert code == 2 and message in err and out == ""


def test_solve_out_needs_an_existing_parent(run_cli, tmp_path):
    code, _, err = run_cli("solve", "p66-best-lag", "--out", str(tmp_path / "nod" / "sub"))
    assert code == 2 and "does not exist" in err
    assert not (tmp_path / "nod").exists()
    assert run_cli("solve", "p66-best-lag", "--out", str(tmp_path / "new"))[0] == 0
    assert (tmp_path / "new" / "p66-best-lag.json").exists()


def test_sampling_periods_beyond_the_time_limit_are_bad_input(run_cli):
    for argv in (["show", "dc-motor-delay-radius", "--set", "model.zoh={T=1e308, delay=0}"],
                 ["show", "dc-motor-delay-radius", "--set",
                  "model.zoh={T=9223372036854775807, delay=0}"],
                 ["solve", "dc-motor-lqr", "--set", "model.dt=1e308"]):
        code, _, err = run_cli(*argv)
        assert code == 2 and "10000" in err and err.count("\n") == 1


def test_huge_entries_are_judged_uncontrollable_to_working_precision(run_cli, tmp_path):
    path = write(tmp_path, "huge", kind="pole-placement", B="[[0], [0], [10.0]]",
                 design="poles = [[-1, 0], [-2, 0], [-3, 0]]")
    text = open(path).read().replace("[[0, 1, 0], [0, -0.5, 2.0], [0, -4.0, -20.0]]",
                                     "[[0, 1e308, 0], [0, -0.5, 2], [0, -4, -1e308]]")
    open(path, "w").write(text)
    code, _, err = run_cli("solve", path)
    assert code == 2 and "not controllable to working precision" in err


def test_a_stopped_pool_does_not_print_its_pipe_errors(capfd):
    """After pool_map's shutdown, an OSError of the pool's feeder (EBADF on a closed pipe,
    what one Ctrl-C in 26 printed as a traceback) is not reported; other errors are."""
    from concurrent.futures import ProcessPoolExecutor

    from redesign.parallel import _stop

    pool = ProcessPoolExecutor(max_workers=1)
    pool.submit(abs, -1).result()
    queue = pool._call_queue
    _stop(pool)
    try:  # as in the feeder thread: reported while the exception is handled
        raise OSError(9, "Bad file descriptor")
    except OSError as exc:
        queue._on_queue_feeder_error(exc, None)
    assert "Traceback" not in capfd.readouterr().err
    try:
        raise ValueError("not a shutdown error")
    except ValueError as exc:
        queue._on_queue_feeder_error(exc, None)
    assert "not a shutdown error" in capfd.readouterr().err
