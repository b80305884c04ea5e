cmake_minimum_required(VERSION 3.22)
project(fishmocap VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(FISHMOCAP_BUILD_TESTS "Build the unit tests" ON)
option(FISHMOCAP_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(FISHMOCAP_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

if(FISHMOCAP_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
add_compile_options(-Wall -Wextra -Wno-unused-parameter)

include(cmake/Dependencies.cmake)
include(cmake/FishmocapModule.cmake)

if(FISHMOCAP_BUILD_TESTS)
  enable_testing()
endif()

add_subdirectory(src/fishmocap)
if(FISHMOCAP_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
