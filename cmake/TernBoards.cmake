# The emulated boards tern's firmware runs on under QEMU, for a user's own firmware
# project as for tern's own embedded/ build:
#
#   core    board (qemu-system-arm -M)   flash / RAM            CPU flags
#   m4f     mps2-an386                   4 MiB / 4 MiB (+16 MiB PSRAM)   -mcpu=cortex-m4 -mfloat-abi=hard -mfpu=fpv4-sp-d16
#   m0plus  microbit (a Cortex-M0)       256 KiB / 16 KiB       -mcpu=cortex-m0plus -mfloat-abi=soft
#
# tern_qemu_board(TARGET <executable> [CORE m4f|m0plus])
#   Makes <executable> a bare-metal image of that board: tern's startup (vector table,
#   .data/.bss, FPU, exit status to the host), semihosting output (tern/emb/semihost.h:
#   sh_puts, sh_puti, ...), memcpy & co., the board's linker script (no heap: malloc
#   cannot link) and the CPU flags. Needs a cross compiler (the toolchain file
#   arm-none-eabi.cmake installed beside this file) and the C language in the project.
#   Run the image with
#     qemu-system-arm -M mps2-an386 -semihosting-config enable=on,target=native \
#       -nographic -monitor none -serial none -kernel <executable>
#   its exit status is main()'s return value.
include_guard(GLOBAL)

# The boards' settings: variables of the including directory, and of every call of
# tern_qemu_board() (a macro: commands are global, variables are not).
macro(_tern_board_settings)
  set(TERN_CPU_m4f -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16)
  set(TERN_CPU_m0plus -mcpu=cortex-m0plus -mthumb -mfloat-abi=soft)
  set(TERN_BOARD_m4f TERN_BOARD_MPS2_AN386)
  set(TERN_BOARD_m0plus TERN_BOARD_MICROBIT)
  set(TERN_LDSCRIPT_NAME_m4f mps2_an386.ld)
  set(TERN_LDSCRIPT_NAME_m0plus microbit.ld)
  set(TERN_QEMU_MACHINE_m4f mps2-an386)
  set(TERN_QEMU_MACHINE_m0plus microbit)
endmacro()
_tern_board_settings()

function(tern_qemu_board)
  _tern_board_settings()
  cmake_parse_arguments(B "" "TARGET;CORE" "" ${ARGN})
  if(NOT B_TARGET OR NOT TARGET ${B_TARGET})
    message(FATAL_ERROR "tern_qemu_board: TARGET <executable> is required (call it after add_executable)")
  endif()
  if(NOT B_CORE)
    set(B_CORE m4f)
  endif()
  if(NOT DEFINED TERN_CPU_${B_CORE})
    message(FATAL_ERROR "tern_qemu_board(${B_TARGET}): CORE must be m4f or m0plus, not '${B_CORE}'")
  endif()
  # find_package(tern) records the board folder globally, so that any directory may call this.
  get_property(board_dir GLOBAL PROPERTY TERN_BOARD_DIR)
  if(NOT board_dir)
    set(board_dir "${TERN_BOARD_DIR}")
  endif()
  if(NOT board_dir OR NOT EXISTS "${board_dir}/startup.c")
    message(FATAL_ERROR "tern_qemu_board: '${board_dir}' does not hold tern's board files; use find_package(tern)")
  endif()
  if(NOT CMAKE_C_COMPILER_LOADED)
    message(FATAL_ERROR "tern_qemu_board(${B_TARGET}): the project needs the C language (project(... LANGUAGES C CXX))")
  endif()
  set(board_sources "${board_dir}/startup.c" "${board_dir}/semihost.c" "${board_dir}/mem.c")
  target_sources(${B_TARGET} PRIVATE ${board_sources})
  set_source_files_properties(${board_sources} TARGET_DIRECTORY ${B_TARGET} PROPERTIES COMPILE_OPTIONS -ffreestanding)
  target_compile_options(${B_TARGET} PRIVATE ${TERN_CPU_${B_CORE}})
  target_compile_definitions(${B_TARGET} PRIVATE ${TERN_BOARD_${B_CORE}})
  target_link_options(${B_TARGET} PRIVATE ${TERN_CPU_${B_CORE}} -nostartfiles -nostdlib -Wl,--gc-sections
                      "-T${board_dir}/ld/${TERN_LDSCRIPT_NAME_${B_CORE}}" "-L${board_dir}/ld")
  target_link_libraries(${B_TARGET} PRIVATE gcc)
  if(TARGET tern::runtime)  # the board's sources include tern/emb/semihost.h
    target_link_libraries(${B_TARGET} PRIVATE tern::runtime)
  endif()
  set_property(TARGET ${B_TARGET} PROPERTY TERN_QEMU_MACHINE ${TERN_QEMU_MACHINE_${B_CORE}})
  set_property(TARGET ${B_TARGET} APPEND PROPERTY LINK_DEPENDS "${board_dir}/ld/${TERN_LDSCRIPT_NAME_${B_CORE}}")
endfunction()
