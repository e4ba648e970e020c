"""A study on a Dask distributed cluster (a scheduler and two workers started here, on
127.0.0.1 only) gives exactly the rows of a local run."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

import tdsmc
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


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _rows(d):
    from tdsmc.studies.store import Store

    with Store(d, create=False) as st:
        cols, rows = st.rows()
    drop = cols.index("wall_time_s")
    return [r[:drop] + r[drop + 1 :] for r in rows]


@pytest.fixture
def cluster(tmp_path):
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    procs = []
    log = open(tmp_path / "dask.log", "w")
    try:
        procs.append(subprocess.Popen(
            [*dask, "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
            env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
        ))  # fmt: skip
        for i in range(2):
            procs.append(subprocess.Popen(
                [sys.executable, "-m", "distributed.cli.dask_worker", address, "--nworkers", "1",
                 "--nthreads", "1", "--no-dashboard", "--host", "127.0.0.1",
                 "--local-directory", str(tmp_path / f"w{i}")],
                env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
            ))  # fmt: skip
        client = None
        deadline = time.monotonic() + 60
        while client is None:
            try:
                client = distributed.Client(address, timeout=5, set_as_default=False)
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.5)
        try:
            client.wait_for_workers(2, timeout=60)
        finally:
            client.close()
        yield address
    finally:
        for p in reversed(procs):
            try:
                os.killpg(p.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
        for p in procs:
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(timeout=15)
        log.close()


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
