"""The crash-safe results store of a study: SQLite in WAL mode, ``DIR/study.db``.

Tables:

* ``study`` (one row): the study file's text and hash, the base scenario's TOML, the factor
  paths, the number of joints, the tdsmc version and the creation time;
* ``planned``: one row per run, written once in one transaction when the study starts
  (``run_id`` PRIMARY KEY, ``condition``, ``controller``, ``seed``, the factor values that
  apply to the run as JSON in ``factors``, the controller's full parameters as JSON in
  ``controller_params`` when the study sets any of its fields (NULL: its default gains), and
  one column per factor named by its dotted path, NULL in the rows of the other controllers
  for a controller factor);
* ``results``: one row per finished run (``run_id`` PRIMARY KEY REFERENCES ``planned``),
  ``status``, ``message``, ``t_stop`` and every metric (:data:`metric_columns`), each inserted in
  its own transaction with ``INSERT ... ON CONFLICT(run_id) DO NOTHING``.

A process killed at any moment loses at most the runs whose rows were not yet committed:
SQLite's journal makes every transaction all-or-nothing, and a run id is never written twice.

A file that is not such a store (random bytes, a truncated or otherwise damaged file, another
program's SQLite database) is never changed: every SQLite failure becomes one of our errors
(:class:`StoreDamaged`: not a tdsmc study store or damaged, bad input; :class:`StoreWriteError`:
the disk is full or failing, the run failed). The store carries SQLite's ``application_id``
:data:`APPLICATION_ID` (stores written before it existed are recognised by their tables).

:class:`StudyLock`: the process running a study holds an advisory lock (``flock``) on
``DIR/study.db.lock``, which names its pid; a second process refuses at once (:class:`StudyLocked`).
The kernel releases the lock when its holder dies, so a lock left by a killed process is
simply taken over. A run refused before it stores anything removes the lock file it created
(and the folders it created): a refused run leaves the folder as it was.
"""

from __future__ import annotations

import contextlib
import functools
import json
import math
import os
import sqlite3
import time
from pathlib import Path

import numpy as np

from ..io import dumps_strict
from .spec import StudyError

DB_NAME = "study.db"
LOCK_NAME = DB_NAME + ".lock"
#: SQLite ``PRAGMA application_id`` of a tdsmc study store ("tdsS")
APPLICATION_ID = 0x74647353
_SQLITE_MAGIC = b"SQLite format 3\x00"
#: the tables (and the study table's columns) of a store
_TABLES = {"study", "planned", "results"}
_STUDY_COLUMNS = {"study_toml", "study_hash", "base_scenario_toml", "factor_paths", "n_dof"}


class StoreDamaged(StudyError):
    """``DIR/study.db`` is not a tdsmc study store, or is damaged (bad input: nothing was
    changed; the message says how to start over without deleting anything else)."""


class StoreWriteError(OSError):
    """Writing ``DIR/study.db`` failed (the disk is full, or an I/O error): the run failed; every
    row committed before is kept and rerunning resumes."""


class StudyLocked(StudyError):
    """Another process is running a study (or a tuning) into the same folder (its pid is in
    the message)."""

    def __init__(self, directory, pid: int | None, command: str = "tdsmc study run",
                 lock_name: str = LOCK_NAME, what: str = "study") -> None:  # fmt: skip
        self.pid = pid
        who = f"pid {pid}" if pid is not None else "a process whose pid could not be read"
        super().__init__([
            f"--out: {str(directory)!r} is in use by another '{command}' ({who}, lock "
            f"{str(Path(directory) / lock_name)!r}); expected one run of a {what} at a "
            "time: wait for it to finish, or stop it"
            + (f" (kill {pid})" if pid is not None else "")
            + " and rerun the same command to resume"
        ])  # fmt: skip


def _start_over(path: Path, deletable: bool) -> str:
    d = path.parent
    how = (f"start over with --restart (it deletes {DB_NAME} and its -wal/-shm files only), "
           if deletable else "")  # fmt: skip
    return (f"nothing was changed; {how}give another --out (a new folder), or move the file "
            f"aside (mv {str(path)!r} {str(d / (DB_NAME + '.bad'))!r}) and rerun")


def _header_is_tdsmc(path: Path) -> bool:
    """Whether the file's SQLite header carries our application_id (readable even when the
    rest of the file is damaged)."""
    try:
        with open(path, "rb") as f:
            head = f.read(100)
    except OSError:
        return False
    return (len(head) == 100 and head.startswith(_SQLITE_MAGIC)
            and int.from_bytes(head[68:72], "big") == APPLICATION_ID)  # fmt: skip


def _primary(exc: sqlite3.Error) -> int | None:
    code = getattr(exc, "sqlite_errorcode", None)
    return None if code is None else code & 0xFF


#: SQLite primary result codes (any other, SQLITE_CORRUPT = 11 and SQLITE_NOTADB = 26 among
#: them, is a damaged or foreign file: :class:`StoreDamaged`)
_SQLITE_READONLY, _SQLITE_IOERR, _SQLITE_FULL = 8, 10, 13
_SQLITE_CANTOPEN = 14


def translate(exc: sqlite3.Error, path: Path) -> Exception:
    """Our exception for a SQLite failure on the store at ``path``."""
    code = _primary(exc)
    if code in (_SQLITE_FULL, _SQLITE_IOERR):
        what = "the disk is full" if code == _SQLITE_FULL else "a disk I/O error"
        return StoreWriteError(28 if code == _SQLITE_FULL else 5, f"{what} ({exc})", str(path))
    if code == _SQLITE_READONLY:
        return StoreDamaged([f"--out: {str(path)!r} is not writable ({exc}); expected a "
                             "writable study folder"])  # fmt: skip
    if code == _SQLITE_CANTOPEN:
        return StoreDamaged([f"--out: {str(path)!r} cannot be opened ({exc})"])
    deletable = _header_is_tdsmc(path)
    return StoreDamaged([f"{str(path)!r} is not a tdsmc study store, or is damaged ({exc}); "
                         f"expected the {DB_NAME} that 'tdsmc study run' writes; "
                         + _start_over(path, deletable)])  # fmt: skip


def _guarded(method):
    """Store methods: every SQLite failure becomes :func:`translate`'s exception."""

    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        try:
            return method(self, *args, **kwargs)
        except sqlite3.Error as exc:
            raise translate(exc, self.path) from None
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:  # damaged text or JSON cells
            raise StoreDamaged([f"{str(self.path)!r} is a damaged tdsmc study store "
                                f"({type(exc).__name__}: {exc}); "
                                + _start_over(self.path, _header_is_tdsmc(self.path))]) from None  # fmt: skip

    return wrapper

#: per-joint metrics stored for every run: column ``{name}_{joint}``, joints from 1
PER_JOINT = (
    "rmse",
    "max_abs_error",
    "convergence_time_s",
    "peak_torque",
    "saturation_share",
    "chattering",
    "energy",
)
#: ``funnel_exit_time_s``: a run whose controller has a funnel (``ppc``), the first time its
#: error left it on any joint (:func:`tdsmc.metrics.funnel_exit_time`), NULL if it never did
#: or the controller has none (a store made before it has no column: read as NULL)
SCALARS = ("wall_time_s", "funnel_exit_time_s")


def metric_columns(n_dof: int) -> list[str]:
    """The metric columns of the ``results`` table, in order."""
    return [f"{m}_{j + 1}" for m in PER_JOINT for j in range(n_dof)] + list(SCALARS)


def _q(name: str) -> str:
    return '"' + name.replace('"', '""') + '"'


def result_row(res, n_dof: int, scenario=None) -> dict:
    """The stored values of a :class:`~tdsmc.result.Result`: status, message, t_stop and every
    metric (``None`` where a value does not exist): those of ``res.metrics()`` and the peak
    torque, computed in one compiled pass (:func:`tdsmc.metrics.run_measures`, the same values
    bit for bit). ``scenario``: the run's scenario, if at hand (else parsed from ``res``)."""
    from ..metrics import run_measures

    sc = res.scenario if scenario is None else scenario
    w = sc.metrics.rmse_window_s
    m = run_measures(res.t, res.q, res.q_ref, res.tau_demand, res.tau_applied, sc.tau_max_array(),
                     rmse_window=(float(w[0]), float(w[1])), dt=sc.time.sample_time_s,
                     tol=sc.metrics.convergence_tol_rad,
                     cutoff_hz=sc.metrics.chattering_cutoff_hz)  # fmt: skip
    row = {"status": res.status, "message": res.message, "t_stop": res.t_stop}
    for name in PER_JOINT:
        vals = m[name]
        for j in range(n_dof):
            v = float(vals[j])
            row[f"{name}_{j + 1}"] = v if math.isfinite(v) else None
    w_s = res.wall_time_s
    row["wall_time_s"] = float(w_s) if w_s is not None and math.isfinite(w_s) else None
    row["funnel_exit_time_s"] = None
    rho = res.internals.get("rho") if res.internals else None
    if rho is not None and rho.shape == res.q.shape:
        from ..metrics import funnel_exit_time

        ex = funnel_exit_time(res.t, res.q - res.q_ref, rho)
        ex = ex[np.isfinite(ex)]
        row["funnel_exit_time_s"] = float(ex.min()) if ex.size else None
    return row


def _cell(v):
    """A factor value as a column value: numbers and strings as they are, anything else (a
    vector, a table) as its JSON text (the ``factors`` column has every value as JSON)."""
    if v is None or isinstance(v, (bool, int, float, str)):
        return v
    return dumps_strict(v, indent=None)


class Store:
    """One connection to ``DIR/study.db`` (use from one thread).

    Opening checks, before anything is written, that the file is a tdsmc study store (or empty,
    when ``create``): another program's SQLite database, random bytes or a damaged file raise
    :class:`StoreDamaged` and are left as they are."""

    def __init__(self, directory, *, create: bool = True) -> None:
        self.dir = Path(directory)
        self.path = self.dir / DB_NAME
        self.con = None
        if not create and not self.path.is_file():
            raise FileNotFoundError(2, f"no {DB_NAME}: not a study folder", str(self.dir))
        try:
            if create:
                self.dir.mkdir(parents=True, exist_ok=True)
            self._open(create)
        except sqlite3.Error as exc:
            self.close()
            raise translate(exc, self.path) from None
        except UnicodeDecodeError as exc:  # a damaged schema
            self.close()
            raise StoreDamaged([f"{str(self.path)!r} is not a tdsmc study store, or is damaged "
                                f"({exc}); " + _start_over(self.path, _header_is_tdsmc(self.path))]
                               ) from None  # fmt: skip
        except BaseException:
            self.close()
            raise

    def _open(self, create: bool) -> None:
        existed = self.path.is_file() and self.path.stat().st_size > 0
        mode = "rwc" if create else "rw"
        uri = "file:" + _uri_path(self.path) + f"?mode={mode}"
        self.con = sqlite3.connect(uri, uri=True, timeout=30.0, isolation_level=None)
        if existed:  # read only, until we know it is ours
            self._check_ours()
        elif not create:  # an empty file, read: it holds no study (info() says so); no write
            return
        self.con.execute("PRAGMA journal_mode=WAL")
        # NORMAL in WAL mode: a committed row survives any crash of the process (kill -9); only
        # a power loss can undo the last commits (never corrupting the file)
        self.con.execute("PRAGMA synchronous=NORMAL")
        self.con.execute("PRAGMA foreign_keys=ON")

    def _check_ours(self) -> None:
        """Raise :class:`StoreDamaged` unless the file is empty of tables or a tdsmc store whose
        pages all read back (``PRAGMA quick_check``)."""
        with open(self.path, "rb") as f:  # SQLite takes a file too short for a header as empty
            head = f.read(100)
        if len(head) < 100 or not head.startswith(_SQLITE_MAGIC):
            raise StoreDamaged([f"{str(self.path)!r} is not a tdsmc study store, or is damaged "
                                "(not an SQLite database); expected the study.db that 'tdsmc "
                                "study run' writes; " + _start_over(self.path, False)])  # fmt: skip
        con = self.con
        app = con.execute("PRAGMA application_id").fetchone()[0]
        tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        if app not in (0, APPLICATION_ID) or (tables and not _TABLES <= tables):
            shown = ", ".join(sorted(tables)[:5]) or "none"
            raise StoreDamaged([f"{str(self.path)!r} is an SQLite database of another program "
                                f"(application id {app}, tables {shown}), not a tdsmc study "
                                "store; " + _start_over(self.path, False)])  # fmt: skip
        if tables:
            cols = {r[1] for r in con.execute("PRAGMA table_info(study)")}
            if not _STUDY_COLUMNS <= cols:
                raise StoreDamaged([f"{str(self.path)!r} has a 'study' table without the columns "
                                    "of a tdsmc study store; not a tdsmc study store; "
                                    + _start_over(self.path, False)])  # fmt: skip
        bad = [r[0] for r in con.execute("PRAGMA quick_check(5)")]
        if bad != ["ok"]:
            raise StoreDamaged([f"{str(self.path)!r} is a damaged tdsmc study store "
                                f"({'; '.join(map(str, bad))}); "
                                + _start_over(self.path, True)])  # fmt: skip

    def close(self) -> None:
        if self.con is not None:
            with contextlib.suppress(sqlite3.Error):
                self.con.close()
            self.con = None

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -------------------------------------------------------------------------- reading
    @_guarded
    def info(self) -> dict | None:
        """The ``study`` row, or None if the store is empty."""
        try:
            row = self.con.execute(
                "SELECT study_toml, study_hash, base_scenario_toml, factor_paths, n_dof, "
                "tdsmc_version, created_utc FROM study"
            ).fetchone()
        except sqlite3.OperationalError:
            if self.con.execute("SELECT COUNT(*) FROM sqlite_master").fetchone()[0]:
                raise  # tables, but not ours: translated into StoreDamaged
            return None
        if row is None:
            return None
        keys = ("study_toml", "study_hash", "base_scenario_toml", "factor_paths", "n_dof",
                "tdsmc_version", "created_utc")  # fmt: skip
        d = dict(zip(keys, row, strict=True))
        d["factor_paths"] = json.loads(d["factor_paths"])
        import tomllib

        try:
            tomllib.loads(d["study_toml"])
            tomllib.loads(d["base_scenario_toml"])
            ok = (isinstance(d["n_dof"], int) and d["n_dof"] > 0
                  and isinstance(d["factor_paths"], list)
                  and all(isinstance(p, str) for p in d["factor_paths"]))  # fmt: skip
        except (tomllib.TOMLDecodeError, TypeError, RecursionError):
            ok = False
        if not ok:
            raise StoreDamaged([f"{str(self.path)!r} is a damaged tdsmc study store (its study "
                                "row does not read back); "
                                + _start_over(self.path, _header_is_tdsmc(self.path))])  # fmt: skip
        return d

    @_guarded
    def done_ids(self) -> set[str]:
        return {r[0] for r in self.con.execute("SELECT run_id FROM results")}

    @_guarded
    def planned(self) -> list[dict]:
        rows = self.con.execute(
            "SELECT run_id, condition, controller, seed, factors FROM planned ORDER BY run_id"
        ).fetchall()
        return [{"run_id": r[0], "condition": r[1], "controller": r[2], "seed": r[3],
                 "factors": json.loads(r[4])} for r in rows]  # fmt: skip

    @_guarded
    def rows(self) -> tuple[list[str], list[tuple]]:
        """Every planned run joined with its result (``status`` "pending" without one):
        ``(columns, rows)``, ordered by run id."""
        info = self.info()
        paths = info["factor_paths"]
        metrics = metric_columns(info["n_dof"])
        have = self._result_columns()
        cols = ["run_id", "condition", "controller", "seed", "status", "message", "t_stop"]
        sel = (["p.run_id", "p.condition", "p.controller", "p.seed",
                "COALESCE(r.status, 'pending')", "r.message", "r.t_stop"]
               + [f"p.{_q(p)}" for p in paths]
               + [f"r.{_q(m)}" if m in have else "NULL" for m in metrics])  # fmt: skip
        sql = (f"SELECT {', '.join(sel)} FROM planned p LEFT JOIN results r "
               "ON r.run_id = p.run_id ORDER BY p.run_id")  # fmt: skip
        return cols + paths + metrics, self.con.execute(sql).fetchall()

    @_guarded
    def result(self, run_id: str) -> dict | None:
        info = self.info()
        cols = ["status", "message", "t_stop"] + metric_columns(info["n_dof"])
        have = self._result_columns()
        sel = [_q(c) if c in have else "NULL" for c in cols]
        row = self.con.execute(
            f"SELECT {', '.join(sel)} FROM results WHERE run_id = ?", (run_id,)
        ).fetchone()
        return None if row is None else dict(zip(cols, row, strict=True))

    def _result_columns(self) -> set[str]:
        """The columns of the results table (a store made by an older version has fewer)."""
        return {r[1] for r in self.con.execute("PRAGMA table_info(results)").fetchall()}

    # -------------------------------------------------------------------------- writing
    @_guarded
    def initialise(self, study, plan, version: str) -> None:
        """Create the tables and write the study row and every planned run, in one
        transaction (all or nothing)."""
        n = study.base.n_dof
        paths = study.factor_paths
        fcols = "".join(f", {_q(p)}" for p in paths)
        mcols = "".join(f", {_q(m)} REAL" for m in metric_columns(n))
        con = self.con
        con.execute("BEGIN IMMEDIATE")
        try:
            con.execute(f"PRAGMA application_id = {APPLICATION_ID}")
            con.execute(
                "CREATE TABLE study (id INTEGER PRIMARY KEY CHECK (id = 1), study_toml TEXT "
                "NOT NULL, study_hash TEXT NOT NULL, base_scenario_toml TEXT NOT NULL, "
                "factor_paths TEXT NOT NULL, n_dof INTEGER NOT NULL, tdsmc_version TEXT, "
                "created_utc TEXT)"
            )
            con.execute(
                "CREATE TABLE planned (run_id TEXT PRIMARY KEY, condition INTEGER NOT NULL, "
                f"controller TEXT NOT NULL, seed INTEGER NOT NULL, factors TEXT NOT NULL, "
                f"controller_params TEXT{fcols})"
            )
            con.execute(
                "CREATE TABLE results (run_id TEXT PRIMARY KEY REFERENCES planned(run_id), "
                f"status TEXT NOT NULL, message TEXT, t_stop REAL{mcols}, finished_utc TEXT)"
            )
            con.execute(
                "INSERT INTO study VALUES (1, ?, ?, ?, ?, ?, ?, ?)",
                (study.text, study.hash, study.base_toml, json.dumps(paths), n, version,
                 time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())),
            )  # fmt: skip
            marks = ", ".join("?" * (6 + len(paths)))
            cp = plan.controller_params
            con.executemany(
                f"INSERT INTO planned VALUES ({marks})",
                [(r.run_id, r.condition, r.controller, r.seed,
                  dumps_strict(r.values, indent=None),
                  dumps_strict(cp[r.run_id].model_dump(mode="json"), indent=None)
                  if r.run_id in cp else None,
                  *(_cell(r.values.get(p)) for p in paths))
                 for r in plan.runs],
            )  # fmt: skip
            con.execute("COMMIT")
        except BaseException:
            with contextlib.suppress(sqlite3.Error):  # a full disk may have rolled it back
                con.execute("ROLLBACK")
            raise

    @_guarded
    def insert_result(self, run_id: str, row: dict) -> bool:
        """Insert one result in its own transaction; False if the run already had one."""
        if "funnel_exit_time_s" not in self._result_columns():  # a store of an older version
            row = {k: v for k, v in row.items() if k != "funnel_exit_time_s"}
        cols = ["run_id", *row, "finished_utc"]
        vals = [run_id, *row.values(), time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())]
        cur = self.con.execute(
            f"INSERT INTO results ({', '.join(map(_q, cols))}) VALUES "
            f"({', '.join('?' * len(cols))}) ON CONFLICT(run_id) DO NOTHING",
            vals,
        )
        return cur.rowcount == 1

    @_guarded
    def count(self, status: str | None = None) -> int:
        """The number of stored results (with ``status``, if given)."""
        if status is None:
            return self.con.execute("SELECT COUNT(*) FROM results").fetchone()[0]
        sql = "SELECT COUNT(*) FROM results WHERE status = ?"
        return self.con.execute(sql, (status,)).fetchone()[0]

    @_guarded
    def query(self, sql: str, params=()) -> list[tuple]:
        """Rows of a read query (SQLite failures translated)."""
        return self.con.execute(sql, params).fetchall()


def _uri_path(p: Path) -> str:
    from urllib.parse import quote

    return quote(str(p.absolute()))


def remove_store(directory) -> None:
    """Delete ``DIR/study.db`` and its WAL files (``--restart``), only if it is a tdsmc study
    store (readable, or damaged with our application id): another program's database or any
    other file is refused (:class:`StoreDamaged`), never deleted."""
    d = Path(directory)
    p = d / DB_NAME
    if os.path.lexists(p):
        if p.is_symlink() or not p.is_file():
            raise StoreDamaged([f"--out: {str(p)!r} is not a regular file; refusing to delete "
                                "it (--restart deletes only a tdsmc study store)"])  # fmt: skip
        if p.stat().st_size and not _header_is_tdsmc(p):
            Store(d, create=False).close()  # raises StoreDamaged unless it is ours
    for suffix in ("", "-wal", "-shm"):
        q = d / (DB_NAME + suffix)
        if os.path.lexists(q):
            q.unlink()


class StudyLock:
    """An advisory lock (``flock``) on ``DIR/study.db.lock`` (or ``DIR/name``) held while a
    study (or a tuning: ``tdsmc tune``) runs; the file holds the holder's pid. ``acquire``
    raises :class:`StudyLocked` at once if another process holds it. The lock dies with its
    process (kill -9 included): a file left behind by a killed process is taken over.

    ``release(discard=True)`` (a run refused before it stored anything) deletes the file if
    this lock created it, so that a refused run leaves its folder as it was. Deleting a lock
    file races with a process that has just opened it; ``acquire`` therefore checks, once it
    holds the lock, that the file it locked is still the one at the path, and starts again
    if not."""

    def __init__(self, directory, name: str = LOCK_NAME, command: str = "tdsmc study run",
                 what: str = "study") -> None:  # fmt: skip
        self.path = Path(directory) / name
        self.command, self.what = command, what
        self.fd: int | None = None
        #: whether this lock created the file (``release(discard=True)`` deletes it then)
        self.created = False

    def acquire(self) -> StudyLock:
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX (Windows): no lock is taken
            return self

        flags = os.O_RDWR | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
        for _ in range(1000):  # retries of a race: 1000 or 1001, the same  # pragma: no mutate
            try:
                fd, created = os.open(self.path, flags | os.O_CREAT | os.O_EXCL, 0o644), True
            except FileExistsError:
                try:
                    fd, created = os.open(self.path, flags), False
                except FileNotFoundError:  # deleted since: create it
                    continue
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                pid = _read_pid(fd)
                os.close(fd)
                raise StudyLocked(self.path.parent, pid, self.command, self.path.name,
                                  self.what) from None
            except BaseException:
                os.close(fd)
                raise
            if not _same_file(fd, self.path):  # deleted by a refused run while we opened it
                os.close(fd)
                continue
            self.fd, self.created = fd, created
            with contextlib.suppress(OSError):  # a full disk: the lock holds, the pid is not shown
                os.ftruncate(fd, 0)  # then the pid from byte 0: 0 or 1 alike  # pragma: no mutate
                os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
            return self
        raise StudyLocked(self.path.parent, None, self.command, self.path.name, self.what)

    def release(self, discard: bool = False) -> None:
        """Release the lock; with ``discard``, also delete the file if this lock created it."""
        if self.fd is not None:
            if discard and self.created and _same_file(self.fd, self.path):
                with contextlib.suppress(OSError):
                    os.unlink(self.path)  # while still held: see the class docstring
            with contextlib.suppress(OSError):
                os.ftruncate(self.fd, 0)
            os.close(self.fd)  # releases the flock
            self.fd = None

    def __enter__(self) -> StudyLock:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


def _same_file(fd: int, path: Path) -> bool:
    """Whether the open file ``fd`` is the file at ``path`` (not deleted or replaced)."""
    try:
        a, b = os.fstat(fd), os.stat(path, follow_symlinks=False)
    except OSError:
        return False
    return (a.st_dev, a.st_ino) == (b.st_dev, b.st_ino)


def new_dirs(path) -> list[Path]:
    """The folders of ``path`` that do not exist yet, deepest first (what ``mkdir -p`` would
    create), so that a refused run can remove what it made (:func:`remove_new_dirs`)."""
    out = []
    p = Path(os.path.abspath(os.fspath(path)))
    while not os.path.lexists(p) and p.parent != p:
        out.append(p)
        p = p.parent
    return out


def remove_new_dirs(dirs: list[Path]) -> None:
    """Remove the folders :func:`new_dirs` listed, deepest first, as long as they are empty
    (a folder that holds anything, another process's files included, is kept)."""
    for d in dirs:
        try:
            os.rmdir(d)
        except OSError:
            return


def _read_pid(fd: int) -> int | None:
    """The pid written in a held lock file (it may be being written: retry briefly)."""
    for _ in range(20):  # 20 or 21 tries of 10 ms alike  # pragma: no mutate
        try:
            text = os.pread(fd, 32, 0).decode("ascii", "replace").strip()  # a pid: < 32 digits  # pragma: no mutate
        except OSError:
            return None
        if text.isdigit():
            return int(text)
        time.sleep(0.01)
    return None
