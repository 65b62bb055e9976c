file(GLOB TERN_TOOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(tern ${TERN_TOOL_SOURCES})
target_link_libraries(tern PRIVATE tern::generator tern::sim CLI11::CLI11)
target_compile_options(tern PRIVATE -Wall -Wextra)
if(TARGET tern_generator_mpi)
  target_link_libraries(tern PRIVATE tern_generator_mpi)
endif()

# ---- `tern bench`: its library and its lookup executables ----
# tools/bench/*.cpp: the bench report's parts, in a library that tern and
# tests/test_bench_report.cpp share, built with the paths `tern bench` needs at run
# time (compiler, size, nm, valgrind, runtime headers). tools/bench/lookup_bench.cpp
# times lookups with Google Benchmark (Debian's libbenchmark-dev; skipped when
# absent); tools/bench/lookup_count.cpp performs exactly N lookups for callgrind. Both
# land beside tern, where `tern bench` looks for them.
find_package(nlohmann_json 3 REQUIRED)
find_program(TERN_BENCH_SIZE_TOOL NAMES size)
find_program(TERN_BENCH_VALGRIND_TOOL NAMES valgrind)
if(NOT TERN_BENCH_SIZE_TOOL)
  set(TERN_BENCH_SIZE_TOOL size)  # a name: looked up on PATH when `tern bench` runs
endif()
if(NOT TERN_BENCH_VALGRIND_TOOL)
  set(TERN_BENCH_VALGRIND_TOOL valgrind)
endif()
string(TOUPPER "${CMAKE_BUILD_TYPE}" TERN_BENCH_BUILD_TYPE)
string(STRIP "${CMAKE_BUILD_TYPE}: ${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${TERN_BENCH_BUILD_TYPE}}" TERN_BENCH_FLAGS_TEXT)
string(REGEX REPLACE "  +" " " TERN_BENCH_FLAGS_TEXT "${TERN_BENCH_FLAGS_TEXT}")
add_library(tern_bench STATIC
  bench/bandwidth.cpp bench/embedded.cpp bench/format.cpp bench/json.cpp bench/machine.cpp bench/objects.cpp bench/process.cpp
  bench/plant_library.cpp bench/report.cpp bench/run.cpp bench/tool_output.cpp)
target_include_directories(tern_bench PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tern_bench PUBLIC tern::generator tern::sim nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX)
target_compile_options(tern_bench PRIVATE -Wall -Wextra)
target_compile_definitions(tern_bench PRIVATE
  TERN_BENCH_CXX="${CMAKE_CXX_COMPILER}" TERN_BENCH_SIZE="${TERN_BENCH_SIZE_TOOL}" TERN_BENCH_NM="${CMAKE_NM}"
  TERN_BENCH_VALGRIND="${TERN_BENCH_VALGRIND_TOOL}"
  TERN_BENCH_RUNTIME_INCLUDE="${PROJECT_SOURCE_DIR}/runtime/include" TERN_BENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  TERN_BENCH_BINARY_DIR="${PROJECT_BINARY_DIR}"
  "TERN_BENCH_FLAGS=\"${TERN_BENCH_FLAGS_TEXT}\"" TERN_BENCH_FIRMWARE_FLAGS="${TERN_FIRMWARE_CXX_FLAGS_TEXT}")
# tern solve --json reports the thread count (omp_get_max_threads).
target_link_libraries(tern PRIVATE tern_bench OpenMP::OpenMP_CXX)

# The plant library of the bench's "plant library vs built in" row: the built-in
# pendulum-4d model compiled by tern_add_plant() as a user's plant is, registered as
# "pendulum-library"; beside tern, where `tern bench` looks for it.
tern_add_plant(tern_bench_pendulum_library HEADER ${PROJECT_SOURCE_DIR}/generator/plants/include/tern/plants/dynamics.hpp
               MODEL tern::plants::Pendulum4 NAME pendulum-library)
# Installed into <libdir>/tern, where an installed `tern bench` looks for it next.
set_target_properties(tern_bench_pendulum_library PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
add_dependencies(tern tern_bench_pendulum_library)
include(GNUInstallDirs)
install(TARGETS tern_bench_pendulum_library LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/tern)
target_compile_definitions(tern_bench PRIVATE TERN_BENCH_INSTALLED_PLANT_DIR="${CMAKE_INSTALL_LIBDIR}/tern")

# tools/bench/hold_bench.cpp: the solver's holds timed alone on one thread (docs/SOLVER.md).
add_executable(hold_bench ${CMAKE_CURRENT_SOURCE_DIR}/bench/hold_bench.cpp)
target_link_libraries(hold_bench PRIVATE tern::generator CLI11::CLI11)
target_compile_options(hold_bench PRIVATE -Wall -Wextra)

add_executable(lookup_count ${CMAKE_CURRENT_SOURCE_DIR}/bench/lookup_count.cpp)
target_link_libraries(lookup_count PRIVATE tern::runtime)
target_compile_options(lookup_count PRIVATE -Wall -Wextra)
find_package(benchmark QUIET)
if(benchmark_FOUND)
  add_executable(lookup_bench ${CMAKE_CURRENT_SOURCE_DIR}/bench/lookup_bench.cpp)
  target_link_libraries(lookup_bench PRIVATE tern::generator benchmark::benchmark)
  target_compile_options(lookup_bench PRIVATE -Wall -Wextra)
else()
  message(STATUS "Google Benchmark not found (libbenchmark-dev): `tern bench` will skip ns/lookup")
endif()
