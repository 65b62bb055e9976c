# tern embedded: the runtime and compiled policies cross-compiled for Cortex-M.
#
# A CMake project of its own, configured with the cross toolchain, so the host build
# never needs the cross tools:
#
#   cmake -S embedded -B build/embedded/cross -DCMAKE_TOOLCHAIN_FILE=cmake/arm-none-eabi.cmake \
#         -DTERN_POLICY_DIR=<dir> -DTERN_EMBEDDED_POLICIES="pendulum_packed2;pendulum_base3;..."
#   cmake --build build/embedded/cross
#
# tools/embedded.sh does all of it (policies, build, QEMU runs, measurements); ctest
# runs that script (test embedded_qemu).
#
# Inputs, in TERN_POLICY_DIR (written by the host tool):
#   policy_<N>.hpp      `tern compile ... --name <N>` for each N in TERN_EMBEDDED_POLICIES
#                       (+ policy_<N>.S and .bin for --table-form incbin: assembled in).
#                       A name in TERN_PSRAM_POLICIES or ending in _psram puts the table
#                       in the AN386's PSRAM (ld/mps2_an386.ld); such policies, and
#                       tables over 224 KiB, are built for the M4F only.
#   image_<P>.hpp       `tern embedded config ARTIFACT`: plant and trial protocol for
#                       the firmware image of every policy whose name starts with <P>_
#                       (no image_<P>.hpp: no firmware image for those policies).
#
# Targets, per core C in {m4f (mps2-an386), m0plus (micro:bit-like nRF51 memory)}:
#   tern_fw_<C>_<N>.elf        the firmware image: Controller + FixedRateScheduler on SysTick,
#                              plant model, seeded trials, semihosting (src/firmware_main.cpp)
#   tern_bench_<C>_<N>.elf     instructions per lookup and stack use (src/bench_main.cpp)
#   tern_rt_<C>_<N>_<M>_<O>.elf  the runtime alone: lookup mode M in {nearest, vote, both, compiled, fixed,
#                              nearest_inlined, vote_inlined (flattened into the caller)},
#                              optimisation O in {O2, Os}; tern_rt_<C>_base_<O>.elf without it
#                              (src/runtime_size.cpp): their difference is the runtime's flash
cmake_minimum_required(VERSION 3.20)
project(tern_embedded LANGUAGES C CXX ASM)

if(NOT CMAKE_CROSSCOMPILING OR NOT CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  message(FATAL_ERROR "embedded/ is built with the cross toolchain: -DCMAKE_TOOLCHAIN_FILE=<repo>/cmake/arm-none-eabi.cmake")
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_C_STANDARD 11)
set(CMAKE_EXECUTABLE_SUFFIX ".elf")
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()
# -O2 everywhere (tern's Cortex-M optimisation level); -g only adds non-loaded debug sections.
set(CMAKE_C_FLAGS_RELEASE "-O2 -g")
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -g")

get_filename_component(TERN_ROOT "${CMAKE_CURRENT_SOURCE_DIR}/.." ABSOLUTE)
set(TERN_POLICY_DIR "" CACHE PATH "Folder of the generated policy headers (policy_<name>.hpp) and image configs")
set(TERN_EMBEDDED_POLICIES "" CACHE STRING "Policy names N: TERN_POLICY_DIR/policy_N.hpp, namespace tern_policy_N")
set(TERN_EMBEDDED_CORES "m4f;m0plus" CACHE STRING "Cores to build for (m4f, m0plus)")
set(TERN_PSRAM_POLICIES "" CACHE STRING "Policies (incbin form) whose table goes to the AN386's PSRAM (M4F only)")
option(TERN_IMAGE_HOST_FMA "Firmware images reproduce the host's fused multiply-add in the pendulum's derivative (host built with -march=native on an FMA machine)" OFF)
option(TERN_BENCH_SYNTHETIC_ACROBOT "M4F bench images also measure a random table of the acrobot's grid in PSRAM" ON)
if(NOT TERN_POLICY_DIR OR NOT TERN_EMBEDDED_POLICIES)
  message(FATAL_ERROR "give -DTERN_POLICY_DIR=<dir> and -DTERN_EMBEDDED_POLICIES=<names> (tools/embedded.sh does)")
endif()

# ---- The cores ----
include(${TERN_ROOT}/cmake/TernBoards.cmake)  # TERN_CPU_<core>, TERN_BOARD_<core>: the installed boards' own
set(TERN_LDSCRIPT_m4f ${CMAKE_CURRENT_SOURCE_DIR}/ld/${TERN_LDSCRIPT_NAME_m4f})
set(TERN_LDSCRIPT_m0plus ${CMAKE_CURRENT_SOURCE_DIR}/ld/${TERN_LDSCRIPT_NAME_m0plus})

# The runtime's translation units: freestanding, strict, warnings are errors.
include(${TERN_ROOT}/cmake/TernFirmwareFlags.cmake)
set(TERN_STRICT_FLAGS -ffreestanding ${TERN_FIRMWARE_WARNINGS} -Wdouble-promotion -fstack-usage)

set(TERN_MODES nearest vote both compiled fixed)  # TERN_RUNTIME_MODE 0 .. 4 of src/runtime_size.cpp
set(TERN_INCLUDES ${TERN_ROOT}/runtime/include ${TERN_ROOT}/firmware_sim/firmware/include ${TERN_ROOT}/generator/plants/include
  ${CMAKE_CURRENT_SOURCE_DIR}/include)

# The input sections ld/mps2_an386.ld puts in PSRAM: the tables of TERN_PSRAM_POLICIES.
set(psram_ld "/* written by embedded/CMakeLists.txt: TERN_PSRAM_POLICIES */\n")
foreach(name ${TERN_PSRAM_POLICIES})
  string(APPEND psram_ld "*(.rodata.tern_policy_${name})\n")
endforeach()
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/tern_psram_sections.ld CONTENT "${psram_ld}")

foreach(core ${TERN_EMBEDDED_CORES})
  # Startup, semihosting, memcpy & co.: one library per core.
  add_library(tern_emb_${core} STATIC src/startup.c src/semihost.c src/mem.c)
  target_include_directories(tern_emb_${core} PUBLIC ${TERN_INCLUDES})
  target_compile_options(tern_emb_${core} PUBLIC ${TERN_CPU_${core}} PRIVATE -ffreestanding -Wall -Wextra -Werror)
  target_compile_definitions(tern_emb_${core} PUBLIC ${TERN_BOARD_${core}})
  target_link_options(tern_emb_${core} PUBLIC ${TERN_CPU_${core}} -nostdlib -T${TERN_LDSCRIPT_${core}}
                      -L${CMAKE_CURRENT_SOURCE_DIR}/ld -L${CMAKE_CURRENT_BINARY_DIR} -Wl,--print-memory-usage)
endforeach()

# An STM32F405's memory map (ld/stm32f405.ld) for the M4F's images: startup and libraries
# as the M4F's, only the linker script differs (its core peripherals are the same).
if("m4f" IN_LIST TERN_EMBEDDED_CORES)
  set(TERN_LDSCRIPT_stm32f4 ${CMAKE_CURRENT_SOURCE_DIR}/ld/stm32f405.ld)
  add_library(tern_emb_stm32f4 STATIC src/startup.c src/semihost.c src/mem.c)
  target_include_directories(tern_emb_stm32f4 PUBLIC ${TERN_INCLUDES})
  target_compile_options(tern_emb_stm32f4 PUBLIC ${TERN_CPU_m4f} PRIVATE -ffreestanding -Wall -Wextra -Werror)
  target_compile_definitions(tern_emb_stm32f4 PUBLIC ${TERN_BOARD_m4f})
  target_link_options(tern_emb_stm32f4 PUBLIC ${TERN_CPU_m4f} -nostdlib -T${TERN_LDSCRIPT_stm32f4}
                      -L${CMAKE_CURRENT_SOURCE_DIR}/ld -L${CMAKE_CURRENT_BINARY_DIR} -Wl,--print-memory-usage)
endif()

# An image of one core: sources, the policy header's folder, the libraries.
function(tern_embedded_image target core)
  cmake_parse_arguments(A "" "" "SOURCES;DEFINES;OPTIONS;LIBS" ${ARGN})
  add_executable(${target} ${A_SOURCES})
  target_link_libraries(${target} PRIVATE tern_emb_${core} ${A_LIBS} gcc)
  target_compile_definitions(${target} PRIVATE ${A_DEFINES})
  target_compile_options(${target} PRIVATE ${A_OPTIONS})
  target_include_directories(${target} PRIVATE ${TERN_POLICY_DIR})
  target_link_options(${target} PRIVATE -Wl,-Map=$<TARGET_FILE:${target}>.map)
  set_target_properties(${target} PROPERTIES LINK_DEPENDS
    "${TERN_LDSCRIPT_${core}};${CMAKE_CURRENT_SOURCE_DIR}/ld/common.ld;${CMAKE_CURRENT_BINARY_DIR}/tern_psram_sections.ld")
endfunction()

foreach(core ${TERN_EMBEDDED_CORES})
  foreach(opt O2 Os)
    tern_embedded_image(tern_rt_${core}_base_${opt} ${core} SOURCES src/runtime_size.cpp
      DEFINES TERN_RUNTIME_BASELINE OPTIONS ${TERN_STRICT_FLAGS} -${opt})
  endforeach()
endforeach()

foreach(name ${TERN_EMBEDDED_POLICIES})
  set(header ${TERN_POLICY_DIR}/policy_${name}.hpp)
  if(NOT EXISTS ${header})
    message(FATAL_ERROR "${header} does not exist: run `tern compile ARTIFACT -o ${header} --name ${name}`")
  endif()
  set(extra "")
  set(table_bytes 0)
  if(EXISTS ${TERN_POLICY_DIR}/policy_${name}.bin)
    file(SIZE ${TERN_POLICY_DIR}/policy_${name}.bin table_bytes)
  endif()
  if(EXISTS ${TERN_POLICY_DIR}/policy_${name}.S)
    set(extra ${TERN_POLICY_DIR}/policy_${name}.S)
    set_source_files_properties(${extra} PROPERTIES OBJECT_DEPENDS ${TERN_POLICY_DIR}/policy_${name}.bin)
  endif()
  set(policy_defs TERN_POLICY_HEADER="policy_${name}.hpp" TERN_POLICY_NS=tern_policy_${name})
  string(REGEX MATCH "^[^_]+" plant "${name}")
  set(config ${TERN_POLICY_DIR}/image_${plant}.hpp)
  foreach(core ${TERN_EMBEDDED_CORES})
    list(FIND TERN_PSRAM_POLICIES ${name} in_psram)
    if((name MATCHES "_psram$" OR in_psram GREATER -1) AND NOT core STREQUAL "m4f")
      continue()  # the table lives in the AN386's PSRAM
    endif()
    if(core STREQUAL "m0plus" AND table_bytes GREATER 229376)
      message(STATUS "${name}: the ${table_bytes}-byte table does not fit the Cortex-M0+ target's 256 KiB flash (skipped)")
      continue()
    endif()
    # The fixed-point firmware image (tools/embedded.sh: pendfix_*) only: its table is the
    # pendulum's, whose runtime images and bench are built already.
    if(name MATCHES "^pendfix")
      set(pendfix ON)
    else()
      set(pendfix OFF)
    endif()
    # The runtime alone, per lookup mode and optimisation level.
    foreach(opt O2 Os)
      if(pendfix)
        break()
      endif()
      foreach(mode nearest vote both compiled fixed nearest_inlined vote_inlined)
        string(REGEX REPLACE "_inlined$" "" m "${mode}")
        list(FIND TERN_MODES ${m} mi)
        set(inl 0)
        if(mode MATCHES "_inlined$")
          set(inl 1)
        endif()
        tern_embedded_image(tern_rt_${core}_${name}_${mode}_${opt} ${core} SOURCES src/runtime_size.cpp ${extra}
          DEFINES ${policy_defs} TERN_RUNTIME_MODE=${mi} TERN_RUNTIME_INLINE=${inl} OPTIONS ${TERN_STRICT_FLAGS} -${opt})
      endforeach()
    endforeach()
    # Instructions per lookup and stack.
    set(bench_defs ${policy_defs})
    if(core STREQUAL "m4f" AND TERN_BENCH_SYNTHETIC_ACROBOT)
      list(APPEND bench_defs TERN_BENCH_SYNTHETIC_ACROBOT)
    endif()
    if(EXISTS ${TERN_POLICY_DIR}/worst_${name}.hpp)  # tern embedded worst: the deepest lookup paths
      list(APPEND bench_defs TERN_BENCH_WORST_HEADER="worst_${name}.hpp")
    endif()
    if(NOT pendfix)
      set(bench_libs)
      if(name STREQUAL "pendulum_packed2")  # once per core: a model step's cost (predict records)
        list(APPEND bench_defs TERN_BENCH_PREDICT)
        set(bench_libs m)
      endif()
      tern_embedded_image(tern_bench_${core}_${name} ${core} SOURCES src/bench_main.cpp ${extra}
        DEFINES ${bench_defs} OPTIONS ${TERN_STRICT_FLAGS} -fno-math-errno LIBS ${bench_libs})
    endif()
    # The same firmware image linked for an STM32F405's memory map (1 MB / 128 KB, the
    # M4F's code): built and size-checked, not run (ld/stm32f405.ld). The pendulum's packed2
    # table and the acrobot's blocks table, the ones meant for such a part.
    if(core STREQUAL "m4f" AND EXISTS ${config} AND name MATCHES "^(pendulum_packed2|acrobot_blocks)$")
      tern_embedded_image(tern_fw_stm32f4_${name} stm32f4 SOURCES src/firmware_main.cpp ${extra}
        DEFINES ${policy_defs} TERN_IMAGE_CONFIG="image_${plant}.hpp" TERN_IMAGE_HOST_FMA=$<BOOL:${TERN_IMAGE_HOST_FMA}>
        OPTIONS -Wall -Wextra -Werror -fno-math-errno LIBS m)
    endif()
    # The firmware image (plant model with newlib's libm: sin, cos, floor).
    if(EXISTS ${config})
      tern_embedded_image(tern_fw_${core}_${name} ${core} SOURCES src/firmware_main.cpp ${extra}
        DEFINES ${policy_defs} TERN_IMAGE_CONFIG="image_${plant}.hpp" TERN_IMAGE_HOST_FMA=$<BOOL:${TERN_IMAGE_HOST_FMA}>
        OPTIONS -Wall -Wextra -Werror -fno-math-errno -fstack-usage LIBS m)
    endif()
  endforeach()
endforeach()
