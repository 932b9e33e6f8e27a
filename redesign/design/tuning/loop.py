"""The generalised plant and the loops a controller closes on it.

The plant has exogenous inputs w and controls u, performance outputs z and
measurements y::

    x' = A x + Bw w + Bu u        (x(k+1) = ... for a discrete plant, period dt)
    z  = Cz x + Dzw w + Dzu u
    y  = Cy x + Dyw w + Dyu u

and the controller u = C(s) y is ``xk' = Ak xk + Bk y``, ``u = Ck xk + Dk y``. No sign is
implied: for negative feedback the plant's y carries it (y = -output, or the error).
Where Dyu is not zero the algebraic loop u = Ck xk + Dk (... + Dyu u) is solved exactly;
it must be well posed (I - Dk Dyu invertible).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import ParameterError


@dataclass
class GeneralisedPlant:
    """The plant split by signals (see the module notes); ``dt`` None for continuous."""

    A: np.ndarray
    Bw: np.ndarray
    Bu: np.ndarray
    Cz: np.ndarray
    Cy: np.ndarray
    Dzw: np.ndarray
    Dzu: np.ndarray
    Dyw: np.ndarray
    Dyu: np.ndarray
    dt: float | None
    w: tuple
    u: tuple
    z: tuple
    y: tuple

    @classmethod
    def from_matrices(cls, A, B, C, D, inputs, outputs, signals, dt=None):
        """Split (A, B, C, D) with named ``inputs`` and ``outputs`` by ``signals`` =
        {w: [...], u: [...], z: [...], y: [...]} (names of those inputs and outputs)."""
        A = np.atleast_2d(np.asarray(A, float))
        B, C, D = (np.atleast_2d(np.asarray(M, float)) for M in (B, C, D))
        inputs, outputs = list(inputs), list(outputs)
        iw = [inputs.index(s) for s in signals.get("w", [])]
        iu = [inputs.index(s) for s in signals["u"]]
        iz = [outputs.index(s) for s in signals.get("z", [])]
        iy = [outputs.index(s) for s in signals["y"]]
        n = A.shape[0]
        B, C = B.reshape(n, len(inputs)), C.reshape(len(outputs), n)
        D = D.reshape(len(outputs), len(inputs))
        return cls(A, B[:, iw], B[:, iu], C[iz], C[iy], D[np.ix_(iz, iw)], D[np.ix_(iz, iu)],
                   D[np.ix_(iy, iw)], D[np.ix_(iy, iu)], dt,
                   tuple(signals.get("w", [])), tuple(signals["u"]),
                   tuple(signals.get("z", [])), tuple(signals["y"]))

    def sampled(self, T):
        """The plant sampled by an exact zero-order hold of period T (w held as u is)."""
        from ...analysis.sampling import zoh

        if self.dt is not None:
            raise ParameterError("the plant is discrete already; a controller period T must "
                                 "equal its dt")
        phi, theta = zoh(self.A, np.hstack([self.Bw, self.Bu]), T)
        nw = self.Bw.shape[1]
        return GeneralisedPlant(phi, theta[:, :nw], theta[:, nw:], self.Cz, self.Cy, self.Dzw,
                                self.Dzu, self.Dyw, self.Dyu, T, self.w, self.u, self.z, self.y)


def _block(rows):
    """``np.block`` of matrices that may carry a leading axis of models (broadcast): each
    block assigned into one allocation (the cheapest route for small matrices)."""
    lead = np.broadcast_shapes(*(b.shape[:-2] for row in rows for b in row))
    heights = [row[0].shape[-2] for row in rows]
    widths = [b.shape[-1] for b in rows[0]]
    out = np.empty(lead + (sum(heights), sum(widths)),
                   np.result_type(*(b for row in rows for b in row)))
    r = 0
    for row, h in zip(rows, heights):
        c = 0
        for b, w in zip(row, widths):
            out[..., r:r + h, c:c + w] = b
            c += w
        r += h
    return out


def _feedback(plant, Ak, Bk, Ck, Dk, keep):
    """``u = Ux x + Uk xk + Ue e`` where the controller's outputs ``keep`` (a 0/1 vector)
    reach the plant and e enters in place of the others; e = (w) if all are kept."""
    nu = plant.Bu.shape[-1]
    P = np.diag(keep.astype(float))
    M = np.eye(nu) - P @ Dk @ plant.Dyu
    try:
        N = np.linalg.inv(M)
    except np.linalg.LinAlgError:
        raise ParameterError("the loop is not well posed: I - Dk Dyu is singular") from None
    return N @ P @ Dk @ plant.Cy, N @ P @ Ck, N


def closed_loop(plant, Ak, Bk, Ck, Dk):
    """(A, B, C, D) of the closed loop from w to z, state [x; xk]; for plants stacked by
    :func:`stack_plants`, every model's at once (a leading axis of models)."""
    if not plant.Dyu.any():  # no algebraic loop: u = Ck xk + Dk y
        BuDk = plant.Bu @ Dk
        A = _block([[plant.A + BuDk @ plant.Cy, plant.Bu @ Ck], [Bk @ plant.Cy, Ak]])
        B = _block([[plant.Bw + BuDk @ plant.Dyw], [Bk @ plant.Dyw]])
        DzuDk = plant.Dzu @ Dk
        C = _block([[plant.Cz + DzuDk @ plant.Cy, plant.Dzu @ Ck]])
        return A, B, C, plant.Dzw + DzuDk @ plant.Dyw
    keep = np.ones(plant.Bu.shape[-1])
    Ux, Uk, N = _feedback(plant, Ak, Bk, Ck, Dk, keep)
    Uw = N @ Dk @ plant.Dyw
    Yx = plant.Cy + plant.Dyu @ Ux
    Yk = plant.Dyu @ Uk
    Yw = plant.Dyw + plant.Dyu @ Uw
    A = _block([[plant.A + plant.Bu @ Ux, plant.Bu @ Uk], [Bk @ Yx, Ak + Bk @ Yk]])
    B = _block([[plant.Bw + plant.Bu @ Uw], [Bk @ Yw]])
    C = _block([[plant.Cz + plant.Dzu @ Ux, plant.Dzu @ Uk]])
    D = plant.Dzw + plant.Dzu @ Uw
    return A, B, C, D


def stack_plants(plants):
    """One :class:`GeneralisedPlant` whose matrices carry a leading axis of models, for
    :func:`closed_loop` to close every loop at once; None unless the plants have one
    shape and one period."""
    first = plants[0]
    keys = ("A", "Bw", "Bu", "Cz", "Cy", "Dzw", "Dzu", "Dyw", "Dyu")
    if len(plants) < 2 or any(p.dt != first.dt or any(
            getattr(p, k).shape != getattr(first, k).shape for k in keys) for p in plants):
        return None
    return GeneralisedPlant(*(np.stack([getattr(p, k) for p in plants]) for k in keys),
                            first.dt, first.w, first.u, first.z, first.y)


def loop_at_input(plant, Ak, Bk, Ck, Dk, i):
    """(A, B, C, D) of the loop transfer L_i broken at the plant input u_i, the other loops
    closed (for stacked plants, every model's), in the negative-feedback convention: the
    loop is stable with margins where 1 + L_i(s) keeps its distance from 0
    (``control.stability_margins``'s convention)."""
    nu = plant.Bu.shape[-1]
    keep = np.ones(nu)
    keep[i] = 0.0
    Ux, Uk, N = _feedback(plant, Ak, Bk, Ck, Dk, keep)
    Uv = N[..., :, i:i + 1]
    Yx = plant.Cy + plant.Dyu @ Ux
    Yk = plant.Dyu @ Uk
    Yv = plant.Dyu @ Uv
    A = _block([[plant.A + plant.Bu @ Ux, plant.Bu @ Uk], [Bk @ Yx, Ak + Bk @ Yk]])
    B = _block([[plant.Bu @ Uv], [Bk @ Yv]])
    # the controller's output i, the signal that would have entered u_i
    C = _block([[Dk[i:i + 1] @ Yx, Ck[i:i + 1] + Dk[i:i + 1] @ Yk]])
    D = Dk[i:i + 1] @ Yv
    return A, -B, C, -D
