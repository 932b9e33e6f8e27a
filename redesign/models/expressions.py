"""Safe arithmetic expressions for parametric models: parsed once, evaluated with numpy or CasADi.

An entry of a model matrix may be a string such as
``"1 + tau_e*(exp((delta_d - 2)/tau_e) - exp((delta_d - 1)/tau_e))"``. It is
parsed with :mod:`ast` (never ``eval``) and only these are accepted: numbers,
declared names, ``+ - * / **``, unary minus and the functions ``exp``,
``log``, ``sqrt``, ``sin``, ``cos``. The result evaluates with numpy (so
stacked parameter arrays give stacked matrices) or with CasADi symbols (so
IPOPT gets exact derivatives).
"""

import ast
import operator

from ..errors import ParameterError

FUNCTIONS = ("exp", "log", "sqrt", "sin", "cos")
_BINARY = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
           ast.Div: operator.truediv, ast.Pow: operator.pow}
_UNARY = {ast.USub: operator.neg, ast.UAdd: operator.pos}
#: Longest expression accepted (characters).
MAX_LENGTH = 2000


def numpy_functions():
    import numpy as np

    return {name: getattr(np, name) for name in FUNCTIONS}


def casadi_functions():
    import casadi

    return {name: getattr(casadi, name) for name in FUNCTIONS}


def mpmath_functions():
    """The functions from mpmath, and ``number`` (mpmath.mpf): the numbers of a model's
    matrices become mpmath numbers exactly, so that no product of two of them is rounded
    to float64 (the extended-precision polish of :mod:`redesign.design.polish`)."""
    import mpmath

    return {**{name: getattr(mpmath, name) for name in FUNCTIONS}, "number": mpmath.mpf}


def parse(text, names, key):
    """Compile ``text`` into ``f(values, functions)``.

    Parameters
    ----------
    text : str
        The expression.
    names : collection of str
        Names it may use (parameters and earlier expressions).
    key : str
        Field named in errors (e.g. ``"A[1][2]"``).

    Returns
    -------
    callable
        ``f(values, functions)`` with ``values`` a mapping of the names and
        ``functions`` :func:`numpy_functions` or :func:`casadi_functions`.

    Raises
    ------
    ParameterError
        ``args = (message, key)``: a syntax error, an unknown name, or a
        construct outside the grammar.
    """
    if len(text) > MAX_LENGTH:
        raise ParameterError(f"expression longer than {MAX_LENGTH} characters", key)
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise ParameterError(f"not an expression ({exc.msg}): {text!r}", key) from None
    return _guarded(_build(tree.body, set(names), key, text), text, key)


def _guarded(function, text, key):
    """``function`` with Python's arithmetic faults as :class:`ParameterError`: float
    division by zero and results beyond float64 (``2**1024``) raise instead of giving
    inf or nan as numpy arrays do."""
    def evaluate(values, functions):
        try:
            return function(values, functions)
        except ZeroDivisionError:
            raise ParameterError(f"division by zero in {text!r}", key) from None
        except OverflowError:
            raise ParameterError(f"{text!r} overflows (a value beyond 1.8e308)", key) from None
    return evaluate


def _build(node, names, key, text):
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) \
            and not isinstance(node.value, bool):
        value = float(node.value)
        # in extended precision the namespace converts numbers (exactly), so that
        # products of constants are not rounded to float64 first
        return lambda values, functions: functions["number"](value) if "number" in functions \
            else value
    if isinstance(node, ast.Name):
        if node.id not in names:
            known = ", ".join(sorted(names)) or "none declared"
            raise ParameterError(f"unknown name {node.id!r} in {text!r} (known: {known})", key)
        name = node.id
        return lambda values, functions: values[name]
    if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
        op = _BINARY[type(node.op)]
        left, right = _build(node.left, names, key, text), _build(node.right, names, key, text)
        return lambda values, functions: op(left(values, functions), right(values, functions))
    if isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
        op = _UNARY[type(node.op)]
        inner = _build(node.operand, names, key, text)
        return lambda values, functions: op(inner(values, functions))
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) \
            and node.func.id in FUNCTIONS and len(node.args) == 1 and not node.keywords:
        name = node.func.id
        inner = _build(node.args[0], names, key, text)
        return lambda values, functions: functions[name](inner(values, functions))
    raise ParameterError(f"not allowed in an expression: {ast.unparse(node)!r} in {text!r} "
                         f"(numbers, names, + - * / **, {', '.join(FUNCTIONS)})", key)
