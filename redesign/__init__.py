"""redesign: optimisation-based controller redesign with verified optima.

Importing the package costs numpy and the standard library only; solvers,
python-control and matplotlib are imported by the functions that use them.
"""

__version__ = "0.1.0"
