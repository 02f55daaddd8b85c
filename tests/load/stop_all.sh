#!/usr/bin/env bash
# Stop-all at 100 external vehicles (goal: <= 50 ms from the request to the last vehicle's stop
# command): the 100-vehicle scenario with every vehicle made an external JSON robot, played by one
# `agv-station vehicle` emulator; the run is dispatched, then POST /api/v1/stop is sent ROUNDS
# times (each followed by the acknowledgement of its stop_all alarm and the resumption). Prints,
# per round, the server's stop_ms (from the handler's call to the last stop command's send) and
# the client's round trip (curl's time_total: request to answer, which comes after the last stop).
# usage: tests/load/stop_all.sh [ROUNDS=10]   (from the checkout, after a build)
set -euo pipefail
cd "$(dirname "$0")/../.."
rounds=${1:-10}
dir=$(mktemp -d)
trap 'kill "$pid" "$epid" 2>/dev/null || true; rm -rf "$dir"' EXIT
python3 - "$dir/hundred_json.json" <<'PY'
import json, sys
d = json.load(open("sim/scenarios/hundred_vehicles.json"))
d["name"] = "hundred_json"
for v in d["vehicles"]:
    v["source"] = "json"
    v["body"] = v["id"]
json.dump(d, open(sys.argv[1], "w"))
PY
build/agv-station serve --http 127.0.0.1:18191 --db "$dir/runs.db" --token load-token \
  --scenario "$dir/hundred_json.json" --mavlink-udp off --json-udp 127.0.0.1:18192 \
  >"$dir/out" 2>"$dir/err" &
pid=$!
for _ in $(seq 100); do grep -q listening "$dir/out" 2>/dev/null && break; sleep 0.1; done
mapfile -t args < <(python3 -c 'import json; d = json.load(open("'"$dir"'/hundred_json.json"))
for v in d["vehicles"]: print("--id\n%s\n--pose\n%s" % (v["id"], ",".join(str(x) for x in v["pose"])))')
build/agv-station vehicle --protocol json --mocap --gcs 127.0.0.1:18192 "${args[@]}" >/dev/null 2>"$dir/emu" &
epid=$!
api() { curl -sf -X "$1" -H "Authorization: Bearer load-token" -H 'Content-Type: application/json' \
  ${3:+-d "$3"} "http://127.0.0.1:18191/api/v1$2"; }
sleep 2
run=$(api POST /runs '{"mission": {"scenario": "hundred_json"}}' | python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')
for _ in $(seq 100); do
  [[ $(api GET "/runs/$run" | python3 -c 'import json,sys; print(json.load(sys.stdin)["status"])') == running ]] && break
  sleep 0.2
done
sleep 2
for i in $(seq "$rounds"); do
  out=$(curl -sf -o "$dir/stop.json" -w '%{time_total}' -X POST -H "Authorization: Bearer load-token" \
    http://127.0.0.1:18191/api/v1/stop)
  read -r ms n alarm < <(python3 -c 'import json; d = json.load(open("'"$dir"'/stop.json"))
print(d["stop_ms"], d["external_vehicles"], d["alarm_ids"][0])')
  echo "round $i: $n vehicles, stop_ms $ms, round trip $(python3 -c "print(round($out * 1000, 2))") ms"
  sleep 0.5
  api POST "/alarms/$alarm/acknowledgement" >/dev/null
  api POST "/runs/$run/resumption" >/dev/null || true
  sleep 0.5
done
api POST "/runs/$run/cancellation" >/dev/null || true
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg); $(nproc) cores"
