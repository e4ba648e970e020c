"""Reading a study folder: export to CSV / Parquet, and the exact scenario of one row."""

from __future__ import annotations

import csv
import io
import math

from ..scenario import Scenario
from .plan import Condition, condition_scenario
from .spec import StudyError
from .store import PER_JOINT, Store


def _table(directory) -> tuple[list[str], list[tuple]]:
    with Store(directory, create=False) as st:
        if st.info() is None:
            raise StudyError([f"DIR: got {str(directory)!r}; its study.db holds no study"])
        return st.rows()


def export_csv(directory, path) -> int:
    """Write every planned run as one CSV row (empty cell for a value that does not exist),
    atomically; return the number of rows. Floats are written with ``repr`` (round-trip)."""
    from ..io import atomic_write_text

    cols, rows = _table(directory)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow(["" if v is None else repr(v) if isinstance(v, float) else v for v in r])
    atomic_write_text(path, buf.getvalue())
    return len(rows)


def parquet_problem() -> list[str]:
    try:
        import pyarrow  # noqa: F401
        import pyarrow.parquet  # noqa: F401
    except ImportError:
        return ["--parquet: pyarrow is not installed; expected 'pip install pyarrow' or --csv"]
    return []


def export_parquet(directory, path) -> int:
    """Write every planned run as one Parquet row (null where a value does not exist)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from ..io import atomic_write_bytes

    cols, rows = _table(directory)
    table = pa.table({c: [r[i] for r in rows] for i, c in enumerate(cols)})
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    atomic_write_bytes(path, sink.getvalue().to_pybytes())
    return len(rows)


def rerun_scenario(directory, run_id: str) -> tuple[Scenario, str, dict | None]:
    """The exact scenario and controller (its name, or its parameters when the study set some of
    its fields) of run ``run_id`` of a study folder, and its stored result (None if it has
    none yet)."""
    with Store(directory, create=False) as st:
        info = st.info()
        if info is None:
            raise StudyError([f"DIR: got {str(directory)!r}; its study.db holds no study"])
        row = st.con.execute(
            "SELECT condition, controller, seed, factors, controller_params FROM planned "
            "WHERE run_id = ?", (run_id,)
        ).fetchone()
        if row is None:
            import difflib

            ids = [r[0] for r in st.con.execute("SELECT run_id FROM planned")]
            close = difflib.get_close_matches(run_id, ids, n=1)  # close[0]: any n  # pragma: no mutate
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise StudyError([f"RUN_ID: got {run_id!r}; expected a run id of the study such "
                              f"as {ids[0]!r}{hint}"])  # fmt: skip
        stored = st.result(run_id)
    import json

    base = Scenario.from_toml(info["base_scenario_toml"])
    cond = Condition(row[0], row[2], json.loads(row[3]))  # index unused below  # pragma: no mutate
    controller = row[1]
    if row[4] is not None:  # the study set some of this controller's fields
        from ..controllers import controller_class

        controller = controller_class(controller)(**json.loads(row[4]))
    return condition_scenario(base, cond), controller, stored


def compare_metrics(metrics: dict, stored: dict, peak_torque=None) -> list[str]:
    """Names of the stored metrics that differ from a run's ``metrics.json`` (wall time
    excepted; ``peak_torque`` compared when given)."""
    diffs = []
    if metrics["status"] != stored["status"]:
        diffs.append("status")
    for name in PER_JOINT:
        vals = peak_torque if name == "peak_torque" else metrics.get(name)
        if vals is None:
            continue
        for j, v in enumerate(vals):
            s = stored.get(f"{name}_{j + 1}")
            same = (v is None and s is None) or (
                v is not None and s is not None and (v == s or (math.isnan(v) and math.isnan(s)))
            )
            if not same:
                diffs.append(f"{name}_{j + 1}")
    return diffs
