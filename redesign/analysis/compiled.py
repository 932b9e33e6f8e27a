"""The numba compilation options of the project's compiled kernels.

Kernels are compiled for the signatures they are called with, without the GIL
and with IEEE division (``error_model="numpy"``: x / 0 is inf or nan, as in
numpy), and cached on disk next to their module, else in numba's user cache
directory (or ``$NUMBA_CACHE_DIR``). An installation compiles them once; where
no cache directory can be written, every process compiles them. Importing
numba costs about 0.3 to 0.5 s per process, so modules that use this are
imported only where a kernel is called.
"""

import numba


def compiled(signature=None, **extra):
    """``numba.njit`` with the kernels' options (no GIL held, IEEE division) and ``extra``
    ones, cached on disk where numba finds a writable cache directory, else compiled in
    each process."""
    def decorate(func):
        options = {"nogil": True, "error_model": "numpy", **extra}
        try:
            return numba.njit(signature, cache=True, **options)(func)
        except RuntimeError:  # "cannot cache function ...: no locator available"
            return numba.njit(signature, **options)(func)
    return decorate
