#!/usr/bin/env bash
# Run the UAV and USV agents as two processes on loopback, then merge their logs into a run
# directory (summary.json, timeseries.csv, plots), as `dmpc-codegen simulate` would write:
# OUT_DIR/logs/{uav,usv}.jsonl and OUT_DIR/run/ (a run directory holds only what a run writes).
#
#   scripts/deploy_loopback.sh SCENARIO.yaml OUT_DIR [PORT] [-- options for both agents]
#   scripts/deploy_loopback.sh configs/scenarios/nominal.yaml runs/deployed 7447 -- --backend python
set -euo pipefail
scenario=$1; out=$2; port=${3:-7447}
shift $(( $# >= 3 ? 3 : $# )); [[ ${1:-} == -- ]] && shift
cli=${DMPC_CODEGEN:-dmpc-codegen}
logs="$out/logs"
mkdir -p "$logs"
$cli agent uav --config "$scenario" --listen "tcp/127.0.0.1:$port" --log "$logs/uav.jsonl" "$@" &
uav=$!
$cli agent usv --config "$scenario" --peer "tcp/127.0.0.1:$port" --log "$logs/usv.jsonl" "$@" &
usv=$!
trap 'kill "$uav" "$usv" 2>/dev/null || true' EXIT
status=0
wait "$uav" || status=$?
if (( status != 0 )); then kill "$usv" 2>/dev/null || true; exit "$status"; fi
wait "$usv"
trap - EXIT
$cli plot --merge "$logs/uav.jsonl" "$logs/usv.jsonl" --out "$out/run"
