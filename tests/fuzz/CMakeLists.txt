# libFuzzer targets (clang only): configured by the top level when TERN_FUZZ=ON.
foreach(name fuzz_spec fuzz_artifact fuzz_lookup)
  add_executable(${name} ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cpp)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endforeach()
target_link_libraries(fuzz_spec PRIVATE tern::generator)
target_link_libraries(fuzz_artifact PRIVATE tern::generator)
target_link_libraries(fuzz_lookup PRIVATE tern::runtime)
