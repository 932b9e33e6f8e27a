"""Render results and recommended gains as JSON, TOML or CSV text.

Files are written by :mod:`redesign.outputs` (atomic for regular files).
"""

import csv
import io
import json

FORMATS = ("json", "toml", "csv")


def format_value(value):
    """Short text of a table cell: 6 significant digits, ``-`` for missing."""
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(format_value(v) for v in value) + "]"
    return str(value)


def flat_gains(gains, prefix=""):
    """Scalar (name, value) pairs; matrices become ``name[i][j]``."""
    for name, value in gains.items():
        key = f"{prefix}{name}"
        if isinstance(value, dict):
            yield from flat_gains(value, f"{key}.")
        elif isinstance(value, list):
            for i, item in enumerate(value):
                yield from flat_gains({f"{key}[{i}]": item})
        elif value is not None:
            yield key, value


def _without_none(mapping):
    """``mapping`` without its None entries (TOML has no null; dt = None means continuous)."""
    return {k: _without_none(v) if isinstance(v, dict) else v
            for k, v in mapping.items() if v is not None}


#: Version of the TOML/CSV export layout (docs/exports.md); JSON carries it too.
SCHEMA = "redesign-export/1"
CSV_COLUMNS = ["problem", "status", "case", "T", "gain", "row", "column", "value", "unit",
               "objective", "sha256"]


def _names(result):
    model = result["model"]
    return model.get("states") or [], model.get("inputs") or [], model.get("units") or {}


def _axes(result):
    """{gain: [row names, column names]} of the matrices whose axes are not (inputs, states),
    such as a tuned controller's (``model.axes``: K is u x y)."""
    return result["model"].get("axes") or {}


def _entries(value, states, inputs, axes=None):
    """(row, column, number) of a gain: scalars, vectors over the states, matrices inputs x
    states, or a matrix whose row and column names ``axes`` gives (``model.axes``)."""
    if isinstance(value, bool) or isinstance(value, (int, float)):
        yield "", "", value
        return
    if not isinstance(value, list):
        return
    if axes and len(value) == len(axes[0]) and all(
            isinstance(row, list) and len(row) == len(axes[1]) for row in value):
        for label, row in zip(axes[0], value):
            for column, v in zip(axes[1], row):
                yield label, column, v
        return
    if value and all(isinstance(v, list) for v in value):  # a matrix
        for i, row in enumerate(value):
            label = inputs[i] if len(value) == len(inputs) else str(i)
            for r, c, v in _entries(row, states, inputs):
                yield (label if not r else f"{label}.{r}"), c, v
        return
    for j, v in enumerate(value):
        column = states[j] if len(value) == len(states) else str(j)
        if isinstance(v, list):
            for r, c, w in _entries(v, states, inputs):
                yield str(j), c, w
        elif v is not None and not isinstance(v, str):
            yield "", column, v


def _unit(units, inputs, row, column):
    """Unit of a gain entry: (input unit)/(state unit) where both are declared."""
    state_unit = units.get(column)
    input_unit = units.get(row) or (units.get(inputs[0]) if len(inputs) == 1 and not row
                                    else None)
    if state_unit and input_unit:
        wrap = (lambda u: f"({u})" if "/" in u or " " in u else u)
        return f"{wrap(input_unit)}/{wrap(state_unit)}"
    return ""


def csv_rows(result):
    """The tidy rows of :data:`CSV_COLUMNS`: one per gain entry, of the answer and of every case."""
    states, inputs, units = _names(result)
    axes = _axes(result)
    objective = (result.get("objective") or {}).get("value")
    sets = [("", None, result["gains"])] + [(c["case"], c.get("T"), c["gains"])
                                          for c in result.get("cases", [])]
    if result.get("controller"):
        sets.append(("controller", None, {k: v for k, v in result["controller"].items()
                                          if k in ("num", "den")}))
    for case, T, gains in sets:
        for name, value in gains.items():
            for row, column, number in _entries(value, states, inputs, axes.get(name)):
                yield [result["problem"], result["status"], case, "" if T is None else repr(T),
                       name, row, column, repr(number) if isinstance(number, float) else number,
                       _unit(units, inputs, row, column) if name.startswith(("G", "K", "F"))
                       else "", "" if objective is None else repr(objective),
                       result["provenance"].get("sha256", "")]


def render(result, fmt):
    """Text of ``result`` (a ``Result.to_dict()``) in format ``fmt`` (layout: docs/exports.md).

    ``json`` is the whole result; ``toml`` carries the recommended gains as
    structured data (arrays and nested tables, the cases of a multi-case
    answer as ``[[cases]]``), the state and input names, units, objective,
    the scalar facts of the closed loop (domain, T, spectral radius), model
    and provenance; ``csv`` is one tidy row per gain entry
    (:data:`CSV_COLUMNS`), readable as is by pandas and spreadsheets.
    """
    if fmt == "json":
        return json.dumps({"schema": SCHEMA, **result}, indent=2) + "\n"
    if fmt == "toml":
        import tomli_w

        states, inputs, units = _names(result)
        doc = {"schema": SCHEMA, "problem": result["problem"], "status": result["status"],
               "kind": result["kind"], "gains": _without_none(result["gains"])}
        if result.get("objective"):
            doc["objective"] = _without_none(result["objective"])
        scalars = {k: v for k, v in (result.get("closed_loop") or {}).items()
                   if isinstance(v, (int, float, str)) and not isinstance(v, bool)}
        if scalars:  # the loop the gains close: domain, T, spectral radius
            doc["closed_loop"] = scalars
        if result.get("cases"):
            doc["cases"] = [_without_none({"case": c["case"], "T": c.get("T"),
                                           "gains": c["gains"]}) for c in result["cases"]]
        if result.get("controller"):
            doc["controller"] = _without_none(result["controller"])
        if states or inputs:
            doc["names"] = {"states": list(states), "inputs": list(inputs)}
        if _axes(result):
            doc.setdefault("names", {})["axes"] = _axes(result)
        if units:
            doc["units"] = dict(units)
        doc["model"] = _without_none({"name": result["model"]["name"],
                                      **result["model"]["parameters"]})
        doc["provenance"] = {k: v for k, v in result["provenance"].items() if v is not None}
        return tomli_w.dumps(_toml_safe(doc))
    if fmt == "csv":
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow(CSV_COLUMNS)
        writer.writerows(csv_rows(result))
        return buffer.getvalue()
    raise ValueError(f"format must be one of {FORMATS}; got {fmt!r}")


def _toml_safe(value):
    """TOML has no null: drop None from tables, and write None inside arrays as nan."""
    if isinstance(value, dict):
        return {k: _toml_safe(v) for k, v in value.items() if v is not None}
    if isinstance(value, list):
        return [float("nan") if v is None else _toml_safe(v) for v in value]
    return value
