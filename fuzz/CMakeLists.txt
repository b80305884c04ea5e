# libFuzzer targets, one per parser of a user file (README.md here). Built only
# with -DFISHMOCAP_BUILD_FUZZERS=ON and clang; the top-level CMakeLists.txt
# compiles every library with -fsanitize=fuzzer-no-link,address,undefined.

# The parsers of user files in the pipeline and io modules, without the rest
# of fishmocap_pipeline and fishmocap_io, which would bring the whole project
# (OpenCV video, synthesis, exports) into this instrumented build.
add_library(fishmocap_fuzz_pipeline STATIC ${PROJECT_SOURCE_DIR}/src/fishmocap/pipeline/project_points.cc
                                           ${PROJECT_SOURCE_DIR}/src/fishmocap/io/calibration_files.cc)
fishmocap_module_include_folder(fishmocap_fuzz_pipeline pipeline)
fishmocap_module_include_folder(fishmocap_fuzz_pipeline io)
target_link_libraries(fishmocap_fuzz_pipeline PUBLIC fishmocap_scene fishmocap_fit fishmocap_imaging
                      PRIVATE fishmocap_util nlohmann_json::nlohmann_json)

# fishmocap_fuzzer(name library...): the fuzzer fuzz_<name> from <name>_fuzz.cc.
function(fishmocap_fuzzer name)
  add_executable(fuzz_${name} ${name}_fuzz.cc)
  target_link_libraries(fuzz_${name} PRIVATE ${ARGN})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  set_property(GLOBAL APPEND PROPERTY FISHMOCAP_FUZZERS fuzz_${name})
endfunction()

fishmocap_fuzzer(scene_json fishmocap_scene)
fishmocap_fuzzer(tank_points fishmocap_scene)
fishmocap_fuzzer(gltf fishmocap_model)
fishmocap_fuzzer(glb fishmocap_model)
fishmocap_fuzzer(params_csv fishmocap_io)
fishmocap_fuzzer(joints_csv fishmocap_io)
fishmocap_fuzzer(project_points fishmocap_fuzz_pipeline fishmocap_synth)
fishmocap_fuzzer(intrinsics fishmocap_fuzz_pipeline)
fishmocap_fuzzer(marker_layout fishmocap_fuzz_pipeline)
fishmocap_fuzzer(calibration_report fishmocap_fuzz_pipeline fishmocap_synth)

# `cmake --build build-fuzz --target fuzzers` builds them all and nothing else.
get_property(fuzzers GLOBAL PROPERTY FISHMOCAP_FUZZERS)
add_custom_target(fuzzers DEPENDS ${fuzzers})

# The generated seed corpora (scripts/fuzz.sh runs it).
add_executable(fuzz_make_seeds make_seeds.cc)
target_link_libraries(fuzz_make_seeds PRIVATE fishmocap_fuzz_pipeline fishmocap_synth fishmocap_io fishmocap_model)
add_dependencies(fuzzers fuzz_make_seeds)
