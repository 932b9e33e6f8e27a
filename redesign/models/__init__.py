"""Plant models shared by every design problem, looked up by name."""

import importlib

_MODULES = {"p66": "redesign.models.p66", "lst": "redesign.models.lst",
            "double-integrator": "redesign.models.examples:DoubleIntegrator",
            "triple-lag": "redesign.models.examples:TripleLag",
            "sampled-motor": "redesign.models.examples:SampledMotor"}


#: Models given as data in the problem file (:mod:`redesign.models.data`).
DATA_MODELS = ("state-space", "transfer-function")


class _DataModelFactory:
    """``get_model("state-space")`` before its table is known: validates the table."""

    PARAMETERS = {}

    def __init__(self, name):
        self.NAME = name

    def validate(self, values):
        from .data import VALIDATORS

        return VALIDATORS[self.NAME](values)


def get_model(name, params=None):
    """Return the model registered under ``name`` (a module, or a class in one).

    Parameters
    ----------
    name : str
    params : dict, optional
        The validated ``[model]`` values. A model given as data
        (``state-space``, ``transfer-function``) is bound to them; without
        them its ``validate`` checks a table.

    Raises
    ------
    KeyError
        If no model has that name.
    """
    if name in DATA_MODELS:
        if params is None:
            return _DataModelFactory(name)
        from .data import DataModel

        return DataModel(name, params)
    module, _, attr = _MODULES[name].partition(":")
    target = importlib.import_module(module)
    return getattr(target, attr) if attr else target


def model_names():
    """Names of the registered models, built-in plants and models given as data."""
    return sorted([*_MODULES, *DATA_MODELS])


def first_output(model, params, n):
    """The row C of the model's first output, and its name (the state x1 if the model
    declares no outputs): the output that step responses and figures show."""
    import numpy as np

    outputs = getattr(model, "OUTPUTS", None)
    if outputs and hasattr(model, "output_matrix"):
        C, _ = model.output_matrix(params, [outputs[0]])
        return np.asarray(C, float)[0], outputs[0]
    row = np.zeros(n)
    row[0] = 1.0
    return row, "x1"
