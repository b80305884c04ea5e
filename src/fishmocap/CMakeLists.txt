# One static library per module, bottom layer first (DESIGN.md module map).
if(FISHMOCAP_BUILD_TESTS)
  add_library(fishmocap_testing STATIC testing/test_main.cc testing/test_utils.cc)
  fishmocap_module_include_folder(fishmocap_testing testing)
  target_link_libraries(fishmocap_testing PUBLIC GTest::gtest GTest::gmock Eigen3::Eigen)
endif()

add_subdirectory(util)        # 0
add_subdirectory(geometry)    # 1
add_subdirectory(camera)      # 2
add_subdirectory(scene)       # 3
add_subdirectory(model)       # 4
add_subdirectory(silhouette)  # 5
add_subdirectory(imaging)     # 5
add_subdirectory(fit)         # 6
add_subdirectory(track)       # 7
add_subdirectory(synth)       # 7
add_subdirectory(io)          # 8
add_subdirectory(pipeline)    # 9
add_subdirectory(cli)         # 10
