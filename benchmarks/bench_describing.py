"""Speed of the describing-function machinery against python-control routes.

1. G(j omega) of the LST friction loop at many frequencies: one stacked solve
   (``redesign.design.limit_cycle.continuous_response``) against a loop calling a
   ``control.ss`` object per frequency, and against ``control.frequency_response``.
2. N(A) of the Dahl law at many amplitudes: the closed form against
   ``control.describing_function`` with the stateful element (100 points per
   amplitude, its default).
3. One scan of the discrete equation (n = 20, phi = 0, 160 x 160 grid): the first
   (n, phi) and a further one sharing the cached ZOH matrices.

Prints rates and ratios; checks that the routes agree.

Run: ``python benchmarks/bench_describing.py [--points 2000]``
"""

import argparse
import time

import numpy as np

from redesign.analysis import describing, harmonic
from redesign.design import limit_cycle as lc
from redesign.models import lst

LAW_A = [5758.35, 1371.02, 0.0, 0.0]


def timed(fn, repeat=3):
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main():
    import control

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=2000)
    args = parser.parse_args()
    params = lst.validate({})
    w = np.geomspace(0.01, 100.0, args.points)

    g = lc.continuous_response(params, LAW_A)
    t_vec, ours = timed(lambda: g(w))
    A_cl, b, c = lst.friction_loop(params, LAW_A)
    sys = control.ss(A_cl, b[:, None], c[None, :], 0.0)
    t_loop, loop = timed(lambda: np.array([complex(np.squeeze(sys(1j * x))) for x in w]), 1)
    t_fr, fr = timed(lambda: np.squeeze(control.frequency_response(sys, w).complex))
    assert np.allclose(ours, loop, rtol=1e-10) and np.allclose(ours, fr, rtol=1e-10)
    print(f"G(j omega), {args.points} frequencies:")
    print(f"  stacked solve         {args.points / t_vec:12.0f} /s")
    print(f"  control.ss loop       {args.points / t_loop:12.0f} /s   ratio {t_loop / t_vec:6.1f}x")
    print(f"  control.frequency_response {args.points / t_fr:7.0f} /s   ratio {t_fr / t_vec:6.1f}x")

    A = np.geomspace(1e-9, 1e-4, args.points)
    t_cf, closed = timed(lambda: describing.dahl(A, 1.38e7, 0.1))
    sample = A[:: max(1, args.points // 200)]

    def numeric():
        out = []
        for a in sample:
            element = describing.DahlElement(1.38e7, 0.1)
            for theta in np.linspace(0, 2 * np.pi * 20, 2001):
                element(a * np.sin(theta))
            out.append(complex(np.ravel(control.describing_function(element, a,
                                                                   try_method=False))[0]))
        return np.array(out)
    t_num, num = timed(numeric, 1)
    err = np.abs(num / describing.dahl(sample, 1.38e7, 0.1) - 1).max()
    print("N(A) of the Dahl law:")
    print(f"  closed form           {args.points / t_cf:12.0f} /s")
    print(f"  control.describing_function (100 points + warm-up) "
          f"{len(sample) / t_num:8.0f} /s   ratio {(args.points / t_cf) / (len(sample) / t_num):.0f}x"
          f" (relative difference {err:.1e}: 100-point sampling)")

    loop = lc.sampled_loop(params, LAW_A)
    t_first, _ = timed(lambda: harmonic.scan(lc.discrete_balance(params, LAW_A, 1.38e7, 20, 0.0,
                                                                 loop), (0.005, 3.0),
                                             (1e-10, 1e-3), 160), 1)
    t_next, sc = timed(lambda: harmonic.scan(lc.discrete_balance(params, LAW_A, 1.38e7, 18, 0.0,
                                                                 loop), (0.005, 3.0),
                                             (1e-10, 1e-3), 160))
    print("discrete scan, 160 x 160 grid:")
    print(f"  first (n, phi)        {t_first:8.3f} s")
    print(f"  next, cached ZOH      {t_next:8.3f} s   ({len(sc.roots)} solutions, degree check "
          f"{'passed' if sc.complete else 'FAILED'})")


if __name__ == "__main__":
    main()
