# One static library per module, bottom layer first (DESIGN.md module map).
if(FISHMOCAP_BUILD_TESTS)
  add_library(fishmocap_testing STATIC testing/test_main.cc testing/test_utils.cc)
  target_include_directories(fishmocap_testing PUBLIC ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(fishmocap_testing PUBLIC GTest::gtest GTest::gmock Eigen3::Eigen)
endif()

add_subdirectory(util)
add_subdirectory(geometry)
add_subdirectory(camera)
add_subdirectory(scene)
add_subdirectory(synth)
add_subdirectory(pipeline)
add_subdirectory(cli)
