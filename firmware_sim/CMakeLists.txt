# firmware_sim: the software-in-the-loop simulation, one folder per kind of code.
#
#   firmware/include/tern/fw/   freestanding firmware: Controller, FixedRateScheduler, the seeded
#                               RNG (runtime only; installed with tern::runtime)
#   host/include/tern/sim/, host/src/   the host simulator (namespace tern::sim): plant (RK4,
#                               double), sensors, actuator, Monte Carlo, CSV/JSON reports
#   header_sil/                 a SIL executable: the firmware compiled against a header written
#                               by `tern compile`, run by the host simulator (tern_add_firmware_sim)

# The freestanding firmware side.
add_library(tern_firmware INTERFACE)
add_library(tern::firmware ALIAS tern_firmware)
target_include_directories(tern_firmware INTERFACE $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/firmware/include>)
target_link_libraries(tern_firmware INTERFACE tern::runtime)

# The host simulator.
file(GLOB TERN_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/host/src/*.cpp)
add_library(tern_sim STATIC ${TERN_SIM_SOURCES})
add_library(tern::sim ALIAS tern_sim)
target_include_directories(tern_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/host/include)
target_link_libraries(tern_sim PUBLIC tern::generator tern::firmware PRIVATE OpenMP::OpenMP_CXX)
target_compile_options(tern_sim PRIVATE -Wall -Wextra)

# The firmware translation unit's flags: what a microcontroller build uses (see
# cmake/arm-none-eabi.cmake and embedded/CMakeLists.txt), plus strict warnings. Host-compiled here.
set(TERN_FIRMWARE_FLAGS -ffreestanding ${TERN_FIRMWARE_CXX_FLAGS} ${TERN_FIRMWARE_WARNINGS})
set(TERN_FWSIM_DIR ${CMAKE_CURRENT_SOURCE_DIR} CACHE INTERNAL "firmware_sim source folder")

# tern_add_firmware_sim(TARGET HEADER <policy.hpp> NAME <name> [DEPENDS <files or targets>...])
#
# Builds TARGET: the firmware controller compiled against HEADER (a header written
# by `tern compile ... --name NAME`, so it defines namespace tern_policy_NAME), exactly
# as a user's firmware would include it, linked with the host simulator. Run it as
#   TARGET ARTIFACT [--trials N] [--seed S] [--rate HZ] [--lookup nearest|vote] [--csv FILE] ...
# to simulate the compiled-in table; its --csv equals `tern sim ARTIFACT --csv` for the
# same settings. HEADER may be generated at build time (list its producer in DEPENDS).
function(tern_add_firmware_sim target)
  cmake_parse_arguments(A "" "HEADER;NAME" "DEPENDS" ${ARGN})
  if(NOT A_HEADER OR NOT A_NAME)
    message(FATAL_ERROR "tern_add_firmware_sim(${target}): give HEADER and NAME")
  endif()
  get_filename_component(header "${A_HEADER}" ABSOLUTE)
  get_filename_component(header_dir "${header}" DIRECTORY)
  get_filename_component(header_file "${header}" NAME)
  # The firmware: controller + compiled-in policy, built with the embedded flags.
  # (The header is not listed as a source: a header generated at build time is made by
  # the DEPENDS target alone, and the compiler's dependency scan tracks its content.)
  add_library(${target}_firmware OBJECT ${TERN_FWSIM_DIR}/header_sil/firmware.cpp)
  target_include_directories(${target}_firmware PRIVATE ${header_dir})
  target_link_libraries(${target}_firmware PRIVATE tern::firmware)
  target_compile_definitions(${target}_firmware PRIVATE TERN_POLICY_HEADER="${header_file}"
                                                        TERN_POLICY_NS=tern_policy_${A_NAME})
  target_compile_options(${target}_firmware PRIVATE ${TERN_FIRMWARE_FLAGS})
  set(files "")
  foreach(dep ${A_DEPENDS})
    if(TARGET ${dep})
      add_dependencies(${target}_firmware ${dep})
    else()
      list(APPEND files ${dep})
    endif()
  endforeach()
  if(files)
    add_custom_target(${target}_header DEPENDS ${files})
    add_dependencies(${target}_firmware ${target}_header)
  endif()
  # The host: plant, sensors and Monte Carlo around that firmware.
  add_executable(${target} ${TERN_FWSIM_DIR}/header_sil/main.cpp $<TARGET_OBJECTS:${target}_firmware>)
  target_link_libraries(${target} PRIVATE tern::sim CLI11::CLI11)
  target_compile_options(${target} PRIVATE -Wall -Wextra)
endfunction()

# A user's header: cmake -DTERN_FW_POLICY_HEADERS="out/pendulum_policy.hpp;out/acrobot_policy.hpp"
# gives one target per header, tern_fw_sim_<name> (name from the header's namespace),
# built on request only: cmake --build build --target tern_fw_sim_pendulum
set(TERN_FW_POLICY_HEADERS "" CACHE STRING "Headers written by `tern compile` to build firmware simulators against")
foreach(h ${TERN_FW_POLICY_HEADERS})
  get_filename_component(habs "${h}" ABSOLUTE BASE_DIR "${CMAKE_SOURCE_DIR}")
  if(NOT EXISTS "${habs}")
    message(WARNING "TERN_FW_POLICY_HEADERS: ${habs} does not exist; run `tern compile` first (skipped)")
    continue()
  endif()
  file(STRINGS "${habs}" ns_line REGEX "^namespace tern_policy_[A-Za-z0-9_]+ {" LIMIT_COUNT 1)
  if(NOT ns_line MATCHES "^namespace tern_policy_([A-Za-z0-9_]+) {")
    message(WARNING "TERN_FW_POLICY_HEADERS: ${habs} defines no namespace tern_policy_<name>; not a `tern compile` header (skipped)")
    continue()
  endif()
  set(pname "${CMAKE_MATCH_1}")
  if(TARGET tern_fw_sim_${pname})
    message(WARNING "TERN_FW_POLICY_HEADERS: a second header for policy '${pname}' (${habs}) skipped")
    continue()
  endif()
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${habs}")
  tern_add_firmware_sim(tern_fw_sim_${pname} HEADER "${habs}" NAME ${pname})
  set_target_properties(tern_fw_sim_${pname} tern_fw_sim_${pname}_firmware PROPERTIES EXCLUDE_FROM_ALL ON)
endforeach()
