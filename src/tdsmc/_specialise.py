"""Compiled copies of one function with some global names bound: how the closed loop and the
checked step call a controller's kernel without a branch on the controller.

A template function calls, say, ``KERNEL(...)`` by global name; :func:`specialise` makes a copy
whose globals bind ``KERNEL`` to a given compiled kernel and compiles it. Numba inlines the bound
functions (``inline="always"``), so the copy is the function one would write by hand for that
kernel. Each copy gets its own ``__qualname__`` (from :func:`source_tag`), hence its own entry
in numba's on-disk cache. (Passing the kernel as an argument, or closing over it, also compiles,
but the cache then never hits: the key holds the function's type, whose identity differs in every
process.) See docs/extending.md.
"""

from __future__ import annotations

import hashlib
import inspect
import types


def source_tag(fn) -> str:
    """A name for ``fn`` usable in a file name: module, name and a hash of its module's source
    (tdsmc's cache directory is already keyed by its own sources; the hash covers a
    controller registered from another package, whose edits would otherwise go unseen)."""
    py = getattr(fn, "py_func", fn)
    try:
        src = inspect.getsource(inspect.getmodule(py)).encode()
    except (OSError, TypeError):  # pragma: no cover - no source (interactive definitions)
        src = repr(py.__code__.co_code).encode()
    mod = py.__module__.replace(".", "_")
    return f"{mod}_{py.__name__}_{hashlib.sha256(src).hexdigest()[:10]}"


def specialise(template, tag: str, compile_with, **bindings):
    """A compiled copy of the plain function ``template`` in which the global names of
    ``bindings`` refer to the given objects; ``tag`` makes its numba cache entry its own."""
    glb = dict(template.__globals__)
    glb.update(bindings)
    fn = types.FunctionType(template.__code__, glb, template.__name__, template.__defaults__,
                            template.__closure__)  # fmt: skip
    fn.__qualname__ = f"{template.__qualname__}__{tag}"
    fn.__module__ = template.__module__
    fn.__doc__ = template.__doc__
    return compile_with(fn)
