"""Faults, limits and bad input: output paths, wrong answers, budgets, interrupts, input discipline.

Each test reproduces one way the tool used to clobber a file, hang, crash
(exit 3) or claim a wrong ``optimal``, and asserts the fixed behaviour.
"""

import json
import os
from pathlib import Path
import signal
import stat
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from redesign.outputs import open_output, output_target

PYTHON = sys.executable
ROOT = os.geteuid() == 0 if hasattr(os, "geteuid") else False


def _drop_capabilities():
    """In the child, before exec: empty the capability bounding set (PR_CAPBSET_DROP).

    Root then keeps its uid (and its interpreter, which may live under /root)
    but loses CAP_DAC_OVERRIDE: permission bits bind it as they bind any user.
    """
    import ctypes

    libc = ctypes.CDLL(None, use_errno=True)
    for cap in range(64):
        libc.prctl(24, cap, 0, 0, 0)


def cli_unprivileged(*argv, timeout=120):
    """``python -m redesign`` in a subprocess without root's permission override."""
    return subprocess.run([PYTHON, "-m", "redesign", *argv], capture_output=True, text=True,
                          timeout=timeout, preexec_fn=_drop_capabilities if ROOT else None)


def device_node(tmp_path):
    """A character device equal to /dev/null in tmp_path (root), else /dev/null itself.

    Without the privilege to make a node the user cannot replace /dev/null either,
    so the test is as strict and harmless both ways.
    """
    path = tmp_path / "null"
    try:
        os.mknod(path, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    except PermissionError:
        return Path("/dev/null")
    return path


# ---- output paths ---------------------------------------------------------------------------

def test_device_is_written_not_replaced(run_cli, tmp_path):
    device = device_node(tmp_path)
    before = os.stat(device)
    code, out, err = run_cli("export", "p66-best-lag", "-o", str(device))
    assert code == 0, err
    assert f"wrote {device}" in out
    after = os.stat(device)
    assert stat.S_ISCHR(after.st_mode) and after.st_ino == before.st_ino
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [device.name] if device.parent == tmp_path else [])


def test_full_device_is_one_line_exit_2(run_cli):
    code, _, err = run_cli("export", "p66-best-lag", "-o", "/dev/full")
    assert code == 2 and "No space left on device" in err and len(err.splitlines()) == 1
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)


def test_fifo_is_written_directly(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    received = []
    reader = threading.Thread(target=lambda: received.append(fifo.read_text()))
    reader.start()
    with open_output(fifo) as handle:
        handle.write("through the pipe\n")
    reader.join(timeout=10)
    assert received == ["through the pipe\n"]
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)


def test_symlink_is_followed_and_kept(run_cli, tmp_path):
    target = tmp_path / "target.json"
    link = tmp_path / "link.json"
    link.symlink_to(target.name)
    code, _, _ = run_cli("export", "p66-best-lag", "-o", str(link))
    assert code == 0
    assert link.is_symlink() and json.loads(target.read_text())["problem"] == "p66-best-lag"


@pytest.mark.parametrize("make, message", [
    (lambda d: d, "is a directory"),
    (lambda d: d / "missing" / "x.json", "does not exist"),
])
def test_bad_output_path_is_exit_2_before_solving(run_cli, tmp_path, make, message):
    code, out, err = run_cli("export", "p66-best-lag", "-o", str(make(tmp_path)))
    assert code == 2 and message in err and len(err.splitlines()) == 1
    assert out == ""


def test_unwritable_directory_is_exit_2(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    try:
        done = cli_unprivileged("export", "p66-best-lag", "-o", str(locked / "x.json"))
        assert done.returncode == 2, done.stderr
        assert "not writable" in done.stderr and len(done.stderr.splitlines()) == 1
        assert list(locked.iterdir()) == []
    finally:
        locked.chmod(0o755)


def test_new_file_mode_follows_umask_and_existing_mode(tmp_path):
    old = os.umask(0o027)
    try:
        fresh = tmp_path / "fresh.txt"
        with open_output(fresh) as handle:
            handle.write("x")
        assert stat.S_IMODE(os.stat(fresh).st_mode) == 0o640
        kept = tmp_path / "kept.txt"
        kept.write_text("old")
        kept.chmod(0o604)
        with open_output(kept) as handle:
            handle.write("new")
        assert stat.S_IMODE(os.stat(kept).st_mode) == 0o604 and kept.read_text() == "new"
    finally:
        os.umask(old)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fresh.txt", "kept.txt"]


def test_failed_write_keeps_the_old_file_and_no_temporary(tmp_path):
    path = tmp_path / "a.txt"
    path.write_text("old")
    with pytest.raises(RuntimeError):
        with open_output(path) as handle:
            handle.write("half")
            raise RuntimeError("interrupted")
    assert path.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["a.txt"]


def test_dash_is_stdout(run_cli):
    code, out, _ = run_cli("export", "p66-best-lag", "--format", "toml", "-o", "-")
    assert code == 0 and out.startswith('schema = "redesign-export/1"\nproblem = "p66-best-lag"')


def test_sweep_output_must_be_a_regular_file(run_cli):
    code, _, err = run_cli("sweep", "p66-best-lag", "--grid", "model.tau_e=0.05:0.1:2",
                           "-o", "/dev/null")
    assert code == 2 and "must end in .csv or .parquet" in err
    assert output_target("/dev/null")[0] == "stream"


def test_out_dir_that_is_a_file_is_exit_2(run_cli, tmp_path):
    blocker = tmp_path / "out"
    blocker.write_text("not a directory")
    code, _, err = run_cli("solve", "p66-best-lag", "--out", str(blocker))
    assert code == 2 and "not a directory" in err and blocker.read_text() == "not a directory"


# ---- wrong answers --------------------------------------------------------------------------

@pytest.mark.parametrize("override", ["design.T_range=[0.5, 1.0]",
                                      "design.G=[-5758.35, -1371.02, 0, 0]"])
def test_sampling_period_unsafe_at_the_lower_end_is_no_safe_T(override):
    from redesign.problems import load_problem
    from redesign.problems.registry import solve_problem

    result = solve_problem(load_problem("lst-sampling-period", [override, "design.simulate=false"]))
    assert result.status == "infeasible"
    assert result.message.startswith("no safe T in")
    assert "T_max" not in result.gains
    assert all(c["passed"] for c in result.verification) and result.verification


@pytest.mark.parametrize("name, override, bound", [
    ("p66-best-lag", "design.bounds={lag_over_taurod=[0.1, 0.12]}", 0.12),
    ("p66-min-spectral-radius", "design.bounds.lag_over_taurod=[0.1, 0.2]", 0.2),
])
def test_optimum_on_a_bound_is_optimal_with_the_bound_named(name, override, bound):
    from redesign.problems import load_problem
    from redesign.problems.registry import solve_problem

    result = solve_problem(load_problem(name, [override]))
    assert result.status == "optimal", result.message
    assert "lag_over_taurod at its upper bound" in result.message
    # 1e-8 of the box width: IPOPT's bound push leaves the variable that close to it
    assert result.gains["lag_over_taurod"] == pytest.approx(bound, abs=1e-8)
    assert result.certificate["active_bounds"][0]["bound"] == "upper"


def test_unstable_box_says_so():
    from redesign.problems import load_problem
    from redesign.problems.registry import solve_problem

    result = solve_problem(load_problem("p66-min-spectral-radius", [
        "design.bounds.lag_over_taurod=[1.2, 1.5]", "design.bounds.tau_th=[0.8, 1.0]"]))
    assert result.objective["value"] > 1.0
    assert "no point of the box is stable" in result.message
    assert result.certificate["stable"] is False


# ---- exit 3 from valid input ----------------------------------------------------------------

@pytest.mark.parametrize("argv, codes", [
    (["lst-lqr", "--set", "design.q=[0, 1e4, 1, 1]"], {1}),  # theta_V unpenalised: pole at 0
    (["lst-lqr-sweep", "--set", "design.r=2000000"], {0}),
    (["lst-region-placement", "--set", "design.region={alpha=0.0, zeta=0.69993, radius=600}"],
     {0}),
    (["lst-pole-placement", "--set", "design.poles=[[-1,0],[-1,0],[-1,0],[-1,0]]",
      "--set", "design.cases=[]"], {0}),
    # the float64 gain puts the fourfold pole at 0 on a circle of radius 7e-3, two
    # poles in the right half-plane: not the target (issue 30: absolute errors near 0)
    (["lst-pole-placement", "--set", "design.poles=[0,0,0,0]", "--set", "design.cases=[]"],
     {1}),
    (["ch5-double-integrator-h-bounds", "--set", "design.G0=[0,0]"], {1}),
    (["ch5-double-integrator-h-bounds", "--set", "design.T=1e-300"], {1}),
])
def test_former_internal_errors_end_cleanly(run_cli, argv, codes):
    code, _, err = run_cli("solve", *argv)
    assert code in codes, err
    assert "internal error" not in err


def test_step_metrics_of_a_loop_that_does_not_settle_are_nan():
    from redesign.analysis.response import step_metrics

    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    metrics = step_metrics(A, B, np.array([[0.0, 1.0]]), 1.0)  # a pole stays at s = 0
    assert all(np.isnan(v) for v in metrics.values())
    metrics = step_metrics(A, B, np.array([[1.0, 2.0]]), 1.0)  # (s + 1)^2: no overshoot
    assert metrics["final"] == pytest.approx(1.0, rel=1e-12)
    # the 10-90 % rise time of (s+1)^-2 is 3.3579 s (t e^-t solved); 1e-2: the time grid
    assert metrics["rise_time_s"] == pytest.approx(3.3579, rel=1e-2)
    assert metrics["overshoot_pct"] == 0.0


def test_repeated_poles_are_placed_exactly():
    from redesign.design.placement import place_poles, pole_set_distance, pole_tolerance
    from redesign.models import get_model

    model = get_model("lst")
    A, B = model.state_space(model.validate({}))
    target = [-1.0] * 4
    G, _ = place_poles(A, B, target)
    achieved = np.linalg.eigvals(A - B @ G)
    coefficients = np.real(np.poly(A - B @ G))
    np.testing.assert_allclose(coefficients, [1, 4, 6, 4, 1], rtol=0, atol=1e-6)
    assert pole_set_distance(achieved, target) <= pole_tolerance(target, 1e-9)


# ---- budgets and limits ---------------------------------------------------------------------

def test_simulation_stops_at_its_budget():
    from redesign.models.lst import friction_sim
    from redesign.problems import load_problem

    problem = load_problem("lst-sampling-period")
    t0 = time.perf_counter()
    sim = friction_sim.simulate(problem.model_params, [0.0, 1371.02, 0.0, 0.0],
                                problem.design["gamma"], samplers=2, T=0.3, t_end=60,
                                theta_v0=5e-8, budget=5000)
    assert sim.stopped == "budget" and friction_sim.outcome(sim, 5e-8) == "undetermined"
    assert time.perf_counter() - t0 < 30  # 5000 evaluations, not the 400 s of old


def test_simulation_keeps_at_most_the_point_budget():
    from redesign.models.lst import friction_sim
    from redesign.limits import BUDGETS
    from redesign.problems import load_problem

    problem = load_problem("lst-simulate")
    G = [5758.35, 1371.02, 0.0, 0.0]
    sim = friction_sim.simulate(problem.model_params, G, 1.38e5, t_end=0.01, theta_v0=5e-8,
                                points=10 ** 9)
    assert len(sim.t) <= BUDGETS["simulation_points"] + 1


@pytest.mark.parametrize("argv, message", [
    (["sweep", "p66-best-lag", "--grid", "model.tau_e=0.05:0.3:1000", "--grid",
      "model.delta_d=0:0.3:1000", "-o", "{tmp}/s.csv"], "a sweep has at most"),
    (["solve", "p66-lag-sweep", "--set", "design.step=3e-6"], "design.step: gives more than"),
    (["solve", "lst-lqr-sweep", "--set", "design.rows=" + str([[1, 1]] * 1001)],
     "design.rows: has 1001 entries"),
    (["solve", "lst-limit-cycle", "--set", "design.gammas=" + str([1e5] * 1001)],
     "design.gammas: has 1001 entries"),
])
def test_work_beyond_the_limits_is_exit_2(run_cli, tmp_path, argv, message):
    code, _, err = run_cli(*[a.replace("{tmp}", str(tmp_path)) for a in argv])
    assert code == 2 and message in err and len(err.splitlines()) == 1


def test_long_limit_cycle_simulation_ends(run_cli):
    # 100 s used to fail in scipy's event location once the motion had died out, and
    # with some BLAS kernels to chatter on rounding noise until the budget ("undetermined")
    code, out, err = run_cli("solve", "lst-limit-cycle", "--set",
                             "design.simulate={t_end=100, theta_v0=[1e-10]}")
    assert code == 0, err
    assert "theta_V(0) = 1e-10: decays" in out


# ---- input discipline -----------------------------------------------------------------------

def test_file_name_and_problem_name_follow_one_rule(run_cli, tmp_path):
    from redesign.problems import problems_dir

    text = (problems_dir() / "p66-best-lag.toml").read_text()
    path = tmp_path / "other-name.toml"
    path.write_text(text)
    code, _, err = run_cli("solve", str(path))
    assert code == 2 and "name: must equal the file name 'other-name'" in err


@pytest.mark.parametrize("value", ['model.tau_e=0.1\nignored = "x"', "model.tau_e=0.1 # note",
                                   "model.tau_e=0.1,", "model.tau_e=0.1 0.2"])
def test_override_is_exactly_one_value(run_cli, value):
    code, _, err = run_cli("show", "p66-best-lag", "--set", value)
    assert code == 2 and len(err.splitlines()) == 1


def test_error_lines_are_short_and_printable(run_cli):
    code, _, err = run_cli("show", "p66-best-lag", "--set", "model.tau_e='" + "x" * 10 ** 6 + "'")
    assert code == 2 and len(err) < 600 and len(err.splitlines()) == 1
    code, _, err = run_cli("show", "p66-best-lag", "--set", "design.\x1b[31m=1")
    assert code == 2 and "\x1b" not in err and len(err.splitlines()) == 1


# ---- interrupts and processes ---------------------------------------------------------------

def _children(pid):
    """Pids whose parent is ``pid`` (from /proc)."""
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(entry.name))
    return out


def _alive(pid):
    try:
        state = (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _default_interrupt():
    """SIGINT as a terminal's foreground job has it: a test run started in the background
    by a shell (``cmd &``) ignores SIGINT, its children inherit that, and Python then
    keeps ignoring it."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start_sweep(tmp_path):
    output = tmp_path / "s.csv"
    process = subprocess.Popen(
        [PYTHON, "-m", "redesign", "sweep", "p66-best-lag", "--grid",
         "model.tau_e=0.05:0.3:41", "--grid", "model.delta_d=0:0.3:31", "--jobs", "2",
         "-o", str(output)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        start_new_session=True, preexec_fn=_default_interrupt)
    journal = Path(str(output) + ".journal.jsonl")
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not (journal.exists() and journal.stat().st_size):
        time.sleep(0.1)
    assert journal.exists(), "the sweep wrote no row in 60 s"
    workers = _children(process.pid)
    while time.monotonic() < deadline and not workers:  # listed late on a loaded machine
        time.sleep(0.05)
        workers = _children(process.pid)
    return process, output, journal, workers


@pytest.mark.slow
def test_ctrl_c_stops_a_sweep_at_once_and_keeps_its_rows(tmp_path):
    process, output, journal, workers = _start_sweep(tmp_path)
    assert workers
    os.killpg(process.pid, signal.SIGINT)  # what the terminal does: the whole group
    t0 = time.monotonic()
    _, err = process.communicate(timeout=30)
    assert time.monotonic() - t0 < 5
    # progress lines of the log may come first; the interrupt is one line, no traceback
    assert process.returncode == 130 and err.strip().splitlines()[-1] == "redesign: interrupted"
    assert "Traceback" not in err
    rows = journal.read_text().splitlines() + (
        output.read_text().splitlines()[1:] if output.exists() else [])
    assert rows
    time.sleep(0.5)
    assert not any(_alive(pid) for pid in workers)


@pytest.mark.slow
def test_workers_do_not_outlive_a_killed_sweep(tmp_path):
    process, _, _, workers = _start_sweep(tmp_path)
    assert workers
    process.kill()
    process.wait(timeout=10)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and any(_alive(pid) for pid in workers):
        time.sleep(0.1)
    assert not any(_alive(pid) for pid in workers)


def test_simulation_cut_by_its_budget_fails_the_result(run_cli, monkeypatch):
    from redesign.limits import BUDGETS

    monkeypatch.setitem(BUDGETS, "simulation_evaluations", 5000)  # the default takes seconds
    code, out, _ = run_cli("solve", "lst-simulate", "--set",
                           "design.cases=[{label = 'a', G = [5758.35, 1371.02, 0, 0], "
                           "samplers = 2, T = 0.25, theta_v0 = 5e-8, t_end = 1e4}]",
                           "--set", "design.plot=['a']")
    assert code == 1
    assert "[FAIL] every simulation ran to its end within the work budget" in out


def test_interrupted_solve_is_one_line_exit_130(run_cli, monkeypatch):
    import redesign.cli

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(redesign.cli, "_solve", interrupted)
    for argv in (["solve", "p66-best-lag"], ["export", "p66-best-lag"]):
        code, out, err = run_cli(*argv)
        assert code == 130 and err == "redesign: interrupted\n" and out == ""


def test_solver_chatter_only_with_verbose():
    """CasADi's NaN warnings (printed by C++ to stderr) appear only with REDESIGN_VERBOSE."""
    code = ("import casadi\nfrom redesign.design.nlp import ipopt_solver\n"
            "x = casadi.SX.sym('x')\n"
            "s = ipopt_solver('t', {'x': x, 'f': casadi.log(x) ** 2 + x, 'g': casadi.sqrt(x)})\n"
            "s(x0=-1.0, lbx=-2, ubx=2, lbg=0, ubg=10)\n")
    env = {k: v for k, v in os.environ.items() if k != "REDESIGN_VERBOSE"}
    quiet = subprocess.run([PYTHON, "-c", code], capture_output=True, text=True, env=env)
    loud = subprocess.run([PYTHON, "-c", code], capture_output=True, text=True,
                          env={**env, "REDESIGN_VERBOSE": "1"})
    assert quiet.returncode == 0 and "NaN detected" not in quiet.stderr
    assert "NaN detected" in loud.stderr
