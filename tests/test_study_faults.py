"""gvc-study under faults and limits: infeasible points as rows, studies of any size, a locked
directory, kill -9, a dead Dask worker, a full disk, foreign lines on stderr, a resume that
resolves otherwise (issue 18, points 2-5 and 7)."""

import errno
import json
import os
import signal
import socket
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from gvc_pin.study import load
from gvc_pin.study.cli import main as gvc_study
from gvc_pin.study.execute import execute
from gvc_pin.study.spec import read

from conftest import ROOT, YASUKAWA, wait_for

ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
STUDY = [sys.executable, "-m", "gvc_pin.study.cli"]


def _study(tmp_path, text, name="s.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _errors(err: str) -> list[str]:
    return [ln for ln in err.splitlines() if not ln.startswith("gvc-study: warning: ")]


def _parts(out):
    return sorted((out / "parts").glob("part-*.parquet"))


SIX = f"""
[base]
robot = "{YASUKAWA}"
duration = 0.2
[grid]
kd = [3, 9, 27]
lambda = [6, 12]
"""


@pytest.fixture(scope="module")
def six(tmp_path_factory):
    """The SIX study run whole on one process: (study file, its table)."""
    tmp = tmp_path_factory.mktemp("six")
    path = _study(tmp, SIX)
    return path, execute(read(path), tmp / "out", workers=1, quiet=True).table


@pytest.fixture(scope="module")
def six_long(tmp_path_factory):
    """SIX with runs of 1 s (long enough to be killed in): (study file, its table run whole)."""
    tmp = tmp_path_factory.mktemp("six_long")
    path = _study(tmp, SIX.replace("0.2", "1"))
    return path, execute(read(path), tmp / "out", workers=1, quiet=True).table


# --- point 2: a valid point that cannot run is a row -------------------------------------------


def test_a_point_of_too_many_steps_is_a_refused_row_and_the_others_run(tmp_path, capsys):
    """The issue's kd = [3, 9, 1e6]: the automatic step of K_D = 1e6 needs more than --max-steps."""
    path = _study(tmp_path, f'[base]\nrobot = "{YASUKAWA}"\nduration = 3\n[grid]\nkd = [3, 9, 1e6]\n')
    assert gvc_study([str(path), "--dry-run", "--workers", "1"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "3 runs" and any(ln.startswith("1 of the runs cannot run") for ln in out), out
    path = _study(tmp_path, f'[base]\nrobot = "{YASUKAWA}"\nduration = 0.1\nmax-steps = 100\n[grid]\nkd = [3, 1e6]\n')
    assert gvc_study([str(path), "--out", str(tmp_path / "o"), "--workers", "1", "--no-plots", "-q"]) == 0
    df = load(tmp_path / "o")
    assert df["status"].tolist() == ["ok", "ok", "refused", "refused"]
    assert df["controller"].tolist() == ["classical", "gvc"] * 2
    assert df.loc[2:, "message"].str.contains("max_steps = 100").all() and df.loc[2:, "e_final"].isna().all()


# --- point 3: bounded studies ----------------------------------------------------------------

BILLION = f"""
[base]
robot = "{YASUKAWA}"
[grid]
kd = {{start = 1, stop = 1000, num = 1000}}
lambda = {{start = 1, stop = 100, num = 1000}}
[random]
n = 1000
seed = 5
payload = {{low = 0, high = 2}}
"""


def test_a_billion_runs_are_counted_at_once_and_any_run_made_alone(tmp_path):
    study = read(_study(tmp_path, BILLION))
    assert len(study.points) == 10**9
    last = study.points[10**9 - 1]  # grid point 999 999 (kd 1000, lambda 100), draw 999
    assert (last.run, last.options["kd"], last.options["lambda"]) == (10**9 - 1, 1000, 100)
    p = study.points[123_456_789]  # grid point 123 456 = kd index 123, lambda index 456; draw 789
    assert (p.options["kd"], p.options["lambda"]) == (124, np.linspace(1, 100, 1000)[456])
    child = np.random.SeedSequence(5).spawn(790)[789]  # the seed numpy's spawn gives draw 789
    assert p.seed == int(child.generate_state(1)[0])
    assert p.options["payload"] == np.random.default_rng(p.seed).uniform(0, 2)


def test_a_study_over_the_limit_is_one_line(tmp_path, capsys):
    path = _study(tmp_path, BILLION)
    for extra in ([], ["--dry-run"]):
        assert gvc_study([str(path), "--out", str(tmp_path / "o"), *extra]) == 2
        (line,) = capsys.readouterr().err.splitlines()
        assert line.startswith("gvc-study: error: ") and "1e+09 runs is over the limit of 10000000" in line
        assert "--max-runs" in line
    assert gvc_study([str(path), "--max-runs", "999999999", "--dry-run"]) == 2
    assert "over the limit of 999999999" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_a_million_runs_dry_run_counts_them_first(tmp_path, capsys):
    path = _study(
        tmp_path, f'[base]\nrobot = "{YASUKAWA}"\nduration = 0.1\n[random]\nn = 1000000\nkd = {{low = 5, high = 15}}\n'
    )
    assert gvc_study([str(path), "--dry-run", "--workers", "2"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "1000000 runs" and out[1].startswith("about 2000000 rows")
    assert any("spread over the study" in ln for ln in out)


def test_the_table_written_a_few_runs_at_a_time_is_the_whole_table(six, tmp_path, monkeypatch):
    """Runs handed out and the table written in windows of 4 run ids (the default is 10 000)."""
    import gvc_pin.study.execute
    import gvc_pin.study.store

    path, df = six
    monkeypatch.setattr(gvc_pin.study.store, "WINDOW", 4)
    monkeypatch.setattr(gvc_pin.study.execute, "WINDOW", 4)
    outcome = execute(read(path), tmp_path / "w", workers=1, chunk=3, quiet=True)
    assert len(_parts(tmp_path / "w")) == 2 + 1  # chunks never span windows: 3 + 1, then 2
    pd.testing.assert_frame_equal(outcome.table, df)
    csv = pd.read_csv(tmp_path / "w" / "runs.csv", keep_default_na=False, na_values=[""])
    assert len(csv) == len(df) and csv.columns.tolist() == df.columns.tolist()


def test_memory_does_not_grow_with_the_number_of_runs(tmp_path, monkeypatch):
    """Handing out the first chunk of a study of a million runs (and the 'done' record of all of
    them) costs what one window of runs costs (here 500 runs), not what a million runs would."""
    import tracemalloc

    import gvc_pin.study.execute
    from gvc_pin.study.execute import chunks
    from gvc_pin.study.store import done_mask

    WINDOW = 500
    monkeypatch.setattr(gvc_pin.study.execute, "WINDOW", WINDOW)

    text = f'[base]\nrobot = "{YASUKAWA}"\n[random]\nn = 1000000\nkd = {{low = 5, high = 15}}\n'
    study = read(_study(tmp_path, text))
    tracemalloc.start()
    try:
        done = done_mask(tmp_path / "nothing-yet", len(study.points))
        first = next(chunks(study, done, 50))
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert len(first) == 50 and done.nbytes == 10**6
    one_point = 1000  # bytes: a Point with its options and params dicts, at least
    assert peak < 3 * WINDOW * one_point + done.nbytes  # a million points would be 1e9 bytes


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_an_unreachable_dask_scheduler_is_one_line_and_writes_nothing(six, tmp_path, monkeypatch, capsys):
    import gvc_pin.study.execute

    monkeypatch.setattr(gvc_pin.study.execute, "CONNECT_TIMEOUT", 1.0)
    path, _ = six
    out = tmp_path / "o"
    address = f"tcp://127.0.0.1:{_free_port()}"
    assert gvc_study([str(path), "--out", str(out), "--dask", address]) == 2
    (line,) = _errors(capsys.readouterr().err)  # (beside the paper arm's own warnings)
    assert line.startswith(f"gvc-study: error: --dask {address}: no scheduler answered within 1 s")
    assert not out.exists()


# --- point 4: faults survived ----------------------------------------------------------------


def test_a_directory_in_use_is_refused_and_a_dead_holder_holds_nothing(six, tmp_path, capsys):
    path, df = six
    out = tmp_path / "o"
    out.mkdir()
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "from gvc_pin.study.store import locked; import sys, time\n"
            f"with locked(__import__('pathlib').Path({str(out)!r})):\n    print('held', flush=True); time.sleep(120)",
        ],
        env=ENV,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        assert gvc_study([str(path), "--out", str(out), "--workers", "1", "--no-plots", "-q"]) == 2
        (line,) = _errors(capsys.readouterr().err)
        assert f"is in use by another gvc-study (pid {holder.pid})" in line and "--out" in line
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait(timeout=10)
    assert gvc_study([str(path), "--out", str(out), "--workers", "1", "--no-plots", "-q"]) == 0
    pd.testing.assert_frame_equal(load(out), df)


def _kill_when(command, out, predicate):
    proc = subprocess.Popen(command, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        wait_for(lambda: predicate() or proc.poll() is not None, 120, "the moment to kill")
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    return proc.returncode


def test_kill_9_at_any_moment_then_the_same_command_gives_the_uninterrupted_table(six_long, tmp_path):
    path, whole = six_long
    out = tmp_path / "out"
    command = [*STUDY, str(path), "--out", str(out), "--workers", "1", "--chunk", "1", "--no-plots", "-q"]
    # killed as soon as it made its directory, then once two chunks are written
    _kill_when(command, out, lambda: (out / "study.json").exists())
    _kill_when(command, out, lambda: len(_parts(out)) >= 2)
    assert 2 <= len(_parts(out)) < 6 and not (out / "runs.parquet").exists()
    # and what a kill inside a write leaves: half a part and half a table beside the files, never in them
    (out / "parts" / ".part-000000005-deadbeef.parquet.0badc0de.tmp").write_bytes(b"PAR1 half")
    (out / ".runs.parquet.0badc0de.tmp").write_bytes(b"PAR1 half")
    assert gvc_study(command[len(STUDY) :]) == 0  # the same command (here in this process)
    pd.testing.assert_frame_equal(load(out), whole)
    assert not list(out.rglob("*.tmp"))


def test_a_full_disk_while_writing_parts_is_one_line_and_the_parts_written_stay_valid(
    six, tmp_path, monkeypatch, capsys
):
    path, df = six
    out = tmp_path / "o"
    real = pd.DataFrame.to_parquet
    calls = []

    def fills_up(self, target, *args, **kwargs):
        calls.append(target)
        if len(calls) == 3:  # the third part: the disk is full half way through
            open(target, "wb").write(b"PAR1 half")
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(self, target, *args, **kwargs)

    monkeypatch.setattr(pd.DataFrame, "to_parquet", fills_up)
    argv = [str(path), "--out", str(out), "--workers", "1", "--chunk", "1", "--no-plots", "-q"]
    assert gvc_study(argv) == 2
    (line,) = _errors(capsys.readouterr().err)
    assert line.startswith("gvc-study: error: cannot write") and "No space left on device" in line
    assert "the 2 parts written are intact" in line and "rerun the same command" in line
    parts = _parts(out)
    assert len(parts) == 2 and not list(out.rglob("*.tmp"))
    for p in parts:
        assert len(pd.read_parquet(p)) == 2  # whole: one run, two controllers
    monkeypatch.setattr(pd.DataFrame, "to_parquet", real)
    assert gvc_study(argv) == 0
    pd.testing.assert_frame_equal(load(out), df)


def test_a_dask_worker_killed_mid_study_leaves_no_row_missing(six_long, tmp_path):
    dask = os.path.join(os.path.dirname(sys.executable), "dask")
    if not os.path.isfile(dask):
        pytest.skip("the dask command is not installed beside this Python")
    path, whole = six_long
    info = tmp_path / "scheduler.json"
    worker = ["--nthreads", "1", "--no-nanny", "--no-dashboard", "--host", "127.0.0.1"]
    quiet = {"env": ENV, "stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    procs = [
        subprocess.Popen(
            [dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard", "--scheduler-file", info],
            **quiet,
        )
    ]
    try:
        wait_for(lambda: info.exists() and "address" in info.read_text(), 60, "the Dask scheduler")
        address = json.loads(info.read_text())["address"]
        for _ in range(2):
            procs.append(subprocess.Popen([dask, "worker", address, *worker], cwd=tmp_path, **quiet))
        from distributed import Client

        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)
        import threading

        out, result = tmp_path / "out", {}
        argv = [str(path), "--out", str(out), "--dask", address, "--chunk", "1", "--no-plots", "-q"]
        study = threading.Thread(target=lambda: result.update(code=gvc_study(argv)))
        study.start()
        try:
            wait_for(lambda: len(_parts(out)) >= 1 or not study.is_alive(), 120, "a first chunk")
            procs[1].send_signal(signal.SIGKILL)  # one worker dies, likely with a chunk in hand
        finally:
            study.join(timeout=300)
        assert result["code"] == 0
        pd.testing.assert_frame_equal(load(out), whole)
    finally:
        for p in reversed(procs):
            p.kill()
            p.wait(timeout=10)


# --- point 5: every line on stderr is gvc-study's own -----------------------------------------


def test_every_stderr_line_is_gvc_studys_and_each_warning_names_its_run(tmp_path):
    """A step beyond the stability limit (gvc-sim warns), runs that diverge, figures of NaNs."""
    text = f"""
[base]
robot = "{YASUKAWA}"
duration = 0.5
dt = 0.1
[grid]
kd = [9, 200]
lambda = [6, 12]
"""
    path = _study(tmp_path, text)
    done = subprocess.run(
        [*STUDY, str(path), "--out", str(tmp_path / "o"), "--workers", "1"],
        env=ENV,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    lines = done.stderr.splitlines()
    assert lines and all(ln.startswith("gvc-study: ") for ln in lines), lines
    warnings = [ln for ln in lines if ln.startswith("gvc-study: warning: ")]
    assert any("stability limit" in ln for ln in warnings), warnings
    for ln in warnings:
        assert ln.startswith(("gvc-study: warning: run ", "gvc-study: warning: robot ", "gvc-study: warning: figures:"))


# --- point 7: a study is what its file resolved to --------------------------------------------


def test_a_resume_that_resolves_otherwise_is_refused_naming_the_difference(tmp_path, monkeypatch, capsys):
    import gvc_pin.controllers.registry as registry
    from gvc_pin.controllers import Classical, available_controllers

    path = _study(tmp_path, f'[base]\nrobot = "{YASUKAWA}"\nduration = 0.02\ncontroller = "all"\n[grid]\nkd = [3, 9]\n')
    out = tmp_path / "o"
    argv = [str(path), "--out", str(out), "--workers", "1", "--chunk", "1", "--no-plots", "-q"]
    assert gvc_study(argv) == 0
    doc = json.loads((out / "study.json").read_text())
    assert doc["resolved"]["controllers"] == {"all": list(available_controllers())}
    assert doc["resolved"]["versions"]["gvc-pin"]
    _parts(out)[1].unlink()  # as if interrupted; then a plug-in is installed

    class Extra(Classical):
        pass

    monkeypatch.setitem(registry._registry, "extra-law", Extra)
    assert gvc_study(argv) == 2
    (line,) = _errors(capsys.readouterr().err)
    assert "resolved otherwise: controllers.all is [" in line and "'extra-law']" in line and "--restart" in line
    assert gvc_study([*argv, "--restart"]) == 0
    assert "extra-law" in load(out)["controller"].tolist()


def _workers_of(pid: int) -> list[int]:
    """The worker processes of a local pool: children of ``pid`` started by multiprocessing's spawn."""
    out = []
    for task in os.listdir(f"/proc/{pid}/task"):
        for child in open(f"/proc/{pid}/task/{task}/children").read().split():
            cmdline = open(f"/proc/{child}/cmdline", "rb").read()
            if b"spawn_main" in cmdline and b"resource_tracker" not in cmdline:
                out.append(int(child))
    return out


@pytest.mark.skipif(not os.path.exists("/proc/self/task"), reason="needs /proc to find the worker processes")
def test_a_local_worker_killed_mid_study_leaves_no_row_missing(six_long, tmp_path):
    import threading

    path, whole = six_long
    out, said, result = tmp_path / "out", [], {}

    def study():
        result["outcome"] = execute(read(path), out, workers=2, chunk=1, quiet=True, log=said.append)

    thread = threading.Thread(target=study)
    thread.start()
    try:
        wait_for(lambda: len(_parts(out)) >= 1 or not thread.is_alive(), 120, "a first chunk")
        workers = _workers_of(os.getpid())
        assert workers, "no worker process found"
        os.kill(workers[0], signal.SIGKILL)  # likely mid-chunk; between chunks breaks the pool too
    finally:
        thread.join(timeout=300)
    assert any("a worker died" in line and "sent again to a new pool" in line for line in said), said
    pd.testing.assert_frame_equal(result["outcome"].table, whole)
