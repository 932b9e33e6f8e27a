"""Speed of the describing-function machinery against python-control routes.

1. G(j omega) of the LST friction loop at many frequencies: one stacked solve
   (``redesign.models.lst.limit_cycle.continuous_response``) against a loop calling a
   ``control.ss`` object per frequency, and against ``control.frequency_response``.
2. N(A) of the Dahl law at many amplitudes: the closed form against
   ``control.describing_function`` with the stateful element (100 points per
   amplitude, its default).
3. One scan of the discrete equation (n = 20, phi = 0, 160 x 160 grid): the first
   (n, phi) and a further one sharing the cached ZOH matrices.

Prints rates and ratios; checks that the routes agree. With ``--write`` replaces
the section "Describing functions" of docs/performance.md.

Run: ``python benchmarks/bench_describing.py [--points 2000] [--write]``
"""

import datetime
import os
import platform
import time

import numpy as np

from redesign.analysis import describing, harmonic
from redesign.models.lst import limit_cycle as lc
from redesign.models import lst

LAW_A = [5758.35, 1371.02, 0.0, 0.0]


def timed(fn, repeat=3):
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def measure(points):
    """The three comparisons: a dict of rates (per second), times (s) and agreements."""
    import control

    params = lst.validate({})
    w = np.geomspace(0.01, 100.0, points)
    g = lc.continuous_response(params, LAW_A)
    t_vec, ours = timed(lambda: g(w))
    A_cl, b, c = lst.friction_loop(params, LAW_A)
    sys = control.ss(A_cl, b[:, None], c[None, :], 0.0)
    t_loop, loop = timed(lambda: np.array([complex(np.squeeze(sys(1j * x))) for x in w]), 1)
    t_fr, fr = timed(lambda: np.squeeze(control.frequency_response(sys, w).complex))
    response_agree = max(np.abs(loop / ours - 1).max(), np.abs(fr / ours - 1).max())
    assert response_agree < 1e-10, response_agree

    A = np.geomspace(1e-9, 1e-4, points)
    t_cf, _ = timed(lambda: describing.dahl(A, 1.38e7, 0.1))
    sample = A[:: max(1, points // 200)]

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
    sampled_diff = float(np.abs(num / describing.dahl(sample, 1.38e7, 0.1) - 1).max())

    loop = lc.sampled_loop(params, LAW_A)
    t_first, _ = timed(lambda: harmonic.scan(lc.discrete_balance(params, LAW_A, 1.38e7, 20, 0.0,
                                                                 loop), (0.005, 3.0),
                                             (1e-10, 1e-3), 160), 1)
    t_next, sc = timed(lambda: harmonic.scan(lc.discrete_balance(params, LAW_A, 1.38e7, 18, 0.0,
                                                                 loop), (0.005, 3.0),
                                             (1e-10, 1e-3), 160))
    assert sc.complete
    return {"points": points, "stacked": points / t_vec, "loop": points / t_loop,
            "frequency_response": points / t_fr, "response_agree": response_agree,
            "closed_form": points / t_cf, "numeric": len(sample) / t_num,
            "sampled_diff": sampled_diff, "scan_first": t_first, "scan_next": t_next}


def _rate(value):
    """1.1e6, as the section writes rates."""
    mantissa, exponent = f"{value:.1e}".split("e")
    return f"{mantissa}e{int(exponent)}"


def report(m):
    import scipy

    ratio = m["closed_form"] / m["numeric"]
    return "\n".join([
        f"Measured {datetime.date.today().isoformat()} by `python benchmarks/bench_describing.py "
        f"--points {m['points']} --write` on {platform.machine()} with {os.cpu_count()} cores, "
        f"Python {platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}, "
        "python-control "
        f"{__import__('control').__version__}; the fastest of 3 rounds (1 for the baselines).",
        "",
        "| quantity | ours | baseline | ratio |",
        "|---|---:|---:|---:|",
        f"| G(jω) of the friction loop, {m['points']} frequencies | stacked solve, "
        f"{_rate(m['stacked'])} /s | loop over a `control.ss` object, {_rate(m['loop'])} /s | "
        f"{m['stacked'] / m['loop']:.0f}x |",
        f"| | | `control.frequency_response`, {_rate(m['frequency_response'])} /s | "
        f"{m['stacked'] / m['frequency_response']:.0f}x |",
        f"| N(A) of the Dahl law | closed form, {_rate(m['closed_form'])} /s | "
        f"`control.describing_function` with the stateful element, {m['numeric']:.0f} /s | "
        f"{ratio:.0f}x |",
        f"| one discrete scan (n = 20, 160 x 160 grid) | {m['scan_first']:.3f} s; "
        f"{m['scan_next']:.3f} s for a further (n, φ) sharing the cached ZOH matrices | | |",
        "",
        f"The three G(jω) routes agree to {m['response_agree']:.0e}. python-control's "
        f"100-point sampled integral differs from the closed form by {m['sampled_diff']:.0e}."])


def main():
    from perfdoc import command_line

    command_line(__doc__.splitlines()[0], "bench_describing", "Describing functions",
                 lambda args: report(measure(args.points)), points=2000)


if __name__ == "__main__":
    main()
