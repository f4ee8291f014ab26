"""``campaign replay``: one run of a campaign, flown again exactly, as a normal run directory."""

from __future__ import annotations

from pathlib import Path

from ..sim.output import write_run
from ..sim.simulator import RunResult, simulate
from .draws import config_for
from ..backends import backend as backend_named
from .runner import Campaign, solver_place
from .solvers import check_solvers, generate_sets, solver_sets
from .spec import SpecError


def replay(campaign: Campaign, run: str, backend: str = "python", solver_dir: str | None = None,
           out_dir: str | Path | None = None, plots: bool = True) -> tuple[RunResult, Path]:
    """Rerun ``run`` from the campaign's own spec and base config; write its run directory.

    ``solver_dir``: a generated backend's solver root, as in ``campaign run``."""
    tasks = {t.run_id: t for t in campaign.tasks}
    if run not in tasks:
        known = ", ".join(list(tasks)[:3])
        raise SpecError(f"run id {run!r} is not in {campaign.out_dir} (ids look like {known}, …)")
    task = tasks[run]
    config = config_for(campaign.base, task)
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
