#!/usr/bin/env bash
# Installs what is missing, builds fishmocap and runs `fishmocap demo`.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/install-deps.sh"
BUILD_DIR="$root/build" "$root/scripts/build.sh"
# Without arguments the demo keeps its dataset, results and overlay videos in build/demo.
if [ "$#" -eq 0 ]; then set -- -o "$root/build/demo"; fi
"$root/build/src/fishmocap/cli/fishmocap" demo "$@"
