"""Process set-up of the toolkit's work (redesign.parallel)."""

import os
import subprocess
import sys

#: Freed and reallocated 2 MiB arrays, as a grid's temporaries are.
_FAULTS = """
import resource, sys
import numpy as np
if sys.argv[1] == "tuned":
    from redesign.parallel import tune_allocator
    tune_allocator()
for _ in range(5):
    np.ones(1 << 18)
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(50):
    np.ones(1 << 18).sum()
print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
"""


def test_tuned_allocator_reuses_large_blocks_in_a_dask_like_worker():
    # A Dask nanny starts its workers with MALLOC_TRIM_THRESHOLD_ set, which pins
    # glibc's mmap threshold at 128 KiB: each 2 MiB array is then mapped and faulted
    # in page by page (512 pages of 4 KiB). Tuned, the heap keeps and reuses it.
    env = {**os.environ, "MALLOC_TRIM_THRESHOLD_": "65536"}
    faults = {mode: int(subprocess.run([sys.executable, "-c", _FAULTS, mode], env=env,
                                       capture_output=True, text=True, check=True).stdout)
              for mode in ("plain", "tuned")}
    assert faults["plain"] > 50 * 256  # the untuned worker maps every array afresh
    assert faults["tuned"] < 50 * 16   # at most a few pages per array once tuned


#: At exit, the handler registered first runs last: it reports what the collector
#: still tracks then (the permanent generation holds what gc.freeze moved there).
_EXIT = """
import atexit, gc, sys
atexit.register(lambda: print(gc.get_freeze_count(), flush=True))
import scipy.optimize  # about 5e4 tracked objects
if sys.argv[1] == "quick":
    from redesign.parallel import prepare_process
    prepare_process()
    prepare_process()  # once per process: one handler, not two
print(gc.get_freeze_count(), flush=True)
"""


def test_prepared_processes_freeze_the_heap_before_the_last_collection():
    # the collections at exit took 0.2-0.45 s a process with scipy, numba and CasADi
    # loaded (1.3 s to close a Dask LocalCluster); after prepare_process the objects
    # alive at exit are frozen first
    counts = {mode: subprocess.run([sys.executable, "-c", _EXIT, mode], capture_output=True,
                                   text=True, check=True).stdout.split()
              for mode in ("plain", "quick")}
    assert counts["plain"] == ["0", "0"]
    during, at_exit = map(int, counts["quick"])
    assert during == 0 and at_exit > 20_000
