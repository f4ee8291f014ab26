"""A run (directory or merged agent logs) ──► one MCAP file for Foxglove.

The file is a pure function of the run: simulation-time stamps, single-threaded zstd, no
wall-clock anywhere, so two exports of one run are byte-identical.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import foxglove
import yaml
from foxglove.mcap import MCAPCompression, MCAPWriteOptions

from ..config import Config
from ..errors import DmpcError
from ..sim.output import read_run
from .channels import RunChannels
from ..plans import PlanSeries, plans_in_force, read_plans

PROFILE = "dmpc-codegen"


@dataclass
class RunRecord:
    """Everything an export reads: the time series and, when the run has them, plans and
    the deployed agents' own log rows ({role: rows})."""

    config: Config
    rows: list[dict]
    summary: dict
    plans: dict[str, PlanSeries] | None = None
    deploy_rows: dict[str, list[dict]] | None = None


def load_run(run_dir: str | Path) -> RunRecord:
    config, rows, summary = read_run(run_dir)
    return RunRecord(config, rows, dict(summary), read_plans(run_dir))


def publish_run(channels: RunChannels, run: RunRecord) -> None:
    """Every message of ``run`` in step order (the final, state-only row has no plan)."""
    by_step = {int(r["step"]): r for r in run.rows}
    last = int(run.rows[-1]["step"])
    deploy = {role: {} for role in run.deploy_rows or {}}
    for role, log_rows in (run.deploy_rows or {}).items():
        for r in log_rows:
            deploy[role].setdefault(int(r["step"]), []).append(r)
    channels.publish_static(int(run.rows[0]["step"]))
    steps = sorted(set(by_step).union(*(d.keys() for d in deploy.values())))
    for k in steps:
        if k in by_step:
            channels.publish_row(by_step[k], plans_in_force(run.plans, k) if k < last else None)
        for role, rows_of in deploy.items():
            for r in rows_of.get(k, ()):
                channels.publish_deploy(role, r)


def write_options() -> MCAPWriteOptions:
    # Multithreaded zstd could frame chunks differently from one run to the next.
    return MCAPWriteOptions(compression=MCAPCompression.Zstd, compression_threads=0,
                            profile=PROFILE)


def export_mcap(run: RunRecord, out: str | Path) -> Path:
    """Write ``run`` to ``out`` atomically (a temporary file renamed into place)."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    context = foxglove.Context()
    try:
        with foxglove.open_mcap(tmp, allow_overwrite=True, context=context,
                                writer_options=write_options()) as writer:
            channels = RunChannels(context, run.config, plans=run.plans is not None,
                                   deploy=run.deploy_rows is not None)
            publish_run(channels, run)
            writer.write_metadata("summary", {k: json.dumps(v, sort_keys=True)
                                              for k, v in run.summary.items()})
            writer.attach(log_time=0, create_time=0, name="config.yaml",
                          media_type="application/yaml",
                          data=yaml.safe_dump(run.config.to_dict(), sort_keys=False).encode())
        os.replace(tmp, out)
    except OSError as exc:  # name the file asked for, not the temporary one
        raise DmpcError(f"{out}: cannot write the MCAP file ({exc.strerror or exc})") from None
    finally:
        tmp.unlink(missing_ok=True)
    return out
