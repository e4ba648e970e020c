"""Small pieces shared by tests (not a test module)."""


def rk4_hold(q, qd, u, acc, K, substeps=2):
    """Advance a scalar plant ``q'' = acc(q, u)`` over one control period ``K`` by ``substeps``
    classical RK4 steps with the input ``u`` held (zero-order hold). Returns ``(q, qd)``."""
    h = K / substeps
    for _ in range(substeps):
        k1q, k1v = qd, acc(q, u)
        k2q, k2v = qd + 0.5 * h * k1v, acc(q + 0.5 * h * k1q, u)
        k3q, k3v = qd + 0.5 * h * k2v, acc(q + 0.5 * h * k2q, u)
        k4q, k4v = qd + h * k3v, acc(q + h * k3q, u)
        q, qd = (
            q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q),
            qd + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v),
        )
    return q, qd


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@__import__("contextlib").contextmanager
def dask_cluster(tmp_path, env, n_workers):
    """A Dask scheduler and ``n_workers`` single-threaded workers on 127.0.0.1, started as
    subprocesses with ``env`` (their output in ``tmp_path/dask.log``); yields the scheduler's
    address once the workers have joined, and stops every process afterwards."""
    import os
    import signal
    import subprocess
    import sys
    import time

    import distributed

    address = f"tcp://127.0.0.1:{free_port()}"
    port = address.rsplit(":", 1)[1]
    procs = []
    log = open(tmp_path / "dask.log", "w")
    try:
        procs.append(subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
             "--port", port, "--no-dashboard"],
            env=env, cwd=tmp_path, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
        ))  # fmt: skip
        for i in range(n_workers):
            procs.append(subprocess.Popen(
                [sys.executable, "-m", "distributed.cli.dask_worker", address, "--nworkers", "1",
                 "--nthreads", "1", "--no-dashboard", "--host", "127.0.0.1",
                 "--local-directory", str(tmp_path / f"w{i}")],
                env=env, cwd=tmp_path, stdout=log, stderr=subprocess.STDOUT,
                start_new_session=True,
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
            client.wait_for_workers(n_workers, timeout=60)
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


@__import__("contextlib").contextmanager
def tmpfs(path, size="1M", read_only=False):
    """A small tmpfs mounted at ``path`` (created) for the duration: a disk that fills up, or a
    read-only one (where root's writes fail too). Skips the test, with the reason, where
    mounting is not possible (not root, no mount, a container without the capability)."""
    import os
    import shutil
    import subprocess

    import pytest

    if not hasattr(os, "geteuid") or os.geteuid() != 0 or shutil.which("mount") is None:
        pytest.skip("mounting a tmpfs needs root and mount(8)")
    path.mkdir(parents=True, exist_ok=True)
    opts = f"size={size}" + (",ro" if read_only else "")
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", opts, "tmpfs", str(path)],
                       capture_output=True, text=True)  # fmt: skip
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {r.stderr.strip() or r.returncode}")
    try:
        yield path
    finally:
        subprocess.run(["umount", "-l", str(path)], capture_output=True)


def fill_disk(folder) -> None:
    """Write a file into ``folder`` until its file system is full."""
    import os

    fd = os.open(os.path.join(folder, "filler"), os.O_WRONLY | os.O_CREAT, 0o644)
    try:
        while True:
            os.write(fd, b"\0" * 65536)
    except OSError:
        pass
    finally:
        os.close(fd)
