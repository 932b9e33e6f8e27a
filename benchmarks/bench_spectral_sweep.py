"""Speed of the vectorised P66 sweep against a per-point python-control loop.

Sweeps the spectral radius over N (Lag/TAUROD, tau_th) points of the
p66-min-spectral-radius box, three ways:

1. vectorised: closed-form characteristic coefficients for all points, then
   companion-matrix eigenvalues of the stacked polynomials (chunks of 2e5);
2. Jury classification (stable / unstable) on the same coefficients: the
   compiled kernel of ``is_schur_stable`` (coefficients prebuilt, and with
   their construction; loading the kernel, once per process, is timed apart),
   its numpy route (blocks updated in place), and the numpy recursion of
   ``jury_conditions``;
3. baseline: a Python loop building ``control.ss(F, G, C, D, dt)`` and calling
   ``.poles()`` per point, on a sample (it is too slow for 1e6 points).

Prints points/s for each and the ratios against the baseline, the fastest of
``--repeat`` rounds (this machine's speed varies); checks that the three agree
on the sample. Targets: vectorised spectral radius >= 50x the baseline;
classification of prebuilt coefficients >= 3e7 points/s on one core and
>= 300x the baseline. With ``--write`` the table replaces the section
"Spectral-radius sweeps" of docs/performance.md.

Run: ``python benchmarks/bench_spectral_sweep.py [--points 1000000] [--sample 2000]
[--repeat 3] [--write]``
"""

import argparse
import os
import sys
import time

import numpy as np

from redesign.analysis import stability
from redesign.analysis.stability import is_schur_stable, jury_conditions, spectral_radius
from redesign.models import p66


def measure(base, K2, TH, sample):
    """Seconds of each route over the points, and the agreement checks (one round)."""
    import control

    n = K2.size
    times = {}
    t0 = time.perf_counter()
    coeffs = p66.characteristic_polynomial({**base, "lag_over_taurod": K2, "tau_th": TH})
    times["coefficients"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    rho = np.concatenate([spectral_radius(coeffs[i:i + 200_000])
                          for i in range(0, n, 200_000)])
    times["radius"] = time.perf_counter() - t0 + times["coefficients"]

    t0 = time.perf_counter()
    stable_numpy = np.empty(n, bool)
    stability._verdicts_numpy(coeffs, stable_numpy)  # the route of a process's first work
    times["numpy blocks"] = time.perf_counter() - t0

    stability.use_compiled_kernel()
    t0 = time.perf_counter()
    is_schur_stable(coeffs[:1])  # imports numba and loads the compiled kernel (once)
    times["load"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    stable = is_schur_stable(coeffs)
    times["classification"] = time.perf_counter() - t0
    assert np.array_equal(stable_numpy, stable)
    times["coefficients + classification"] = times["classification"] + times["coefficients"]

    t0 = time.perf_counter()
    by_numpy = np.all(jury_conditions(coeffs) > 0.0, axis=-1)
    times["numpy"] = time.perf_counter() - t0
    assert np.array_equal(by_numpy, stable)

    rng = np.random.default_rng(0)
    pick = rng.choice(n, size=min(sample, n), replace=False)
    t0 = time.perf_counter()
    rho_ctrl = np.empty(pick.size)
    for j, i in enumerate(pick):
        F, G = p66.closed_loop_matrices({**base, "lag_over_taurod": K2[i], "tau_th": TH[i]})
        plant = control.ss(F, G, np.eye(4), np.zeros((4, 2)), dt=base["dt"])
        rho_ctrl[j] = np.abs(plant.poles()).max()
    times["baseline"] = (time.perf_counter() - t0) / pick.size * n  # extrapolated to n

    # agreement on the sample (rho to 1e-6 relative away from multiple roots; verdicts
    # compared only away from |z| = 1 by 1e-9)
    close = np.abs(rho[pick] - rho_ctrl) <= 1e-6 * np.maximum(1.0, rho_ctrl)
    clear = np.abs(rho_ctrl - 1.0) > 1e-9
    agree = bool(np.all(stable[pick][clear] == (rho_ctrl[clear] < 1.0)))
    return times, {"rho": float(close.mean()), "verdicts": agree,
                   "stable": float(stable.mean()), "sample": int(pick.size)}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=1_000_000)
    parser.add_argument("--sample", type=int, default=2000)
    parser.add_argument("--repeat", type=int, default=3,
                        help="rounds (the fastest time of each route is reported)")
    parser.add_argument("--write", action="store_true", help="update docs/performance.md")
    args = parser.parse_args()
    import datetime
    import platform

    import scipy

    from redesign.parallel import limit_blas_threads

    limit_blas_threads()
    base = p66.validate({"tau_e": 0.075, "delta_d": 0.3, "taurod": 1.5})
    side = int(round(np.sqrt(args.points)))
    K2, TH = np.meshgrid(np.linspace(-1.5, 1.5, side), np.linspace(0.0, 1.0, side))
    K2, TH = K2.ravel(), TH.ravel()
    n = K2.size
    rounds = [measure(base, K2, TH, args.sample) for _ in range(max(1, args.repeat))]
    t = {key: min(r[0][key] for r in rounds) for key in rounds[0][0]}
    t["load"] = rounds[0][0]["load"]  # only the first round loads the kernel
    check = rounds[0][1]
    import numba

    rows = [("baseline: Python loop, `control.ss(F, G, C, D, dt).poles()` per point "
             f"({check['sample']}-point sample)", t["baseline"]),
            ("vectorised spectral radius (closed-form coefficients, stacked companion "
             "eigenvalues)", t["radius"]),
            ("Jury classification of prebuilt coefficients (`is_schur_stable`, compiled "
             "kernel)", t["classification"]),
            ("the same in numpy, blocks of 16 384 updated in place (the route until a "
             "process has done `KERNEL_AFTER` tests)", t["numpy blocks"]),
            ("the same in numpy, unblocked (`jury_conditions`: the whole array per step, "
             "with temporaries)", t["numpy"]),
            ("coefficients (`p66.characteristic_polynomial`) + classification",
             t["coefficients + classification"])]
    lines = [f"Measured {datetime.date.today().isoformat()} by `python "
             f"benchmarks/bench_spectral_sweep.py --points {args.points} --repeat "
             f"{args.repeat} --write` on {platform.machine()} with {os.cpu_count()} cores, "
             f"Python {platform.python_version()}, numpy {np.__version__}, scipy "
             f"{scipy.__version__}, numba {numba.__version__}, one BLAS thread; "
             f"{n:,} points of the p66-min-spectral-radius box (Lag/TAUROD in [-1.5, 1.5] x "
             "tau_th in [0, 1]), the fastest of the rounds.", "",
             "| route | points/s | vs. baseline |", "|---|---:|---:|"]
    lines += [f"| {name} | {n / sec:,.0f} | {t['baseline'] / sec:,.0f}x |" for name, sec in rows]
    lines += ["", f"Loading the compiled kernel (importing numba, once per process): "
              f"{t['load']:.2f} s. Agreement on the sample: spectral radius to 1e-6 at "
              f"{check['rho']:.4f} of the points, every stability verdict the same: "
              f"{check['verdicts']}; the three classifications agree on all "
              f"{n:,} points; {check['stable']:.4f} of the box is stable."]
    section = "\n".join(lines)
    print(section)
    if args.write:
        sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
        from perfdoc import write_section

        print(f"\nwrote {write_section('bench_spectral_sweep', 'Spectral-radius sweeps', section)}")


if __name__ == "__main__":
    main()
