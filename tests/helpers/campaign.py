"""Small campaign specs and CLI helpers for the campaign tests and the world-bounds tests."""

from __future__ import annotations

from pathlib import Path

from click.testing import CliRunner

from dmpc_codegen.campaign.store import is_timing
from dmpc_codegen.cli import main

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "configs" / "scenarios" / "comm_loss.yaml"

# Small, fast landings: short horizons, a 5 s cut-off (most runs do not land; that is fine
# for determinism and bookkeeping tests).
SMALL_BASE = f"""extends: {SCENARIO}
horizon: 20
outer_horizon: 24
inner_horizon: 12
duration_s: 4.0
"""
TINY_BASE = SMALL_BASE.replace("duration_s: 4.0", "duration_s: 0.3")  # bookkeeping only


def write_spec(tmp_path: Path, runs: int = 2, algorithms=("distributed", "cascade"),
               vary: str | None = None, base: str = SMALL_BASE) -> Path:
    (tmp_path / "base.yaml").write_text(base)
    vary = vary or """
  initial.usv.position: {uniform: [[-3.0, -3.0], [3.0, 3.0]]}
  comms.dropouts[0].start_s: {uniform: [0.2, 2.0]}
  comms.delay_steps: {choice: [0, 1]}"""
    spec = tmp_path / "spec.yaml"
    spec.write_text(f"base: base.yaml\nalgorithms: [{', '.join(algorithms)}]\nruns: {runs}\n"
                    f"seed: 7\nvary:{vary}\n")
    return spec


def landing_columns(table) -> dict:
    return {name: table.column(name).to_pylist() for name in table.column_names
            if not is_timing(name)}


def campaign_run(spec: Path, out: Path, *extra: str):
    return CliRunner().invoke(main, ["campaign", "run", str(spec), "--out", str(out),
                                     "--workers", "0", *extra])


def one_line_error(result) -> str:
    """The single line a refused command prints (exit 2)."""
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1, result.output
    return lines[0]
