cmake_minimum_required(VERSION 3.20)
project(tern VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(TERN_BUILD_TESTS "Build the test suite" ON)
option(TERN_NATIVE "Optimise the generator for this machine's CPU (-march=native)" ON)

# The runtime: header-only, no dependencies, freestanding-clean.
add_subdirectory(runtime)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(zstd REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)

add_subdirectory(generator)
add_subdirectory(firmware_sim)
add_subdirectory(tools)

if(TERN_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
