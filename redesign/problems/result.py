"""The ``Result`` of a solve, as printed by ``solve --json``."""

from dataclasses import dataclass, field
import datetime
import math

from ..tables import table  # noqa: F401  (the kinds take it from here with Result)

STATUSES = ("optimal", "feasible", "infeasible", "unbounded", "failed")


def _plain(value):
    """Convert numpy scalars/arrays and complex numbers to plain JSON types (a non-finite
    float becomes None)."""
    import numpy as np

    def plain(value):
        if isinstance(value, dict):
            return {str(k): plain(v) for k, v in value.items()}
        if isinstance(value, (list, tuple)):
            return [plain(v) for v in value]
        if isinstance(value, np.ndarray):
            if value.dtype.kind in "biu" or (value.dtype.kind == "f" and value.itemsize <= 8
                                              and np.isfinite(value).all()):
                return value.tolist()  # plain already: Python numbers in nested lists
            return plain(value.tolist())
        if isinstance(value, (complex, np.complexfloating)):
            return [plain(value.real), plain(value.imag)]
        if isinstance(value, (np.bool_, bool)):
            return bool(value)
        if isinstance(value, (np.integer, int)):
            return int(value)
        if isinstance(value, (np.floating, float)):
            value = float(value)
            return value if math.isfinite(value) else None
        return value

    return plain(value)


@dataclass(frozen=True)
class Result:
    """Outcome of solving one named problem.

    ``status`` is from :data:`STATUSES`; a result is ``optimal`` only after
    the independent verification in ``verification`` passed. ``controller``
    (dynamic controllers only) is ``{"num", "den", "dt"}``, coefficients
    highest power first as ``control.tf`` takes them.
    """

    problem: str
    title: str
    kind: str
    status: str
    model: dict
    gains: dict = field(default_factory=dict)
    objective: dict | None = None
    closed_loop: dict | None = None
    certificate: dict | None = None
    tables: dict = field(default_factory=dict)
    solver: dict | None = None
    verification: list = field(default_factory=list)
    message: str = ""
    provenance: dict = field(default_factory=dict)
    controller: dict | None = None
    #: Gains of a multi-case answer (a table of designs): ``[{"case", "T", "gains"}]``,
    #: ``T`` the sampling period (s) or None; exported like ``gains``, one entry per case.
    cases: list = field(default_factory=list)

    def __post_init__(self):
        if self.status not in STATUSES:
            raise ValueError(f"status must be one of {STATUSES}; got {self.status!r}")

    def to_dict(self):
        """Plain-JSON dictionary: what ``solve --json`` prints and ``export`` writes."""
        extra = {"controller": self.controller} if self.controller is not None else {}
        return _plain({
            "problem": self.problem, "title": self.title, "kind": self.kind,
            "status": self.status, "message": self.message, "model": self.model,
            "gains": self.gains, "objective": self.objective,
            "closed_loop": self.closed_loop, "certificate": self.certificate,
            "tables": self.tables, "solver": self.solver,
            "verification": self.verification, "provenance": self.provenance,
            "cases": self.cases, **extra,
        })


def lookup(result, quantity, row=None):
    """Value of a dotted ``quantity`` in a result dictionary.

    Parameters
    ----------
    result : dict
        ``Result.to_dict()``.
    quantity : str
        Dotted path, e.g. ``"closed_loop.spectral_radius"`` or ``"gains.G.0"``
        (list elements by index); for a table,
        ``"tables.NAME.COLUMN"`` together with ``row``.
    row : dict, optional
        ``{column: value}`` selecting exactly one row of the table.

    Raises
    ------
    KeyError
        If the path or the row does not exist.
    """
    parts = quantity.split(".")
    if parts[0] == "tables" and row is not None:
        if len(parts) != 3:
            raise KeyError(f"{quantity}: a table quantity is tables.NAME.COLUMN")
        tab = result["tables"][parts[1]]
        columns = tab["columns"]
        index = columns.index(parts[2]) if parts[2] in columns else None
        if index is None:
            raise KeyError(f"{quantity}: no column {parts[2]!r} (columns: {', '.join(columns)})")
        wanted = [(columns.index(k), v) for k, v in row.items() if k in columns]
        matches = [] if len(wanted) < len(row) else [
            r for r in tab["rows"] if all(r[i] == v for i, v in wanted)]
        if len(matches) != 1:
            raise KeyError(f"{quantity}: row {row} matches {len(matches)} rows")
        return matches[0][index]
    value = result
    for part in parts:
        if isinstance(value, list) and part.isdigit() and int(part) < len(value):
            value = value[int(part)]
        elif isinstance(value, dict) and part in value:
            value = value[part]
        else:
            raise KeyError(f"{quantity}: no {part!r}")
    return value


def provenance(problem, version):
    """Provenance block: toolkit version, problem file and hash, overrides, time."""
    return {
        "toolkit_version": version,
        "problem_file": problem.display_path,
        "sha256": problem.sha256,
        "overrides": list(problem.overrides),
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    }
