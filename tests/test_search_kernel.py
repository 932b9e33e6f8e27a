"""The compiled Nelder-Mead and its objectives (redesign.analysis.search_kernel)."""

import numpy as np
import pytest
from hypothesis import example, given, settings, strategies as st
from scipy.optimize import minimize

from redesign.analysis import search_kernel as sk
from redesign.models.p66 import kernel as pk
from redesign.analysis.stability import eigenvalues, polynomial_roots


def _radius(M):
    e = eigenvalues(M)
    return float(np.hypot(e.real, e.imag).max())


def _python_weighting_radius(h, theta, D, phi, limit):
    """weighting_radius (mode PHI) in Python floats, operation for operation."""
    n, m = len(h), D.shape[1]
    norm = 0.0
    for i in range(n):
        norm += h[i] * h[i]
    norm = np.sqrt(norm)
    u = [h[i] / norm for i in range(n)]
    den = 0.0
    for i in range(n):
        den += u[i] * theta[i]
    if den == 0.0:
        return np.inf
    G, worst = np.empty(m), 0.0
    for j in range(m):
        acc = 0.0
        for i in range(n):
            acc += u[i] * D[i, j]
        G[j] = acc / den
        worst = max(worst, abs(G[j]))
    excess = max(0.0, worst / limit - 1.0 - 1e-9)
    M = np.empty((m, m))
    for i in range(m):
        for j in range(m):
            M[i, j] = phi[i, j] - theta[i] * G[j]
    return _radius(M) + 10.0 * excess


def _loop(seed):
    rng = np.random.default_rng(seed)
    phi = rng.normal(size=(4, 4)) * 0.5
    theta, D = rng.normal(size=4), rng.normal(size=(4, 4))
    return phi, theta, D


def test_matrix_radius_is_the_numpy_route_bit_for_bit():
    """dgeev through numba and through scipy's wrapper give the same eigenvalues, and the
    same hypot of them, on 2000 random and companion matrices of order 2 to 6."""
    rng = np.random.default_rng(3)
    for trial in range(2000):
        n = int(rng.integers(2, 7))
        M = rng.normal(size=(n, n)) * 10.0 ** rng.uniform(-3, 3)
        if trial % 2:
            M = np.zeros((n, n))
            M[np.arange(1, n), np.arange(n - 1)] = 1.0
            M[0] = rng.normal(size=n)
        assert sk.matrix_radius(M) == _radius(M)
    assert sk.matrix_radius(np.array([[np.nan, 0.0], [0.0, 1.0]])) == np.inf


@settings(max_examples=3, deadline=None)
@given(seed=st.integers(0, 10_000), limit=st.sampled_from([0.5, 2.0, 1e6]))
@example(seed=3, limit=2.0)  # about 90 shrinks in 500 iterations
@example(seed=15, limit=0.5)
def test_nelder_mead_is_scipys_step_for_step(seed, limit):
    """On an objective computed bit for bit alike in Python and compiled code, scipy's
    Nelder-Mead and the compiled one visit the same vertices: the same end point, value,
    iteration and evaluation counts (exact equality; a gain limit that binds, or not;
    the two examples shrink the simplex often)."""
    phi, theta, D = _loop(seed)
    x0 = np.random.default_rng(seed + 1).normal(size=4)
    vectors = (theta, theta, theta)
    matrices = (D, phi, np.zeros((5, 4)), np.zeros((4, 4)))
    x, fun, nit, nfev = sk.nelder_mead(sk.PHI, vectors, matrices, limit, x0, 1e-10, 1e-12, 500)
    res = minimize(_python_weighting_radius, x0, args=(theta, D, phi, limit),
                   method="Nelder-Mead", options={"xatol": 1e-10, "fatol": 1e-12, "maxiter": 500})
    assert np.array_equal(x, res.x) and fun == res.fun
    assert (nit, nfev) == (res.nit, res.nfev)


def test_objectives_are_the_numpy_routes():
    """weighting_radius against gains_for_weightings and eigenvalues (PHI) and against the
    roots of L h (BY_MAP); face_radius against polynomial_roots; 1e-12 relative (sums in
    another order; simple roots)."""
    from redesign.design.digital import gains_for_weightings

    rng = np.random.default_rng(5)
    phi, theta, D = _loop(5)
    mats = {"phi": phi, "theta": theta[:, None], "D": D}
    L = rng.normal(size=(5, 4))
    companion = np.zeros((4, 4))
    companion[np.arange(1, 4), np.arange(3)] = 1.0
    vectors, matrices = (theta, theta, theta), (D, phi, L, companion)
    for _ in range(200):
        h = rng.normal(size=4)
        G = gains_for_weightings(mats, (h / np.linalg.norm(h))[None, :])[0]
        excess = max(0.0, np.abs(G).max() / 3.0 - 1.0 - 1e-9)
        by_phi = _radius(phi - np.outer(theta, G)) + 10 * excess
        assert sk.objective(sk.PHI, h, vectors, matrices, 3.0) == pytest.approx(by_phi, rel=1e-12)
        c = L @ (h / np.linalg.norm(h))
        by_map = np.abs(polynomial_roots(c)).max() + 10 * excess
        assert sk.objective(sk.BY_MAP, h, vectors, matrices, 3.0) == pytest.approx(by_map,
                                                                                   rel=1e-12)
    y0, c0, bg = rng.normal(size=3), rng.normal(size=4) * 0.3, rng.normal(size=2)
    P, N, Ag = rng.normal(size=(3, 2)), rng.normal(size=(4, 3)) * 0.3, rng.normal(size=(2, 3))
    for _ in range(200):
        z = rng.normal(size=2)
        y = y0 + P @ z
        expected = (np.abs(polynomial_roots(np.r_[1.0, c0 + N @ y])).max()
                    + 10 * max(0.0, np.abs(Ag @ y + bg).max() / 1.5 - 1.0))
        got = sk.objective(sk.FACE, z, (y0, c0, bg), (P, N, Ag, companion.copy()), 1.5)
        assert got == pytest.approx(expected, rel=1e-12)


def test_nan_and_ties_are_sorted_as_numpy_sorts_them():
    """A vertex whose value is NaN sorts last and makes the reported value NaN, as scipy's
    np.min over the simplex does; equal values keep their order."""
    sim = np.array([[3.0], [1.0], [2.0], [4.0]])
    fsim = np.array([np.nan, 1.0, 1.0, 0.5])
    sk._sort(sim, fsim, np.empty(1))
    assert np.array_equal(sim[:, 0], [4.0, 1.0, 2.0, 3.0])
    assert fsim[:3].tolist() == [0.5, 1.0, 1.0] and np.isnan(fsim[3])


#: P66 box of the three-variable solve (Lag/TAUROD, tau_th, TAUROD), and its parameters.
P66_VARIABLES = ["lag_over_taurod", "tau_th", "taurod"]
P66_LO, P66_HI = np.array([-1.5, 0.0, 0.5]), np.array([1.5, 1.0, 3.0])


def _p66_objectives(tau_e, delta_d):
    """verify_optimum's Python objective and the compiled one's data, at one engine."""
    from redesign.design import spectral
    from redesign.models import p66

    params = {k: v for k, v in p66.validate({"tau_e": tau_e, "delta_d": delta_d}).items()
              if k not in P66_VARIABLES}
    python = spectral.penalised_radius(spectral._radius_function(p66, params, P66_VARIABLES),
                                       P66_LO, P66_HI)
    return python, pk.p66_search_data(params, P66_VARIABLES, P66_LO, P66_HI)


#: Engines (tau_e, delta_d) over the P66 uncertainty box: on CPUs where numpy's exp is
#: not the C library's (AVX-512), some of them have exponentials that differ in the last bit.
P66_ENGINES = [(0.075, 0.3), (0.3, 0.0),
               *np.random.default_rng(11).uniform((0.05, 0.0), (0.3, 0.3), (18, 2)).tolist()]


def test_p66_objective_is_the_python_one_bit_for_bit():
    """p66_radius equals verify_optimum's objective exactly, inside the box and outside it
    (the penalty), on 2000 points over 20 engines, and is inf where the loop is not
    defined (dt = 0 gives no finite coefficients)."""
    rng = np.random.default_rng(7)
    for tau_e, delta_d in P66_ENGINES:
        python, (vectors, matrices) = _p66_objectives(tau_e, delta_d)
        for x in P66_LO - 0.5 + rng.random((100, 3)) * (P66_HI - P66_LO + 1.0):
            assert pk.objective(0, x, vectors, matrices, 1.0) == python(x)
    vectors, matrices = _p66_objectives(0.075, 0.3)[1]
    base = vectors[0].copy()
    base[pk.P66_INPUTS.index("dt")] = 0.0
    base[pk.P66_GIVEN] = 0.0  # the kernel's own exponentials, of dt = 0
    assert pk.objective(0, np.array([0.2, 0.1, 1.5]), (base, *vectors[1:]), matrices,
                        1.0) == np.inf


def test_p66_objective_with_the_engine_as_a_variable():
    """With tau_e a variable the kernel takes its exponentials by the C library: equal to
    the Python objective to 1e-12 relative (one rounding of exp, amplified at most by the
    roots' conditioning away from coalescence), exactly where the exponentials agree."""
    import math

    from redesign.design import spectral
    from redesign.models import p66

    variables, lo, hi = ["lag_over_taurod", "tau_e"], np.array([-1.5, 0.05]), np.array([1.5, 0.3])
    params = {k: v for k, v in p66.validate({}).items() if k not in variables}
    python = spectral.penalised_radius(spectral._radius_function(p66, params, variables), lo, hi)
    vectors, matrices = pk.p66_search_data(params, variables, lo, hi)
    assert vectors[0][pk.P66_GIVEN] == 0.0
    exact = 0
    for x in np.random.default_rng(3).uniform((-1.6, 0.04), (1.6, 0.31), (500, 2)):
        got, expected = pk.objective(0, x, vectors, matrices, 1.0), python(x)
        assert got == pytest.approx(expected, rel=1e-12)
        tau_e = min(max(x[1], 0.05), 0.3)
        a_late, a_gap = p66.exponents(tau_e, params["delta_d"], params["dt"])
        if (math.exp(a_late), math.expm1(a_late), math.expm1(a_gap)) == \
                (np.exp(a_late), np.expm1(a_late), np.expm1(a_gap)):
            exact += 1
            assert got == expected
    assert exact > 0


@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 10_000), engine=st.sampled_from(P66_ENGINES))
def test_p66_nelder_mead_is_scipys(seed, engine):
    """From random starts in and around the box, the compiled Nelder-Mead on the P66
    objective ends where scipy's ends on verify_optimum's objective, exactly, with the
    same iteration and evaluation counts (verify_optimum's options)."""
    python, (vectors, matrices) = _p66_objectives(*engine)
    x0 = P66_LO - 0.2 + np.random.default_rng(seed).random(3) * (P66_HI - P66_LO + 0.4)
    x, fun, nit, nfev = pk.nelder_mead(0, vectors, matrices, 1.0, x0, 1e-9, 1e-8, 4000)
    res = minimize(python, x0, method="Nelder-Mead",
                   options={"xatol": 1e-9, "fatol": 1e-8, "maxiter": 4000})
    assert np.array_equal(x, res.x) and fun == res.fun
    assert (nit, nfev) == (res.nit, res.nfev)


def test_each_search_is_a_plain_function_of_its_own_name():
    """The searches of :func:`nelder_mead_of` are no closures (numba keys a closure's cache
    entry by a pickle of its cells, different in every process, so every process compiled
    it again) and each has its own name, so the weighting search and the P66 search have
    their own cache entries; each calls its own objective."""
    searches = (sk.nelder_mead, pk.nelder_mead)
    assert all(s.py_func.__closure__ is None for s in searches)
    assert sk.nelder_mead.py_func.__qualname__ != pk.nelder_mead.py_func.__qualname__
    assert sk.nelder_mead.py_func.__globals__["objective"] is sk.objective
    assert pk.nelder_mead.py_func.__globals__["objective"] is pk.objective


_CACHE_PROBE = """
import numpy as np
from redesign.models.p66 import kernel as pk
search = pk.radius_search({"tau_e": 0.3, "delta_d": 0.2, "dt": 0.25},
                          ["tau_th", "taurod", "lag_over_taurod"], np.array([0.1, 0.1, 0.1]),
                          np.array([10.0, 10.0, 1.0]), 1e-8, 1e-10, 100)
x, value = search([1.0, 1.0, 0.5])
stats = pk.nelder_mead.stats
print(sum(stats.cache_hits.values()), sum(stats.cache_misses.values()), repr(value))
"""


@pytest.mark.slow  # two fresh processes, the first compiling the search (about 5 s)
def test_a_second_process_loads_the_search_from_the_disk_cache(tmp_path):
    """In an empty cache directory the first process compiles the P66 search (a miss) and
    the second loads it (a hit, no miss) and finds the same value bit for bit."""
    import os
    import subprocess
    import sys

    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    runs = [subprocess.run([sys.executable, "-c", _CACHE_PROBE], capture_output=True,
                           text=True, env=env, check=True).stdout.split() for _ in range(2)]
    (hits1, misses1, value1), (hits2, misses2, value2) = runs
    assert (hits1, misses1) == ("0", "1") and (hits2, misses2) == ("1", "0")
    assert value1 == value2


_KERNEL_INDEXES = """
import importlib, os
from numba.core.registry import CPUDispatcher
modules = ["redesign.analysis.schur_kernel", "redesign.analysis.search_kernel",
           "redesign.analysis.friction_kernel", "redesign.models.p66.kernel"]
for name in modules:
    for obj in vars(importlib.import_module(name)).values():
        if isinstance(obj, CPUDispatcher):
            print(obj.py_func.__qualname__, os.path.exists(obj._cache._cache_file._index_path))
"""


@pytest.mark.slow  # compiles every kernel into an empty cache (about 14 s on 2 cores)
def test_the_warm_up_reaches_every_compiled_kernel(tmp_path):
    """``python -m redesign.models.kernels`` (which tests/conftest.py runs before the
    workers start) writes a disk-cache entry for every compiled function of the kernel
    modules into an empty cache: a kernel added without a call there fails here, and
    would again be compiled by each process at once on a fresh installation."""
    import os
    import subprocess
    import sys

    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    subprocess.run([sys.executable, "-m", "redesign.models.kernels"], env=env, check=True)
    lines = subprocess.run([sys.executable, "-c", _KERNEL_INDEXES], env=env, check=True,
                           capture_output=True, text=True).stdout.split("\n")
    found = dict(line.split() for line in lines if line.strip())
    assert len(found) >= 20
    assert [name for name, cached in found.items() if cached != "True"] == []
