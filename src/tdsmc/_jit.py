"""Numba configuration shared by every compiled kernel.

All kernels are compiled with ``cache=True``. Numba's own cache is keyed on the source file of
the function being cached only, so a change in a *called* function in another module could leave
a stale machine-code cache behind. We therefore point numba's cache at a directory keyed by a
hash of the whole ``tdsmc`` source tree (and numba's version): any edit to any module selects a
fresh cache directory, and a stale cache can never be loaded. The directory lives under the
user's cache folder (``$XDG_CACHE_HOME`` or ``~/.cache``), which is writable even when the
package is installed read-only. ``TDSMC_CACHE_DIR`` overrides the root; an explicit
``NUMBA_CACHE_DIR`` set by the user is respected as is.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

_PKG = Path(__file__).resolve().parent


def _source_hash() -> str:
    h = hashlib.sha256()
    for p in sorted(_PKG.rglob("*.py")):
        h.update(p.relative_to(_PKG).as_posix().encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


def cache_dir() -> Path:
    """Directory where tdsmc's numba cache lives for this exact source tree."""
    root = os.environ.get("TDSMC_CACHE_DIR")
    if root is None:
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        root = os.path.join(base, "tdsmc", "numba")
    return Path(root) / _source_hash()


def _configure() -> None:
    if "NUMBA_CACHE_DIR" in os.environ:
        return
    d = cache_dir()
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError:
        return  # numba falls back to its own locators
    os.environ["NUMBA_CACHE_DIR"] = str(d)
    import numba

    numba.config.CACHE_DIR = str(d)


_configure()

import numba  # noqa: E402

#: Decorator used for every compiled kernel: nopython, cached, GIL released, no fastmath
#: (bit-reproducible), and numpy's error model: a float division by zero gives inf/nan (IEEE
#: 754, which the simulator reports as a "nonfinite" status) instead of raising
#: ZeroDivisionError. Results are unchanged for every finite division; the point is speed:
#: without a possible exception on every division, LLVM inlines the small kernels into their
#: callers and removes the reference-count updates of the array arguments, which otherwise cost
#: more than a third of the closed loop's time (docs/performance.md).
njit = numba.njit(cache=True, nogil=True, error_model="numpy")

#: The same, for the functions of the hot loop that take arrays: the dispatch on the controller,
#: the controller kernels, the nominal model, the RK4 substep driver. Numba inlines them into
#: their callers itself (``inline="always"``), so that the arrays cross no call boundary: each
#: crossing costs an atomic reference-count increment and decrement per array argument, which
#: LLVM cannot remove across a call it does not inline. Each call site compiles its own copy
#: (a kernel is compiled once inlined in the closed loop and once on its own for
#: ``make_step``), so this is kept to functions with one or two call sites.
njit_inline = numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
