"""The Python API: load a problem, build one from python-control objects, solve and export.

The command line is a thin layer over these functions: ``redesign solve``
calls :func:`load` and :func:`solve`, and both check what the CLI checks (the
same validation messages, the same independent verification, the same
statuses).

Examples
--------
>>> import redesign
>>> result = redesign.solve("dc-motor-lqr")
>>> result.status
'optimal'
>>> redesign.gain(result, "G").shape
(1, 3)
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import ProblemFileError
from .problems.plant import model_table, plain as _plain  # noqa: F401 (model_table is public here)

if TYPE_CHECKING:  # for the annotations only: importing them costs the solvers' imports
    import control

    from .problems.loader import Problem
    from .problems.result import Result


def _override_strings(overrides):
    """``{"model.tau_e": 0.1}`` or ``["model.tau_e=0.1"]`` as ``PATH=VALUE`` strings."""
    if overrides is None:
        return []
    if isinstance(overrides, dict):
        return [f"{path}={_toml_value(_plain(value))}" for path, value in overrides.items()]
    if isinstance(overrides, str):
        return [overrides]
    return list(overrides)


def _toml_value(value: Any) -> str:
    """One TOML value on one line: numbers, booleans, strings, arrays, inline tables.

    The form ``--set PATH=VALUE`` takes (tomli_w writes tables as sections and long
    arrays over several lines, neither of which fits after ``=``).
    """
    import json
    import math

    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        # a TOML basic string: JSON's escapes, and DEL, which TOML also wants escaped
        return json.dumps(value, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        def key(k):
            bare = k and all(c.isascii() and (c.isalnum() or c in "_-") for c in k)
            return k if bare else _toml_value(k)
        return "{" + ", ".join(f"{key(str(k))} = {_toml_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(f"no TOML value for {type(value).__name__}")


def load(problem: str | os.PathLike[str] | Mapping[str, Any] | Problem,
         overrides: Mapping[str, Any] | Sequence[str] | None = None) -> Problem:
    """Load and validate a problem.

    Parameters
    ----------
    problem : str, os.PathLike, dict or Problem
        A named problem (``"p66-best-lag"``), the path of a ``.toml`` file,
        a dict in the layout of a problem file, or a :class:`Problem`
        (returned as it is when there are no overrides).
    overrides : dict or list of str, optional
        ``{"model.tau_e": 0.1, "design.q": [1, 1, 1]}`` or ``--set``-style
        ``["model.tau_e=0.1"]``.

    Returns
    -------
    Problem

    Raises
    ------
    ProblemFileError, UnknownProblemError
        With the message the CLI prints (file or origin, dotted field, cause).
    """
    from .problems.loader import Problem, load_problem, problem_from_dict

    texts = _override_strings(overrides)
    if isinstance(problem, Problem):
        if not texts:
            return problem
        if problem.path is None:
            raise ProblemFileError("overrides of a problem built in Python: build it again "
                                   "with the new values", "<python>")
        problem = str(problem.path)
    if isinstance(problem, dict):
        return problem_from_dict(_plain(problem), texts)
    return load_problem(str(problem), texts)


def solve(problem: str | os.PathLike[str] | Mapping[str, Any] | Problem,
          overrides: Mapping[str, Any] | Sequence[str] | None = None) -> Result:
    """Solve a problem and verify the answer, exactly as ``redesign solve`` does.

    Parameters
    ----------
    problem, overrides
        As for :func:`load`.

    Returns
    -------
    Result
        ``status`` is ``optimal`` (or the kind's other verified statuses)
        only when every check in ``verification`` passed.
    """
    from .problems.registry import solve_problem

    return solve_problem(load(problem, overrides))


def problem(kind: str, plant: control.StateSpace | control.TransferFunction | tuple[Any, ...],
            design: Mapping[str, Any] | None = None, name: str = "user-problem",
            title: str | None = None) -> Problem:
    """A validated :class:`Problem` for a user's plant, without writing a file.

    Parameters
    ----------
    kind : str
        A design kind that works on a general plant: ``lqr``, ``lqr-sweep``,
        ``pole-placement``, ``region-placement``, ``inverse-lqr``,
        ``digital-redesign``, ``optimal-h``, ``robust-weighting``,
        ``dynamic-controller``, ``output-feedback``, ``limit-cycle``,
        ``limit-cycle-discrete``, and the spectral-radius kinds
        (``min-spectral-radius``, ``lag-sweep``, ``robust-spectral-radius``) for a
        sampled plant closed by a parametric ``feedback`` law. Which plants each
        accepts: the kind x model table in ``docs/problem-files.md``.
    plant : control.StateSpace, control.TransferFunction or tuple
        See :func:`model_table`.
    design : dict, optional
        The ``[design]`` table, e.g. ``{"q": [100, 1, 1], "r": 1}``.
    name, title : str
        Shown in results and used for output file names.

    Returns
    -------
    Problem
    """
    from .problems.plant import problem_table

    return load(problem_table(kind, plant, design, name, title))


def tune(plant: control.StateSpace | control.TransferFunction | tuple[Any, ...],
         signals: Mapping[str, Sequence[str]], controller: Mapping[str, Any],
         goals: Sequence[Mapping[str, Any]], models: Sequence[Any] = (),
         name: str = "user-tuning", title: str | None = None,
         **design: Any) -> tuple[Problem, Result]:
    """Tune a fixed-structure controller on a plant given as python-control objects.

    Parameters
    ----------
    plant : control.StateSpace, control.TransferFunction or tuple
        The generalised plant with named inputs and outputs (``control.interconnect``
        builds one from blocks); see :func:`model_table`.
    signals : dict
        ``{"w": [...], "u": [...], "z": [...], "y": [...]}``: names of the plant's
        inputs (w exogenous, u controls) and outputs (z performance, y measured).
    controller : dict
        The ``[design.controller]`` table: ``structure`` and ``tunables``, e.g.
        ``{"structure": "pid", "tunables": {"kp": {"start": 1, "range": [0, 10]}}}``.
    goals : list of dict
        The ``[[design.goals]]`` tables, e.g. ``{"type": "hinf", "from": ["d"], "to":
        ["y"], "target": 1.4, "hard": True}``.
    models : list
        Further operating points (plants with the same signals).
    name, title : str
        Shown in results and used for output file names.
    **design
        Further ``[design]`` keys: ``uncertain``, ``starts``, ``seed``,
        ``max_iterations``.

    Returns
    -------
    (Problem, Result)
        ``Result.gains`` holds every tunable by name and the controller's matrices;
        :func:`tuned_controller` and :func:`tuned_loop` rebuild them as systems.
    """
    from .problems.loader import problem_from_dict
    from .problems.plant import problem_table

    data = problem_table("tune", plant, {"controller": dict(controller),
                                         "goals": [dict(g) for g in goals], **design},
                         name, title or "tuning of a user's plant")
    data["model"]["signals"] = {k: list(v) for k, v in signals.items()}
    if models:
        data["models"] = [model_table(m) for m in models]
    problem = problem_from_dict(data)
    return problem, solve(problem)


def tuned_controller(result: Result) -> control.StateSpace:
    """The tuned controller y -> u of a ``tune`` result as a ``control.StateSpace``
    (discrete with the controller's period, if it has one)."""
    import control

    g = result.gains
    if "K" in g:
        K = np.atleast_2d(np.asarray(g["K"], float))
        return control.ss([], [], [], K)
    dt = (result.controller or {}).get("dt")
    return control.ss(g["Ak"], g["Bk"], g["Ck"], g["Dk"], dt if dt is not None else 0)


def tuned_loop(problem: Problem, result: Result, model: int = 0) -> control.StateSpace:
    """The closed loop from w to z of a ``tune`` result on its plant ``model`` (0: the
    ``[model]``, then the ``[[models]]`` in order), as a ``control.StateSpace``."""
    import control

    from .kinds.tune import tuning_problem

    tp = tuning_problem(problem)
    x = np.array([result.gains[n] for n in tp.structure.names], float)
    A, B, C, D = tp.closed(model)(x)
    dt = tp.dt(model)
    return control.ss(A, B, C, D, dt if dt is not None else 0)


def gain(result: Result, name: str = "G") -> np.ndarray:
    """A gain of a result as a 2-D array of shape (inputs, states).

    Raises
    ------
    KeyError
        The result has no gain of that name.
    """
    value = result.gains[name]
    return np.atleast_2d(np.asarray(value, float))


def closed_loop(problem: Problem, result: Result, name: str = "G") -> control.StateSpace:
    """The state-feedback closed loop ``x' = (A - B G) x + B v`` as a ``control.StateSpace``.

    Discrete for a discrete plant or a design with ``T`` (the ZOH-sampled
    plant); outputs are the plant's (C - D G).
    """
    import control

    from .analysis.sampling import zoh

    model, params = problem.model, problem.model_params
    A, B = model.state_space(params)
    outputs = getattr(model, "OUTPUTS", None)
    if outputs and hasattr(model, "output_matrix"):
        C, D = model.output_matrix(params, list(outputs))
    else:
        C, D = np.eye(A.shape[0]), np.zeros((A.shape[0], B.shape[1]))
    G = gain(result, name)
    T = problem.design.get("T") if isinstance(problem.design.get("T"), float) else None
    dt = model.sampling_period(params) if hasattr(model, "sampling_period") else None
    if T is not None:
        A, B = zoh(A, B, T)
        dt = T
    return control.ss(A - B @ G, B, C - D @ G, D, dt if dt else 0)


def controller(result: Result) -> control.TransferFunction:
    """A realised dynamic controller (``result.controller``) as a ``control.TransferFunction``.

    Raises
    ------
    KeyError
        The result holds no controller (only the dynamic-controller kinds realise one).
    """
    import control

    if result.controller is None:
        raise KeyError(f"{result.problem}: a {result.kind} result holds no controller")
    c = result.controller
    return control.tf(c["num"], c["den"], c.get("dt") or 0)


def export_text(result: Result, fmt: str = "json") -> str:
    """The text of a result in ``fmt`` (``json``, ``toml`` or ``csv``), as ``redesign export``."""
    from .export import render

    return render(result.to_dict(), fmt)
