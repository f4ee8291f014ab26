"""Two deployed agents' logs ──► a :class:`RunRecord` (merged rows + each agent's own rows).

The merge (``deploy.merge``) gives the time series the simulator would have written; the
export also keeps what only the logs know per agent: message latency, plan age, lateness.
Plans come from the logs' ``plan`` records (:func:`..deploy.log.plan_record`) when the agents
wrote them.
"""

from __future__ import annotations

from pathlib import Path

from ..deploy.log import AgentLog
from ..deploy.merge import merge_logs
from .mcap_file import RunRecord
from ..plans import PlanSeries, ROLES


def load_deployed(uav_log: str | Path, usv_log: str | Path) -> RunRecord:
    config, rows, summary = merge_logs(uav_log, usv_log)
    logs = dict(zip(ROLES, (AgentLog.read(uav_log), AgentLog.read(usv_log))))
    plans = {role: _plans(log.plans) for role, log in logs.items() if log.plans}
    return RunRecord(config, rows, dict(summary), plans or None,
                     {role: log.rows for role, log in logs.items()})


def _plans(records: list[tuple]) -> PlanSeries:
    """One log's plan records (deploy.log.plan_record) as a series, in step order."""
    series = PlanSeries()
    for step, start, points in sorted(records, key=lambda r: r[0]):
        series.add(step, start, points)
    return series
