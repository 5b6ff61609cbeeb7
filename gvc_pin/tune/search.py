"""The optimizer loop: one Optuna study per controller, asked a generation of trials at a time.

Each generation asks every controller's study for its next ``batch`` trials (ask/tell), runs all
of them at once (:mod:`gvc_pin.tune.evaluate`: one batched simulation per controller and drawn
condition), writes their rows to ``DIR/parts/`` and then tells Optuna the objective values and
the constraint values (through the sampler's ``constraints_func``). A trial whose run failed
(diverged, refused) or whose objective is not finite is told as failed, which Optuna's samplers
leave out.

Determinism and resume: the sampler of generation g is built afresh with the seed
``SeedSequence([seed, g])`` (the same for every controller), so the trials depend on the seed
and the told history only. Optuna's storage (a journal file or SQLite in DIR) holds the trials;
a trial asked but not told (Ctrl-C) is evaluated on the next start with the values it was asked
with, or told from its rows when they were written, and no trial is evaluated twice.
"""

from __future__ import annotations

import math
import shutil
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import optuna
import pandas as pd

from ..study.store import difference, read_parts, write_part
from .evaluate import Evaluator, Job, constraint_value, points_of, trial_rows
from .spec import Tune, TuneError, metric_names

RECORD = "tune.json"
JOURNAL = "optuna.journal"
SQLITE = "optuna.sqlite3"


def open_dir(out: Path, tune: Tune, restart: bool) -> None:
    """Make ``out`` the directory of ``tune``: refuse one made for another tuning file (naming the
    first difference) unless ``restart``, which removes what an earlier tuning wrote there."""
    import json

    record = out / RECORD
    if restart and out.exists():
        for name in ("parts", "best", "comparison", "figures"):
            shutil.rmtree(out / name, ignore_errors=True)
        for name in (RECORD, JOURNAL, JOURNAL + ".lock", SQLITE, "trials.csv", "trials.parquet", "pareto.csv"):
            (out / name).unlink(missing_ok=True)
    if record.is_file():
        try:
            old = json.loads(record.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, ValueError, RecursionError) as exc:
            raise TuneError(f"{record}: unreadable ({exc}); rerun with --restart to start over") from None
        changes = difference(old.get("tune", {}) if isinstance(old, dict) else {}, tune.table)
        if changes:
            more = f" (and {len(changes) - 1} more)" if len(changes) > 1 else ""
            raise TuneError(
                f"{out} holds another tuning: {changes[0]}{more}; rerun with --restart to start over, "
                "or choose another --out"
            )
        return
    out.mkdir(parents=True, exist_ok=True)
    doc = {"tune": tune.table, "file": str(tune.path)}
    record.write_text(json.dumps(doc, indent=2, ensure_ascii=False) + "\n", encoding="utf-8")


def storage(out: Path, kind: str):
    """Optuna's storage in ``out``: a journal file (default) or an SQLite database."""
    if kind == "sqlite":
        return optuna.storages.RDBStorage(f"sqlite:///{(out / SQLITE).resolve()}")
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    return JournalStorage(JournalFileBackend(str(out / JOURNAL)))


def generation_seed(seed: int, generation: int) -> int:
    """The sampler seed of one generation (the same for every controller)."""
    return int(np.random.SeedSequence([seed, generation]).generate_state(1)[0])


def sampler(tune: Tune, seed: int, constraints: Callable | None):
    """The Optuna sampler of a generation: TPE (default for one objective), CMA-ES, random, or
    NSGA-II (default for several; its population is the batch)."""
    s = optuna.samplers
    if tune.sampler == "random":
        return s.RandomSampler(seed=seed)
    if tune.sampler == "cmaes":
        popsize = max(tune.batch, 4)  # fewer leaves CMA-ES no weights for its rank-μ update
        return s.CmaEsSampler(seed=seed, popsize=popsize, n_startup_trials=1, warn_independent_sampling=False)
    if tune.sampler == "nsga2":
        return s.NSGAIISampler(seed=seed, population_size=max(2, tune.batch), constraints_func=constraints)
    return s.TPESampler(seed=seed, constraints_func=constraints, multivariate=True)


def distributions(tune: Tune, controller: str) -> dict[str, optuna.distributions.BaseDistribution]:
    """Optuna's search space of one controller."""
    d = optuna.distributions
    return {
        p.name: d.IntDistribution(int(p.low), int(p.high), log=p.log)
        if p.integer
        else d.FloatDistribution(p.low, p.high, log=p.log)
        for p in tune.space_of(controller)
    }


@dataclass
class Outcome:
    """How a tuning ended: every trial row so far, trials computed now, interrupted by Ctrl-C."""

    rows: pd.DataFrame
    computed: int
    reused: int
    interrupted: bool = False


def _values(tune: Tune, row: dict[str, Any]) -> list[float] | None:
    if row["status"] != "ok":
        return None
    values = [float(row[m]) for m in tune.objectives]
    return values if all(math.isfinite(v) for v in values) else None


def run(
    tune: Tune,
    nv: int,
    out: Path,
    workers: int = 1,
    dask: str | None = None,
    restart: bool = False,
    progress: Callable[[int, int], None] | None = None,
    log: Callable[[str], None] | None = None,
) -> Outcome:
    """Tune every controller of ``tune`` into ``out`` (resuming what is there); ``progress(done,
    total)`` after each generation."""
    open_dir(out, tune, restart)
    verbosity = optuna.logging.get_verbosity()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            warnings.simplefilter("ignore", FutureWarning)  # constraints_func: kept, Optuna 4 has no set_constraint
            return _run(tune, nv, out, workers, dask, progress, log)
    finally:
        optuna.logging.set_verbosity(verbosity)


def _run(tune, nv, out, workers, dask, progress, log) -> Outcome:
    store = storage(out, tune.storage)
    metrics = metric_names(nv)
    told: dict[str, dict[int, list[float]]] = {name: {} for name in tune.controllers}
    D = len(tune.draws)

    def constraints_of(name: str) -> Callable:
        def constraints(trial) -> list[float]:  # read by the sampler when a trial is told
            return told[name].get(trial.number, [0.0])

        return constraints

    directions = [optuna.study.StudyDirection.MINIMIZE] * len(tune.objectives)
    studies = {
        name: optuna.create_study(storage=store, study_name=name, directions=directions, load_if_exists=True)
        for name in tune.controllers
    }
    saved = read_parts(out) if (out / "parts").is_dir() else pd.DataFrame()
    saved_rows = {}
    if len(saved):
        for r in saved.to_dict("records"):
            saved_rows[(r["controller"], int(r["run"]))] = {k: v for k, v in r.items() if k != "run"}
    total = tune.trials * len(tune.controllers)
    reused = sum(1 for s in studies.values() for t in s.get_trials(deepcopy=False) if t.state.is_finished())
    computed = 0
    interrupted = False
    if progress is not None:
        progress(reused, total)
    with Evaluator(workers, dask) as evaluator:
        try:
            while True:
                jobs: list[Job] = []
                for name, study in studies.items():
                    trials = study.get_trials(deepcopy=False)
                    pending = [t for t in trials if t.state == optuna.trial.TrialState.RUNNING]
                    g = (pending[0].number if pending else len(trials)) // tune.batch
                    study.sampler = sampler(tune, generation_seed(tune.seed, g), constraints_of(name))
                    if pending:
                        jobs += [Job(name, t.number, dict(t.params)) for t in pending]
                        continue
                    if len(trials) >= tune.trials:
                        continue
                    k = min((g + 1) * tune.batch, tune.trials) - len(trials)
                    for _ in range(k):
                        t = study.ask(distributions(tune, name))
                        jobs.append(Job(name, t.number, dict(t.params)))
                if not jobs:
                    break
                fresh = [j for j in jobs if (j.controller, j.number) not in saved_rows]
                if fresh:
                    rows = trial_rows(tune, fresh, evaluator.rows(points_of(tune, fresh)), metrics)
                    write_part(out, [{**{k: v for k, v in r.items() if k != "trial"}, "run": r["trial"]} for r in rows])
                    for r in rows:
                        saved_rows[(r["controller"], r["trial"])] = r
                    computed += len(fresh)
                for job in jobs:  # tell in a fixed order: controllers, then trial numbers
                    study = studies[job.controller]
                    row = saved_rows[(job.controller, job.number)]
                    violations = [c.violation(constraint_value(row, c, D)) for c in tune.constraints]
                    told[job.controller][job.number] = [min(v, 1e300) for v in violations] or [0.0]
                    values = _values(tune, row)
                    if values is None:
                        study.tell(job.number, state=optuna.trial.TrialState.FAIL)
                    else:
                        study.tell(job.number, values)
                if progress is not None:
                    done = sum(len(s.get_trials(deepcopy=False, states=_FINISHED)) for s in studies.values())
                    progress(done, total)
        except KeyboardInterrupt:
            interrupted = True
    table = read_parts(out) if (out / "parts").is_dir() else pd.DataFrame(columns=["run", "controller"])
    table = table.rename(columns={"run": "trial"})
    if log is not None and reused and not interrupted:
        log(f"{reused} trials were done already, {computed} computed now")
    return Outcome(table, computed, reused, interrupted)


_FINISHED = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.FAIL)


__all__ = ["Outcome", "generation_seed", "open_dir", "run", "sampler", "storage"]
