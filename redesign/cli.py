"""Command-line interface (commands and exit codes: README.md, docs/problem-files.md).

Exit codes
----------
0  success
1  a solve did not reach ``optimal``, a reference did not match, or a sweep
   point did not reach a verified status
2  bad input: unknown problem, malformed file, bad ``--set``, invalid value
3  internal error (a bug: please report it with ``--debug`` output)
130 interrupted (Ctrl-C or SIGTERM): one line; finished sweep rows are kept
"""

import argparse
import functools
import json
import os
import signal
import sys
import time
from pathlib import Path

from .errors import OutputPathError, RedesignError, SolverError
from .export import format_value as _format_value

EXIT_OK, EXIT_MISMATCH, EXIT_INPUT, EXIT_INTERNAL, EXIT_INTERRUPTED = 0, 1, 2, 3, 130


def _solve(name, overrides=()):
    from .problems import load_problem
    from .problems.registry import solve_problem

    problem = load_problem(name, overrides)
    return problem, solve_problem(problem)


def _verified(result):
    from .problems.registry import verified_statuses

    return result.status in verified_statuses(result.kind)


def _print_table(columns, rows, out=None):
    out = out or sys.stdout
    text = [[_format_value(v) for v in row] for row in rows]
    widths = [max(len(str(c)), *(len(r[i]) for r in text)) if text else len(str(c))
              for i, c in enumerate(columns)]
    out.write("  ".join(str(c).ljust(w) for c, w in zip(columns, widths)).rstrip() + "\n")
    out.write("  ".join("-" * w for w in widths) + "\n")
    for row in text:
        out.write("  ".join(v.ljust(w) for v, w in zip(row, widths)).rstrip() + "\n")


def _print_result(result):
    r = result.to_dict()
    print(f"{r['problem']}: {r['status']}" + (f" ({r['message']})" if r["message"] else ""))
    if r["objective"]:
        print(f"  objective {r['objective']['name']} = {_format_value(r['objective']['value'])}")
    for name, value in r["gains"].items():
        print(f"  {name} = {_format_value(value)}")
    if r["closed_loop"] and r["closed_loop"].get("active_roots"):
        for g in r["closed_loop"]["active_roots"]:
            print(f"  active: {g['kind']} (multiplicity {g['multiplicity']}), "
                  f"z = {g['root'][0]:.6g}{g['root'][1]:+.6g}j")
    for key, value in (r["certificate"] or {}).items():
        if value not in (None, [], {}) and key != "active_roots":  # roots are printed above
            print(f"  certificate {key} = {one_line(_format_value(value), 300)}")
    for check in r["verification"]:
        mark = "ok  " if check["passed"] else "FAIL"
        print(f"  [{mark}] {check['name']}: {check.get('detail', '')}")
    for name, tab in r["tables"].items():
        print(f"\n  table {name}:")
        _print_table(tab["columns"], tab["rows"])


def cmd_list(args):
    import tomllib

    from .problems import problem_names, problem_path
    from .problems.loader import read_toml

    rows = []
    for name in problem_names():
        try:
            data = read_toml(problem_path(name).read_text("utf-8"))
            rows.append([name, str(data.get("kind", "?")), str(data.get("title", ""))])
        except (tomllib.TOMLDecodeError, UnicodeDecodeError):
            rows.append([name, "?", "(not valid TOML)"])
    if args.json:
        print(json.dumps([dict(zip(["name", "kind", "title"], r)) for r in rows], indent=2))
    else:
        _print_table(["name", "kind", "title"], rows)
    return EXIT_OK


def cmd_show(args):
    import tomli_w

    from .problems import load_problem

    problem = load_problem(args.name, args.set)
    print(f"# {problem.name} [{problem.kind}] from {problem.display_path}"
          + (f", with {' '.join('--set ' + o for o in problem.overrides)}"
             if problem.overrides else ""))
    print(f"# validated: {len(problem.references)} reference value(s); save this as "
          f"{problem.name}.toml to edit it")
    sys.stdout.write(tomli_w.dumps(problem.source, multiline_strings=True))
    return EXIT_OK


def _positive_int(text):
    """argparse type of ``--jobs``: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1; got {text!r}")
    return value


def _output_dir(out_dir):
    """``--out DIR``: created if missing (its parent must exist, as for any output file); an
    existing non-directory is bad input."""
    path = Path(out_dir)
    if path.exists() and not path.is_dir():
        raise OutputPathError(f"--out {out_dir}: exists and is not a directory")
    if not path.parent.is_dir():
        raise OutputPathError(f"--out {out_dir}: directory {path.parent} does not exist")
    try:
        path.mkdir(exist_ok=True)
    except OSError as exc:
        raise OutputPathError(f"--out {out_dir}: {exc.strerror}") from None
    return path


def _write_outputs(result, out_dir):
    from .export import render
    from .outputs import write_text

    data = result.to_dict()
    for fmt in ("json", "toml"):
        write_text(Path(out_dir) / f"{result.problem}.{fmt}", render(data, fmt))
    return data


def _solve_task(name, overrides=(), with_references=False):
    """Solve ``name``: (name, result, its references' checks or None, seconds), picklable."""
    t0 = time.perf_counter()
    problem, result = _solve(name, overrides)
    refs = _references(problem, result) if with_references else None
    return name, result, refs, time.perf_counter() - t0


def _solved_stream(names, args, bar):
    """(name, (result, refs, seconds)) in the order of ``names``; several problems are
    solved in ``--jobs`` worker processes (default: all cores), one alone here."""
    if len(names) == 1:  # one long solve: its stages are the progress
        from .parallel import JOBS_ENV
        from .progress import stages

        if args.jobs:  # the processes the solve may use for its parts (a schedule's rows)
            os.environ[JOBS_ENV] = str(max(1, args.jobs))

        with stages(names[0]):
            name, *out = _solve_task(names[0], args.set, args.all)
        bar.step(f"{name}: {out[0].status}")
        yield name, out
        return
    jobs = min(args.jobs or os.cpu_count() or 1, len(names))
    from .problems.registry import longest_first

    tasks = [(name, tuple(args.set or ()), args.all) for name in longest_first(names)]
    if jobs > 1:
        from .parallel import pool_map

        stream = pool_map(_solve_task, tasks, jobs, ordered=False)
    else:
        stream = (_solve_task(*task) for task in tasks)
    done = {}
    for name, *out in stream:
        done[name] = out
        bar.step(f"{name}: {out[0].status}")
    for name in names:  # the summary and gains.csv in the order asked
        yield name, done[name]


def cmd_solve(args):
    from .problems import problem_names

    names = problem_names() if args.all else args.names
    if not names:
        raise RedesignError("name a problem, or use --all")
    if args.all and args.set:
        raise RedesignError("--set applies to one problem, not to --all")
    summary, code, csv_parts = [], EXIT_OK, []
    if args.out:
        _output_dir(args.out)
    from .progress import progress

    bar = progress(len(names), "solve")
    for name, (result, refs, elapsed) in _solved_stream(names, args, bar):
        if not _verified(result):
            code = EXIT_MISMATCH
        if refs is not None and not all(r["passed"] for r in refs):
            code = EXIT_MISMATCH
        if args.out:
            from .export import render

            data = _write_outputs(result, args.out)
            csv_parts.append(render(data, "csv"))
        if args.json:
            print(json.dumps(result.to_dict(), indent=2))
        elif not args.all:
            _print_result(result)
        objective = result.objective["value"] if result.objective else None
        gains = ", ".join(f"{k}={_format_value(v)}" for k, v in list(result.gains.items())[:3])
        if len(result.gains) > 3:
            gains += f", ... ({len(result.gains)} gains)"
        if result.cases:
            gains += (", " if gains else "") + f"{len(result.cases)} cases (in the exports)"
        passed = f"{sum(r['passed'] for r in refs)}/{len(refs)}" if refs is not None else "-"
        summary.append([name, result.status, objective, passed, f"{elapsed:.1f}", gains])
    bar.close()
    if args.out and csv_parts:
        from .outputs import write_text

        header = csv_parts[0].splitlines()[0]
        body = [line for part in csv_parts for line in part.splitlines()[1:]]
        write_text(Path(args.out) / "gains.csv", "\n".join([header, *body]) + "\n")
    if args.all and not args.json:
        _print_table(["problem", "status", "objective", "references", "time_s",
                      "recommended gains"], summary)
        if args.out:
            print(f"\nwrote {len(names)} results (JSON, TOML) and gains.csv to {args.out}/")
    return code


def _references(problem, result):
    from .verify import check_references

    return check_references(problem, result)


def _verify_one(name, overrides=()):
    """Solve ``name`` and check its references (one task of ``verify``; picklable result)."""
    problem, result = _solve(name, overrides)
    refs = _references(problem, result)
    ok = _verified(result) and all(r["passed"] for r in refs)
    return {"problem": name, "status": result.status, "passed": ok, "references": refs}


def cmd_verify(args):
    from .problems import problem_names

    names = problem_names() if args.all or not args.names else args.names
    if args.set and len(names) != 1:
        raise RedesignError("--set applies to one problem: name it")
    jobs = min(args.jobs or os.cpu_count() or 1, len(names))
    from .progress import progress

    bar, report = progress(len(names), "verify"), []
    if jobs > 1:
        from .parallel import pool_map
        from .problems.registry import longest_first

        tasks = [(name, tuple(args.set)) for name in longest_first(names)]
        stream = pool_map(_verify_one, tasks, jobs, ordered=False)
    else:
        stream = (_verify_one(name, tuple(args.set)) for name in names)
    for entry in stream:
        report.append(entry)
        bar.step(f"{entry['problem']}: {'ok' if entry['passed'] else 'MISMATCH'}")
    bar.close()
    order = {name: i for i, name in enumerate(names)}
    report.sort(key=lambda entry: order[entry["problem"]])
    code = EXIT_OK if all(entry["passed"] for entry in report) else EXIT_MISMATCH
    if args.json:
        print(json.dumps(report, indent=2, default=str))
        return code
    for entry in report:
        refs = entry["references"]
        print(f"{entry['problem']}: status {entry['status']}, "
              f"{sum(r['passed'] for r in refs)}/{len(refs)} references match")
        for r in refs:
            if not r["passed"]:
                print(f"  MISMATCH {r['quantity']} {r.get('row', '')}: expected "
                      f"{r['expected']} +/- {r['tol']}, got {r['ours']}  ({r['source']})")
    return code


def cmd_export(args):
    from .export import render
    from .outputs import output_target, write_text

    if args.output is not None:
        output_target(args.output)  # a bad path (also an empty one) fails before the solve
    _, result = _solve(args.name, args.set)
    text = render(result.to_dict(), args.format)
    if args.output is not None and args.output != "-":
        write_text(args.output, text)
        print(f"wrote {args.output} ({result.status})")
    else:
        sys.stdout.write(text)
    return EXIT_OK if _verified(result) else EXIT_MISMATCH


def cmd_plot(args):
    from .outputs import output_target
    from .plots import figure_format, plot_problem

    figure_format(args.output)
    output_target(args.output)
    problem, result = _solve(args.name, args.set)
    plot_problem(problem, result, args.output)
    print(f"wrote {args.output}")
    return EXIT_OK if _verified(result) else EXIT_MISMATCH


def cmd_sweep(args):
    from .problems import load_problem
    from .problems.registry import verified_statuses
    from .sweep import progress_bar, run_sweep

    kind = load_problem(args.name, args.set).kind
    rows = run_sweep(args.name, args.grid, args.output, args.executor, args.scheduler,
                     args.jobs, args.set, progress_bar())
    counts = {}
    for row in rows:
        counts[row["status"]] = counts.get(row["status"], 0) + 1
    print(f"{args.name}: {len(rows)} rows in {args.output} ("
          + ", ".join(f"{n} {status}" for status, n in sorted(counts.items())) + ")")
    ok = all(row["status"] in verified_statuses(kind) for row in rows)
    return EXIT_OK if ok else EXIT_MISMATCH


def cmd_report(args):
    from .outputs import output_target
    from .report import write_report

    output_target(args.output)
    ok = write_report(args.output)
    print(f"wrote {args.output}")
    return EXIT_OK if ok else EXIT_MISMATCH


@functools.lru_cache(maxsize=1)
def build_parser():
    """The command-line parser, built once per process (``main`` runs many times in one
    process under the API and the tests; a parse does not change the parser)."""
    parser = argparse.ArgumentParser(
        prog="redesign", description="Optimisation-based controller redesign with verified optima.")
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    parser.add_argument("--verbose", action="store_true",
                        help="let the solvers print their warnings (CasADi, IPOPT)")
    parser.add_argument("--quiet", action="store_true",
                        help="no progress display (it goes to stderr: a bar on a terminal, "
                             "lines in a log)")
    sub = parser.add_subparsers(dest="command", required=True)

    def with_set(p):
        p.add_argument("--set", action="append", default=[], metavar="PATH=VALUE",
                       help="override a problem field, e.g. model.tau_e=0.15 (TOML value)")

    p = sub.add_parser("list", help="list the named problems")
    p.add_argument("--json", action="store_true", help="print name, kind and title as JSON")
    p.set_defaults(func=cmd_list)

    p = sub.add_parser("show", help="show a problem after validation")
    p.add_argument("name")
    with_set(p)
    p.set_defaults(func=cmd_show)

    p = sub.add_parser("solve", help="solve and verify problems")
    p.add_argument("names", nargs="*", metavar="NAME")
    p.add_argument("--all", action="store_true", help="every named problem, with a summary")
    p.add_argument("--out", metavar="DIR", help="also write NAME.json, NAME.toml, gains.csv")
    p.add_argument("--json", action="store_true", help="print the Result JSON")
    p.add_argument("--jobs", type=_positive_int, metavar="N",
                   help="worker processes for several problems, or for the independent "
                        "parts of one (a schedule's rows; default: all cores)")
    with_set(p)
    p.set_defaults(func=cmd_solve)

    p = sub.add_parser("verify", help="solve and check every [[reference]]")
    p.add_argument("names", nargs="*", metavar="NAME")
    p.add_argument("--all", action="store_true", help="every named problem (the default)")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    with_set(p)
    p.add_argument("--jobs", type=_positive_int, metavar="N",
                   help="problems solved in parallel (default: all cores)")
    p.set_defaults(func=cmd_verify)

    p = sub.add_parser("export", help="export a result (recommended gains with provenance)")
    p.add_argument("name")
    p.add_argument("--format", choices=["json", "toml", "csv"], default="json")
    p.add_argument("-o", "--output", metavar="FILE")
    with_set(p)
    p.set_defaults(func=cmd_export)

    p = sub.add_parser("plot", help="plot a result (PNG, SVG or PDF, by the file's suffix)")
    p.add_argument("name")
    p.add_argument("-o", "--output", required=True, metavar="FILE.png|.svg|.pdf",
                   help="the figure file; .svg and .pdf are vector graphics")
    with_set(p)
    p.set_defaults(func=cmd_plot)

    p = sub.add_parser("sweep", help="solve a problem over a grid of overrides (resumable)")
    p.add_argument("name")
    p.add_argument("--grid", action="append", required=True, metavar="PATH=START:STOP:COUNT",
                   help="grid axis (linspace, both ends included); repeat for a product grid")
    p.add_argument("--executor", choices=["local", "dask"], default="local",
                   help="local: a process per core; dask: a dask.distributed cluster")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="dask scheduler address (default: start a LocalCluster here)")
    p.add_argument("--jobs", type=_positive_int, metavar="N",
                   help="worker processes (default: all cores)")
    p.add_argument("-o", "--output", required=True, metavar="FILE.csv|FILE.parquet")
    with_set(p)
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("report", help="write the reproduction report (Markdown)")
    p.add_argument("-o", "--output", required=True, metavar="FILE|-",
                   help="where to write it, e.g. docs/reproduction.md, or - for stdout")
    p.set_defaults(func=cmd_report)
    return parser


#: Longest error line printed; longer messages keep their start and end.
MESSAGE_LIMIT = 400


def one_line(text, limit=MESSAGE_LIMIT):
    """``text`` as one printable line: control characters escaped, the middle elided."""
    text = "".join(c if c.isprintable() else repr(c)[1:-1] for c in str(text))
    if len(text) > limit:
        keep = (limit - 5) // 2
        text = f"{text[:keep]} ... {text[-keep:]}"
    return text


def _fail(message, code):
    print(f"redesign: {one_line(message)}", file=sys.stderr)
    return code


def main(argv=None):
    """Run the CLI; returns the exit code (see the module notes)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: usage errors are bad input
        return EXIT_INPUT if exc.code else EXIT_OK
    from .design.nlp import VERBOSE_ENV
    from .progress import QUIET_ENV

    # read by the progress display and the solver set-up, also in worker processes;
    # restored afterwards (main may run many times in one process: the API, the tests)
    saved = {name: os.environ.get(name) for name in (QUIET_ENV, VERBOSE_ENV)}
    if args.quiet:
        os.environ[QUIET_ENV] = "1"
    if args.verbose:
        os.environ[VERBOSE_ENV] = "1"
    previous = _terminate_as_interrupt()
    try:
        if args.func not in (cmd_list,):
            from .parallel import prepare_process

            prepare_process()
        return args.func(args)
    except KeyboardInterrupt:
        return _fail("interrupted", EXIT_INTERRUPTED)
    except BrokenPipeError:  # e.g. `redesign list | head`: the reader left, nothing to say
        try:  # point stdout at /dev/null so that the final flush cannot fail again
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return EXIT_OK
    except Exception as exc:
        if args.debug:  # the traceback, then the same exit code as without --debug
            import traceback

            traceback.print_exc()
        if isinstance(exc, SolverError):
            return _fail(f"error: {exc}", EXIT_MISMATCH)
        if isinstance(exc, RedesignError):
            return _fail(f"error: {exc}", EXIT_INPUT)
        if isinstance(exc, MemoryError):
            return _fail("error: out of memory (see the limits in docs/problem-files.md)",
                         EXIT_MISMATCH)
        if isinstance(exc, OSError):
            where = f"{exc.filename}: " if exc.filename else ""
            return _fail(f"error: {where}{exc.strerror or exc}", EXIT_INPUT)
        return _fail(f"internal error: {type(exc).__name__}: {exc} (rerun with --debug)",
                     EXIT_INTERNAL)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def _terminate_as_interrupt():
    """SIGTERM raises KeyboardInterrupt, so that a killed run cleans up as after Ctrl-C.

    Returns the previous handler (None when not in the main thread).
    """
    import threading

    if threading.current_thread() is not threading.main_thread():
        return None

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    return signal.signal(signal.SIGTERM, interrupt)
