#!/usr/bin/env bash
# CTest driver for the Blender import checks (docs/exports.md), run as
#   blender_test.sh gltf|bvh FISHMOCAP_BINARY WORK_DIR
# It writes small synthetic datasets (paper-dataset-1-small: one fish;
# paper-dataset-2-small: two fish, for glTF on an individual's shape made by
# `model export --height --width --fins`), exports their ground truth with
# fishmocap and runs blender_check_<format>.py (next to this script) on each
# export in headless Blender: for glTF the file with every fish, for BVH the
# file of the highest fish id (--fish), so the non-default choice is covered.
# Exit code: 0 when every check passes, 1 when one fails, or 77 (skip) when
# no `blender` is on PATH (Debian package `blender`) or Blender lacks bpy,
# the importer or numpy. $BLENDER overrides the blender executable.
set -euo pipefail

if [[ $# -ne 3 || ( "$1" != gltf && "$1" != bvh ) ]]; then
  echo "usage: $0 gltf|bvh FISHMOCAP_BINARY WORK_DIR" >&2
  exit 2
fi
format=$1 fishmocap=$2 work=$3
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
blender=${BLENDER:-$(command -v blender || true)}
if [[ -z "$blender" ]]; then
  echo "SKIP: blender is not installed (apt-get install --no-install-recommends blender python3-numpy)"
  exit 77
fi

rm -rf "$work"
mkdir -p "$work"
status=0
for preset in paper-dataset-1-small paper-dataset-2-small; do
  data=$work/$preset
  "$fishmocap" -q synth --preset "$preset" --no-images -o "$data"
  joints=$data/gt/joints.csv
  check_args=()
  if [[ $format == gltf ]]; then
    out=$data/anim.glb
    model=$data/model.glb
    if [[ $preset == paper-dataset-2-small ]]; then
      # An individual's shape, as track --estimate-shape writes it (fish_0.glb).
      model=$data/fish_0.glb
      "$fishmocap" -q model export --model "$data/model.glb" --height 1.2 --width 0.8 --fins 1.2 -o "$model"
    fi
    "$fishmocap" -q export gltf "$data/gt" -o "$out" --model "$model"
  else
    fish=$(tail -n +2 "$joints" | cut -d, -f2 | sort -n | tail -1)
    out=$data/anim.bvh
    "$fishmocap" -q export bvh "$data/gt" -o "$out" --model "$data/model.glb" --fish "$fish"
    check_args=(--fish "$fish")
  fi

  # --python-exit-code 1: an uncaught Python error fails the check instead of exiting 0.
  set +e
  "$blender" -b --factory-startup --python-exit-code 1 \
    --python "$here/blender_check_$format.py" -- "$out" "$joints" "${check_args[@]}"
  rc=$?
  set -e
  echo "$preset: blender_check_$format.py exited with $rc"
  if [[ $rc -eq 77 ]]; then
    exit 77
  elif [[ $rc -ne 0 ]]; then
    status=1
  fi
done
exit $status
