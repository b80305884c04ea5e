#!/usr/bin/env bash
# End-to-end speed of `fishmocap track` from a dataset's videos: decode,
# segment, associate, fit every fish with exact refraction, write the outputs.
# The whole process runs twice: first with the initialisation database's
# cache cold (a new cache file, so the database is built), then warm (the
# same file read), as every later recording of the same set-up runs. For
# each it prints the whole process's wall-clock time and frames per second;
# for the warm run the time per frame of each stage (summary.json), the
# start-up apart (opening the videos and learning their backgrounds; the
# database), the fit's iterations per frame, and the accuracy against the
# dataset's ground truth.
#
#   scripts/bench-video.sh DATASET [BEND_PARAMS] [MORE TRACK ARGS...]
#
# DATASET is a `fishmocap synth --preset NAME --video` folder (video/CAM.mp4
# for every camera, gt/): every camera's video is read, and the fish are as
# many as gt/params.csv holds. BEND_PARAMS defaults to 3 (track's default).
# Set FISHMOCAP to the binary (default build/src/fishmocap/cli/fishmocap) and
# BENCH_OUT to keep the result folders (cold/, warm/).
#
# Stage times are summed over threads: the views are read and segmented in
# threads of their own beside the fit, so on two cores they overlap and the
# end-to-end rate is higher than 1 / (sum of the stages).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
dataset="${1:?usage: bench-video.sh DATASET [BEND_PARAMS] [MORE TRACK ARGS...]}"
bend="${2:-3}"
shift $(( $# >= 2 ? 2 : 1 ))
fishmocap="${FISHMOCAP:-$root/build/src/fishmocap/cli/fishmocap}"
out="${BENCH_OUT:-$(mktemp -d)}"
mkdir -p "$out"
views=()
for video in "$dataset"/video/*.mp4; do views+=(--video "$(basename "$video" .mp4)=$video"); done
num_fish="$(python3 -c "import csv, sys; print(len({r['fish'] for r in csv.DictReader(open(sys.argv[1]))}))" \
            "$dataset/gt/params.csv")"
common=(--scene "$dataset/scene.json" --model "$dataset/model.glb" "${views[@]}" --bend-params "$bend"
        --fish "$num_fish" --init-cache "$out/init-cache.bin" --threads 2 "$@")

rm -f "$out/init-cache.bin"
for run in cold warm; do
  start=$(date +%s.%N)
  "$fishmocap" -q track "${common[@]}" -o "$out/$run"
  end=$(date +%s.%N)
  echo "$start $end" > "$out/$run/process_wall_s"
done
python3 - "$out" <<'EOF'
import csv, json, statistics, sys
out = sys.argv[1]
for run in ("cold", "warm"):
    summary = json.load(open(f"{out}/{run}/summary.json"))
    start, end = map(float, open(f"{out}/{run}/process_wall_s").read().split())
    frames, t = summary["frames"], summary["timings_s"]
    print(f"{run} cache: whole process {end - start:.2f} s, {frames / (end - start):.1f} frames/s "
          f"(start-up {t['startup']:.2f} s, initialisation database {t['init_database']:.2f} s)")
summary = json.load(open(f"{out}/warm/summary.json"))
frames, t = summary["frames"], summary["timings_s"]
print(f"{frames} frames of {summary['settings']['cameras']} video, {summary['settings'].get('fish', 1)} fish, "
      f"K = {summary['settings']['bend_params']}, refraction {summary['settings']['refraction']}")
print(f"warm, inside the run: {frames / t['total']:.1f} frames/s ({1000 * t['total'] / frames:.2f} ms per frame)")
for stage in ("read", "segment", "associate", "fit", "write"):
    print(f"  {stage:10s} {1000 * t[stage] / frames:8.2f} ms per frame (summed over threads)")
rows = list(csv.DictReader(open(f"{out}/warm/params.csv")))
iterations = [int(row["iterations"]) for row in rows if row["status"] == "ok"]
if iterations:
    print(f"fit iterations per ok row: mean {statistics.mean(iterations):.2f}, "
          f"median {statistics.median(iterations):g}, max {max(iterations)} ({len(iterations)} rows)")
print("statuses:", summary["frames_per_status"], "mirror images rejected:", summary["mirror_images_rejected"])
EOF
"$fishmocap" evaluate --gt "$dataset" --result "$out/warm"
