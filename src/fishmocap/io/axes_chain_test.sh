#!/usr/bin/env bash
# CTest driver for the whole chain with a model in its own axes
# (docs/exports.md, "The model travels with the result"), run as
#   axes_chain_test.sh FISHMOCAP_BINARY WORK_DIR
# On a small synthetic dataset (paper-dataset-1-small, one fish, masks) it
# tracks twice: with the model file as synth wrote it (glTF's axes, snout +z,
# up +y) and with the same model rewritten snout +x, up +z by
# rewrite_gltf_axes.py (independent of fishmocap's glTF code) and given to
# `track --model-forward +x --model-up +z`. Each run is exported with
# `export gltf RUN` and `export bvh RUN` (no --model: the model the run
# recorded), and played back by three.js (three_joints.mjs) and Blender
# (blender_check_gltf.py, blender_check_bvh.py): every joint of every frame
# must be within 1e-5 m (0.01 mm) of the run's joints.csv.
# Exit code: 0 when every check passes, 1 when one fails, 77 (skip) when
# neither three.js nor Blender can run; a client that is missing while the
# other runs is reported and skipped.
set -euo pipefail

if [[ $# -ne 2 ]]; then
  echo "usage: $0 FISHMOCAP_BINARY WORK_DIR" >&2
  exit 2
fi
fishmocap=$1 work=$2
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/../../.." && pwd)
blender=${BLENDER:-$(command -v blender || true)}
tolerance=1e-5

rm -rf "$work"
mkdir -p "$work"
data=$work/data
"$fishmocap" -q synth --preset paper-dataset-1-small --no-images -o "$data"
python3 "$here/rewrite_gltf_axes.py" "$data/model.glb" "$work/model_x_forward_z_up.glb" --forward +x --up +z

status=0 ran=0
# Runs one client check; 77 from it means the client is not available.
check() {
  local name=$1
  shift
  set +e
  "$@" > "$work/check.log" 2>&1
  local rc=$?
  set -e
  grep -E '^(three_joints|blender_check_(gltf|bvh)):' "$work/check.log" || tail -n 5 "$work/check.log"
  if [[ $rc -eq 77 ]]; then
    echo "$name: SKIP (client not available)"
  elif [[ $rc -ne 0 ]]; then
    echo "$name: FAILED (exit $rc)"
    status=1
  else
    ran=$((ran + 1))
  fi
}

for axes in default x_forward_z_up; do
  run=$work/run_$axes
  if [[ $axes == default ]]; then
    model_args=(--model "$data/model.glb")
  else
    model_args=(--model "$work/model_x_forward_z_up.glb" --model-forward +x --model-up +z)
  fi
  "$fishmocap" -q track --scene "$data/scene.json" "${model_args[@]}" --masks front="$data/masks/front" \
    --masks top="$data/masks/top" --no-init-cache -o "$run"
  "$fishmocap" -q export gltf "$run" -o "$run/anim.glb"
  "$fishmocap" -q export bvh "$run" -o "$run/anim.bvh"
  fps=$(python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["settings"]["frame_rate"])' \
        "$run/summary.json")
  echo "== model axes: $axes ($(tail -n +2 "$run/joints.csv" | wc -l) joint positions in joints.csv, $fps frames/s)"
  if command -v node > /dev/null; then
    check "three.js glTF ($axes)" env NODE_PATH="${NODE_PATH:-$root/node_modules}" \
      node "$here/three_joints.mjs" "$run/anim.glb" "$run/joints.csv" "$fps" "$tolerance"
  else
    echo "three.js glTF ($axes): SKIP (no node)"
  fi
  if [[ -n "$blender" ]]; then
    # --python-exit-code 1: an uncaught Python error fails the check instead of exiting 0.
    check "Blender glTF ($axes)" "$blender" -b --factory-startup --python-exit-code 1 \
      --python "$here/blender_check_gltf.py" -- "$run/anim.glb" "$run/joints.csv" --fps "$fps" --tol "$tolerance"
    check "Blender BVH ($axes)" "$blender" -b --factory-startup --python-exit-code 1 \
      --python "$here/blender_check_bvh.py" -- "$run/anim.bvh" "$run/joints.csv" --tol "$tolerance"
  else
    echo "Blender ($axes): SKIP (no blender)"
  fi
done
if [[ $status -eq 0 && $ran -eq 0 ]]; then
  exit 77
fi
exit $status
