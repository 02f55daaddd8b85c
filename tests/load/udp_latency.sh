#!/usr/bin/env bash
# Pose in → command out over loopback JSON UDP, three vehicles at 50 Hz (goal: p99 <= 1 ms):
# starts `agv-station serve` on the paper_json scenario, runs tests/load/udp_latency.mjs (which
# plays the three robots and dispatches the run), prints its JSON line and the server's CPU.
# usage: [CLIENT=node|cpp] tests/load/udp_latency.sh [SECONDS=20] [RATE_HZ=50]   (from the
# checkout, after a build; CLIENT=cpp uses build/tests/udp_latency_client, without Node's event
# loop in the figure)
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
if [[ ${CLIENT:-node} == cpp ]]; then
  # The lean C++ client (build/tests/udp_latency_client): the three robots of paper_json.json; the
  # run is dispatched here once the station has heard them, measuring starts after 3 s.
  mapfile -t veh < <(python3 -c 'import json; d = json.load(open("sim/scenarios/paper_json.json"))
for v in d["vehicles"]:
    if v.get("source") == "json": print("--vehicle\n%s,%s,%s,%s" % (v.get("body", v["id"]), *v["pose"]))')
  build/tests/udp_latency_client --udp 127.0.0.1:18182 --rate "$rate" --warmup 3 --seconds "$secs" "${veh[@]}" &
  cpid=$!
  sleep 1
  curl -sf -X POST -H "Authorization: Bearer load-token" -H 'Content-Type: application/json' \
    -d '{"mission": {"scenario": "paper_json"}}' http://127.0.0.1:18181/api/v1/runs >/dev/null
  wait "$cpid"
else
  node tests/load/udp_latency.mjs --http http://127.0.0.1:18181 --udp 127.0.0.1:18182 --token load-token \
    --seconds "$secs" --rate "$rate"
fi
read -r u1 s1 < <(awk '{print $14, $15}' /proc/$pid/stat)
hz=$(getconf CLK_TCK)
echo "server CPU during the run: $(( (u1 + s1 - u0 - s0) * 1000 / hz )) ms over ~$((secs + 2)) s; load average: $(cut -d' ' -f1-3 /proc/loadavg)"
