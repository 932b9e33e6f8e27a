"""Every compiled kernel compiled into numba's disk cache, by one small call each.

An installation compiles each kernel on its first call (about 15 CPU-s for all of them
on a 2-core x86_64 machine) and caches it on disk (:mod:`redesign.analysis.compiled`).
Processes that start together on an empty cache do not share that work: each compiles
every kernel it meets before another has written it. The test suite's two workers and
the command-line processes its tests start paid about 29 s of wall time for it on a
fresh clone, against about 15 s of compilation. ``python -m redesign.models.kernels``
compiles them once beforehand, in two processes at a time (:data:`PARTS`); where the
cache is warm it only loads them (about 1 s). ``tests/conftest.py`` runs it before the
suite's workers start.

Each call passes the argument types the methods pass (one cache entry per kernel after a
run of the whole suite): the weighting search's (the Nelder-Mead on
:func:`redesign.analysis.search_kernel.objective`), the P66 verification's
(:func:`redesign.models.p66.kernel.radius_search`), the CMG friction simulation's
(:func:`redesign.models.lst.friction_sim.run`) and the Schur-Cohn kernel's, whose
signatures are declared and compiled on import.
"""

import subprocess
import sys

import numpy as np


def compile_schur():
    """The Schur-Cohn verdicts and the radius bisection (compiled on import)."""
    from ..analysis import schur_kernel  # noqa: F401


def compile_weighting():
    """The compiled Nelder-Mead of the weighting searches and its objectives."""
    from ..analysis import search_kernel as sk

    rng = np.random.default_rng(0)
    phi, theta, D = rng.normal(size=(4, 4)) * 0.5, rng.normal(size=4), rng.normal(size=(4, 4))
    sk.nelder_mead(sk.PHI, (theta, theta, theta), (D, phi, np.zeros((5, 4)), np.zeros((4, 4))),
                   2.0, rng.normal(size=4), 1e-6, 1e-8, 20)


def compile_p66():
    """The P66 loop's compiled spectral radius and its Nelder-Mead."""
    from .p66 import kernel

    search = kernel.radius_search({"tau_e": 0.3, "delta_d": 0.2, "dt": 0.25},
                                  ["tau_th", "taurod", "lag_over_taurod"],
                                  np.array([0.1, 0.1, 0.1]), np.array([10.0, 10.0, 1.0]),
                                  1e-6, 1e-8, 20)
    search([1.0, 1.0, 0.5])


def compile_friction():
    """The CMG friction loop's integrator (Dormand-Prince with events)."""
    from . import lst
    from .lst import friction_sim

    friction_sim.run(lst.validate({}), [2000.0, 1000.0, 0.0, 0.0], 1e6, t_end=0.01,
                     theta_v0=5e-8, points=5)


#: The kernels of each of the two processes of :func:`compile_all`, about half the
#: compilation each.
PARTS = ((compile_weighting, compile_schur), (compile_p66, compile_friction))


def compile_part(part):
    """Compile (or load) the kernels of ``PARTS[part]`` in this process."""
    for compile_kernels in PARTS[part]:
        compile_kernels()


def compile_all():
    """Compile (or load) every kernel, the parts in processes of their own at once; raises
    RuntimeError naming the part that failed."""
    runs = [subprocess.Popen([sys.executable, "-m", "redesign.models.kernels", str(part)],
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            for part in range(len(PARTS))]
    for part, run in enumerate(runs):
        _, err = run.communicate()
        if run.returncode:
            last = err.strip().splitlines()[-1] if err.strip() else "no message"
            raise RuntimeError(f"compiling the kernels of part {part} failed: {last}")


if __name__ == "__main__":
    if len(sys.argv) > 1:
        compile_part(int(sys.argv[1]))
    else:
        compile_all()
