"""Two deployed agents' logs ──► a :class:`RunRecord` (merged rows + each agent's own rows).

The merge (``deploy.merge``) gives the time series the simulator would have written; the
export also keeps what only the logs know per agent: message latency, plan age, lateness.
Plans come from the logs' ``plan`` records when the agents wrote them.
"""

from __future__ import annotations

import json
from pathlib import Path

from ..deploy.merge import merge_logs, read_log
from .mcap_file import RunRecord
from ..plans import PlanSeries, ROLES


def load_deployed(uav_log: str | Path, usv_log: str | Path) -> RunRecord:
    config, rows, summary = merge_logs(uav_log, usv_log)
    logs = dict(zip(ROLES, (read_log(uav_log), read_log(usv_log))))
    plans = {role: p for role, log in logs.items() if (p := _plans(log["path"])) is not None}
    return RunRecord(config, rows, dict(summary), plans or None,
                     {role: log["rows"] for role, log in logs.items()})


def _plans(path: str) -> PlanSeries | None:
    """The ``{"type": "plan", "step", "start", "xyz"}`` records of one log, or None."""
    series = PlanSeries()
    for line in Path(path).read_text().splitlines():
        if '"plan"' not in line:
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            continue  # the process died while writing this line
        if isinstance(record, dict) and record.get("type") == "plan":
            series.add(record["step"], record["start"], record["xyz"])
    return series if series.step else None
