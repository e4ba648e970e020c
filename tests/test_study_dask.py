"""A study on a Dask distributed cluster (a scheduler and two workers started here, on
127.0.0.1 only) gives exactly the rows of a local run."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

import tdsmc
from _helpers import dask_cluster
from tdsmc.studies import run_study

distributed = pytest.importorskip("distributed")

SRC = str(Path(tdsmc.__file__).resolve().parents[1])

STUDY = """\
[study]
controllers = ["proposed", "gntsmc"]
samples = 3
seed = 5

[overrides]
"time.duration_s" = 2.5
"metrics.rmse_window_s" = [2.0, 2.5]

[[factor]]
path = "disturbance.terms.1.amplitude"
distribution = "loguniform"
low = 0.1
high = 10.0
"""


def _rows(d):
    from tdsmc.studies.store import Store

    with Store(d, create=False) as st:
        cols, rows = st.rows()
    drop = cols.index("wall_time_s")
    return [r[:drop] + r[drop + 1 :] for r in rows]


@pytest.fixture
def cluster(tmp_path):
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    with dask_cluster(tmp_path, env, 2) as address:
        yield address


def test_dask_rows_equal_local_rows(tmp_path, cluster):
    study = tmp_path / "d.toml"
    study.write_text(STUDY)
    local = run_study(study, tmp_path / "local", workers=2, progress=False)
    remote = run_study(study, tmp_path / "dask", scheduler=cluster, progress=False)
    assert (local.n_planned, local.n_ok) == (6, 6)
    assert (remote.n_planned, remote.n_run, remote.n_ok) == (6, 6, 6)
    assert _rows(tmp_path / "dask") == _rows(tmp_path / "local")
    # resuming on the cluster submits nothing
    again = run_study(study, tmp_path / "dask", scheduler=cluster, progress=False)
    assert (again.n_already_done, again.n_run) == (6, 0)
