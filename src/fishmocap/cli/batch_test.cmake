# fishmocap batch, local runs (docs/cli.md, "fishmocap batch"), run by CTest as
#   cmake -DFISHMOCAP=<binary> -DWORK=<scratch dir> -P batch_test.cmake
# Six synthetic recordings (20 frames, 10 with the fish) with two workers; again with one output deleted,
# which alone is redone; a bad manifest row; a row that fails while the
# others finish; one row alone (--row) and the table from the status files
# (--collect).
cmake_minimum_required(VERSION 3.22)

include("${CMAKE_CURRENT_LIST_DIR}/cli_test_helpers.cmake")
start_test(FISHMOCAP WORK)

# The table CSV `file` must hold exactly the rows "ROW,OUTPUT,STATUS" of `expected`, in order.
macro(expect_table file)
  set(expected_rows ${ARGN})
  if(NOT EXISTS "${file}")
    fail("${file} was not written")
  else()
    file(STRINGS "${file}" table_rows)
    list(POP_FRONT table_rows table_header)
    if(NOT table_header STREQUAL "row,output,status,seconds,reason")
      fail("${file}: header '${table_header}'")
    endif()
    set(table_statuses "")
    foreach(table_row ${table_rows})
      string(REGEX MATCH "^[0-9]+,[^,]+,[a-z_]+" status_part "${table_row}")
      list(APPEND table_statuses "${status_part}")
    endforeach()
    if(NOT "${table_statuses}" STREQUAL "${expected_rows}")
      fail("${file}: statuses '${table_statuses}', expected '${expected_rows}'")
    endif()
  endif()
endmacro()

set(manifest "${WORK}/six.csv")
set(header "scene,model,inputs,options,output\n")
file(WRITE "${manifest}" "${header}")
foreach(seed RANGE 1 6)
  run(-q synth --preset paper-dataset-1 --frames 20 --seed ${seed} --no-images -o "${WORK}/data/rec${seed}")
  expect_exit(0)
  file(APPEND "${manifest}"
       "data/rec${seed}/scene.json,data/rec${seed}/model.glb,front=masks:data/rec${seed}/masks/front;top=masks:data/rec${seed}/masks/top,--threads 1,fits/rec${seed}\n")
endforeach()

# Six rows, two workers: each row started and finished, every output written.
run(batch six.csv --workers 2)
expect_exit(0)
set(all_done "")
foreach(seed RANGE 1 6)
  math(EXPR row "${seed} - 1")
  expect_in(err "info: row ${row} (fits/rec${seed}): started")
  string(REGEX MATCH "info: row ${row} \\(fits/rec${seed}\\): finished in [0-9.]+ s" finished "${err}")
  if(NOT finished)
    fail("no 'finished in' line for row ${row}")
  endif()
  if(NOT EXISTS "${WORK}/fits/rec${seed}/params.csv" OR EXISTS "${WORK}/fits/rec${seed}.partial")
    fail("fits/rec${seed}: no params.csv, or the .partial folder is left")
  endif()
  if(NOT EXISTS "${WORK}/fits/rec${seed}.log")
    fail("no log fits/rec${seed}.log")
  endif()
  list(APPEND all_done "${row},fits/rec${seed},done")
endforeach()
expect_in(err "info: 6 rows: 6 done, 0 skipped, 0 failed, 0 not run; wrote ${WORK}/six.status.csv")
expect_in(out "row  status      time s  output     reason")
expect_table("${WORK}/six.status.csv" ${all_done})
message(STATUS "six rows, two workers:\n${out}")

# Again with one output deleted: that row alone runs, the others are skipped.
file(REMOVE_RECURSE "${WORK}/fits/rec3")
run(batch six.csv --workers 2 --table "${WORK}/rerun.csv")
expect_exit(0)
expect_in(err "info: row 2 (fits/rec3): started")
string(REGEX MATCHALL "\\): started" started "${err}")
list(LENGTH started num_started)
if(NOT num_started EQUAL 1)
  fail("expected one row started, found ${num_started}")
endif()
expect_in(err "info: row 0 (fits/rec1): skipped, fits/rec1 exists")
expect_in(err "info: row 5 (fits/rec6): skipped, fits/rec6 exists")
expect_table("${WORK}/rerun.csv" "0,fits/rec1,skipped" "1,fits/rec2,skipped" "2,fits/rec3,done"
             "3,fits/rec4,skipped" "4,fits/rec5,skipped" "5,fits/rec6,skipped")
message(STATUS "the rerun with fits/rec3 deleted:\n${out}")

# A bad row: one line naming the manifest, the row and the field; nothing runs.
file(WRITE "${WORK}/bad.csv"
     "${header}data/rec1/scene.json,data/rec1/model.glb,front=masks:data/rec1/masks/front,,bad/a\n"
     "data/rec2/scene.json,data/rec2/model.glb,front=mask:data/rec2/masks/front,,bad/b\n")
run(batch bad.csv)
expect_exit(1)
expect_in(err "fishmocap: error: bad.csv: row 1 (line 3): inputs: 'front=mask:data/rec2/masks/front': unknown kind 'mask', expected video, masks or images\n")
if(EXISTS "${WORK}/bad")
  fail("a bad manifest ran rows")
endif()

# A row that fails (its scene is missing) while the others finish; exit 1.
file(WRITE "${WORK}/failing.csv"
     "${header}data/rec1/scene.json,data/rec1/model.glb,top=masks:data/rec1/masks/top,--threads 1,failing/a\n"
     "data/missing/scene.json,data/rec2/model.glb,top=masks:data/rec2/masks/top,,failing/b\n"
     "data/rec2/scene.json,data/rec2/model.glb,top=masks:data/rec2/masks/top,--threads 1,failing/c\n")
run(batch failing.csv --workers 2)
expect_exit(1)
expect_in(err "warning: row 1 (failing/b): failed: track exited with code 1: ")
expect_in(err "data/missing/scene.json")
expect_in(err "fishmocap: error: 1 of 3 rows did not finish (table: ${WORK}/failing.status.csv)")
expect_table("${WORK}/failing.status.csv" "0,failing/a,done" "1,failing/b,failed" "2,failing/c,done")
file(READ "${WORK}/failing.status.csv" failing_table)
if(NOT failing_table MATCHES "1,failing/b,failed,[0-9.]+,track exited with code 1: [^\n]*data/missing/scene.json")
  fail("the table gives no reason for the failed row:\n${failing_table}")
endif()
if(EXISTS "${WORK}/failing/b" OR NOT EXISTS "${WORK}/failing/c/params.csv")
  fail("failing/b exists or failing/c was not written")
endif()

# One row alone (what a Slurm task runs), then the table from the status files.
file(REMOVE_RECURSE "${WORK}/failing/a")
run(batch failing.csv --row 0)
expect_exit(0)
expect_in(err "info: row 0 (failing/a): finished in ")
run(batch failing.csv --collect --table "${WORK}/collected.csv")
expect_exit(1)
expect_table("${WORK}/collected.csv" "0,failing/a,done" "1,failing/b,failed" "2,failing/c,done")
run(batch failing.csv --row 3)
expect_exit(1)
expect_in(err "failing.csv: no row 3 (the manifest has rows 0 to 2)")

# Flags: a bad value or a combination that makes no sense is refused by name.
run(batch failing.csv --workers 0)
expect_exit(105)
expect_in(err "--workers: must be >= 1, got 0")
run(batch failing.csv --slurm --row 1)
expect_failure()
expect_in(err "excludes --row")
run(batch "${WORK}/absent.csv")
expect_exit(1)
expect_in(err "absent.csv: cannot open the manifest")

if(failures GREATER 0)
  message(FATAL_ERROR "${failures} check(s) failed")
endif()
