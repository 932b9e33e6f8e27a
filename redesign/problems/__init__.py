"""Problem files, their validation, the registry of design kinds, and results."""

from .loader import Problem, load_problem, problem_names, problem_path, problems_dir
from .result import Result, lookup

__all__ = ["Problem", "Result", "load_problem", "lookup", "problem_names", "problem_path",
           "problems_dir"]
