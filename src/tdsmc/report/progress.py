"""Progress of a long command on stderr: a rich bar on a terminal, one line per stage in a pipe
or a log, nothing when disabled; and whether numba's cache holds compiled kernels (a cold
start compiles them, which the progress says)."""

from __future__ import annotations

import sys
import time
from pathlib import Path


class _NullProgress:
    def add_task(self, *a, **k):
        return 0

    def advance(self, *a, **k):
        pass

    def update(self, *a, **k):
        pass

    def __enter__(self):
        return self

    def __exit__(self, *a):
        return False


class _PlainProgress:
    """Progress for a pipe or a log: one line per stage on stderr (``tdsmc: <stage> k/n``)."""

    def __init__(self, stream=None) -> None:
        self._stream = stream
        self._tasks: dict[int, list] = {}  # id -> [description, total, completed]
        self._last = None
        self._t0 = time.perf_counter()

    def add_task(self, description, total=None, **k):
        tid = len(self._tasks)
        self._tasks[tid] = [description, total, 0]
        self._emit(tid)
        return tid

    def advance(self, task, advance=1):
        self._tasks[task][2] += advance
        self._emit(task)

    def update(self, task, description=None, completed=None, advance=None, **k):
        t = self._tasks[task]
        if description is not None:
            t[0] = description
        if completed is not None:
            t[2] = completed
        if advance is not None:
            t[2] += advance
        self._emit(task)

    def _emit(self, task):
        desc, total, done = self._tasks[task]
        count = f" {done:g}/{total:g}" if total is not None and total > 1 else ""
        line = f"tdsmc: {desc}{count}"
        if line == self._last:
            return
        self._last = line
        stream = self._stream or sys.stderr
        print(f"{line} [{time.perf_counter() - self._t0:.1f} s]", file=stream, flush=True)

    def __enter__(self):
        return self

    def __exit__(self, *a):
        return False


def _kernel_dir() -> Path:
    import os

    d = os.environ.get("NUMBA_CACHE_DIR")
    if not d:
        from .._jit import cache_dir

        d = cache_dir()
    return Path(d)


def _loop_marker(plant: str) -> Path:
    return _kernel_dir() / f"tdsmc-loop-{plant}.compiled"


def kernels_cached(plant: str = "closed-form") -> bool:
    """Whether the closed loop on ``plant`` has already run to its end from numba's cache for
    this source tree (a cold start compiles its kernels: 10-30 s with no output of their own,
    so the progress says so). Cached kernels alone do not say it: the pre-flight checks that
    come first compile and cache some (the reference, the mass matrix), not the loop's, so a
    marker is written after a first complete run (:func:`mark_kernels_compiled`)."""
    d = _kernel_dir()
    return _loop_marker(plant).is_file() and any(d.rglob("*.nbi"))


def mark_kernels_compiled(plant: str = "closed-form") -> None:
    """Record that the closed loop on ``plant`` has been compiled into the cache (best effort:
    a cache folder that cannot be written only means the next run says "compiling" again)."""
    try:
        m = _loop_marker(plant)
        m.parent.mkdir(parents=True, exist_ok=True)
        m.touch()
    except OSError:
        pass


def make_progress(enabled: bool):
    """A rich progress bar on stderr when it is a terminal, one line per stage when it is not
    (a pipe, a log file), nothing when not ``enabled``."""
    if not enabled:
        return _NullProgress()
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    console = Console(stderr=True)
    if not console.is_terminal:
        return _PlainProgress()
    return Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=console,
        transient=False,
    )
