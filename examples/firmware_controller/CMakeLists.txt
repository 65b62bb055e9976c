# A stand-alone controller project that uses an installed tern.
#
# Host:
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=/where/tern/is/installed && cmake --build build && build/controller
# Cortex-M4F (the emulated MPS2 AN386 board; arm-none-eabi-gcc and qemu-system-arm installed):
#   cmake -S . -B build-m4 -DCMAKE_TOOLCHAIN_FILE=<prefix>/lib/cmake/tern/arm-none-eabi.cmake \
#         -Dtern_DIR=<prefix>/lib/cmake/tern
#   cmake --build build-m4
#   qemu-system-arm -M mps2-an386 -semihosting-config enable=on,target=native -nographic \
#         -monitor none -serial none -kernel build-m4/controller.elf     # exit status 0: ok
cmake_minimum_required(VERSION 3.20)
project(tern_example_controller LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  # Optimised by default: the lookup's few hundred bytes assume an optimising build.
  if(CMAKE_CROSSCOMPILING)
    set(CMAKE_BUILD_TYPE MinSizeRel CACHE STRING "Build type" FORCE)
  else()
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
  endif()
endif()

find_package(tern 0.1 REQUIRED)

add_executable(controller main.cpp)
target_compile_options(controller PRIVATE
  "$<$<COMPILE_LANGUAGE:CXX>:${TERN_FIRMWARE_CXX_FLAGS};${TERN_FIRMWARE_WARNINGS}>")
if(CMAKE_CROSSCOMPILING)
  # Startup, semihosting output, linker script and CPU flags of the emulated board.
  tern_qemu_board(TARGET controller CORE m4f)
  set_target_properties(controller PROPERTIES SUFFIX .elf)
endif()
# Solves the pendulum spec at build time (cached by spec hash) and generates
# tern_policies/pendulum_policy.hpp on the include path.
tern_add_policy(TARGET controller SPEC pendulum.toml NAME pendulum)
