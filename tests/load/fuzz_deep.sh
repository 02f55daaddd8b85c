#!/usr/bin/env bash
# Deep fuzzing, by hand (not in CI): builds every libFuzzer target as .ci/fuzz does and runs each,
# one after the other and in one process (the machine may be shared), for N executions on a
# temporary copy of its corpus fuzz/corpus/<name without _fuzz>/. Prints one line per target:
# executions, seconds, coverage (cov: edges, ft: features), corpus size and crashes; a crashing
# input is kept in ARTIFACTS/<target>/ and the script goes on with the next target. The figures go
# in docs/benchmarks.md ("Fuzzing") with the machine and its load.
# Usage: tests/load/fuzz_deep.sh [N executions, default 10000000] [target ...] (default: all)
# Env: AGV_FUZZ_BUILD (default build-fuzz), AGV_FUZZ_ARTIFACTS (default /tmp/agv-fuzz-artifacts),
#      AGV_FUZZ_MAX_LEN (default 4096), AGV_FUZZ_MAX_SECONDS (a time bound per target, default none).
set -euo pipefail
cd "$(dirname "$0")/../.."
runs=${1:-10000000}
shift || true
dir=${AGV_FUZZ_BUILD:-build-fuzz}
artifacts=${AGV_FUZZ_ARTIFACTS:-/tmp/agv-fuzz-artifacts}
CC=clang CXX=clang++ cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=Release -DAGV_FUZZ=ON \
  -DAGV_FUZZ_WHOLE_STATION=ON -DAGV_BUILD_TESTS=OFF -DAGV_BUILD_BENCHMARKS=OFF >/dev/null
if [[ $# -gt 0 ]]; then
  targets=("$@")
else
  mapfile -t targets < <(ninja -C "$dir" -t targets all | sed -n 's/^\([A-Za-z0-9_]*_fuzz\): .*/\1/p' | grep -v '^cmake_' | sort -u)
fi
cmake --build "$dir" -j "$(nproc)" --target "${targets[@]}"
bin=$(realpath "$dir")
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
printf '%-22s %12s %8s %7s %7s %9s %8s\n' target executions seconds cov ft corpus crashes
for t in "${targets[@]}"; do
  name=${t%_fuzz}
  mkdir -p "$tmp/$name" "$artifacts/$t"
  [[ -d fuzz/corpus/$name ]] && cp -r "fuzz/corpus/$name/." "$tmp/$name/"
  limit=()
  [[ -n ${AGV_FUZZ_MAX_SECONDS:-} ]] && limit=(-max_total_time="$AGV_FUZZ_MAX_SECONDS")
  start=$(date +%s)
  status=0
  (cd "$tmp" && "$bin/$t" "$tmp/$name" -runs="$runs" "${limit[@]}" \
      -max_len="${AGV_FUZZ_MAX_LEN:-4096}" -print_final_stats=1 \
      -artifact_prefix="$artifacts/$t/" >"$tmp/$t.log" 2>&1) || status=$?
  secs=$(( $(date +%s) - start ))
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$tmp/$t.log" | tail -1)
  last=$(grep -E '^#[0-9]+' "$tmp/$t.log" | tail -1 || true)
  cov=$(sed -n 's/.* cov: \([0-9]*\).*/\1/p' <<<"$last")
  ft=$(sed -n 's/.* ft: \([0-9]*\).*/\1/p' <<<"$last")
  corp=$(sed -n 's/.* corp: \([0-9]*\).*/\1/p' <<<"$last")
  crashes=$(find "$artifacts/$t" -type f | wc -l)
  printf '%-22s %12s %8s %7s %7s %9s %8s\n' "$t" "${execs:-?}" "$secs" "${cov:-?}" "${ft:-?}" \
    "${corp:-?}" "$crashes"
  if [[ $status -ne 0 ]]; then
    echo "  $t stopped with status $status; the end of its log:" >&2
    tail -n 30 "$tmp/$t.log" >&2
  fi
done
