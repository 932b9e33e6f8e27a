"""Speed of the vectorised P66 sweep against a per-point python-control loop.

Sweeps the spectral radius over N (Lag/TAUROD, tau_th) points of the
p66-min-spectral-radius box, three ways:

1. vectorised: closed-form characteristic coefficients for all points, then
   companion-matrix eigenvalues of the stacked polynomials (chunks of 2e5);
2. Jury classification (stable / unstable) on the same coefficients: the
   blocked in-place recurrence of ``is_schur_stable`` (coefficients prebuilt,
   and with their construction), and the unblocked ``jury_conditions``;
3. baseline: a Python loop building ``control.ss(F, G, C, D, dt)`` and calling
   ``.poles()`` per point, on a sample (it is too slow for 1e6 points).

Prints points/s for each and the ratios against the baseline; checks that the
three agree on the sample. Targets (issue 2): vectorised spectral radius >= 50x
the baseline; classification of prebuilt coefficients >= 3e7 points/s on one
core and >= 300x the baseline.

Run: ``python benchmarks/bench_spectral_sweep.py [--points 1000000] [--sample 2000]``
"""

import argparse
import time

import numpy as np

from redesign.analysis.stability import is_schur_stable, jury_conditions, spectral_radius
from redesign.models import p66


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=1_000_000)
    parser.add_argument("--sample", type=int, default=2000)
    args = parser.parse_args()
    base = p66.validate({"tau_e": 0.075, "delta_d": 0.3, "taurod": 1.5})
    side = int(round(np.sqrt(args.points)))
    K2, TH = np.meshgrid(np.linspace(-1.5, 1.5, side), np.linspace(0.0, 1.0, side))
    K2, TH = K2.ravel(), TH.ravel()
    n = K2.size

    t0 = time.perf_counter()
    coeffs = p66.characteristic_polynomial({**base, "lag_over_taurod": K2, "tau_th": TH})
    t_coeffs = time.perf_counter() - t0

    t0 = time.perf_counter()
    rho = np.concatenate([spectral_radius(coeffs[i:i + 200_000])
                          for i in range(0, n, 200_000)])
    t_rho = time.perf_counter() - t0 + t_coeffs

    t0 = time.perf_counter()
    stable = is_schur_stable(coeffs)
    t_class = time.perf_counter() - t0
    t_jury = t_class + t_coeffs

    t0 = time.perf_counter()
    unblocked = np.all(jury_conditions(coeffs) > 0.0, axis=-1)
    t_unblocked = time.perf_counter() - t0
    assert np.array_equal(unblocked, stable)

    import control

    rng = np.random.default_rng(0)
    pick = rng.choice(n, size=min(args.sample, n), replace=False)
    t0 = time.perf_counter()
    rho_ctrl = np.empty(pick.size)
    for j, i in enumerate(pick):
        F, G = p66.closed_loop_matrices({**base, "lag_over_taurod": K2[i], "tau_th": TH[i]})
        sys = control.ss(F, G, np.eye(4), np.zeros((4, 2)), dt=base["dt"])
        rho_ctrl[j] = np.abs(sys.poles()).max()
    t_ctrl = (time.perf_counter() - t0) / pick.size * n  # extrapolated to n points

    # agreement on the sample (rho to 1e-6 relative away from multiple roots; verdicts
    # compared only away from |z| = 1 by 1e-9)
    close = np.abs(rho[pick] - rho_ctrl) <= 1e-6 * np.maximum(1.0, rho_ctrl)
    clear = np.abs(rho_ctrl - 1.0) > 1e-9
    agree = np.all(stable[pick][clear] == (rho_ctrl[clear] < 1.0))

    print(f"points                          {n:>12,d}")
    print(f"python-control loop (baseline)  {n / t_ctrl:>12,.0f} points/s "
          f"(sample of {pick.size})")
    print(f"vectorised spectral radius      {n / t_rho:>12,.0f} points/s   "
          f"{t_ctrl / t_rho:8.1f}x baseline")
    print(f"coefficients + classification   {n / t_jury:>12,.0f} points/s   "
          f"{t_ctrl / t_jury:8.1f}x baseline")
    print(f"classification (prebuilt)       {n / t_class:>12,.0f} points/s   "
          f"{t_ctrl / t_class:8.1f}x baseline")
    print(f"  unblocked jury_conditions     {n / t_unblocked:>12,.0f} points/s   "
          f"(the blocked recurrence is {t_unblocked / t_class:.1f}x faster)")
    print(f"sample agreement: rho {close.mean():.4f}, stability verdicts {bool(agree)}")
    print(f"stable fraction of the box: {stable.mean():.4f}")


if __name__ == "__main__":
    main()
