"""A local process pool whose workers stop when asked and never outlive their parent.

Used by ``redesign verify`` (problems in parallel) and ``redesign sweep``
(grid points in parallel). Workers

* ignore SIGINT: Ctrl-C reaches the whole process group, and only the parent
  should answer it (one line, exit code 130);
* on Linux, receive SIGTERM when the parent dies, even by SIGKILL
  (``prctl(PR_SET_PDEATHSIG)``); elsewhere a watchdog thread ends a worker
  whose parent has gone;
* are terminated at once when the parent stops iterating (an interrupt, an
  error, or the end of the work), instead of finishing the queue first.
"""

import os
import signal
import sys
import threading
import time


def _die_with_parent(parent):
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            PR_SET_PDEATHSIG = 1
            if libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0) == 0:
                if os.getppid() != parent:  # the parent died before prctl took effect
                    os._exit(1)
                return
        except (OSError, AttributeError):
            pass

    def watch():
        while True:
            if os.getppid() != parent:
                os._exit(1)
            time.sleep(0.5)

    threading.Thread(target=watch, daemon=True).start()


#: Environment variable: BLAS/OpenMP threads for the toolkit's work (default 1).
THREADS_ENV = "REDESIGN_BLAS_THREADS"
_limits = []


def limit_blas_threads():
    """Limit BLAS and OpenMP to ``$REDESIGN_BLAS_THREADS`` threads (default 1), once per process.

    The toolkit's matrices are 2 x 2 to 20 x 20: a threaded BLAS spends far
    longer waking its threads than computing (on a loaded 2-core machine one
    5 x 5 ``expm`` took 1000 times longer with the default threads), and
    parallel work comes from processes instead (``verify``, ``sweep``).
    """
    if _limits:
        return
    threads = str(max(int(os.environ.get(THREADS_ENV, "1") or 1), 1))
    # Libraries loaded later (and child processes) read these when they start ...
    for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(name, threads)
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # a missing optional speed-up is no reason to fail
        return
    # ... and those already loaded are limited now: numpy's and scipy's own OpenBLAS
    # (scipy.linalg loads the latter, so it is imported first).
    import scipy.linalg  # noqa: F401

    _limits.append(threadpool_limits(limits=int(threads)))


#: glibc malloc: free memory kept before trimming the heap, padding added when it grows,
#: and the size from which a block is mapped on its own instead of taken from the heap.
TRIM_THRESHOLD, TOP_PAD, MMAP_THRESHOLD = 128 * 2 ** 20, 16 * 2 ** 20, 32 * 2 ** 20
_tuned = []


def tune_allocator():
    """Stop glibc's malloc from trimming and regrowing its heaps at every solve, once per process.

    A solve makes hundreds of thousands of small allocations (mpmath numbers,
    CasADi and numpy temporaries). In a thread other than the main one glibc's
    per-thread heap was shrunk and regrown so often that a p66-best-lag point
    took 67 ms instead of 51 ms in the main thread; ``mallopt`` with a 128 MiB
    trim threshold and a 16 MiB top pad, called before the thread starts, brings
    it to 54 ms.

    Fixing the trim threshold also fixes glibc's mmap threshold, which it
    otherwise raises as large blocks are freed: in a thread's heap, arrays above
    128 KiB (a 20 001-point grid's temporaries) were then mapped, zero-filled
    page by page and unmapped again. A Dask worker starts that way
    (``MALLOC_TRIM_THRESHOLD_`` is set by its nanny): with every P66 point
    building its NLP, a point in its executor thread took 76 ms, and 54 ms with
    the mmap threshold at 32 MiB (49 ms in a pool process), so it is set too.
    Elsewhere than glibc, nothing is done.
    """
    if _tuned:
        return
    _tuned.append(True)
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6")
        M_TRIM_THRESHOLD, M_TOP_PAD, M_MMAP_THRESHOLD = -1, -2, -3
        libc.mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD)
        libc.mallopt(M_TOP_PAD, TOP_PAD)
        libc.mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD)
    except (OSError, AttributeError):  # not glibc: its own allocator, left alone
        pass


_quick_exit = []


def quick_exit():
    """Let the interpreter's last garbage collection at exit skip what is alive then, once
    per process.

    At exit CPython tears down its modules and collects what that frees; with
    scipy, numba and CasADi loaded (about 1.4e5 tracked objects after a P66
    solve) a process took 0.2 to 0.45 s to end after its work was done. A Dask
    LocalCluster waits for its workers to end, so closing it took about 1.3 s.
    ``gc.freeze()`` in an exit handler moves the survivors out of the
    collector's view first. The price: objects that only the teardown of
    modules makes unreachable are not finalized (CPython does not promise that
    at exit anyway). The toolkit closes its files itself (outputs are written
    whole and then renamed), and the interpreter flushes the standard streams.
    """
    if _quick_exit:
        return
    import atexit
    import gc

    _quick_exit.append(True)
    atexit.register(gc.freeze)


def prepare_process():
    """The per-process set-up of the toolkit's work: one BLAS thread, a calm allocator,
    a quick exit."""
    limit_blas_threads()
    tune_allocator()
    quick_exit()


#: Environment variable: worker processes one solve may use for its independent parts
#: (:func:`solve_jobs`); ``redesign solve NAME --jobs N`` sets it, pool workers set 1.
JOBS_ENV = "REDESIGN_JOBS"
#: A solve is split only into at least this many parts (a pool's start costs ~0.1 s).
MIN_PARTS = 8


def solve_jobs(parts):
    """Worker processes one solve may start for ``parts`` independent parts of it.

    ``$REDESIGN_JOBS`` (default: every core), at most one per part; 1 below
    :data:`MIN_PARTS` parts, inside a pool's worker (its pool already uses the
    cores: ``solve --all``, ``verify``, ``sweep``) and outside the main thread
    (a fork there copies the locks other threads hold: Dask tasks, the sweep
    engine's batch threads).
    """
    if parts < MIN_PARTS or threading.current_thread() is not threading.main_thread():
        return 1
    try:
        jobs = int(os.environ.get(JOBS_ENV) or os.cpu_count() or 1)
    except ValueError:
        jobs = 1
    return max(1, min(jobs, parts))


def _worker_init(parent, initializer):
    os.environ[JOBS_ENV] = "1"  # a solve in a worker does not start a pool of its own
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _die_with_parent(parent)
    prepare_process()
    if initializer is not None:
        initializer()


def pool_map(func, tasks, jobs, ordered=True, initializer=None, start_method=None):
    """Yield ``func(*task)`` for every task, computed in ``jobs`` worker processes.

    Parameters
    ----------
    func : callable
        A module-level (picklable) function.
    tasks : sequence of tuple
        Arguments of each call.
    jobs : int
        Worker processes (at most one per task).
    ordered : bool
        Yield in task order (else as results arrive).
    initializer : callable, optional
        Run once in each worker after the signal set-up.
    start_method : {"fork", "spawn", "forkserver"}, optional
        How workers start (default: the platform's). Callers running
        outside the main thread need ``"forkserver"`` or ``"spawn"``: a
        fork copies locks that other threads hold.

    Raises
    ------
    SolverError
        A worker process died (killed, or out of memory).

    Notes
    -----
    The generator terminates the workers in its ``finally``: closing it
    early, or an exception in the consumer (KeyboardInterrupt included),
    stops every worker within moments instead of after the queue.
    """
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    from .errors import SolverError

    tasks = list(tasks)
    if not tasks:
        return
    jobs = max(1, min(int(jobs), len(tasks)))
    import multiprocessing

    context = multiprocessing.get_context(start_method) if start_method else None
    pool = ProcessPoolExecutor(max_workers=jobs, mp_context=context, initializer=_worker_init,
                               initargs=(os.getpid(), initializer))
    try:
        futures = [pool.submit(func, *task) for task in tasks]
        try:
            yield from (f.result() for f in (futures if ordered else as_completed(futures)))
        except BrokenProcessPool:
            raise SolverError("a worker process died (killed, or out of memory)") from None
    finally:
        _stop(pool)


def _stop(pool):
    """Cancel what has not started and end the workers now (not after the queue).

    The pool's feeder and manager threads may still write to the workers' pipes
    as they close; an ``OSError`` there (``EBADF``, ``EPIPE``) is the shutdown itself,
    not a fault to print, so the pool's queue and the threads stay quiet about it
    (one Ctrl-C in 26 printed a traceback from ``multiprocessing/connection.py``).
    """
    _quiet_shutdown(pool)
    processes = list(getattr(pool, "_processes", {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.terminate()
    for process in processes:
        process.join(timeout=5)


def _quiet_shutdown(pool):
    """Silence the OSErrors of a closing pool's feeder thread and manager thread."""
    import threading

    queue = getattr(pool, "_call_queue", None)
    if queue is not None and hasattr(queue, "_on_queue_feeder_error"):
        report = queue._on_queue_feeder_error

        def feeder_error(exc, obj):
            if not isinstance(exc, OSError):
                report(exc, obj)
        queue._on_queue_feeder_error = feeder_error
    manager = getattr(pool, "_executor_manager_thread", None)
    if manager is not None and not getattr(threading.excepthook, "_redesign_quiet", False):
        hook = threading.excepthook

        def thread_error(args):
            if not (issubclass(args.exc_type, OSError) and args.thread is not None
                    and args.thread.name.startswith(("ExecutorManagerThread",
                                                     "QueueFeederThread"))):
                hook(args)
        thread_error._redesign_quiet = True
        threading.excepthook = thread_error
