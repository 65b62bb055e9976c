# tern_add_policy(TARGET <target> (SPEC <file.toml> | PRESET <name>) [NAME <name>]
#                 [FORMAT <format>] [TABLE_FORM <auto|array|string|incbin>]
#                 [PLANTS <plant library target>...])
#
# Solves the spec (or reuses the artifact cached under its spec hash), compiles the
# policy into <binary dir>/tern_policies/<name>_policy.hpp at build time, and adds
# that folder and the runtime headers to <target>'s include path. Editing the spec
# file regenerates the header; nothing else does (a new tern binary recompiles it
# from the cached artifact).
#
# PLANTS: plant libraries made by tern_add_plant() (cmake/TernPlant.cmake), for a spec
# whose plant is not built into tern. Every tern run of the build (spec hash, solve,
# inspect, compile) gets `--plants <library file>`; the header is regenerated when a
# library is rebuilt, and the cached artifact is keyed by the libraries' contents as
# well as the spec hash (an edited model is solved again). <target> also gets each
# plant header's folder and tern::plants (tern/plants/*.hpp) on its include path, so
# that firmware can run the same model (e.g. in a closed-loop test). Without PLANTS
# nothing of this applies: the commands are those of a tern without plant libraries.
#
# Needs TERN_EXECUTABLE (set by find_package(tern) or the tern build itself).
# The artifact cache is TERN_POLICY_CACHE_DIR (default <build>/tern_cache).
include_guard(GLOBAL)

set(_tern_policy_script "${CMAKE_CURRENT_LIST_DIR}/tern_policy_build.cmake")

function(tern_add_policy)
  cmake_parse_arguments(P "" "TARGET;SPEC;PRESET;NAME;FORMAT;TABLE_FORM" "PLANTS" ${ARGN})
  if(NOT P_TARGET)
    message(FATAL_ERROR "tern_add_policy: TARGET is required")
  endif()
  if(NOT TARGET ${P_TARGET})
    message(FATAL_ERROR "tern_add_policy: '${P_TARGET}' is not a target; call it after add_executable/add_library")
  endif()
  if((P_SPEC AND P_PRESET) OR (NOT P_SPEC AND NOT P_PRESET))
    message(FATAL_ERROR "tern_add_policy(${P_TARGET}): give exactly one of SPEC <file> or PRESET <name>")
  endif()
  if(NOT TERN_EXECUTABLE)
    message(FATAL_ERROR "tern_add_policy: TERN_EXECUTABLE is not set; use find_package(tern)")
  endif()
  if(P_SPEC)
    get_filename_component(spec "${P_SPEC}" ABSOLUTE BASE_DIR "${CMAKE_CURRENT_SOURCE_DIR}")
    if(NOT EXISTS "${spec}")
      message(FATAL_ERROR "tern_add_policy(${P_TARGET}): spec file ${spec} does not exist")
    endif()
    get_filename_component(default_name "${spec}" NAME_WE)
  else()
    set(spec "")
    set(default_name "${P_PRESET}")
  endif()
  if(P_NAME)
    set(name "${P_NAME}")
  else()
    string(MAKE_C_IDENTIFIER "${default_name}" name)
  endif()
  if(NOT P_TABLE_FORM)
    set(P_TABLE_FORM auto)
  endif()
  if(NOT TERN_POLICY_CACHE_DIR)
    set(TERN_POLICY_CACHE_DIR "${CMAKE_BINARY_DIR}/tern_cache")
  endif()
  set(out_dir "${CMAKE_CURRENT_BINARY_DIR}/tern_policies")
  set(header "${out_dir}/${name}_policy.hpp")
  set(deps "${TERN_EXECUTABLE_TARGET}")
  if(spec)
    list(APPEND deps "${spec}")
  endif()
  set(plant_define "")
  set(plant_dirs "")
  if(P_PLANTS)
    set(plant_files "")
    foreach(plant IN LISTS P_PLANTS)
      if(NOT TARGET ${plant})
        message(FATAL_ERROR "tern_add_policy(${P_TARGET}): PLANTS '${plant}' is not a target; call tern_add_plant() first")
      endif()
      get_target_property(file ${plant} TERN_PLANT_FILE)
      get_target_property(dir ${plant} TERN_PLANT_INCLUDE_DIR)
      if(NOT file)
        message(FATAL_ERROR "tern_add_policy(${P_TARGET}): PLANTS '${plant}' was not made by tern_add_plant()")
      endif()
      list(APPEND plant_files "${file}")
      list(APPEND plant_dirs "${dir}")
      list(APPEND deps ${plant} "${file}")
    endforeach()
    list(JOIN plant_files "|" plant_text)  # one argument: the script splits it again
    set(plant_define "-DPLANTS=${plant_text}")
  endif()
  add_custom_command(OUTPUT "${header}"
    COMMAND "${CMAKE_COMMAND}" "-DTERN=${TERN_EXECUTABLE}" "-DSPEC=${spec}" "-DPRESET=${P_PRESET}"
            "-DNAME=${name}" "-DFORMAT=${P_FORMAT}" "-DTABLE_FORM=${P_TABLE_FORM}" "-DHEADER=${header}"
            "-DCACHE=${TERN_POLICY_CACHE_DIR}" ${plant_define} -P "${_tern_policy_script}"
    DEPENDS ${deps} "${_tern_policy_script}"
    COMMENT "tern: policy '${name}' -> ${header}"
    VERBATIM)
  add_custom_target(${P_TARGET}_tern_policy_${name} DEPENDS "${header}")
  add_dependencies(${P_TARGET} ${P_TARGET}_tern_policy_${name})
  target_include_directories(${P_TARGET} PRIVATE "${out_dir}")
  if(TARGET tern::runtime)
    target_link_libraries(${P_TARGET} PRIVATE tern::runtime)
  endif()
  if(P_PLANTS)
    add_dependencies(${P_TARGET}_tern_policy_${name} ${P_PLANTS})
    target_include_directories(${P_TARGET} PRIVATE ${plant_dirs})
    if(TARGET tern::plants)
      target_link_libraries(${P_TARGET} PRIVATE tern::plants)
    endif()
  endif()
endfunction()
