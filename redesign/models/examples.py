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
