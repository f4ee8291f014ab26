"""``campaign replay``: one run of a campaign, flown again exactly, as a normal run directory."""

from __future__ import annotations

from pathlib import Path

from ..sim.output import write_run
from ..sim.simulator import RunResult, simulate
from .draws import Tasks, config_for
from ..backends import backend as backend_named
from ..config import Config, as_recorded
from .runner import Campaign, base_digest, solver_place
from .solvers import check_solvers, generate_sets, solver_sets
from .spec import SpecError
from .record import DamagedRecord, RecordLayout
from .store import read_record, record_path
from .worker import resolved_config_hash


def replay(campaign: Campaign, run: str, backend: str = "python", solver_dir: str | None = None,
           out_dir: str | Path | None = None, plots: bool = True) -> tuple[RunResult, Path]:
    """Rerun ``run`` from the campaign's own spec and base config; write its run directory.

    ``solver_dir``: a generated backend's solver root, as in ``campaign run``."""
    task = Tasks(campaign.spec).find(run)
    if task is None:
        known = ", ".join(t.run_id for t in campaign.tasks[:3])
        raise SpecError(f"run id {run!r} is not in {campaign.out_dir} (ids look like {known}, …)")
    config = config_for(campaign.base, task)
    _check_recorded(campaign, run, _flying_hashes(campaign, config))
    folder = None
    if backend_named(backend).generated:  # the campaign's solver set of this run
        sets = solver_sets(campaign.base, [task], campaign.spec.algorithms)
        place = solver_place(campaign, solver_dir, sets)
        generate_sets(sets, place.root)  # up to date: skipped
        folder = check_solvers(place, config, task.algorithm)
    result = simulate(config, task.algorithm, backend, folder)
    out = Path(out_dir) if out_dir is not None else campaign.out_dir / "replays" / run
    write_run(out, config, result.rows, result.summary, plots=plots)
    return result, out


def _flying_hashes(campaign: Campaign, config: Config) -> list[str]:
    """The config hashes a record of this run may hold: of every key (flown by this code), and
    without the keys the code added, at their default, since campaign.json was written."""
    hashes = [resolved_config_hash(config)]
    if campaign.recorded_base is not None:
        hashes.append(base_digest(as_recorded(config, campaign.recorded_base)))
    return hashes


def _check_recorded(campaign: Campaign, run: str, flying: list[str]) -> None:
    """Refuse to fly another config than the run's record says it flew (a folder resumed
    after its base scenario changed, before resumes were checked for that)."""
    try:
        recorded = read_record(record_path(campaign.out_dir, run),
                               RecordLayout.of(campaign.spec)).config_hash
    except (OSError, DamagedRecord):
        return  # not flown yet, or a damaged record: nothing to contradict
    if recorded is not None and recorded not in flying:
        raise SpecError(f"{run}: its record flew config {recorded[:12]}…, the campaign's base "
                        f"config gives {flying[-1][:12]}… (its base changed between resumes); "
                        "replay would not reproduce it")
