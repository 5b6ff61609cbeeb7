"""``gvc-sim ROBOT --bench``: what the simulation costs, against raw Pinocchio calls and the
shared floor.

The floor is ``minimal_loop.py`` (the project's definition of "naive": the leanest honest Python
loop on raw Pinocchio calls, RK4 with the controller at every stage, both paper laws), run as a
fresh process in the same bench run as the thing it is compared with (:func:`floor_us`; found
through ``$GVC_PIN_FLOOR`` or ``../shared/bench/``). Per-call figures are medians over repeats in
microseconds, measured in one process; whole commands (``gvc-sim``, ``gvc-study``) are timed as
fresh processes, as a user meets them. The batched lock-step simulator (:mod:`gvc_pin.batch`) is
timed against the batch size (``--bench``) and on whole studies (``--bench-batch``).
"""

from __future__ import annotations

import functools
import itertools
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np
import pinocchio as pin
from threadpoolctl import threadpool_limits

from .controllers import PAPER_CONTROLLERS, Controller, available_controllers
from .gvc import ORDERINGS
from .metrics import metrics
from .robot import Robot, load_robot
from .scenario import Scenario, controllers_of, default_scenario, run
from .simulate import time_grid
from .trajectories import sample

CL, GVC = PAPER_CONTROLLERS


def one_blas_thread(function):
    """Run a benchmark on one BLAS thread, as the simulator runs (:func:`gvc_pin.simulate.simulate`):
    the calls timed outside a run (a torque evaluation, a raw call) would otherwise use every core
    for their small matrix products, and their ratios would say nothing of the run."""

    @functools.wraps(function)
    def timed(*args, **kwargs):
        with threadpool_limits(limits=1, user_api="blas"):
            return function(*args, **kwargs)

    return timed


RAW_CALLS = ("crba", "computeCoriolisMatrix", "computeGeneralizedGravity", "rnea", "aba", "cholesky.decompose")


def _batch(fn: Callable[[], object], min_time: float) -> int:
    """Calls per batch so that a batch lasts at least ``min_time`` seconds."""
    number = 1
    while True:
        start = time.perf_counter()
        for _ in range(number):
            fn()
        if time.perf_counter() - start >= min_time:
            return number
        number *= 2


def warm_up(seconds: float = 0.5) -> None:
    """Keep the processor busy for a moment, so that the first timings are not of a cold one."""
    end = time.perf_counter() + seconds
    x = np.ones(8)
    while time.perf_counter() < end:
        x = x * 1.0


def median_us(fns: dict[str, Callable[[], object]], repeat: int = 15, min_time: float = 0.005) -> dict[str, float]:
    """µs per call of each function: the median over ``repeat`` rounds, each round timing one
    batch of every function in turn (so a slow spell of the machine hits all of them alike)."""
    batches = {name: _batch(fn, min_time) for name, fn in fns.items()}
    samples: dict[str, list[float]] = {name: [] for name in fns}
    for _ in range(repeat):
        for name, fn in fns.items():
            number = batches[name]
            start = time.perf_counter()
            for _ in range(number):
                fn()
            samples[name].append((time.perf_counter() - start) / number)
    return {name: 1e6 * statistics.median(x) for name, x in samples.items()}


def stage_times(scenario: Scenario) -> np.ndarray:
    """The times at which RK4 asks the controller for a torque during the motion (t, t+h/2,
    t+h/2, t+h, ...), so per-call timings see what the simulator sees."""
    h = scenario.dt
    ks = np.arange(max(int(scenario.t_f / h), 1)) * h
    return np.column_stack([ks, ks + h / 2, ks + h / 2, ks + h]).ravel()


def _torque_call(controller, scenario: Scenario, q: np.ndarray, v: np.ndarray) -> Callable[[], object]:
    """One torque evaluation per call, cycling over the stage times (prepared, as simulate does)."""
    times = stage_times(scenario)
    q_d, v_d, a_d = sample(controller.trajectory, times)
    ws, x = controller.workspace(), controller.initial_state()
    stages = itertools.cycle(list(zip(times.tolist(), zip(q_d, v_d, a_d, strict=True), strict=True)))

    def call():
        t, ref = next(stages)
        return controller.torque_and_rate(ws, t, q, v, ref, x) if x.size else controller.torque(ws, t, q, v, ref)

    return call


def _raw_calls(model: pin.Model, q: np.ndarray, v: np.ndarray) -> dict[str, Callable[[], object]]:
    """The Pinocchio algorithms the controllers and the plant use, ready to time."""
    data = model.createData()
    pin.crba(model, data, q)
    return {
        "crba": lambda: pin.crba(model, data, q),
        "computeCoriolisMatrix": lambda: pin.computeCoriolisMatrix(model, data, q, v),
        "computeGeneralizedGravity": lambda: pin.computeGeneralizedGravity(model, data, q),
        "rnea": lambda: pin.rnea(model, data, q, v, v),
        "aba": lambda: pin.aba(model, data, q, v, v),
        "cholesky.decompose": lambda: pin.cholesky.decompose(model, data),
    }


@one_blas_thread
def bench(robot: Robot, scenario: Scenario, chosen: tuple[str, ...] = PAPER_CONTROLLERS) -> dict[str, dict[str, float]]:
    """The table of ``gvc-sim --bench``: per-call costs (µs) and their ratios; the torque of every
    ``chosen`` controller (``--controller``) is timed beside the paper's pair."""
    warm_up()
    model = robot.model
    q, _ = scenario.initial_state(model)
    v = np.full(model.nv, 0.7)
    lr, jr = (controllers_of(model, scenario.with_(ordering=o), PAPER_CONTROLLERS) for o in ORDERINGS)
    controllers = {CL: lr[CL], f"{GVC} (loduha-ravani)": lr[GVC], f"{GVC} (jain-rodriguez)": jr[GVC]}
    others = tuple(n for n in chosen if n not in PAPER_CONTROLLERS)
    controllers.update(controllers_of(model, scenario, others))
    timed = median_us(
        {**_raw_calls(model, q, v), **{name: _torque_call(c, scenario, q, v) for name, c in controllers.items()}}
    )
    raw = {name: timed[name] for name in RAW_CALLS}
    per_call = {name: timed[name] for name in controllers}
    per_call["classical"] = per_call.pop(CL)

    steps = len(np.arange(round(scenario.duration / scenario.dt) + 1)) - 1
    ours, naive, loop = [], [], []
    for _ in range(3):  # interleaved, like the per-call timings
        start = time.perf_counter()
        results = run(robot, scenario, PAPER_CONTROLLERS)
        ours.append(time.perf_counter() - start)
        loop.append({name: r.wall_time / steps * 1e6 for name, r in results.items()})
        naive.append(sum(floor_us(robot.source, scenario.duration).values()))
    rk4 = {name: statistics.median(x[name] for x in loop) for name in loop[0]}
    ours_step = statistics.median(ours) / steps * 1e6
    naive_step = statistics.median(naive)

    as_written = raw["crba"] + raw["computeCoriolisMatrix"] + raw["computeGeneralizedGravity"]
    gvc = per_call[f"{GVC} (loduha-ravani)"]
    ratios = {
        "classical / (crba + Coriolis + gravity)": per_call["classical"] / as_written,
        "classical / (2 rnea), the calls it makes": per_call["classical"] / (2 * raw["rnea"]),
        "gvc / (crba + Coriolis + gravity + decompose)": gvc / (as_written + raw["cholesky.decompose"]),
        "gvc / (2 rnea + crba), the calls it makes": gvc / (2 * raw["rnea"] + raw["crba"]),
        "RK4 step gvc / (4 aba)": rk4[GVC] / (4 * raw["aba"]),
        "gvc-sim run / naive loop (minimal_loop.py), per simulated step": ours_step / naive_step,
    }
    whole = command_per_step(robot, scenario)
    ratios["gvc-sim command (T30 - T3) / naive loop, per step"] = whole["per step, both laws [µs]"] / naive_step
    return {
        "raw Pinocchio call [µs]": raw,
        "torque evaluation at the RK4 stage times [µs]": per_call,
        "RK4 step, controller at every stage [µs]": rk4,
        "per simulated step, both controllers, everything recorded [µs]": {
            "gvc-sim run": ours_step,
            "naive loop (minimal_loop.py, median of 3)": naive_step,
        },
        "gvc-sim command, files and figures written [s, µs]": whole,
        "ratios": ratios,
        **batch_rows(robot, scenario),
    }


def scaling_row(robot: Robot, scenario: Scenario, steps: int = 200) -> dict[str, float]:
    """One row of ``--bench-scaling``: µs per call and per RK4 step (``steps`` steps of the
    robot's default scenario, controller at every stage)."""
    model = robot.model
    q, _ = scenario.initial_state(model)
    v = np.full(model.nv, 0.7)
    built = controllers_of(model, scenario, PAPER_CONTROLLERS)
    timed = median_us({**_raw_calls(model, q, v), **{n: _torque_call(c, scenario, q, v) for n, c in built.items()}})
    short = scenario.with_(duration=steps * scenario.dt)
    step: dict[str, list[float]] = {name: [] for name in PAPER_CONTROLLERS}
    for _ in range(3):
        for name in PAPER_CONTROLLERS:
            step[name].append(run(robot, short, (name,))[name].wall_time / steps * 1e6)
    raw = timed["crba"] + timed["computeCoriolisMatrix"] + timed["computeGeneralizedGravity"]
    raw += timed["cholesky.decompose"]
    return {
        "nv": float(model.nv),
        "crba+C+G+chol": raw,
        "aba": timed["aba"],
        "classical": timed[CL],
        "gvc": timed[GVC],
        "gvc/raw": timed[GVC] / raw,
        "RK4 step CL": statistics.median(step[CL]),
        "RK4 step GVC": statistics.median(step[GVC]),
    }


@one_blas_thread
def bench_scaling(paper_arm: str | None = None) -> str:
    """``gvc-sim --bench-scaling``: the paper's arm, ur5, panda without fingers and a 30-link chain."""
    robots = [load_robot(paper_arm)] if paper_arm else []
    robots += [load_robot("ur5"), load_robot("panda", lock=("panda_finger_joint1", "panda_finger_joint2"))]
    robots.append(chain_robot(30))
    warm_up()
    return format_scaling({r.name: scaling_row(r, default_scenario(r)) for r in robots})


def format_scaling(rows: dict[str, dict[str, float]]) -> str:
    """The ``--bench-scaling`` table, µs against nv."""
    cols = list(next(iter(rows.values())))
    lines = [
        "µs per call, medians (torque: one evaluation of the law at the RK4 stage times; RK4 step: 4 stages with ABA)",
        f"{'robot':<12}" + "".join(f"{c:>15}" for c in cols),
    ]
    for name, row in rows.items():
        cells = "".join(f"{row[c]:>15.0f}" if c == "nv" else f"{row[c]:>15.2f}" for c in cols)
        lines.append(f"{name:<12}{cells}")
    return "\n".join(lines)


def format_bench(robot: Robot, table: dict[str, dict[str, float]]) -> str:
    lines = [f"{robot.name}: nv = {robot.nv}, medians of repeated runs in one process"]
    for section, rows in table.items():
        lines.append(f"\n{section}")
        for name, value in rows.items():
            lines.append(f"  {name:<56}{value:>10.2f}{'x' if section == 'ratios' else ''}")
    return "\n".join(lines)


def chain_robot(n: int) -> Robot:
    """A generated serial chain of n revolute joints (axes alternating z, y), 0.1 m, 1 kg links."""
    model = pin.Model()
    model.name = f"chain{n}"
    parent = 0
    for k in range(n):
        joint = pin.JointModelRZ() if k % 2 == 0 else pin.JointModelRY()
        placement = pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.1 if k else 0.0]))
        parent = model.addJoint(parent, joint, placement, f"joint{k + 1}")
        inertia = pin.Inertia(1.0, np.array([0.0, 0.0, 0.05]), np.diag([0.004, 0.004, 0.001]))
        model.appendBodyToJoint(parent, inertia, pin.SE3.Identity())
    model.gravity.linear = np.array([0.0, 0.0, -9.81])
    geom = pin.GeometryModel()
    return Robot(model.name, "generated", model, geom, geom, pin.neutral(model))


BATCH_SIZES = (1, 10, 100, 1000)
"""The batch sizes of ``--bench``'s batched section."""
STUDY_RUNS = 1000
"""Runs per law of ``--bench-batch``'s gain study."""


def _batchable(model: pin.Model, scenario: Scenario) -> dict[str, Controller]:
    """One built controller of every registered law that has a batched form (the ordering of
    ``scenario``), by name."""
    from .batch import can_batch

    built = controllers_of(model, scenario, available_controllers())
    return {name: c for name, c in built.items() if can_batch(c)}


def _gain_controllers(model: pin.Model, scenario: Scenario, name: str, B: int) -> list:
    """B controllers ``name`` of ``scenario`` with K_D from 3 to 30 (a gain study; the default
    K_D's scale for a rate gain)."""
    base = _batchable(model, scenario)[name].K_D.max() / 9.0
    return [controllers_of(model, scenario.with_(kd=float(k * base)), (name,))[name] for k in np.linspace(3, 30, B)]


def _raw_batched(model: pin.Model, B: int, threads: int = 1) -> dict[str, Callable[[], object]]:
    """The batched Pinocchio and numpy calls of one RK4 stage, on B random states."""
    from .controllers.batched import mass_matrices, mass_matrices_rnea
    from .dynamics import without_gravity

    rng = np.random.default_rng(0)
    q = np.array([pin.randomConfiguration(model) for _ in range(B)])
    v = rng.uniform(-1, 1, (B, model.nv))
    pool, pool0, data = (
        pin.ModelPool(model, threads),
        pin.ModelPool(without_gravity(model), threads),
        model.createData(),
    )
    out = np.empty_like(v)
    M = mass_matrices(model, data, q)
    return {
        "rneaInParallel": lambda: pin.rneaInParallel(threads, pool, q.T, v.T, v.T, out.T),
        "abaInParallel": lambda: pin.abaInParallel(threads, pool, q.T, v.T, v.T, out.T),
        "M: one crba per run (the default)": lambda: mass_matrices(model, data, q, M),
        "M: its columns by one rneaInParallel": lambda: mass_matrices_rnea(threads, pool0, q),
        "numpy cholesky of the stack of M": lambda: np.linalg.cholesky(M),
    }


def batch_rows(robot: Robot, scenario: Scenario, sizes: tuple[int, ...] = BATCH_SIZES) -> dict[str, dict[str, float]]:
    """``--bench``'s batched section: µs per run and RK4 step of each batched law against the
    batch size B (the integration, 1 thread, median of 3), and the batched raw calls per state."""
    from .batch import simulate_batch
    from .plant import nominal

    model = robot.model
    q0, _ = scenario.initial_state(model)
    plant = nominal(model)
    per_step: dict[str, float] = {}
    for name in _batchable(model, scenario):
        for B in sizes:
            ctrls = _gain_controllers(model, scenario, name, B)
            steps = max(5, min(100, 10_000 // B))
            walls = []
            for _ in range(3):
                out = simulate_batch(
                    plant, ctrls, np.tile(q0, (B, 1)), None, steps * scenario.dt, scenario.dt, results=False
                )
                walls.append(out.wall_time)
            per_step[f"{name}, B = {B}"] = statistics.median(walls) / (B * steps) * 1e6
    B = max(sizes)
    raw = {f"{k}, B = {B}": us / B for k, us in median_us(_raw_batched(model, B), repeat=5).items()}
    return {
        "batched RK4 step, 1 thread [µs per run and step]": per_step,
        "batched raw call, 1 thread [µs per state]": raw,
    }


FLOOR_ENV = "GVC_PIN_FLOOR"
"""Environment variable naming the shared floor, ``minimal_loop.py`` (the leanest naive loop)."""
FLOOR_PLACES = ("../shared/bench/minimal_loop.py", "shared/bench/minimal_loop.py")
"""Where the floor is looked for when the variable is unset: beside the working directory, then
beside the repository (relative to the package's parent folder)."""


def floor_script() -> Path:
    """The shared floor ``minimal_loop.py``: ``$GVC_PIN_FLOOR``, else the first of
    :data:`FLOOR_PLACES` that exists; a ValueError naming the variable when none does."""
    import os

    given = os.environ.get(FLOOR_ENV)
    if given:
        path = Path(given)
        if not path.is_file():
            raise ValueError(f"{FLOOR_ENV}={given}: no such file; point it at the shared minimal_loop.py")
        return path
    roots = (Path.cwd(), Path(__file__).resolve().parents[1])
    for root in roots:
        for place in FLOOR_PLACES:
            if (root / place).is_file():
                return (root / place).resolve()
    raise ValueError(f"the naive loop minimal_loop.py was not found; set {FLOOR_ENV}=PATH/TO/minimal_loop.py")


def floor_us(urdf: str, duration: float = 3.0) -> dict[str, float]:
    """µs per simulated step of each paper law in the shared floor (``minimal_loop.py URDF
    DURATION``, a fresh interpreter with one BLAS thread, as the simulator runs), by law name."""
    env = {**_one_thread_env(), "PYTHONHASHSEED": "0"}
    out = subprocess.run(
        [sys.executable, str(floor_script()), urdf, repr(duration)], capture_output=True, text=True, env=env
    )
    if out.returncode != 0:
        raise RuntimeError(f"minimal_loop.py {urdf} failed: {out.stderr.strip().splitlines()[-1:]}")
    per = {}
    for line in out.stdout.splitlines():  # "classical 130.2 us/step final_error 2.136e-03"
        name, us, *_ = line.split()
        per[name] = float(us)
    return per


def _one_thread_env() -> dict[str, str]:
    import os

    return {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def _command_wall(argv: list[str], cwd: str) -> float:
    """Wall seconds of a whole command (a fresh interpreter), which must succeed."""
    start = time.perf_counter()
    out = subprocess.run(argv, capture_output=True, text=True, cwd=cwd, env=_one_thread_env())
    wall = time.perf_counter() - start
    if out.returncode != 0:
        raise RuntimeError(f"{' '.join(argv[2:4])} failed: {(out.stderr.strip().splitlines() or ['?'])[-1]}")
    return wall


GAIN_STUDY = """[base]
robot = {robot!r}
controller = "classical,gvc"
duration = {duration!r}
dt = {dt!r}
[grid]
kd = {{start = 3, stop = 30, num = {kd_num}}}
lambda = {{start = 4, stop = 43, num = {lambda_num}}}
"""
"""``--bench-batch``'s gain study: the paper's scenario, both paper laws, :data:`GAIN_GRID` =
25 K_D x 40 Λ = 1000 runs."""
GAIN_GRID = (25, 40)
"""K_D and Λ values of :data:`GAIN_STUDY`."""
ROBUST_STUDY = """[base]
robot = {robot!r}
controller = "classical,gvc"
model-error = 20
duration = {duration!r}
dt = {dt!r}
[random]
n = {draws}
seed = 1
payload = {{low = 0.0, high = 2.0}}
"""
"""``--bench-batch``'s robustness study: :data:`ROBUST_DRAWS` = 500 draws of ±20 % model error with
a 0-2 kg payload at the tool, both paper laws: every run has a plant of its own."""
ROBUST_DRAWS = 500
"""Draws of :data:`ROBUST_STUDY`."""


def study_wall(
    robot: Robot,
    scenario: Scenario,
    text: str,
    workers: int | None = None,
    plots: bool = True,
    sizes: Mapping[str, int] | None = None,
) -> float:
    """Wall seconds of ``gvc-study`` on the study ``text`` (formatted with the robot's URDF, the
    scenario's duration and step and ``sizes``: ``kd_num``, ``lambda_num``, ``draws``), run as a
    user runs it: a fresh process, its table and (unless not ``plots``) its figures."""
    sizes = {"kd_num": GAIN_GRID[0], "lambda_num": GAIN_GRID[1], "draws": ROBUST_DRAWS, **(sizes or {})}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "study.toml"
        path.write_text(text.format(robot=_source(robot), duration=scenario.duration, dt=scenario.dt, **sizes))
        argv = [sys.executable, "-c", "import sys; from gvc_pin.study.cli import main; sys.exit(main())"]
        argv += [str(path), "--out", str(Path(tmp) / "out"), "-q"]
        if workers is not None:
            argv += ["--workers", str(workers)]
        if not plots:
            argv.append("--no-plots")
        return _command_wall(argv, tmp)


def _source(robot: Robot) -> str:
    """The robot's URDF as a command run in another folder finds it (a stock name as it is)."""
    path = Path(robot.source)
    return str(path.resolve()) if path.is_file() else robot.source


def startup_wall(module: str) -> float:
    """Wall seconds of a fresh interpreter importing ``module`` (a command's fixed start-up), the
    smaller of two."""
    with tempfile.TemporaryDirectory() as tmp:
        return min(_command_wall([sys.executable, "-c", f"import {module}"], tmp) for _ in range(2))


def command_per_step(robot: Robot, scenario: Scenario, long: float = 30.0, short: float = 3.0) -> dict[str, float]:
    """The whole ``gvc-sim`` command as a user meets it (a fresh process: both laws, CSVs,
    summary.json and every figure written): (T_long − T_short) per simulated step of both laws,
    so that the fixed costs (start-up, drawing) cancel out; the figures' share of each run (the
    same run with ``--no-plots`` subtracted), and what a step costs without them."""
    base = [sys.executable, "-c", "import sys; from gvc_pin.cli import main; sys.exit(main())", _source(robot)]
    base += ["--dt", repr(scenario.dt), "-q"] + (["--lock", ",".join(robot.locked)] if robot.locked else [])
    runs: dict[str, tuple[float, list[str]]] = {
        "short": (short, []),
        "long": (long, []),
        "bare": (short, ["--no-plots"]),
        "long bare": (long, ["--no-plots"]),
    }
    wall: dict[str, list[float]] = {key: [] for key in runs}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(2):  # interleaved; the smaller of each counts
            for key, (duration, extra) in runs.items():
                argv = [*base, "--duration", repr(duration), *extra, "--out", "out"]
                wall[key].append(_command_wall(argv, tmp))
    steps = round((long - short) / scenario.dt)
    t = {key: min(times) for key, times in wall.items()}
    figures = t["short"] - t["bare"]
    return {
        f"T{short:g}: {short:g} s run [s]": t["short"],
        f"T{long:g}: {long:g} s run [s]": t["long"],
        "per step, both laws [µs]": (t["long"] - t["short"]) / steps * 1e6,
        f"{short:g} s run without figures (--no-plots) [s]": t["bare"],
        f"the figures' share of the {short:g} s run [s]": figures,
        f"the figures' share of the {short:g} s run [%]": 100 * figures / t["short"],
        f"{long:g} s run without figures (--no-plots) [s]": t["long bare"],
        f"the figures' share of the {long:g} s run [s]": t["long"] - t["long bare"],
        "per step without figures, both laws [µs]": (t["long bare"] - t["bare"]) / steps * 1e6,
    }


def _run_per_step(robot: Robot, scenario: Scenario, long: float = 30.0, short: float = 3.0) -> float:
    """µs per simulated step of both laws of :func:`gvc_pin.scenario.run` in this process, every
    result recorded: (T_long − T_short) per step, the smaller of two."""
    walls = {}
    for duration in (short, long):
        walls[duration] = min(_run_wall(robot, scenario.with_(duration=duration)) for _ in range(2))
    return (walls[long] - walls[short]) / round((long - short) / scenario.dt) * 1e6


def _run_wall(robot: Robot, scenario: Scenario) -> float:
    start = time.perf_counter()
    run(robot, scenario, PAPER_CONTROLLERS)
    return time.perf_counter() - start


def _gap(ratio: float, target: float, wall: float, allowed: float) -> dict[str, float]:
    """The row that says how far a whole command misses its target, in seconds (none when it
    meets it)."""
    return {"MISSES the target: over it by [s]": wall - allowed} if ratio > target else {}


@one_blas_thread
def bench_batched(
    robot: Robot,
    scenario: Scenario,
    gain_grid: tuple[int, int] = GAIN_GRID,
    draws: int = ROBUST_DRAWS,
    command: tuple[float, float] = (3.0, 30.0),
) -> dict[str, dict[str, float]]:
    """The table of ``gvc-sim --bench-batch``: three whole commands against the shared floor
    (``minimal_loop.py``, timed in the same run: before, between and after them), each a ratio
    with its target and, under it, what its time is made of, measured in the same run (and, when
    it misses the target, by how many seconds):

    1. ``gvc-study`` on :data:`GAIN_STUDY` (``gain_grid``, 1000 runs x 2 laws) / 1000 naive runs
       (target 1/15): start-up, the batched integration and the results' metrics (timed here, in
       process, shared over the study's workers), the rest (orchestration: workers, batches,
       tables) and the figures (the study minus the same with ``--no-plots``);
    2. ``gvc-study`` on :data:`ROBUST_STUDY` (``draws``, 500 runs x 2 laws, a plant each) / 500
       naive runs (target 1/6): start-up, the runs' ``pin.aba`` (one per run and RK4 stage, at
       its per-call cost timed here), the rest (the laws, orchestration, tables) and the figures;
    3. one ``gvc-sim`` command (``command``: T3 and T30), (T30 − T3) per step / the naive loop's
       step (target 0.5): the simulation in process per step, the files, and the figures' share.

    A naive run is both laws of the floor over the scenario's duration."""
    from .batch import simulate_batch
    from .plant import nominal
    from .study.execute import default_workers

    warm_up()
    steps = len(time_grid(scenario.duration, scenario.dt)) - 1
    floors: list[float] = []

    def naive_step() -> float:  # µs per step of both laws
        floors.append(sum(floor_us(robot.source, scenario.duration).values()))
        return floors[-1]

    sizes = {"kd_num": gain_grid[0], "lambda_num": gain_grid[1], "draws": draws}
    naive_step()
    gain = study_wall(robot, scenario, GAIN_STUDY, sizes=sizes)
    gain_bare = study_wall(robot, scenario, GAIN_STUDY, plots=False, sizes=sizes)
    naive_step()
    robust = study_wall(robot, scenario, ROBUST_STUDY, sizes=sizes)
    robust_bare = study_wall(robot, scenario, ROBUST_STUDY, plots=False, sizes=sizes)
    naive_step()
    short, long = command
    whole_command = command_per_step(robot, scenario, long=long, short=short)
    naive_step()
    floor = statistics.median(floors)
    naive_run_s = floor * steps * 1e-6
    start_study = startup_wall("gvc_pin.study.cli")

    model, B = robot.model, gain_grid[0] * gain_grid[1]
    q0, _ = scenario.initial_state(model)
    plant = nominal(model)
    study: dict[str, float] = {}
    total = integration = 0.0
    for name in PAPER_CONTROLLERS:
        ctrls = _gain_controllers(model, scenario, name, B)
        start = time.perf_counter()
        out = simulate_batch(
            plant, ctrls, np.tile(q0, (B, 1)), None, scenario.duration, scenario.dt, scenario.sampled,
            record_every=scenario.recording(), diagnostics=False,
        )  # fmt: skip
        rows = [metrics(r, scenario.t_f) for r in out.results]  # what gvc-study keeps of each run
        wall = time.perf_counter() - start
        assert len(rows) == B
        total += wall
        integration += out.wall_time
        study[f"{name}: {B} runs batched, results and metrics [s]"] = wall
        study[f"{name}: of which the integration [s]"] = out.wall_time
    study["both laws, per run and step [µs]"] = total / (2 * B * steps) * 1e6
    study[f"  ratio to {B} naive runs"] = total / (B * naive_run_s)

    workers = default_workers()  # gvc-study's
    q, _ = scenario.initial_state(model)
    aba_us = median_us(_raw_calls(model, q, np.full(model.nv, 0.7)), repeat=7)["aba"]
    aba = 4 * steps * 2 * draws * aba_us * 1e-6 / workers
    in_process = _run_per_step(robot, scenario, long=long, short=short)
    per_step = whole_command["per step, both laws [µs]"]
    bare_step = whole_command["per step without figures, both laws [µs]"]
    gain_ratio, robust_ratio, command_ratio = gain / (B * naive_run_s), robust / (draws * naive_run_s), per_step / floor
    floor_title = f"whole commands against the shared floor ({scenario.duration:g} s at dt = {scenario.dt:g})"
    gain_rows = {
        "wall time [s]": gain,
        f"ratio to {B} naive runs (target <= 1/15 = 0.067)": gain_ratio,
        **_gap(gain_ratio, 1 / 15, gain, B * naive_run_s / 15),
        "  made of: start-up (interpreter and imports) [s]": start_study,
        f"  made of: batched integration (in process) / {workers} workers [s]": integration / workers,
        f"  made of: results and metrics (in process) / {workers} workers [s]": (total - integration) / workers,
        "  made of: the rest: workers, batches, tables (--no-plots minus the above) [s]": (
            gain_bare - start_study - total / workers
        ),
        "  made of: figures (the study minus --no-plots) [s]": gain - gain_bare,
    }
    robust_rows = {
        "wall time [s]": robust,
        f"ratio to {draws} naive runs (target <= 1/6 = 0.167)": robust_ratio,
        **_gap(robust_ratio, 1 / 6, robust, draws * naive_run_s / 6),
        "  made of: start-up (interpreter and imports) [s]": start_study,
        f"  made of: pin.aba, 4 per run and step ({aba_us:.2f} µs each) / {workers} workers [s]": aba,
        "  made of: the rest: the laws, workers, tables (--no-plots minus the above) [s]": (
            robust_bare - start_study - aba
        ),
        "  made of: figures (the study minus --no-plots) [s]": robust - robust_bare,
        "  pin.aba's share of the study [%]": 100 * aba / robust,
    }
    command_rows = {
        **whole_command,
        "ratio to the naive loop's step (target <= 0.5)": command_ratio,
        **({"MISSES the target: over it per step by [µs]": per_step - 0.5 * floor} if command_ratio > 0.5 else {}),
        "  made of: the run in process (both laws, everything recorded) per step [µs]": in_process,
        "  made of: the files and the rest (--no-plots per step minus the above) [µs]": bare_step - in_process,
        "  made of: figures (per step with them minus --no-plots; < 0: the longer run hides more) [µs]": (
            per_step - bare_step
        ),
        f"the figures' share of the {short:g} s run / one naive run (issue 22's 1 s: {1 / naive_run_s:.3g})": (
            whole_command[f"the figures' share of the {short:g} s run [s]"] / naive_run_s
        ),
    }
    return {
        floor_title: {"naive run, both laws (minimal_loop.py, median of 4) [s]": naive_run_s},
        f"1. gvc-study, gain study, {B} runs x 2 laws": gain_rows,
        f"2. gvc-study, robustness study, {draws} runs x 2 laws, a plant each": robust_rows,
        f"3. one gvc-sim command, (T{long:g} - T{short:g}) per step": command_rows,
        f"in process: {B} runs x 2 laws, K_D 3 to 30, the batched integration": study,
    }


def format_bench_batched(robot: Robot, table: dict[str, dict[str, float]]) -> str:
    """The ``--bench-batch`` table: each section's rows, a ratio's gap and what its time is made
    of indented under it."""
    lines = [f"{robot.name}: nv = {robot.nv}, whole commands as fresh processes, the batched simulation in one"]
    width = max(62, *(len(name) + 2 for rows in table.values() for name in rows))
    for section, rows in table.items():
        lines.append(f"\n{section}")
        lines.extend(f"  {name:<{width}}{value:>12.4g}" for name, value in rows.items())
    return "\n".join(lines)
