"""Wall and CPU time of the test suite: the README's test command against one process.

The suite is the README's command, ``python -m pytest`` from the repository root
(two pytest-xdist workers that share the solving of the named problems, the
tests marked ``slow`` left out); the baseline is the same tests in one process
(``-p no:xdist``). The slow end-to-end checks, which ``.ci/run`` runs after the
suite (``python -m pytest -m slow``), are timed as a third row. Without xdist the
fixture of ``tests/conftest.py`` still solves the named problems in a pool on all
cores, so the baseline is one pytest process, not one core. Each run is a
fresh process timed from launch to exit; CPU is the user and system time of it
and its workers. The kernels' disk cache is warm (a fresh installation also
compiles them, once, inside its first run). Prints the table, the slowest tests
of the suite and the machine's speed (``bench_problems.machine_speed``); with
``--write`` replaces the section "Test suite" of docs/performance.md.

Run: ``python benchmarks/bench_suite.py [--baseline 1] [--write]``
"""

import datetime
import os
import platform
import re
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: Target of issue 15 for the suite (s, wall, on all 2 cores).
TARGET_S = 90.0
#: Runs: label -> extra pytest arguments (after ``python -m pytest -q -p no:cacheprovider``).
RUNS = {"`python -m pytest` (the README's suite, 2 workers)": ["--durations=12"],
        "baseline: the same tests without xdist (`-p no:xdist`: one pytest process, "
        "the fixture solving the named problems on all cores)":
            ["-p", "no:xdist", "-o", "addopts=-ra -m 'not slow'"],
        "`python -m pytest -m slow` (the checks `.ci/run` adds)": ["-m", "slow"]}


def timed_pytest(arguments):
    """(wall s, CPU s, summary line, output) of one pytest process and its workers."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           *arguments], cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    lines = done.stdout.strip().splitlines()
    if done.returncode != 0:
        raise SystemExit(f"pytest {' '.join(arguments)} failed:\n" + "\n".join(lines[-20:]))
    return wall, cpu, lines[-1].strip("= "), done.stdout


def slowest(output, count):
    """The ``count`` slowest test calls of pytest's ``--durations`` report."""
    rows = re.findall(r"^([\d.]+)s call\s+(\S+)", output, re.M)
    return [(float(s), name) for s, name in rows][:count]


def measure(baseline):
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from bench_problems import machine_speed

    speed = [machine_speed()]
    rows = []
    for label, arguments in RUNS.items():
        if label.startswith("baseline") and not baseline:
            continue
        rows.append((label, *timed_pytest(arguments)))
    speed.append(machine_speed())
    return rows, speed


def report(rows, speed, baseline):
    import numpy as np

    base = next((r for r in rows if r[0].startswith("baseline")), None)
    lines = [f"Measured {datetime.date.today().isoformat()} by `python benchmarks/bench_suite.py "
             f"--baseline {int(baseline)} --write` on {platform.machine()} with "
             f"{os.cpu_count()} cores, Python {platform.python_version()}, numpy "
             f"{np.__version__}; each run a fresh process, the kernels' disk cache warm.",
             "",
             "| run | tests | speed-up over the baseline (wall) | wall, s | CPU, s |",
             "|---|---|---:|---:|---:|"]
    for label, wall, cpu, summary, _ in rows:
        # the slow stage runs other tests: no ratio
        same_tests = base and "-m slow" not in label
        ratio = f"{base[1] / wall:.2f}x" if same_tests else "-"
        lines.append(f"| {label} | {summary} | {ratio} | {wall:.1f} | {cpu:.1f} |")
    suite = rows[0]
    verdict = "met" if suite[1] <= TARGET_S else "not met"
    lines += ["", f"Target: the suite <= {TARGET_S:g} s wall on 2 cores: {suite[1]:.1f} s, "
              f"{verdict}.", "", "Slowest tests of the suite (s, in a worker):", ""]
    lines += [f"- {s:.2f} `{name}`" for s, name in slowest(suite[4], 12)]
    lines += ["", f"Machine speed (`bench_problems.machine_speed`, a fixed pure-Python loop): "
              f"{speed[0]:.3f} s before the runs, {speed[1]:.3f} s after."]
    return "\n".join(lines)


def main():
    from perfdoc import command_line

    command_line(__doc__.splitlines()[0], "bench_suite", "Test suite",
                 lambda args: report(*measure(args.baseline), bool(args.baseline)), baseline=1)


if __name__ == "__main__":
    main()
