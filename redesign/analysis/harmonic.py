"""Harmonic balance: solving 1 + N(A) G(x) = 0 for (x, A), with x = omega or T.

The complex equation is two real ones in two unknowns (Kuo & Singh 1974, eq.
7-11, 7-17). Unknowns are handled in logarithms, y = (ln x, ln A), so both stay
positive and the two scales (omega ~ 1 rad/s, A ~ 1e-6 rad) weigh alike.

Three routes, which the problem kinds cross-check:

* :func:`newton` - Newton's method (eq. 7-7) with a central-difference
  Jacobian and a backtracking step, vectorised over many starts;
* :func:`quasi_newton` - MINPACK's hybrid method (``scipy.optimize.root``,
  ``hybr``): a forward-difference Jacobian kept current by Broyden rank-one
  updates, the quasi-Newton family of Brown's method used by the seed;
* :func:`scan` - every solution in a box: the zero contours of Re and Im are
  bracketed on a grid, each bracket is polished by Newton, and the signed
  count of the solutions is checked against the winding number of the
  residual around the box (the Brouwer degree), so a missed solution shows.

For x = omega, :func:`loeb` classifies a solution by Loeb's criterion.
"""

from dataclasses import dataclass, field

import numpy as np

TOL_RESIDUAL = 1e-11
TOL_STEP = 1e-9
FD_STEP = 1e-6


@dataclass
class Balance:
    """The equation 1 + N(A) G(x) = 0.

    Parameters
    ----------
    N : callable
        ndarray of amplitudes A (> 0) -> complex ndarray of the same shape.
    G : callable
        ndarray of x (> 0: omega in rad/s or T in s) -> complex ndarray.
    """

    N: object
    G: object

    def residual_log(self, Y):
        """1 + N G at rows (ln x, ln A) of ``Y`` (shape (k, 2)); complex (k,).

        Rows outside the representable range (x or A overflowing or vanishing) give nan,
        which the solvers treat as a failed step.
        """
        Y = np.atleast_2d(np.asarray(Y, float))
        out = np.full(len(Y), np.nan + 0j)
        ok = np.all(np.isfinite(Y) & (np.abs(Y) < 700.0), axis=1)
        if ok.any():
            X = np.exp(Y[ok])
            out[ok] = 1.0 + self.N(X[:, 1]) * self.G(X[:, 0])
        return out

    def grid(self, x, a):
        """1 + N G on the grid x (rows) by A (columns): shape (len(x), len(a))."""
        return 1.0 + self.G(x)[:, None] * self.N(a)[None, :]

    def jacobian_log(self, Y):
        """d(Re, Im)/d(ln x, ln A) by central differences; shape (k, 2, 2)."""
        Y = np.atleast_2d(Y)
        J = np.empty((len(Y), 2, 2))
        for j in range(2):
            e = np.zeros(2)
            e[j] = FD_STEP
            d = (self.residual_log(Y + e) - self.residual_log(Y - e)) / (2 * FD_STEP)
            J[:, 0, j], J[:, 1, j] = d.real, d.imag
        return J


@dataclass
class Root:
    """One solution (x, A) of a :class:`Balance` and how it was reached."""

    x: float
    amplitude: float
    residual: float
    converged: bool
    iterations: int
    history: list = field(default_factory=list)
    det_jacobian: float = float("nan")
    method: str = "newton"


def newton(balance, starts, max_iter=60):
    """Damped Newton from each row (x0, A0) of ``starts``; vectorised over the rows.

    Each step solves J dy = -F in log coordinates, is limited to |dy| <= 2 and is
    halved (up to 20 times) until |F| decreases. A row converges when |F| <=
    1e-11 and the last step is <= 1e-9 (relative change of x and A; near small amplitudes
    the residual has a rounding floor of ~1e-12, below which steps only jitter).

    Returns
    -------
    list of Root
        One per start, with the iterates (x, A) in ``history``.
    """
    X0 = np.atleast_2d(np.asarray(starts, float))
    if np.any(~np.isfinite(X0)) or np.any(X0 <= 0):
        raise ValueError("starts must be finite and > 0")
    Y = np.log(X0)
    F = balance.residual_log(Y)
    k = len(Y)
    active = np.isfinite(F)
    done = np.zeros(k, bool)
    iters = np.zeros(k, int)
    hist = [[tuple(x)] for x in X0]
    for _ in range(max_iter):
        idx = np.flatnonzero(active & ~done)
        if not len(idx):
            break
        J = balance.jacobian_log(Y[idx])
        rhs = -np.stack([F[idx].real, F[idx].imag], -1)
        det = np.linalg.det(J)
        ok = np.isfinite(det) & (np.abs(det) > 1e-300)
        step = np.zeros((len(idx), 2))
        step[ok] = np.linalg.solve(J[ok], rhs[ok][..., None])[..., 0]
        active[idx[~ok]] = False
        size = np.abs(step).max(axis=1)
        step *= np.minimum(1.0, 2.0 / np.maximum(size, 1e-300))[:, None]
        f0 = np.abs(F[idx])
        trial, ftrial = Y[idx] + step, balance.residual_log(Y[idx] + step)
        for _ in range(20):
            worse = ~(np.abs(ftrial) < f0) & ok & (f0 > TOL_RESIDUAL)
            if not worse.any():
                break
            step[worse] /= 2
            trial[worse] = Y[idx][worse] + step[worse]
            ftrial[worse] = balance.residual_log(trial[worse])
        Y[idx], F[idx] = trial, ftrial
        iters[idx] += 1
        for i, y in zip(idx, trial):
            hist[i].append(tuple(np.exp(y)))
        small = (np.abs(ftrial) <= TOL_RESIDUAL) & (np.abs(step).max(axis=1) <= TOL_STEP)
        done[idx[small & ok]] = True
        active[idx[~np.isfinite(ftrial)]] = False
    dets = np.full(k, np.nan)
    if done.any():
        dets[done] = np.linalg.det(balance.jacobian_log(Y[done]))
    X = np.exp(Y)
    return [Root(float(X[i, 0]), float(X[i, 1]), float(abs(F[i])), bool(done[i]), int(iters[i]),
                 hist[i], float(dets[i])) for i in range(k)]


def quasi_newton(balance, start):
    """MINPACK hybrid (Powell dogleg + Broyden updates) from one start (x0, A0).

    Converged when scipy reports success and |F| <= 1e-11 at the returned point.
    """
    from scipy.optimize import root

    y0 = np.log(np.asarray(start, float))

    def fun(y):
        f = balance.residual_log(y)[0]
        return [f.real, f.imag] if np.isfinite(f) else [1e10, 1e10]

    sol = root(fun, y0, method="hybr", options={"xtol": 1e-13})
    f = abs(balance.residual_log(sol.x)[0])
    x = np.exp(sol.x)
    return Root(float(x[0]), float(x[1]), float(f), bool(sol.success and f <= TOL_RESIDUAL),
                int(sol.nfev), [tuple(np.exp(y0)), tuple(x)],
                float(np.linalg.det(balance.jacobian_log(sol.x)[0])), "hybr")


def _boundary(x_box, a_box, points):
    """Counter-clockwise boundary of the log box, ``points`` per side, closed."""
    lx, la = np.log(x_box), np.log(a_box)
    t = np.linspace(0.0, 1.0, points, endpoint=False)
    sides = [np.stack([lx[0] + (lx[1] - lx[0]) * t, np.full_like(t, la[0])], -1),
             np.stack([np.full_like(t, lx[1]), la[0] + (la[1] - la[0]) * t], -1),
             np.stack([lx[1] - (lx[1] - lx[0]) * t, np.full_like(t, la[1])], -1),
             np.stack([np.full_like(t, lx[0]), la[1] - (la[1] - la[0]) * t], -1)]
    path = np.concatenate(sides)
    return np.vstack([path, path[:1]])


def winding_number(balance, x_box, a_box, points=2000, max_points=64000):
    """Winding number of 1 + N G around the box (counter-clockwise in (ln x, ln A)).

    Equals the sum over the solutions inside of sign det J (the Brouwer degree).
    The boundary is refined until no step turns the residual by more than 0.5 rad;
    ``None`` if that fails (a solution on or very near the boundary).
    """
    while points <= max_points:
        f = balance.residual_log(_boundary(x_box, a_box, points))
        if np.all(np.isfinite(f)) and np.all(f != 0):
            turn = np.angle(f[1:] / f[:-1])
            if np.abs(turn).max() < 0.5:
                return int(round(turn.sum() / (2 * np.pi)))
        points *= 2
    return None


@dataclass
class Scan:
    """All solutions found in a box, and the degree check."""

    roots: list
    winding: int | None
    brackets: int

    @property
    def degree(self):
        return int(sum(np.sign(r.det_jacobian) for r in self.roots))

    @property
    def complete(self):
        """True when the signed count of the solutions equals the winding number."""
        return self.winding is not None and self.winding == self.degree


def scan(balance, x_box, a_box, points=160):
    """Every solution of 1 + N G = 0 with x in ``x_box`` and A in ``a_box``.

    ``balance`` is a :class:`Balance` or any object with its ``grid``,
    ``residual_log`` and ``jacobian_log`` (e.g.
    :class:`redesign.design.nonlinear_loop.PhaseBalance`, where N depends on x).

    A ``points`` x ``points`` logarithmic grid brackets the cells where both
    Re and Im change sign; Newton polishes each bracket (and its neighbours'
    centres if the bracket fails); solutions inside the box are kept once
    (relative 1e-7).
    """
    lx = np.linspace(*np.log(x_box), points)
    la = np.linspace(*np.log(a_box), points)
    F = balance.grid(np.exp(lx), np.exp(la))
    cells = []
    for part in (F.real, F.imag):
        s = np.sign(part)
        corners = np.stack([s[:-1, :-1], s[1:, :-1], s[:-1, 1:], s[1:, 1:]])
        cells.append((corners.max(axis=0) > 0) & (corners.min(axis=0) < 0))
    both = cells[0] & cells[1]
    i, j = np.nonzero(both)
    starts = np.stack([np.exp((lx[i] + lx[i + 1]) / 2), np.exp((la[j] + la[j + 1]) / 2)], -1)
    roots = newton(balance, starts) if len(starts) else []
    found = []
    lo, hi = np.array([x_box[0], a_box[0]]), np.array([x_box[1], a_box[1]])
    for r in roots:
        p = np.array([r.x, r.amplitude])
        if not r.converged or np.any(p < lo * (1 - 1e-12)) or np.any(p > hi * (1 + 1e-12)):
            continue
        if any(abs(r.x / q.x - 1) < 1e-7 and abs(r.amplitude / q.amplitude - 1) < 1e-7
               for q in found):
            continue
        r.method = "scan + newton"
        found.append(r)
    found.sort(key=lambda r: (r.x, r.amplitude))
    return Scan(found, winding_number(balance, x_box, a_box), int(len(starts)))


def loeb(balance, root):
    """Loeb's criterion at a continuous solution (x = omega): (stable, d sigma/dA).

    Writing P(s, A) = 1 + N(A) G(s) = U + jV on s = j omega, a perturbation of A
    moves the root s = sigma + j omega by d sigma/dA = -(U_A V_w - U_w V_A)/(U_w^2 + V_w^2)
    (Cauchy-Riemann: dP/ds = V_w - j U_w). The limit cycle is stable when a larger
    amplitude makes the loop decay, d sigma/dA < 0 (Loeb 1956; Gelb & Vander Velde 1968, ch. 2).

    Returns
    -------
    stable : bool
    dsigma_dA : float
        1/(s rad).
    """
    Y = np.log([[root.x, root.amplitude]])
    J = balance.jacobian_log(Y)[0]
    (u_w, u_a), (v_w, v_a) = J[0] / [root.x, root.amplitude], J[1] / [root.x, root.amplitude]
    d = -(u_a * v_w - u_w * v_a) / (u_w ** 2 + v_w ** 2)
    return bool(d < 0), float(d)


def continuation(make_balance, values, start, substeps=4):
    """Follow a solution through a sequence of parameter values (n, phi or gamma).

    ``make_balance(value)`` gives the Balance at a value; each solve starts from the
    previous solution (as in the seed's Figs. 7-5 ... 7-11). If Newton fails
    between two numeric values, the step is split into ``substeps`` and retried.

    Returns
    -------
    list of (value, Root)
        Stops at the first value that cannot be reached.
    """
    out, x = [], np.asarray(start, float)
    previous = None
    for value in values:
        root = newton(make_balance(value), [x])[0]
        if not root.converged and previous is not None and substeps > 1 and not isinstance(
                value, (int, np.integer)):
            y = x
            for v in np.linspace(previous, value, substeps + 1)[1:]:
                root = newton(make_balance(v), [y])[0]
                if not root.converged:
                    break
                y = np.array([root.x, root.amplitude])
        out.append((value, root))
        if not root.converged:
            break
        x, previous = np.array([root.x, root.amplitude]), value
    return out
