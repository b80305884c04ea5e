include(GoogleTest)

# Precompiled headers. Nearly every translation unit parses the same standard
# library and Eigen headers, and every test GoogleTest's as well (about a
# second of each TU's compile at -O3); a PCH parses them once per build. Sources still include what they use: build with
# -DCMAKE_DISABLE_PRECOMPILE_HEADERS=ON to check that they compile without it.
# GCC accepts a PCH only if it was built with the same code-generation options,
# and the libraries compile with -fPIC but the executables with -fPIE, so the
# libraries share one PCH and the tests another (with GoogleTest's
# -DGTEST_HAS_PTHREAD=1): the first target of each kind builds it, the others
# reuse it. CMake compiles them with -Winvalid-pch, so a PCH that GCC rejects
# is a warning rather than a silent fallback to reading the headers.
set(FISHMOCAP_PCH_STD <algorithm> <array> <cmath> <cstdint> <cstdio> <cstdlib> <filesystem> <fstream>
    <functional> <limits> <map> <memory> <optional> <random> <set> <sstream> <string> <vector>)
set(FISHMOCAP_PCH_library ${FISHMOCAP_PCH_STD} <Eigen/Core> <Eigen/Geometry>)
set(FISHMOCAP_PCH_test ${FISHMOCAP_PCH_library} <gtest/gtest.h>)

# fishmocap_precompile_headers(target kind): gives target the PCH of its kind
# (library or test).
function(fishmocap_precompile_headers target kind)
  get_property(holder GLOBAL PROPERTY FISHMOCAP_PCH_HOLDER_${kind})
  if(holder)
    target_precompile_headers(${target} REUSE_FROM ${holder})
  else()
    target_precompile_headers(${target} PRIVATE ${FISHMOCAP_PCH_${kind}})
    # The PCH needs Eigen's headers even if this target itself does not.
    target_link_libraries(${target} PRIVATE Eigen3::Eigen)
    set_property(GLOBAL PROPERTY FISHMOCAP_PCH_HOLDER_${kind} ${target})
  endif()
endfunction()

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
  fishmocap_precompile_headers(${target} library)
  if(FISHMOCAP_BUILD_TESTS)
    foreach(test_source ${ARG_TESTS})
      get_filename_component(test_name ${test_source} NAME_WE)
      add_executable(${test_name} ${test_source})
      target_link_libraries(${test_name} PRIVATE ${target} fishmocap_testing ${ARG_TEST_DEPS})
      fishmocap_precompile_headers(${test_name} test)
      gtest_discover_tests(${test_name} DISCOVERY_TIMEOUT 60
                           PROPERTIES ENVIRONMENT "FISHMOCAP_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
    endforeach()
  endif()
endfunction()
