"""A user's plant given as python-control objects or arrays, as the tables of a problem file.

:func:`model_table` is the ``[model]`` table of a ``control.StateSpace``,
``control.TransferFunction`` or ``(A, B[, C, D])``; :func:`problem_table` the whole
problem, as :func:`redesign.problem` and ``Problem(kind, plant, design)`` build it.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ProblemFileError

if TYPE_CHECKING:
    import control


def plain(value):
    """numpy arrays and scalars as lists and floats (what TOML and JSON hold)."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    return value


def model_table(plant: control.StateSpace | control.TransferFunction | tuple[Any, ...]
                ) -> dict[str, Any]:
    """The ``[model]`` table of a plant given as a python-control object or matrices.

    Parameters
    ----------
    plant : control.StateSpace, control.TransferFunction, or tuple
        ``(A, B)``, ``(A, B, C)`` or ``(A, B, C, D)`` arrays also work.
        A discrete system (``dt > 0``) keeps its sampling period; a
        ``TransferFunction`` is realised in state space by python-control.
        Signal names of a python-control system become the state, input
        and output names.

    Returns
    -------
    dict
        ``{"name": "state-space", "A": ..., "B": ..., "C": ..., "D": ..., ...}``.
    """
    if isinstance(plant, tuple):
        names = ("A", "B", "C", "D")
        return {"name": "state-space", **{k: plain(np.atleast_2d(np.asarray(v, float)))
                                          for k, v in zip(names, plant)}}
    import control

    if isinstance(plant, control.TransferFunction):
        if plant.issiso():
            plant = control.tf2ss(plant)
        else:  # python-control needs slycot for these
            from ..analysis.realisation import minimal_realisation

            plant = control.ss(*minimal_realisation(plant.num, plant.den), plant.dt,
                               inputs=plant.input_labels, outputs=plant.output_labels)
    if not isinstance(plant, control.StateSpace):
        raise ProblemFileError("plant must be a control.StateSpace, control.TransferFunction "
                               f"or (A, B[, C, D]); got {type(plant).__name__}", "<python>",
                               "plant")
    table: dict[str, Any] = {"name": "state-space"}
    for key in ("A", "B", "C", "D"):
        table[key] = plain(np.atleast_2d(np.asarray(getattr(plant, key), float)))
    if plant.dt not in (None, 0, True):
        table["dt"] = float(plant.dt)
    for key, attr in (("states", "state_labels"), ("inputs", "input_labels"),
                      ("outputs", "output_labels")):
        labels = list(getattr(plant, attr, []) or [])
        if labels:
            table[key] = labels
    return table


def problem_table(kind: str, plant: Any, design: Mapping[str, Any] | None = None,
                  name: str = "user-problem", title: str | None = None) -> dict[str, Any]:
    """The problem file, as a dict, of ``kind`` on ``plant`` (:func:`model_table`) with the
    ``[design]`` table ``design``."""
    return {"name": name, "title": title or f"{kind} of a user's plant", "kind": kind,
            "model": model_table(plant), "design": plain(dict(design or {}))}
