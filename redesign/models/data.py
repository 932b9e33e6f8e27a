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
    zoh = {T = 0.05, delay = 0.02}  # optional, instead: sample the continuous plant with
                                 # a zero-order hold every T s, the input `delay` s late
    feedback = [["k1", "k2", 0]]  # optional, with dt or zoh: the digital law u = -K x
                                 # (numbers or expressions) that closes the loop
    states = ["position", "speed", "current"]
    inputs = ["voltage"]
    outputs = ["position"]
    units = {position = "rad", speed = "rad/s", current = "A", voltage = "V"}

    [model]
    name = "transfer-function"
    num = [10.0]                 # highest power first; nested lists for MIMO
    den = [1.0, 20.5, 18.0, 0.0] # (num[i][j], den[i][j]: output i, input j)

A transfer function is realised with python-control (``control.tf2ss``, a
minimal state-space realisation) if it has one input and one output, and by
:func:`redesign.analysis.realisation.minimal_realisation` (element by element,
then cut to its controllable and observable part) if it has more; its states
are then named ``x1 ... xn``.

:func:`bind` turns the validated table into a model object with the
interface of the built-in plants (``ORDER``, ``state_space``,
``output_matrix``, ``sampling_period``, names and units), so every kind
that works on a general linear plant accepts it.
"""

import math

import numpy as np

from ..analysis.extended import characteristic_coefficients
from ..errors import ParameterError
from ..limits import LIMITS

TIME = LIMITS["time"]

STATE_SPACE_KEYS = {"A", "B", "C", "D", "dt", "zoh", "feedback", "states", "inputs", "outputs",
                    "units", "parameters", "expressions"}
TRANSFER_KEYS = {"num", "den", "dt", "inputs", "outputs", "units"}
#: Largest state dimension accepted (a dense eigenvalue problem of this size is instant).
MAX_ORDER = 200


def _fail(message, key):
    raise ParameterError(message, key)


def _matrix(value, key, rows=None, cols=None, evaluate=None):
    """A finite 2-D float matrix from nested lists, of the given shape if given.

    With ``evaluate`` (a parametric model), entries may be expressions (strings):
    ``evaluate(text, key)`` gives their value at the current parameters.
    """
    if not isinstance(value, list) or not value or not all(isinstance(r, list) for r in value):
        _fail("must be a matrix: a non-empty list of rows, e.g. [[0, 1], [-2, -3]]", key)
    width = len(value[0])
    if width == 0 or any(len(r) != width for r in value):
        _fail("rows must be non-empty and of equal length", key)
    numbers = []
    for i, row in enumerate(value):
        numbers.append([])
        for j, x in enumerate(row):
            if isinstance(x, str) and evaluate is not None:
                x = evaluate(x, f"{key}[{i}][{j}]")
            elif isinstance(x, str):
                _fail(f"entry [{i}][{j}] is an expression, but no [model.parameters] are "
                      "declared", key)
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
                _fail(f"entry [{i}][{j}] must be a finite number; got {x!r}", key)
            numbers[-1].append(float(x))
    M = np.array(numbers, dtype=float)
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
            math.isfinite(value) and 0 < value <= TIME):
        _fail(f"must be a sampling period in (0, {TIME:g}] s; got {value!r}", "dt")
    return float(value)


def _zoh(value, values):
    """``zoh = {T, delay}``: sampling period (s, > 0) and input delay (s, >= 0)."""
    if values.get("dt") is not None:
        _fail("give either dt (the matrices are discrete) or zoh (sample them), not both",
              "zoh")
    if not isinstance(value, dict):
        _fail(f"must be a table {{T = ..., delay = ...}}; got {value!r}", "zoh")
    _unknown({f"zoh.{k}": v for k, v in value.items()}, {"zoh.T", "zoh.delay"})
    if "T" not in value:
        _fail("missing: the sampling period T (s)", "zoh.T")
    T, delay = value["T"], value.get("delay", 0.0)
    for key, v, low in (("zoh.T", T, None), ("zoh.delay", delay, 0.0)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or (
                v <= 0 if low is None else v < 0):
            _fail(f"must be a number {'> 0' if low is None else '>= 0'} s; got {v!r}", key)
    if T > TIME:  # the delay is bounded by 100 T below
        _fail(f"must be <= {TIME:g} s; got {T!r}", "zoh.T")
    if delay > 100 * T:
        _fail(f"at most 100 periods ({100 * T:g} s); got {delay:g} s", "zoh.delay")
    return {"T": float(T), "delay": float(delay)}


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


def _declarations(table):
    """``[model.parameters]`` as {name: Parameter}; a bare number is a value with no range."""
    from .parameters import Parameter

    if not isinstance(table, dict):
        _fail("must be a table {name = {default, range, unit}}", "parameters")
    out = {}
    for name, spec in table.items():
        key = f"parameters.{name}"
        if not name.isidentifier() or name in STATE_SPACE_KEYS or name in FUNCTION_NAMES:
            _fail("must be a name (letters, digits, _) other than the model's keys and "
                  "functions", key)
        if isinstance(spec, (int, float)) and not isinstance(spec, bool):
            spec = {"default": spec}
        if not isinstance(spec, dict):
            _fail("must be {default = ..., range = [low, high], unit = \"...\"} or a number", key)
        _unknown({k: None for k in spec}, {"default", "range", "unit", "description"})
        if "default" not in spec:
            _fail("missing required key", f"{key}.default")
        low = high = None
        if "range" in spec:
            rng = spec["range"]
            if not (isinstance(rng, list) and len(rng) == 2 and all(
                    isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                    for v in rng) and rng[0] < rng[1]):
                _fail("must be [low, high] with low < high", f"{key}.range")
            low, high = float(rng[0]), float(rng[1])
        unit = spec.get("unit", "-")
        if not isinstance(unit, str):
            _fail("must be a string", f"{key}.unit")
        parameter = Parameter(name, spec["default"], unit, str(spec.get("description", "")),
                              low, high)
        try:
            parameter.check(spec["default"])
        except ParameterError as exc:
            _fail(exc.args[0], f"{key}.default")
        out[name] = parameter
    return out


FUNCTION_NAMES = ("exp", "log", "sqrt", "sin", "cos")


def _parametric(values):
    """Parameter values, compiled expressions and an evaluator of entries, or None if plain."""
    from . import expressions as ex

    if "parameters" not in values and "expressions" not in values:
        return None
    declared = _declarations(values.get("parameters", {}))
    current = {}
    for name, parameter in declared.items():
        raw = values.get(name, parameter.default)
        try:
            current[name] = parameter.check(raw)
        except ParameterError as exc:
            _fail(exc.args[0], name)
    table = values.get("expressions", {})
    if not isinstance(table, dict):
        _fail("must be a table {name = \"expression\"}, in order of use", "expressions")
    compiled = {}
    numeric = ex.numpy_functions()
    for name, text in table.items():
        key = f"expressions.{name}"
        if not name.isidentifier() or name in declared or name in FUNCTION_NAMES:
            _fail("must be a new name (not a parameter or function)", key)
        if not isinstance(text, str):
            _fail("must be a string expression", key)
        compiled[name] = ex.parse(text, [*declared, *compiled], key)
        current[name] = float(compiled[name](current, numeric))
    names = [*declared, *compiled]

    def evaluate(text, key):
        with np.errstate(all="ignore"):
            return float(ex.parse(text, names, key)(current, numeric))

    return {"declared": declared, "current": current, "evaluate": evaluate}


def validate_state_space(values):
    """Validated plain data of a ``state-space`` table (lists, so it serialises to JSON).

    Entries of A, B, C, D may be expressions in the ``[model.parameters]``
    and ``[model.expressions]`` (:mod:`redesign.models.expressions`); the
    result then keeps the entries as given, the declarations, and the
    current value of every parameter at the top level (so ``--set
    model.k2=0.5`` and design variables address them as they address the
    parameters of a built-in model).

    Raises
    ------
    ParameterError
        ``args = (message, key)``, the key relative to ``[model]``.
    """
    param = _parametric(values)
    declared = param["declared"] if param else {}
    _unknown(values, STATE_SPACE_KEYS | set(declared))
    for key in ("A", "B"):
        if key not in values:
            _fail("missing required key", key)
    evaluate = param["evaluate"] if param else None
    A = _matrix(values["A"], "A", evaluate=evaluate)
    n = A.shape[0]
    if A.shape[1] != n:
        _fail(f"must be square; got {A.shape[0]} x {A.shape[1]}", "A")
    if n > MAX_ORDER:
        _fail(f"at most {MAX_ORDER} states; got {n}", "A")
    B = _matrix(values["B"], "B", rows=n, evaluate=evaluate)
    m = B.shape[1]
    C = _matrix(values["C"], "C", cols=n, evaluate=evaluate) if "C" in values else np.eye(n)
    p = C.shape[0]
    D = (_matrix(values["D"], "D", rows=p, cols=m, evaluate=evaluate) if "D" in values
         else np.zeros((p, m)))
    out = _plain(A, B, C, D, _dt(values.get("dt")), values)
    if "zoh" in values:
        out["zoh"] = _zoh(values["zoh"], values)
    if "feedback" in values:
        _feedback(values["feedback"], out, n, m, evaluate)
    if param:
        for key in ("A", "B", "C", "D", "feedback"):  # the entries as given: expressions stay expressions
            if key in values:
                out[key] = values[key]
        out["parameters"] = {name: {"default": p_.default, "unit": p_.unit,
                                    **({"range": [p_.minimum, p_.maximum]}
                                       if p_.minimum is not None else {})}
                             for name, p_ in declared.items()}
        out["expressions"] = dict(values.get("expressions", {}))
        out.update({name: param["current"][name] for name in declared})
    return out


def _feedback(value, out, n, m, evaluate):
    """``feedback``: the discrete law u(k) = -K x(k) of a sampled plant, m x n (the plant's
    states; the delay's input registers get zero gains) or m x (n + q m) (all sampled states)."""
    if out.get("zoh") is None and out["dt"] is None:
        _fail("a digital law needs a discrete plant: give dt or zoh", "feedback")
    q = 0
    if out.get("zoh"):
        from ..analysis.delay import delay_registers

        q = delay_registers(out["zoh"]["T"], out["zoh"]["delay"])[2]
    K = _matrix(value, "feedback", rows=m, evaluate=evaluate)
    if K.shape[1] not in (n, n + q * m):
        _fail(f"must have {n} columns (the states)" + (f" or {n + q * m} (with the delay's "
                                                        "input registers)" if q else "")
              + f"; got {K.shape[1]}", "feedback")
    out["feedback"] = K.tolist()


def validate_transfer_function(values):
    """Validated ``transfer-function`` table, realised in state space (python-control)."""
    import control

    from ..analysis.realisation import minimal_realisation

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
    if len(num) == 1 and len(num[0]) == 1:
        realised = control.tf2ss(control.tf(num, den, dt if dt is not None else 0))
        parts = (realised.A, realised.B, realised.C, realised.D)
    else:  # python-control needs slycot for these
        parts = minimal_realisation(num, den)
    A, B, C, D = (np.atleast_2d(np.asarray(M, float)) for M in parts)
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

    Notes
    -----
    A parametric plant given in discrete time (``dt``) is a closed loop
    ``x(k+1) = A(p) x(k)`` whose parameters the spectral-radius kinds can
    tune: it then also provides ``closed_loop_matrices`` (stacked over
    parameter arrays, numpy) and ``characteristic_coefficients`` (numpy or
    CasADi symbols, by the Faddeev-LeVerrier recurrence, which needs only
    products and traces, so IPOPT gets exact derivatives).
    """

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
        self._zoh = params.get("zoh")
        self._sampled_cache = {}
        if self._zoh:  # the input registers of the delay are states of the sampled plant
            from ..analysis.delay import delay_registers

            q = delay_registers(self._zoh["T"], self._zoh["delay"])[2]
            self.ORDER += q * self.INPUTS
            self.STATES += tuple(f"{u}_delayed_{j}" for j in range(1, q + 1)
                                 for u in self.INPUT_NAMES)
            self.UNITS.update({f"{u}_delayed_{j}": self.UNITS[u] for j in range(1, q + 1)
                               for u in self.INPUT_NAMES if u in self.UNITS})
        self.TITLE = f"{name} plant, {self.ORDER} states, {self.INPUTS} input(s)"
        self.PARAMETERS = {}
        self._entries = None
        if params.get("parameters") is not None:
            from . import expressions as ex

            self.PARAMETERS = _declarations(params["parameters"])
            names = list(self.PARAMETERS)
            self._expressions = []
            for key, text in params.get("expressions", {}).items():
                self._expressions.append((key, ex.parse(text, names, f"expressions.{key}")))
                names.append(key)
            self._entries = {key: [[ex.parse(x, names, f"{key}[{i}][{j}]") if isinstance(x, str)
                                    else float(x) for j, x in enumerate(row)]
                                   for i, row in enumerate(params[key])]
                             for key in ("A", "B", "C", "D", "feedback") if key in params}
            if params["dt"] is not None or "feedback" in params:
                self.closed_loop_matrices = self._closed_loop_matrices
                self.characteristic_coefficients = self._characteristic_coefficients
                self.characteristic_polynomial = self._characteristic_polynomial

    def validate(self, values):
        return VALIDATORS[self.NAME]({k: v for k, v in values.items()
                                      if k != "name"})

    # ---- evaluation --------------------------------------------------------------------

    def _values(self, params, functions):
        values = {name: params[name] for name in self.PARAMETERS}
        for key, f in self._expressions:
            values[key] = f(values, functions)
        return values

    def _symbolic(self, key, params, functions):
        """Entries of matrix ``key`` as nested lists of terms (floats, arrays or symbols)."""
        values = self._values(params, functions)
        number = functions.get("number")  # extended precision: numbers as mpmath numbers
        return [[f(values, functions) if callable(f) else (number(f) if number else f)
                 for f in row] for row in self._entries[key]]

    def _numeric(self, key, params):
        if self._entries is None:
            return np.array(params[key], float)
        from . import expressions as ex

        p = {k: np.asarray(v, float) if k in self.PARAMETERS else v for k, v in params.items()}
        with np.errstate(all="ignore"):
            rows = self._symbolic(key, p, ex.numpy_functions())
        if all(p[k].ndim == 0 for k in self.PARAMETERS):  # one plant: no broadcasting
            return np.array([[float(x) for x in row] for row in rows])
        shape = np.broadcast_shapes(*(np.shape(x) for row in rows for x in row))
        return np.stack([np.stack([np.broadcast_to(np.asarray(x, float), shape) for x in row],
                                  -1) for row in rows], -2)

    def state_space(self, params=None):
        """``(A, B)`` as float arrays (stacked where parameters are arrays).

        With ``zoh``: the sampled plant ``(F, G)`` of the continuous matrices,
        the input registers of the delay appended to the state
        (:func:`redesign.analysis.delay.zoh_delayed`).
        """
        p = self.params if params is None else params
        A, B = self._numeric("A", p), self._numeric("B", p)
        if not self._zoh:
            return A, B
        from ..analysis.delay import zoh_delayed

        T, delay = self._zoh["T"], self._zoh["delay"]
        if A.ndim == 2 and B.ndim == 2:
            return zoh_delayed(A, B, T, delay)
        from ..analysis.delay import numpy_expm, stack_terms, unstack_terms, zoh_delayed_terms

        F, G = zoh_delayed_terms(unstack_terms(A), unstack_terms(B), T, delay, numpy_expm)
        return stack_terms(F), stack_terms(G)

    def output_matrix(self, params=None, names=None):
        """``(C, D)`` of the outputs ``names`` (all outputs by default)."""
        p = self.params if params is None else params
        C, D = self._numeric("C", p), self._numeric("D", p)
        if self._zoh and C.shape[-1] < self.ORDER:  # the registers are not measured
            C = np.concatenate([C, np.zeros(C.shape[:-1] + (self.ORDER - C.shape[-1],))], -1)
        if names is None:
            return C, D
        index = []
        for name in names:
            if name not in p["outputs"]:
                raise ParameterError(f"unknown output {name!r} (outputs: "
                                     f"{', '.join(p['outputs'])})", "outputs")
            index.append(p["outputs"].index(name))
        return C[..., index, :], D[..., index, :]

    def sampling_period(self, params=None):
        """``dt`` (or the ``zoh`` period) in s for a discrete plant, None for a continuous one."""
        if self._zoh:
            return self._zoh["T"]
        return (self.params if params is None else params)["dt"]

    def _closed_loop_matrices(self, params):
        """``(F, G)`` of the discrete loop, stacked over parameter arrays: the plant's
        (sampled) matrices, closed by ``feedback`` if given (F - G K)."""
        from . import expressions as ex
        from ..analysis.delay import stack_terms

        p = {k: np.asarray(v, float) if k in self.PARAMETERS else v for k, v in params.items()}
        with np.errstate(all="ignore"):
            F, G = self._loop_terms(p, ex.numpy_functions(), "numpy")
        return stack_terms(F), stack_terms(G)

    def _loop_terms(self, params, functions, backend):
        """The loop matrix and input matrix as lists of lists of terms of one backend."""
        from ..analysis import delay

        A = self._symbolic("A", params, functions)
        B = self._symbolic("B", params, functions)
        if self._zoh:
            A, B = self._sampled(A, B, backend, functions.get("number", float))
        if "feedback" not in self._entries:
            return A, B
        K = self._symbolic("feedback", params, functions)
        K = [row + [0.0] * (len(A) - len(row)) for row in K]
        GK = delay.matmul(B, K)
        return [[A[i][j] - GK[i][j] for j in range(len(A))] for i in range(len(A))], B

    #: Sampled plants kept per model (numbers only): local searches over the feedback
    #: gains evaluate the loop thousands of times at one (A, B).
    SAMPLED_CACHE = 8

    def _sampled(self, A, B, backend, number=float):
        """The delayed ZOH of (A, B) (:func:`redesign.analysis.delay.zoh_delayed_terms`).

        In numpy, for scalar entries, the result is kept by the entries' values: where
        only the feedback is tuned, A and B do not change from one evaluation to the
        next, and their matrix exponentials were nine tenths of each one.
        """
        from ..analysis import delay

        if backend == "numpy":
            expm = delay.numpy_expm
        elif backend == "mpmath":  # at mpmath's working precision, by Arb
            from ..analysis.extended import expm
        else:
            expm = delay.casadi_expm(self._expm_bound())
        key = None
        if backend == "numpy" and all(np.size(x) == 1 for row in A + B for x in row):
            key = tuple((np.shape(x), np.asarray(x, float).tobytes()) for row in A + B
                        for x in row)
            cached = self._sampled_cache.get(key)
            if cached is not None:
                return [list(row) for row in cached[0]], [list(row) for row in cached[1]]
        F, G = delay.zoh_delayed_terms(A, B, self._zoh["T"], self._zoh["delay"], expm,
                                       number)
        if key is not None:
            if len(self._sampled_cache) >= self.SAMPLED_CACHE:
                self._sampled_cache.pop(next(iter(self._sampled_cache)))
            self._sampled_cache[key] = ([list(row) for row in F], [list(row) for row in G])
        return F, G

    def _expm_bound(self):
        """An upper bound of ||[[A, B], [0, 0]] T||_1 over the parameters' ranges, for the
        scaling of the symbolic matrix exponential: the largest at 256 Halton points of
        the declared ranges (and the current values), doubled."""
        from scipy.stats import qmc

        names = list(self.PARAMETERS)
        low = np.array([self.PARAMETERS[k].minimum if self.PARAMETERS[k].minimum is not None
                        else self.params[k] for k in names], float)
        high = np.array([self.PARAMETERS[k].maximum if self.PARAMETERS[k].maximum is not None
                         else self.params[k] for k in names], float)
        points = low + (high - low) * qmc.Halton(len(names), seed=0).random(256)
        p = {**self.params, **{k: np.append(points[:, i], self.params[k])
                               for i, k in enumerate(names)}}
        A, B = self._numeric("A", p), self._numeric("B", p)
        # the 1-norm of [[A, B], [0, 0]] is the larger of the two blocks' column sums
        norm = np.maximum(np.abs(A).sum(axis=-2).max(axis=-1),
                          np.abs(B).sum(axis=-2).max(axis=-1))
        norm = np.atleast_1d(norm)
        finite = norm[np.isfinite(norm)]
        return 2.0 * float(finite.max() if finite.size else 1.0) * self._zoh["T"]

    def _characteristic_coefficients(self, params, exp=np.exp):
        """Coefficients of ``|zI - F(p)|``, highest power first (Faddeev-LeVerrier).

        ``exp`` is ``numpy.exp`` (values, arrays), ``casadi.exp`` (symbols) or
        ``mpmath.exp`` (extended precision): it selects the function namespace
        of the expressions and, for a sampled plant, the matrix exponential
        (stacked scipy, a Taylor polynomial scaled and squared in CasADi, mpmath).
        """
        from . import expressions as ex

        functions, backend = ex.numpy_functions(), "numpy"
        if exp is not np.exp:
            functions, backend = ex.casadi_functions(), "casadi"
        try:
            import mpmath

            if exp is mpmath.exp:  # extended precision (the polish of redesign.design.polish)
                functions, backend = ex.mpmath_functions(), "mpmath"
        except ImportError:
            pass
        if not self._zoh and "feedback" not in self._entries:
            return characteristic_coefficients(self._symbolic("A", params, functions))
        return characteristic_coefficients(self._loop_terms(params, functions, backend)[0])

    def _characteristic_polynomial(self, params):
        """Stacked numpy coefficients of ``|zI - A(p)|``, shape ``(..., n+1)``."""
        p = {k: np.asarray(v, float) if k in self.PARAMETERS else v for k, v in params.items()}
        coeffs = self._characteristic_coefficients(p)
        return np.stack(np.broadcast_arrays(*[np.asarray(c, float) for c in coeffs]), axis=-1)


VALIDATORS = {"state-space": validate_state_space, "transfer-function": validate_transfer_function}
