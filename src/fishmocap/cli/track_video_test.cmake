# `fishmocap track` from videos and images (docs/cli.md), run by CTest as
#   cmake -DFISHMOCAP=<binary> -DWORK=<scratch dir> -P track_video_test.cmake
# A small synthetic dataset with H.264 videos is made first; each case then
# damages the input in one way and checks the exit code, the message and
# views.csv. Accuracy is checked against the dataset's ground truth.
cmake_minimum_required(VERSION 3.22)

include("${CMAKE_CURRENT_LIST_DIR}/cli_test_helpers.cmake")
start_test(FISHMOCAP WORK)

macro(ffmpeg)
  set(command "ffmpeg ${ARGN}")
  execute_process(COMMAND ffmpeg -v error -y ${ARGN} WORKING_DIRECTORY "${WORK}"
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err TIMEOUT 120)
  if(NOT rc EQUAL 0)
    fail("ffmpeg failed")
  endif()
endmacro()

# Number of lines of a file that match a regular expression.
function(count_lines file regex result)
  file(STRINGS "${file}" lines REGEX "${regex}")
  list(LENGTH lines count)
  set(${result} ${count} PARENT_SCOPE)
endfunction()

# Mean position error (mm) of a result against the dataset: from `evaluate`.
macro(position_error result variable)
  run(evaluate --gt "${WORK}/d" --result "${result}")
  string(REGEX MATCH "position \\(mm\\) +([0-9.]+)" matched "${out}")
  set(${variable} "${CMAKE_MATCH_1}")
endmacro()

set(model "${WORK}/d/model.glb")
set(scene "${WORK}/d/scene.json")
set(d "${WORK}/d")

# 40 frames of paper-dataset-1-small (640x360), 3 of them fish-free at the start.
run(-q synth --preset paper-dataset-1-small --frames 40 --video -o "${d}")
expect_exit(0)

# From the videos: every frame with the fish fitted, close to the truth; the
# fish-free frames have no row; an overlay video per camera.
run(-q track --scene "${scene}" --model "${model}" --video "front=${d}/video/front.mp4" --video "top=${d}/video/top.mp4"
    --empty-frames 3 --overlay "${WORK}/overlay" --write-masks "${WORK}/masks" -o "${WORK}/clean")
expect_exit(0)
count_lines("${WORK}/clean/params.csv" ",ok,|,reinitialised," fitted)
if(NOT fitted EQUAL 37)
  fail("expected 37 fitted frames from video, got ${fitted}")
endif()
position_error("${WORK}/clean" error)
if(error STREQUAL "" OR error GREATER 1.5)
  fail("mean position error from video ${error} mm, expected <= 1.5 mm")
endif()
# The fish-free leading frames (a frame with no fish) have no row.
count_lines("${WORK}/clean/params.csv" "^[0-2],0," empty_rows)
if(NOT empty_rows EQUAL 0)
  fail("expected no rows for the fish-free frames 0-2, got ${empty_rows}")
endif()
foreach(camera front top)
  if(NOT EXISTS "${WORK}/overlay/${camera}.mp4" OR NOT EXISTS "${WORK}/masks/${camera}/000039.png")
    fail("no overlay video or written masks for ${camera}")
  endif()
endforeach()

# A model four times the fish's size (--model-scale 4): at that size every
# fish blob would be dropped as too small; the size pre-pass measures the
# blobs first, starts from their size and finds the fish's (scale 1, within
# 5 %), and the fits are as good as with the right size.
run(-q track --scene "${scene}" --model "${model}" --video "front=${d}/video/front.mp4" --video "top=${d}/video/top.mp4"
    --empty-frames 3 --model-scale 4 --estimate-size 20 -o "${WORK}/scaled")
expect_exit(0)
file(READ "${WORK}/scaled/summary.json" summary)
string(JSON scale_x GET "${summary}" model scale 0)
if(scale_x LESS 0.95 OR scale_x GREATER 1.05)
  fail("--model-scale 4 --estimate-size 20: estimated scale ${scale_x}, expected 1 within 5 %")
endif()
position_error("${WORK}/scaled" error)
if(error STREQUAL "" OR error GREATER 1.5)
  fail("mean position error with --model-scale 4 --estimate-size 20: ${error} mm, expected <= 1.5 mm")
endif()

# The same from image folders.
run(-q track --scene "${scene}" --model "${model}" --images "front=${d}/images/front" --images "top=${d}/images/top"
    --empty-frames 3 -o "${WORK}/images")
expect_exit(0)
position_error("${WORK}/images" error)
if(error STREQUAL "" OR error GREATER 1.5)
  fail("mean position error from images ${error} mm, expected <= 1.5 mm")
endif()

# Two fish in view, 30 mm apart (40 frames of paper-dataset-2-small, merged
# in the front view at times): the track follows the fish it started with,
# the one with the largest blobs in the first frame (ground-truth fish 0), and
# never jumps to the other. At least 35 of the 37 frames with fish must be
# fitted (36 are), every one within half their distance of fish 0 (when the
# larger blobs decided each frame, 25 of 37 rows were fish 1's).
run(-q synth --preset paper-dataset-2-small --frames 40 --video -o "${WORK}/two")
expect_exit(0)
run(-q track --scene "${WORK}/two/scene.json" --model "${WORK}/two/model.glb" --video "front=${WORK}/two/video/front.mp4"
    --video "top=${WORK}/two/video/top.mp4" --empty-frames 3 -o "${WORK}/two_fish")
expect_exit(0)
run(evaluate --gt "${WORK}/two" --result "${WORK}/two_fish")
string(REGEX MATCH "([0-9]+) of [0-9]+ ground-truth rows compared" compared "${out}")
set(compared "${CMAKE_MATCH_1}")
string(REGEX MATCH "position \\(mm\\) +[0-9.]+ +[0-9.]+ +[0-9.]+ +([0-9.]+)" matched "${out}")
set(worst "${CMAKE_MATCH_1}")
if(compared STREQUAL "" OR compared LESS 35 OR worst STREQUAL "" OR worst GREATER 15)
  fail("two fish: expected at least 35 rows of fish 0 within 15 mm, got ${compared} rows, worst ${worst} mm")
endif()

# The same two fish with --fish 2: both tracked in every frame with fish,
# through the front view's merges (jointly fitted there), each id matched to
# its own ground-truth fish by `evaluate`; views.csv has a blob-area column
# per fish. The two tracks start on the merged front blob, so their first
# rows are uncertain (a start fitted alone to a merged blob may lie on the
# other fish's part). Measured: 72 of 74 rows and the 2 starts uncertain,
# mean 0.87 mm, worst 2.4 mm (video).
run(-q track --scene "${WORK}/two/scene.json" --model "${WORK}/two/model.glb" --video "front=${WORK}/two/video/front.mp4"
    --video "top=${WORK}/two/video/top.mp4" --empty-frames 3 --fish 2 -o "${WORK}/both_fish")
expect_exit(0)
run(evaluate --gt "${WORK}/two" --result "${WORK}/both_fish")
expect_in(out "72 of 74 ground-truth rows compared, 0 missing, 0 lost, 2 uncertain")
expect_in(out "fish ids matched (result -> gt): 0->")
string(REGEX MATCH "position \\(mm\\) +([0-9.]+) +[0-9.]+ +[0-9.]+ +([0-9.]+)" matched "${out}")
if(CMAKE_MATCH_1 STREQUAL "" OR CMAKE_MATCH_1 GREATER 3 OR CMAKE_MATCH_2 GREATER 10)
  fail("two fish with --fish 2: expected a mean position error <= 3 mm and a worst <= 10 mm, got ${CMAKE_MATCH_1} and ${CMAKE_MATCH_2} mm")
endif()
file(STRINGS "${WORK}/both_fish/views.csv" header LIMIT_COUNT 1)
if(NOT header STREQUAL "frame,camera,input,blobs,mirror_images,fish_blob_area,fish_blob_area_1")
  fail("views.csv with --fish 2: header '${header}'")
endif()
run(-q track --scene "${WORK}/two/scene.json" --model "${WORK}/two/model.glb" --video "front=${WORK}/two/video/front.mp4"
    --fish 0 -o "${WORK}/no_fish")
expect_exit(105)
expect_in(err "--fish: must be >= 1, got 0")

# A mesh group the model does not have, an optional group outside --groups,
# and optional groups with the symmetric term: clear errors before any work.
run(-q track --scene "${scene}" --model "${model}" --video "front=${d}/video/front.mp4" --groups body,no_fin
    -o "${WORK}/groups")
expect_exit(1)
expect_in(err "--groups: the model")
expect_in(err "has no mesh group 'no_fin' (it has body, caudal_fin")
run(-q track --scene "${scene}" --model "${model}" --video "front=${d}/video/front.mp4" --groups body,dorsal_fin
    --optional-groups caudal_fin -o "${WORK}/groups")
expect_exit(1)
expect_in(err "--optional-groups: 'caudal_fin' is not one of --groups")
run(-q track --scene "${scene}" --model "${model}" --video "front=${d}/video/front.mp4" --optional-groups fins
    --symmetric 1 -o "${WORK}/groups")
expect_exit(1)
expect_in(err "does not combine with optional mesh groups")
run(-q track --scene "${scene}" --model "${model}" --video "front=${d}/video/front.mp4" --bend-prior -5
    -o "${WORK}/groups")
expect_exit(105)
expect_in(err "--bend-prior")

# A missing file: a clear error naming it, before any work.
run(-q track --scene "${scene}" --model "${model}" --video "front=${d}/video/nothing.mp4" -o "${WORK}/missing")
expect_exit(1)
expect_in(err "--video front=")
expect_in(err "nothing.mp4: no such video file")

# A video that is not a video.
file(WRITE "${WORK}/text.mp4" "not a video\n")
run(-q track --scene "${scene}" --model "${model}" --video "front=${WORK}/text.mp4" -o "${WORK}/text")
expect_exit(1)
expect_in(err "text.mp4")

# A frame size that contradicts the scene file.
ffmpeg(-i "${d}/video/front.mp4" -vf scale=320:180 "${WORK}/small.mp4")
run(-q track --scene "${scene}" --model "${model}" --video "front=${WORK}/small.mp4" -o "${WORK}/small")
expect_exit(1)
expect_in(err "frames are 320x180, camera 'front' is 640x360 in the scene file")

# Mismatched lengths: the top video has 25 frames. A warning; frames past its
# end are fitted from the front view alone and marked "ended" in views.csv.
ffmpeg(-i "${d}/video/top.mp4" -frames:v 25 "${WORK}/top25.mp4")
# The fins are optional here (reference 4.8): summary.json lists them.
run(track --scene "${scene}" --model "${model}" --video "front=${d}/video/front.mp4" --video "top=${WORK}/top25.mp4"
    --empty-frames 3 --optional-groups fins --pitch-prior 3 -o "${WORK}/lengths")
expect_exit(0)
expect_in(err "the views have different lengths")
file(READ "${WORK}/lengths/summary.json" summary)
string(JSON optional_count LENGTH "${summary}" settings optional_groups)
string(JSON first_optional GET "${summary}" settings optional_groups 0)
if(NOT optional_count EQUAL 4 OR NOT first_optional STREQUAL "caudal_fin")
  fail("expected the 4 fins of the model as optional groups, got ${optional_count} from ${first_optional}")
endif()
# --loss auto resolves to Cauchy at ¼ px for segmented views (docs/cli.md).
string(JSON loss GET "${summary}" settings loss)
string(JSON loss_scale GET "${summary}" settings loss_scale_px)
if(NOT loss STREQUAL "cauchy" OR NOT loss_scale MATCHES "^0\\.25")
  fail("expected the automatic loss cauchy at 0.25 px for videos, got ${loss} at ${loss_scale} px")
endif()
# The bend prior defaults to a quarter turn (docs/cli.md, --bend-prior).
string(JSON bend_prior GET "${summary}" settings bend_prior_deg)
if(NOT bend_prior EQUAL 90)
  fail("expected the default bend prior of 90 degrees, got ${bend_prior}")
endif()
# A prior given in degrees is recorded as given (3, not 3.0000000000000004).
string(JSON pitch_prior GET "${summary}" settings pitch_prior_deg)
if(NOT pitch_prior MATCHES "^3(\\.0)?$")
  fail("expected the pitch prior recorded as 3 degrees, got ${pitch_prior}")
endif()
count_lines("${WORK}/lengths/views.csv" ",top,ended," ended)
if(NOT ended EQUAL 15)
  fail("expected 15 top frames marked ended, got ${ended}")
endif()
count_lines("${WORK}/lengths/params.csv" "^3[0-9],0," late_rows)
if(NOT late_rows EQUAL 10)
  fail("expected rows for frames 30-39 from the front view alone, got ${late_rows}")
endif()

# A truncated video (a stream format without a trailing index, cut short):
# what is readable is used, the rest is marked.
ffmpeg(-i "${d}/video/top.mp4" -c:v libx264 -crf 10 -g 4 "${WORK}/top.mkv")
file(SIZE "${WORK}/top.mkv" size)
math(EXPR half "${size} * 6 / 10")
execute_process(COMMAND head -c ${half} "${WORK}/top.mkv" OUTPUT_FILE "${WORK}/cut.mkv")
run(-q track --scene "${scene}" --model "${model}" --video "front=${d}/video/front.mp4" --video "top=${WORK}/cut.mkv"
    --empty-frames 3 -o "${WORK}/truncated")
expect_exit(0)
count_lines("${WORK}/truncated/views.csv" ",top,ended," ended)
count_lines("${WORK}/truncated/views.csv" ",top,ok," readable)
if(ended EQUAL 0 OR readable LESS 10)
  fail("expected the truncated top video to give some frames and then 'ended' (${readable} ok, ${ended} ended)")
endif()
# Past its end the front view alone leaves the depth open (its σ is several
# mm, the error up to 12 mm, along the front camera's line of sight): those
# fits are marked depth_uncertain.
count_lines("${WORK}/truncated/params.csv" ",ok,|,reinitialised,|,uncertain,|,depth_uncertain," fitted)
if(NOT fitted EQUAL 37)
  fail("expected 37 fitted frames with a truncated top video, got ${fitted}")
endif()
count_lines("${WORK}/truncated/params.csv" ",depth_uncertain," depth_uncertain)
if(depth_uncertain LESS 1)
  fail("expected the front-only frames after the top video's end to be marked depth_uncertain, got none")
endif()

# Unsynchronised starts: the top recording starts 5 frames earlier (5 more
# fish-free frames, taken from its own first ones, so that they have noise).
# (The filter graph goes through a file: CMake would split it at its semicolons.)
file(WRITE "${WORK}/prepend.txt" "[0:v]split=3[a][b][c];[a]trim=end_frame=3,setpts=PTS-STARTPTS[x];"
     "[b]trim=end_frame=2,setpts=PTS-STARTPTS[y];[c]setpts=PTS-STARTPTS[z];[x][y][z]concat=n=3:v=1[out]")
ffmpeg(-i "${d}/video/top.mp4" -filter_complex_script "${WORK}/prepend.txt" -map "[out]" "${WORK}/top_early.mp4")
run(-q track --scene "${scene}" --model "${model}" --video "front=${d}/video/front.mp4"
    --video "top=${WORK}/top_early.mp4" --offset top=5 --empty-frames 3 -o "${WORK}/offset")
expect_exit(0)
position_error("${WORK}/offset" error)
if(error STREQUAL "" OR error GREATER 1.5)
  fail("mean position error with --offset ${error} mm, expected <= 1.5 mm")
endif()
run(-q track --scene "${scene}" --model "${model}" --video "front=${d}/video/front.mp4" --offset side=2 -o "${WORK}/o")
expect_exit(1)
expect_in(err "--offset side: no view of that camera is given")

# A fish leaving the view: the front camera's image is cut to its left part,
# through the fish (the scene is changed to match), so that the silhouette is
# clipped by the image edge. The fit must still follow the truth.
file(READ "${scene}" scene_json)
set(cut_width 330)
string(JSON scene_json SET "${scene_json}" cameras 0 width "${cut_width}")
file(WRITE "${WORK}/scene_cut.json" "${scene_json}")
ffmpeg(-i "${d}/video/front.mp4" -vf "crop=${cut_width}:360:0:0" "${WORK}/front_cut.mp4")
run(-q track --scene "${WORK}/scene_cut.json" --model "${model}" --video "front=${WORK}/front_cut.mp4"
    --video "top=${d}/video/top.mp4" --empty-frames 3 -o "${WORK}/leaving")
expect_exit(0)
position_error("${WORK}/leaving" error)
if(error STREQUAL "" OR error GREATER 2.0)
  fail("mean position error with the fish partly out of the front view ${error} mm, expected <= 2 mm")
endif()

if(failures GREATER 0)
  message(FATAL_ERROR "${failures} check(s) failed")
endif()
