# `cmake --install` into a fresh prefix, then the installed binary's `view`
# with FISHMOCAP_THREE_DIR unset: it finds three.js in
# PREFIX/share/fishmocap/three (DefaultThreeBuildDir, the nearest such folder
# above the binary) and embeds it. The installed three.core.js gets a marker
# line, so the page shows that the prefix's copy was read, not the build
# folder's link further up.
# cmake -DBUILD=DIR -DWORK=DIR -P install_test.cmake
set(prefix "${WORK}/prefix")
file(REMOVE_RECURSE "${WORK}")
file(MAKE_DIRECTORY "${WORK}")
execute_process(COMMAND "${CMAKE_COMMAND}" --install "${BUILD}" --prefix "${prefix}" RESULT_VARIABLE rc OUTPUT_QUIET
                ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "cmake --install failed (${rc}): ${err}")
endif()
set(marker "// fishmocap install test: the installed copy")
file(APPEND "${prefix}/share/fishmocap/three/build/three.core.js" "\n${marker}\n")
unset(ENV{FISHMOCAP_THREE_DIR})
set(fishmocap "${prefix}/bin/fishmocap")
execute_process(COMMAND "${fishmocap}" -q synth --preset paper-dataset-1-small --no-images --frames 5 -o "${WORK}/data"
                RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "installed synth failed (${rc}): ${err}")
endif()
execute_process(COMMAND "${fishmocap}" view "${WORK}/data/gt" -o "${WORK}/view.html" --scene "${WORK}/data/scene.json"
                        --model "${WORK}/data/model.glb"
                RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "the installed binary's view failed (${rc}): ${err}")
endif()
# The page holds three.js's core and its GLTFLoader, read from the prefix.
file(READ "${WORK}/view.html" page)
foreach(expected "<script id=\"three-core\"" "const REVISION = " "class GLTFLoader" "${marker}")
  string(FIND "${page}" "${expected}" at)
  if(at LESS 0)
    message(FATAL_ERROR "view.html of the installed binary lacks '${expected}'")
  endif()
endforeach()
message(STATUS "installed view: three.js found in the prefix")
