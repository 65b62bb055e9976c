# A plant of your own, written against the installed tern only: dc_servo.hpp (one
# header), its plant library (tern_add_plant), the policy solved for it at build time
# (tern_add_policy ... PLANTS), and a controller that runs that policy in closed loop
# against the same header.
#
# Host:
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=/where/tern/is/installed && cmake --build build && build/servo_loop
# Cortex-M4F (the emulated MPS2 AN386 board; arm-none-eabi-gcc and qemu-system-arm installed):
#   cmake -S . -B build-m4 -DCMAKE_TOOLCHAIN_FILE=<prefix>/lib/cmake/tern/arm-none-eabi.cmake \
#         -Dtern_DIR=<prefix>/lib/cmake/tern
#   cmake --build build-m4
#   qemu-system-arm -M mps2-an386 -semihosting-config enable=on,target=native -nographic \
#         -monitor none -serial none -kernel build-m4/servo_loop.elf     # prints what the host build prints
# In the cross build the plant library is built for the host by tern's own compiler (a
# sub-build, cmake/TernPlant.cmake): tern runs on the host, the controller on the target.
cmake_minimum_required(VERSION 3.20)
project(tern_example_custom_plant LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  if(CMAKE_CROSSCOMPILING)
    set(CMAKE_BUILD_TYPE MinSizeRel CACHE STRING "Build type" FORCE)
  else()
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
  endif()
endif()

find_package(tern 0.1 REQUIRED)

# libdc_servo.so: registers servo::DcServo as the plant "dc-servo" (`tern --plants`).
tern_add_plant(dc_servo HEADER dc_servo.hpp MODEL servo::DcServo)

add_executable(servo_loop main.cpp)
# -ffp-contract=off: no fused multiply-adds on either side (the M4F's FPU has them for
# float), so that the host and the target compute the same closed loop.
target_compile_options(servo_loop PRIVATE -ffp-contract=off
  "$<$<COMPILE_LANGUAGE:CXX>:${TERN_FIRMWARE_CXX_FLAGS};${TERN_FIRMWARE_WARNINGS}>")
if(CMAKE_CROSSCOMPILING)
  tern_qemu_board(TARGET servo_loop CORE m4f)
  target_link_libraries(servo_loop PRIVATE m)  # newlib's floor
  set_target_properties(servo_loop PROPERTIES SUFFIX .elf)
endif()
# Solves dc_servo.toml with the plant library loaded (cached by spec hash and library),
# generates tern_policies/dc_servo_policy.hpp, and puts it and dc_servo.hpp's folder on
# the include path.
tern_add_policy(TARGET servo_loop SPEC dc_servo.toml NAME dc_servo PLANTS dc_servo)
