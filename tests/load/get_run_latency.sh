#!/usr/bin/env bash
# Load script (goal: GET /runs/{id} p99 < 5 ms with 50 concurrent connections): starts
# agv-station serve on a loopback port with a fresh database, records one short run at max speed,
# then measures GET /api/v1/runs/{id} with 50 keep-alive connections, twice:
#  1. wrk, closed loop (2 threads, 10 s): at saturation its latency is 50 / throughput;
#  2. tests/load/http_rate.mjs, open loop at fixed rates (RATES, default "1000 2000 4000"), latency
#     counted from each request's scheduled time;
# and the server's CPU time per request (utime + stime from /proc/PID/stat over the wrk run), which
# does not depend on what else the machine runs. Bounded: the server is stopped at the end.
# Usage: tests/load/get_run_latency.sh [build/agv-station]
set -euo pipefail
bin=${1:-build/agv-station}
command -v wrk >/dev/null || { echo "needs wrk (apt-get install wrk)" >&2; exit 2; }
dir=$(mktemp -d)
token=load-test-token
"$bin" serve --http 127.0.0.1:0 --db "$dir/load.db" --token "$token" --speed max >"$dir/out" 2>"$dir/err" &
pid=$!
trap 'kill -TERM $pid 2>/dev/null; wait $pid 2>/dev/null; rm -rf "$dir"' EXIT
for _ in $(seq 100); do grep -q "listening on" "$dir/out" && break; sleep 0.1; done
url=$(grep -o 'http://[0-9.:]*' "$dir/out" | head -1)
mission='{"mission": {"scenario": "paper", "leader": "agv1", "followers": ["agv2", "agv3"],
  "formation": {"shape": "triangle", "spacing_m": 1.5}, "waypoints": [[4, 0], [12, 2]], "speed_mps": 0.6}}'
id=$(curl -sf -X POST -H "Authorization: Bearer $token" -H 'Content-Type: application/json' \
  -d "$mission" "$url/api/v1/runs" | python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')
for _ in $(seq 300); do
  status=$(curl -sf "$url/api/v1/runs/$id" | python3 -c 'import json,sys; print(json.load(sys.stdin)["status"])')
  [[ $status == running || $status == queued ]] || break
  sleep 0.1
done
echo "run $id: $status; GET $url/api/v1/runs/$id" >&2
here=$(dirname "$0")
cpu() { awk '{print $14 + $15}' "/proc/$pid/stat"; }  # utime + stime, clock ticks
tick=$(getconf CLK_TCK)
c0=$(cpu)
out=$(wrk -t2 -c50 -d10s --latency "$url/api/v1/runs/$id")
c1=$(cpu)
echo "$out"
reqs=$(echo "$out" | awk '/requests in/ {print $1}')
awk -v a="$c0" -v b="$c1" -v t="$tick" -v n="$reqs" \
  'BEGIN {printf "server CPU: %.2f s for %d requests = %.1f us per request\n", (b - a) / t, n, (b - a) / t / n * 1e6}'
for rate in ${RATES:-1000 2000 4000}; do
  node "$here/http_rate.mjs" "$url/api/v1/runs/$id" --connections 50 --rate "$rate" --duration 10
done
