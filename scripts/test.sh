#!/usr/bin/env bash
# Installs what is missing, builds everything and runs the whole test suite:
# first the release build, then the unit tests under AddressSanitizer and
# UndefinedBehaviorSanitizer (skip them with FISHMOCAP_SKIP_SANITIZERS=1),
# then a 10-second run of each fuzzer (skip it with FISHMOCAP_SKIP_FUZZ=1).
# Each stage prints its wall time.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/install-deps.sh"

# stage_done NAME: prints how long the stage took since the last call.
stage_start=$SECONDS
stage_done() {
  echo "== $1 took $((SECONDS - stage_start)) s"
  stage_start=$SECONDS
}

echo "== release build and tests"
BUILD_DIR="$root/build" "$root/scripts/build.sh"
ctest --test-dir "$root/build" --output-on-failure -j"$(nproc)"
stage_done "release build and tests"

if [ "${FISHMOCAP_SKIP_SANITIZERS:-0}" != 1 ]; then
  echo "== sanitizer build (ASan + UBSan) and tests"
  # -g1 instead of RelWithDebInfo's -g: line tables only, which is all that the
  # sanitizers' stack traces use (file:line, inlined frames included); full
  # debug info made the slowest TUs compile about 45 % longer.
  BUILD_DIR="$root/build-sanitize" BUILD_TYPE=RelWithDebInfo "$root/scripts/build.sh" \
    -DFISHMOCAP_SANITIZE=ON -DFISHMOCAP_BUILD_BENCHMARKS=OFF -DFISHMOCAP_BUILD_PYTHON=OFF \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g1 -DNDEBUG"
  # The slow client tests (Blender, video tracking), the Python package (not
  # built here) and the unit tests that take over 40 s under the sanitizers (they repeat, at full size,
  # code that the other tests run on small inputs) ran in the release stage.
  heavy='^(InitialisationDatabase\.(Nominal|CacheRoundTrip|FitFromDatabaseRecoversYawAnywhereInTheTank'
  heavy+='|LazyFindsTheBestEntryOfTheFullGrid)|FitFrame\.SigmaAllowsForTheBendsTheProfileCannotMake'
  heavy+='|Calibration\.Nominal|MaskRenderer\.TinySphereCentroidMatchesExactProjection|PaperDataset2\..*'
  heavy+='|RunTrack\.ANarrowerIndividualHasItsOwnWidthAtEveryStation)$'
  ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
    ctest --test-dir "$root/build-sanitize" --output-on-failure -j"$(nproc)" -LE slow -E "$heavy"
  stage_done "sanitizer build and tests"
fi

if [ "${FISHMOCAP_SKIP_FUZZ:-0}" != 1 ]; then
  echo "== fuzz smoke (10 s per target)"
  # The libFuzzer targets of fuzz/ (clang, ASan + UBSan) in build-fuzz/; skip
  # with FISHMOCAP_SKIP_FUZZ=1. Longer runs: scripts/fuzz.sh (fuzz/README.md).
  "$root/scripts/fuzz.sh" 10
  stage_done "fuzz smoke"
fi
