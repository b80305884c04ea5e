add_executable(fishmocap main.cc scene_commands.cc model_commands.cc demo_command.cc synth_command.cc evaluate_command.cc render_command.cc track_command.cc export_commands.cc)
target_link_libraries(fishmocap PRIVATE fishmocap_pipeline fishmocap_io fishmocap_model CLI11::CLI11)

if(FISHMOCAP_BUILD_TESTS)
  # Runs the binary on the scene and CSV files of tests/data (cli_test.cmake).
  add_test(NAME cli_smoke
           COMMAND ${CMAKE_COMMAND} -DFISHMOCAP=$<TARGET_FILE:fishmocap> -DDATA=${PROJECT_SOURCE_DIR}/tests/data
                   -DWORK=${CMAKE_CURRENT_BINARY_DIR}/cli_smoke -P ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.cmake)
endif()
