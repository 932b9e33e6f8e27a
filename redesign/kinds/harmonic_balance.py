"""What the harmonic-balance kinds share: their design fields, the iterations from given
starts, the exported solutions and the Result when none is found.

The kinds are ``limit-cycle`` and ``limit-cycle-discrete`` (:mod:`.limit_cycle`, the LST
friction loop) and a user's loop with a library element (:mod:`.nonlinear_loop`,
:mod:`.sampled_nonlinear_loop`).
"""

import math
import time

from ..errors import ProblemFileError
from ..problems import fields
from ..problems.result import Result
from .common import check

#: Agreement of two solvers (or a solver and a scan) on one solution, relative.
SAME_ROOT = 1e-8


def validate_gamma(design, path, default):
    """``design.gamma`` > 0 (1/(ft lb rad)), at most 1e15."""
    return fields.number(design.get("gamma", default), "design.gamma", path, 0.0, True, 1e15)


def validate_box(value, names, path, key="design.box"):
    """``design.box`` = {name = [low, high]} with 0 < low < high for each of ``names``."""
    table_ = fields.table(value, key, path)
    fields.no_unknown(table_, set(names), key, path)
    return {name: positive_interval(table_.get(name, default), f"{key}.{name}", path)
            for name, default in names.items()}


def positive_interval(value, key, path):
    """[low, high] with 0 < low < high."""
    low, high = fields.interval(value, key, path)
    if low <= 0:
        raise ProblemFileError(f"must be > 0; got {low:g}", path, f"{key}[0]")
    return (low, high)


def validate_point(value, key, path):
    """A start [x0, A0] with both entries > 0."""
    x0, a0 = fields.number_list(value, key, path, 2)
    if x0 <= 0 or a0 <= 0:
        raise ProblemFileError(f"both entries must be > 0; got {value!r}", path, key)
    return [x0, a0]


def _same(r, q):
    return abs(r.x / q.x - 1) <= SAME_ROOT and abs(r.amplitude / q.amplitude - 1) <= SAME_ROOT


def _match(root, roots):
    """Index of the scan solution equal to ``root`` (or None)."""
    for i, q in enumerate(roots):
        if root.converged and _same(root, q):
            return i
    return None


def iteration_rows(balance, starts, roots):
    """Newton and the quasi-Newton method from each start: where they end and how fast."""
    from ..analysis import harmonic

    rows = []
    for x0 in starts:
        nt = harmonic.newton(balance, [x0])[0]
        qn = harmonic.quasi_newton(balance, x0)
        rows.append([x0[0], x0[1], nt.x, nt.amplitude, nt.converged, nt.iterations,
                     _match(nt, roots), qn.x, qn.amplitude, qn.converged, qn.iterations,
                     _match(qn, roots)])
    return rows


ITERATION_COLUMNS = ["x0", "A0", "newton_x", "newton_A", "newton_converged", "newton_iterations",
                     "newton_solution", "hybr_x", "hybr_A", "hybr_converged", "hybr_fev",
                     "hybr_solution"]


def solution_cases(roots, loeb=None, n=None):
    """Every solution in the box as an exported case (``gains`` of each, like the answer's).

    Continuous (``loeb`` given): omega, amplitude, stable; discrete (``n``): T,
    amplitude, frequency 2 pi/(nT).
    """
    cases = []
    for i, r in enumerate(roots):
        if loeb is not None:
            stable = loeb[i][0]
            cases.append({"case": f"solution {i} ({'stable' if stable else 'unstable'})",
                          "T": None, "gains": {"omega": r.x, "amplitude": r.amplitude,
                                               "stable": stable}})
        else:
            cases.append({"case": f"solution {i}", "T": None,
                          "gains": {"T": r.x, "amplitude": r.amplitude,
                                    "frequency": 2 * math.pi / (n * r.x)}})
    return cases


def list_of(value, key, path):
    if not isinstance(value, list):
        raise ProblemFileError(f"must be a list; got {value!r}", path, key)
    return value


def unsolved(sc, tables, checks, t_start, base):
    """The Result when no solution is reported: a verified ``infeasible`` only when the box
    holds none (winding number 0 and no bracket), else ``failed``."""
    status = "infeasible" if not sc.roots and sc.complete else "failed"
    message = ("no solution in the box (winding number 0, no bracket)" if status == "infeasible"
               else "the start reached no solution in the box" if sc.roots else
               "no solution found, and the degree check is inconclusive")
    return Result(status=status, message=message, tables=tables, verification=checks,
                  solver=solver_record(t_start, sc), **base)


def solver_record(t_start, sc):
    return {"name": "scan (log grid) + damped Newton; MINPACK hybr cross-check",
            "time_s": time.perf_counter() - t_start, "brackets": sc.brackets}


def degree_check(sc):
    return check("the signed count of the solutions equals the winding number around the box",
                 sc.complete, sc.degree,
                 f"winding {sc.winding}, {len(sc.roots)} solutions, signed count {sc.degree}")


def from_initial(balance, initial, roots, name, box):
    """The scan solution Newton reaches from ``design.initial`` (index or None) and the
    check that the quasi-Newton method agrees (:func:`_start_check`)."""
    from ..analysis import harmonic

    start = harmonic.newton(balance, [initial])[0]
    index = _match(start, roots)
    return index, _start_check(balance, initial, start, index, name, roots, box)


def _start_check(balance, initial, start, index, name, roots, box):
    """Newton from design.initial reaches a scan solution and the quasi-Newton method agrees,
    or (no solution in the box) neither converges to a point in the box.

    ``box`` is ``[[x_lo, x_hi], [a_lo, a_hi]]``: a start may converge to a
    solution outside it (another limit cycle), which does not contradict an
    empty box.
    """
    from ..analysis import harmonic

    def in_box(root):
        return root.converged and all(lo <= v <= hi for v, (lo, hi) in
                                      zip((root.x, root.amplitude), box))

    qn = harmonic.quasi_newton(balance, initial)
    agree = start.converged and qn.converged and _same(start, qn) and index is not None
    neither = not roots and not in_box(start) and not in_box(qn)
    return check("Newton and hybr from design.initial reach the same scan solution (or, with "
                 "none in the box, neither converges to a point in it)", agree or neither,
                 start.residual,
                 f"newton ({name} {start.x:.10g}, A {start.amplitude:.10g}, {start.iterations} it.),"
                 f" hybr ({qn.x:.10g}, {qn.amplitude:.10g}), scan solution {index}")
