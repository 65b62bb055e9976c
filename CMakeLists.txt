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
option(TERN_FUZZ "Build only the libFuzzer targets (clang), with ASan and UBSan" OFF)
option(TERN_SANITIZE "Build everything with ASan and UBSan (tools/sanitize.sh)" OFF)
option(TERN_PYTHON "Build the Python module (import tern; needs pybind11)" ON)

if(TERN_FUZZ OR TERN_SANITIZE)
  # NDEBUG: Debian's toml++ 3.3 asserts on some malformed input instead of throwing.
  # float-cast-overflow: the runtime's float -> int conversions on huge inputs.
  add_compile_options(-fsanitize=address,undefined,float-cast-overflow -fno-sanitize-recover=all
                      -fno-omit-frame-pointer -g -DNDEBUG)
  add_link_options(-fsanitize=address,undefined,float-cast-overflow)
  # Tests that inspect symbols or run valgrind know the objects are instrumented.
  add_compile_definitions(TERN_SANITIZED=1)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # GCC's null checks make address comparisons non-constant, which breaks the generated
    # headers' static_asserts; ASan still catches null dereferences.
    add_compile_options(-fno-sanitize=null,nonnull-attribute,returns-nonnull-attribute)
  endif()
endif()
if(TERN_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link -Wno-pass-failed)
endif()

# The runtime: header-only, no dependencies, freestanding-clean.
add_subdirectory(runtime)
# TERN_FIRMWARE_CXX_FLAGS, TERN_FIRMWARE_WARNINGS: every firmware compile in the tree.
include(cmake/TernFirmwareFlags.cmake)
list(JOIN TERN_FIRMWARE_CXX_FLAGS " " TERN_FIRMWARE_CXX_FLAGS_TEXT)
list(JOIN TERN_FIRMWARE_WARNINGS " " TERN_FIRMWARE_WARNINGS_TEXT)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(zstd REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)

add_subdirectory(generator)
# tern_add_plant() in this build tree (plant libraries: the bench's, the tests'), and
# what the installed package records of this build for users' plant libraries.
set(TERN_PLANT_CXX_COMPILER "${CMAKE_CXX_COMPILER}")
set(TERN_PLANT_CXX_COMPILER_ID "${CMAKE_CXX_COMPILER_ID}")
set(TERN_PLANT_CXX_COMPILER_VERSION "${CMAKE_CXX_COMPILER_VERSION}")
set(TERN_PLANT_NATIVE ${TERN_NATIVE})
include(cmake/TernPlant.cmake)
if(TERN_FUZZ)
  add_subdirectory(tests/fuzz)
  return()
endif()
add_subdirectory(firmware_sim)
add_subdirectory(tools)
if(TERN_PYTHON AND NOT TERN_SANITIZE)
  add_subdirectory(generator/python)
endif()

# tern_add_policy() in this build tree, and the installed package (find_package(tern)).
set(TERN_EXECUTABLE "$<TARGET_FILE:tern>")
set(TERN_EXECUTABLE_TARGET tern)
include(cmake/TernPolicy.cmake)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
set_target_properties(tern_runtime PROPERTIES EXPORT_NAME runtime)
set_target_properties(tern_plants PROPERTIES EXPORT_NAME plants)
set_target_properties(tern_plant_sdk PROPERTIES EXPORT_NAME plant_sdk)
install(TARGETS tern RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS tern_runtime tern_plants tern_plant_sdk EXPORT ternTargets)
install(DIRECTORY runtime/include/tern DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
# Plant libraries (tern_add_plant()): the plant headers (tern::plants, freestanding: also
# what firmware includes to run a plant model) and the header-only part of the generator
# a library compiles its models' holds from (tern::plant_sdk).
install(DIRECTORY generator/plants/include/tern DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES ${TERN_PLANT_SDK_HEADERS} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/tern/gen)
install(EXPORT ternTargets NAMESPACE tern:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/tern)
configure_package_config_file(cmake/ternConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/ternConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/tern PATH_VARS CMAKE_INSTALL_BINDIR CMAKE_INSTALL_DATADIR)
# ARCH_INDEPENDENT: the runtime is header-only and the tool runs on the build host, so a
# 32-bit Cortex-M build may use the package installed by a 64-bit host build.
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/ternConfigVersion.cmake COMPATIBILITY SameMinorVersion
  ARCH_INDEPENDENT)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/ternConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/ternConfigVersion.cmake
              cmake/TernPolicy.cmake cmake/tern_policy_build.cmake cmake/TernPlant.cmake cmake/TernBoards.cmake
              cmake/TernFirmwareFlags.cmake
              cmake/arm-none-eabi.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/tern)
# Firmware side beyond the lookup: the fixed-rate controller and scheduler (freestanding,
# part of tern::runtime's include folder), and the emulated boards of tern_qemu_board().
install(DIRECTORY firmware_sim/firmware/include/tern DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES embedded/include/tern/emb/semihost.h embedded/include/tern/emb/board.hpp
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/tern/emb)
install(FILES embedded/src/startup.c embedded/src/semihost.c embedded/src/mem.c
        DESTINATION ${CMAKE_INSTALL_DATADIR}/tern/board)
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/board/tern_psram_sections.ld
     CONTENT "/* No policy table in PSRAM (embedded/CMakeLists.txt writes this for its own images). */\n")
install(FILES embedded/ld/common.ld embedded/ld/mps2_an386.ld embedded/ld/microbit.ld
              ${CMAKE_CURRENT_BINARY_DIR}/board/tern_psram_sections.ld
        DESTINATION ${CMAKE_INSTALL_DATADIR}/tern/board/ld)

if(TERN_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
