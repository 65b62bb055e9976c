# tern_add_policy(TARGET <target> (SPEC <file.toml> | PRESET <name>) [NAME <name>]
#                 [FORMAT <format>] [TABLE_FORM <auto|array|string|incbin>])
#
# Solves the spec (or reuses the artifact cached under its spec hash), compiles the
# policy into <binary dir>/tern_policies/<name>_policy.hpp at build time, and adds
# that folder and the runtime headers to <target>'s include path. Editing the spec
# file regenerates the header; nothing else does (a new tern binary recompiles it
# from the cached artifact).
#
# Needs TERN_EXECUTABLE (set by find_package(tern) or the tern build itself).
# The artifact cache is TERN_POLICY_CACHE_DIR (default <build>/tern_cache).
include_guard(GLOBAL)

set(_tern_policy_script "${CMAKE_CURRENT_LIST_DIR}/tern_policy_build.cmake")

function(tern_add_policy)
  cmake_parse_arguments(P "" "TARGET;SPEC;PRESET;NAME;FORMAT;TABLE_FORM" "" ${ARGN})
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
  add_custom_command(OUTPUT "${header}"
    COMMAND "${CMAKE_COMMAND}" "-DTERN=${TERN_EXECUTABLE}" "-DSPEC=${spec}" "-DPRESET=${P_PRESET}"
            "-DNAME=${name}" "-DFORMAT=${P_FORMAT}" "-DTABLE_FORM=${P_TABLE_FORM}" "-DHEADER=${header}"
            "-DCACHE=${TERN_POLICY_CACHE_DIR}" -P "${_tern_policy_script}"
    DEPENDS ${deps} "${_tern_policy_script}"
    COMMENT "tern: policy '${name}' -> ${header}"
    VERBATIM)
  add_custom_target(${P_TARGET}_tern_policy_${name} DEPENDS "${header}")
  add_dependencies(${P_TARGET} ${P_TARGET}_tern_policy_${name})
  target_include_directories(${P_TARGET} PRIVATE "${out_dir}")
  if(TARGET tern::runtime)
    target_link_libraries(${P_TARGET} PRIVATE tern::runtime)
  endif()
endfunction()
