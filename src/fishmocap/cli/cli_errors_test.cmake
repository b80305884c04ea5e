# Bad input on every command path of the CLI (docs/cli.md, "Errors"): each
# case must fail with an exit code, print one line on stderr that names the
# flag or file at fault, and show none of the library's internal check text
# (a source file and line, "check '…' failed").
#   cmake -DFISHMOCAP=<binary> -DDATA=<tests/data> -DWORK=<scratch dir> -P cli_errors_test.cmake
cmake_minimum_required(VERSION 3.22)

include("${CMAKE_CURRENT_LIST_DIR}/cli_test_helpers.cmake")
start_test(FISHMOCAP DATA WORK)

set(scene "${DATA}/valid-two-cameras.json")
# A result folder without poses, and one whose params.csv has no header.
file(MAKE_DIRECTORY "${WORK}/empty_result" "${WORK}/bad_result")
file(WRITE "${WORK}/empty_result/params.csv" "")
file(WRITE "${WORK}/bad_result/params.csv" "frame,fish\n1,0\n")
file(WRITE "${WORK}/not_a_model.glb" "not a model")
file(WRITE "${WORK}/frames/readme.txt" "no images here")

# expect_error(PATTERN ARGS...): runs the binary with ARGS; it must fail with
# exactly one error line on stderr ("fishmocap: error: …", after any info
# lines), containing PATTERN, and no internal check text.
set(listed "")
macro(expect_error pattern)
  run(${ARGN})
  expect_failure()
  string(REGEX MATCHALL "fishmocap: error:" error_marks "${err}")
  list(LENGTH error_marks num_error_lines)
  if(NOT num_error_lines EQUAL 1)
    fail("expected one error line on stderr, got ${num_error_lines}")
  endif()
  string(REGEX MATCH "fishmocap: error: [^\n]*" error_line "${err}")
  string(FIND "${error_line}" "${pattern}" position)
  if(position EQUAL -1)
    fail("expected the error line to contain '${pattern}'")
  endif()
  if(err MATCHES "check '|\\.cc:[0-9]+|\\.h:[0-9]+")
    fail("internal check text in a user's error")
  endif()
  string(APPEND listed "  fishmocap ${ARGN}\n    ${error_line}\n")
endmacro()

# Flags and their values.
expect_error("--fish: must be >= 1, got 0" track --scene "${scene}" --model guppy --masks front=. --fish 0 -o out)
expect_error("--threads: must be >= 1, got 0" track --scene "${scene}" --model guppy --masks front=. --threads 0 -o out)
expect_error("--loss-scale: must be > 0, got -1" track --scene "${scene}" --model guppy --masks front=. --loss-scale -1 -o out)
expect_error("--threshold: must be in [0, 254], got 300" track --scene "${scene}" --model guppy --masks front=. --threshold 300 -o out)
expect_error("--model-scale: expected a number, got 'x'" track --scene "${scene}" --model guppy --masks front=. --model-scale x -o out)
expect_error("--full-frame-every: must be >= 1" track --scene "${scene}" --model guppy --masks front=. --full-frame-every 0 -o out)
expect_error("--init-step: must be > 0" track --scene "${scene}" --model guppy --masks front=. --init-step 0 -o out)
expect_error("--masks 'front': expected CAM=VALUE" track --scene "${scene}" --model guppy --masks front -o out)
expect_error("--refraction" track --scene "${scene}" --model guppy --masks front=. --refraction magic -o out)
expect_error("--scene is required" track --model guppy --masks front=. -o out)
# Files and folders of track.
expect_error("absent.json: cannot open the scene file" track --scene "${WORK}/absent.json" --model guppy --masks front=. -o out)
expect_error("no such model file and no such built-in species" track --scene "${scene}" --model "${WORK}/absent.glb" --masks front=. -o out)
expect_error("--masks front=${WORK}/frames: ${WORK}/frames: no PNG, TIFF, JPEG, PGM or BMP images in the folder"
             track --scene "${scene}" --model guppy --masks "front=${WORK}/frames" -o out)
expect_error("--video front=${WORK}/absent.mp4: ${WORK}/absent.mp4: no such video file"
             track --scene "${scene}" --model guppy --video "front=${WORK}/absent.mp4" -o out)
expect_error("--video front=${WORK}/not_a_model.glb: ${WORK}/not_a_model.glb: not a video that FFmpeg can open"
             track --scene "${scene}" --model guppy --video "front=${WORK}/not_a_model.glb" -o out)
# synth.
expect_error("--video encodes the images: drop --no-images" synth --preset paper-dataset-1-small --video --no-images -o s)
expect_error("--frames must be >= 1, got 0" synth --preset paper-dataset-1-small --frames 0 -o s)
expect_error("--mask-supersampling must be 1 … 16, got 0" synth --preset paper-dataset-1-small --mask-supersampling 0 -o s)
expect_error("unknown dataset preset 'nope'" synth --preset nope -o s)
# scene and project.
expect_error("bad-malformed.json: malformed JSON" scene check "${DATA}/bad-malformed.json")
expect_error("absent.json: cannot open the scene file" scene check "${WORK}/absent.json")
expect_error("--draw 'front=': expected CAM=IMAGE" scene check "${scene}" --draw front= -o check.png)
expect_error("--camera is required" project --scene "${scene}" --points "${DATA}/points.csv")
expect_error("absent.csv" project --scene "${scene}" --camera front --points "${WORK}/absent.csv" -o p.csv)
# model.
expect_error("absent.glb: no such model file" model info "${WORK}/absent.glb")
expect_error("unknown species 'nope'" model export --species nope -o m.glb)
expect_error("shape: factor height_0 = -1 must be > 0" model export --species guppy --height -1 -o m.glb)
# evaluate, export, view, report.
expect_error("d/params.csv: no such file" evaluate --gt "${WORK}/d" --result "${WORK}/empty_result")
expect_error("bad_result/params.csv:1: not a params.csv header" report "${WORK}/bad_result" -o r.html)
expect_error("empty_result: no model.glb here or in the parent folder" export gltf "${WORK}/empty_result" -o a.glb)
expect_error("empty_result: no model.glb here or in the parent folder" export bvh "${WORK}/empty_result" -o a.bvh)
expect_error("empty_result/joints.csv: cannot open" export kinematics "${WORK}/empty_result" -o k.csv)
expect_error("empty_result: no scene.json here or in the parent folder; give --scene" view "${WORK}/empty_result" -o v.html)
# calibrate.
expect_error("--tank '0.26,0.18,x': expected W,D,H" calibrate tank --tank 0.26,0.18,x --water-level 0.1
             --intrinsics "front=${WORK}/absent.json" -o c.json)
expect_error("--water-level -1: must be > 0 metres" calibrate tank --tank 0.26,0.18,0.17 --water-level -1
             --intrinsics "front=${WORK}/absent.json" -o c.json)
expect_error("--water-level 0.2: 0.2 m is above the walls (inner height 0.17 m)" calibrate tank --tank 0.26,0.18,0.17
             --water-level 0.2 --intrinsics "front=${WORK}/absent.json" -o c.json)
expect_error("--glass 0: must be > 0 metres" calibrate from-points "${WORK}/absent.json" --tank 0.26,0.18,0.17 --glass 0
             --water-level 0.1 -o c.json)
expect_error("--n-glass 0.5, --n-water 1.333: tank.refractive_index: every index must be >= 1" calibrate tank
             --tank 0.26,0.18,0.17 --water-level 0.1 --n-glass 0.5 --intrinsics "front=${WORK}/absent.json" -o c.json)
expect_error("--intrinsics '=${WORK}/absent.json': expected CAM=INTRINSICS.json" calibrate tank --tank 0.26,0.18,0.17
             --water-level 0.1 --intrinsics "=${WORK}/absent.json" -o c.json)
expect_error("absent.json: cannot open the intrinsics file" calibrate tank --tank 0.26,0.18,0.17 --water-level 0.1
             --intrinsics "front=${WORK}/absent.json" --markers "front=${WORK}/absent.png" -o c.json)
expect_error("board 'nonsense': unknown type 'nonsense'" calibrate intrinsics --board nonsense --images "${WORK}/frames" -o i.json)
expect_error("absent: no such folder" calibrate intrinsics --board checkerboard:9x6:0.02 --images "${WORK}/absent"
             -o i.json)
expect_error("absent.json" calibrate refine --scene "${WORK}/absent.json" --calibration "${WORK}/absent.json"
             --board checkerboard:9x6:0.02 --images "front=${WORK}/frames" -o r.json)

message(STATUS "error paths tested, with the message each prints:\n${listed}")
if(failures GREATER 0)
  message(FATAL_ERROR "${failures} check(s) failed")
endif()
