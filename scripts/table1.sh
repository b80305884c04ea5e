#!/usr/bin/env bash
# The reference's Table 1 on this machine, one core: ms per frame and accuracy
# of `fishmocap track` for each configuration, with --method fast and with
# --method paper (the reference as published) in the same run, and the fast
# method's accuracy on the paper run's frames (like for like).
#
#   scripts/table1.sh DATASET [FRAMES] [PAPER_FRAMES] [FIRST_FRAME]
#
# DATASET is a `fishmocap synth --preset paper-dataset-1 --no-images` folder
# (its clean masks: masks_clean/ when the dataset was degraded, else masks/).
# FRAMES (default 300) frames are tracked with the fast method and
# PAPER_FRAMES (default 20) with the paper method, from FIRST_FRAME (default
# 10, after the fish-free leading frames). Set FISHMOCAP to the binary (default
# build/src/fishmocap/cli/fishmocap) and TABLE1_OUT to keep the result folders.
#
# Timing: the CPU time of the fits in the fitting thread (summary.json's
# timings_s.fit_cpu) with --threads 1, so one core's work, whatever the
# views' reader threads (PNG decoding) running beside it take.
# It includes the first frame's initialisation, so each configuration is also
# run on its first frame alone and
#   ms per frame = (fit time of the run − fit time of the first frame) / (frames − 1).
# The initialisation database is built with 12° steps (990 entries, about 2 s)
# so that its build time varies little between the two runs.
# Size estimation: the extra cost of a frame of the size pre-pass is that of a
# run with --estimate-size FRAMES minus that of the same run without it, both
# less their first frame. The reference's "eight bending parameters" are
# K = 7 here: the built-in species have 7 bendable joints.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
dataset="${1:?usage: table1.sh DATASET [FRAMES] [PAPER_FRAMES] [FIRST_FRAME]}"
frames="${2:-300}"
paper_frames="${3:-20}"
first="${4:-10}"
fishmocap="${FISHMOCAP:-$root/build/src/fishmocap/cli/fishmocap}"
out="${TABLE1_OUT:-$(mktemp -d)}"
masks="$dataset/masks"
[[ -d "$dataset/masks_clean" ]] && masks="$dataset/masks_clean"
(( frames >= 2 && paper_frames >= 2 )) || { echo "table1.sh: FRAMES and PAPER_FRAMES must be >= 2" >&2; exit 1; }

# track NAME FRAMES ARGS...: runs on frames [first, first + FRAMES) into $out/NAME.
track() {
  local name="$1" count="$2"
  shift 2
  "$fishmocap" -q track --scene "$dataset/scene.json" --model "$dataset/model.glb" \
    --frames "$first:$((first + count))" --threads 1 --init-step 12 "$@" -o "$out/$name" > /dev/null
}
fit_seconds() { python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['timings_s']['fit_cpu'])" "$out/$1/summary.json"; }
# accuracy NAME: "position mm, yaw deg" means from `fishmocap evaluate`.
accuracy() {
  "$fishmocap" evaluate --gt "$dataset" --result "$out/$1" |
    awk '/^ *position/ {p = $3} /^ *yaw/ {y = $3} END {printf "%s mm, %s deg", p, y}'
}
# run NAME FRAMES ARGS...: the run and its first frame alone; prints ms per frame.
run() {
  local name="$1" count="$2"
  shift 2
  track "$name" "$count" "$@"
  track "$name-first" 1 "$@"
  python3 -c "import sys; print(f'{1e3 * (float(sys.argv[1]) - float(sys.argv[2])) / (int(sys.argv[3]) - 1):.1f}')" \
    "$(fit_seconds "$name")" "$(fit_seconds "$name-first")" "$count"
}

top=(--masks "top=$masks/top")
both=(--masks "front=$masks/front" --masks "top=$masks/top")
printf '%-58s | %-32s | %-32s | %-23s | %s\n' "configuration (1 fish)" "fast: ms/frame (fps), accuracy" \
  "paper: ms/frame (fps), accuracy" "fast on paper's frames" "fast/paper"
# name | views | refraction of fast | refraction of paper | K
configs=(
  "1 camera (top), no refraction compensation|top|none|none|1"
  "1 camera (top), refraction compensation|top|exact|paper|1"
  "2 cameras, no refraction compensation|both|none|none|1"
  "2 cameras, refraction compensation|both|exact|paper|1"
  "2 cameras, refraction compensation, K = 7 bends|both|exact|paper|7"
  "2 cameras, no refraction compensation, K = 7 bends|both|none|none|7"
)
for config in "${configs[@]}"; do
  IFS='|' read -r label views fast_refraction paper_refraction bends <<< "$config"
  if [[ "$views" == top ]]; then view_args=("${top[@]}"); else view_args=("${both[@]}"); fi
  key="${views}-${fast_refraction}-k${bends}"
  fast_ms=$(run "fast-$key" "$frames" "${view_args[@]}" --refraction "$fast_refraction" --bend-params "$bends")
  paper_ms=$(run "paper-$key" "$paper_frames" "${view_args[@]}" --method paper --refraction "$paper_refraction" \
    --bend-params "$bends")
  # The fast method's accuracy on the paper run's frames, for a like-for-like comparison.
  track "fast-$key-same" "$paper_frames" "${view_args[@]}" --refraction "$fast_refraction" --bend-params "$bends"
  python3 - "$label" "$fast_ms" "$(accuracy "fast-$key")" "$paper_ms" "$(accuracy "paper-$key")" \
    "$(accuracy "fast-$key-same")" <<'EOF'
import sys
label, fast, fast_acc, paper, paper_acc, same_acc = sys.argv[1:]
f, p = float(fast), float(paper)
print(f"{label:58s} | {f:7.1f} ({1e3 / f:6.1f}) {fast_acc:14s} | {p:7.1f} ({1e3 / p:5.2f}) {paper_acc:14s} | "
      f"{same_acc:14s} | {p / f:6.1f}x")
EOF
done

# Size estimation, 2 cameras, exact, K = 1: the cost of a pre-pass frame.
size_ms=$(run "fast-size" "$frames" "${both[@]}" --estimate-size "$frames")
plain_ms=$(run "fast-plain" "$frames" "${both[@]}")
scale=$(python3 -c "import json,sys; print(' '.join(f'{s:.4f}' for s in json.load(open(sys.argv[1]))['model']['scale']))" \
  "$out/fast-size/summary.json")
python3 -c "import sys; s, p = map(float, sys.argv[1:3]); print(f'2 cameras, refraction compensation, size estimation: {s - p:.1f} ms per pre-pass frame (scale fitted), then {p:.1f} ms per frame; estimated scale {sys.argv[3]}; accuracy {sys.argv[4]}')" \
  "$size_ms" "$plain_ms" "$scale" "$(accuracy fast-size)"
echo "result folders: $out"
