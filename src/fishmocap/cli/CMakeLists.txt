add_executable(fishmocap main.cc scene_commands.cc model_commands.cc demo_command.cc synth_command.cc evaluate_command.cc render_command.cc track_command.cc export_commands.cc report_command.cc calibrate_command.cc batch_command.cc)
set(cli_modules fishmocap_pipeline fishmocap_io fishmocap_synth fishmocap_model fishmocap_imaging)
fishmocap_check_layers(cli 10 ${cli_modules})
fishmocap_module_include_folder(fishmocap cli)
target_link_libraries(fishmocap PRIVATE ${cli_modules} CLI11::CLI11)
# cmake --install BUILD --prefix P: P/bin/fishmocap, with three.js for `view`
# in P/share/fishmocap/three (io/CMakeLists.txt).
install(TARGETS fishmocap RUNTIME DESTINATION bin)
# Its own PCH (an executable's flags differ from the libraries' and tests'),
# with CLI11: header-only, it is parsed by every command's TU (the PCH saves
# about 1.5 s of a command TU's 7 to 19 s at -O3).
target_precompile_headers(fishmocap PRIVATE ${FISHMOCAP_PCH_library} <CLI/CLI.hpp>)

if(FISHMOCAP_BUILD_TESTS)
  # The installed binary (cmake --install into a fresh prefix) finds three.js
  # for `view` below its prefix (install_test.cmake). Skipped without three.js.
  add_test(NAME cli_installed_view
           COMMAND ${CMAKE_COMMAND} -DBUILD=${CMAKE_BINARY_DIR} -DWORK=${CMAKE_CURRENT_BINARY_DIR}/cli_installed_view
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/install_test.cmake)
  if(NOT EXISTS ${PROJECT_SOURCE_DIR}/node_modules/three/build/three.module.js)
    set_tests_properties(cli_installed_view PROPERTIES DISABLED TRUE)
  endif()

  # Runs the binary on the scene and CSV files of tests/data (cli_test.cmake).
  add_test(NAME cli_smoke
           COMMAND ${CMAKE_COMMAND} -DFISHMOCAP=$<TARGET_FILE:fishmocap> -DDATA=${PROJECT_SOURCE_DIR}/tests/data
                   -DWORK=${CMAKE_CURRENT_BINARY_DIR}/cli_smoke -P ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.cmake)

  # Bad input on every command path: one line naming the flag or file, no
  # internal check text (cli_errors_test.cmake).
  add_test(NAME cli_errors
           COMMAND ${CMAKE_COMMAND} -DFISHMOCAP=$<TARGET_FILE:fishmocap> -DDATA=${PROJECT_SOURCE_DIR}/tests/data
                   -DWORK=${CMAKE_CURRENT_BINARY_DIR}/cli_errors -P ${CMAKE_CURRENT_SOURCE_DIR}/cli_errors_test.cmake)

  # track from videos and images, and its handling of bad input (track_video_test.cmake).
  add_test(NAME cli_track_video
           COMMAND ${CMAKE_COMMAND} -DFISHMOCAP=$<TARGET_FILE:fishmocap> -DWORK=${CMAKE_CURRENT_BINARY_DIR}/cli_track_video
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/track_video_test.cmake)
  set_tests_properties(cli_track_video PROPERTIES TIMEOUT 900 LABELS slow)
  # fishmocap batch, local: six recordings with two workers, the rerun that
  # redoes only a deleted output, a bad row, a failing row (batch_test.cmake).
  add_test(NAME cli_batch
           COMMAND ${CMAKE_COMMAND} -DFISHMOCAP=$<TARGET_FILE:fishmocap> -DWORK=${CMAKE_CURRENT_BINARY_DIR}/cli_batch
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/batch_test.cmake)
  set_tests_properties(cli_batch PROPERTIES TIMEOUT 900 LABELS slow)
  # fishmocap batch --slurm on a one-node Slurm cluster that the script starts
  # on 127.0.0.1 (batch_slurm_test.sh). Skipped without slurm-wlm and munge.
  add_test(NAME cli_batch_slurm
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/batch_slurm_test.sh $<TARGET_FILE:fishmocap>
                   ${CMAKE_CURRENT_BINARY_DIR}/cli_batch_slurm)
  set_tests_properties(cli_batch_slurm PROPERTIES TIMEOUT 900 LABELS "slow;slurm" SKIP_RETURN_CODE 77)
  # The two longest tests start first (a high COST), so that the unit tests
  # run beside them instead of after them.
  set_tests_properties(cli_smoke cli_track_video PROPERTIES COST 10000)

  # Blender imports the glTF and BVH exports; joint positions match joints.csv
  # to 1e-4 m (src/fishmocap/io/blender_test.sh). Skipped without `blender`.
  foreach(format gltf bvh)
    add_test(NAME blender_import_${format}
             COMMAND ${PROJECT_SOURCE_DIR}/src/fishmocap/io/blender_test.sh ${format} $<TARGET_FILE:fishmocap>
                     ${CMAKE_CURRENT_BINARY_DIR}/blender_import_${format})
    set_tests_properties(blender_import_${format} PROPERTIES LABELS "slow;blender" SKIP_RETURN_CODE 77 TIMEOUT 300)
  endforeach()
  # The whole chain with a model in its own axes (snout +x, up +z) and in
  # glTF's: track, export gltf and bvh from the run alone, played back by
  # three.js and Blender to 1e-5 m of joints.csv (src/fishmocap/io/axes_chain_test.sh).
  add_test(NAME export_axes_chain
           COMMAND ${PROJECT_SOURCE_DIR}/src/fishmocap/io/axes_chain_test.sh $<TARGET_FILE:fishmocap>
                   ${CMAKE_CURRENT_BINARY_DIR}/export_axes_chain)
  set_tests_properties(export_axes_chain PROPERTIES LABELS "slow;blender" SKIP_RETURN_CODE 77 TIMEOUT 600)
endif()
