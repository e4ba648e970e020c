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
"""

from __future__ import annotations

import json
import math
import sqlite3
import time
from pathlib import Path

from ..io import dumps_strict

DB_NAME = "study.db"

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
SCALARS = ("wall_time_s",)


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
    m = run_measures(res.t, res.q, res.q_ref, res.tau_cmd, res.tau_applied, sc.tau_max_array(),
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
    return row


def _cell(v):
    """A factor value as a column value: numbers and strings as they are, anything else (a
    vector, a table) as its JSON text (the ``factors`` column has every value as JSON)."""
    if v is None or isinstance(v, (bool, int, float, str)):
        return v
    return dumps_strict(v, indent=None)


class Store:
    """One connection to ``DIR/study.db`` (use from one thread)."""

    def __init__(self, directory, *, create: bool = True) -> None:
        self.dir = Path(directory)
        self.path = self.dir / DB_NAME
        if not create and not self.path.is_file():
            raise FileNotFoundError(2, f"no {DB_NAME}: not a study folder", str(self.dir))
        if create:
            self.dir.mkdir(parents=True, exist_ok=True)
        self.con = sqlite3.connect(self.path, timeout=30.0, isolation_level=None)
        self.con.execute("PRAGMA journal_mode=WAL")
        # NORMAL in WAL mode: a committed row survives any crash of the process (kill -9); only
        # a power loss can undo the last commits (never corrupting the file)
        self.con.execute("PRAGMA synchronous=NORMAL")
        self.con.execute("PRAGMA foreign_keys=ON")

    def close(self) -> None:
        self.con.close()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -------------------------------------------------------------------------- reading
    def info(self) -> dict | None:
        """The ``study`` row, or None if the store is empty."""
        try:
            row = self.con.execute(
                "SELECT study_toml, study_hash, base_scenario_toml, factor_paths, n_dof, "
                "tdsmc_version, created_utc FROM study"
            ).fetchone()
        except sqlite3.OperationalError:
            return None
        if row is None:
            return None
        keys = ("study_toml", "study_hash", "base_scenario_toml", "factor_paths", "n_dof",
                "tdsmc_version", "created_utc")  # fmt: skip
        d = dict(zip(keys, row, strict=True))
        d["factor_paths"] = json.loads(d["factor_paths"])
        return d

    def done_ids(self) -> set[str]:
        return {r[0] for r in self.con.execute("SELECT run_id FROM results")}

    def planned(self) -> list[dict]:
        rows = self.con.execute(
            "SELECT run_id, condition, controller, seed, factors FROM planned ORDER BY run_id"
        ).fetchall()
        return [{"run_id": r[0], "condition": r[1], "controller": r[2], "seed": r[3],
                 "factors": json.loads(r[4])} for r in rows]  # fmt: skip

    def rows(self) -> tuple[list[str], list[tuple]]:
        """Every planned run joined with its result (``status`` "pending" without one):
        ``(columns, rows)``, ordered by run id."""
        info = self.info()
        paths = info["factor_paths"]
        metrics = metric_columns(info["n_dof"])
        cols = ["run_id", "condition", "controller", "seed", "status", "message", "t_stop"]
        sel = (["p.run_id", "p.condition", "p.controller", "p.seed",
                "COALESCE(r.status, 'pending')", "r.message", "r.t_stop"]
               + [f"p.{_q(p)}" for p in paths] + [f"r.{_q(m)}" for m in metrics])  # fmt: skip
        sql = (f"SELECT {', '.join(sel)} FROM planned p LEFT JOIN results r "
               "ON r.run_id = p.run_id ORDER BY p.run_id")  # fmt: skip
        return cols + paths + metrics, self.con.execute(sql).fetchall()

    def result(self, run_id: str) -> dict | None:
        info = self.info()
        cols = ["status", "message", "t_stop"] + metric_columns(info["n_dof"])
        row = self.con.execute(
            f"SELECT {', '.join(map(_q, cols))} FROM results WHERE run_id = ?", (run_id,)
        ).fetchone()
        return None if row is None else dict(zip(cols, row, strict=True))

    # -------------------------------------------------------------------------- writing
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
            con.execute("ROLLBACK")
            raise

    def insert_result(self, run_id: str, row: dict) -> bool:
        """Insert one result in its own transaction; False if the run already had one."""
        cols = ["run_id", *row, "finished_utc"]
        vals = [run_id, *row.values(), time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())]
        cur = self.con.execute(
            f"INSERT INTO results ({', '.join(map(_q, cols))}) VALUES "
            f"({', '.join('?' * len(cols))}) ON CONFLICT(run_id) DO NOTHING",
            vals,
        )
        return cur.rowcount == 1


def remove_store(directory) -> None:
    """Delete ``DIR/study.db`` and its WAL files (``--restart``)."""
    d = Path(directory)
    for suffix in ("", "-wal", "-shm"):
        p = d / (DB_NAME + suffix)
        if p.exists():
            p.unlink()
