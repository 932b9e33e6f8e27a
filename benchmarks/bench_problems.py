"""Time of every named problem's solve (with its verification), one BLAS thread, one core.

The baseline is the same solve with the BLAS's default thread count, so the
ratio says what limiting the threads buys on this machine. Prints a table and
with ``--write`` replaces the section "Named problems" of docs/performance.md
(machine, versions, date), so that the figures there come from this script.

Every solve and every CLI target is timed ``--repeat`` times (default 3) and the
fastest run is reported, the usual way to read a benchmark on a machine whose
speed varies (this one's: a fixed pure-Python loop, :func:`machine_speed`, took
0.24 to 0.40 s within one hour); the loop's time before and after is printed
with the figures, and the CLI targets' slowest run beside the fastest.

Run: ``python benchmarks/bench_problems.py [--write] [--baseline] [--repeat N]``
"""

import argparse
import datetime
import os
import platform
import time

#: Solves timed besides the named problems: label -> (problem, overrides).
VARIANTS = {
    "p66-min-spectral-radius, 3 variables (+ TAUROD in [0.5, 3] s)": (
        "p66-min-spectral-radius",
        {"design.variables": ["lag_over_taurod", "tau_th", "taurod"],
         "design.bounds": {"lag_over_taurod": [-1.5, 1.5], "tau_th": [0.0, 1.0],
                           "taurod": [0.5, 3.0]}}),
}
#: Targets of issue 15 (s, one solve with its verification, one process).
TARGETS = {"p66-min-spectral-radius, 3 variables (+ TAUROD in [0.5, 3] s)": 1.5}
#: Targets of the CLI's wall time on all cores (s): command -> target.
CLI_TARGETS = {"solve lst-optimal-h-weighting": 6.0, "solve --all": 20.0,
               "verify --all": 15.0}


def machine_speed(repeat=5):
    """Seconds of a fixed pure-Python loop (3e6 multiply-adds), the fastest of ``repeat``:
    how fast this machine is at the moment of the figures."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        total = 0
        for i in range(3_000_000):
            total += i * i
        best = min(best, time.perf_counter() - t0)
    return best


def timed_cli(command):
    """Wall time (s) of ``redesign --quiet <command>`` in a fresh process, all cores."""
    import subprocess
    import sys
    import tempfile

    extra = ["--out", tempfile.mkdtemp()] if command.startswith("solve") else []
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "redesign", "--quiet", *command.split(), *extra],
                   check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def timed_round(names, one_thread):
    """:func:`timed_solves` of ``names`` in a fresh interpreter: its caches (remembered
    simulations, sampled responses, built NLPs) start empty, as in a user's process."""
    import json
    import subprocess
    import sys

    out = subprocess.run([sys.executable, __file__, "--round", "one" if one_thread else "default",
                          *names], check=True, capture_output=True, text=True).stdout
    return {name: tuple(value) for name, value in json.loads(out.splitlines()[-1]).items()}


def timed_solves(names):
    """{label: (s, status)} of each name, or of each label of :data:`VARIANTS`, each
    solve in this one process (``REDESIGN_JOBS=1``: no worker processes for its rows)."""
    from redesign.api import load
    from redesign.parallel import JOBS_ENV
    from redesign.problems import load_problem
    from redesign.problems.registry import solve_problem

    os.environ[JOBS_ENV] = "1"
    out = {}
    for name in names:
        problem = load(*VARIANTS[name]) if name in VARIANTS else load_problem(name)
        t0 = time.perf_counter()
        result = solve_problem(problem)
        out[name] = (time.perf_counter() - t0, result.status)
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", action="store_true", help="update docs/performance.md")
    parser.add_argument("--baseline", action="store_true",
                        help="also time every solve with the default BLAS threads")
    parser.add_argument("--repeat", type=int, default=3,
                        help="runs of each solve and CLI target (the fastest is reported)")
    parser.add_argument("--round", choices=["one", "default"], help=argparse.SUPPRESS)
    parser.add_argument("names", nargs="*", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.round:  # one round of solves in this fresh process (see timed_round)
        import json

        from threadpoolctl import threadpool_limits

        timed_solves(args.names[:1])  # first imports outside the figures
        with threadpool_limits(limits=1 if args.round == "one" else None):
            print(json.dumps(timed_solves(args.names)))
        return
    import numpy as np
    import scipy

    from redesign.problems import problem_names

    names = problem_names() + list(VARIANTS)
    speed_before = machine_speed()
    repeat = max(1, args.repeat)

    def fastest(runs):
        return {name: min((run[name] for run in runs), key=lambda item: item[0])
                for name in names}

    base = None
    if args.baseline:
        base = fastest([timed_round(names, False) for _ in range(repeat)])
    one = fastest([timed_round(names, True) for _ in range(repeat)])
    lines = [f"Measured {datetime.date.today().isoformat()} by `python benchmarks/bench_problems.py"
             f"{' --baseline' if base else ''} --write` on {platform.machine()} with "
             f"{os.cpu_count()} cores, Python {platform.python_version()}, numpy "
             f"{np.__version__}, scipy {scipy.__version__}: wall time of one solve with its "
             f"verification, serial in one process (no worker processes), the fastest of "
             f"{repeat} rounds, each round in a fresh process.", ""]
    head = "| problem | status | one BLAS thread, s |"
    if base:
        head += " default threads, s (baseline) | ratio |"
    lines += [head, "|---|---|---:|" + ("---:|---:|" if base else "")]
    for name in names:
        t, status = one[name]
        row = f"| `{name}` | {status} | {t:.2f} |"
        if base:
            row += f" {base[name][0]:.2f} | {base[name][0] / t:.1f}x |"
        lines.append(row)
    total = sum(t for name, (t, _) in one.items() if name not in VARIANTS)
    lines += ["", f"All {len(names) - len(VARIANTS)} named problems: {total:.1f} s serial "
              f"(`redesign solve --all` adds the exports)."]
    for name, target in TARGETS.items():
        t = one[name][0]
        lines.append(f"- target `{name}` <= {target:g} s: {t:.2f} s, "
                     f"{'met' if t <= target else 'not met'}")
    os.environ.pop("REDESIGN_JOBS", None)  # the CLI as a user runs it: every core
    for command, target in CLI_TARGETS.items():
        runs = [timed_cli(command) for _ in range(max(1, args.repeat))]
        t = min(runs)
        what = "exports included" if command.startswith("solve") else "references checked"
        lines.append(f"- target `redesign {command}` <= {target:g} s (wall, a fresh process on "
                     f"all {os.cpu_count()} cores, {what}): {t:.1f} s (fastest of {len(runs)}; "
                     f"slowest {max(runs):.1f} s), {'met' if t <= target else 'not met'}")
    lines += ["", f"Machine speed (`machine_speed`, a fixed pure-Python loop): "
              f"{speed_before:.3f} s before the solves, {machine_speed():.3f} s after the CLI "
              "runs."]
    section = "\n".join(lines)
    print(section)
    if args.write:
        from perfdoc import write_section

        print(f"\nwrote {write_section('bench_problems', 'Named problems', section)}")


if __name__ == "__main__":
    main()
