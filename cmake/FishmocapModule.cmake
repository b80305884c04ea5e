include(GoogleTest)
# fishmocap_module(NAME name SOURCES ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...]
#                  [TESTS ...] [TEST_DEPS ...])
# Declares the static library fishmocap_<name> for one module of DESIGN.md's
# module map, and one GoogleTest executable per test source, registered in CTest.
function(fishmocap_module)
  cmake_parse_arguments(ARG "" "NAME" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS;TESTS;TEST_DEPS" ${ARGN})
  set(target fishmocap_${ARG_NAME})
  add_library(${target} STATIC ${ARG_SOURCES})
  target_include_directories(${target} PUBLIC ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(${target} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  if(FISHMOCAP_BUILD_TESTS)
    foreach(test_source ${ARG_TESTS})
      get_filename_component(test_name ${test_source} NAME_WE)
      add_executable(${test_name} ${test_source})
      target_link_libraries(${test_name} PRIVATE ${target} fishmocap_testing ${ARG_TEST_DEPS})
      gtest_discover_tests(${test_name} DISCOVERY_TIMEOUT 60
                           PROPERTIES ENVIRONMENT "FISHMOCAP_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
    endforeach()
  endif()
endfunction()
