# Smoke test of the fishmocap binary (docs/cli.md), run by CTest as
#   cmake -DFISHMOCAP=<binary> -DDATA=<tests/data> -DWORK=<scratch dir> -P cli_test.cmake
# Each check runs one command and looks at its exit code, stdout and stderr.
cmake_minimum_required(VERSION 3.22)

include("${CMAKE_CURRENT_LIST_DIR}/cli_test_helpers.cmake")
start_test(FISHMOCAP DATA WORK)

# scene check, valid scene: exit 0 and the summary.
run(scene check "${DATA}/valid-two-cameras.json")
expect_exit(0)
expect_in(out "tank: inner 26.0 x 18.0 x 17.0 cm, glass 4.0 mm, water level 15.0 cm")
expect_in(out "camera 'front': 1920x1080 px, f = 1400.0 px, centre at (13.0, -31.0, 8.5) cm, through the front")
expect_in(out "camera 'top': 1920x1080 px, f = 1400.0 px, centre at (13.0, 9.0, 60.0) cm, through the water_surface (chosen from the geometry)")
expect_in(out "sees 100.0 % of the water volume")
expect_in(err "camera 'top' has no view_through; it looks through the water_surface interface")

# scene check, several problems: exit 1, one line per problem, each naming its field.
run(scene check "${DATA}/bad-several-problems.json")
expect_exit(1)
string(REGEX MATCHALL "bad-several-problems.json: [^\n]*" problem_lines "${err}")
list(LENGTH problem_lines num_problems)
if(NOT num_problems EQUAL 3)
  fail("expected 3 problem lines, found ${num_problems}")
endif()
expect_in(err "bad-several-problems.json: tank.glass_thickness: must be > 0 metres\n")
expect_in(err "bad-several-problems.json: cameras[0].width: must be a whole number of pixels")
expect_in(err "bad-several-problems.json: cameras[0].R: not a rotation")
if(NOT "${out}" STREQUAL "")
  fail("expected no summary on stdout for a bad scene")
endif()

run(scene check "${DATA}/bad-malformed.json")
expect_exit(1)
expect_in(err "bad-malformed.json: malformed JSON at line 4, column 45")

run(scene check "${DATA}/bad-camera-in-water.json")
expect_exit(1)
expect_in(err "bad-camera-in-water.json: cameras[0].t: cameras[0] (front) is inside the water")

run(scene check "${WORK}/absent.json")
expect_exit(1)
expect_in(err "absent.json: cannot open the scene file")

run(scene check)
expect_failure()

# project: one row per input row (blank lines are not rows), a status word each.
run(project --scene "${DATA}/valid-two-cameras.json" --camera front --points "${DATA}/points.csv" -o "${WORK}/out.csv")
expect_exit(0)
if(EXISTS "${WORK}/out.csv")
  file(STRINGS "${WORK}/out.csv" rows)
  list(LENGTH rows num_rows)
  if(NOT num_rows EQUAL 5)
    fail("expected a header and 4 rows in out.csv, found ${num_rows} lines: ${rows}")
  else()
    list(GET rows 0 header)
    list(GET rows 1 row1)
    list(GET rows 2 row2)
    list(GET rows 3 row3)
    list(GET rows 4 row4)
    if(NOT header STREQUAL "u,v,status")
      fail("header '${header}'")
    endif()
    # The first point is on the front camera's optical axis: the principal point.
    if(NOT row1 STREQUAL "959.500000000,539.500000000,ok")
      fail("row 1 '${row1}'")
    endif()
    if(NOT row2 STREQUAL ",,not_in_water" OR NOT row4 STREQUAL ",,not_in_water")
      fail("rows 2 and 4 '${row2}' '${row4}'")
    endif()
    if(NOT row3 MATCHES "^[0-9]+\\.[0-9]+,[0-9]+\\.[0-9]+,ok$")
      fail("row 3 '${row3}'")
    endif()
  endif()
else()
  fail("out.csv was not written")
endif()
expect_in(err "2 of 4 points visible in camera 'front'")

foreach(method exact paper none)
  run(project --scene "${DATA}/valid-two-cameras.json" --camera top --points "${DATA}/points.csv"
      --refraction ${method} -o "${WORK}/out-${method}.csv")
  expect_exit(0)
endforeach()

# A bad CSV row: exit 1 naming the line and column, and no output file.
run(project --scene "${DATA}/valid-two-cameras.json" --camera front --points "${DATA}/bad-points.csv" -o "${WORK}/bad-out.csv")
expect_exit(1)
expect_in(err "bad-points.csv:3: column y: 'zero' is not a finite number")
if(EXISTS "${WORK}/bad-out.csv")
  fail("bad-out.csv was written despite the error")
endif()

run(project --scene "${DATA}/valid-two-cameras.json" --camera side --points "${DATA}/points.csv" -o "${WORK}/x.csv")
expect_exit(1)
expect_in(err "no camera named 'side' in the scene (cameras: front, top)")

run(project --scene "${DATA}/bad-several-problems.json" --camera front --points "${DATA}/points.csv" -o "${WORK}/x.csv")
expect_exit(1)
expect_in(err "tank.glass_thickness")

run(project --scene "${DATA}/valid-two-cameras.json" --camera front --points "${DATA}/points.csv" --refraction bent -o "${WORK}/x.csv")
expect_failure()
expect_in(err "--refraction")

run(project --scene "${DATA}/valid-two-cameras.json" --camera front -o "${WORK}/x.csv")
expect_failure()
expect_in(err "--points is required")

# render: a PNG of the contour; a bad pose key names itself.
run(render --scene "${DATA}/valid-two-cameras.json" --model guppy --camera front
    --pose "x=0.13,y=0.09,z=0.07,yaw=20,bend=15" --fill -o "${WORK}/render.png")
expect_exit(0)
if(NOT EXISTS "${WORK}/render.png")
  fail("render wrote no image")
endif()
run(render --scene "${DATA}/valid-two-cameras.json" --model guppy --camera front --pose "x=0.1,wobble=3"
    -o "${WORK}/bad.png")
expect_failure()
expect_in(err "unknown key 'wobble'")

# synth with video: H.264 files next to the images.
run(-q synth --preset paper-dataset-1-small --frames 4 --video -o "${WORK}/dataset")
expect_exit(0)
foreach(camera front top)
  if(NOT EXISTS "${WORK}/dataset/video/${camera}.mp4")
    fail("synth --video wrote no video/${camera}.mp4")
  endif()
endforeach()

# report: the ground truth against itself, with the errors; a folder without joints.csv fails.
run(report "${WORK}/dataset/gt" --gt "${WORK}/dataset" -o "${WORK}/dataset/report.html")
expect_exit(0)
expect_in(err "wrote the report of 1 fish with errors")
file(READ "${WORK}/dataset/report.html" report_page LIMIT 2000000)
if(NOT report_page MATCHES "Errors against the ground truth" OR report_page MATCHES " src=")
  fail("report: the page has no errors section or loads a file")
endif()
run(report "${WORK}/dataset/video" -o "${WORK}/dataset/x.html")
expect_exit(1)
expect_in(err "joints.csv")

# synth with degradations: degraded masks in masks/, clean ones in masks_clean/.
run(-q synth --preset paper-dataset-1-small --frames 4 --no-images --jitter 1 --blobs 1 --missing-fins 0.5
    --antialiased-masks -o "${WORK}/degraded")
expect_exit(0)
foreach(folder masks_clean/front masks_aa/top)
  if(NOT EXISTS "${WORK}/degraded/${folder}/000003.png")
    fail("synth with degradations wrote no ${folder}/000003.png")
  endif()
endforeach()
run(-q synth --preset paper-dataset-1-small --frames 2 --no-images --scene-error-rotation 0.05
    --scene-error-water 0.5 -o "${WORK}/perturbed")
expect_exit(0)
run(scene check "${WORK}/perturbed/scene_perturbed.json")
expect_exit(0)
run(-q synth --preset paper-dataset-1-small --frames 4 --missing-fins 2 -o "${WORK}/bad")
expect_failure()

# demo: exit 0 and a report.
run(demo)
expect_exit(0)
expect_in(out "camera 'front'")
expect_in(out "paper")

# model export --model --scale: the rewritten model is that much longer.
run(-q model export --species guppy -o "${WORK}/guppy.glb")
expect_exit(0)
run(-q model export --model "${WORK}/guppy.glb" --scale 1.1 -o "${WORK}/guppy-1.1.glb")
expect_exit(0)
run(model info "${WORK}/guppy.glb")
string(REGEX MATCH "length ([0-9.]+) m" length_match "${out}")
set(length_1 "${CMAKE_MATCH_1}")
run(model info "${WORK}/guppy-1.1.glb")
string(REGEX MATCH "length ([0-9.]+) m" length_match "${out}")
set(length_2 "${CMAKE_MATCH_1}")
# Lengths are printed with 4 decimals: compare them in units of 0.1 mm.
string(REPLACE "." "" length_1_units "${length_1}")
string(REPLACE "." "" length_2_units "${length_2}")
if(length_1_units STREQUAL "")
  set(length_1_units 0)
endif()
math(EXPR ratio_per_mille "1000 * ${length_2_units}0 / (${length_1_units}0 + 1)")
if(length_1_units EQUAL 0 OR ratio_per_mille LESS 1090 OR ratio_per_mille GREATER 1105)
  fail("model export --scale 1.1: lengths ${length_1} and ${length_2} m")
endif()
run(-q model export --species guppy --model "${WORK}/guppy.glb" -o "${WORK}/both.glb")
expect_failure()
run(-q model export -o "${WORK}/none.glb")
expect_failure()

# calibrate: synthetic images (640x360), intrinsics, tank poses from markers,
# scene check --draw, the marker sheet; and the errors of bad inputs.
run(-q calibrate synth --preset paper-dataset-1-small --views 5 --underwater-views 3 --threads 2 -o "${WORK}/cal")
expect_exit(0)
file(READ "${WORK}/cal/boards.txt" boards)
string(REGEX MATCH "air ([^\n]*)" _ "${boards}")
set(air_board "${CMAKE_MATCH_1}")
string(REGEX MATCH "water ([^\n]*)" _ "${boards}")
set(water_board "${CMAKE_MATCH_1}")
foreach(camera front top)
  run(calibrate intrinsics --board "${air_board}" --images "${WORK}/cal/intrinsics/${camera}" --min-views 4
      -o "${WORK}/cal/intrinsics_${camera}.json")
  expect_exit(0)
  expect_in(err "5 of 5 views used")
endforeach()
run(calibrate tank --tank 0.26,0.18,0.17 --water-level 0.15 --detect-water-level
    --intrinsics front=${WORK}/cal/intrinsics_front.json --intrinsics top=${WORK}/cal/intrinsics_top.json
    --markers front=${WORK}/cal/markers/front.png --markers top=${WORK}/cal/markers/top.png
    --report "${WORK}/cal/calibration.json" -o "${WORK}/cal/scene.json")
expect_exit(0)
expect_in(err "camera 'top' through water_surface")
expect_in(err "water level")
run(scene check "${WORK}/cal/scene.json" --draw "front=${WORK}/cal/markers/front.png" -o "${WORK}/cal/check_front.png")
expect_exit(0)
if(NOT EXISTS "${WORK}/cal/check_front.png")
  fail("scene check --draw wrote no image")
endif()
# The under-water board is too small to be found at 640x360.
run(calibrate refine --scene "${WORK}/cal/scene.json" --calibration "${WORK}/cal/calibration.json" --board "${water_board}"
    --images front=${WORK}/cal/underwater/front --images top=${WORK}/cal/underwater/top -o "${WORK}/cal/refined.json")
expect_exit(1)
expect_in(err "no usable under-water board image")
run(calibrate intrinsics --board "charuco:9x6:0.03:0.022:DICT_6X6_250" --images "${WORK}/cal/intrinsics/front"
    -o "${WORK}/cal/wrong.json")
expect_exit(1)
expect_in(err "view_00.png: board not found (charuco:9x6:0.03:0.022:DICT_6X6_250)")
run(calibrate intrinsics --board "charuco:9x6" --images "${WORK}/cal/intrinsics/front" -o "${WORK}/cal/wrong.json")
expect_exit(1)
expect_in(err "board 'charuco:9x6': 5 fields needed")
foreach(sheet sheet.png sheet.pdf)
  run(calibrate markers --tank 0.26,0.18,0.17 --dpi 100 -o "${WORK}/cal/${sheet}")
  expect_exit(0)
  expect_in(err "wrote 20 markers")
endforeach()

# A camera without a board: synth writes where its top camera sees the tank's
# corners; from those picks alone calibrate from-points recovers f (3800 px)
# and the height (2.05 m); scene pick writes the page for picking them.
run(synth --preset shoal-top --frames 1 --threads 2 -o "${WORK}/shoal")
expect_exit(0)
run(calibrate from-points "${WORK}/shoal/gt/tank_points_top.json" --tank 1,1,0.08 --water-level 0.05
    -o "${WORK}/shoal/picked_scene.json" --report "${WORK}/shoal/picked_report.json")
expect_exit(0)
expect_in(err "camera 'top' through the water_surface: focal length 3800.")
expect_in(err "height above the floor 2.0500")
expect_in(err "k1 held at 0")
run(scene check "${WORK}/shoal/picked_scene.json")
expect_exit(0)
run(scene pick "${WORK}/shoal/images/top/000000.png" -o "${WORK}/shoal/pick.html")
expect_exit(0)
file(READ "${WORK}/shoal/pick.html" pick_page LIMIT 100000)
if(NOT pick_page MATCHES "floor_front_left")
  fail("scene pick: the page does not list the corners")
endif()
file(WRITE "${WORK}/shoal/bad_points.json" "{\"format\": \"fishmocap-tank-points/1\", \"width\": 2048, \"height\": 2048, \"points\": {\"floor_front_left\": [1, 2], \"rim_middle\": [3, 4]}}")
run(calibrate from-points "${WORK}/shoal/bad_points.json" --tank 1,1,0.08 --water-level 0.05 -o "${WORK}/shoal/x.json")
expect_exit(1)
expect_in(err "bad_points.json: points.rim_middle: unknown tank point")
file(WRITE "${WORK}/shoal/few_points.json" "{\"format\": \"fishmocap-tank-points/1\", \"width\": 2048, \"height\": 2048, \"points\": {\"floor_front_left\": [1, 2]}}")
run(calibrate from-points "${WORK}/shoal/few_points.json" --tank 1,1,0.08 --water-level 0.05 -o "${WORK}/shoal/x.json")
expect_exit(1)
expect_in(err "few_points.json: 1 point gives 2 equations for 8 unknowns: pick at least 5 points")

run(no-such-command)
expect_failure()

if(failures GREATER 0)
  message(FATAL_ERROR "${failures} CLI check(s) failed")
endif()
message(STATUS "all CLI checks passed")
