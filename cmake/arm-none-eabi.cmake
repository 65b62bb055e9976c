# CMake toolchain file: bare-metal Arm Cortex-M with GCC (Debian's gcc-arm-none-eabi).
#
#   cmake -S embedded -B build/embedded -DCMAKE_TOOLCHAIN_FILE=cmake/arm-none-eabi.cmake
#
# Sets the cross compilers and the flags every Cortex-M target of tern shares
# (freestanding C++17, no exceptions, no RTTI, no thread-safe statics, sections for
# --gc-sections). The CPU is chosen per target, not here, so that one build tree can
# hold images for several cores: embedded/CMakeLists.txt adds
#   Cortex-M4F  -mcpu=cortex-m4 -mfloat-abi=hard -mfpu=fpv4-sp-d16
#   Cortex-M0+  -mcpu=cortex-m0plus -mfloat-abi=soft
# (a user's project gets them from TernBoards.cmake). TERN_ARM_TOOLCHAIN_PREFIX overrides the
# tool prefix (default arm-none-eabi-, found on PATH).
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)

set(TERN_ARM_TOOLCHAIN_PREFIX "arm-none-eabi-" CACHE STRING "Prefix of the cross tools (arm-none-eabi-)")
find_program(TERN_ARM_GCC ${TERN_ARM_TOOLCHAIN_PREFIX}gcc)
if(NOT TERN_ARM_GCC)
  message(FATAL_ERROR "${TERN_ARM_TOOLCHAIN_PREFIX}gcc not found: apt-get install gcc-arm-none-eabi (tools/setup.sh)")
endif()
get_filename_component(_tern_arm_bin "${TERN_ARM_GCC}" DIRECTORY)

set(CMAKE_C_COMPILER "${_tern_arm_bin}/${TERN_ARM_TOOLCHAIN_PREFIX}gcc")
set(CMAKE_CXX_COMPILER "${_tern_arm_bin}/${TERN_ARM_TOOLCHAIN_PREFIX}g++")
set(CMAKE_ASM_COMPILER "${_tern_arm_bin}/${TERN_ARM_TOOLCHAIN_PREFIX}gcc")
set(CMAKE_OBJCOPY "${_tern_arm_bin}/${TERN_ARM_TOOLCHAIN_PREFIX}objcopy" CACHE FILEPATH "")
set(CMAKE_OBJDUMP "${_tern_arm_bin}/${TERN_ARM_TOOLCHAIN_PREFIX}objdump" CACHE FILEPATH "")
set(CMAKE_SIZE "${_tern_arm_bin}/${TERN_ARM_TOOLCHAIN_PREFIX}size" CACHE FILEPATH "")
set(CMAKE_NM "${_tern_arm_bin}/${TERN_ARM_TOOLCHAIN_PREFIX}nm" CACHE FILEPATH "")

# No host libraries or programs; compiler checks link nothing (no startup code yet).
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)

# Shared by every core. -ffreestanding on the runtime's own sources is added per
# target (the image's plant model uses newlib's <math.h>, a hosted header).
set(CMAKE_C_FLAGS_INIT "-mthumb -ffunction-sections -fdata-sections")
set(CMAKE_CXX_FLAGS_INIT
    "-mthumb -ffunction-sections -fdata-sections -fno-exceptions -fno-rtti -fno-threadsafe-statics -fno-use-cxa-atexit -fno-unwind-tables -fno-asynchronous-unwind-tables")
set(CMAKE_ASM_FLAGS_INIT "-mthumb")
set(CMAKE_EXE_LINKER_FLAGS_INIT "-nostartfiles -Wl,--gc-sections")
