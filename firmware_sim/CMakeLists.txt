# firmware_sim: the software-in-the-loop simulation.
#
#   include/tern/fw/controller.hpp  firmware: Controller + FixedRateScheduler (runtime only, freestanding)
#   include/tern/fw/sim.hpp, host/  host: plant (RK4, double), sensors, actuator, Monte Carlo, reports
#   header_build/                   the controller built against a header written by `tern compile`

# Host side of the software-in-the-loop simulation (plant, sensors, Monte Carlo).
file(GLOB TERN_FWSIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/host/*.cpp)
add_library(tern_firmware_host STATIC ${TERN_FWSIM_SOURCES})
target_include_directories(tern_firmware_host PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tern_firmware_host PUBLIC tern::generator tern::runtime PRIVATE OpenMP::OpenMP_CXX)
target_compile_options(tern_firmware_host PRIVATE -Wall -Wextra)

# The firmware translation unit's flags: what a microcontroller build uses (see
# cmake/arm-none-eabi.cmake and embedded/CMakeLists.txt), plus strict warnings. Host-compiled here.
set(TERN_FIRMWARE_FLAGS -ffreestanding -fno-exceptions -fno-rtti -fno-threadsafe-statics -fno-use-cxa-atexit
    -Wall -Wextra -Wconversion -Wsign-conversion -Wshadow -Werror)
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
  add_library(${target}_firmware OBJECT ${TERN_FWSIM_DIR}/header_build/firmware.cpp)
  target_include_directories(${target}_firmware PRIVATE ${header_dir} ${TERN_FWSIM_DIR}/include)
  target_link_libraries(${target}_firmware PRIVATE tern::runtime)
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
  add_executable(${target} ${TERN_FWSIM_DIR}/header_build/main.cpp $<TARGET_OBJECTS:${target}_firmware>)
  target_link_libraries(${target} PRIVATE tern_firmware_host CLI11::CLI11)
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
