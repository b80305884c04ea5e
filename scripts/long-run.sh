#!/usr/bin/env bash
# A long run's memory: tracks a looped synthetic recording of FRAMES frames
# (default 100,000) end to end and samples the process's resident memory as
# it goes.
#
#   scripts/long-run.sh [FRAMES] [OUT_DIR]
#
# The recording: `synth --preset paper-dataset-1-small --frames 200 --video`
# (two 640×360 H.264 views, one fish), each video played forward and then
# backward (400 frames in which the fish swims on without a jump: forward,
# then tail first; it is out of view for 3 frames at each end, so its track
# ends and starts again every cycle), and that cycle repeated by ffmpeg
# (-stream_loop, stream copy: the timestamps run on) to FRAMES frames. A
# keyframe every 57 frames, so that the keyframes the background is learnt
# from fall at 8 places in the cycle: at x264's default of 250 they fall at 2,
# one of them with the fish in it, and the fish's blob there is cut.
# `track` runs with its defaults (two views: no smoothing) and --threads 2.
# Every 2 s the script reads VmRSS from /proc and the frames done (views.csv
# has a line per frame and view), and writes OUT_DIR/memory.csv
# (seconds,frames,rss_mib) and OUT_DIR/memory.svg. It prints the resident
# memory at frame 1000 and at the end, the growth between them, and the
# frames per second; exit status 1 when the growth exceeds 10 MiB.
# Set FISHMOCAP to the binary (default build/src/fishmocap/cli/fishmocap).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
frames="${1:-100000}"
out="${2:-$(mktemp -d)}"
fishmocap="${FISHMOCAP:-$root/build/src/fishmocap/cli/fishmocap}"
mkdir -p "$out"

data="$out/data"
if [ ! -f "$data/video/front.mp4" ]; then
  "$fishmocap" -q synth --preset paper-dataset-1-small --frames 200 --video -o "$data"
fi
loops=$(( (frames + 399) / 400 - 1 ))
views=()
for camera in front top; do
  ffmpeg -loglevel error -y -i "$data/video/$camera.mp4" \
    -filter_complex "[0:v]split[forward][back];[back]reverse[reversed];[forward][reversed]concat=n=2:v=1" \
    -c:v libx264 -crf 18 -pix_fmt yuv420p -g 57 "$out/cycle_$camera.mp4"
  ffmpeg -loglevel error -y -stream_loop "$loops" -i "$out/cycle_$camera.mp4" -c copy -frames:v "$frames" \
    "$out/$camera.mp4"
  views+=(--video "$camera=$out/$camera.mp4")
done

run="$out/run"
rm -rf "$run"
start=$(date +%s.%N)
"$fishmocap" -q track --scene "$data/scene.json" --model "$data/model.glb" "${views[@]}" --threads 2 \
  --no-init-cache -o "$run" &
pid=$!
echo "seconds,frames,rss_mib" > "$out/memory.csv"
while kill -0 "$pid" 2> /dev/null; do
  rss_kib=$(awk '/^VmRSS:/ {print $2}' "/proc/$pid/status" 2> /dev/null || true)
  done_frames=0
  if [ -f "$run/views.csv" ]; then done_frames=$(( ($(wc -l < "$run/views.csv") - 1) / 2 )); fi
  if [ -n "$rss_kib" ]; then
    echo "$(date +%s.%N | awk -v s="$start" '{printf "%.1f", $1 - s}'),$done_frames,$(awk -v k="$rss_kib" 'BEGIN {printf "%.1f", k / 1024}')" \
      >> "$out/memory.csv"
  fi
  sleep 2
done
wait "$pid"
end=$(date +%s.%N)

python3 - "$out" "$frames" "$start" "$end" <<'EOF'
import csv, json, sys
out, frames, start, end = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
samples = [(float(r["seconds"]), int(r["frames"]), float(r["rss_mib"])) for r in csv.DictReader(open(f"{out}/memory.csv"))]
summary = json.load(open(f"{out}/run/summary.json"))
after = [s for s in samples if s[1] >= 1000]
if not after:
    sys.exit("long-run: no sample after frame 1000 (too few frames?)")
at_1000, last = after[0], samples[-1]
peak = max(s[2] for s in after)
growth = peak - at_1000[2]
print(f"{summary['frames']} frames in {end - start:.1f} s, {summary['frames'] / (end - start):.1f} frames/s "
      f"(whole process); statuses {summary['frames_per_status']}")
print(f"resident memory: {at_1000[2]:.1f} MiB at frame {at_1000[1]}, {last[2]:.1f} MiB at frame {last[1]}, "
      f"peak after frame 1000 {peak:.1f} MiB: growth {growth:.1f} MiB (limit 10)")
# A small plot: resident memory against frames.
width, height, pad = 640, 240, 40
top = max(s[2] for s in samples) * 1.1
last_frame = max(s[1] for s in samples) or 1
points = " ".join(f"{pad + (width - 2 * pad) * f / last_frame:.1f},{height - pad - (height - 2 * pad) * m / top:.1f}"
                  for _, f, m in samples)
open(f"{out}/memory.svg", "w").write(
    f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" font-family="sans-serif" font-size="11">'
    f'<rect width="100%" height="100%" fill="white"/>'
    f'<polyline fill="none" stroke="#1f77b4" stroke-width="1.5" points="{points}"/>'
    f'<line x1="{pad}" y1="{height - pad}" x2="{width - pad}" y2="{height - pad}" stroke="black"/>'
    f'<line x1="{pad}" y1="{pad}" x2="{pad}" y2="{height - pad}" stroke="black"/>'
    f'<text x="{width / 2}" y="{height - 8}" text-anchor="middle">frame (0 to {last_frame})</text>'
    f'<text x="4" y="{pad - 8}">resident MiB (0 to {top:.0f})</text></svg>')
sys.exit(1 if growth > 10 else 0)
EOF
