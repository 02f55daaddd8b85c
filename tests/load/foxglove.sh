#!/usr/bin/env bash
# Figures of the Foxglove/MCAP work (docs/benchmarks.md), run by hand after a build:
#  1. a 100-vehicle run (sim/scenarios/hundred_vehicles.json) simulated at full speed and stored;
#     its SQLite size, then `agv-station export` with zstd and without: time, size, MB/s and
#     messages/s (best of 3);
#  2. the live endpoint at 100 vehicles in real time: the server's CPU over SECONDS with no
#     Foxglove client, then with CLIENTS clients subscribed to every channel
#     (tests/load/foxglove_clients.mjs); the difference divided by CLIENTS is the CPU per client.
# usage: tests/load/foxglove.sh [SECONDS=20] [CLIENTS=4]   (from the checkout; npm ci done)
set -euo pipefail
cd "$(dirname "$0")/../.."
secs=${1:-20}
clients=${2:-4}
dir=$(mktemp -d)
pid=
trap '[[ -n $pid ]] && kill "$pid" 2>/dev/null; rm -rf "$dir"' EXIT
tok=load-token

start() {  # start SPEED [extra serve options...]
  local speed=$1; shift
  build/agv-station serve --http 127.0.0.1:18191 --db "$dir/runs.db" --token $tok \
    --scenario sim/scenarios/hundred_vehicles.json --mavlink-udp off --json-udp off \
    --speed "$speed" "$@" >"$dir/out" 2>"$dir/err" &
  pid=$!
  for _ in $(seq 100); do grep -q listening "$dir/out" 2>/dev/null && return; sleep 0.1; done
  echo "station did not start: $(cat "$dir/err")" >&2; exit 1
}
dispatch() {
  curl -sf -X POST -H "Authorization: Bearer $tok" -H 'Content-Type: application/json' \
    -d '{"mission": {"scenario": "hundred_vehicles"}}' http://127.0.0.1:18191/api/v1/runs |
    python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])'
}
cpu_ticks() { awk '{print $14 + $15}' "/proc/$1/stat"; }

# 1. a stored 100-vehicle run and its export
start max
run=$(dispatch)
for _ in $(seq 1200); do
  st=$(curl -sf http://127.0.0.1:18191/api/v1/runs/"$run" | python3 -c 'import json,sys; print(json.load(sys.stdin)["status"])')
  [[ $st == running || $st == queued ]] || break
  sleep 0.5
done
kill "$pid"; wait "$pid" 2>/dev/null || true; pid=
samples=$(sqlite3 "$dir/runs.db" "select count(*) from samples where run_id='$run'")
sqlite3 "$dir/runs.db" 'PRAGMA wal_checkpoint(TRUNCATE); VACUUM;' >/dev/null
db_bytes=$(stat -c %s "$dir/runs.db")
echo "run $run ($st): $samples samples; database after VACUUM $db_bytes bytes"
for mode in zstd none; do
  flag=; [[ $mode == none ]] && flag=--no-zstd
  best=
  for _ in 1 2 3; do
    t0=$(date +%s.%N)
    out=$(build/agv-station export --db "$dir/runs.db" --run "$run" --out "$dir/run-$mode.mcap" $flag)
    t1=$(date +%s.%N)
    t=$(python3 -c "print($t1 - $t0)")
    if [[ -z $best ]] || python3 -c "import sys; sys.exit(0 if $t < $best else 1)"; then best=$t; fi
  done
  bytes=$(stat -c %s "$dir/run-$mode.mcap")
  msgs=$(python3 -c "import json; print(json.loads('''$out''')['messages'])")
  python3 -c "print('export %-4s: %d bytes (%.2f x the database), %d messages, best of 3 %.2f s: %.1f MB/s, %.0f messages/s' % ('$mode', $bytes, $bytes / $db_bytes, $msgs, $best, $bytes / $best / 1e6, $msgs / $best))"
done

# 2. the live endpoint's CPU per client at 100 vehicles, real time
rm -f "$dir"/runs.db*
start 1 --foxglove 127.0.0.1:18192
run=$(dispatch)
sleep 5
c0=$(cpu_ticks "$pid"); sleep "$secs"; c1=$(cpu_ticks "$pid")
node tests/load/foxglove_clients.mjs ws://127.0.0.1:18192 "$clients" $((secs + 4)) >"$dir/clients.json" &
cpid=$!
sleep 4
c2=$(cpu_ticks "$pid"); sleep "$secs"; c3=$(cpu_ticks "$pid")
wait "$cpid"
hz=$(getconf CLK_TCK)
python3 - "$c0" "$c1" "$c2" "$c3" "$hz" "$secs" "$clients" "$dir/clients.json" <<'EOF'
import json, sys
c0, c1, c2, c3, hz, secs, n = (float(x) for x in sys.argv[1:8])
base = (c1 - c0) / hz / secs * 100
loaded = (c3 - c2) / hz / secs * 100
r = json.load(open(sys.argv[8]))
print(f"live, 100 vehicles real time: server CPU {base:.1f} % without Foxglove clients, "
      f"{loaded:.1f} % with {int(n)}: {(loaded - base) / n:.2f} % of a core per client; "
      f"each client got {r['messages_per_s']:.0f} messages/s, {r['mb_per_s']:.2f} MB/s")
EOF
