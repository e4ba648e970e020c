"""Atomic output writing, strict JSON, run folders and run provenance (versions, platform, seed).

A run folder (``tdsmc simulate --out DIR``, ``tdsmc reproduce --out DIR``) holds exactly one
run or is visibly incomplete: the run is built in a sibling ``.DIR.partial-<pid>``, a
``manifest.json`` naming every file (size, SHA-256), the command, the versions and the seed is
written last, and only then is the folder swapped into place (:class:`RunDir`). A process
killed at any moment leaves either the previous complete run in ``DIR``, the new complete run,
or an incomplete ``.DIR.partial-<pid>`` sibling. :func:`verify_run_dir` checks a folder
against its manifest.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import platform
import shlex
import shutil
import sys
import tempfile
import time
from pathlib import Path

#: Name of the file written last into a run folder.
MANIFEST = "manifest.json"


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` via a temp file in the same folder and ``os.replace``.

    An interrupted write leaves at most a ``.tmp`` file, never a truncated file at ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; give the usual file mode
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError) and exc.filename is None:  # a failed write: name the file
            raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from None
        raise
    return path


def _read_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_UMASK = _read_umask()  # read once at import: os.umask is process-wide and not thread-safe


def atomic_write_text(path, text: str) -> Path:
    """:func:`atomic_write_bytes` of UTF-8 text."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path, obj) -> Path:
    """:func:`atomic_write_bytes` of indented, strict JSON.

    numpy arrays and scalars and paths are converted. NaN and infinities are not JSON: they
    raise ``ValueError`` naming where they are (a producer must write ``None``, i.e. ``null``,
    where a value does not exist), so every file written here loads with a strict parser.
    """
    return atomic_write_text(path, dumps_strict(obj) + "\n")


def dumps_strict(obj, indent: int | None = 2) -> str:
    """``json.dumps`` with numpy/path conversion that refuses NaN and infinities (see
    :func:`atomic_write_json`)."""
    obj = _to_json(obj, "$")
    return json.dumps(obj, indent=indent, sort_keys=False, allow_nan=False)


def loads_strict(text: str):
    """``json.loads`` that rejects the non-standard ``NaN``, ``Infinity`` and ``-Infinity``."""

    def reject(name):
        raise ValueError(f"not strict JSON: {name}")

    return json.loads(text, parse_constant=reject)


def _to_json(o, where: str):
    """Plain JSON types from ``o``; ValueError on a non-finite float (``where`` names it)."""
    import numpy as np

    if isinstance(o, dict):
        return {str(k): _to_json(v, f"{where}.{k}") for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_to_json(v, f"{where}[{i}]") for i, v in enumerate(o)]
    if isinstance(o, np.ndarray):
        return _to_json(o.tolist(), where)
    if isinstance(o, np.generic):
        o = o.item()
    if isinstance(o, Path):
        return str(o)
    if isinstance(o, float) and not math.isfinite(o):
        raise ValueError(
            f"{where}: got {o!r}; expected a finite number (write None where a value does not exist)"
        )
    if o is None or isinstance(o, (str, int, float, bool)):
        return o
    raise TypeError(f"{where}: not JSON serialisable: {type(o).__name__}")


def atomic_savefig(fig, path, **kw) -> Path:
    """``fig.savefig`` through a temp file (format from the final suffix)."""
    import io as _io

    path = Path(path)
    buf = _io.BytesIO()
    fig.savefig(buf, format=path.suffix.lstrip("."), **kw)
    return atomic_write_bytes(path, buf.getvalue())


def versions() -> dict[str, str]:
    """Versions of Python, the platform and every package a result depends on."""
    import importlib.metadata as md

    out = {"python": sys.version.split()[0], "platform": platform.platform(),
           "machine": platform.machine(), "processor": platform.processor() or platform.machine(),
           "cpu_count": str(os.cpu_count())}  # fmt: skip
    out["tdsmc"] = _tdsmc_version()
    for pkg in ("numpy", "scipy", "numba", "mujoco", "matplotlib", "pydantic"):
        try:
            out[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            out[pkg] = "not installed"
    return out


def _tdsmc_version() -> str:
    import importlib.metadata as md

    try:
        return md.version("tdsmc")
    except md.PackageNotFoundError:
        from ._version import __version__

        return __version__


# ------------------------------------------------------------------------------ output paths


class OutputPathError(ValueError):
    """An output path that cannot be written; the message names the option and the path."""


#: Files a tdsmc run folder written before manifests existed can hold (any under these folders).
_LEGACY_RUN_FILES = frozenset(
    {"result.npz", "metrics.json", "overview.png", "scenario.toml", "run.json", "report.html",
     "summary.json"}
)  # fmt: skip
_LEGACY_RUN_DIRS = ("figures", "tables")


def _nearest_existing(p: Path) -> Path:
    while not os.path.lexists(p) and p.parent != p:
        p = p.parent
    return p


def _check_creatable(p: Path, option: str) -> list[str]:
    """Problems creating ``p`` (which does not exist) like ``mkdir -p`` would."""
    anc = _nearest_existing(p.parent)
    if not anc.is_dir():
        return [f"{option}: {str(p)!r} cannot be created: {str(anc)!r} is a file, not a directory"]
    if not os.access(anc, os.W_OK | os.X_OK):
        return [f"{option}: {str(p)!r} cannot be created: directory {str(anc)!r} is not writable"]
    return []


def _as_path(path, option: str) -> Path:
    """The absolute, resolved output path; :class:`OutputPathError` if it is empty or a link
    would be followed out of what the user named (:func:`link_problems`)."""
    if path is None or os.fspath(path) == "":
        raise OutputPathError(f"{option}: got ''; expected a path")
    problems = link_problems(path, option)
    if problems:
        raise OutputPathError("\n".join(problems))
    return Path(os.path.realpath(os.fspath(path)))


def link_problems(path, option: str = "--out") -> list[str]:
    """Symbolic links an output path must not go through: a dangling link anywhere in it
    (following it would create its target, anywhere on the file system), and a link as its
    last component (the output would be written, or a folder replaced, where the link points
    rather than where the user named). Links to existing folders before the last component
    are followed as the file system does."""
    raw = os.fspath(path)
    parts = Path(raw).parts
    cur = Path(parts[0]) if parts else Path(".")
    for i, part in enumerate(parts):
        cur = cur if i == 0 else cur / part
        if not os.path.islink(cur):
            continue
        try:
            target = os.readlink(cur)
        except OSError:  # pragma: no cover - raced away
            target = "?"
        if not os.path.exists(cur):
            where = f"{raw!r}: " if str(cur) != raw else ""
            return [f"{option}: {where}{str(cur)!r} is a symbolic link to {target!r}, which does "
                    "not exist; refusing to follow it (that would create its target); expected "
                    "a path of real folders, or the link's target made first"]  # fmt: skip
        if i == len(parts) - 1:
            return [f"{option}: {raw!r} is a symbolic link (to {target!r}); expected a path that "
                    "is not a link (tdsmc does not write through a link: give its target, "
                    f"{os.path.realpath(cur)!r}, itself)"]  # fmt: skip
    return []


def _run_dir_files(d: Path) -> list[str]:
    """Every file under ``d`` as a relative POSIX path, sorted."""
    out = []
    for root, dirs, files in os.walk(d):
        dirs.sort()
        for f in files:
            out.append((Path(root) / f).relative_to(d).as_posix())
    return sorted(out)


def _foreign_files(d: Path) -> list[str]:
    """Files in the existing folder ``d`` that are not part of a tdsmc run (empty: ``d`` is empty
    or holds one run, complete or not, which a new run may replace)."""
    files = _run_dir_files(d)
    try:
        manifest = loads_strict((d / MANIFEST).read_text(encoding="utf-8"))
        listed = {f["path"] for f in manifest["files"]} | {MANIFEST}
        if manifest.get("format") != "tdsmc-run":
            raise ValueError
    except (OSError, ValueError, KeyError, TypeError):  # no (valid) manifest: an older run?
        return [
            f for f in files
            if f not in _LEGACY_RUN_FILES and f.split("/", 1)[0] not in _LEGACY_RUN_DIRS
        ]  # fmt: skip
    return [f for f in files if f not in listed]


def output_dir_problems(path, option: str = "--out") -> list[str]:
    """Why a run cannot be written to folder ``path`` (empty list: it can), checked before any
    work. ``path`` may not exist yet (its parents are created like ``mkdir -p``); if it exists it
    must be a writable folder that is empty or holds a previous tdsmc run, which the new run
    replaces. A folder holding other files is refused rather than deleted."""
    try:
        p = _as_path(path, option)
    except OutputPathError as e:
        return [str(e)]
    if p.parent == p:
        return [f"{option}: got {str(p)!r}; expected a folder below the filesystem root"]
    if not os.path.lexists(p):
        return _check_creatable(p, option)
    if not p.is_dir():
        return [
            f"{option}: {str(p)!r} is an existing file; expected a folder (new or holding a run)"
        ]
    problems = []
    if not os.access(p.parent, os.W_OK | os.X_OK):
        problems.append(
            f"{option}: {str(p)!r} cannot be replaced: its parent {str(p.parent)!r} is not writable"
        )
    foreign = _foreign_files(p)
    if foreign:
        shown = ", ".join(foreign[:5]) + (
            f" and {len(foreign) - 5} more" if len(foreign) > 5 else ""
        )
        problems.append(
            f"{option}: {str(p)!r} holds files that are not part of a tdsmc run ({shown}); "
            "expected a new or empty folder, or one holding an earlier run (refusing to delete them)"
        )
    return problems


def study_dir_problems(path, option: str = "--out") -> list[str]:
    """Why a study cannot be run into folder ``path`` (empty list: it can): ``path`` may not
    exist yet (created like ``mkdir -p``); if it exists it must be a writable folder (its
    ``study.db`` is resumed, or refused if it holds another study: checked on opening)."""
    try:
        p = _as_path(path, option)
    except OutputPathError as e:
        return [str(e)]
    if p.parent == p:
        return [f"{option}: got {str(p)!r}; expected a folder below the filesystem root"]
    if not os.path.lexists(p):
        return _check_creatable(p, option)
    if not p.is_dir():
        return [f"{option}: {str(p)!r} is an existing file; expected a folder (new, or holding a "
                "study to resume)"]  # fmt: skip
    if not os.access(p, os.W_OK | os.X_OK):
        return [f"{option}: {str(p)!r} is not writable"]
    db = p / "study.db"
    if os.path.islink(db) or (os.path.lexists(db) and not db.is_file()):
        return [f"{option}: {str(db)!r} is not a regular file (a link, a folder); expected the "
                "study store itself, or none"]  # fmt: skip
    return []


def output_file_problems(path, option: str = "--out") -> list[str]:
    """Why a single file cannot be written at ``path`` (empty list: it can); an existing file is
    replaced atomically, parents are created like ``mkdir -p``."""
    try:
        p = _as_path(path, option)
    except OutputPathError as e:
        return [str(e)]
    if os.path.isdir(p):
        return [f"{option}: {str(p)!r} is a folder; expected a file path"]
    if os.path.lexists(p):
        if not os.access(p.parent, os.W_OK | os.X_OK):
            return [f"{option}: {str(p)!r} cannot be replaced: {str(p.parent)!r} is not writable"]
        return []
    return _check_creatable(p, option)


def check_output_dir(path, option: str = "--out") -> Path:
    """:func:`output_dir_problems` as an :class:`OutputPathError`; return the absolute path."""
    problems = output_dir_problems(path, option)
    if problems:
        raise OutputPathError("\n".join(problems))
    return _as_path(path, option)


def check_output_file(path, option: str = "--out") -> Path:
    """:func:`output_file_problems` as an :class:`OutputPathError`; return the absolute path."""
    problems = output_file_problems(path, option)
    if problems:
        raise OutputPathError("\n".join(problems))
    return _as_path(path, option)


# ------------------------------------------------------------------------------ run folders


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _fsync_dir(d: Path) -> None:
    try:
        fd = os.open(d, os.O_RDONLY)
    except OSError:  # pragma: no cover - not on every platform
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(fd)


def _exchange(a: Path, b: Path) -> bool:
    """Atomically swap two paths (Linux ``renameat2(RENAME_EXCHANGE)``); False if unsupported."""
    if not sys.platform.startswith("linux"):
        return False
    import ctypes

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    rc = fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange)
    if rc == 0:
        return True
    err = ctypes.get_errno()
    import errno

    if err in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(b))


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class RunDir:
    """Build a run folder next to its destination and swap it into place when complete.

    ::

        with RunDir(out, command="simulate", seed=sc.seed) as rd:
            atomic_write_json(rd.path / "metrics.json", ...)   # rd.path: the staging folder
        # here `out` holds the new run, manifest.json included

    ``path`` is the staging folder ``.NAME.partial-<pid>`` beside the destination. On a clean
    exit of the ``with`` block, ``manifest.json`` (every file with its size and SHA-256, the
    command, the command line, the seed, the versions, ``"complete": true`` and ``extra``) is
    written last, then the folder replaces the destination: atomically on Linux
    (``renameat2(RENAME_EXCHANGE)``), elsewhere by two renames (a kill between them leaves the
    previous run in ``.NAME.old-<pid>`` and the new one in ``.NAME.partial-<pid>``). The previous
    run is deleted afterwards, as are incomplete siblings left by killed processes. On an
    exception the staging folder is removed and the destination is untouched.
    """

    def __init__(self, path, *, command: str, seed=None, extra: dict | None = None,
                 option: str = "--out") -> None:  # fmt: skip
        self.final = check_output_dir(path, option)
        self.option = option
        self.command = command
        self.seed = seed
        self.extra = dict(extra or {})
        self.path = self.final.parent / f".{self.final.name}.partial-{os.getpid()}"
        self.manifest: dict | None = None

    def __enter__(self) -> RunDir:
        self.final.parent.mkdir(parents=True, exist_ok=True)
        if os.path.lexists(self.path):  # left by an earlier process that had our pid
            shutil.rmtree(self.path)
        self.path.mkdir()
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        if exc_type is not None:
            shutil.rmtree(self.path, ignore_errors=True)
            return False
        self.commit()
        return False

    def commit(self) -> Path:
        files = [
            {"path": f, "size": (self.path / f).stat().st_size, "sha256": _sha256(self.path / f)}
            for f in _run_dir_files(self.path)
            if f != MANIFEST
        ]
        self.manifest = {
            "format": "tdsmc-run",
            "manifest_version": 1,
            "complete": True,
            "command": self.command,
            "command_line": shlex.join(sys.argv),
            "seed": self.seed,
            "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "versions": versions(),
            **self.extra,
            "files": files,
        }
        atomic_write_json(self.path / MANIFEST, self.manifest)
        _fsync_dir(self.path)
        self._swap()
        self._remove_stale_siblings()
        return self.final

    def _swap(self) -> None:
        final, new = self.final, self.path
        if os.path.lexists(final):
            problems = output_dir_problems(final, self.option)
            if problems:  # changed while we ran: keep both, say where the new run is
                raise OutputPathError(
                    "\n".join(problems) + f"\nthe new run is complete in {str(new)!r}"
                )
            old = final.parent / f".{final.name}.old-{os.getpid()}"
            if _exchange(new, final):
                os.rename(new, old)  # `new` now holds the previous run
            else:
                os.rename(final, old)
                os.rename(new, final)
            _fsync_dir(final.parent)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.rename(new, final)
        _fsync_dir(final.parent)

    def _remove_stale_siblings(self) -> None:
        prefix = f".{self.final.name}."
        for sib in self.final.parent.iterdir():
            name = sib.name
            if not name.startswith(prefix):
                continue
            kind, _, pid = name[len(prefix) :].rpartition("-")
            if kind in ("partial", "old") and pid.isdigit() and not _pid_alive(int(pid)):
                shutil.rmtree(sib, ignore_errors=True)


class RunDirError(ValueError):
    """A run folder that is incomplete or does not match its manifest; ``problems`` lists all."""

    def __init__(self, problems: list[str]) -> None:
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


def verify_run_dir(path) -> dict:
    """Check that folder ``path`` holds one complete tdsmc run: ``manifest.json`` is present,
    strict JSON and marked complete, and every file it names exists with its size and SHA-256,
    and no other file is there. Return the manifest; raise :class:`RunDirError` listing every
    problem otherwise."""
    d = Path(path)
    if not d.is_dir():
        raise RunDirError([f"{str(d)!r}: not a folder"])
    try:
        manifest = loads_strict((d / MANIFEST).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise RunDirError(
            [f"{str(d)!r}: no {MANIFEST}: not a tdsmc run, or an incomplete one"]
        ) from None
    except (OSError, ValueError) as e:
        raise RunDirError([f"{str(d / MANIFEST)!r}: unreadable ({e})"]) from None
    problems = []
    if not isinstance(manifest, dict) or manifest.get("format") != "tdsmc-run":
        raise RunDirError([f"{str(d / MANIFEST)!r}: not a tdsmc run manifest"])
    if manifest.get("complete") is not True:
        problems.append(f"{str(d)!r}: manifest does not mark the run complete")
    listed = {}
    for entry in manifest.get("files", []):
        listed[entry["path"]] = entry
    for rel, entry in listed.items():
        f = d / rel
        if not f.is_file():
            problems.append(f"{rel}: missing")
            continue
        size = f.stat().st_size
        if size != entry.get("size"):
            problems.append(f"{rel}: {size} bytes; manifest says {entry.get('size')}")
        elif _sha256(f) != entry.get("sha256"):
            problems.append(f"{rel}: content differs from the manifest (SHA-256)")
    extra = [f for f in _run_dir_files(d) if f != MANIFEST and f not in listed]
    for f in extra:
        problems.append(f"{f}: not part of the run (not in the manifest)")
    if problems:
        raise RunDirError(problems)
    return manifest
