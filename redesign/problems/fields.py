"""Checks for single fields of a problem file, each naming the field on failure."""

import math

from ..errors import ProblemFileError
from ..limits import BUDGETS, LIMITS  # LIMITS re-exported: fields.LIMITS


def _is_number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def number(value, key, path, minimum=None, exclusive=False, maximum=None):
    """A finite number (optionally bounded below and above, ``abs`` for the upper bound)."""
    if not _is_number(value) or not math.isfinite(value):
        raise ProblemFileError(f"must be a finite number; got {short(value)}", path, key)
    value = float(value)
    if minimum is not None and (value <= minimum if exclusive else value < minimum):
        op = ">" if exclusive else ">="
        raise ProblemFileError(f"must be {op} {minimum:g}; got {value:g}", path, key)
    if maximum is not None and abs(value) > maximum:
        raise ProblemFileError(f"magnitude must be <= {maximum:g}; got {value:g}", path, key)
    return value




def integer(value, key, path, minimum=1, maximum=None):
    """An integer in ``[minimum, maximum]``."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise ProblemFileError(f"must be an integer; got {short(value)}", path, key)
    if value < minimum or (maximum is not None and value > maximum):
        top = f" and <= {maximum}" if maximum is not None else ""
        raise ProblemFileError(f"must be >= {minimum}{top}; got {value}", path, key)
    return value


def string(value, key, path, choices=None):
    """A non-empty string (optionally one of ``choices``)."""
    if not isinstance(value, str) or not value.strip():
        raise ProblemFileError(f"must be a non-empty string; got {short(value)}", path, key)
    if choices is not None and value not in choices:
        raise ProblemFileError(f"must be one of {', '.join(choices)}; got {short(value)}", path, key)
    return value


def interval(value, key, path):
    """A list ``[low, high]`` of finite numbers with ``low < high``."""
    if not isinstance(value, list) or len(value) != 2:
        raise ProblemFileError(f"must be [low, high]; got {short(value)}", path, key)
    low = number(value[0], f"{key}[0]", path)
    high = number(value[1], f"{key}[1]", path)
    if not low < high:
        raise ProblemFileError(f"must have low < high; got [{low:g}, {high:g}]", path, key)
    return (low, high)


def table(value, key, path):
    """A TOML table (dict)."""
    if not isinstance(value, dict):
        raise ProblemFileError(f"must be a table; got {short(value)}", path, key)
    return value


def no_unknown(mapping, allowed, prefix, path):
    """Reject keys of ``mapping`` outside ``allowed`` (they are usually typos)."""
    for name in mapping:
        if name not in allowed:
            key = f"{prefix}.{name}" if prefix else name
            raise ProblemFileError(f"unknown key (allowed: {', '.join(sorted(allowed))})",
                                   path, key)


def short(value, limit=80):
    """``repr(value)`` cut to ``limit`` characters, for echoing input in a message."""
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 5] + " ...]"


def bounded_length(value, key, path):
    """Reject lists longer than ``BUDGETS["list_items"]`` (work grows with them)."""
    if isinstance(value, list) and len(value) > BUDGETS["list_items"]:
        raise ProblemFileError(f"has {len(value)} entries; at most {BUDGETS['list_items']} "
                               "(limits in docs/problem-files.md)", path, key)
    return value


def bounded_lists(value, key, path):
    """Apply :func:`bounded_length` to every list nested anywhere in ``value``."""
    if isinstance(value, dict):
        for name, item in value.items():
            bounded_lists(item, f"{key}.{name}", path)
    elif isinstance(value, list):
        bounded_length(value, key, path)
        for i, item in enumerate(value):
            bounded_lists(item, f"{key}[{i}]", path)


def number_list(value, key, path, length=None, minimum=None, maximum=None):
    """A list of finite numbers (optionally of a given length, bounded)."""
    if not isinstance(value, list) or (length is not None and len(value) != length):
        size = f"{length} " if length is not None else ""
        raise ProblemFileError(f"must be a list of {size}numbers; got {short(value)}", path, key)
    bounded_length(value, key, path)
    return [number(v, f"{key}[{i}]", path, minimum, maximum=maximum)
            for i, v in enumerate(value)]


def matrix(value, key, path, shape, maximum=None):
    """A finite matrix (nested lists) of the given ``shape``, as nested float lists."""
    rows, cols = shape
    if not isinstance(value, list) or len(value) != rows or not all(
            isinstance(r, list) and len(r) == cols for r in value):
        raise ProblemFileError(f"must be a {rows} x {cols} matrix (a list of {rows} rows of "
                               f"{cols} numbers); got {short(value)}", path, key)
    return [number_list(r, f"{key}[{i}]", path, cols, maximum=maximum)
            for i, r in enumerate(value)]


def complex_list(value, key, path):
    """A list of ``[re, im]`` pairs (or plain numbers) as complex numbers."""
    if not isinstance(value, list) or not value:
        raise ProblemFileError(f"must be a non-empty list of [re, im] pairs; got {short(value)}",
                               path, key)
    bounded_length(value, key, path)
    out = []
    for i, item in enumerate(value):
        if isinstance(item, list):
            re, im = number_list(item, f"{key}[{i}]", path, 2, maximum=LIMITS["pole"])
        else:
            re, im = number(item, f"{key}[{i}]", path, maximum=LIMITS["pole"]), 0.0
        out.append(complex(re, im))
    return out


def table_list(value, key, path):
    """An array of tables (``[[...]]`` in TOML), possibly empty."""
    if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
        raise ProblemFileError(f"must be an array of tables; got {short(value)}", path, key)
    return bounded_length(value, key, path)
