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

# Module include folders. A module's headers are reachable only through its
# own include folder, BUILD/module_include/<name>/, which holds one link,
# fishmocap/<name> -> src/fishmocap/<name>. A module gets the folders of the
# modules it links (PUBLIC deps pass theirs on, PRIVATE deps do not), so
# `#include "fishmocap/<other>/x.h"` compiles only when <other> is linked: a
# stale or missing link fails the build.
# fishmocap_module_include_folder(target name): gives target that folder.
function(fishmocap_module_include_folder target name)
  set(folder ${CMAKE_BINARY_DIR}/module_include/${name})
  if(NOT IS_SYMLINK ${folder}/fishmocap/${name})
    file(MAKE_DIRECTORY ${folder}/fishmocap)
    file(CREATE_LINK ${PROJECT_SOURCE_DIR}/src/fishmocap/${name} ${folder}/fishmocap/${name} SYMBOLIC)
  endif()
  target_include_directories(${target} PUBLIC ${folder})
endfunction()

# The layers of DESIGN.md's module map: a module links only modules of lower
# layers (tests may link any). fishmocap_check_layers(name layer deps...)
# records name's layer and fails the configuration, naming both modules, when
# one of deps is a fishmocap module of the same layer or above (or one not yet
# declared: the modules are declared bottom layer first).
function(fishmocap_check_layers name layer)
  set_property(GLOBAL PROPERTY FISHMOCAP_LAYER_${name} ${layer})
  foreach(dep ${ARGN})
    if(NOT dep MATCHES "^fishmocap_(.+)$")
      continue()
    endif()
    set(dep_name ${CMAKE_MATCH_1})
    get_property(dep_layer GLOBAL PROPERTY FISHMOCAP_LAYER_${dep_name})
    if("${dep_layer}" STREQUAL "")
      message(FATAL_ERROR "module ${name} (layer ${layer}) links ${dep}, which is not a module declared below it")
    endif()
    if(NOT dep_layer LESS layer)
      message(FATAL_ERROR "module ${name} (layer ${layer}) links ${dep} (layer ${dep_layer}): "
                          "a module may link only lower layers (docs/architecture.md)")
    endif()
  endforeach()
endfunction()

# fishmocap_module(NAME name LAYER n SOURCES ... [PUBLIC_DEPS ...]
#                  [PRIVATE_DEPS ...] [TESTS ...] [TEST_DEPS ...])
# Declares the static library fishmocap_<name> for one module of DESIGN.md's
# module map (layer n), and one GoogleTest executable per test source,
# registered in CTest.
function(fishmocap_module)
  cmake_parse_arguments(ARG "" "NAME;LAYER" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS;TESTS;TEST_DEPS" ${ARGN})
  set(target fishmocap_${ARG_NAME})
  fishmocap_check_layers(${ARG_NAME} ${ARG_LAYER} ${ARG_PUBLIC_DEPS} ${ARG_PRIVATE_DEPS})
  add_library(${target} STATIC ${ARG_SOURCES})
  fishmocap_module_include_folder(${target} ${ARG_NAME})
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
