"""Throughput of the sweep engine (serial, local process pool, Dask) and of the
vectorised scenario path used by the robust redesign.

1. ``redesign sweep`` engine on p66-best-lag over tau_e x delta_d grids (each
   point a 1-D IPOPT optimisation with its verification): points/s for a
   single process (``--jobs 1``, baseline), the local process pool, a Dask
   LocalCluster with the same number of workers, and an external cluster (``dask scheduler`` and
   ``dask worker`` processes started before the sweep, as a user runs one).
   Each sweep is a fresh ``redesign sweep`` process, timed from its launch to
   its exit: the interpreter, the imports of the parent and of every worker,
   and the start of the pool or LocalCluster are included, as a user waits for
   them; so are the external workers' first imports (a fresh cluster per round).
2. Spectral radius of one design over a 41 x 41 (tau_e, delta_d) grid: the
   vectorised ``spectral_radius_at`` (stacked closed-loop matrices, one batched
   eigenvalue call) against a Python loop of ``control.ss(F, G, C, D, dt).poles()``.

3. One p66-best-lag point's CPU time in the main thread of a pool process, in a
   fresh thread, in a Dask worker's task thread and main thread, and in a Dask
   task whose allocator is left as the nanny starts it (glibc's mmap threshold
   at 128 KiB): where the executors' per-point costs differ.

Run: ``python benchmarks/bench_sweep.py [--shape 16x16 ...] [--jobs 2] [--repeat N]
[--write]``;
with ``--write`` the figures replace the section "Sweeps" of docs/performance.md.
"""

import argparse
import datetime
import os
import platform
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from redesign import sweep
from redesign.design.spectral import spectral_radius_at
from redesign.models import p66


class ExternalCluster:
    """``dask scheduler`` and ``dask worker --nworkers JOBS --nthreads 1`` processes."""

    def __init__(self, jobs, tmp):
        import subprocess
        import sys

        from dask.distributed import Client

        bin_dir = Path(sys.executable).parent
        self.file = Path(tmp) / "scheduler.json"
        quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
        self.procs = [subprocess.Popen([str(bin_dir / "dask"), "scheduler", "--no-dashboard",
                                        "--scheduler-file", str(self.file)], **quiet)]
        while not self.file.exists():
            time.sleep(0.05)
        self.procs.append(subprocess.Popen(
            [str(bin_dir / "dask"), "worker", "--scheduler-file", str(self.file), "--nworkers",
             str(jobs), "--nthreads", "1", "--no-dashboard"], **quiet))
        with Client(scheduler_file=str(self.file)) as client:
            client.wait_for_workers(jobs, timeout=60)
            self.address = client.scheduler.address

    def close(self):
        for proc in reversed(self.procs):
            proc.terminate()
            proc.wait(timeout=30)


def timed_sweep(grid, output, executor, jobs, scheduler=None):
    """Wall time (s) of ``redesign --quiet sweep p66-best-lag`` in a fresh process, as a
    user runs it (interpreter start, imports and pool or cluster start included)."""
    import subprocess
    import sys

    command = [str(Path(sys.executable).parent / "redesign"), "--quiet", "sweep",
               "p66-best-lag", "-o", str(output), "--jobs", str(jobs),
               "--executor", "dask" if executor in ("dask", "external") else "local"]
    for axis in grid:
        command += ["--grid", axis]
    if scheduler:
        command += ["--scheduler", scheduler]
    t0 = time.perf_counter()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
    elapsed = time.perf_counter() - t0
    rows = sweep.read_rows(output)
    assert rows and all(r["status"] == "optimal" for r in rows), executor
    return elapsed


def engine(shape, jobs, repeat=1):
    """Points/s of each executor over a rows x columns (tau_e, delta_d) grid, the fastest
    of ``repeat`` rounds (each round runs every executor once, in turn, each sweep a fresh
    ``redesign sweep`` process); table lines."""
    rows_n, cols_n = shape
    grid = [f"model.tau_e=0.05:0.3:{rows_n}", f"model.delta_d=0:0.3:{cols_n}"]
    times = {}
    with tempfile.TemporaryDirectory() as tmp:
        for round_ in range(repeat):
            for executor in ("serial", "local", "dask", "external"):
                scheduler = None
                if executor == "external":  # a fresh cluster: its workers' imports count
                    cluster = ExternalCluster(jobs, tmp)
                    scheduler = cluster.address
                try:
                    elapsed = timed_sweep(grid, Path(tmp) / f"{executor}-{round_}.csv",
                                          executor, 1 if executor == "serial" else jobs,
                                          scheduler)
                finally:
                    if scheduler:
                        cluster.close()
                times[executor] = min(times.get(executor, elapsed), elapsed)
    n = rows_n * cols_n
    names = {"serial": "`--jobs 1`, one process (baseline)",
             "local": f"`--executor local` ({jobs} processes)",
             "dask": f"`--executor dask`, LocalCluster of {jobs} workers",
             "external": f"`--executor dask --scheduler ADDRESS`, {jobs} external workers"}
    lines = [f"p66-best-lag over a {rows_n} x {cols_n} (tau_e, delta_d) grid, {n} points:", "",
             "| executor | points/s | vs. serial | vs. local |", "|---|---:|---:|---:|"]
    lines += [f"| {names[e]} | {n / t:.1f} | {times['serial'] / t:.2f}x | "
              f"{times['local'] / t:.2f} |" for e, t in times.items()]
    return lines


def point_cpu(count=12, rounds=3):
    """CPU seconds of one p66-best-lag solve in the calling thread (after a warm-up): the
    mean over ``count`` solves, the fastest of ``rounds``."""
    import redesign
    from redesign.analysis.stability import use_compiled_kernel
    from redesign.parallel import prepare_process

    prepare_process()
    use_compiled_kernel()  # as a sweep's worker (redesign.sweep.solve_point)
    redesign.solve("p66-best-lag")
    best = float("inf")
    for _ in range(rounds):
        t0 = time.thread_time()
        for i in range(count):
            redesign.solve("p66-best-lag", overrides={"model.tau_e": 0.1 + 0.01 * i})
        best = min(best, (time.thread_time() - t0) / count)
    return best


def _untuned_mmap():
    """point_cpu with glibc's mmap threshold back at 128 KiB, as a Dask nanny's
    ``MALLOC_TRIM_THRESHOLD_`` leaves it without :func:`redesign.parallel.tune_allocator`."""
    import ctypes

    from redesign.parallel import prepare_process

    prepare_process()
    ctypes.CDLL("libc.so.6").mallopt(-3, 128 * 1024)  # M_MMAP_THRESHOLD
    return point_cpu()


def threads():
    """One point's CPU time by where it runs; table lines."""
    from concurrent.futures import ProcessPoolExecutor

    from dask.distributed import Client, LocalCluster

    out = {}
    with ProcessPoolExecutor(1) as pool:
        out["main thread of a pool process (baseline)"] = pool.submit(point_cpu).result()
    box = []
    thread = threading.Thread(target=lambda: box.append(point_cpu()))
    thread.start()
    thread.join()
    out["a fresh thread (this process)"] = box[0]
    cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                           dashboard_address=None)
    with Client(cluster) as client:
        out["a Dask task (worker's executor thread)"] = client.submit(point_cpu,
                                                                      pure=False).result()
        out["the Dask worker's main thread (`client.run`)"] = list(
            client.run(point_cpu).values())[0]
        out["a Dask task, mmap threshold left at 128 KiB"] = client.submit(
            _untuned_mmap, pure=False).result()
    cluster.close()
    base = out["main thread of a pool process (baseline)"]
    lines = ["One p66-best-lag point's CPU time (thread time, the mean of 12 solves after a "
             "warm-up, the fastest of 3 rounds):", "",
             "| where | ms per point | vs. baseline |", "|---|---:|---:|"]
    lines += [f"| {k} | {1e3 * v:.1f} | {v / base:.2f}x |" for k, v in out.items()]
    return lines


def vectorised(side=41):
    import control

    params = p66.validate({"lag_over_taurod": 0.13026, "tau_th": 0.15420})
    axes = [np.linspace(0.05, 0.3, side), np.linspace(0.0, 0.3, side)]
    mesh = np.stack([m.ravel() for m in np.meshgrid(*axes, indexing="ij")], -1)
    t0 = time.perf_counter()
    rho = spectral_radius_at(p66, params, ["tau_e", "delta_d"], mesh)
    t_vec = time.perf_counter() - t0
    t0 = time.perf_counter()
    ref = []
    for tau_e, delta_d in mesh:
        F, G = p66.closed_loop_matrices({**params, "tau_e": tau_e, "delta_d": delta_d})
        sys = control.ss(F, G, np.eye(F.shape[0]), np.zeros((F.shape[0], G.shape[1])), 1.0)
        ref.append(np.abs(sys.poles()).max())
    t_loop = time.perf_counter() - t0
    assert np.allclose(rho, ref, rtol=1e-9)
    n = len(mesh)
    return [f"Spectral radius of one design over a {side} x {side} (tau_e, delta_d) scenario "
            f"grid ({n} points; the two agree to 1e-9):", "",
            "| route | points/s | vs. baseline |", "|---|---:|---:|",
            f"| python-control loop of `ss(...).poles()` (baseline) | {n / t_loop:.0f} | 1x |",
            f"| vectorised `spectral_radius_at` | {n / t_vec:.0f} | {t_loop / t_vec:.0f}x |"]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shape", nargs="+", default=["4x4"],
                        help="sweep grids, ROWSxCOLUMNS (tau_e x delta_d)")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--repeat", type=int, default=1,
                        help="rounds of every executor (the fastest is reported)")
    parser.add_argument("--write", action="store_true", help="update docs/performance.md")
    args = parser.parse_args()
    import dask
    import numpy
    import scipy

    shapes = [tuple(int(v) for v in text.lower().split("x")) for text in args.shape]
    lines = [f"Measured {datetime.date.today().isoformat()} by `python benchmarks/bench_sweep.py "
             f"--shape {' '.join(args.shape)} --jobs {args.jobs} --repeat {args.repeat} "
             f"--write` on {platform.machine()} with "
             f"{os.cpu_count()} cores, Python {platform.python_version()}, numpy "
             f"{numpy.__version__}, scipy {scipy.__version__}, dask {dask.__version__}.", ""]
    from bench_problems import machine_speed

    speed = machine_speed()
    for shape in shapes:
        lines += engine(shape, args.jobs, max(1, args.repeat)) + [""]
    lines += threads() + [""] + vectorised()
    lines += ["", f"Machine speed (`bench_problems.machine_speed`, a fixed pure-Python loop): "
              f"{speed:.3f} s before the sweeps, {machine_speed():.3f} s after."]
    section = "\n".join(lines)
    print(section)
    if args.write:
        from perfdoc import write_section

        print(f"\nwrote {write_section('bench_sweep', 'Sweeps', section)}")


if __name__ == "__main__":
    main()
