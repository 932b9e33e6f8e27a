"""Plant models shared by every design problem, looked up by name."""

import importlib

_MODULES = {"p66": "redesign.models.p66", "lst": "redesign.models.lst",
            "double-integrator": "redesign.models.examples:DoubleIntegrator",
            "triple-lag": "redesign.models.examples:TripleLag",
            "sampled-motor": "redesign.models.examples:SampledMotor"}


def get_model(name):
    """Return the model registered under ``name`` (a module, or a class in one).

    Raises
    ------
    KeyError
        If no model has that name.
    """
    module, _, attr = _MODULES[name].partition(":")
    target = importlib.import_module(module)
    return getattr(target, attr) if attr else target


def model_names():
    """Names of the registered models."""
    return sorted(_MODULES)
