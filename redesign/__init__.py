"""redesign: optimisation-based controller redesign with verified optima.

Importing the package costs numpy and the standard library only; solvers,
python-control and matplotlib are imported by the functions that use them.
The public API (``docs/api.md``) is listed in ``__all__`` and loaded on first use:

- problems: :func:`load`, :func:`solve`, :func:`problem` (from a python-control
  plant), :class:`Problem`, :class:`Result`, :func:`gain`, :func:`closed_loop`,
  :func:`controller`, :func:`export_text`; structured tuning: :func:`tune`,
  :func:`tuned_controller`, :func:`tuned_loop`;
- methods on arrays: :func:`lqr_gain`, :func:`dlqr_gain`, :func:`place_poles`,
  :func:`region_placement`, :func:`min_norm_region_gain`, :func:`zoh`.
"""

import typing

from ._version import __version__

if typing.TYPE_CHECKING:  # the names as a type checker sees them; at run time they load lazily
    from .analysis.sampling import zoh
    from .api import (closed_loop, controller, export_text, gain, load, model_table, problem,
                      solve, tune, tuned_controller, tuned_loop)
    from .design.lqr import dlqr_gain, lqr_gain
    from .design.min_norm_placement import min_norm_region_gain
    from .design.placement import place_poles, region_placement
    from .problems.loader import Problem
    from .problems.result import Result

_PUBLIC = {
    "load": "redesign.api", "solve": "redesign.api", "problem": "redesign.api",
    "gain": "redesign.api", "closed_loop": "redesign.api", "export_text": "redesign.api",
    "model_table": "redesign.api", "controller": "redesign.api", "tune": "redesign.api",
    "tuned_controller": "redesign.api", "tuned_loop": "redesign.api",
    "Problem": "redesign.problems.loader", "Result": "redesign.problems.result",
    "lqr_gain": "redesign.design.lqr", "dlqr_gain": "redesign.design.lqr",
    "place_poles": "redesign.design.placement", "region_placement": "redesign.design.placement",
    "min_norm_region_gain": "redesign.design.min_norm_placement",
    "zoh": "redesign.analysis.sampling",
}

__all__ = sorted(_PUBLIC)


def __getattr__(name):
    if name in _PUBLIC:
        import importlib

        return getattr(importlib.import_module(_PUBLIC[name]), name)
    raise AttributeError(f"module 'redesign' has no attribute {name!r}")


def __dir__():
    return sorted([*globals(), *_PUBLIC])
