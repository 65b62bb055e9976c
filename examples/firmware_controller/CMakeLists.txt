# A stand-alone controller project that uses an installed tern:
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=/where/tern/is/installed && cmake --build build && build/controller
cmake_minimum_required(VERSION 3.20)
project(tern_example_controller LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(tern 0.1 REQUIRED)

add_executable(controller main.cpp)
target_compile_options(controller PRIVATE -Wall -Wextra -Wconversion -Werror -fno-exceptions -fno-rtti)
# Solves the pendulum preset at build time (cached by spec hash) and generates
# tern_policies/pendulum_policy.hpp on the include path.
tern_add_policy(TARGET controller SPEC pendulum.toml NAME pendulum)
