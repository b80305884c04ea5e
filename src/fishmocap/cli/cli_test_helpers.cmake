# Checks shared by the CLI test scripts (cli_test.cmake, track_video_test.cmake):
# run the binary, look at its exit code, stdout and stderr, count failures.
# The including script sets FISHMOCAP (the binary) and WORK (its folder).
set(failures 0)

# start_test(VARIABLE...): every named -D variable must be set; WORK is made
# empty, and track's per-user initialisation cache (DefaultInitialisationCache)
# is kept inside it.
macro(start_test)
  foreach(variable ${ARGN})
    if(NOT DEFINED ${variable})
      message(FATAL_ERROR "${CMAKE_SCRIPT_MODE_FILE}: -D${variable}=... is required")
    endif()
  endforeach()
  file(REMOVE_RECURSE "${WORK}")
  file(MAKE_DIRECTORY "${WORK}")
  set(ENV{FISHMOCAP_CACHE_DIR} "${WORK}/cache")
endmacro()
macro(fail text)
  message(SEND_ERROR "FAILED: ${text}\n  command: ${command}\n  exit: ${rc}\n  stdout:\n${out}\n  stderr:\n${err}")
  math(EXPR failures "${failures} + 1")
endmacro()

# run(args...): sets rc, out, err and command.
macro(run)
  set(command "fishmocap ${ARGN}")
  execute_process(COMMAND "${FISHMOCAP}" ${ARGN} WORKING_DIRECTORY "${WORK}"
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err TIMEOUT 300)
endmacro()

macro(expect_exit code)
  if(NOT "${rc}" STREQUAL "${code}")
    fail("expected exit code ${code}")
  endif()
endmacro()

# A failure must be an ordinary exit with a code, not a signal or a timeout.
macro(expect_failure)
  if(NOT "${rc}" MATCHES "^[0-9]+$" OR "${rc}" STREQUAL "0")
    fail("expected a non-zero exit code")
  endif()
endmacro()

macro(expect_in text pattern)
  string(FIND "${${text}}" "${pattern}" position)
  if(position EQUAL -1)
    fail("expected ${text} to contain '${pattern}'")
  endif()
endmacro()

