"""``campaign run``: every pending run of a spec on a ``concurrent.futures`` executor.

Locally a ``ProcessPoolExecutor`` (spawned workers, one BLAS thread each); on a cluster a
``dask.distributed`` client's executor. Each finished run is made durable before the next is
counted, so a killed campaign resumes with ``resume=True`` and loses only the runs in flight.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import multiprocessing
import os
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from collections.abc import Callable, Iterator
from typing import IO

from .. import __version__
from ..backends import backend as backend_named
from ..config import Config, as_recorded, config_from_dict, load_config
from ..errors import DmpcError
from .draws import Progress, RunTask, Tasks, check_compared, validate_draws
from .spec import CampaignSpec, SpecError, load_spec, parse_spec
from .record import RunRecord
from .store import compact, read_records, read_runs, write_record
from .solvers import (SOLVERS_DIR, SolverPlace, SolverSet, generate_sets, set_folders,
                      solver_sets)
from .threads import sigint_ignored, start_worker
from .worker import run_one

CAMPAIGN, LOCK = "campaign.json", "campaign.lock"


@dataclass
class Campaign:
    """A prepared campaign folder: its spec, resolved base config and every task."""

    out_dir: Path
    spec: CampaignSpec
    base: Config
    tasks: Tasks
    """The tasks to fly (the first ``--limit`` of the spec's)."""
    spec_path: str = "SPEC.yaml"
    """The spec file as given (named in the advice of a missing-solvers error)."""
    recorded_base: dict | None = None
    """campaign.json's base config as written (its keys: those of the code that started it)."""
    lock: IO | None = None
    """The open lock file of a campaign being run (:func:`prepare`); :meth:`close` frees it."""

    def close(self) -> None:
        if self.lock is not None:
            self.lock.close()  # closing the file releases its flock
            self.lock = None


@dataclass
class Outcome:
    """What ``run`` did: runs finished now, skipped (already done), and runs that raised."""

    finished: int
    skipped: int
    errors: int
    landed: int
    unsafe: int


def prepare(spec_path: str | Path, out_dir: str | Path, resume: bool = False,
            limit: int | None = None, progress: Progress = lambda tasks: tasks) -> Campaign:
    """Validate the spec and the draws to fly (the first ``limit``: a try-out starts at once;
    :func:`check_rest` checks the others), then lock ``out_dir`` (one campaign process at a
    time: :meth:`Campaign.close` unlocks it) and record the campaign there."""
    spec, base_path, base, tasks = _load(spec_path, limit, progress)
    out_dir = Path(out_dir)
    lock = _lock(out_dir)
    try:
        _record_campaign(out_dir, spec, base, resume, base_path)
    except BaseException:
        lock.close()
        raise
    return Campaign(out_dir, spec, base, tasks, str(spec_path), lock=lock)


def _lock(out_dir: Path) -> IO:
    """The campaign folder's lock file, flock'ed (freed when the process ends, even by a
    kill); a one-line SpecError naming the holder when another process has it."""
    out_dir.mkdir(parents=True, exist_ok=True)
    handle = (out_dir / LOCK).open("a+")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        handle.seek(0)
        holder = handle.read().strip() or "unknown"
        handle.close()
        raise SpecError(f"{out_dir}: in use by another campaign process (pid {holder}); "
                        "wait for it to end or stop it, then --resume") from None
    handle.truncate(0)
    handle.write(f"{os.getpid()}\n")
    handle.flush()
    return handle


def _load(spec_path: str | Path, limit: int | None, progress: Progress
          ) -> tuple[CampaignSpec, Path, Config, Tasks]:
    spec, base_path = load_spec(spec_path)
    base = load_config(base_path)
    check_compared(base, spec)
    tasks = Tasks(spec)[:limit]
    validate_draws(base, tasks, progress)
    return spec, base_path, base, tasks


def check_rest(campaign: Campaign, progress: Progress = lambda tasks: tasks) -> None:
    """The draws after a ``--limit`` try-out, checked after it flew: a try-out must not pass
    a spec the full run refuses (SpecError naming the first bad draw)."""
    try:
        validate_draws(campaign.base, Tasks(campaign.spec)[len(campaign.tasks):], progress)
    except SpecError as exc:
        raise SpecError(f"the try-out flew, but the full campaign is refused: {exc}") from None


def spec_size(campaign: Campaign) -> int:
    """Runs of the full campaign (``campaign.tasks`` may be a try-out's first few)."""
    return len(Tasks(campaign.spec))


def spec_solver_sets(spec_path: str | Path, limit: int | None = None,
                     progress: Progress = lambda tasks: tasks) -> list[SolverSet]:
    """The distinct solver sets of a spec's (first ``limit``) runs, each validated."""
    spec, _, base, tasks = _load(spec_path, limit, progress)
    return solver_sets(base, tasks, spec.algorithms)


def _record_campaign(out_dir: Path, spec: CampaignSpec, base: Config, resume: bool,
                     base_path: Path) -> None:
    resolved = json.loads(json.dumps(base.to_dict()))  # as campaign.json holds it
    meta = {"spec": spec.model_dump(mode="json"), "base_path": str(base_path),
            "base_config": resolved, "base_digest": base_digest(resolved),
            "version": __version__}
    path = out_dir / CAMPAIGN
    if path.exists():
        if not resume:
            raise SpecError(f"{out_dir}: holds a campaign already; pass --resume to finish it "
                            "or choose another --out")
        flown = _read_meta(path)
        # Compared as parsed: a folder recorded before a spec key existed (its record
        # lacks the key's default) is still the same spec.
        if _spec_of(flown, path) != spec:
            raise SpecError(f"{out_dir}: was started from a different spec; --resume needs the "
                            "same one")
        # Keys added to the code since, at their default, are the config those runs flew.
        flying = as_recorded(base, flown["base_config"])
        if flown.get("base_digest", base_digest(flown["base_config"])) != base_digest(flying):
            changed = _changed_keys(flown["base_config"], flying)
            raise SpecError(f"{out_dir}: the base scenario {base_path} (or a file it extends) "
                            f"changed since the campaign started ({', '.join(changed[:5])}"
                            f"{', …' if len(changed) > 5 else ''}); --resume needs the one its "
                            "runs flew: restore it, or fly the spec into a new --out")
        return
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(meta, indent=1) + "\n")  # the spec's key order: the columns'
    os.replace(tmp, path)


def _spec_of(meta: dict, path: Path) -> CampaignSpec:
    try:
        return parse_spec(meta["spec"], str(path))
    except SpecError as exc:
        raise SpecError(f"{path}: damaged ({exc})") from None


def base_digest(base_config: dict) -> str:
    """SHA-256 of a resolved base config (every key): what a resume must fly again."""
    return hashlib.sha256(json.dumps(base_config, sort_keys=True).encode()).hexdigest()


def _changed_keys(old: dict, new: dict, prefix: str = "") -> list[str]:
    """Dotted keys whose values differ between two config dicts."""
    keys = []
    for key in sorted(set(old) | set(new)):
        a, b = old.get(key), new.get(key)
        if isinstance(a, dict) and isinstance(b, dict):
            keys += _changed_keys(a, b, f"{prefix}{key}.")
        elif a != b:
            keys.append(f"{prefix}{key}")
    return keys


def open_campaign(out_dir: str | Path) -> Campaign:
    """A campaign folder written by :func:`prepare` (for report and replay)."""
    out_dir = Path(out_dir)
    path = out_dir / CAMPAIGN
    if not path.is_file():
        raise SpecError(f"{out_dir}: not a campaign folder (no {CAMPAIGN})")
    meta = _read_meta(path)
    spec = _spec_of(meta, path)
    try:
        base = config_from_dict(meta["base_config"])
    except DmpcError as exc:
        raise SpecError(f"{path}: damaged ({exc})") from None
    return Campaign(out_dir, spec, base, Tasks(spec), recorded_base=meta["base_config"])


def finished_records(out_dir: str | Path) -> list[RunRecord]:
    """The records of a campaign folder's runs that flew to their end (no error), in table
    order (draw, then run id): what the scripts' tables count."""
    spec = open_campaign(out_dir).spec
    return [r for r in read_records(Path(out_dir), spec) if r.error is None]


def _read_meta(path: Path) -> dict:
    """campaign.json as written by :func:`prepare`; a one-line SpecError if it is not."""
    try:
        meta = json.loads(path.read_text())
        if not (isinstance(meta, dict) and isinstance(meta.get("spec"), dict)
                and isinstance(meta.get("base_config"), dict)):
            raise ValueError("not a campaign record: no spec and base_config mappings")
    except (ValueError, UnicodeDecodeError) as exc:
        raise SpecError(f"{path}: damaged ({str(exc).splitlines()[0] or 'empty'}); restore "
                        "it, or fly the spec into a new --out") from None
    return meta


def run(campaign: Campaign, executor: Executor | None, backend: str = "python",
        solver_dir: str | None = None,
        on_done: Callable[[RunRecord], None] = lambda record: None, jobs: int = 1,
        report: Callable[[str], None] = lambda line: None,
        on_skipped: Callable[[int], None] = lambda count: None) -> Outcome:
    """Run every unfinished task (``executor`` None: serially, in this process);
    ``on_skipped`` is told how many are finished already (a resume's progress starts there).

    A generated backend (``compiled``) first gets each distinct solver set of the pending
    runs (runs with the same QPs share one) under ``solver_dir`` (default ``OUT/solvers``),
    ``jobs`` compiles at a time."""
    runs = read_runs(campaign.out_dir, campaign.spec)
    for damaged in runs.damaged:
        report(f"{damaged}: damaged run record, flying that run again")
    done = runs.records.keys()
    tasks = campaign.tasks  # the finished ones are skipped without drawing them
    pending = [tasks[k] for k in range(len(tasks)) if tasks.run_id_at(k) not in done]
    outcome = Outcome(0, len(campaign.tasks) - len(pending), 0, 0, 0)
    on_skipped(outcome.skipped)
    place = None
    if backend_named(backend).generated and pending:
        report(f"{backend} backend: fingerprinting the QPs of {len(pending)} runs")
        sets = solver_sets(campaign.base, pending, campaign.spec.algorithms)
        place = solver_place(campaign, solver_dir, sets)
        report(f"{backend} backend: {len(sets)} solver sets (distinct QPs) for "
               f"{len(pending)} runs in {place.root}")
        generate_sets(sets, place.root, jobs, report)
    try:
        for record in _results(campaign.base, pending, executor, backend, place):
            write_record(campaign.out_dir, record)
            _count(outcome, record)
            on_done(record)
    finally:
        compact(campaign.out_dir, campaign.spec)
    return outcome


def solver_place(campaign: Campaign, solver_dir: str | Path | None,
                 sets: list[SolverSet]) -> SolverPlace:
    """The campaign's solver root (absolute: the workers may start elsewhere), the folder of
    each run's set (by :func:`~.solvers.solver_request`), and the advice a worker without it gives."""
    root = Path(solver_dir or campaign.out_dir / SOLVERS_DIR).resolve()
    return SolverPlace(str(root), (
        f"every worker must see {root} at that path (a shared filesystem, or a copy), or "
        f"generate them there with `dmpc-codegen campaign solvers {campaign.spec_path} "
        f"--solver-dir {root}`"), tuple(campaign.spec.algorithms), set_folders(sets))


def _results(base: Config, tasks: list[RunTask], executor: Executor | None, backend: str,
             solvers: SolverPlace | None) -> Iterator[RunRecord]:
    if executor is None:
        for task in tasks:
            yield run_one(base, task, backend, solvers)
        return
    futures: list[Future] = [executor.submit(run_one, base, t, backend, solvers)
                             for t in tasks]
    try:
        for future in as_completed(futures):
            yield future.result()
    finally:
        for future in futures:
            future.cancel()  # Ctrl-C or an error: queued runs do not start


def _count(outcome: Outcome, record: RunRecord) -> None:
    outcome.finished += 1
    outcome.errors += record.error is not None
    outcome.landed += record.landed
    outcome.unsafe += record.unsafe


@contextmanager
def local_pool(workers: int) -> Iterator[Executor | None]:
    """``workers`` spawned processes with one BLAS thread each; 0 runs serially here."""
    if workers == 0:
        yield None
        return
    pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"),
                               initializer=start_worker)
    with sigint_ignored():
        # Every worker is spawned here (one per submit while none is idle) and inherits
        # SIG_IGN: a Ctrl-C is the campaign's, never a traceback from a worker's imports.
        for _ in range(workers):
            pool.submit(int)
    try:
        yield pool
    except BaseException:
        # Ctrl-C or an error: the runs in flight are lost anyway (as after a SIGKILL); the
        # workers ignore SIGINT, so stop them instead of waiting for their landings to end.
        for process in list((pool._processes or {}).values()):
            process.terminate()
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


@contextmanager
def dask_executor(address: str) -> Iterator[Executor]:
    """The executor of an existing Dask scheduler (``tcp://host:8786``)."""
    try:
        from distributed import Client
    except ImportError:
        raise SpecError("--scheduler needs dask.distributed: pip install -e '.[cluster]'") from None
    try:
        client = Client(address, timeout=10)
    except (OSError, TimeoutError) as exc:
        raise SpecError(f"--scheduler: cannot reach {address} ({exc})") from None
    try:
        yield client.get_executor(pure=False)
    finally:
        client.close()
