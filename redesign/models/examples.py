"""Small textbook plants of the seeds' worked examples.

Each plant is a class used as a model namespace (``NAME``, ``PARAMETERS``,
``validate``, ``state_space``), registered in :mod:`redesign.models`.
"""

import numpy as np

from .parameters import Parameter, validate_parameters


class DoubleIntegrator:
    """``x1' = x2, x2' = u`` (Kuo & Singh 1974, ch. 5 illustrative example, eq. 5-16)."""

    NAME = "double-integrator"
    TITLE = "double integrator x1' = x2, x2' = u (Kuo & Singh 1974, eq. 5-16)"
    ORDER = 2
    PARAMETERS = {
        "gain": Parameter("gain", 1.0, "-", "input gain b in x2' = b u (1 in the seed)",
                          0.0, None, True),
    }
    CONTROL_LAWS = {"example": ([2.0, 3.0], 2.0, "Kuo & Singh 1974, eq. 5-17: G(0) = [2 3]")}

    @classmethod
    def validate(cls, values):
        return validate_parameters(cls.PARAMETERS, values)

    @staticmethod
    def state_space(params):
        A = np.array([[0.0, 1.0], [0.0, 0.0]])
        B = np.array([[0.0], [float(params["gain"])]])
        return A, B


class TripleLag:
    """``Y/U = 1 / (s^2 (s + a))`` in phase-variable form (Kuo & Singh 1974, Example 6-1).

    State x = [y, y', y''], output y = x1 (eq. 6-34, with a = 1 in the seed).
    """

    NAME = "triple-lag"
    TITLE = "1 / (s^2 (s + a)) in phase-variable form (Kuo & Singh 1974, Example 6-1)"
    ORDER = 3
    PARAMETERS = {
        "a": Parameter("a", 1.0, "1/s", "plant pole at s = -a (1 in the seed)", -1e6, 1e6),
    }
    OUTPUTS = ("y",)

    @classmethod
    def validate(cls, values):
        return validate_parameters(cls.PARAMETERS, values)

    @staticmethod
    def state_space(params):
        A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -float(params["a"])]])
        B = np.array([[0.0], [0.0], [1.0]])
        return A, B

    @classmethod
    def output_matrix(cls, params, names):
        """C and D of the outputs ``names`` (only ``y`` = x1)."""
        return np.array([[1.0, 0.0, 0.0]]), np.zeros((1, 1))

    @staticmethod
    def sampling_period(params):
        return None


class SampledMotor:
    """ZOH-sampled ``1 / (s (s + a))`` in phase-variable form (Kuo & Singh 1974, Example 6-2).

    With ``e = exp(-a T)`` the pulse transfer function is (ZOH)::

        G(z) = (b1 z + b0) / (z^2 - (1 + e) z + e)
        b1 = (a T - 1 + e) / a^2,   b0 = (1 - e - a T e) / a^2

    so that x(k+1) = [[0, 1], [-e, 1 + e]] x(k) + [0, 1]^T u(k) and
    y = [b0, b1] x. At a = 1 /s and T = 1 s this is eq. 6-61/6-62
    (0.368 z + 0.264) / (z^2 - 1.368 z + 0.368), which the seed prints
    rounded; the process of Fig. 6-4 is lost in the OCR.
    """

    NAME = "sampled-motor"
    TITLE = "ZOH-sampled 1 / (s (s + a)) (Kuo & Singh 1974, Example 6-2)"
    ORDER = 2
    PARAMETERS = {
        "a": Parameter("a", 1.0, "1/s", "motor pole at s = -a", 0.0, None, True),
        "T": Parameter("T", 1.0, "s", "sampling period", 0.0, 1e4, True),
    }
    OUTPUTS = ("y",)

    @classmethod
    def validate(cls, values):
        return validate_parameters(cls.PARAMETERS, values)

    @staticmethod
    def _pulse(params):
        a, T = float(params["a"]), float(params["T"])
        e = np.exp(-a * T)
        return e, (a * T - 1.0 + e) / a**2, (1.0 - e - a * T * e) / a**2

    @classmethod
    def state_space(cls, params):
        e, _, _ = cls._pulse(params)
        return np.array([[0.0, 1.0], [-e, 1.0 + e]]), np.array([[0.0], [1.0]])

    @classmethod
    def output_matrix(cls, params, names):
        """C and D of the outputs ``names`` (only ``y``)."""
        _, b1, b0 = cls._pulse(params)
        return np.array([[b0, b1]]), np.zeros((1, 1))

    @staticmethod
    def sampling_period(params):
        return float(params["T"])
