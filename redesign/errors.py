"""Exception hierarchy of the toolkit.

The CLI maps these to exit codes (see ``redesign.cli``): input errors give exit
code 2, solver and verification failures exit code 1.
"""


class RedesignError(Exception):
    """Base class of every error the toolkit raises on purpose."""


class ProblemFileError(RedesignError, ValueError):
    """A problem file, or an override of one, is malformed or invalid.

    Parameters
    ----------
    message : str
        What is wrong, e.g. ``"must be > 0 s; got -1"``.
    path : str, optional
        The file the value came from.
    key : str, optional
        Dotted path of the offending field, e.g. ``"model.tau_e"``.
    """

    def __init__(self, message, path=None, key=None):
        self.path = path
        self.key = key
        self.detail = message
        where = ": ".join(str(part) for part in (path, key) if part)
        super().__init__(f"{where}: {message}" if where else message)


class ParameterError(RedesignError, ValueError):
    """A model or analysis parameter is out of its valid range."""


class DimensionError(RedesignError, ValueError):
    """Arrays of inconsistent shapes were passed."""


class OutputPathError(RedesignError, ValueError):
    """An output path that cannot be written safely (a directory, a missing parent, ...)."""


class LimitError(RedesignError, ValueError):
    """A request beyond a documented resource limit (see ``redesign.limits``)."""


class UnknownProblemError(RedesignError, LookupError):
    """No named problem matches the requested name."""


class SolverError(RedesignError, RuntimeError):
    """A numerical solver failed, or its answer could not be verified."""


class InfeasibleDesignError(SolverError):
    """The design problem has no feasible point."""
