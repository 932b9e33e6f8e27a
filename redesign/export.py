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


def render(result, fmt):
    """Text of ``result`` (a ``Result.to_dict()``) in format ``fmt``.

    ``json`` is the whole result; ``toml`` and ``csv`` carry the recommended
    gains (and a dynamic controller's coefficients, ``controller``; no
    ``dt`` means continuous) with the status, objective and provenance
    needed to trace them.
    """
    if fmt == "json":
        return json.dumps(result, indent=2) + "\n"
    if fmt == "toml":
        import tomli_w

        doc = {"problem": result["problem"], "status": result["status"],
               "gains": dict(flat_gains(result["gains"]))}
        if result.get("objective"):
            doc["objective"] = {k: v for k, v in result["objective"].items() if v is not None}
        if result.get("controller"):
            doc["controller"] = _without_none(result["controller"])
        doc["model"] = _without_none({"name": result["model"]["name"],
                                      **result["model"]["parameters"]})
        doc["provenance"] = {k: v for k, v in result["provenance"].items() if v is not None}
        return tomli_w.dumps(doc)
    if fmt == "csv":
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow(["problem", "status", "gain", "value", "objective", "sha256"])
        objective = (result.get("objective") or {}).get("value")
        rows = dict(flat_gains(result["gains"]))
        if result.get("controller"):
            rows.update(flat_gains({"controller": _without_none(result["controller"])}))
        for name, value in rows.items():
            writer.writerow([result["problem"], result["status"], name, repr(value),
                             "" if objective is None else repr(objective),
                             result["provenance"].get("sha256", "")])
        return buffer.getvalue()
    raise ValueError(f"format must be one of {FORMATS}; got {fmt!r}")
