"""Declared model parameters: names, defaults, units and valid ranges.

Each model module lists its parameters once as :class:`Parameter` objects; the
problem-file loader, the ``--set`` overrides and the Python API all validate
through :func:`validate_parameters`, so a bad value gets the same message
wherever it comes from.
"""

from dataclasses import dataclass
import math

from ..errors import ParameterError


@dataclass(frozen=True)
class Parameter:
    """One scalar model parameter.

    Parameters
    ----------
    name : str
        Identifier used in problem files and results.
    default : float
        Nominal value (with its source in ``description``).
    unit : str
        Physical unit, ``"-"`` for dimensionless.
    description : str
        What the parameter is, with the seed reference.
    minimum, maximum : float, optional
        Closed bounds of validity (``None``: unbounded).
    exclusive_minimum : bool
        If true the value must be strictly greater than ``minimum``.
    """

    name: str
    default: float
    unit: str
    description: str
    minimum: float | None = None
    maximum: float | None = None
    exclusive_minimum: bool = False

    def check(self, value):
        """Return ``value`` as a float, or raise :class:`ParameterError`."""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(f"must be a number ({self.unit}); got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise ParameterError(f"must be finite; got {value}")
        if self.minimum is not None:
            if self.exclusive_minimum and value <= self.minimum:
                raise ParameterError(f"must be > {self.minimum:g} {self.unit}; got {value:g}")
            if not self.exclusive_minimum and value < self.minimum:
                raise ParameterError(f"must be >= {self.minimum:g} {self.unit}; got {value:g}")
        if self.maximum is not None and value > self.maximum:
            raise ParameterError(f"must be <= {self.maximum:g} {self.unit}; got {value:g}")
        return value


def validate_parameters(spec, values):
    """Complete ``values`` with defaults and check every entry against ``spec``.

    Parameters
    ----------
    spec : dict of str to Parameter
        The model's declared parameters.
    values : dict
        User-supplied values (a subset of ``spec``).

    Returns
    -------
    dict of str to float
        Every parameter of ``spec``, validated.

    Raises
    ------
    ParameterError
        Unknown name or invalid value; ``args[1]`` holds the parameter name.
    """
    unknown = sorted(set(values) - set(spec))
    if unknown:
        raise ParameterError(f"unknown parameter (known: {', '.join(spec)})", unknown[0])
    out = {}
    for name, parameter in spec.items():
        try:
            out[name] = parameter.check(values.get(name, parameter.default))
        except ParameterError as exc:
            raise ParameterError(exc.args[0], name) from None
    return out
