#!/usr/bin/env bash
# Load script (issue 3, "GET /runs/{id} p99 < 5 ms with 50 concurrent connections"): starts
# agv-station serve on a loopback port with a fresh database, records one short run at max speed,
# then measures GET /api/v1/runs/{id} with wrk (50 connections, 2 threads, 10 s) and prints wrk's
# latency distribution. Bounded: the server is stopped at the end whatever happens.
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
wrk -t2 -c50 -d10s --latency "$url/api/v1/runs/$id"
