import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from gvc_pin import load_robot

ROOT = Path(__file__).resolve().parents[1]
YASUKAWA = ROOT / "robots" / "yasukawa.urdf"


@pytest.fixture(scope="session")
def yasukawa():
    return load_robot(YASUKAWA)


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)


def wait_for(predicate, timeout, what):
    """Poll ``predicate`` every 0.2 s until it holds; ``TimeoutError`` naming ``what`` after ``timeout`` s."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return
        time.sleep(0.2)
    raise TimeoutError(f"{what} did not happen within {timeout} s")


def _whole_json(path) -> bool:
    """The file exists and holds whole JSON (not half written)."""
    try:
        json.loads(path.read_text())
    except (OSError, ValueError):
        return False
    return True


@pytest.fixture(scope="session")
def dask_scheduler(tmp_path_factory):
    """The address of a local Dask cluster for the session: a scheduler and two one-thread workers
    (no nanny, gvc_pin preloaded), each its own process on 127.0.0.1, importing this checkout;
    skipped when the ``dask`` command is not installed beside this Python."""
    dask = Path(sys.executable).parent / "dask"
    if not dask.is_file():
        pytest.skip("the dask command is not installed beside this Python")
    tmp = tmp_path_factory.mktemp("dask")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    info = tmp / "scheduler.json"
    quiet = {"env": env, "stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    worker = ["--nthreads", "1", "--no-nanny", "--preload", "gvc_pin.study.runner", "--no-dashboard"]
    procs = []
    try:
        scheduler = [dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--scheduler-file", info]
        procs.append(subprocess.Popen([*scheduler, "--no-dashboard"], **quiet))
        wait_for(lambda: _whole_json(info), 60, "the Dask scheduler")
        for _ in range(2):
            cmd = [dask, "worker", "--scheduler-file", info, "--host", "127.0.0.1", *worker]
            procs.append(subprocess.Popen(cmd, cwd=tmp, **quiet))
        address = json.loads(info.read_text())["address"]
        from distributed import Client

        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)
        yield address
    finally:
        for p in reversed(procs):  # workers first, then the scheduler
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=5)
