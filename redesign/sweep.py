"""``redesign sweep``: solve a named problem at every point of a grid of overrides.

Each grid point is an independent task: load the problem with the point's
``--set`` overrides, solve, and reduce the Result to one flat row (grid
values, ``status``, ``objective``, every scalar gain, ``message``). A task
never raises: invalid points are rows with status ``invalid``, numerical
failures ``failed``, bugs ``error``; the sweep goes on.

Rows are appended to a journal ``FILE.journal.jsonl`` as they arrive (one
flushed line each, so an interrupted run loses nothing that finished), and
the output FILE (``.csv`` or ``.parquet``) is rewritten atomically from the
journal and any earlier output. A rerun reads both and skips the points
already done (failed points included: delete their rows to retry them), and
keeps rows of earlier grids over the same paths. The journal is removed once
the output holds every row.

Executors: ``local`` (a process pool over all cores) and ``dask``
(``dask.distributed``: an existing scheduler, or a ``LocalCluster`` on this
machine when no address is given).
"""

import csv
import io
import itertools
import json
import math
import os
import time
from pathlib import Path

from .errors import LimitError, RedesignError
from .limits import BUDGETS

#: Seconds between atomic rewrites of the output file while a sweep runs.
REWRITE_EVERY = 2.0


def parse_grid(specs):
    """``PATH=START:STOP:COUNT`` strings to [(path, [values...]), ...] (linspace, inclusive).

    Raises
    ------
    RedesignError
        Malformed spec, non-finite ends, COUNT < 1, or a path given twice.
    """
    axes, seen = [], set()
    for spec in specs:
        path, sep, rng = spec.partition("=")
        parts = rng.split(":")
        if not sep or not path or len(parts) != 3:
            raise RedesignError(f"--grid {spec!r}: expected PATH=START:STOP:COUNT")
        try:
            start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
            integral = all(_is_int(v) for v in parts[:2])
        except ValueError:
            raise RedesignError(f"--grid {spec!r}: START and STOP must be numbers, COUNT an "
                                "integer") from None
        if not (math.isfinite(start) and math.isfinite(stop)) or not 1 <= count <= BUDGETS[
                "sweep_points"]:
            raise RedesignError(f"--grid {spec!r}: finite ends and 1 <= COUNT <= "
                                f"{BUDGETS['sweep_points']} required")
        if path in seen:
            raise RedesignError(f"--grid {path}: given twice")
        seen.add(path)
        # 12 significant digits: the grid value asked for (0.05, not 0.049999999999999996)
        values = [start] if count == 1 else [float(f"{start + (stop - start) * k / (count - 1):.12g}")
                                               for k in range(count)]
        if integral and all(float(v).is_integer() for v in values):
            values = [int(v) for v in values]  # integer fields (counts, orders) stay integers
        axes.append((path, values))
    if not axes:
        raise RedesignError("give at least one --grid PATH=START:STOP:COUNT")
    total = math.prod(len(values) for _, values in axes)
    if total > BUDGETS["sweep_points"]:
        raise LimitError(f"--grid: {total:.3g} points; a sweep has at most "
                         f"{BUDGETS['sweep_points']} (split it into several output files)")
    return axes


def _is_int(text):
    try:
        int(text)
        return True
    except ValueError:
        return False


def grid_points(axes):
    """Cartesian product of the axes as dicts {path: value}."""
    names = [name for name, _ in axes]
    return [dict(zip(names, values)) for values in itertools.product(*(v for _, v in axes))]


def point_key(point, paths):
    """Hashable identity of a grid point (values to 12 significant digits)."""
    return tuple(f"{float(point[p]):.12g}" for p in paths)


def solve_point(name, point, base_overrides=()):
    """Solve one grid point; always returns a flat row (see the module notes)."""
    import warnings

    from .analysis.stability import use_compiled_kernel
    from .errors import ProblemFileError, SolverError
    from .export import flat_gains
    from .parallel import prepare_process
    from .problems import load_problem
    from .problems.registry import solve_problem

    prepare_process()  # also in Dask workers, which run no initializer of ours
    use_compiled_kernel()  # a worker solves many points: the Schur kernel pays at once
    row = dict(point)
    overrides = list(base_overrides) + [f"{path}={value!r}" for path, value in point.items()]
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            result = solve_problem(load_problem(name, overrides))
        data = result.to_dict()
        row["status"] = data["status"]
        row["objective"] = (data["objective"] or {}).get("value")
        row.update({k: v for k, v in flat_gains(data["gains"])
                    if isinstance(v, (int, float)) and not isinstance(v, bool)})
        row["message"] = data["message"]
    except (ProblemFileError, RedesignError) as exc:
        row.update(status="failed" if isinstance(exc, SolverError) else "invalid",
                   objective=None, message=str(exc))
    except Exception as exc:  # never stop a sweep; the row says what happened
        row.update(status="error", objective=None, message=f"{type(exc).__name__}: {exc}")
    row["time_s"] = time.perf_counter() - t0
    return row


# --- output files ------------------------------------------------------------------------

def _format(path):
    suffix = Path(path).suffix.lower()
    if suffix not in (".csv", ".parquet"):
        raise RedesignError(f"-o {path}: the sweep output must end in .csv or .parquet")
    return suffix[1:]


def _columns(rows, paths):
    fixed = [*paths, "status", "objective"]
    gains = sorted({k for r in rows for k in r} - set(fixed) - {"message", "time_s"})
    return [*fixed, *gains, "time_s", "message"]


def _render_csv(rows, columns):
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(columns)
    for r in rows:
        writer.writerow(["" if r.get(c) is None else (repr(r[c]) if isinstance(r[c], float)
                                                       else r[c]) for c in columns])
    return buffer.getvalue()


def _read_csv(path):
    rows = []
    with open(path, newline="", encoding="utf-8") as handle:
        for raw in csv.DictReader(handle):
            row = {}
            for key, value in raw.items():
                if value == "":
                    row[key] = None
                elif key in ("status", "message"):
                    row[key] = value
                else:
                    try:
                        row[key] = float(value)
                    except ValueError:
                        row[key] = value
            rows.append(row)
    return rows


def _parquet():
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError:
        raise RedesignError("parquet output needs pyarrow: pip install 'redesign[sweep]' "
                            "(or write .csv)") from None
    return pyarrow, pyarrow.parquet


def read_rows(path):
    """Rows of an existing sweep output (empty if the file does not exist)."""
    path = Path(path)
    if not path.exists():
        return []
    if _format(path) == "csv":
        return _read_csv(path)
    _, pq = _parquet()
    return pq.read_table(path).to_pylist()


def check_sweep_file(path, paths):
    """Refuse an existing, non-empty ``path`` that is not a sweep over ``paths``: its
    columns must start with those grid paths, then ``status`` (a notes file that happens
    to end in .csv is never overwritten)."""
    path = Path(path)
    if not path.exists() or path.stat().st_size == 0:
        return
    try:
        if _format(path) == "csv":
            with open(path, newline="", encoding="utf-8") as handle:
                columns = next(csv.reader(handle), [])
        else:
            columns = list(_parquet()[1].read_schema(path).names)
    except (OSError, UnicodeDecodeError, csv.Error, ValueError) as exc:
        raise RedesignError(f"-o {path}: not a sweep output ({exc}); choose another "
                            "output file") from None
    if "status" not in columns:
        raise RedesignError(f"-o {path}: not a sweep output (no status column); choose "
                            "another output file")
    held = columns[:columns.index("status")]
    if set(held) != set(paths):
        raise RedesignError(f"-o {path}: holds a sweep over {', '.join(held) or 'nothing'}, "
                            f"not {', '.join(paths)}; choose another output file")


def write_rows(path, rows, paths):
    """Atomically replace ``path`` with ``rows`` (CSV or parquet by suffix)."""
    from .outputs import open_output

    columns = _columns(rows, paths)
    fmt = _format(path)
    if fmt == "csv":
        with open_output(path) as handle:
            handle.write(_render_csv(rows, columns))
    else:
        pa, pq = _parquet()
        table = pa.table({c: [r.get(c) for r in rows] for c in columns})
        with open_output(path, binary=True) as handle:
            pq.write_table(table, handle)


def _journal(path):
    return Path(str(path) + ".journal.jsonl")


def _read_journal(path):
    rows = []
    journal = _journal(path)
    if journal.exists():
        for line in journal.read_text(encoding="utf-8").splitlines():
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError:  # a line cut by an interruption
                continue
    return rows


# --- executors ---------------------------------------------------------------------------

def _local(tasks, jobs):
    from .parallel import pool_map

    yield from pool_map(solve_point, tasks, jobs, ordered=False)


#: Batches per dask worker (each a list of points solved in one task), at least ...
DASK_BATCHES_PER_WORKER = 4
#: ... and at most this many points per batch: long batches leave a worker idle at the
#: end of a sweep while another finishes its last one.
DASK_BATCH_MAX = 16


def solve_points(tasks):
    """:func:`solve_point` for a batch of ``(name, point, base_overrides)`` tasks (a Dask task)."""
    return [solve_point(*task) for task in tasks]


def _dask(tasks, jobs, scheduler):
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise RedesignError("--executor dask needs dask.distributed: pip install "
                            "'redesign[sweep]'") from None
    cluster = None
    if scheduler:
        try:
            client = Client(scheduler)
        except (OSError, ValueError, TypeError) as exc:  # e.g. dask's connection time-out
            raise RedesignError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
    else:
        cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    try:
        # batches of points: one task per point spends more on scheduling and transfer
        # than on the ~0.05 s solves; short batches still balance the load
        size = max(1, min(DASK_BATCH_MAX, len(tasks) // (DASK_BATCHES_PER_WORKER * jobs)))
        batches = [tasks[i:i + size] for i in range(0, len(tasks), size)]
        futures = [client.submit(solve_points, batch, pure=False) for batch in batches]
        for future in as_completed(futures):
            yield from future.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _serial(tasks):
    for task in tasks:
        yield solve_point(*task)


def run_sweep(name, grid_specs, output, executor="local", scheduler=None, jobs=None,
              base_overrides=(), progress=None):
    """Run (or resume) a sweep; returns the list of all rows, in grid order.

    Parameters
    ----------
    name : str
        Named problem or path to a problem file.
    grid_specs : list of str
        ``PATH=START:STOP:COUNT``.
    output : str or Path
        ``.csv`` or ``.parquet`` file (resumed if it exists).
    executor : {"local", "dask", "serial"}
    jobs : int, optional
        Worker processes (default: all cores).
    progress : callable, optional
        ``progress(done, total, row)`` after each point.
    """
    from .problems import load_problem

    from .outputs import require_regular

    axes = parse_grid(grid_specs)
    _format(output)
    require_regular(output, "sweep output")
    require_regular(_journal(output), "sweep journal")
    load_problem(name, base_overrides)  # a bad problem or base override fails once, up front
    paths = [p for p, _ in axes]
    points = grid_points(axes)
    check_sweep_file(output, paths)
    earlier = read_rows(output) + _read_journal(output)
    for row in earlier:
        held = list(row)[:list(row).index("status")] if "status" in row else list(row)
        if set(held) != set(paths):
            raise RedesignError(f"-o {output}: holds a sweep over {', '.join(held)}, not "
                                f"{', '.join(paths)}; choose another output file")
    done = {point_key(row, paths): row for row in earlier}
    wanted = {point_key(p, paths) for p in points}
    todo = [p for p in points if point_key(p, paths) not in done]
    tasks = [(name, p, tuple(base_overrides)) for p in todo]
    jobs = jobs or os.cpu_count() or 1
    if executor == "local":
        stream = _local(tasks, jobs) if tasks and jobs > 1 else _serial(tasks)
    elif executor == "dask":
        stream = _dask(tasks, jobs, scheduler) if tasks else iter(())
    elif executor == "serial":
        stream = _serial(tasks)
    else:
        raise RedesignError(f"--executor {executor!r}: use local or dask")

    def ordered():
        """This grid's rows in grid order, then earlier rows of other grids (kept)."""
        keys = [point_key(p, paths) for p in points]
        return [done[k] for k in keys if k in done] + [r for k, r in done.items()
                                                       if k not in wanted]

    count, last_write = len(points) - len(todo), time.monotonic()
    if progress is not None:
        progress(count, len(points), None)
    with open(_journal(output), "a", encoding="utf-8") as journal:
        for row in stream:
            journal.write(json.dumps(row) + "\n")
            journal.flush()
            os.fsync(journal.fileno())
            done[point_key(row, paths)] = row
            count += 1
            if progress is not None:
                progress(count, len(points), row)
            if time.monotonic() - last_write > REWRITE_EVERY:
                write_rows(output, ordered(), paths)
                last_write = time.monotonic()
    rows = ordered()
    write_rows(output, rows, paths)
    if wanted <= set(done):
        _journal(output).unlink(missing_ok=True)
    return rows


def progress_bar(stream=None):
    """A ``progress(done, total, row)`` callback for :func:`run_sweep` (redesign.progress).

    Counts the points that did not reach a verified status in its label.
    """
    from .progress import progress

    state = {"bar": None, "done": 0, "failed": 0}

    def show(done, total, row):
        if state["bar"] is None:
            state["bar"] = progress(total - done, "sweep", stream)
            state["done"] = done
            return
        if row is not None and row.get("status") not in ("optimal", "feasible", "infeasible"):
            state["failed"] += 1
        state["bar"].step(f"{done}/{total} points, {state['failed']} not verified",
                          done - state["done"])
        state["done"] = done
        if done == total:
            state["bar"].close()

    return show
