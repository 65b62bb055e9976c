add_library(tern_runtime INTERFACE)
add_library(tern::runtime ALIAS tern_runtime)
target_include_directories(tern_runtime INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_compile_features(tern_runtime INTERFACE cxx_std_17)

