"""Result files: the CSVs of a run and the ``summary.json`` that lets anyone repeat it exactly.

A results directory written by ``gvc-sim ROBOT --out DIR`` (or :func:`write_results`) holds

* ``<controller>.csv`` for each controller of the run: every recorded quantity at every
  recorded step (:meth:`SimulationResult.to_csv`, full double precision; read back by
  :func:`load_results`);
* ``summary.json``: the full configuration (robot file as given, its absolute path and
  SHA-256, the :class:`Scenario` fields, integrator mode, trajectory, package versions, the
  command line) and the comparison numbers. :func:`read_summary` turns it back into a
  :class:`RunRecord`; ``gvc-sim --from DIR/summary.json`` repeats the run.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import platform
import shutil
import tempfile
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

from .controllers import PAPER_CONTROLLERS, controller_class
from .result import SimulationResult
from .robot import Robot, check_input_file
from .scenario import Scenario
from .settings import check_recorded, numbers
from .trajectories.registry import SOURCE_KEYS

SUMMARY = "summary.json"
FORMAT = 2
"""Version of the summary.json layout (2: any controllers, conditions, the files written)."""
PACKAGES = ("gvc-pin", "pin", "numpy", "scipy", "matplotlib")


def sha256(path: str | Path) -> str | None:
    """SHA-256 of a file's bytes (hex), or ``None`` when ``path`` is not a file."""
    p = Path(path)
    if not p.is_file():
        return None
    return hashlib.sha256(p.read_bytes()).hexdigest()


def human_size(n_bytes: int) -> str:
    """A file size for people: ``"812 B"``, ``"3.4 kB"``, ``"12.3 MB"`` (powers of 1000)."""
    size = float(n_bytes)
    for unit in ("B", "kB", "MB", "GB"):
        if size < 999.95 or unit == "GB":
            return f"{size:.0f} {unit}" if unit == "B" else f"{size:.1f} {unit}"
        size /= 1000
    raise AssertionError  # pragma: no cover


def versions() -> dict[str, str]:
    """Installed versions of the packages a run depends on, and of Python."""
    out = {}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    out["python"] = platform.python_version()
    return out


def configuration(robot: Robot, scenario: Scenario, controllers: tuple[str, ...] | list[str]) -> dict[str, Any]:
    """Everything needed to repeat a run: the keys of summary.json other than ``results``."""
    source = Path(robot.source)
    return {
        "format": FORMAT,
        "robot": robot.source,
        "robot_resolved": str(source.resolve()) if source.exists() else robot.source,
        "robot_sha256": sha256(source),
        "robot_name": robot.name,
        "joints": robot.joint_names,
        "lock": list(robot.locked),
        "scenario": scenario.as_dict(),
        "controllers": list(controllers),
        "conditions": scenario.describe_conditions(),
        "plant_sha256": sha256(scenario.plant) if scenario.plant else None,
        "trajectory": _trajectory_record(robot, scenario),
        "integrator": {
            "method": "RK4, fixed step, Pinocchio ABA",
            "dt": scenario.dt,
            "duration": scenario.duration,
            "controller": "evaluated at every RK4 stage (continuous)"
            if scenario.control_every() == 0
            else "held over each step (sampled)"
            if scenario.control_rate is None
            else f"at {scenario.control_rate:g} Hz, zero-order hold",
            "record_every": scenario.recording(),
        },
        "versions": versions(),
    }


def _trajectory_record(robot: Robot, scenario: Scenario) -> dict[str, Any]:
    """The desired motion as summary.json records it: the paper's quintic as it always has, any
    other motion as its full table (every key, defaults filled in; a file's path and SHA-256)."""
    offset = scenario.as_dict()["offset"]
    if scenario.trajectory is None:
        return {
            "kind": "quintic (zero velocity and acceleration at both ends), then hold",
            "start": list(scenario.start),
            "goal": list(scenario.goal),
            "t_f": scenario.t_f,
            "start_offset": offset,
        }
    trajectory = scenario.make_trajectory(robot.model)
    table = trajectory.spec() if hasattr(trajectory, "spec") else dict(scenario.trajectory)
    source = {k: scenario.trajectory[k] for k in SOURCE_KEYS if k in scenario.trajectory}  # a TOML file's
    return {**table, **source, "start_offset": offset}


def write_results(
    out_dir: str | Path,
    robot: Robot,
    scenario: Scenario,
    results: Mapping[str, SimulationResult],
    summary: Mapping[str, Any] | None = None,
    command: str | None = None,
) -> list[Path]:
    """Write ``<controller>.csv`` for each result and ``summary.json``; returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    task = {"task_space": True} if scenario.task_space_in_files else {}  # the paper's run: its columns
    written = [r.write(out / f"{name}.csv", "csv", **task) for name, r in results.items()]
    doc = configuration(robot, scenario, tuple(results))
    if command is not None:
        doc["command"] = command
    doc["results"] = dict(summary or {})
    path = out / SUMMARY
    path.write_text(json.dumps(doc, indent=2, ensure_ascii=False) + "\n", encoding="utf-8")
    return [*written, path]


FIGURE_NAMES = tuple(
    f"{name}.{fmt}"
    for name in ("figure2", "figure3", "figure4", "comparison", "taskspace")
    for fmt in ("png", "pdf", "svg")
)
"""The figures an earlier gvc-sim run may have left (with ``animation.html`` and its CSVs)."""


@contextlib.contextmanager
def staged(out_dir: str | Path) -> Iterator[Path]:
    """Write a run's files into a temporary directory inside ``out_dir``; when the block ends
    without an error, move them into ``out_dir`` and remove the files of an earlier run there
    that this one did not write (those its summary.json lists, or gvc-sim's own names).
    On any error (divergence, disk full, a figure that cannot be drawn) nothing in ``out_dir``
    changes."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise OSError(20, "not a directory", str(out))
    out.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".gvc-sim-", dir=out))
    try:
        yield tmp
        old = _earlier_files(out)
        new = sorted(p.name for p in tmp.iterdir())
        if SUMMARY in new:  # the summary lists the run's files, so that the next run can remove them
            doc = json.loads((tmp / SUMMARY).read_text(encoding="utf-8"))
            doc["files"] = new
            (tmp / SUMMARY).write_text(json.dumps(doc, indent=2, ensure_ascii=False) + "\n", encoding="utf-8")
        for name in new:
            os.replace(tmp / name, out / name)
        for name in sorted(old - set(new)):
            (out / name).unlink(missing_ok=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _earlier_files(out: Path) -> set[str]:
    """The files of the gvc-sim run already in ``out``: those its summary.json lists, or, for a
    summary of an older gvc-sim that listed none, its controllers' CSVs, the figures and the 3-D
    page by their exact names. Without a gvc-sim summary.json nothing in ``out`` is gvc-sim's:
    no file of the user's is ever removed."""
    try:
        doc = json.loads((out / SUMMARY).read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        return set()
    if not isinstance(doc, dict) or not isinstance(doc.get("scenario"), dict):
        return set()
    listed = doc.get("files")
    if isinstance(listed, list) and all(isinstance(x, str) and "/" not in x and x for x in listed):
        return {*listed, SUMMARY}
    listed_controllers = doc.get("controllers")
    controllers = listed_controllers if isinstance(listed_controllers, list) else []
    names = {f"{c}.csv" for c in controllers if isinstance(c, str) and "/" not in c}
    return {n for n in (*names, *FIGURE_NAMES, "animation.html", SUMMARY) if (out / n).is_file()}


@dataclass(frozen=True)
class RunRecord:
    """A summary.json read back: the configuration of a run and its numbers."""

    path: Path
    robot: str
    robot_resolved: str | None
    robot_sha256: str | None
    scenario: Scenario
    controllers: tuple[str, ...]
    versions: dict[str, str] = field(default_factory=dict)
    lock: tuple[str, ...] = ()
    doc: dict[str, Any] = field(default_factory=dict, repr=False)

    def robot_path(self) -> str:
        """The robot file: as given if it exists from here, else the recorded absolute path."""
        if Path(self.robot).exists() or not self.robot_resolved or not Path(self.robot_resolved).exists():
            return self.robot
        return self.robot_resolved

    def warnings(self, check_robot: bool = True) -> list[str]:
        """What may make a repeat differ: a changed robot file, other package versions."""
        out = []
        robot_file = self.robot_path()
        digest = sha256(robot_file) if check_robot else None
        if self.robot_sha256 and digest and digest != self.robot_sha256:
            out.append(f"{robot_file} has changed since the run (its SHA-256 differs); results may differ")
        plant, plant_sha = self.scenario.plant, self.doc.get("plant_sha256")
        if plant and isinstance(plant_sha, str) and sha256(plant) not in (None, plant_sha):
            out.append(f"the plant {plant} has changed since the run (its SHA-256 differs); results may differ")
        recorded_motion = self.doc.get("trajectory")
        motion: dict[str, Any] = recorded_motion if isinstance(recorded_motion, dict) else {}
        for key, digest, effect in (
            ("file", "sha256", "results may differ"),  # a CSV of samples: the motion is read from it
            ("source", "source_sha256", "the run repeats the motion recorded in the summary"),  # a TOML file
        ):
            path, recorded = motion.get(key), motion.get(digest)
            if isinstance(path, str) and isinstance(recorded, str) and sha256(path) not in (None, recorded):
                out.append(f"the trajectory file {path} has changed since the run (its SHA-256 differs); {effect}")
        now = versions()
        changed = [f"{k} {v} (now {now[k]})" for k, v in self.versions.items() if k in now and now[k] != v]
        if changed:
            out.append("the run used " + ", ".join(changed) + "; numbers may differ in the last digits")
        return out


def _check_scenario(p: Path, d: dict[str, Any]) -> None:
    """Types and shapes of the recorded scenario: start and goal lists of finite numbers of one
    length; kd, lam, offset a number or a list (lists of one length, one per joint velocity, at
    most the number of coordinates); t_f, duration, dt positive numbers; ordering a string;
    sampled a boolean."""

    def bad(key: str, want: str) -> ValueError:
        return ValueError(
            f"{p}: bad scenario: {key} must be {want}, got {d[key]!r:.60}; give the summary.json of a run"
        )

    def check(keys: tuple[str, ...]) -> None:  # the schema's check of each field, in the reader's words
        for key in keys:
            want = check_recorded(key, d[key]) if key in d else None
            if want is not None:
                raise bad(key, want)

    check(("start", "goal"))
    if isinstance(d.get("start"), list) and isinstance(d.get("goal"), list) and len(d["start"]) != len(d["goal"]):
        raise ValueError(
            f"{p}: bad scenario: start has {len(d['start'])} coordinates and goal {len(d['goal'])}; "
            "give the summary.json of a run"
        )
    lengths = {}
    for key in ("kd", "lam", "offset"):
        if key not in d:
            continue
        value = d[key]
        if value is None and key == "kd":  # each controller's own default K_D
            continue
        try:
            numbers(key, value)  # the schema's check of a number or a list of them (its range comes later)
        except ValueError:
            raise bad(key, f"a number or a {'non-empty ' * isinstance(value, list)}list of finite numbers") from None
        if isinstance(value, list):
            lengths[key] = len(value)
    if len(set(lengths.values())) > 1:
        shown = ", ".join(f"{k} {n}" for k, n in lengths.items())
        raise ValueError(f"{p}: bad scenario: lists of different lengths ({shown}); give one value per joint")
    nq = len(d["start"]) if isinstance(d.get("start"), list) else None
    if lengths and nq is not None and max(lengths.values()) > nq:
        raise ValueError(
            f"{p}: bad scenario: {max(lengths.values())} values per joint for {nq} coordinates; give one per joint"
        )
    check(("t_f", "duration", "dt", "ordering", "sampled"))


def read_summary(path: str | Path) -> RunRecord:
    """Read a summary.json written by :func:`write_results` (or a results directory holding one).

    Raises ``ValueError`` with a one-line message naming the file and the key when the file is
    missing, not a regular file, too large, not JSON (or nested too deep), or when a field has
    the wrong type or shape (booleans are not numbers; start, goal, kd, lam, offset consistent
    with each other; strings where strings belong).
    """
    p = Path(path)
    if p.is_dir():
        p = p / SUMMARY
    doc = _summary_doc(p)
    _check_header(p, doc)
    _check_scenario(p, doc["scenario"])
    try:
        scenario = Scenario.from_dict(doc["scenario"])
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{p}: bad scenario: {exc}") from None
    lock = doc.get("lock") or []
    if not (isinstance(lock, list) and all(isinstance(x, str) for x in lock)):
        raise ValueError(f"{p}: 'lock' must be a list of joint names, got {lock!r:.60}")
    controllers = _controllers(p, doc)
    return RunRecord(
        path=p,
        robot=doc["robot"],
        robot_resolved=doc.get("robot_resolved"),
        robot_sha256=doc.get("robot_sha256"),
        scenario=scenario,
        controllers=controllers,
        versions=dict(doc.get("versions") or {}),
        lock=tuple(lock),
        doc=doc,
    )


def _summary_doc(p: Path) -> Any:
    """The JSON of a summary.json, or a one-line ValueError naming the file."""
    if not p.exists():
        raise ValueError(f"{p}: no such file; give the summary.json of a gvc-sim run")
    check_input_file(p, "summary.json of a gvc-sim run")
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{p}: not valid JSON ({exc}); give the summary.json of a gvc-sim run") from None
    except (RecursionError, MemoryError) as exc:
        raise ValueError(
            f"{p}: not readable ({type(exc).__name__}: nested too deep or too large); give the summary.json of a run"
        ) from None
    except OSError as exc:
        raise ValueError(f"{p}: cannot be read ({exc.strerror or exc}); give the summary.json of a run") from None
    return doc


def _check_header(p: Path, doc: Any) -> None:
    """The run's own fields (robot, format, strings, versions), each checked."""
    if not isinstance(doc, dict) or not isinstance(doc.get("scenario"), dict) or not isinstance(doc.get("robot"), str):
        raise ValueError(f"{p}: lacks 'robot' or 'scenario'; give the summary.json of a gvc-sim run")
    if not doc["robot"].strip():
        raise ValueError(f"{p}: 'robot' is empty; give the summary.json of a gvc-sim run")
    for key in ("robot", "robot_resolved"):
        if isinstance(doc.get(key), str) and "\x00" in doc[key]:
            raise ValueError(
                f"{p}: {key!r} holds a NUL character, no file has that name; give the summary.json of a run"
            )
    fmt = doc.get("format", FORMAT)
    if isinstance(fmt, bool) or not isinstance(fmt, int) or not 1 <= fmt <= FORMAT:
        raise ValueError(
            f"{p}: 'format' is {fmt!r:.60}; this gvc-sim reads summary.json formats 1 to {FORMAT} (a newer "
            "gvc-sim wrote it?)"
        )
    for key in ("robot_resolved", "robot_sha256", "robot_name", "command"):
        if doc.get(key) is not None and not isinstance(doc[key], str):
            raise ValueError(f"{p}: {key!r} must be a string, got {doc[key]!r:.60}")
    versions_ = doc.get("versions") or {}
    if not (isinstance(versions_, dict) and all(isinstance(v, str) for v in versions_.values())):
        raise ValueError(f"{p}: 'versions' must be a table of package versions (strings), got {versions_!r:.60}")


def _controllers(p: Path, doc: dict[str, Any]) -> tuple[str, ...]:
    """The recorded controllers (the paper's two when absent), each a registered one."""
    controllers = doc.get("controllers") or list(PAPER_CONTROLLERS)
    if not (isinstance(controllers, list | tuple) and all(isinstance(c, str) for c in controllers)):
        raise ValueError(f"{p}: 'controllers' must be a list of controller names, got {controllers!r:.60}")
    for c in controllers:
        try:
            controller_class(c)
        except ValueError as exc:
            raise ValueError(f"{p}: {exc}") from None
    return tuple(controllers)


def load_results(out_dir: str | Path) -> dict[str, SimulationResult]:
    """The results of a results directory, by controller (in the run's order), read back from
    its CSVs (each names its controller, step and recorded quantities)."""
    out = Path(out_dir)
    summary = out / SUMMARY
    if summary.is_file():
        names = read_summary(summary).controllers
        paths = [out / f"{name}.csv" for name in names if (out / f"{name}.csv").is_file()]
    else:
        paths = sorted(out.glob("*.csv"))
    found = {r.controller: r for r in (SimulationResult.read(p, format="csv") for p in paths)}
    if not found:
        raise ValueError(f"{out}: no result CSV; give a directory written by gvc-sim --out")
    return found


__all__ = [
    "SUMMARY",
    "RunRecord",
    "configuration",
    "human_size",
    "load_results",
    "read_summary",
    "sha256",
    "staged",
    "versions",
    "write_results",
]
