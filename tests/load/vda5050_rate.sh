#!/usr/bin/env bash
# VDA 5050 visualization through a real broker into the station's receive path (MqttClient +
# topic read back + parse), goal of docs/vda5050.md: 1000 vehicles at 10 Hz on one core. Starts
# mosquitto on a loopback port with a generated config (as the tests do), runs
# build/tests/vda5050_rate, prints its JSON line and the broker's CPU seconds.
# usage: tests/load/vda5050_rate.sh [VEHICLES=1000] [RATE_HZ=10] [SECONDS=10]   (from the
# checkout, after a build; RATE_HZ=0: as fast as the publisher can)
set -euo pipefail
cd "$(dirname "$0")/../.."
vehicles=${1:-1000}
rate=${2:-10}
secs=${3:-10}
dir=$(mktemp -d)
port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
{
  echo "listener $port 127.0.0.1"
  echo "persistence false"
  echo "allow_anonymous true"
  echo "max_queued_messages 100000"
  [[ $(id -u) -eq 0 ]] && echo "user root"
} >"$dir/mosquitto.conf"
/usr/sbin/mosquitto -c "$dir/mosquitto.conf" >"$dir/log" 2>&1 &
pid=$!
trap 'kill "$pid" 2>/dev/null || true; rm -rf "$dir"' EXIT
sleep 0.5
build/tests/vda5050_rate "mqtt://127.0.0.1:$port" "$vehicles" "$rate" "$secs"
read -r u s < <(awk '{print $14, $15}' /proc/$pid/stat)
echo "{\"broker_cpu_s\":$(( (u + s) / $(getconf CLK_TCK) )),\"load_average\":\"$(cut -d' ' -f1-3 /proc/loadavg)\"}"
