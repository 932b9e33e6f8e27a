"""Load, override and validate problem files (the named ones in the top-level ``problems/``).

A problem file is data only (docs/problem-files.md). Loading checks every
key: unknown keys, wrong types and invalid values raise
:class:`~redesign.errors.ProblemFileError` naming the file and the dotted key.
"""

from dataclasses import dataclass, field
import difflib
import functools
import hashlib
import os
from pathlib import Path
import pickle
import tomllib

from ..errors import ParameterError, ProblemFileError, UnknownProblemError
from . import fields
from .registry import check_applies, kind_module, kind_names

TOP_KEYS = {"name", "title", "kind", "description", "model", "design", "reference", "models"}
REFERENCE_KEYS = {"source", "label", "quantity", "value", "tol", "at", "row", "corrected",
                  "erratum", "note"}
REFERENCE_LABELS = ("seed", "cross-check", "snapshot")


#: Environment variable: folders of a user's own problem files (``os.pathsep``-separated),
#: searched before the named problems that ship with the package.
PATH_ENV = "REDESIGN_PROBLEMS"
#: Deepest nesting of tables and arrays accepted in a problem file or a --set value
#: (the deepest the kinds read is 4: design.cases[i].poles[j]).
MAX_DEPTH = 32


def read_toml(text):
    """``tomllib.loads(text)``, refusing nesting deeper than :data:`MAX_DEPTH`.

    Raises
    ------
    tomllib.TOMLDecodeError
        Not TOML, or nested too deeply (tomllib itself recurses, and overflows the
        interpreter's stack near 1000 levels).
    """
    try:
        data = tomllib.loads(text)
    except RecursionError:
        raise tomllib.TOMLDecodeError(f"nested deeper than {MAX_DEPTH} levels") from None
    stack = [(data, 0)]
    while stack:
        value, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise tomllib.TOMLDecodeError(f"nested deeper than {MAX_DEPTH} levels")
        if isinstance(value, dict):
            stack.extend((v, depth + 1) for v in value.values())
        elif isinstance(value, list):
            stack.extend((v, depth + 1) for v in value)
    return data


def problems_dir():
    """Folder of the named problems: the repository's top-level ``problems/``, shipped as
    the package data of ``redesign.problems.named`` (pyproject.toml maps the one onto the
    other), so an installed wheel finds them by name too."""
    packaged = Path(__file__).resolve().parent / "named"  # an installed wheel
    return packaged if packaged.is_dir() else Path(__file__).resolve().parents[2] / "problems"


def problem_folders():
    """Folders searched for problem names: ``$REDESIGN_PROBLEMS`` first, then :func:`problems_dir`."""
    extra = [Path(p) for p in os.environ.get(PATH_ENV, "").split(os.pathsep) if p]
    return [*extra, problems_dir()]


def problem_path(name):
    """The file of the problem ``name`` in the first folder that has it, or None."""
    for folder in problem_folders():
        path = folder / f"{name}.toml"
        if path.is_file():
            return path
    return None


def problem_names():
    """Names of every problem file in :func:`problem_folders`, sorted."""
    names = set()
    for folder in problem_folders():
        if folder.is_dir():
            names.update(p.stem for p in folder.glob("*.toml"))
    return sorted(names)


def resolve(name_or_path):
    """Path of a named problem, or of a ``.toml`` file given directly.

    Raises
    ------
    UnknownProblemError
        With the closest names, when nothing matches.
    """
    candidate = Path(name_or_path)
    if candidate.suffix == ".toml":
        if not candidate.is_file():
            raise UnknownProblemError(f"{name_or_path}: no such problem file")
        return candidate
    path = problem_path(str(name_or_path))
    if path is not None:
        return path
    close = difflib.get_close_matches(str(name_or_path), problem_names(), n=3, cutoff=0.4)
    hint = f"; did you mean {', '.join(close)}?" if close else ""
    raise UnknownProblemError(f"unknown problem {name_or_path!r}{hint} "
                              "(`redesign list` shows all)")


@dataclass(frozen=True, init=False)
class Problem:
    """A validated design problem.

    ``redesign.Problem(kind=..., plant=..., design={...})`` builds one from a
    user's plant (a ``control.StateSpace``, ``control.TransferFunction`` or
    ``(A, B[, C, D])`` arrays) with the validation of a problem file, exactly
    as :func:`redesign.api.problem`; :func:`load` builds one from a file, a
    named problem or a dict.
    """

    name: str
    title: str
    kind: str
    description: str
    model_name: str
    model_params: dict
    design: dict
    references: list
    path: Path
    sha256: str
    overrides: tuple = field(default=())
    #: The problem as a problem file would give it, overrides applied (what ``show`` prints).
    source: dict = field(default_factory=dict, compare=False, repr=False)

    def __init__(self, kind, plant=None, design=None, *, name="user-problem", title=None,
                 **validated):
        if plant is not None:
            if validated:
                raise TypeError(f"Problem(plant=...) takes kind, design, name and title; got "
                                f"{sorted(validated)}")
            from .plant import problem_table

            built = problem_from_dict(problem_table(kind, plant, design, name, title), [])
            validated = {f: getattr(built, f) for f in self.__dataclass_fields__}
        else:
            validated = {"overrides": (), "source": {}, **validated,
                         "kind": kind, "design": design, "name": name, "title": title}
        for key in self.__dataclass_fields__:
            object.__setattr__(self, key, validated[key])

    @property
    def model(self):
        from ..models import get_model

        return get_model(self.model_name, self.model_params)

    @property
    def display_path(self):
        if self.path is None:
            return "<python>"
        if self.path.resolve().parent == problems_dir().resolve():
            # a named problem: the same text wherever it is installed (checkout or wheel)
            return f"problems/{self.path.name}"
        return str(self.path)


def parse_override(text):
    """Split ``"a.b=VALUE"`` into (``["a", "b"]``, value parsed as TOML).

    VALUE is exactly one TOML value: no second line, no comment, nothing after it.
    """
    if "=" not in text:
        raise ProblemFileError(f"--set {text!r}: expected PATH=VALUE")
    key, raw = text.split("=", 1)
    key = key.strip()
    parts = key.split(".")
    if not key or any(not part for part in parts):
        raise ProblemFileError(f"--set {text!r}: empty path element")
    if any(not c.isprintable() for c in key + raw):
        raise ProblemFileError(f"--set {key!r}: control characters (a line break?) in the "
                               "override; give one TOML value")
    try:
        value = read_toml(f"v = {raw}")["v"]
        # Inside brackets, a trailing comment would swallow the "]" and anything after
        # the value would add an element: this admits exactly one value.
        alone = read_toml(f"v = [{raw}]")["v"]
    except tomllib.TOMLDecodeError as exc:
        why = str(exc) if str(exc).startswith("nested") else \
            "strings need quotes; no comments"
        raise ProblemFileError(f"--set {key}: value {raw!r} is not one TOML value "
                               f"({why})") from None
    if len(alone) != 1:
        raise ProblemFileError(f"--set {key}: value {raw!r} is not one TOML value")
    return parts, value


def apply_override(data, parts, value, path):
    """Set ``data[parts...] = value`` in place; only model/design fields may change."""
    if parts[0] not in ("model", "design"):
        raise ProblemFileError("only model.* and design.* can be overridden", path,
                               ".".join(parts))
    if parts == ["model", "name"]:
        raise ProblemFileError("the model of a problem cannot be overridden", path, "model.name")
    node = data
    for i, part in enumerate(parts[:-1]):
        child = node.get(part)
        if child is None:
            child = node[part] = {}
        if not isinstance(child, dict):
            raise ProblemFileError("is not a table", path, ".".join(parts[:i + 1]))
        node = child
    node[parts[-1]] = value


def load_problem(name_or_path, overrides=()):
    """Read, override and validate a problem.

    Parameters
    ----------
    name_or_path : str
        Problem name (file stem in ``problems/``) or path of a ``.toml`` file.
    overrides : sequence of str
        ``PATH=VALUE`` strings, as given to ``--set``.

    Returns
    -------
    Problem

    Raises
    ------
    UnknownProblemError, ProblemFileError
    """
    path = resolve(name_or_path)
    shown = str(path)
    raw = path.read_bytes()
    try:
        data = pickle.loads(_parsed(raw))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ProblemFileError(f"not valid TOML ({exc})", shown) from None
    return _validated(data, path, shown, hashlib.sha256(raw).hexdigest(), overrides)


@functools.lru_cache(maxsize=256)
def _parsed(raw):
    """The parsed problem file of bytes ``raw``, pickled: a file read again (the named
    problems are read by name many times in one process: listing, solving, plotting) is
    parsed once, and every caller gets its own copy (a TOML parse of a 29 kB file takes
    about 13 ms, unpickling its data 0.4 ms)."""
    return pickle.dumps(read_toml(raw.decode("utf-8")))


def problem_from_dict(data, overrides=(), origin="<python>"):
    """Validate a problem given as a dict (the layout of a problem file) instead of a file.

    Parameters
    ----------
    data : dict
        ``{"name", "title", "kind", "model": {...}, "design": {...}}``, as the
        TOML file would give (``"reference"`` optional).
    overrides : sequence of str
        ``PATH=VALUE`` strings, as given to ``--set``.
    origin : str
        Shown in messages in place of a file name.

    Returns
    -------
    Problem
        With ``path = None``; ``sha256`` is the hash of the canonical JSON of ``data``.
    """
    import copy
    import json

    if not isinstance(data, dict):
        raise ProblemFileError(f"a problem is a dict; got {type(data).__name__}", origin)
    data = copy.deepcopy(data)
    try:
        text = json.dumps(data, sort_keys=True, default=str)
    except (TypeError, ValueError) as exc:
        raise ProblemFileError(f"not plain data ({exc})", origin) from None
    return _validated(data, None, origin, hashlib.sha256(text.encode()).hexdigest(), overrides)


def _validated(data, path, shown, sha256, overrides):
    """The checks of :func:`load_problem` on parsed ``data`` (``path`` None: not a file)."""
    import copy

    for text in overrides:
        parts, value = parse_override(text)
        apply_override(data, parts, value, shown)
    source = copy.deepcopy(data)

    fields.no_unknown(data, TOP_KEYS, "", shown)
    for section in ("model", "design", "models"):
        fields.bounded_lists(data.get(section), section, shown)
    for key in ("name", "title", "kind"):
        if key not in data:
            raise ProblemFileError("missing required key", shown, key)
    name = fields.string(data["name"], "name", shown)
    if path is not None and name != path.stem:  # one rule, by name or by path
        raise ProblemFileError(f"must equal the file name {path.stem!r}; got {name!r}",
                               shown, "name")
    title = fields.string(data["title"], "title", shown)
    kind = fields.string(data["kind"], "kind", shown, kind_names())
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ProblemFileError("must be a string", shown, "description")

    model_table = fields.table(data.get("model", {}), "model", shown)
    model_name = fields.string(model_table.get("name"), "model.name", shown)
    from ..models import get_model, model_names

    if model_name not in model_names():
        raise ProblemFileError(f"unknown model (known: {', '.join(model_names())})",
                               shown, "model.name")
    model = get_model(model_name)
    module = kind_module(kind)
    # a generalised plant's signals ([model.signals]) and further operating points
    # ([[models]]) are the tuning kind's: it validates them itself
    extras = getattr(module, "EXTRA_INPUTS", ())
    values = {k: v for k, v in model_table.items() if k != "name" and
              not (k == "signals" and "signals" in extras)}
    if "models" in data and "models" not in extras:
        raise ProblemFileError(f"kind {kind} takes one model; [[models]] is for kind tune",
                               shown, "models")
    try:
        params = model.validate(values)
    except ParameterError as exc:
        key = f"model.{exc.args[1]}" if len(exc.args) > 1 else "model"
        raise ProblemFileError(exc.args[0], shown, key) from None
    model = get_model(model_name, params)

    check_applies(kind, model_name, model, shown)
    design_table = fields.table(data.get("design", {}), "design", shown)
    if extras:
        given = {"signals": model_table.get("signals"), "models": data.get("models")}
        design = module.validate_design(design_table, model, params, shown,
                                        {k: given[k] for k in extras})
    else:
        design = module.validate_design(design_table, model, params, shown)
    refs = data.get("reference", [])
    if not isinstance(refs, list):
        raise ProblemFileError("must be an array of tables [[reference]]", shown, "reference")
    references = [_validate_reference(ref, i, shown, model, params, module, design)
                  for i, ref in enumerate(refs)]
    return Problem(name=name, title=title, kind=kind, description=description,
                   model_name=model_name, model_params=params, design=design,
                   references=references, path=path, sha256=sha256,
                   overrides=tuple(overrides), source=source)


def _validate_reference(ref, index, path, model, params, module, design):
    prefix = f"reference[{index}]"
    fields.table(ref, prefix, path)
    fields.no_unknown(ref, REFERENCE_KEYS, prefix, path)
    for key in ("source", "quantity", "value"):
        if key not in ref:
            raise ProblemFileError("missing required key", path, f"{prefix}.{key}")
    out = dict(ref)
    out["source"] = fields.string(ref["source"], f"{prefix}.source", path)
    out["label"] = fields.string(ref.get("label", "seed"), f"{prefix}.label", path,
                                 REFERENCE_LABELS)
    out["quantity"] = fields.string(ref["quantity"], f"{prefix}.quantity", path)
    exact = isinstance(ref["value"], (str, bool))  # matched exactly, e.g. quantity = "status"
    if exact:
        if "tol" in ref:
            raise ProblemFileError("a text or boolean value is matched exactly: no tol", path,
                                   f"{prefix}.tol")
        out["tol"] = None
    else:
        if "tol" not in ref:
            raise ProblemFileError("missing required key", path, f"{prefix}.tol")
        out["value"] = fields.number(ref["value"], f"{prefix}.value", path)
        out["tol"] = fields.number(ref["tol"], f"{prefix}.tol", path, 0.0, exclusive=True)
    if "corrected" in ref:
        if exact and type(ref["corrected"]) is not type(ref["value"]):
            raise ProblemFileError("must be of the type of value", path, f"{prefix}.corrected")
        if not exact:
            out["corrected"] = fields.number(ref["corrected"], f"{prefix}.corrected", path)
        if "erratum" not in ref:
            raise ProblemFileError("a corrected value needs an erratum id", path,
                                   f"{prefix}.erratum")
    for key in ("erratum", "note"):
        if key in ref:
            out[key] = fields.string(ref[key], f"{prefix}.{key}", path)
    if "row" in ref:
        fields.table(ref["row"], f"{prefix}.row", path)
    if "at" in ref:
        at = fields.table(ref["at"], f"{prefix}.at", path)
        try:
            model.validate({**params, **at})
        except ParameterError as exc:
            key = exc.args[1] if len(exc.args) > 1 else ""
            raise ProblemFileError(exc.args[0], path, f"{prefix}.at.{key}") from None
    return out
