"""Progress of long commands on stderr: a tqdm bar in a terminal, dated lines in a log.

Every command that can take more than a few seconds (``solve --all``,
``verify``, ``report``, ``sweep``) reports through :func:`progress`. On a
terminal it is a tqdm bar (rate and remaining time once there is a rate);
when stderr is a pipe or a file it is a flushed line per step, at most one a
second (the first and the last always), so a log shows the work as it happens
and a long sweep stays a short log; with ``--quiet`` (``REDESIGN_QUIET``) it
is silent.
"""

import contextlib
import contextvars
import os
import sys
import time

#: Environment variable set by ``redesign --quiet``.
QUIET_ENV = "REDESIGN_QUIET"


class _Lines:
    """Line-based progress for logs: ``redesign: desc [i/n] label (elapsed)``.

    The first and the last step always print; in between at most one line per
    :data:`LINE_EVERY` seconds, so a sweep of 1e5 points stays a short log.
    """

    LINE_EVERY = 1.0

    def __init__(self, total, desc, stream):
        self.total, self.desc, self.stream = total, desc, stream
        self.done, self.t0, self.last = 0, time.monotonic(), None

    def step(self, label="", advance=1):
        self.done += advance
        now = time.monotonic()
        if (self.last is not None and self.done < self.total
                and now - self.last < self.LINE_EVERY):
            return
        self.last = now
        elapsed = now - self.t0
        self.stream.write(f"redesign: {self.desc} [{self.done}/{self.total}] {label} "
                          f"({elapsed:.1f} s)\n")
        self.stream.flush()

    def close(self):
        pass


class _Bar:
    """A tqdm bar; no ETA before the first step gives a rate."""

    def __init__(self, total, desc, stream):
        from tqdm import tqdm

        self.bar = tqdm(total=total, desc=desc, file=stream, leave=False, dynamic_ncols=True,
                        bar_format="{desc} {bar} {n_fmt}/{total_fmt} [{elapsed}<{remaining}] "
                                   "{postfix}")

    def step(self, label="", advance=1):
        self.bar.set_postfix_str(str(label)[:40], refresh=False)
        self.bar.update(advance)

    def close(self):
        self.bar.close()


class _Silent:
    def step(self, label="", advance=1):
        pass

    def close(self):
        pass


def progress(total, desc, stream=None):
    """A progress reporter with ``step(label)`` and ``close()`` (see the module notes)."""
    stream = stream or sys.stderr
    if os.environ.get(QUIET_ENV) or total <= 1:  # one item: its own output is the progress
        return _Silent()
    try:
        interactive = stream.isatty()
    except (AttributeError, ValueError):
        interactive = False
    if interactive:
        try:
            return _Bar(total, desc, stream)
        except ImportError:  # tqdm missing: lines are still progress
            pass
    return _Lines(total, desc, stream)


# ---- progress inside one long solve ---------------------------------------------------------

_STAGES = contextvars.ContextVar("redesign_stages", default=None)


class _Stages:
    """The stages of one solve: one progress display per named stage (``group``)."""

    def __init__(self, desc, stream):
        self.desc, self.stream = desc, stream
        self.group, self.total, self.bar = None, None, None
        self.mark = time.monotonic()   # end of the previous step: a new group's start

    def update(self, group, label, total):
        if group != self.group or total != self.total:
            self.close()
            self.group, self.total = group, total
            self.bar = progress(total, f"{self.desc}: {group}", self.stream)
            if isinstance(self.bar, _Lines):
                self.bar.t0 = self.mark
        self.bar.step(label)
        self.mark = time.monotonic()

    def close(self):
        if self.bar is not None:
            self.bar.close()
        self.bar = None


@contextlib.contextmanager
def stages(desc, stream=None):
    """Let the kinds report their stages (:func:`stage`) while a solve runs.

    The CLI wraps the solve of one problem in it; elsewhere (the API, pool
    workers) :func:`stage` is a no-op.
    """
    reporter = _Stages(desc, stream or sys.stderr)
    token = _STAGES.set(reporter)
    try:
        yield reporter
    finally:
        reporter.close()
        _STAGES.reset(token)


def stage(group, label, total):
    """One step of a solve's stage ``group`` of ``total`` steps (e.g. a table row).

    Parameters
    ----------
    group : str
        The stage, e.g. ``"schedule"``; a new group (or total) starts a new display.
    label : str
        What this step was, e.g. ``"law A, T = 0.1"``.
    total : int
        Steps in the group.
    """
    reporter = _STAGES.get()
    if reporter is not None:
        reporter.update(group, label, total)
