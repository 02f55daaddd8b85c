#!/usr/bin/env bash
# Load script (goal: 50 WebSocket clients at 20 Hz with 100 vehicles, the simulator keeping real
# time; reports server CPU and the send latency p99): starts agv-station serve (real time, fresh
# database), dispatches sim/scenarios/hundred_vehicles.json's own mission, then runs
# tests/load/ws_load.mjs (CLIENTS clients, default 50, each subscribed to `vehicles` at 20 Hz, for
# DURATION s, default 20) and prints its JSON line plus the server's CPU over the same window
# (utime + stime of the whole process and of each thread, from /proc/PID[/task/TID]/stat).
# Bounded: the server is stopped at the end whatever happens.
# Usage: tests/load/ws_load.sh [build/agv-station]
set -euo pipefail
bin=${1:-build/agv-station}
clients=${CLIENTS:-50}
duration=${DURATION:-20}
here=$(dirname "$0")
dir=$(mktemp -d)
token=load-test-token
"$bin" serve --http 127.0.0.1:0 --db "$dir/load.db" --token "$token" --speed 1 >"$dir/out" 2>"$dir/err" &
pid=$!
trap 'kill -TERM $pid 2>/dev/null; wait $pid 2>/dev/null; rm -rf "$dir"' EXIT
for _ in $(seq 100); do grep -q "listening on" "$dir/out" && break; sleep 0.1; done
url=$(grep -o 'http://[0-9.:]*' "$dir/out" | head -1)
curl -sf -X POST -H "Authorization: Bearer $token" -H 'Content-Type: application/json' \
  -d "{\"mission\": {\"scenario\": \"${SCENARIO:-hundred_vehicles}\"}}" "$url/api/v1/runs" >/dev/null
tick=$(getconf CLK_TCK)
threads() { for t in /proc/$pid/task/*; do echo "$(basename "$t")/$(cat "$t/comm") $(awk '{print $14 + $15}' "$t/stat")"; done; }
total() { awk '{print $14 + $15}' "/proc/$pid/stat"; }
node "$here/ws_load.mjs" "ws://${url#http://}/api/v1/stream" --clients "$clients" --duration "$duration" --warmup 2 &
client=$!
sleep 2
c0=$(total); t0=$(threads)
sleep "$duration"
c1=$(total); t1=$(threads)
wait $client
awk -v a="$c0" -v b="$c1" -v t="$tick" -v d="$duration" \
  'BEGIN {printf "server CPU: %.1f %% of one core (%.2f s in %d s)\n", (b - a) / t / d * 100, (b - a) / t, d}'
join <(echo "$t0" | sort) <(echo "$t1" | sort) | awk -v t="$tick" -v d="$duration" \
  '{ if ($3 - $2 > 0) printf "  thread %s: %.1f %%\n", $1, ($3 - $2) / t / d * 100 }'
curl -sf "$url/api/v1/health" | python3 -c 'import json,sys; h=json.load(sys.stdin); print("sim_time_s", h["sim_time_s"], "samples_dropped", h["samples_dropped"])'
