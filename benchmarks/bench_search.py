"""The compiled Nelder-Mead polish of a weighting against scipy's with a numpy objective.

``lst-optimal-h-weighting`` polishes the spectral radius a weighting H achieves
by Nelder-Mead (``redesign.kinds.optimal_h._polish_radius``), about 1e5
evaluations per schedule. This times one polish of the LST loop (laws A, B, C
at T = 0.05, 0.1 and 0.5 s, from H = [1, 1, 0, 0], 500 iterations at most):

* ``search_kernel.nelder_mead`` with the compiled objective (the toolkit's route);
* baseline: ``scipy.optimize.minimize(method="Nelder-Mead")`` with the objective
  written with numpy (the redesigned gains, the roots of L h by one LAPACK
  eigenvalue call), the route it replaced.

Prints the time per polish of each, the ratio, and how far apart the two end
values are (they follow the same method; their objectives differ in the last bits,
and a spectral radius near a multiple root amplifies that). With ``--write``
replaces the section "Nelder-Mead polish" of docs/performance.md.

Run: ``python benchmarks/bench_search.py [--repeat 3] [--write]``
"""

import datetime
import os
import platform
import time

import numpy as np

ROWS = [(law, T) for law in "ABC" for T in (0.05, 0.1, 0.5)]


def problem(law, T):
    """(mats, L, limit) of one schedule row, as the optimal-h kind builds them."""
    from redesign.design.digital import redesign_matrices
    from redesign.design.weighting import characteristic_map
    from redesign.models import lst

    params = lst.validate({})
    A, B = lst.state_space(params)
    G0 = np.atleast_2d(lst.CONTROL_LAWS[law][0])
    mats = redesign_matrices(A, B, G0, T)
    return mats, characteristic_map(mats), 2 * float(np.abs(G0).max())


def numpy_objective(mats, L, limit):
    """The penalised radius of the roots of L h, with numpy (the baseline)."""
    from redesign.analysis.stability import polynomial_roots

    theta, D = mats["theta"][:, 0], mats["D"]

    def radius(h):
        h = np.asarray(h, float) / np.linalg.norm(h)
        G = (h @ D) / (h @ theta)
        excess = max(0.0, float(np.abs(G).max()) / limit - 1.0 - 1e-9)
        return float(np.abs(polynomial_roots(L @ h)).max()) + 10.0 * excess
    return radius


def compiled_polish(mats, L, limit, x0):
    from redesign.analysis import search_kernel as sk

    n = L.shape[1]
    companion = sk.companion_workspace(n)
    theta = np.ascontiguousarray(mats["theta"][:, 0])
    matrices = (np.ascontiguousarray(mats["D"]), np.ascontiguousarray(mats["phi"]),
                np.ascontiguousarray(L), companion)
    x, fun, _, nfev = sk.nelder_mead(sk.BY_MAP, (theta,) * 3, matrices, limit, x0, 1e-10,
                                     1e-12, 500)
    return fun, nfev


def scipy_polish(mats, L, limit, x0):
    from scipy.optimize import minimize

    res = minimize(numpy_objective(mats, L, limit), x0, method="Nelder-Mead",
                   options={"xatol": 1e-10, "fatol": 1e-12, "maxiter": 500})
    return res.fun, res.nfev


def best_time(fn, repeat):
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def measure(repeat):
    from redesign.parallel import limit_blas_threads

    limit_blas_threads()
    x0 = np.array([1.0, 1.0, 0.0, 0.0])
    compiled_polish(*problem("A", 0.1), x0)  # load the kernel
    rows = []
    for law, T in ROWS:
        mats, L, limit = problem(law, T)
        fast, (f_fast, n_fast) = best_time(lambda: compiled_polish(mats, L, limit, x0), repeat)
        slow, (f_slow, n_slow) = best_time(lambda: scipy_polish(mats, L, limit, x0), repeat)
        rows.append((law, T, fast, slow, n_fast, n_slow, abs(f_fast - f_slow) / f_slow))
    return rows


def report(rows, repeat):
    import numba
    import scipy

    lines = [f"Measured {datetime.date.today().isoformat()} by `python benchmarks/bench_search.py "
             f"--repeat {repeat} --write` on {platform.machine()} with {os.cpu_count()} cores, "
             f"Python {platform.python_version()}, numpy {np.__version__}, scipy "
             f"{scipy.__version__}, numba {numba.__version__}, one BLAS thread; one polish of "
             "the LST loop from H = [1, 1, 0, 0], the fastest of the rounds.",
             "",
             "| law | T, s | compiled, ms | baseline: scipy + numpy objective, ms | speed-up | "
             "evaluations (compiled / scipy) | end values apart (relative) |",
             "|---|---:|---:|---:|---:|---:|---:|"]
    for law, T, fast, slow, n_fast, n_slow, apart in rows:
        lines.append(f"| {law} | {T:g} | {1e3 * fast:.2f} | {1e3 * slow:.1f} | "
                     f"{slow / fast:.0f}x | {n_fast} / {n_slow} | {apart:.1e} |")
    return "\n".join(lines)


def main():
    from perfdoc import command_line

    command_line(__doc__.splitlines()[0], "bench_search", "Nelder-Mead polish",
                 lambda args: report(measure(args.repeat), args.repeat), repeat=3)

if __name__ == "__main__":
    main()
