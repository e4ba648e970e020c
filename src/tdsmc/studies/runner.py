"""Run a study: plan it, store the plan, run every planned run without a result, store each
result as it arrives. Locally on a pool of threads (the compiled loop releases the GIL), or on
an existing Dask distributed cluster (``scheduler="tcp://HOST:PORT"``).

The process that runs the study is the only writer of ``DIR/study.db`` (one connection, one
transaction per result). Workers, local or remote, return plain rows.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path

from .plan import Plan, make_plan
from .spec import Study, StudyError, load_study
from .store import DB_NAME, Store, remove_store, result_row

__all__ = ["StudySummary", "open_study", "run_one", "run_study"]


@dataclass
class StudySummary:
    n_planned: int
    n_already_done: int
    n_run: int
    n_ok: int  # over the whole store
    n_failed: int  # over the whole store (any status but ok)
    wall_time_s: float


def _execute(run_id: str, scenario, controller, n_dof: int) -> dict:
    """Run one planned run (``controller``: a name or a parameter object) -> ``{run_id, row}``."""
    from ..sim import simulate

    try:
        res = simulate(scenario, controller)
        row = result_row(res, n_dof)
    except Exception as exc:  # a bug or an unexpected failure of one run: recorded, not fatal
        row = {"status": "error", "message": f"{type(exc).__name__}: {exc}"}
    return {"run_id": run_id, "row": row}


def run_one(spec: dict) -> dict:
    """Run one planned run from a plain, picklable description (what Dask workers receive):
    ``{"run_id", "scenario_toml", "controller", "n_dof"}`` and optionally
    ``"controller_params"`` (the controller's fields as a dict, when the study sets some).
    Returns ``{"run_id", "row"}``."""
    from ..scenario import Scenario

    sc = Scenario.from_toml(spec["scenario_toml"])
    controller = spec["controller"]
    if spec.get("controller_params") is not None:
        from ..controllers import controller_class

        controller = controller_class(controller)(**spec["controller_params"])
    return _execute(spec["run_id"], sc, controller, int(spec["n_dof"]))


def open_study(
    study: Study | str | Path, out, *, restart: bool = False
) -> tuple[Study, Plan, Store]:
    """Validate, plan and open (or create) the store in ``out``; refuse a different study.

    Raises :class:`StudyError` (a bad study file, a condition failing pre-flight, or ``out``
    holding another study without ``restart``)."""
    if not isinstance(study, Study):
        study = load_study(study)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise StudyError([f"--out: got {str(out)!r}; expected a folder (it is a file)"])
    plan = make_plan(study)
    if restart:
        remove_store(out)
    store = Store(out)
    info = store.info()
    if info is None:
        from .. import __version__

        store.initialise(study, plan, __version__)
        return study, plan, store
    if info["study_hash"] != study.hash:
        store.close()
        raise StudyError([
            f"--out: {str(out / DB_NAME)!r} holds a different study (created "
            f"{info['created_utc']}; its study file or base scenario differ from this one); "
            "expected the same study file to resume, another --out, or --restart to discard "
            "its results and start over"
        ])  # fmt: skip
    stored = {r["run_id"] for r in store.planned()}
    if stored != {r.run_id for r in plan.runs}:  # pragma: no cover - same hash, same plan
        store.close()
        raise StudyError([f"--out: the stored plan of {str(out / DB_NAME)!r} differs from "
                          "this study's plan; use --restart"])  # fmt: skip
    return study, plan, store


class _Progress:
    def __init__(self, total: int, done: int, enabled: bool, stream=None) -> None:
        self.total, self.done, self.failed = total, done, 0
        self.enabled = enabled
        self.stream = stream or sys.stderr
        self.last = 0.0

    def update(self, ok: bool, force: bool = False) -> None:
        self.done += 1
        self.failed += not ok
        now = time.monotonic()
        if self.enabled and (force or now - self.last >= 1.0 or self.done == self.total):
            self.last = now
            print(f"study: {self.done}/{self.total} done, {self.failed} failed",
                  file=self.stream, flush=True)  # fmt: skip


def run_study(study: Study | str | Path, out, *, workers: int | None = None,
              scheduler: str | None = None, restart: bool = False, progress: bool = True,
              on_result: Callable[[str, dict], None] | None = None) -> StudySummary:  # fmt: skip
    """Run (or resume) a study into folder ``out``; see :mod:`tdsmc.studies`."""
    from ..sim import default_workers

    t0 = time.perf_counter()
    study, plan, store = open_study(study, out, restart=restart)
    try:
        done = store.done_ids()
        pending = [r for r in plan.runs if r.run_id not in done]
        n_dof = study.base.n_dof
        prog = _Progress(len(plan.runs), len(done), progress)
        if progress:
            print(f"study: {len(plan.runs)} runs planned ({len(plan.conditions)} conditions x "
                  f"{len(study.controllers)} controllers), {len(done)} already done, "
                  f"{len(pending)} to run", file=sys.stderr, flush=True)  # fmt: skip

        def write(item: dict) -> None:
            store.insert_result(item["run_id"], item["row"])
            prog.update(item["row"]["status"] == "ok")
            if on_result is not None:
                on_result(item["run_id"], item["row"])

        if pending and scheduler:
            _run_dask(scheduler, plan, pending, n_dof, write)
        elif pending:
            n_workers = max(1, int(workers or default_workers()))
            _run_local(plan, pending, n_dof, n_workers, write)
        n_ok = store.con.execute("SELECT COUNT(*) FROM results WHERE status = 'ok'").fetchone()[0]
        n_all = store.con.execute("SELECT COUNT(*) FROM results").fetchone()[0]
    finally:
        store.close()
    return StudySummary(len(plan.runs), len(done), len(pending), n_ok, n_all - n_ok,
                        time.perf_counter() - t0)  # fmt: skip


def _run_local(plan: Plan, pending, n_dof: int, n_workers: int, write) -> None:
    window = 4 * n_workers  # runs in flight: what a kill -9 can lose
    todo = iter(pending)
    with ThreadPoolExecutor(max_workers=n_workers, thread_name_prefix="tdsmc-study") as pool:
        inflight = set()
        try:
            for r in todo:
                inflight.add(
                    pool.submit(_execute, r.run_id, plan.scenario_of(r), plan.controller_of(r),
                                n_dof)  # fmt: skip
                )
                if len(inflight) >= window:
                    finished, inflight = wait(inflight, return_when=FIRST_COMPLETED)
                    for f in finished:
                        write(f.result())
            while inflight:
                finished, inflight = wait(inflight, return_when=FIRST_COMPLETED)
                for f in finished:
                    write(f.result())
        except BaseException:
            for f in inflight:
                f.cancel()
            raise


def _run_dask(address: str, plan: Plan, pending, n_dof: int, write) -> None:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise StudyError(["--scheduler: dask distributed is not installed; expected "
                          "'pip install dask distributed' or no --scheduler"]) from None  # fmt: skip
    try:
        client = Client(address, timeout=30, set_as_default=False)
    except OSError as exc:
        raise StudyError([f"--scheduler: got {address!r}; cannot connect ({exc})"]) from None
    try:
        tomls: dict[int, str] = {}
        specs = []
        for r in pending:
            if r.condition not in tomls:
                tomls[r.condition] = plan.scenario_of(r).to_toml()
            params = plan.controller_params.get(r.run_id)
            specs.append({"run_id": r.run_id, "scenario_toml": tomls[r.condition],
                          "controller": r.controller, "n_dof": n_dof,
                          "controller_params": None if params is None
                          else params.model_dump(mode="python")})  # fmt: skip
        # keys equal to the run ids: a resubmitted run is the same task, never a second row
        futures = client.map(run_one, specs, key=[s["run_id"] for s in specs], pure=False)
        with client.as_current():
            for fut in as_completed(futures):
                write(fut.result())
                fut.release()
    finally:
        client.close()
