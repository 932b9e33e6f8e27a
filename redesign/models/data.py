"""Plants given as data: ``[model] name = "state-space"`` or ``"transfer-function"``.

A user's own plant needs no code. The ``[model]`` table carries the matrices
(or the transfer function), and validation checks shapes, finiteness and
names with one line naming the field::

    [model]
    name = "state-space"
    A = [[0, 1, 0], [0, -0.5, 2.0], [0, -4.0, -20.0]]
    B = [[0], [0], [10.0]]
    C = [[1, 0, 0]]              # optional: C = I
    D = [[0]]                    # optional: D = 0
    dt = 0.01                    # optional: the matrices are already discrete (s)
    states = ["position", "speed", "current"]
    inputs = ["voltage"]
    outputs = ["position"]
    units = {position = "rad", speed = "rad/s", current = "A", voltage = "V"}

    [model]
    name = "transfer-function"
    num = [10.0]                 # highest power first; nested lists for MIMO
    den = [1.0, 20.5, 18.0, 0.0] # (num[i][j], den[i][j]: output i, input j)

A transfer function is realised with python-control (``control.tf2ss``, a
minimal state-space realisation); its states are then named ``x1 ... xn``.

:func:`bind` turns the validated table into a model object with the
interface of the built-in plants (``ORDER``, ``state_space``,
``output_matrix``, ``sampling_period``, names and units), so every kind
that works on a general linear plant accepts it.
"""

import math

import numpy as np

from ..errors import ParameterError

STATE_SPACE_KEYS = {"A", "B", "C", "D", "dt", "states", "inputs", "outputs", "units"}
TRANSFER_KEYS = {"num", "den", "dt", "inputs", "outputs", "units"}
#: Largest state dimension accepted (a dense eigenvalue problem of this size is instant).
MAX_ORDER = 200


def _fail(message, key):
    raise ParameterError(message, key)


def _matrix(value, key, rows=None, cols=None):
    """A finite 2-D float matrix from nested lists, of the given shape if given."""
    if not isinstance(value, list) or not value or not all(isinstance(r, list) for r in value):
        _fail("must be a matrix: a non-empty list of rows, e.g. [[0, 1], [-2, -3]]", key)
    width = len(value[0])
    if width == 0 or any(len(r) != width for r in value):
        _fail("rows must be non-empty and of equal length", key)
    for i, row in enumerate(value):
        for j, x in enumerate(row):
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
                _fail(f"entry [{i}][{j}] must be a finite number; got {x!r}", key)
    M = np.array(value, dtype=float)
    if rows is not None and M.shape[0] != rows:
        _fail(f"must have {rows} rows; got {M.shape[0]}", key)
    if cols is not None and M.shape[1] != cols:
        _fail(f"must have {cols} columns; got {M.shape[1]}", key)
    return M


def _names(value, key, count, default_prefix):
    if value is None:
        return [f"{default_prefix}{i + 1}" for i in range(count)]
    if not isinstance(value, list) or len(value) != count or not all(
            isinstance(v, str) and v.strip() for v in value):
        _fail(f"must be a list of {count} non-empty names", key)
    if len(set(value)) != len(value):
        _fail("names must be unique", key)
    return list(value)


def _dt(value):
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
            math.isfinite(value) and value > 0):
        _fail(f"must be a sampling period > 0 s; got {value!r}", "dt")
    return float(value)


def _units(value, known):
    if value is None:
        return {}
    if not isinstance(value, dict):
        _fail("must be a table {name = \"unit\"}", "units")
    for name, unit in value.items():
        if name not in known:
            _fail(f"names no state, input or output ({', '.join(known)})", f"units.{name}")
        if not isinstance(unit, str):
            _fail("must be a string", f"units.{name}")
    return dict(value)


def _unknown(values, allowed):
    for key in values:
        if key not in allowed:
            _fail(f"unknown key (allowed: {', '.join(sorted(allowed))})", key)


def validate_state_space(values):
    """Validated plain data of a ``state-space`` table (lists, so it serialises to JSON).

    Raises
    ------
    ParameterError
        ``args = (message, key)``, the key relative to ``[model]``.
    """
    _unknown(values, STATE_SPACE_KEYS)
    for key in ("A", "B"):
        if key not in values:
            _fail("missing required key", key)
    A = _matrix(values["A"], "A")
    n = A.shape[0]
    if A.shape[1] != n:
        _fail(f"must be square; got {A.shape[0]} x {A.shape[1]}", "A")
    if n > MAX_ORDER:
        _fail(f"at most {MAX_ORDER} states; got {n}", "A")
    B = _matrix(values["B"], "B", rows=n)
    m = B.shape[1]
    C = _matrix(values["C"], "C", cols=n) if "C" in values else np.eye(n)
    p = C.shape[0]
    D = _matrix(values["D"], "D", rows=p, cols=m) if "D" in values else np.zeros((p, m))
    return _plain(A, B, C, D, _dt(values.get("dt")), values)


def validate_transfer_function(values):
    """Validated ``transfer-function`` table, realised in state space (python-control)."""
    import control

    _unknown(values, TRANSFER_KEYS)
    for key in ("num", "den"):
        if key not in values:
            _fail("missing required key", key)
    num, den = values["num"], values["den"]
    siso = isinstance(num, list) and all(not isinstance(v, list) for v in num)
    if siso:
        num, den = [[num]], [[den]]
    for key, data in (("num", num), ("den", den)):
        if not isinstance(data, list) or not data or not all(
                isinstance(row, list) and row and all(isinstance(c, list) and c for c in row)
                for row in data):
            _fail("must be a list of coefficients (highest power first), or outputs x inputs "
                  "nested lists of them", key)
        for row in data:
            for poly in row:
                for c in poly:
                    if isinstance(c, bool) or not isinstance(c, (int, float)) or not math.isfinite(c):
                        _fail(f"coefficients must be finite numbers; got {c!r}", key)
    if len(num) != len(den) or any(len(a) != len(b) for a, b in zip(num, den)):
        _fail("must have the shape of num (outputs x inputs)", "den")
    for i, row in enumerate(den):
        for j, poly in enumerate(row):
            if not any(poly):
                _fail(f"denominator [{i}][{j}] is zero", "den")
            if np.trim_zeros(np.array(poly, float), "f").size < np.trim_zeros(
                    np.array(num[i][j], float), "f").size:
                _fail(f"[{i}][{j}] is improper (numerator degree above the denominator's)",
                      "num")
    dt = _dt(values.get("dt"))
    sys = control.tf(num, den, dt if dt is not None else 0)
    realised = control.tf2ss(sys)
    A, B, C, D = (np.atleast_2d(np.asarray(M, float)) for M in
                  (realised.A, realised.B, realised.C, realised.D))
    if A.size == 0:
        _fail("is a static gain (no states to design for)", "den")
    return _plain(A, B, C, D, dt, values)


def _plain(A, B, C, D, dt, values):
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    states = _names(values.get("states"), "states", n, "x")
    inputs = _names(values.get("inputs"), "inputs", m, "u")
    outputs = _names(values.get("outputs"), "outputs", p, "y")
    units = _units(values.get("units"), [*states, *inputs, *outputs])
    return {"A": A.tolist(), "B": B.tolist(), "C": C.tolist(), "D": D.tolist(), "dt": dt,
            "states": states, "inputs": inputs, "outputs": outputs, "units": units}


class DataModel:
    """A plant given as data: the interface of the built-in models, bound to one table.

    Parameters
    ----------
    name : {"state-space", "transfer-function"}
    params : dict
        The validated table (:func:`validate_state_space` or
        :func:`validate_transfer_function`).
    """

    PARAMETERS = {}
    CONTROL_LAWS = {}

    def __init__(self, name, params):
        self.NAME = name
        self.params = params
        self.ORDER = len(params["A"])
        self.INPUTS = len(params["B"][0])
        self.STATES = tuple(params["states"])
        self.INPUT_NAMES = tuple(params["inputs"])
        self.OUTPUTS = tuple(params["outputs"])
        self.UNITS = dict(params["units"])
        self.TITLE = f"{name} plant, {self.ORDER} states, {self.INPUTS} input(s)"

    def validate(self, values):
        return self.params

    def state_space(self, params=None):
        """``(A, B)`` as float arrays."""
        p = self.params if params is None else params
        return np.array(p["A"], float), np.array(p["B"], float)

    def output_matrix(self, params=None, names=None):
        """``(C, D)`` of the outputs ``names`` (all outputs by default)."""
        p = self.params if params is None else params
        C, D = np.array(p["C"], float), np.array(p["D"], float)
        if names is None:
            return C, D
        index = []
        for name in names:
            if name not in p["outputs"]:
                raise ParameterError(f"unknown output {name!r} (outputs: "
                                     f"{', '.join(p['outputs'])})", "outputs")
            index.append(p["outputs"].index(name))
        return C[index], D[index]

    def sampling_period(self, params=None):
        """``dt`` in s for a discrete plant, None for a continuous one."""
        return (self.params if params is None else params)["dt"]


VALIDATORS = {"state-space": validate_state_space, "transfer-function": validate_transfer_function}
