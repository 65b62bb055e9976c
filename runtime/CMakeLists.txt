add_library(tern_runtime INTERFACE)
add_library(tern::runtime ALIAS tern_runtime)
target_include_directories(tern_runtime INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_compile_features(tern_runtime INTERFACE cxx_std_17)

# Strict-flag check: the runtime and generated policy headers (the golden ones in
# tests/golden, all three table forms) must compile warning-free with firmware flags:
# freestanding without C++ standard headers, no exceptions, RTTI or thread-safe statics.
# tests/test_generated_header_guards.cpp reads the object with nm (no heap, no throw,
# no guards, no libm). Built with `all`, so a violation breaks every build.
set(TERN_GOLDEN_DIR ${PROJECT_SOURCE_DIR}/tests/golden)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang" AND EXISTS ${TERN_GOLDEN_DIR}/tiny.hpp)
  set(TERN_RUNTIME_STRICT_FLAGS
      -ffreestanding -nostdinc++ -fno-exceptions -fno-rtti -fno-threadsafe-statics -fno-use-cxa-atexit
      -Wall -Wextra -Wpedantic -Wconversion -Wsign-conversion -Wdouble-promotion -Wshadow -Wcast-align
      -Wold-style-cast -Wundef -Werror)
  add_library(tern_runtime_strict OBJECT ${CMAKE_CURRENT_SOURCE_DIR}/check/strict.cpp)
  target_link_libraries(tern_runtime_strict PRIVATE tern_runtime)
  target_include_directories(tern_runtime_strict PRIVATE ${TERN_GOLDEN_DIR})
  target_compile_options(tern_runtime_strict PRIVATE ${TERN_RUNTIME_STRICT_FLAGS})
endif()
