"""Small-matrix linear algebra with the BLAS's default threads against one thread.

The toolkit limits BLAS/OpenMP to one thread (``redesign.parallel.limit_blas_threads``,
through threadpoolctl) because its matrices are 2 x 2 to 20 x 20. This measures
why: the time per call of ``scipy.linalg.expm`` of a 5 x 5 matrix (the friction
loop's size) and of ``numpy.linalg.eigvals`` of a 4 x 4 one, with the default
thread count (baseline) and with one thread, on a quiet machine and with every
core kept busy by other processes (a loaded machine, as under CI or a sweep).

Prints the figures and ratios, and with ``--write`` replaces the section
"BLAS threads" of docs/performance.md with them (machine, load, versions, date).

Run: ``python benchmarks/bench_threads.py [--calls 2000] [--write]``
"""

import datetime
import multiprocessing
import os
import platform
import time

import numpy as np



def _busy(stop):
    x = 0
    while not stop.is_set():
        x += 1


def per_call(fn, calls):
    """Median over 5 rounds of the time per call, in microseconds."""
    rounds = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        rounds.append((time.perf_counter() - t0) / calls * 1e6)
    return float(np.median(rounds))


def measure(calls):
    from scipy.linalg import expm
    from threadpoolctl import threadpool_info, threadpool_limits

    rng = np.random.default_rng(0)
    M5 = rng.normal(size=(5, 5))
    M4 = rng.normal(size=(4, 4))
    work = {"expm 5x5": lambda: expm(M5), "eigvals 4x4": lambda: np.linalg.eigvals(M4)}
    default_threads = max(i["num_threads"] for i in threadpool_info())
    out = {}
    for load in ("quiet", "loaded"):
        stop = multiprocessing.Event()
        busy = [multiprocessing.Process(target=_busy, args=(stop,), daemon=True)
                for _ in range(os.cpu_count() or 1)] if load == "loaded" else []
        for p in busy:
            p.start()
        try:
            for name, fn in work.items():
                base = per_call(fn, calls)
                with threadpool_limits(limits=1):
                    one = per_call(fn, calls)
                out[(load, name)] = (base, one)
        finally:
            stop.set()
            for p in busy:
                p.join()
    return default_threads, out


def report(default_threads, out, calls):
    import scipy

    lines = [f"Measured {datetime.date.today().isoformat()} by `python benchmarks/bench_threads.py "
             f"--write` on {platform.machine()} with {os.cpu_count()} cores, Python "
             f"{platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}; "
             f"{calls} calls per round, median of 5 rounds; 'loaded': one busy process per core.",
             "",
             f"| load | call | default BLAS threads ({default_threads}), µs (baseline) | "
             "one thread, µs | speed-up |",
             "|---|---|---:|---:|---:|"]
    for (load, name), (base, one) in out.items():
        lines.append(f"| {load} | `{name}` | {base:.1f} | {one:.1f} | {base / one:.1f}x |")
    return "\n".join(lines)


def main():
    from perfdoc import command_line

    command_line(__doc__.splitlines()[0], "bench_threads", "BLAS threads",
                 lambda args: report(*measure(args.calls), args.calls), calls=2000)

if __name__ == "__main__":
    main()
