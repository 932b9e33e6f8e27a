"""Throughput of the sweep engine (serial, local process pool, dask LocalCluster) and of
the vectorised scenario path used by the robust redesign.

1. ``redesign sweep`` engine on p66-best-lag over a tau_e x delta_d grid (each
   point a 1-D IPOPT optimisation with its verification): points/s for the
   serial loop (baseline), the local process pool and a dask LocalCluster with
   the same number of workers. Start-up of the pool/cluster is included: it is
   what a user waits for.
2. Spectral radius of one design over a 41 x 41 (tau_e, delta_d) grid: the
   vectorised ``spectral_radius_at`` (stacked closed-loop matrices, one batched
   eigenvalue call) against a Python loop of ``control.ss(F, G, C, D, dt).poles()``.

Run: ``python benchmarks/bench_sweep.py [--side 4] [--jobs 2]``
"""

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from redesign import sweep
from redesign.design.spectral import spectral_radius_at
from redesign.models import p66


def engine(side, jobs):
    grid = [f"model.tau_e=0.05:0.3:{side}", f"model.delta_d=0:0.3:{side}"]
    times = {}
    with tempfile.TemporaryDirectory() as tmp:
        for executor in ("serial", "local", "dask"):
            t0 = time.perf_counter()
            rows = sweep.run_sweep("p66-best-lag", grid, Path(tmp) / f"{executor}.csv",
                                   executor=executor, jobs=jobs)
            times[executor] = time.perf_counter() - t0
            assert all(r["status"] == "optimal" for r in rows), executor
    n = side * side
    print(f"sweep engine, p66-best-lag, {n} points, {jobs} workers")
    for executor, t in times.items():
        print(f"  {executor:6s} {n / t:7.2f} points/s  {times['serial'] / t:5.2f}x serial "
              f"({t:.1f} s)")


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
    print(f"spectral radius over a {side} x {side} scenario grid ({n} points)")
    print(f"  python-control loop {n / t_loop:10.0f} points/s  1x")
    print(f"  vectorised          {n / t_vec:10.0f} points/s  {t_loop / t_vec:.0f}x")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--side", type=int, default=4)
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    engine(args.side, args.jobs)
    vectorised()


if __name__ == "__main__":
    main()
