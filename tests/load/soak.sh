#!/usr/bin/env bash
# An hour of load on the whole station, nothing lost (run by hand, not a CI step): builds the
# executable, then runs tests/load/soak.mjs (what it does and checks is written at its top).
# usage: tests/load/soak.sh [SECONDS=3600] [extra soak.mjs options, e.g. --no-kill --speed 2]
#   AGV_BINARY=path uses another build of agv-station (e.g. a copy, so that rebuilding the
#   checkout during the hour does not change what runs).
# Prints one JSON line per sample (every 10 s) and the report last; exits 1 if a check failed
# (a 5xx answer, a run whose stored telemetry is not whole, integrity_check not ok, an unclean
# exit), keeping the database for inspection.
set -euo pipefail
cd "$(dirname "$0")/../.."
seconds=${1:-3600}
shift || true
if [[ -z ${AGV_BINARY:-} ]]; then
  AGV_BUILD_TARGETS=agv-station bash .ci/build build >&2
fi
exec node --experimental-websocket tests/load/soak.mjs --seconds "$seconds" "$@"
