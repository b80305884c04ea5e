#!/usr/bin/env bash
# Builds the libFuzzer targets of fuzz/ with clang (ASan + UBSan) in
# build-fuzz/, prepares their seed corpora and runs each one:
#   scripts/fuzz.sh             1,000,000 executions per target
#   scripts/fuzz.sh SECONDS     SECONDS per target (the CI smoke uses 20)
#   scripts/fuzz.sh -runs=N     N executions per target
# FUZZ_TARGETS="scene_json glb" runs only those. Prints a table (target,
# executions, crashes) and exits non-zero if any target crashed; the crashing
# inputs are in build-fuzz/artifacts/<target>/ and the logs in
# build-fuzz/logs/. Reproduce one with build-fuzz/fuzz/fuzz_<target> FILE.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${FUZZ_BUILD_DIR:-$root/build-fuzz}"

limit=(-runs=1000000)
if [ $# -gt 1 ]; then
  echo "usage: $0 [SECONDS_PER_TARGET | -runs=N]" >&2
  exit 2
elif [ $# -eq 1 ]; then
  if [[ "$1" =~ ^[0-9]+$ ]]; then
    limit=(-max_total_time="$1")
  elif [[ "$1" =~ ^-runs=[0-9]+$ ]]; then
    limit=("$1")
  else
    echo "usage: $0 [SECONDS_PER_TARGET | -runs=N]" >&2
    exit 2
  fi
fi

for tool in clang clang++; do
  if ! command -v "$tool" > /dev/null; then
    echo "$tool not found: run scripts/install-deps.sh (Debian package clang)" >&2
    exit 1
  fi
done

# -O1 -g1: libFuzzer's usual optimisation, line tables for the stack traces;
# assertions stay on.
mkdir -p "$build_dir"
cmake -S "$root" -B "$build_dir" -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" \
  -DFISHMOCAP_BUILD_FUZZERS=ON -DFISHMOCAP_BUILD_TESTS=OFF -DFISHMOCAP_BUILD_BENCHMARKS=OFF \
  > "$build_dir.configure.log" 2>&1 || { cat "$build_dir.configure.log"; exit 1; }
cmake --build "$build_dir" --target fuzzers -j"$(nproc)"

# The seeds: files the project writes (fuzz_make_seeds) and fuzz/seeds/.
seeds="$build_dir/seeds"
rm -rf "$seeds"
"$build_dir/fuzz/fuzz_make_seeds" "$seeds" "$root/fuzz/seeds/gltf/tetrahedron.gltf"
for dir in "$root"/fuzz/seeds/*/; do
  mkdir -p "$seeds/$(basename "$dir")"
  cp "$dir"* "$seeds/$(basename "$dir")/"
done

targets=(${FUZZ_TARGETS:-scene_json tank_points gltf glb params_csv joints_csv project_points intrinsics marker_layout calibration_report})
mkdir -p "$build_dir/logs"
rows=()
failed=0
for target in "${targets[@]}"; do
  binary="$build_dir/fuzz/fuzz_$target"
  corpus="$build_dir/corpus/$target"  # what the runs found, kept between runs
  artifacts="$build_dir/artifacts/$target"
  log="$build_dir/logs/$target.log"
  mkdir -p "$corpus" "$artifacts" "$seeds/$target"
  before=$(find "$artifacts" -type f | wc -l)
  options=()
  [ -f "$root/fuzz/dicts/$target.dict" ] && options+=(-dict="$root/fuzz/dicts/$target.dict")
  # Models: inputs up to 8 KB (the seeds are 1.4 to 4 KB), or the runs get slow.
  case "$target" in gltf | glb) options+=(-max_len=8192) ;; esac
  echo "== fuzz_$target ${limit[*]}"
  status=0
  UBSAN_OPTIONS=print_stacktrace=1 "$binary" "${limit[@]}" "${options[@]}" -timeout=10 -rss_limit_mb=2048 \
    -print_final_stats=1 -artifact_prefix="$artifacts/" "$corpus" "$seeds/$target" > "$log" 2>&1 || status=$?
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  crashes=$(( $(find "$artifacts" -type f | wc -l) - before ))
  if [ "$status" -ne 0 ] && [ "$crashes" -eq 0 ]; then crashes=1; fi  # a crash without an artifact
  if [ "$crashes" -ne 0 ]; then
    failed=1
    tail -40 "$log"
    echo "fuzz_$target crashed: $log, inputs in $artifacts/"
  fi
  rows+=("$(printf '%-20s %12s %8s' "$target" "${runs:-?}" "$crashes")")
done

printf '%-20s %12s %8s\n' target executions crashes
printf '%s\n' "${rows[@]}"
exit "$failed"
