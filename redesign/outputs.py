"""Write output files without ever damaging what is at the path.

Every file the toolkit writes (exports, figures, sweep tables, the
reproduction report) goes through :func:`open_output`, which decides by what
the path is:

* ``-``: standard output, written directly;
* a regular file, or nothing yet: a temporary file in the target's own
  directory, flushed and ``fsync``-ed, then renamed onto the target; the
  new file gets the mode of the file it replaces, or ``0666 & ~umask``;
  an interrupted write leaves the old file or none, never half a file;
* a symbolic link: followed, and its target is written as above (the link stays);
* a character or block device or a FIFO (``/dev/null``, a named pipe): opened
  and written directly, never renamed over;
* a directory, a socket, a missing parent directory or a place this user
  cannot write: :class:`~redesign.errors.OutputPathError` (exit code 2),
  before anything is written.
"""

from contextlib import contextmanager
import os
from pathlib import Path
import stat
import sys
import tempfile

from .errors import OutputPathError


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


def output_target(path):
    """How :func:`open_output` would write ``path``, checked up front.

    Parameters
    ----------
    path : str or os.PathLike
        Output path, or ``"-"`` for standard output.

    Returns
    -------
    kind : {"stdout", "stream", "file"}
    target : str or None
        The path actually written (symbolic links resolved).
    mode : int or None
        Permission bits of a new regular file.

    Raises
    ------
    OutputPathError
        A directory, socket, missing parent or unwritable place.
    """
    text = os.fspath(path)
    if text == "-":
        return "stdout", None, None
    if not text:
        raise OutputPathError("empty output path")
    target = os.path.realpath(text)
    try:
        st = os.stat(target)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise OutputPathError(f"{text}: {exc.strerror}") from None
    if st is not None:
        if stat.S_ISDIR(st.st_mode):
            raise OutputPathError(f"{text}: is a directory; give a file name")
        if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode) or stat.S_ISFIFO(st.st_mode):
            if not os.access(target, os.W_OK):
                raise OutputPathError(f"{text}: not writable")
            return "stream", target, None
        if not stat.S_ISREG(st.st_mode):
            raise OutputPathError(f"{text}: not a regular file, device or pipe")
    parent = os.path.dirname(target) or "."
    if not os.path.isdir(parent):
        raise OutputPathError(f"{text}: directory {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputPathError(f"{text}: directory {parent} is not writable")
    if st is not None and not os.access(target, os.W_OK):
        raise OutputPathError(f"{text}: not writable")
    mode = stat.S_IMODE(st.st_mode) if st is not None else 0o666 & ~_umask()
    return "file", target, mode


@contextmanager
def open_output(path, binary=False):
    """Open ``path`` for writing as described in the module notes; yield the handle.

    Parameters
    ----------
    path : str or os.PathLike
        Output path, or ``"-"`` for standard output.
    binary : bool
        Yield a binary handle (figures, parquet) instead of a UTF-8 text one.

    Raises
    ------
    OutputPathError
        A path that cannot be written, or a write that failed (e.g. a full device).
    """
    kind, target, mode = output_target(path)
    text_mode = {"encoding": "utf-8", "newline": ""}
    try:
        if kind == "stdout":
            handle = sys.stdout.buffer if binary else sys.stdout
            yield handle
            handle.flush()
        elif kind == "stream":
            with os.fdopen(_open_stream(path, target), "wb" if binary else "w",
                           **({} if binary else text_mode)) as handle:
                yield handle
        else:
            folder, name = os.path.split(target)
            fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=".part", dir=folder)
            try:
                os.fchmod(fd, mode)
                with os.fdopen(fd, "wb") if binary else os.fdopen(fd, "w", **text_mode) as handle:
                    yield handle
                    handle.flush()
                    os.fsync(handle.fileno())
                os.replace(tmp, target)
                _fsync_directory(folder)
            finally:
                Path(tmp).unlink(missing_ok=True)
    except OSError as exc:
        raise OutputPathError(f"{os.fspath(path)}: {exc.strerror or exc}") from None


#: How long a named pipe may go without a reader before the write is refused, s.
PIPE_READER_WAIT = 2.0


def _open_stream(path, target):
    """A write descriptor of a device or named pipe. A pipe is opened without blocking,
    retried for :data:`PIPE_READER_WAIT` seconds (a reader starting at the same moment),
    so that one with no reader is an error instead of a wait for ever; the descriptor is
    then made blocking again for the writes."""
    import errno
    import fcntl
    import time

    deadline = time.monotonic() + PIPE_READER_WAIT
    while True:
        try:
            fd = os.open(target, os.O_WRONLY | os.O_NONBLOCK)
            break
        except OSError as exc:
            if exc.errno != errno.ENXIO:
                raise
            if time.monotonic() > deadline:
                raise OutputPathError(f"{os.fspath(path)}: a named pipe with no reader "
                                      f"(waited {PIPE_READER_WAIT:g} s); start the reader "
                                      "first") from None
            time.sleep(0.01)
    fcntl.fcntl(fd, fcntl.F_SETFL, fcntl.fcntl(fd, fcntl.F_GETFL) & ~os.O_NONBLOCK)
    return fd


def _fsync_directory(folder):
    """Make a rename durable (best effort: not every file system allows it)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_text(path, text):
    """Write ``text`` to ``path`` through :func:`open_output`."""
    with open_output(path) as handle:
        handle.write(text)


def require_regular(path, what="output"):
    """Raise unless ``path`` is (or would be created as) a regular file.

    Resumable outputs (sweeps read back what they wrote) cannot be devices,
    pipes or standard output.
    """
    kind, target, _ = output_target(path)
    if kind != "file":
        raise OutputPathError(f"{os.fspath(path)}: the {what} must be a regular file "
                              "(it is read back to resume)")
    return target
