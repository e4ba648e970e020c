"""Compiling an export and loading it with ctypes (for the tests, ``tdsmc rt-bench`` and the
benchmarks; a user's own build just compiles the ``.c`` files).

The compiler is ``$CC`` when set, else the system's ``cc``, ``gcc`` or ``clang``, else the
``ziglang`` package's ``zig cc`` (``python -m ziglang cc``, a test extra), so that a machine with
only Python and pip can build and check an export.
"""

from __future__ import annotations

import ctypes
import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

#: the warnings every export compiles clean under (the tests use them)
STRICT_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic")
#: optimisation, and no floating-point contraction (FMA would change the last bits)
OPT_FLAGS = ("-O2", "-ffp-contract=off")


class CompileError(RuntimeError):
    """The C compiler failed (its output is the message) or no compiler was found."""


def find_compiler() -> list[str] | None:
    """The C compiler command: ``$CC``, else cc / gcc / clang on PATH, else
    ``python -m ziglang cc``; None when there is none."""
    cc = os.environ.get("CC")
    if cc:
        return shlex.split(cc)
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            return [path]
    return zig_compiler()


def zig_compiler() -> list[str] | None:
    """``python -m ziglang cc`` when the ``ziglang`` package is installed, else None."""
    try:
        import ziglang  # noqa: F401
    except ImportError:
        return None
    return [sys.executable, "-m", "ziglang", "cc"]


def compile_c(sources, output, *, shared: bool, flags=(), compiler=None, strict: bool = True,
              timeout: float = 300.0) -> Path:  # fmt: skip
    """Compile ``sources`` to ``output`` (a shared library with ``shared``, else an executable);
    returns ``output``. Raises :class:`CompileError` with the compiler's output on failure."""
    cc = list(compiler) if compiler else find_compiler()
    if not cc:
        raise CompileError("no C compiler: install cc/gcc/clang, or `pip install ziglang`")
    cmd = [*cc, *(STRICT_FLAGS if strict else ()), *OPT_FLAGS]
    if shared:
        cmd += ["-shared", "-fPIC"]
    cmd += [*flags, *(str(s) for s in sources), "-o", str(output), "-lm"]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except (OSError, subprocess.TimeoutExpired) as e:
        raise CompileError(f"{shlex.join(cmd)}: {e}") from None
    if proc.returncode != 0:
        raise CompileError(f"{shlex.join(cmd)} failed (exit {proc.returncode}):\n"
                           f"{proc.stdout}{proc.stderr}")  # fmt: skip
    return Path(output)


_dptr = ctypes.POINTER(ctypes.c_double)


class CStep:
    """An exported controller loaded with ctypes: ``init()`` and ``step(...)`` on numpy arrays.

    The C state is ``c_state_size`` doubles: tdsmc's state layout (``state_size``, that of
    ``params.init(n)``) followed by the law's cache (docs/deployment.md). ``init()`` returns a
    fresh C state. ``step(state, t, q, qd, q_ref, qd_ref, qdd_ref)`` -> ``(status,
    tau_applied)`` takes a C state, or a tdsmc state (``state_size`` doubles, given an empty
    cache); it is updated in place on success (status 0) and left unchanged otherwise.
    """

    def __init__(self, library, prefix: str, n_dof: int, state_size: int,
                 c_state_size: int | None = None):  # fmt: skip
        self.lib = ctypes.CDLL(str(library))
        self.n_dof, self.state_size, self.prefix = int(n_dof), int(state_size), prefix
        self.c_state_size = int(state_size if c_state_size is None else c_state_size)
        self._init = getattr(self.lib, f"{prefix}_init")
        self._init.argtypes = [ctypes.c_void_p]
        self._init.restype = None
        self._step = getattr(self.lib, f"{prefix}_step")
        self._step.argtypes = [ctypes.c_void_p, ctypes.c_double] + [ctypes.c_void_p] * 6
        self._step.restype = ctypes.c_int
        self._tau = np.zeros(self.n_dof)

    def init(self) -> np.ndarray:
        state = np.full(self.c_state_size, np.nan)
        self._init(state.ctypes.data)
        return state

    def step_into(self, state, t, q, qd, q_ref, qd_ref, qdd_ref, tau) -> int:
        """:meth:`step` writing into ``tau``; ``state`` a C state (``c_state_size``), every
        array C-contiguous float64 (not checked)."""
        return self._step(state.ctypes.data, t, q.ctypes.data, qd.ctypes.data, q_ref.ctypes.data,
                          qd_ref.ctypes.data, qdd_ref.ctypes.data, tau.ctypes.data)  # fmt: skip

    def bind(self, state, q, qd, q_ref, qd_ref, qdd_ref, tau):
        """``call(t) -> status`` on these arrays (their addresses taken once: the cheapest call
        through ctypes; the arrays must stay alive and in place)."""
        f = self._step
        ptrs = [a.ctypes.data for a in (state, q, qd, q_ref, qd_ref, qdd_ref, tau)]
        s, a, b, c, d, e, o = ptrs

        def call(t):
            return f(s, t, a, b, c, d, e, o)

        return call

    def step(self, state, t, q, qd, q_ref, qd_ref, qdd_ref):
        arrs = [np.ascontiguousarray(a, dtype=np.float64) for a in (q, qd, q_ref, qd_ref, qdd_ref)]
        for a in arrs:
            if a.shape != (self.n_dof,):
                raise ValueError(f"expected arrays of shape ({self.n_dof},), got {a.shape}")
        sizes = {self.state_size, self.c_state_size}
        if not (isinstance(state, np.ndarray) and state.dtype == np.float64
                and state.flags.c_contiguous and state.ndim == 1
                and state.shape[0] in sizes):  # fmt: skip
            raise ValueError(f"state: expected a C-contiguous float64 array of "
                             f"{' or '.join(str(x) for x in sorted(sizes))}")  # fmt: skip
        full = state
        if state.shape[0] != self.c_state_size:  # a tdsmc state: a fresh cache after it
            full = self.init()
            full[: self.state_size] = state
        tau = np.empty(self.n_dof)
        code = self.step_into(full, float(t), *arrs, tau)
        if full is not state:
            state[:] = full[: self.state_size]
        return code, tau


class CPlant:
    """An exported FARA AT2 plant (``plant=True``) loaded with ctypes."""

    def __init__(self, library, prefix: str):
        self.lib = ctypes.CDLL(str(library))
        self._ref = getattr(self.lib, f"{prefix}_reference")
        self._ref.argtypes = [ctypes.c_double] + [ctypes.c_void_p] * 4
        self._ref.restype = ctypes.c_int
        self._init = getattr(self.lib, f"{prefix}_initial_state")
        self._init.argtypes = [ctypes.c_void_p] * 3
        self._init.restype = None
        self._adv = getattr(self.lib, f"{prefix}_advance")
        self._adv.argtypes = [ctypes.c_long] + [ctypes.c_void_p] * 3
        self._adv.restype = None

    def reference_into(self, t, q_prev, q, qd, qdd) -> int:
        return self._ref(t, None if q_prev is None else q_prev.ctypes.data, q.ctypes.data,
                         qd.ctypes.data, qdd.ctypes.data)  # fmt: skip

    def initial_state(self, q_ref0):
        q, qd = np.empty(3), np.empty(3)
        self._init(np.ascontiguousarray(q_ref0, dtype=np.float64).ctypes.data, q.ctypes.data,
                   qd.ctypes.data)  # fmt: skip
        return q, qd

    def advance_into(self, k, q, qd, tau) -> None:
        self._adv(int(k), q.ctypes.data, qd.ctypes.data, tau.ctypes.data)


def build_shared(files, workdir, name: str = "libtdsmc_export", **kw) -> Path:
    """Compile the ``.c`` files among ``files`` into ``workdir/<name>.so``."""
    sources = [Path(f) for f in files if str(f).endswith(".c")]
    return compile_c(sources, Path(workdir) / f"{name}.so", shared=True, **kw)
