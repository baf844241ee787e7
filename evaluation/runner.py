"""Seeded, resumable trial runner: object sets x planners x trials (paper Sec. VII, Appendix I).

A run lives in one folder (``config.json``, ``trials.jsonl``; see :mod:`evaluation.records`).
The runner plans the run's units (each protocol owns its units, :mod:`evaluation.protocols`),
runs them in this process or on a process pool, and writes every record as its trial finishes.
A resumed run reads the existing records (dropping a truncated last line, which an interrupted
write can leave), and runs only the missing ``(protocol, object set, object, planner, trial)``
keys. Randomness never depends on the order or the worker (:mod:`evaluation.scenes`).
"""

from __future__ import annotations

import logging
import os
import sys
from pathlib import Path

from evaluation.backend import SimulationBackend
from evaluation.config import EvaluationConfig
from evaluation.protocols import plan_units, run_unit
from evaluation.records import (
    CONFIG_FILE,
    TRIALS_FILE,
    ResumeError,
    RunError,
    TrialWriter,
    load_trial_records,
    record_key,
)
from evaluation.scenes import TrialUnit
from suctionkit.errors import ConfigError

log = logging.getLogger(__name__)

__all__ = [
    "CONFIG_FILE",
    "TRIALS_FILE",
    "ResumeError",
    "RunError",
    "list_objects",
    "load_trial_records",
    "prepare_run_dir",
    "run_evaluation",
]


_RECORD_QUEUE = None
"""In a pool worker: the queue that carries each finished record to the writing process."""


def _init_worker(queue) -> None:
    """Process-pool initializer (top level, so spawn can import it). The worker exits with the
    evaluating process, so a killed run leaves no worker behind."""
    from suctionkit.workers import exit_with_parent

    global _RECORD_QUEUE
    exit_with_parent()
    _RECORD_QUEUE = queue


def _run_unit_streaming(backend, config_dict: dict, unit: TrialUnit) -> int:
    """Process-pool entry point: run one unit, sending each record as it finishes; returns how
    many records were sent."""
    sent = 0

    def send(record: dict) -> None:
        nonlocal sent
        _RECORD_QUEUE.put(record)
        sent += 1

    run_unit(backend, EvaluationConfig.from_dict(config_dict), unit, send)
    return sent


# ----------------------------------------------------------------------------- the run
def prepare_run_dir(out_dir: str | Path, config: EvaluationConfig, resume: bool) -> list[dict]:
    """Create or reopen a run folder; return the records already there.

    Raises
    ------
    ResumeError
        ``resume`` and the saved config differs (the message names the differing keys).
    RunError
        Not ``resume`` and the folder already holds trials.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    config_path, trials_path = out / CONFIG_FILE, out / TRIALS_FILE
    if config_path.exists():
        saved = EvaluationConfig.load_json(config_path)
        if not resume and trials_path.exists() and trials_path.stat().st_size > 0:
            raise RunError(
                f"{str(out)!r} already holds a run ({trials_path.name}); pass resume=True "
                "(--resume) to continue it, or choose another output folder"
            )
        if resume:
            diff = saved.differing_keys(config)
            if diff:
                a, b = saved.to_dict(), config.to_dict()
                detail = "; ".join(f"{k}: saved {a[k]!r}, requested {b[k]!r}" for k in diff)
                raise ResumeError(
                    f"cannot resume into {str(out)!r}: its config differs in {diff} ({detail}). "
                    "Resume with the same options, or choose another output folder"
                )
    elif resume and trials_path.exists():
        raise ResumeError(f"cannot resume into {str(out)!r}: it has trials but no {CONFIG_FILE}")
    if not config_path.exists() or not resume:
        tmp = config_path.with_suffix(".json.tmp")
        config.save_json(tmp)
        os.replace(tmp, config_path)
    records = load_trial_records(trials_path, repair=True) if resume else []
    seen: set = set()
    unique = []
    for rec in records:
        key = record_key(rec)
        if key in seen:
            log.warning("duplicate trial record %s ignored", key)
            continue
        seen.add(key)
        unique.append(rec)
    return unique


def list_objects(backend, config: EvaluationConfig) -> dict[str, list[tuple[str, str]]]:
    """``{set: [(object, class)]}``, cut to ``config.max_objects`` per set."""
    out = {}
    for set_name in config.object_sets:
        members = list(backend.list_objects(set_name))
        out[set_name] = members[: config.max_objects] if config.max_objects else members
    return out


def run_evaluation(
    config: EvaluationConfig,
    out_dir: str | Path,
    backend=None,
    workers: int = 1,
    resume: bool = False,
    progress: bool = False,
) -> list[dict]:
    """Run (or resume) every trial of ``config``, appending records to ``<out>/trials.jsonl``.

    Parameters
    ----------
    config : EvaluationConfig
        With ``planners`` / ``model_planners`` resolved to explicit names.
    out_dir : str or Path
    backend : SimulationBackend or compatible, optional
        Defaults to ``SimulationBackend.from_config(config)``.
    workers : int
        1 runs in this process; more uses a spawn ``ProcessPoolExecutor`` of that many processes.
    resume : bool
        Continue a run in ``out_dir`` (its config must match), running only missing trials.
    progress : bool
        Show a tqdm progress bar on stderr.

    Returns
    -------
    list of dict
        Every record of the run (the earlier ones first), one per key.
    """
    if not isinstance(workers, int) or workers < 1:
        raise ConfigError(f"workers={workers!r} must be an integer >= 1")
    if backend is None:
        backend = SimulationBackend.from_config(config)
    # Fail fast on unknown planners or hyperparameters, before anything is written.
    for name in dict.fromkeys(config.planners + config.model_planners):
        backend.create_planner(name, config.planner_params.get(name, {}))
    unused = sorted(set(config.planner_params) - set(config.planners + config.model_planners))
    if unused:
        raise ConfigError(
            f"planner_params names planner(s) {unused} that this run does not use; "
            f"its planners are {sorted(set(config.planners + config.model_planners))}"
        )
    records = prepare_run_dir(out_dir, config, resume)
    done = {record_key(r) for r in records}
    units = plan_units(config, list_objects(backend, config), done, records)
    total = sum(len(u.todo) for u in units)
    log.info("%d trials to run in %d units (%d already recorded)", total, len(units), len(records))
    from tqdm import tqdm

    bar = tqdm(total=total, file=sys.stderr, disable=not progress, unit="trial", desc="trials")
    with TrialWriter(Path(out_dir) / TRIALS_FILE) as writer:

        def emit(record: dict) -> None:
            key = record_key(record)
            if key in done:  # cannot happen for a correct unit; never write a key twice
                log.warning("trial %s produced twice; keeping the first", key)
                return
            writer.write(record)
            done.add(key)
            records.append(record)
            bar.set_postfix_str(f"{record['planner']} {record['object']}", refresh=False)
            bar.update(1)

        try:
            if workers == 1 or len(units) <= 1:
                for unit in units:
                    run_unit(backend, config, unit, emit)
            else:
                _run_pool(backend, config, units, workers, emit)
        finally:
            bar.close()
    return records


def _run_pool(backend, config, units: list[TrialUnit], workers: int, emit) -> None:
    """Run units on a spawn process pool; workers stream records back through a queue, so each
    is written as soon as its trial finishes, whichever worker ran it."""
    import multiprocessing
    import queue as queue_module
    from concurrent.futures import ProcessPoolExecutor
    from concurrent.futures.process import BrokenProcessPool

    config_dict = config.to_dict()
    context = multiprocessing.get_context("spawn")
    records = context.Queue()
    pool = ProcessPoolExecutor(
        max_workers=workers, mp_context=context, initializer=_init_worker, initargs=(records,)
    )
    received = expected = 0  # records drained; records sent by the units that returned

    def drain(timeout_s: float) -> None:
        nonlocal received
        try:
            record = records.get(timeout=timeout_s)
        except queue_module.Empty:
            return
        received += 1
        emit(record)

    try:
        futures = [pool.submit(_run_unit_streaming, backend, config_dict, u) for u in units]
        pending = set(futures)
        # A unit's records can still be in the queue's pipe after its future is done.
        while pending or received < expected:
            drain(0.05)
            for future in [f for f in pending if f.done()]:
                pending.discard(future)
                expected += future.result()
    except BrokenProcessPool as exc:
        for _ in range(100):  # keep what the other workers already sent
            drain(0.01)
        raise RunError(
            "a worker process died; the finished trials are saved, resume the run to finish it"
        ) from exc
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
