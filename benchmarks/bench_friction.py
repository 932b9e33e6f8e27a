"""The friction simulations with the compiled segment kernel against scipy's LSODA.

Every run of ``redesign.models.lst.friction_sim.run`` is a Python loop over
segments (sampling instants, gimbal-rate reversals), each integrated by
``friction_kernel.segment``. The baseline is the same loop with each segment
given to ``scipy.integrate.solve_ivp`` (LSODA, the terminal rate-reversal event,
dense output on the grid), the route the kernel replaced: only the segment
integrator differs. Both are timed on the simulations of the named problems
(``lst-simulate``'s 19 cases, ``lst-sampling-period``'s four 60-s runs,
``lst-limit-cycle``'s two), one thread, after a warm-up that loads the kernel.

Prints, per group: seconds for the kernel and the baseline, the speed-up, and the
largest difference of theta_G between the two (relative to its largest value in
the run), then the one-off costs of a process (importing numba, loading the
cached kernel). With ``--write`` replaces the section "Friction simulations" of
docs/performance.md.

Run: ``python benchmarks/bench_friction.py [--repeat 3] [--write]``
"""

import datetime
import os
import platform
import subprocess
import sys
import time
from unittest import mock

import numpy as np


def scipy_segment(y, t, t_end, d, P, q, gamma, t0, rtol, atol, limit, grid, out, budget):
    """``friction_kernel.segment``'s contract, by solve_ivp's LSODA (the baseline)."""
    from scipy.integrate import solve_ivp

    from redesign.analysis import friction_kernel as kernel

    calls = [0]

    def rhs(_, yy):
        calls[0] += 1
        dy = np.empty(6)
        dy[:5] = P @ yy + q
        dy[5] = gamma * (t0 - d * yy[5]) ** 2 * yy[3]
        return dy

    def event(_, yy):
        return d * yy[3]
    event.terminal, event.direction = True, -1
    try:
        sol = solve_ivp(rhs, (t, t_end), y, method="LSODA", rtol=rtol, atol=atol,
                        events=event, dense_output=True)
    except ValueError:  # no sign change found at rounding level: treat as a reversal here
        return kernel.EVENT, t, 0, calls[0]
    if not np.all(np.isfinite(sol.y)) or np.abs(sol.y[0]).max() > limit:
        return kernel.DIVERGED, t, 0, calls[0]
    t_stop = float(sol.t[-1])
    filled = int(np.count_nonzero(grid <= t_stop))
    if filled:
        out[:filled] = sol.sol(grid[:filled]).T
    y[:] = sol.y[:, -1]
    return (kernel.EVENT if sol.status == 1 else kernel.END), t_stop, filled, calls[0]


def runs():
    """(group, kwargs of friction_sim.run) of the named problems' simulations."""
    from redesign.kinds import friction_simulation as fs
    from redesign.models.lst.limit_cycle import simulation_length
    from redesign.problems import load_problem

    out = []
    problem = load_problem("lst-simulate")
    params = problem.model_params
    for case in problem.design["cases"]:
        G, E = fs.case_gains(case, params)
        out.append(("lst-simulate (19 cases)",
                    dict(params=params, G=G, gamma=case["gamma"], samplers=case["samplers"],
                         T=case["T"], t_end=case["t_end"], theta_v0=case["theta_v0"],
                         chi=fs.STEP * E if case["step"] else 0.0)))
    problem = load_problem("lst-sampling-period")
    d = problem.design
    for T in (0.95 * 0.258138, 1.05 * 0.258138):
        for samplers in (1, 2):
            out.append(("lst-sampling-period (4 runs of 60 s)",
                        dict(params=problem.model_params, G=d["G"], gamma=d["gamma"],
                             samplers=samplers, T=T, t_end=60.0, theta_v0=5e-8)))
    problem = load_problem("lst-limit-cycle")
    d = problem.design
    t_end = simulation_length(problem.model_params, d["G"], d["gamma"], 30.0)
    for theta_v0 in (1e-10, 5e-8):
        out.append(("lst-limit-cycle (2 runs)",
                    dict(params=problem.model_params, G=d["G"], gamma=d["gamma"], t_end=t_end,
                         theta_v0=theta_v0, points=max(4001, int(200 * t_end)))))
    return out


def timed(items, repeat):
    """Fastest of ``repeat`` rounds of each run (s), and the last round's simulations."""
    from redesign.models.lst import friction_sim

    best, sims = np.full(len(items), np.inf), []
    for _ in range(repeat):
        sims = []
        for i, kw in enumerate(items):
            t0 = time.perf_counter()
            sims.append(friction_sim.run(**kw))
            best[i] = min(best[i], time.perf_counter() - t0)
    return best, sims


def startup():
    """Seconds to import numba, then to load the cached kernel, in a fresh process."""
    code = ("import time; t = time.perf_counter(); import numba; a = time.perf_counter() - t; "
            "t = time.perf_counter(); import numpy as np; "
            "from redesign.analysis import friction_kernel as k; "
            "k.derivative(np.zeros(6), np.zeros((5, 6)), np.zeros(5), 1.0, 0.1, 1.0, "
            "np.empty(6)); k.segment(np.zeros(6), 0.0, 1.0, 1.0, np.zeros((5, 6)), "
            "np.zeros(5), 1.0, 0.1, 1e-9, np.ones(6), 1.0, np.ones(1), np.empty((1, 6)), 100); "
            "print(a, time.perf_counter() - t)")
    text = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True).stdout.split()
    return float(text[0]), float(text[1])


def measure(repeat):
    from redesign.analysis import friction_kernel
    from redesign.parallel import limit_blas_threads

    limit_blas_threads()
    items = runs()
    groups = {}
    for group, kw in items:
        groups.setdefault(group, []).append(kw)
    timed([items[0][1]], 1)  # load the kernel
    rows = []
    for group, kws in groups.items():
        fast, ours = timed(kws, repeat)
        with mock.patch.object(friction_kernel, "segment", scipy_segment):
            slow, theirs = timed(kws, max(1, repeat - 1))
        # LSODA's rounding noise at rest can chatter until the restart budget
        both = [i for i, b in enumerate(theirs) if b.stopped != "budget"]
        diff = max(_difference(ours[i], theirs[i]) for i in both)
        rows.append((group, fast[both].sum(), slow[both].sum(), diff, len(kws) - len(both)))
    return rows, startup()


def _difference(a, b):
    """Largest |theta_G| difference on the common instants, over the run's largest |theta_G|."""
    t = np.intersect1d(a.t, b.t)
    ya = np.interp(t, a.t, a.signals["theta_g"])
    yb = np.interp(t, b.t, b.signals["theta_g"])
    return float(np.abs(ya - yb).max() / max(np.abs(ya).max(), 1e-300))


def report(rows, start, repeat):
    import numba
    import scipy

    lines = [f"Measured {datetime.date.today().isoformat()} by `python benchmarks/bench_friction.py "
             f"--repeat {repeat} --write` on {platform.machine()} with {os.cpu_count()} cores, "
             f"Python {platform.python_version()}, numpy {np.__version__}, scipy "
             f"{scipy.__version__}, numba {numba.__version__}, one BLAS thread; the fastest "
             "of the rounds, the kernel already loaded.",
             "",
             "| simulations | compiled kernel, s | baseline: solve_ivp LSODA per segment, s | "
             "speed-up | largest theta_G difference | runs left out |",
             "|---|---:|---:|---:|---:|---:|"]
    for group, fast, slow, diff, out in rows:
        lines.append(f"| {group} | {fast:.3f} | {slow:.2f} | {slow / fast:.0f}x | {diff:.1e} "
                     f"| {out} |")
    lines += ["", "Runs left out: those the baseline did not finish, its rounding noise at rest "
              "chattering until the restart budget (`simulation_segments`); the times and "
              "differences are over the other runs.",
              "", f"A fresh process pays {start[0]:.2f} s to import numba and {start[1]:.2f} s "
              "to load the cached kernel before its first run."]
    return "\n".join(lines)


def main():
    from perfdoc import command_line

    command_line(__doc__.splitlines()[0], "bench_friction", "Friction simulations",
                 lambda args: report(*measure(args.repeat), args.repeat), repeat=3)

if __name__ == "__main__":
    main()
