#!/usr/bin/env bash
# End-to-end speed of `fishmocap track` from a dataset's videos: decode,
# segment, associate, fit every fish with exact refraction, write the outputs.
# Prints the frames per second and the time per frame of each stage
# (summary.json), and the accuracy against the dataset's ground truth.
#
#   scripts/bench-video.sh DATASET [BEND_PARAMS] [MORE TRACK ARGS...]
#
# DATASET is a `fishmocap synth --preset NAME --video` folder (video/CAM.mp4
# for every camera, gt/): every camera's video is read, and the fish are as
# many as gt/params.csv holds. BEND_PARAMS defaults to 7. The initialisation database is built
# once into DATASET/init-cache.bin by a one-frame run before the timed run (it
# depends only on the model and the cameras), so that the timed run measures
# what every later recording of the same set-up costs. Set FISHMOCAP to the
# binary (default build/src/fishmocap/cli/fishmocap) and BENCH_OUT to keep the
# result folder.
#
# Stage times are summed over threads: the views are read and segmented in
# threads of their own beside the fit, so on two cores they overlap and the
# end-to-end rate is higher than 1 / (sum of the stages).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
dataset="${1:?usage: bench-video.sh DATASET [BEND_PARAMS] [MORE TRACK ARGS...]}"
bend="${2:-7}"
shift $(( $# >= 2 ? 2 : 1 ))
fishmocap="${FISHMOCAP:-$root/build/src/fishmocap/cli/fishmocap}"
out="${BENCH_OUT:-$(mktemp -d)}"
views=()
for video in "$dataset"/video/*.mp4; do views+=(--video "$(basename "$video" .mp4)=$video"); done
num_fish="$(python3 -c "import csv, sys; print(len({r['fish'] for r in csv.DictReader(open(sys.argv[1]))}))" \
            "$dataset/gt/params.csv")"
common=(--scene "$dataset/scene.json" --model "$dataset/model.glb" "${views[@]}" --bend-params "$bend"
        --fish "$num_fish" --init-cache "$dataset/init-cache.bin" --threads 2 "$@")

"$fishmocap" -q track "${common[@]}" --frames 10:11 -o "$out/warm-up"
"$fishmocap" -q track "${common[@]}" -o "$out/run"
python3 - "$out/run/summary.json" <<'EOF'
import json, sys
summary = json.load(open(sys.argv[1]))
frames, t = summary["frames"], summary["timings_s"]
print(f"{frames} frames of {summary['settings']['cameras']} video, {summary['settings'].get('fish', 1)} fish, "
      f"K = {summary['settings']['bend_params']}, refraction {summary['settings']['refraction']}")
print(f"end to end: {frames / t['total']:.1f} frames/s ({1000 * t['total'] / frames:.2f} ms per frame, wall clock)")
for stage in ("read", "segment", "associate", "fit", "write"):
    print(f"  {stage:10s} {1000 * t[stage] / frames:8.2f} ms per frame (summed over threads)")
print("statuses:", summary["frames_per_status"], "mirror images rejected:", summary["mirror_images_rejected"])
EOF
"$fishmocap" evaluate --gt "$dataset" --result "$out/run"
