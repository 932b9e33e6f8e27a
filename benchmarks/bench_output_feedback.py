"""Speed of the output-feedback search against a small solve, as a user runs them.

1. ``redesign solve`` of a damped two-mass spring (force on mass 1, y = x2, state
   feedback poles -1 .. -4; kind ``output-feedback``, a user's problem file written to
   a temporary folder) against ``redesign solve dc-motor-lqr``, each a fresh process:
   the target is a ratio of at most 3.
2. One evaluation of the search's objective in process (closed loop as arrays, the
   step response by doubled products) against the same evaluation through
   python-control objects (``control.ss``, ``control.feedback``) and a loop over the
   1000 samples, the route it replaced.

With ``--write`` replaces the section "Output-feedback search" of docs/performance.md.

Run: ``python benchmarks/bench_output_feedback.py [--repeat 3] [--write]``
"""

import datetime
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from perfdoc import command_line

PROBLEM = """name = "two-mass-output-feedback"
title = "Damped two-mass spring, y = x2, output feedback"
kind = "output-feedback"
[model]
name = "state-space"
A = [[0, 1, 0, 0], [-1, -0.1, 1, 0.1], [0, 0, 0, 1], [1, 0.1, -1, -0.1]]
B = [[0], [1], [0], [0]]
C = [[0, 0, 1, 0]]
outputs = ["x2"]
[design]
poles = [[-1, 0], [-2, 0], [-3, 0], [-4, 0]]
"""


def timed_process(argv, repeat):
    """Fastest wall time of ``redesign ARGV`` in fresh processes, s."""
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "redesign", "--quiet", *argv], check=True,
                       stdout=subprocess.DEVNULL)
        best = min(best, time.perf_counter() - t0)
    return best


def evaluation_times(repeat=200):
    """(ours, baseline) seconds of one objective evaluation, and their mismatch values."""
    import control

    import redesign
    from redesign.analysis.response import sampled_step
    from redesign.analysis.sampling import zoh
    from redesign.design import dynamic
    from redesign.kinds.dynamic import POINTS, _objective, mismatch

    problem = redesign.load(PROBLEM_PATH)
    from redesign.kinds.dynamic import _realisation

    (A, B, C, D, dt, G), series, _ = _realisation(problem, lambda s: None)
    poles = [[[-50.0, -80.0, -100.0]]]
    betas = dynamic.betas_from_poles(series, poles)
    sf = np.linalg.eigvals(A - B @ G)
    times = np.linspace(0.0, 10.0 / np.abs(sf.real).min(), POINTS)
    y_sf = sampled_step(A - B @ G, B, (C - D @ G)[:1], times)[:, 0]

    def baseline():
        from scipy.linalg import matrix_balance

        ctrl = dynamic.controller_system(dynamic.controller_elements(series, betas))
        loop = control.feedback(control.ss(A, B, C, D), ctrl, sign=-1)
        M, (scale, _) = matrix_balance(np.asarray(loop.A), permute=False, separate=True)
        b, c = np.asarray(loop.B) / scale[:, None], np.asarray(loop.C)[:1] * scale[None, :]
        phi, gamma = zoh(M, b, float(times[1] - times[0]))
        x, y = np.zeros(M.shape[0]), np.empty(len(times))
        for k in range(len(times)):
            y[k] = c[0] @ x
            x = phi @ x + gamma[:, 0]
        return mismatch(y_sf, y)

    def ours():
        return _objective(A, B, C, D, series, betas, times, y_sf)

    out = []
    for fn in (ours, baseline):
        fn()
        t0 = time.perf_counter()
        for _ in range(repeat):
            value = fn()
        out.append(((time.perf_counter() - t0) / repeat, value))
    return out


def section(args):
    import control
    import scipy

    lqr = timed_process(["solve", "dc-motor-lqr"], args.repeat)
    ours = timed_process(["solve", str(PROBLEM_PATH)], args.repeat)
    (t_ours, v_ours), (t_base, v_base) = evaluation_times()
    return "\n".join([
        f"Measured {datetime.date.today().isoformat()} by `python "
        f"benchmarks/bench_output_feedback.py --repeat {args.repeat} --write` on "
        f"{platform.machine()} with {os.cpu_count()} cores, Python "
        f"{platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}, "
        f"python-control {control.__version__}; the fastest of {args.repeat} fresh "
        "processes.", "",
        "| quantity | ours | baseline | ratio |",
        "|---|---:|---:|---:|",
        f"| `redesign solve` of the damped two-mass spring (output-feedback) | "
        f"{ours:.2f} s | `redesign solve dc-motor-lqr`, {lqr:.2f} s | {ours / lqr:.2f} "
        f"(target <= 3) |",
        f"| one evaluation of the search's objective | {1e3 * t_ours:.2f} ms | "
        f"python-control objects and a loop over the samples, {1e3 * t_base:.2f} ms | "
        f"{t_base / t_ours:.1f}x |", "",
        f"The two evaluations agree to {abs(v_ours - v_base) / v_base:.1e} relative "
        f"(mismatch {v_ours:.6g})."])


if __name__ == "__main__":
    folder = Path(tempfile.mkdtemp())
    PROBLEM_PATH = folder / "two-mass-output-feedback.toml"
    PROBLEM_PATH.write_text(PROBLEM)
    command_line(__doc__.splitlines()[0], "bench_output_feedback", "Output-feedback search",
                 section, repeat=3)
