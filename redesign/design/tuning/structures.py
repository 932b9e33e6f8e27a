"""Controller structures: the matrices (Ak, Bk, Ck, Dk) of u = C(s) y as functions of the
tunables.

Every structure maps the vector x of its free tunables (in the order of ``names``) to
the controller's state-space matrices, continuous unless ``T`` is given:

``static``
    u = K y, K of nu x ny; every entry free, or only those of ``mask`` (the others
    fixed at ``K``'s given value). Tunables ``K11``, ``K12``, ... (row, column from 1;
    ``K1_10`` where an index exceeds 9).
``pid``
    Per loop i (u_i from y_i, nu = ny loops, no cross terms):
    C_i(s) = kp + ki / s + kd s / (tf s + 1). Tunables ``kp``, ``ki``, ``kd``, ``tf``
    (with the loop number appended, ``kp1``, ``kp2``, where there are several loops);
    a term not listed is fixed at 0, and tf must be given (> 0) wherever kd is.
``lead-lag``
    Per loop: C_i(s) = k (s + z) / (s + p), tunables ``k``, ``z``, ``p`` (numbered as
    for ``pid``); p > 0 keeps the compensator stable.
``state-space``
    Order k: Ak (k x k), Bk (k x ny), Ck (nu x k), Dk (nu x ny), every entry free
    (``Ak11``, ..., ``Dk11``) unless fixed by the given matrices with a mask.
``expressions``
    ``K`` (static) or ``A``, ``B``, ``C``, ``D`` (dynamic) whose entries are numbers or
    expressions in the named tunables (:mod:`redesign.models.expressions`).

With a sampling period ``T`` the controller is discrete: ``pid`` and ``lead-lag`` by the
bilinear (Tustin) map of their continuous realisation, ``state-space`` and
``expressions`` matrices as given (they are then the discrete controller's own).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import ParameterError

STRUCTURES = ("static", "pid", "lead-lag", "state-space", "expressions")


@dataclass(frozen=True)
class Tunable:
    """One tunable: its start and its range [lower, upper]."""

    name: str
    start: float
    lower: float
    upper: float


def entry_name(prefix, i, j):
    """``K12`` for row 1, column 2 (from 1); ``K1_10`` where an index exceeds 9."""
    return f"{prefix}{i + 1}{j + 1}" if i < 9 and j < 9 else f"{prefix}{i + 1}_{j + 1}"


@dataclass
class Structure:
    """A controller structure (see the module notes); ``tunables`` are the free ones.

    Subclasses define :meth:`matrices` of the values of every named quantity.
    """

    tunables: list[Tunable]
    fixed: dict[str, float]
    nu: int
    ny: int
    T: float | None = None
    #: The structure's name (``static``, ``pid``, ...).
    kind = ""

    @property
    def names(self):
        return tuple(t.name for t in self.tunables)

    @property
    def start(self):
        return np.array([t.start for t in self.tunables], float)

    @property
    def lower(self):
        return np.array([t.lower for t in self.tunables], float)

    @property
    def upper(self):
        return np.array([t.upper for t in self.tunables], float)

    def values(self, x):
        """Every named quantity at x: the free tunables from x, the others fixed."""
        return {**self.fixed, **dict(zip(self.names, (float(v) for v in np.ravel(x))))}

    def matrices(self, x):
        """(Ak, Bk, Ck, Dk) of the controller at x (discrete with ``T``)."""
        Ak, Bk, Ck, Dk = self.continuous_matrices(self.values(x))
        if self.T is None or not self.DISCRETISED or Ak.shape[0] == 0:
            return Ak, Bk, Ck, Dk
        return tustin(Ak, Bk, Ck, Dk, self.T)

    #: Whether the structure is continuous and discretised by Tustin for a given T.
    DISCRETISED = True


def tustin(Ak, Bk, Ck, Dk, T):
    """The bilinear (Tustin) discretisation s = (2/T)(z - 1)/(z + 1) of a realisation."""
    k = Ak.shape[0]
    M = np.linalg.inv(np.eye(k) - Ak * (T / 2.0))
    return (M @ (np.eye(k) + Ak * (T / 2.0)), M @ Bk * T, Ck @ M,
            Dk + Ck @ M @ Bk * (T / 2.0))


class Static(Structure):
    """u = K y (see the module notes)."""

    kind = "static"
    DISCRETISED = False

    def continuous_matrices(self, v):
        K = np.array([[v[entry_name("K", i, j)] for j in range(self.ny)]
                      for i in range(self.nu)], float)
        return (np.zeros((0, 0)), np.zeros((0, self.ny)), np.zeros((self.nu, 0)), K)


def loop_suffix(loops, i):
    """'' for one loop, else the loop number from 1."""
    return "" if loops == 1 else str(i + 1)


class Pid(Structure):
    """kp + ki/s + kd s/(tf s + 1) per loop (see the module notes)."""

    kind = "pid"

    def terms(self):
        """Per loop, which of the integral and derivative terms exist (listed, or fixed
        nonzero)."""
        out = []
        for i in range(self.nu):
            sfx = loop_suffix(self.nu, i)
            free = set(self.names)
            has_i = f"ki{sfx}" in free or self.fixed.get(f"ki{sfx}", 0.0) != 0.0
            has_d = f"kd{sfx}" in free or self.fixed.get(f"kd{sfx}", 0.0) != 0.0
            out.append((sfx, has_i, has_d))
        return out

    def continuous_matrices(self, v):
        blocks = []
        for i, (sfx, has_i, has_d) in enumerate(self.terms()):
            a, b, c = [], [], []
            if has_i:  # x_i' = y, contributes ki x_i
                a.append(0.0)
                b.append(1.0)
                c.append(v[f"ki{sfx}"])
            d = v.get(f"kp{sfx}", 0.0)
            if has_d:  # x_d' = (y - x_d)/tf, contributes kd (y - x_d)/tf
                tf = v[f"tf{sfx}"]
                if not tf > 0.0:
                    raise ParameterError(f"tf{sfx} must be > 0; got {tf:g}")
                a.append(-1.0 / tf)
                b.append(1.0 / tf)
                c.append(-v[f"kd{sfx}"] / tf)
                d = d + v[f"kd{sfx}"] / tf
            blocks.append((np.diag(a), np.array(b)[:, None], np.array(c)[None, :], d, i))
        return diagonal_blocks(blocks, self.nu)


class LeadLag(Structure):
    """k (s + z)/(s + p) per loop (see the module notes)."""

    kind = "lead-lag"

    def continuous_matrices(self, v):
        blocks = []
        for i in range(self.nu):
            sfx = loop_suffix(self.nu, i)
            k, z, p = v[f"k{sfx}"], v[f"z{sfx}"], v[f"p{sfx}"]
            blocks.append((np.array([[-p]]), np.array([[1.0]]), np.array([[k * (z - p)]]), k, i))
        return diagonal_blocks(blocks, self.nu)


def diagonal_blocks(blocks, loops):
    """The block-diagonal realisation of one SISO controller per loop (u_i from y_i)."""
    n = sum(b[0].shape[0] for b in blocks)
    Ak, Bk, Ck, Dk = np.zeros((n, n)), np.zeros((n, loops)), np.zeros((loops, n)), \
        np.zeros((loops, loops))
    at = 0
    for a, b, c, d, i in blocks:
        k = a.shape[0]
        Ak[at:at + k, at:at + k] = a
        Bk[at:at + k, i:i + 1] = b
        Ck[i:i + 1, at:at + k] = c
        Dk[i, i] = d
        at += k
    return Ak, Bk, Ck, Dk


class StateSpaceController(Structure):
    """A fixed-order controller with free matrix entries (see the module notes)."""

    kind = "state-space"
    DISCRETISED = False
    k: int = 1

    def continuous_matrices(self, v):
        k, nu, ny = self.k, self.nu, self.ny
        shapes = {"Ak": (k, k), "Bk": (k, ny), "Ck": (nu, k), "Dk": (nu, ny)}
        return tuple(np.array([[v[entry_name(key, i, j)] for j in range(c)] for i in range(r)],
                              float).reshape(r, c) for key, (r, c) in shapes.items())


class Expressions(Structure):
    """Matrices whose entries are numbers or expressions in the tunables."""

    kind = "expressions"
    DISCRETISED = False
    #: {"K": rows} or {"A": rows, "B": ..., "C": ..., "D": ...}, entries float or parsed
    #: (set by :func:`make_structure`).
    entries: dict | None = None

    def continuous_matrices(self, v):
        from ...models.expressions import numpy_functions

        functions = numpy_functions()

        def build(key, rows, cols):
            rows_ = self.entries.get(key)
            if rows_ is None:
                return np.zeros((rows, cols))
            with np.errstate(all="ignore"):
                M = np.array([[float(f(v, functions)) if callable(f) else float(f) for f in row]
                              for row in rows_], float)
            return M.reshape(rows, cols)

        if "K" in self.entries:
            return (np.zeros((0, 0)), np.zeros((0, self.ny)), np.zeros((self.nu, 0)),
                    build("K", self.nu, self.ny))
        k = len(self.entries["A"])
        return (build("A", k, k), build("B", k, self.ny), build("C", self.nu, k),
                build("D", self.nu, self.ny))


class ModelParameters(Structure):
    """Tunables that are parameters of a parametric model whose closed loop holds the
    controller (the P66 loop's Lag/TAUROD and tau_th): no controller matrices."""

    kind = "parameters"

    def matrices(self, x):
        raise TypeError("structure parameters has no controller matrices: the model's "
                        "closed loop holds them")


CLASSES = {"parameters": ModelParameters, "static": Static, "pid": Pid, "lead-lag": LeadLag, "state-space": StateSpaceController,
           "expressions": Expressions}


def structure_names(kind, nu, ny, order=1):
    """Every tunable name the structure ``kind`` knows for nu inputs and ny measurements
    (``expressions``: none, the user names them)."""
    if kind == "static":
        return [entry_name("K", i, j) for i in range(nu) for j in range(ny)]
    if kind in ("pid", "lead-lag"):
        terms = ("kp", "ki", "kd", "tf") if kind == "pid" else ("k", "z", "p")
        return [f"{t}{loop_suffix(nu, i)}" for i in range(nu) for t in terms]
    if kind == "state-space":
        shapes = {"Ak": (order, order), "Bk": (order, ny), "Ck": (nu, order), "Dk": (nu, ny)}
        return [entry_name(key, i, j) for key, (r, c) in shapes.items()
                for i in range(r) for j in range(c)]
    return []


def make_structure(kind, tunables, fixed, nu, ny, T=None, order=1, entries=None):
    """The structure ``kind`` with its free ``tunables`` (list of :class:`Tunable`) and the
    ``fixed`` values of the others (``pid``: unlisted terms are 0)."""
    cls = CLASSES[kind]
    s = cls(list(tunables), dict(fixed), nu, ny, T)
    if kind == "pid":
        for name in structure_names("pid", nu, ny):
            if name not in s.names and name not in s.fixed:
                s.fixed[name] = 0.0
        for sfx, _, has_d in s.terms():
            if has_d and f"tf{sfx}" not in s.names and not s.fixed.get(f"tf{sfx}", 0.0) > 0:
                raise ParameterError(f"a derivative term needs tf{sfx} > 0 (the filter time "
                                     "constant, s): give it a value or make it tunable",
                                     f"tf{sfx}")
    if kind == "state-space":
        s.k = order
    if kind == "expressions":
        s.entries = dict(entries)
    return s
