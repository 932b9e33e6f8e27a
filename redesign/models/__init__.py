"""Plant models shared by every design problem, looked up by name."""

import importlib

_MODULES = {"p66": "redesign.models.p66", "lst": "redesign.models.lst"}


def get_model(name):
    """Return the model module registered under ``name``.

    Raises
    ------
    KeyError
        If no model has that name.
    """
    return importlib.import_module(_MODULES[name])


def model_names():
    """Names of the registered models."""
    return sorted(_MODULES)
