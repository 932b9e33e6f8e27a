"""Check a solved problem against its ``[[reference]]`` entries."""

from .errors import ProblemFileError
from .problems.registry import kind_module
from .problems.result import lookup


def check_references(problem, result):
    """Compare every reference of ``problem`` with ``result`` (or an evaluation).

    Parameters
    ----------
    problem : Problem
    result : Result
        The solved problem; references with ``at`` are evaluated afresh.

    Returns
    -------
    list of dict
        One entry per reference: the reference fields plus ``ours``,
        ``expected`` (``corrected`` where the seed is wrong, else ``value``),
        ``difference`` and ``passed``.
    """
    module = kind_module(problem.kind)
    solved = result.to_dict()
    rows = []
    for ref in problem.references:
        data = module.evaluate(problem, ref["at"]).to_dict() if "at" in ref else solved
        try:
            ours = lookup(data, ref["quantity"], ref.get("row"))
        except KeyError as exc:
            raise ProblemFileError(f"quantity not in the result ({exc.args[0]})",
                                   str(problem.path), "reference.quantity") from None
        expected = ref.get("corrected", ref["value"])
        if isinstance(expected, (str, bool)):
            passed, diff = ours == expected and type(ours) is type(expected), None
        elif not isinstance(ours, (int, float)) or isinstance(ours, bool):
            passed, diff = False, None
        else:
            diff = float(ours) - expected
            passed = abs(diff) <= ref["tol"]
        rows.append({**ref, "ours": ours, "expected": expected, "difference": diff,
                     "passed": bool(passed)})
    return rows
