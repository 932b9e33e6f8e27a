"""Speed of structured tuning against a straightforward route, in the same run.

The problem: static H-infinity output feedback u = K y (K of 2 x 2, four tunables) on
a six-state, two-input, two-output plant (the lateral aircraft of
``aircraft-lateral-region`` with first-order actuators of 0.1 s on aileron and rudder;
measured: roll rate p and yaw rate r; performance: the four airframe states and both
controls, from disturbances at both actuator inputs).

* ``redesign``: :class:`redesign.design.tuning.tuner.TuningProblem` searched from the
  start K = 0 and ``STARTS`` random points (BFGS with gradient sampling; the norm by the
  Hamiltonian pencil);
* baseline: scipy's Nelder-Mead from the same points on the H-infinity norm taken from
  python-control frequency responses (``control.StateSpace.__call__`` on a
  2000-point log grid, all frequencies at once), the closed loop built by
  ``StateSpace.lft``; an unstable loop scores 1e6.

Both answers are then judged by the same exact norm (``redesign.analysis.norms``).
The target: the same or a better optimum, at least 10 times faster.

Run: ``python benchmarks/bench_tuning.py [--starts 3]``
"""

import argparse
import time
import warnings

import numpy as np

A_AIR = [[-0.254, 0, -1, 0.182], [-15.969, -8.395, 2.19, 0], [4.549, -0.349, -0.76, 0],
         [0, 1, 0, 0]]
B_AIR = [[0, 0.0246], [23.09, 5.47], [-0.05, -3.91], [0, 0]]
TAU = 0.1  # s, actuator lag


def plant_matrices():
    """(A, B, C, D) with inputs (d1, d2, u1, u2) and outputs (beta, p, r, phi, u1, u2, p, r)."""
    A = np.zeros((6, 6))
    A[:4, :4] = A_AIR
    A[:4, 4:] = B_AIR
    A[4:, 4:] = -np.eye(2) / TAU
    Bu = np.zeros((6, 2))
    Bu[4:, :] = np.eye(2) / TAU
    B = np.hstack([Bu, Bu])  # disturbances enter where the commands do
    C = np.vstack([np.hstack([np.eye(4), np.zeros((4, 2))]), np.zeros((2, 6)),
                   np.eye(6)[[1, 2]]])
    D = np.zeros((8, 4))
    D[4:6, 2:4] = np.eye(2)
    return A, B, C, D


def ours(starts, seed):
    from redesign.design.tuning.goals import Goal
    from redesign.design.tuning.loop import GeneralisedPlant
    from redesign.design.tuning.structures import Tunable, make_structure
    from redesign.design.tuning.tuner import TuningProblem

    A, B, C, D = plant_matrices()
    names_in = ["d1", "d2", "u1", "u2"]
    names_out = ["beta", "p", "r", "phi", "u1o", "u2o", "pm", "rm"]
    plant = GeneralisedPlant.from_matrices(A, B, C, D, names_in, names_out,
                                           {"w": ["d1", "d2"], "u": ["u1", "u2"],
                                            "z": names_out[:6], "y": ["pm", "rm"]})
    s = make_structure("static", [Tunable(n, 0.0, -10, 10) for n in
                                  ("K11", "K12", "K21", "K22")], {}, 2, 2)
    tp = TuningProblem(s, [Goal("hinf", 1.0)], [plant])
    found = tp.search(starts, seed)
    return found[0].x, tp


def baseline(points):
    import control
    from scipy.optimize import minimize

    A, B, C, D = plant_matrices()
    P = control.ss(A, B, C, D)
    w = np.logspace(-3, 3, 2000)

    def norm(k):
        T = P.lft(control.ss([], [], [], np.reshape(k, (2, 2))), nu=2, ny=2)
        if np.linalg.eigvals(T.A).real.max() >= 0:
            return 1e6
        G = np.moveaxis(T(1j * w), -1, 0)
        return float(np.linalg.svd(G, compute_uv=False)[:, 0].max())

    best = None
    for x0 in points:
        r = minimize(norm, x0, method="Nelder-Mead",
                     options={"xatol": 1e-8, "fatol": 1e-10, "maxiter": 4000})
        if best is None or r.fun < best.fun:
            best = r
    return best.x


def main():
    from redesign.analysis.norms import hinf_norm

    parser = argparse.ArgumentParser()
    parser.add_argument("--starts", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    t0 = time.perf_counter()
    x_ours, tp = ours(args.starts, args.seed)
    t_ours = time.perf_counter() - t0
    rng = np.random.default_rng(args.seed)
    points = [tp.structure.start] + tp.random_starts(args.starts, rng)
    t0 = time.perf_counter()
    x_base = baseline(points)
    t_base = time.perf_counter() - t0
    v_ours = hinf_norm(*tp.closed(0)(x_ours))[0]
    v_base = hinf_norm(*tp.closed(0)(tp.clip(x_base)))[0] if np.all(
        np.abs(x_base) <= 10) else hinf_norm(*tp.closed(0)(x_base))[0]
    print(f"redesign : ||T||_inf = {v_ours:.8g} in {t_ours:.2f} s, K = {np.round(x_ours, 5)}")
    print(f"baseline : ||T||_inf = {v_base:.8g} in {t_base:.2f} s, K = {np.round(x_base, 5)}")
    print(f"speed-up {t_base / t_ours:.1f}x; optimum {'same or better' if v_ours <= v_base * (1 + 1e-6) else 'WORSE'}"
          f" ({(v_base - v_ours) / v_base:+.2e} relative)")


if __name__ == "__main__":
    main()
