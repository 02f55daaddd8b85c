#!/usr/bin/env bash
# Pose in → command out over loopback JSON UDP, three vehicles at 50 Hz (issue 5 benchmark):
# starts `agv-station serve` on the paper_json scenario, runs tests/load/udp_latency.mjs (which
# plays the three robots and dispatches the run), prints its JSON line and the server's CPU.
# usage: tests/load/udp_latency.sh [SECONDS=20] [RATE_HZ=50]   (from the checkout, after a build)
set -euo pipefail
cd "$(dirname "$0")/../.."
secs=${1:-20}
rate=${2:-50}
dir=$(mktemp -d)
trap 'kill "$pid" 2>/dev/null || true; rm -rf "$dir"' EXIT
build/agv-station serve --http 127.0.0.1:18181 --db "$dir/runs.db" --token load-token \
  --scenario sim/scenarios/paper_json.json --mavlink-udp off --json-udp 127.0.0.1:18182 \
  >"$dir/out" 2>"$dir/err" &
pid=$!
for _ in $(seq 50); do grep -q listening "$dir/out" 2>/dev/null && break; sleep 0.1; done
read -r u0 s0 < <(awk '{print $14, $15}' /proc/$pid/stat)
node tests/load/udp_latency.mjs --http http://127.0.0.1:18181 --udp 127.0.0.1:18182 --token load-token \
  --seconds "$secs" --rate "$rate"
read -r u1 s1 < <(awk '{print $14, $15}' /proc/$pid/stat)
hz=$(getconf CLK_TCK)
echo "server CPU during the run: $(( (u1 + s1 - u0 - s0) * 1000 / hz )) ms over ~$((secs + 2)) s; load average: $(cut -d' ' -f1-3 /proc/loadavg)"
